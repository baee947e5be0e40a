//! A warm-started active-set solver for the programmes of [`crate::math::qp`] with a strictly
//! positive diagonal Hessian and at most six equalities:
//!
//! minimise ½ xᵀ diag(h) x + fᵀ x  subject to  E x = e,  lower ≤ x ≤ upper,  h > 0.
//!
//! Why by hand: the controller's saturation solves one such programme per control step while
//! the rotors are saturated, and the interior-point solver (`clarabel`, the reference here)
//! takes about 60 µs for eight rotors: it starts from the middle of the box every time. From
//! one step to the next the set of rotors on a limit rarely changes, so a method that starts
//! from the last step's set usually needs one linear solve. No well-kept Rust crate offers a
//! warm-started active-set solver for this form. It is checked against `clarabel` on random
//! programmes below, and against brute-force vertex enumeration in the allocation's tests.
//!
//! The method is the dual active-set method of Goldfarb and Idnani (Math. Programming 27,
//! 1983), specialised to bounds: the equalities are always active and every inequality is a
//! variable held on one of its limits. Given the set W of held variables, the others follow
//! from the equality-constrained programme through a Schur complement of at most 6 × 6:
//!
//! x_F = −(f_F + E_Fᵀ λ) / h_F,  (E_F diag(h_F)⁻¹ E_Fᵀ) λ = −e + E_W x_W − E_F diag(h_F)⁻¹ f_F,
//!
//! and each held variable's multiplier ν = ±(h x + f + Eᵀλ) (sign so that ν ≥ 0 is right).
//! Starting from a set whose multipliers are all right (dual feasible: the last solution's
//! set, with wrong-signed members released), the method takes the most violated limit and
//! moves along the path that enforces it, releasing any held variable whose multiplier
//! reaches zero on the way, until the limit is met and joins W. It ends at the minimiser, or
//! proves the programme infeasible when no step can meet a violated limit. The iterates are
//! recomputed from (W, the entering limit's multiplier) at each step rather than updated, so
//! rounding does not accumulate; the final x is refined once on the equalities.
//!
//! Infeasibility, a singular Schur complement (rank-deficient equalities) or the iteration
//! cap give `None`, and the caller falls back to `clarabel`.

use crate::math::qp::BoxQp;
use nalgebra::{Cholesky, Matrix6, Vector6, U6};

/// Largest number of equalities (the wrench has six axes).
pub const MAX_EQUALITIES: usize = 6;

/// Steps before giving up; a cold start needs about one per variable it holds, a warm one
/// usually none.
const MAX_ITERATIONS: usize = 60;

/// Smallest pivot of the Schur complement's Cholesky factor, relative to its largest
/// diagonal entry: below it the free variables cannot satisfy the equalities.
const PIVOT_RATIO: f64 = 1e-12;

/// A limit counts as violated beyond this, relative to 1 + |limit| (the interior-point
/// reference is accurate to about 1e-8 of the same).
const VIOLATION: f64 = 1e-10;

/// Where a variable is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    /// Between its limits, set by the equality-constrained programme.
    Free,
    /// On its lower limit.
    Lower,
    /// On its upper limit.
    Upper,
}

/// The solver's warm start (the last solution's bounds) and its scratch; no allocation
/// after [`ActiveSetSolver::new`].
#[derive(Clone, Debug)]
pub struct ActiveSetSolver {
    bounds: Vec<Bound>,
    x: Vec<f64>,
    nu: Vec<f64>,
    z: Vec<f64>,
    dnu: Vec<f64>,
    factor: Option<Cholesky<f64, U6>>,
}

/// What one equality-constrained solve is asked for: the programme's own right-hand side
/// and limits, or the homogeneous direction (x_W = 0, e = 0); plus an extra linear term on
/// one variable (the entering limit's multiplier).
#[derive(Clone, Copy)]
struct Eqp {
    homogeneous: bool,
    extra: Option<(usize, f64)>,
}

impl ActiveSetSolver {
    /// A solver for programmes in `n` variables, cold: every variable free.
    pub fn new(n: usize) -> Self {
        Self {
            bounds: vec![Bound::Free; n],
            x: vec![0.0; n],
            nu: vec![0.0; n],
            z: vec![0.0; n],
            dnu: vec![0.0; n],
            factor: None,
        }
    }

    /// Forgets the warm start.
    pub fn reset(&mut self) {
        self.bounds.fill(Bound::Free);
    }

    /// The bounds of the last solution (the next call's starting set).
    pub fn bounds(&self) -> &[Bound] {
        &self.bounds
    }

