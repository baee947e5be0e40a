//! Prioritised rotor allocation under thrust limits: what the controller does when the rotor
//! thrusts it commands leave their limits.
//!
//! The thrusts T stand for a body wrench w = A T (A the 6 × n_r allocation matrix). When T is
//! outside the box [T_min, T_max], the wrench is given up in order of importance, each level a
//! linear programme in (T, s):
//!
//! 1. keep every axis but the yaw moment, and the largest fraction s ∈ [0, 1] of the yaw
//!    moment (yaw authority is the rotors' weak drag torque);
//! 2. keep the thrust along the base Z, and the largest fraction of the rest (lateral force,
//!    roll and pitch moments), yaw given up;
//! 3. clip each rotor.
//!
//! Each level is: maximise s subject to A T = w_keep + s w_scaled on the wrench axes the rotors
//! act on, T within its limits. When those rows of A are square and invertible (the
//! quadcopter's inverse mixer, or a fully actuated hexacopter) T is fixed by s and the
//! programme is an interval intersection solved in closed form. With more rotors than rows
//! the thrusts have freedom, and the programme is solved with a small second objective that
//! picks, among the thrusts near the best s, the ones closest to the commanded T:
//! minimise −s + ε/2 (Σ ((T_i − T_cmd,i) / T_scale)² + s²), ε = 1e-6. The ε term costs s at
//! most about ε (n_r + 1) (T's normalised changes are at most about one each), far below
//! anything a flight shows, and makes the programme strictly convex: its minimiser is unique.
//!
//! That programme is solved by the warm-started active-set solver
//! ([`crate::math::active_set`]), started from the set of rotors on a limit at the last
//! saturated step; when it does not settle it goes to the interior-point solver
//! ([`crate::math::qp`], `clarabel`), which also decides infeasibility. The tests below check
//! the two against each other and against brute-force vertex enumeration. No allocation
//! after [`PrioritisedAllocation::new`] on the active-set path.

use crate::math::active_set::ActiveSetSolver;
use crate::math::qp::{self, BoxQp};
use nalgebra::DMatrix;

/// Rounding allowance on a limit (N): a thrust exactly on its limit, recomputed from the
/// wrench, may land 1e-15 beyond it.
const LIMIT_SLACK: f64 = 1e-12;

/// Weight of the least-change term (see the module documentation).
const LEAST_CHANGE_WEIGHT: f64 = 1e-6;

/// The least-norm thrusts T with A T = `wrench` on the wrench axes the rotors act on (A
/// 6 × n_r); None if the wrench is out of A's range. With those rows square and invertible
/// (four coplanar rotors) this is the inverse mixer's answer.
pub fn least_norm_thrusts(a: &DMatrix<f64>, wrench: &[f64; 6]) -> Option<Vec<f64>> {
    let rows: Vec<usize> = (0..a.nrows()).filter(|&r| a.row(r).amax() > 0.0).collect();
    let sub = a.select_rows(&rows);
    let w = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|&r| wrench[r]));
    let inverse = sub.is_square().then(|| sub.clone().try_inverse()).flatten();
    let t = match inverse {
        Some(inv) => inv * &w,
        None => {
            let svd = sub.clone().svd(true, true);
            let tol = 1e-9 * svd.singular_values.max().max(f64::MIN_POSITIVE);
            svd.solve(&w, tol).ok()?
        }
    };
    let scale = w.amax().max(1e-300);
    ((&sub * &t - &w).amax() <= 1e-9 * scale).then(|| t.iter().copied().collect())
}

/// Which solver answered the last programme (for the tests and the benchmark's claim).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AllocationPath {
    /// The rows of A are square and invertible: the interval intersection.
    ClosedForm,
    /// The warm-started active-set solver settled.
    ActiveSet,
    /// The interior-point solver (the active-set solver did not settle).
    InteriorPoint,
}

/// The programme of one level in (T, s), kept between calls: E = [A_eq | −d] (its last
/// column set per call), the Hessian and linear term, and the limits with s ∈ [0, 1].
#[derive(Clone, Debug)]
struct Programme {
    eq: DMatrix<f64>,
    hessian: Vec<f64>,
    linear: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// One warm start per priority level: each level's active set evolves on its own.
    solvers: [ActiveSetSolver; 2],
}

