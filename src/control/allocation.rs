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
//! minimise −s + ε/2 Σ ((T_i − T_cmd,i) / T_scale)², ε = 1e-6, by the quadratic-programme
//! solver ([`crate::math::qp`]). The ε term costs s at most ε n_r (T's normalised changes
//! are at most about one each), far below anything a flight shows.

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

/// The allocation of one rotor layout under its limits.
#[derive(Clone, Debug)]
pub struct PrioritisedAllocation {
    /// A's rows the rotors act on (the others are zero for every thrust).
    rows: Vec<usize>,
    /// Those rows of A, projected onto an orthonormal basis of their range when they are
    /// rank-deficient (so the programme's equalities are independent).
    a: DMatrix<f64>,
    /// The same projection applied to a wrench: w_eq = P w[rows].
    projection: DMatrix<f64>,
    /// The full allocation matrix (6 × n_r).
    full: DMatrix<f64>,
    /// (A restricted to `rows`)⁻¹ when square and invertible: the closed form.
    inverse: Option<DMatrix<f64>>,
    lower: Vec<f64>,
    upper: Vec<f64>,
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
        Self {
            a: &projection * &sub,
            rows,
            projection,
            full: a.clone(),
            inverse,
            lower: lower.to_vec(),
            upper: upper.to_vec(),
        }
    }

    /// Number of rotors.
    pub fn n_rotors(&self) -> usize {
        self.full.ncols()
    }

    /// The same layout with rotor `rotor` stopped: its thrust held at zero.
    pub fn with_rotor_stopped(&self, rotor: usize) -> Self {
        let (mut lower, mut upper) = (self.lower.clone(), self.upper.clone());
        lower[rotor] = 0.0;
        upper[rotor] = 0.0;
        Self::new(&self.full, &lower, &upper)
    }

    /// Brings `thrust` (n_r) within the limits by giving up wrench axes in order (module doc).
    /// Returns whether any of the wrench was given up: thrusts moved among redundant rotors
    /// that still make the whole wrench (s = 1 at the first level) are not a limit.
    pub fn limit(&self, thrust: &mut [f64]) -> bool {
        let within = thrust
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(t, (lo, hi))| *t >= lo - LIMIT_SLACK && *t <= hi + LIMIT_SLACK);
        if within {
            return false;
        }
        let mut w = [0.0; 6];
        for (r, wr) in w.iter_mut().enumerate() {
            *wr = (0..thrust.len())
                .map(|c| self.full[(r, c)] * thrust[c])
                .sum();
        }
        let yaw_free = [w[0], w[1], w[2], w[3], w[4], 0.0];
        let yaw = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
        let thrust_only = [0.0, 0.0, w[2], 0.0, 0.0, 0.0];
        let rest = [w[0], w[1], 0.0, w[3], w[4], 0.0];
        for (level, (keep, scaled)) in [(yaw_free, yaw), (thrust_only, rest)].iter().enumerate() {
            if let Some(t) = self.largest_step(keep, scaled, thrust) {
                thrust.copy_from_slice(&t);
                let mut made = [0.0; 6];
                for (r, m) in made.iter_mut().enumerate() {
                    *m = (0..t.len()).map(|c| self.full[(r, c)] * t[c]).sum();
                }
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
    /// any s is feasible.
    pub fn largest_step(
        &self,
        keep: &[f64; 6],
        scaled: &[f64; 6],
        command: &[f64],
    ) -> Option<Vec<f64>> {
        let pick = |w: &[f64; 6]| -> Vec<f64> {
            let sub: Vec<f64> = self.rows.iter().map(|&r| w[r]).collect();
            (0..self.projection.nrows())
                .map(|i| {
                    (0..sub.len())
                        .map(|j| self.projection[(i, j)] * sub[j])
                        .sum()
                })
                .collect()
        };
        let (base, dir) = (pick(keep), pick(scaled));
        match &self.inverse {
            Some(inv) => self.closed_form(inv, &base, &dir),
            None => self.programme(&base, &dir, command),
        }
    }

    /// T = inv (base + s dir) = a + s b: the largest s keeping every T_i in its limits.
    fn closed_form(&self, inv: &DMatrix<f64>, base: &[f64], dir: &[f64]) -> Option<Vec<f64>> {
        let n = inv.nrows();
        let apply = |v: &[f64], i: usize| (0..n).map(|j| inv[(i, j)] * v[j]).sum::<f64>();
        let (mut s_lo, mut s_hi) = (0.0f64, 1.0f64);
        for i in 0..n {
            let (a, b) = (apply(base, i), apply(dir, i));
            let (lo, hi) = (self.lower[i], self.upper[i]);
            if b.abs() < 1e-15 {
                if a < lo - LIMIT_SLACK || a > hi + LIMIT_SLACK {
                    return None;
                }
                continue;
            }
            let (p, q) = ((lo - a) / b, (hi - a) / b);
            s_lo = s_lo.max(p.min(q));
            s_hi = s_hi.min(p.max(q));
        }
        (s_lo <= s_hi).then(|| {
            (0..n)
                .map(|i| apply(base, i) + s_hi * apply(dir, i))
                .collect()
        })
    }

    /// The programme in (T, s) with the least-change term, by the QP solver.
    fn programme(&self, base: &[f64], dir: &[f64], command: &[f64]) -> Option<Vec<f64>> {
        let n = self.n_rotors();
        let scale = self
            .upper
            .iter()
            .chain(&self.lower)
            .fold(1e-9f64, |m, v| m.max(v.abs()));
        let weight = LEAST_CHANGE_WEIGHT / (scale * scale);
        let mut e = DMatrix::zeros(self.a.nrows(), n + 1);
        e.view_mut((0, 0), (self.a.nrows(), n)).copy_from(&self.a);
        for (i, d) in dir.iter().enumerate() {
            e[(i, n)] = -d;
        }
        let mut hessian = vec![weight; n + 1];
        hessian[n] = 0.0;
        let mut linear: Vec<f64> = command.iter().map(|c| -weight * c).collect();
        linear.push(-1.0);
        let (mut lower, mut upper) = (self.lower.clone(), self.upper.clone());
        lower.push(0.0);
        upper.push(1.0);
        let x = qp::solve(&BoxQp {
            hessian_diagonal: &hessian,
            linear: &linear,
            eq_matrix: &e,
            eq_rhs: base,
            lower: &lower,
            upper: &upper,
        })
        .ok()?;
        Some(
            x[..n]
                .iter()
                .zip(self.lower.iter().zip(&self.upper))
                .map(|(t, (lo, hi))| t.clamp(*lo, *hi))
                .collect(),
        )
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

    #[test]
    fn the_quadcopter_takes_the_inverse_mixer_and_the_programme_agrees() {
        let a = quadcopter();
        let (lo, hi) = (vec![0.0; 4], vec![25.0; 4]);
        let alloc = PrioritisedAllocation::new(&a, &lo, &hi);
        assert!(
            alloc.inverse.is_some(),
            "four coplanar rotors: the closed form"
        );
        let mut rng = xorshift_uniform(7);
        for _ in 0..50 {
            let t: Vec<f64> = (0..4).map(|_| uniform(&mut rng, -5.0, 32.0)).collect();
            let w = &a * nalgebra::DVector::from_vec(t.clone());
            let keep = [0.0, 0.0, w[2], w[3], w[4], 0.0];
            let scaled = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
            let pick = |v: &[f64; 6]| -> Vec<f64> { alloc.rows.iter().map(|&r| v[r]).collect() };
            let closed = alloc.closed_form(
                alloc.inverse.as_ref().unwrap(),
                &pick(&keep),
                &pick(&scaled),
            );
            let programme = alloc.programme(&pick(&keep), &pick(&scaled), &t);
            match (closed, programme) {
                (Some(c), Some(p)) => {
                    let (sc, sp) = (
                        step_of(&a, &c, &keep, &scaled),
                        step_of(&a, &p, &keep, &scaled),
                    );
                    assert!((sc - sp).abs() < 1e-5, "s {sc} closed form, {sp} programme");
                    for (x, y) in c.iter().zip(&p) {
                        assert!((x - y).abs() < 1e-3, "{c:?} {p:?}");
                    }
                }
                (None, None) => {}
                (c, p) => panic!("closed form {c:?}, programme {p:?}"),
            }
        }
    }

    #[test]
    fn the_hexacopters_largest_step_matches_brute_force() {
        let a = hexacopter();
        let (lo, hi) = (vec![0.0; 6], vec![6.0; 6]);
        let alloc = PrioritisedAllocation::new(&a, &lo, &hi);
        assert!(
            alloc.inverse.is_none(),
            "six rotors, four wrench rows: the programme"
        );
        let mut rng = xorshift_uniform(11);
        let mut compared = 0;
        for _ in 0..40 {
            let t: Vec<f64> = (0..6).map(|_| uniform(&mut rng, -1.0, 7.5)).collect();
            let w = &a * nalgebra::DVector::from_vec(t.clone());
            let keep = [0.0, 0.0, w[2], w[3], w[4], 0.0];
            let scaled = [0.0, 0.0, 0.0, 0.0, 0.0, w[5]];
            let brute = brute_force_step(&a, &keep, &scaled, &lo, &hi);
            let got = alloc.largest_step(&keep, &scaled, &t);
            match (brute, got) {
                (Some(s), Some(x)) => {
                    assert!(x
                        .iter()
                        .zip(&hi)
                        .all(|(v, h)| *v >= -1e-12 && *v <= h + 1e-12));
                    let sp = step_of(&a, &x, &keep, &scaled);
                    assert!((s - sp).abs() < 1e-4, "brute force s = {s}, programme {sp}");
                    compared += 1;
                }
                (None, None) => {}
                (b, g) => panic!("brute force {b:?}, programme {g:?}"),
            }
        }
        assert!(compared >= 10, "only {compared} feasible cases");
    }

    #[test]
    fn limit_keeps_thrust_and_tilt_and_gives_up_yaw_first() {
        let a = hexacopter();
        let alloc = PrioritisedAllocation::new(&a, &[0.0; 6], &[6.0; 6]);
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