    /// The minimiser of `qp`, or None when it is infeasible, its equalities are rank
    /// deficient, the iteration cap is reached, or `qp` is outside this solver's form (a
    /// Hessian entry not positive, more than [`MAX_EQUALITIES`] rows, another size). On
    /// None the warm start is reset.
    ///
    /// ```
    /// use muav_validate::math::active_set::ActiveSetSolver;
    /// use muav_validate::math::qp::BoxQp;
    /// use nalgebra::DMatrix;
    /// // Least ½|x|² with x₀ + x₁ = 2, x₀ ≤ 0.5: x = (0.5, 1.5).
    /// let e = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    /// let mut solver = ActiveSetSolver::new(2);
    /// let x = solver
    ///     .solve(&BoxQp {
    ///         hessian_diagonal: &[1.0, 1.0],
    ///         linear: &[0.0, 0.0],
    ///         eq_matrix: &e,
    ///         eq_rhs: &[2.0],
    ///         lower: &[f64::NEG_INFINITY; 2],
    ///         upper: &[0.5, f64::INFINITY],
    ///     })
    ///     .unwrap();
    /// assert!((x[0] - 0.5).abs() < 1e-12 && (x[1] - 1.5).abs() < 1e-12);
    /// ```
    pub fn solve(&mut self, qp: &BoxQp) -> Option<&[f64]> {
        if !self.fits(qp) {
            return None;
        }
        if self.iterate(qp).is_none() {
            self.reset();
            return None;
        }
        self.refine(qp);
        Some(&self.x)
    }

    fn fits(&self, qp: &BoxQp) -> bool {
        let n = self.x.len();
        qp.linear.len() == n
            && qp.hessian_diagonal.len() == n
            && qp.lower.len() == n
            && qp.upper.len() == n
            && qp.eq_matrix.ncols() == n
            && qp.eq_matrix.nrows() == qp.eq_rhs.len()
            && qp.eq_matrix.nrows() <= MAX_EQUALITIES
            && qp
                .hessian_diagonal
                .iter()
                .all(|h| *h > 0.0 && h.is_finite())
            && qp.lower.iter().zip(qp.upper).all(|(l, u)| l <= u)
    }

    /// The dual iteration; leaves the minimiser in `self.x` and its set in `self.bounds`.
    fn iterate(&mut self, qp: &BoxQp) -> Option<()> {
        let own = Eqp {
            homogeneous: false,
            extra: None,
        };
        // The warm start: a held variable on an infinite limit cannot be held; the set must
        // be solvable and dual feasible (release the most wrong-signed until it is).
        for (i, b) in self.bounds.iter_mut().enumerate() {
            if (*b == Bound::Lower && !qp.lower[i].is_finite())
                || (*b == Bound::Upper && !qp.upper[i].is_finite())
            {
                *b = Bound::Free;
            }
        }
        if !self.equality_solve(qp, own) {
            self.reset();
            if !self.equality_solve(qp, own) {
                return None;
            }
        }
        while let Some(k) = self.most_negative_multiplier() {
            self.bounds[k] = Bound::Free;
            if !self.equality_solve(qp, own) {
                return None;
            }
        }
        let mut steps = 0;
        loop {
            let Some((p, held)) = self.most_violated(qp) else {
                return Some(());
            };
            self.enforce(qp, p, held, &mut steps)?;
            if !self.equality_solve(qp, own) {
                return None;
            }
        }
    }

    /// Moves along the path that enforces limit `held` of variable `p` until it holds,
    /// releasing held variables whose multipliers reach zero; None if infeasible or past the
    /// iteration cap.
    fn enforce(&mut self, qp: &BoxQp, p: usize, held: Bound, steps: &mut usize) -> Option<()> {
        let (sign, limit) = match held {
            Bound::Lower => (1.0, qp.lower[p]),
            _ => (-1.0, qp.upper[p]),
        };
        let mut multiplier = 0.0;
        loop {
            *steps += 1;
            if *steps > MAX_ITERATIONS {
                return None;
            }
            let at = Eqp {
                homogeneous: false,
                extra: Some((p, -multiplier * sign)),
            };
            if !self.equality_solve(qp, at) {
                return None;
            }
            // The direction: d(x, ν)/d(multiplier), into z and dnu.
            std::mem::swap(&mut self.x, &mut self.z);
            std::mem::swap(&mut self.nu, &mut self.dnu);
            let direction = Eqp {
                homogeneous: true,
                extra: Some((p, -sign)),
            };
            let solvable = self.equality_solve(qp, direction);
            std::mem::swap(&mut self.x, &mut self.z);
            std::mem::swap(&mut self.nu, &mut self.dnu);
            if !solvable {
                return None;
            }
            let z_scale = self.z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            let rate = sign * self.z[p];
            let violation = sign * (self.x[p] - limit);
            let primal = if rate > 1e-14 * z_scale {
                -violation / rate
            } else {
                f64::INFINITY
            };
            let mut dual = f64::INFINITY;
            let mut release = None;
            for i in 0..self.x.len() {
                if self.bounds[i] != Bound::Free && self.dnu[i] < 0.0 {
                    let t = self.nu[i] / -self.dnu[i];
                    if t < dual {
                        dual = t;
                        release = Some(i);
                    }
                }
            }
            match release {
                Some(k) if dual < primal => {
                    multiplier += dual;
                    self.bounds[k] = Bound::Free;
                }
                _ if primal.is_finite() => {
                    self.bounds[p] = held;
                    return Some(());
                }
                _ => return None,
            }
        }
    }