/// The allocation of one rotor layout under its limits.
#[derive(Clone, Debug)]
pub struct PrioritisedAllocation {
    /// A's rows the rotors act on (the others are zero for every thrust).
    rows: Vec<usize>,
    /// The projection onto an orthonormal basis of those rows' range when they are
    /// rank-deficient (so the programme's equalities, P A[rows] T = P w[rows], are
    /// independent); the identity otherwise.
    projection: DMatrix<f64>,
    /// The full allocation matrix (6 × n_r).
    full: DMatrix<f64>,
    /// (A restricted to `rows`)⁻¹ when square and invertible: the closed form.
    inverse: Option<DMatrix<f64>>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    programme: Programme,
    /// Scratch: the kept and scaled wrenches in the equalities' basis, and a solution.
    base: Vec<f64>,
    dir: Vec<f64>,
    solution: Vec<f64>,
    path: AllocationPath,
    /// Skip the active-set solver (the tests' reference path).
    interior_point_only: bool,
}

impl PrioritisedAllocation {
    /// The allocation of the layout `a` (6 × n_r) with thrust limits `lower`, `upper` (N).
    pub fn new(a: &DMatrix<f64>, lower: &[f64], upper: &[f64]) -> Self {
        let rows: Vec<usize> = (0..a.nrows()).filter(|&r| a.row(r).amax() > 0.0).collect();
        let sub = a.select_rows(&rows);
        let svd = sub.clone().svd(true, false);
        let tol = 1e-9 * svd.singular_values.max().max(f64::MIN_POSITIVE);
        let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
        let inverse = (rank == sub.ncols() && rank == sub.nrows())
            .then(|| sub.clone().try_inverse())
            .flatten();
        let projection = if rank == rows.len() {
            DMatrix::identity(rows.len(), rows.len())
        } else {
            let u = svd.u.expect("SVD computed with U");
            let keep: Vec<usize> = (0..svd.singular_values.len())
                .filter(|&i| svd.singular_values[i] > tol)
                .collect();
            u.select_columns(&keep).transpose()
        };
        let a_eq = &projection * &sub;
        let programme = Programme::new(&a_eq, lower, upper);
        let (k, n) = (a_eq.nrows(), a.ncols());
        Self {
            rows,
            projection,
            full: a.clone(),
            inverse,
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            programme,
            base: vec![0.0; k],
            dir: vec![0.0; k],
            solution: vec![0.0; n],
            path: AllocationPath::ClosedForm,
            interior_point_only: false,
        }
    }

    /// Number of rotors.
    pub fn n_rotors(&self) -> usize {
        self.full.ncols()
    }

    /// Forgets the warm starts: the next saturated step's programme starts cold, with every
    /// rotor off its limits.
    pub fn forget_warm_start(&mut self) {
        for solver in &mut self.programme.solvers {
            solver.reset();
        }
    }

    /// The solver that answered the last programme.
    pub fn last_path(&self) -> AllocationPath {
        self.path
    }

    /// The same layout with rotor `rotor` stopped: its thrust held at zero.
    pub fn with_rotor_stopped(&self, rotor: usize) -> Self {
        let (mut lower, mut upper) = (self.lower.clone(), self.upper.clone());
        lower[rotor] = 0.0;
        upper[rotor] = 0.0;
        Self::new(&self.full, &lower, &upper)
    }

    /// The wrench A T of `thrust`.
    fn wrench_of(&self, thrust: &[f64]) -> [f64; 6] {
        let mut w = [0.0; 6];
        for (r, wr) in w.iter_mut().enumerate() {
            *wr = (0..thrust.len())
                .map(|c| self.full[(r, c)] * thrust[c])
                .sum();
        }
        w
    }

    /// Brings `thrust` (n_r) within the limits by giving up wrench axes in order (module doc).
    /// Returns whether any of the wrench was given up: thrusts moved among redundant rotors
    /// that still make the whole wrench (s = 1 at the first level) are not a limit.
    pub fn limit(&mut self, thrust: &mut [f64]) -> bool {
        let within = thrust
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(t, (lo, hi))| *t >= lo - LIMIT_SLACK && *t <= hi + LIMIT_SLACK);
        if within {
            return false;
        }
        let w = self.wrench_of(thrust);
        let yaw_free = [w[0], w[1], w[2], w[3], w[4], 0.0];
        let yaw = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
        let thrust_only = [0.0, 0.0, w[2], 0.0, 0.0, 0.0];
        let rest = [w[0], w[1], 0.0, w[3], w[4], 0.0];
        for (level, (keep, scaled)) in [(yaw_free, yaw), (thrust_only, rest)].iter().enumerate() {
            if self.step_at_level(level, keep, scaled, thrust) {
                thrust.copy_from_slice(&self.solution);
                let made = self.wrench_of(thrust);
                // The whole wrench made, to the solver's accuracy relative to its size.
                let size = w.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                let whole = made
                    .iter()
                    .zip(&w)
                    .all(|(m, c)| (m - c).abs() <= 1e-6 * size);
                return !(level == 0 && whole);
            }
        }
        for (t, (lo, hi)) in thrust.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            *t = t.clamp(*lo, *hi);
        }
        true
    }

    /// The thrusts of the largest s in [0, 1] with A T = keep + s scaled within the limits, if
    /// any s is feasible (solved at priority level 0).
    pub fn largest_step(
        &mut self,
        keep: &[f64; 6],
        scaled: &[f64; 6],
        command: &[f64],
    ) -> Option<&[f64]> {
        self.step_at_level(0, keep, scaled, command)
            .then_some(&self.solution[..])
    }

    /// [`Self::largest_step`] with the warm start of `level`; the thrusts in `self.solution`.
    fn step_at_level(
        &mut self,
        level: usize,
        keep: &[f64; 6],
        scaled: &[f64; 6],
        command: &[f64],
    ) -> bool {
        for (i, (b, d)) in self.base.iter_mut().zip(self.dir.iter_mut()).enumerate() {
            *b = 0.0;
            *d = 0.0;
            for (j, &r) in self.rows.iter().enumerate() {
                *b += self.projection[(i, j)] * keep[r];
                *d += self.projection[(i, j)] * scaled[r];
            }
        }
        match &self.inverse {
            Some(inv) => {
                self.path = AllocationPath::ClosedForm;
                closed_form(
                    inv,
                    &self.base,
                    &self.dir,
                    &self.lower,
                    &self.upper,
                    &mut self.solution,
                )
            }
            None => {
                let path = self.programme.solve(
                    level,
                    (&self.base, &self.dir, command),
                    self.interior_point_only,
                    &mut self.solution,
                );
                self.path = path.unwrap_or(AllocationPath::InteriorPoint);
                path.is_some()
            }
        }
    }
}

/// T = inv (base + s dir) = a + s b: the largest s keeping every T_i in its limits, written
/// to `out`; false if no s in [0, 1] is feasible.
fn closed_form(
    inv: &DMatrix<f64>,
    base: &[f64],
    dir: &[f64],
    lower: &[f64],
    upper: &[f64],
    out: &mut [f64],
) -> bool {
    let n = inv.nrows();
    let apply = |v: &[f64], i: usize| (0..n).map(|j| inv[(i, j)] * v[j]).sum::<f64>();
    let (mut s_lo, mut s_hi) = (0.0f64, 1.0f64);
    for i in 0..n {
        let (a, b) = (apply(base, i), apply(dir, i));
        let (lo, hi) = (lower[i], upper[i]);
        if b.abs() < 1e-15 {
            if a < lo - LIMIT_SLACK || a > hi + LIMIT_SLACK {
                return false;
            }
            continue;
        }
        let (p, q) = ((lo - a) / b, (hi - a) / b);
        s_lo = s_lo.max(p.min(q));
        s_hi = s_hi.min(p.max(q));
    }
    if s_lo > s_hi {
        return false;
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = apply(base, i) + s_hi * apply(dir, i);
    }
    true
}