    /// The held variable with the most negative multiplier, if any is wrong-signed.
    fn most_negative_multiplier(&self) -> Option<usize> {
        let scale = self.nu.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        (0..self.x.len())
            .filter(|&i| self.bounds[i] != Bound::Free && self.nu[i] < -1e-14 * scale)
            .min_by(|&i, &j| self.nu[i].total_cmp(&self.nu[j]))
    }

    /// The free variable furthest beyond a limit, and that limit.
    fn most_violated(&self, qp: &BoxQp) -> Option<(usize, Bound)> {
        let mut best = None;
        let mut worst = 0.0;
        for (i, &x) in self.x.iter().enumerate() {
            if self.bounds[i] != Bound::Free {
                continue;
            }
            let (lo, hi) = (qp.lower[i], qp.upper[i]);
            let below = (lo - x) / (1.0 + lo.abs());
            let above = (x - hi) / (1.0 + hi.abs());
            if below > VIOLATION.max(worst) {
                (worst, best) = (below, Some((i, Bound::Lower)));
            }
            if above > VIOLATION.max(worst) {
                (worst, best) = (above, Some((i, Bound::Upper)));
            }
        }
        best
    }

    /// The equality-constrained programme with the current set held (module doc), into
    /// `self.x` and `self.nu`; false when its Schur complement is singular.
    fn equality_solve(&mut self, qp: &BoxQp, what: Eqp) -> bool {
        let m = qp.eq_matrix.nrows();
        let linear = |i: usize| -> f64 {
            let base = if what.homogeneous { 0.0 } else { qp.linear[i] };
            match what.extra {
                Some((p, v)) if p == i => base + v,
                _ => base,
            }
        };
        let mut schur = Matrix6::<f64>::identity();
        schur.view_mut((0, 0), (m, m)).fill(0.0);
        let mut rhs = Vector6::<f64>::zeros();
        if !what.homogeneous {
            for (r, e) in qp.eq_rhs.iter().enumerate() {
                rhs[r] = -e;
            }
        }
        for i in 0..self.x.len() {
            let column = qp.eq_matrix.column(i);
            let held = match self.bounds[i] {
                Bound::Free => None,
                _ if what.homogeneous => Some(0.0),
                Bound::Lower => Some(qp.lower[i]),
                Bound::Upper => Some(qp.upper[i]),
            };
            match held {
                Some(v) => {
                    self.x[i] = v;
                    for r in 0..m {
                        rhs[r] += column[r] * v;
                    }
                }
                None => {
                    let inv_h = 1.0 / qp.hessian_diagonal[i];
                    let f = linear(i);
                    for r in 0..m {
                        rhs[r] -= column[r] * f * inv_h;
                        for c in 0..m {
                            schur[(r, c)] += column[r] * column[c] * inv_h;
                        }
                    }
                }
            }
        }
        let largest = (0..m).fold(0.0f64, |a, r| a.max(schur[(r, r)]));
        let Some(factor) = schur.cholesky() else {
            return false;
        };
        let l = factor.l_dirty();
        let smallest = (0..m).fold(f64::INFINITY, |a, r| a.min(l[(r, r)] * l[(r, r)]));
        // NaN pivots count as singular.
        let solvable = smallest > PIVOT_RATIO * largest;
        if m > 0 && !solvable {
            return false;
        }
        let lambda = factor.solve(&rhs);
        self.factor = Some(factor);
        for i in 0..self.x.len() {
            let column = qp.eq_matrix.column(i);
            let g = linear(i) + (0..m).map(|r| column[r] * lambda[r]).sum::<f64>();
            let h = qp.hessian_diagonal[i];
            self.nu[i] = match self.bounds[i] {
                Bound::Free => {
                    self.x[i] = -g / h;
                    0.0
                }
                Bound::Lower => h * self.x[i] + g,
                Bound::Upper => -(h * self.x[i] + g),
            };
        }
        true
    }