impl Programme {
    fn new(a_eq: &DMatrix<f64>, lower: &[f64], upper: &[f64]) -> Self {
        let (k, n) = (a_eq.nrows(), a_eq.ncols());
        let scale = upper
            .iter()
            .chain(lower)
            .fold(1e-9f64, |m, v| m.max(v.abs()));
        let weight = LEAST_CHANGE_WEIGHT / (scale * scale);
        let mut eq = DMatrix::zeros(k, n + 1);
        eq.view_mut((0, 0), (k, n)).copy_from(a_eq);
        let (mut lo, mut hi) = (lower.to_vec(), upper.to_vec());
        lo.push(0.0);
        hi.push(1.0);
        Self {
            eq,
            // s carries the weight of a normalised thrust (module documentation).
            hessian: (0..=n)
                .map(|i| if i < n { weight } else { LEAST_CHANGE_WEIGHT })
                .collect(),
            linear: vec![0.0; n + 1],
            lower: lo,
            upper: hi,
            solvers: [ActiveSetSolver::new(n + 1), ActiveSetSolver::new(n + 1)],
        }
    }

    /// Solves the level's programme for `base`, `dir` and `command`, writing the thrusts to
    /// `out`: by the active-set solver unless `interior_point_only`, by `clarabel` when that
    /// does not settle. The path that answered, or None when the programme is infeasible.
    fn solve(
        &mut self,
        level: usize,
        (base, dir, command): (&[f64], &[f64], &[f64]),
        interior_point_only: bool,
        out: &mut [f64],
    ) -> Option<AllocationPath> {
        let n = out.len();
        for (i, d) in dir.iter().enumerate() {
            self.eq[(i, n)] = -d;
        }
        let weight = self.hessian[0];
        for (l, c) in self.linear.iter_mut().zip(command) {
            *l = -weight * c;
        }
        self.linear[n] = -1.0;
        let qp = BoxQp {
            hessian_diagonal: &self.hessian,
            linear: &self.linear,
            eq_matrix: &self.eq,
            eq_rhs: base,
            lower: &self.lower,
            upper: &self.upper,
        };
        let settled = (!interior_point_only)
            .then(|| self.solvers[level].solve(&qp))
            .flatten();
        let path = match settled {
            Some(x) => {
                out.copy_from_slice(&x[..n]);
                AllocationPath::ActiveSet
            }
            None => {
                out.copy_from_slice(&qp::solve(&qp).ok()?[..n]);
                AllocationPath::InteriorPoint
            }
        };
        for (t, (lo, hi)) in out.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            *t = t.clamp(*lo, *hi);
        }
        Some(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::xorshift_uniform;

    /// A uniform draw in [lo, hi).
    fn uniform(u: &mut impl FnMut() -> f64, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * 0.5 * (u() + 1.0)
    }

    /// A coplanar hexacopter's 6 × 6 allocation matrix (arm 0.215 m, c = 0.016 m, spins
    /// alternating), rows Fx Fy Fz Mx My Mz.
    fn hexacopter() -> DMatrix<f64> {
        let mut a = DMatrix::zeros(6, 6);
        for k in 0..6 {
            let angle = (30.0 + 60.0 * k as f64).to_radians();
            let (x, y) = (0.215 * angle.cos(), 0.215 * angle.sin());
            let sigma = if k % 2 == 0 { -1.0 } else { 1.0 };
            a[(2, k)] = 1.0;
            a[(3, k)] = y;
            a[(4, k)] = -x;
            a[(5, k)] = sigma * 0.016;
        }
        a
    }

    fn quadcopter() -> DMatrix<f64> {
        let mut a = DMatrix::zeros(6, 4);
        for (k, (x, y, sigma)) in [
            (0.33, 0.0, -1.0),
            (0.0, -0.33, 1.0),
            (-0.33, 0.0, -1.0),
            (0.0, 0.33, 1.0),
        ]
        .into_iter()
        .enumerate()
        {
            a[(2, k)] = 1.0;
            a[(3, k)] = y;
            a[(4, k)] = -x;
            a[(5, k)] = sigma * 8e-4;
        }
        a
    }

    /// s of a thrust vector: how much of `scaled` it realises on top of `keep`.
    fn step_of(a: &DMatrix<f64>, t: &[f64], keep: &[f64; 6], scaled: &[f64; 6]) -> f64 {
        let w = a * nalgebra::DVector::from_column_slice(t);
        let k = (0..6)
            .max_by(|&i, &j| scaled[i].abs().total_cmp(&scaled[j].abs()))
            .unwrap();
        (w[k] - keep[k]) / scaled[k]
    }

    /// The largest s by enumerating every vertex of {(T, s): A T − s d = b, box}: each has
    /// n + 1 − rank variables on a bound, the rest solved from the equalities.
    fn brute_force_step(
        a: &DMatrix<f64>,
        keep: &[f64; 6],
        scaled: &[f64; 6],
        lo: &[f64],
        hi: &[f64],
    ) -> Option<f64> {
        let rows: Vec<usize> = (0..6).filter(|&r| a.row(r).amax() > 0.0).collect();
        let n = a.ncols();
        let k = rows.len();
        let mut e = DMatrix::zeros(k, n + 1);
        let mut b = nalgebra::DVector::zeros(k);
        for (i, &r) in rows.iter().enumerate() {
            for c in 0..n {
                e[(i, c)] = a[(r, c)];
            }
            e[(i, n)] = -scaled[r];
            b[i] = keep[r];
        }
        let (mut lower, mut upper) = (lo.to_vec(), hi.to_vec());
        lower.push(0.0);
        upper.push(1.0);
        let fixed_count = n + 1 - k;
        let mut best: Option<f64> = None;
        // Every choice of `fixed_count` variables and of a bound for each.
        for mask in 0u32..(1 << (n + 1)) {
            if mask.count_ones() as usize != fixed_count {
                continue;
            }
            let fixed: Vec<usize> = (0..=n).filter(|i| mask & (1 << i) != 0).collect();
            let free: Vec<usize> = (0..=n).filter(|i| mask & (1 << i) == 0).collect();
            for bounds in 0u32..(1 << fixed_count) {
                let mut x = vec![0.0; n + 1];
                let mut rhs = b.clone();
                for (j, &i) in fixed.iter().enumerate() {
                    x[i] = if bounds & (1 << j) != 0 {
                        upper[i]
                    } else {
                        lower[i]
                    };
                    rhs -= e.column(i) * x[i];
                }
                let Some(sol) = e.select_columns(&free).lu().solve(&rhs) else {
                    continue;
                };
                for (j, &i) in free.iter().enumerate() {
                    x[i] = sol[j];
                }
                let inside = (0..=n).all(|i| x[i] >= lower[i] - 1e-9 && x[i] <= upper[i] + 1e-9);
                let exact = (&e * nalgebra::DVector::from_column_slice(&x) - &b).amax() < 1e-9;
                if inside && exact {
                    best = Some(best.map_or(x[n], |s: f64| s.max(x[n])));
                }
            }
        }
        best
    }

    /// A coaxial octocopter: four arms of 0.3 m, two rotors on each with opposite spins.
    fn octocopter() -> DMatrix<f64> {
        let mut a = DMatrix::zeros(6, 8);
        for k in 0..8 {
            let angle = (45.0 + 90.0 * (k / 2) as f64).to_radians();
            let sigma = if (k + k / 2) % 2 == 0 { -1.0 } else { 1.0 };
            a[(2, k)] = 1.0;
            a[(3, k)] = 0.3 * angle.sin();
            a[(4, k)] = -0.3 * angle.cos();
            a[(5, k)] = sigma * 0.016;
        }
        a
    }

    /// The kept and scaled wrenches of level 0 (yaw scaled) in the equalities' basis.
    fn level_zero(alloc: &PrioritisedAllocation, w: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let keep = [w[0], w[1], w[2], w[3], w[4], 0.0];
        let scaled = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
        let pick = |v: &[f64; 6]| -> Vec<f64> {
            (0..alloc.projection.nrows())
                .map(|i| {
                    (0..alloc.rows.len())
                        .map(|j| alloc.projection[(i, j)] * v[alloc.rows[j]])
                        .sum()
                })
                .collect()
        };
        (pick(&keep), pick(&scaled))
    }

    #[test]
    fn the_quadcopter_takes_the_inverse_mixer_and_the_programme_agrees() {
        let a = quadcopter();
        let (lo, hi) = (vec![0.0; 4], vec![25.0; 4]);
        let mut alloc = PrioritisedAllocation::new(&a, &lo, &hi);
        let inv = alloc
            .inverse
            .clone()
            .expect("four coplanar rotors: the closed form");
        let mut rng = xorshift_uniform(7);
        for _ in 0..50 {
            let t: Vec<f64> = (0..4).map(|_| uniform(&mut rng, -5.0, 32.0)).collect();
            let w = &a * nalgebra::DVector::from_vec(t.clone());
            let keep = [0.0, 0.0, w[2], w[3], w[4], 0.0];
            let scaled = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
            let (base, dir) = level_zero(&alloc, w.as_slice());
            let mut closed = vec![0.0; 4];
            let closed_ok = closed_form(&inv, &base, &dir, &lo, &hi, &mut closed);
            for interior_point_only in [false, true] {
                let mut p = vec![0.0; 4];
                let path = alloc
                    .programme
                    .solve(0, (&base, &dir, &t), interior_point_only, &mut p);
                match (closed_ok, path) {
                    (true, Some(_)) => {
                        let (sc, sp) = (
                            step_of(&a, &closed, &keep, &scaled),
                            step_of(&a, &p, &keep, &scaled),
                        );
                        assert!((sc - sp).abs() < 1e-5, "s {sc} closed form, {sp} programme");
                        for (x, y) in closed.iter().zip(&p) {
                            assert!((x - y).abs() < 1e-3, "{closed:?} {p:?}");
                        }
                    }
                    (false, None) => {}
                    (c, p) => panic!("closed form {c:?}, programme {p:?}"),
                }
            }
        }
    }

    #[test]
    fn the_hexacopters_largest_step_matches_brute_force() {
        let a = hexacopter();
        let (lo, hi) = (vec![0.0; 6], vec![6.0; 6]);
        let mut alloc = PrioritisedAllocation::new(&a, &lo, &hi);
        assert!(
            alloc.inverse.is_none(),
            "six rotors, four wrench rows: the programme"
        );
        let mut rng = xorshift_uniform(11);
        let (mut compared, mut active_set) = (0, 0);
        for _ in 0..40 {
            let t: Vec<f64> = (0..6).map(|_| uniform(&mut rng, -1.0, 7.5)).collect();
            let w = &a * nalgebra::DVector::from_vec(t.clone());
            let keep = [0.0, 0.0, w[2], w[3], w[4], 0.0];
            let scaled = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
            let brute = brute_force_step(&a, &keep, &scaled, &lo, &hi);
            let got = alloc.largest_step(&keep, &scaled, &t).map(<[f64]>::to_vec);
            match (brute, got) {
                (Some(s), Some(x)) => {
                    assert!(x
                        .iter()
                        .zip(&hi)
                        .all(|(v, h)| *v >= -1e-12 && *v <= h + 1e-12));
                    let sp = step_of(&a, &x, &keep, &scaled);
                    assert!((s - sp).abs() < 1e-4, "brute force s = {s}, programme {sp}");
                    compared += 1;
                    active_set += usize::from(alloc.last_path() == AllocationPath::ActiveSet);
                }
                (None, None) => {}
                (b, g) => panic!("brute force {b:?}, programme {g:?}"),
            }
        }
        assert!(compared >= 10, "only {compared} feasible cases");
        assert!(
            active_set * 10 >= compared * 9,
            "the active-set solver settled on {active_set} of {compared}"
        );
    }

    /// A saturated flight's sequence of commands (a random walk around a yaw-saturating
    /// hover), so that the warm start carries from one to the next: the active-set solver and
    /// the interior-point solver agree on feasibility and on s, the active-set thrusts are
    /// never worse for the programme's objective (they are its exact minimiser; the interior
    /// point stops within its tolerance, which on a term weighted 1e-8 leaves the thrusts
    /// free by millinewtons), and `limit` makes the same wrench by either.
    #[test]
    fn the_warm_started_active_set_agrees_with_the_interior_point_solver() {
        let a = octocopter();
        let (lo, hi) = (vec![0.0; 8], vec![10.0; 8]);
        let mut fast = PrioritisedAllocation::new(&a, &lo, &hi);
        let mut reference = fast.clone();
        reference.interior_point_only = true;
        let weight = LEAST_CHANGE_WEIGHT / 100.0;
        let mut rng = xorshift_uniform(5);
        let mut t: Vec<f64> = (0..8)
            .map(|k| if (k + k / 2) % 2 == 0 { 10.5 } else { 1.5 })
            .collect();
        let (mut saturated, mut settled, mut infeasible) = (0, 0, 0);
        for step in 0..400 {
            for v in t.iter_mut() {
                *v = (*v + 0.6 * rng()).clamp(-2.0, 12.0);
            }
            let w = &a * nalgebra::DVector::from_vec(t.clone());
            let keep = [w[0], w[1], w[2], w[3], w[4], 0.0];
            let scaled = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
            let exact = fast.largest_step(&keep, &scaled, &t).map(<[f64]>::to_vec);
            let path = fast.last_path();
            let inexact = reference
                .largest_step(&keep, &scaled, &t)
                .map(<[f64]>::to_vec);
            let (x, y) = match (exact, inexact) {
                (Some(x), Some(y)) => (x, y),
                (None, None) => {
                    infeasible += 1;
                    continue;
                }
                (x, y) => panic!("step {step}: active set {x:?}, interior point {y:?}"),
            };
            saturated += 1;
            settled += usize::from(path == AllocationPath::ActiveSet);
            let (sx, sy) = (
                step_of(&a, &x, &keep, &scaled),
                step_of(&a, &y, &keep, &scaled),
            );
            assert!((sx - sy).abs() < 1e-6, "step {step}: s {sx} against {sy}");
            let objective = |v: &[f64], s: f64| -> f64 {
                let change: f64 = v.iter().zip(&t).map(|(p, q)| (p - q) * (p - q)).sum();
                -s + 0.5 * weight * change + 0.5 * LEAST_CHANGE_WEIGHT * s * s
            };
            assert!(
                objective(&x, sx) <= objective(&y, sy) + 1e-9,
                "step {step}: objective {} against {}",
                objective(&x, sx),
                objective(&y, sy)
            );
            let (mut lx, mut ly) = (t.clone(), t.clone());
            assert_eq!(fast.limit(&mut lx), reference.limit(&mut ly), "step {step}");
            let (wx, wy) = (
                &a * nalgebra::DVector::from_vec(lx),
                &a * nalgebra::DVector::from_vec(ly),
            );
            assert!(
                (wx - wy).amax() < 1e-6,
                "step {step}: the wrenches made differ"
            );
        }
        assert!(
            saturated >= 200,
            "only {saturated} feasible steps ({infeasible} not)"
        );
        assert_eq!(settled, saturated, "the active-set solver fell back");
    }

    #[test]
    fn limit_keeps_thrust_and_tilt_and_gives_up_yaw_first() {
        let a = hexacopter();
        let mut alloc = PrioritisedAllocation::new(&a, &[0.0; 6], &[6.0; 6]);
        // Hover at 3 N each plus a large yaw demand that would push rotors past 6 N.
        let mut t: Vec<f64> = (0..6).map(|k| if k % 2 == 0 { 0.5 } else { 5.5 }).collect();
        t[0] += 1.0;
        t[3] -= 1.0;
        let before = &a * nalgebra::DVector::from_vec(t.clone());
        let mut limited = t.clone();
        // Within limits: untouched.
        assert!(!alloc.limit(&mut limited));
        let mut big: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(k, v)| if k % 2 == 0 { v - 2.0 } else { v + 2.0 })
            .collect();
        let asked = &a * nalgebra::DVector::from_vec(big.clone());
        assert!(alloc.limit(&mut big));
        assert!(
            big.iter().all(|v| *v >= -1e-12 && *v <= 6.0 + 1e-12),
            "{big:?}"
        );
        let got = &a * nalgebra::DVector::from_vec(big);
        for r in 2..5 {
            assert!(
                (got[r] - asked[r]).abs() < 1e-6,
                "axis {r}: {} asked {}",
                got[r],
                asked[r]
            );
        }
        assert!(got[5].abs() < asked[5].abs() && got[5] * asked[5] > 0.0);
        assert!(before[5].abs() < asked[5].abs());
    }
}