    /// One refinement of the free variables on the equalities: with a small Hessian, x_F =
    /// −g/h loses digits to cancellation; the least-change correction δx_F = diag(h_F)⁻¹
    /// E_Fᵀ S⁻¹ (e − E x) restores them.
    fn refine(&mut self, qp: &BoxQp) {
        let m = qp.eq_matrix.nrows();
        let Some(factor) = &self.factor else {
            return;
        };
        let mut residual = Vector6::<f64>::zeros();
        for r in 0..m {
            residual[r] = qp.eq_rhs[r]
                - (0..self.x.len())
                    .map(|c| qp.eq_matrix[(r, c)] * self.x[c])
                    .sum::<f64>();
        }
        let mu = factor.solve(&residual);
        for i in 0..self.x.len() {
            if self.bounds[i] == Bound::Free {
                let column = qp.eq_matrix.column(i);
                let push: f64 = (0..m).map(|r| column[r] * mu[r]).sum();
                self.x[i] += push / qp.hessian_diagonal[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::qp;
    use crate::test_rng::xorshift_uniform;
    use nalgebra::DMatrix;

    /// Random programmes of the allocation's shape (n variables, m equalities from a point
    /// inside the box, so that each is feasible), with Hessians spread over six decades.
    #[test]
    fn agrees_with_the_interior_point_solver_cold_and_warm() {
        let mut u = xorshift_uniform(3);
        let mut solved = 0;
        for trial in 0..300 {
            let n = 3 + trial % 8;
            let m = 1 + trial % n.min(MAX_EQUALITIES);
            let e = DMatrix::from_fn(m, n, |_, _| u());
            let inside: Vec<f64> = (0..n).map(|_| 0.9 * u()).collect();
            let rhs: Vec<f64> = (0..m)
                .map(|r| (0..n).map(|c| e[(r, c)] * inside[c]).sum())
                .collect();
            let h: Vec<f64> = (0..n).map(|_| 10f64.powf(-3.0 * (u() + 1.0))).collect();
            let f: Vec<f64> = (0..n).map(|_| 3.0 * u()).collect();
            let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
            let programme = qp::BoxQp {
                hessian_diagonal: &h,
                linear: &f,
                eq_matrix: &e,
                eq_rhs: &rhs,
                lower: &lo,
                upper: &hi,
            };
            let reference = qp::solve(&programme).expect("feasible by construction");
            let objective =
                |x: &[f64]| -> f64 { (0..n).map(|i| 0.5 * h[i] * x[i] * x[i] + f[i] * x[i]).sum() };
            let mut solver = ActiveSetSolver::new(n);
            for _warm in 0..2 {
                let Some(x) = solver.solve(&programme) else {
                    continue;
                };
                solved += 1;
                assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)), "{x:?}");
                for (r, want) in rhs.iter().enumerate() {
                    let got: f64 = (0..n).map(|c| e[(r, c)] * x[c]).sum();
                    assert!((got - want).abs() < 1e-9, "equality {r}: {got} for {want}");
                }
                // The exact minimiser is never above the interior-point one (which stops
                // 1e-10 short); equal to it within that solver's tolerance.
                let (mine, theirs) = (objective(x), objective(&reference));
                assert!(
                    mine <= theirs + 1e-8 * (1.0 + theirs.abs()),
                    "trial {trial}: objective {mine} against {theirs}"
                );
                for (a, b) in x.iter().zip(&reference) {
                    assert!((a - b).abs() < 1e-4, "trial {trial}: {x:?} {reference:?}");
                }
            }
            // A warm start from the solution needs no further change of the set.
            let before = solver.bounds().to_vec();
            if solver.solve(&programme).is_some() {
                assert_eq!(solver.bounds(), &before[..]);
            }
        }
        // The iteration settles on nearly all of them (the rest fall back to clarabel).
        assert!(solved >= 540, "settled on {solved} of 600 solves");
    }

    #[test]
    fn refuses_what_is_outside_its_form_and_unsolvable_sets() {
        let e = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let mut solver = ActiveSetSolver::new(2);
        let zero_hessian = BoxQp {
            hessian_diagonal: &[0.0, 1.0],
            linear: &[0.0, 0.0],
            eq_matrix: &e,
            eq_rhs: &[1.0],
            lower: &[0.0; 2],
            upper: &[1.0; 2],
        };
        assert!(solver.solve(&zero_hessian).is_none());
        // x₀ + x₁ = 3 in the unit box: infeasible, so the iteration never settles.
        let infeasible = BoxQp {
            hessian_diagonal: &[1.0, 1.0],
            eq_rhs: &[3.0],
            ..zero_hessian
        };
        assert!(solver.solve(&infeasible).is_none());
        assert!(solver.bounds().iter().all(|b| *b == Bound::Free));
        let wrong_size = BoxQp {
            linear: &[0.0; 3],
            ..infeasible
        };
        assert!(solver.solve(&wrong_size).is_none());
    }
}
