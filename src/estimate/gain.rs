//! The Kalman gain K = P_xy P_y⁻¹ (paper eq. 44) and the NIS νᵀ P_y⁻¹ ν, by one Cholesky
//! factorization of P_y.
//!
//! Every entry gets nalgebra's `Cholesky::solve` operations in its order (the forward sweep
//! column by column as its `axpy`, y = (−c) L(j, i) + y; the backward sweep with its
//! eight-accumulator dot product), so K and the NIS are `py.cholesky()`'s to the bit. The
//! difference is the layout: nalgebra solves the 28 right-hand sides of an IMU update one
//! strided column of P_xyᵀ at a time, about 19,000 instructions for a 6 × 6 system; here four
//! rows of P_xy share each step in one vector register (AVX when the processor has it).

use super::sigma::cholesky_lower_in_place;
use super::EstimateError;
use crate::math::avx::avx_dispatch;
use nalgebra::{DMatrix, DVector};

/// Rows of K solved together.
const ROWS: usize = 4;

avx_dispatch! {
    /// K = P_xy P_y⁻¹ and the NIS νᵀ P_y⁻¹ ν. Err when P_y is not positive definite, naming the
    /// first failing pivot.
    pub fn kalman_gain(
        py: DMatrix<f64>,
        pxy: &DMatrix<f64>,
        nu: &DVector<f64>,
        time: f64,
    ) -> Result<(DMatrix<f64>, f64), EstimateError> {
        kalman_gain_with(py, pxy, nu, time)
    }
}

#[inline(always)]
fn kalman_gain_with(
    py: DMatrix<f64>,
    pxy: &DMatrix<f64>,
    nu: &DVector<f64>,
    time: f64,
) -> Result<(DMatrix<f64>, f64), EstimateError> {
    let m = py.nrows();
    let mut factor = py;
    // nalgebra's factor from P_y's lower triangle (the upper one is not read).
    cholesky_lower_in_place(factor.as_mut_slice(), m).map_err(|pivot| {
        EstimateError::NotPositiveDefinite {
            time,
            what: "innovation covariance P_y",
            pivot,
        }
    })?;
    let l = factor.as_slice();
    let mut solved: Vec<[f64; 1]> = nu.iter().map(|&v| [v]).collect();
    solve_lanes(l, &mut solved);
    let [nis] = dot_lanes(nu.as_slice(), &solved);
    let n = pxy.nrows();
    let mut k = DMatrix::zeros(n, m);
    let (p, ks) = (pxy.as_slice(), k.as_mut_slice());
    // Row r of K solves L Lᵀ kᵣ = row r of P_xy; lane t of `lanes[a]` is entry (r₀ + t, a).
    let mut lanes = vec![[0.0; ROWS]; m];
    let full = n - n % ROWS;
    for r0 in (0..full).step_by(ROWS) {
        for (a, v) in lanes.iter_mut().enumerate() {
            v.copy_from_slice(&p[a * n + r0..a * n + r0 + ROWS]);
        }
        solve_lanes(l, &mut lanes);
        for (a, v) in lanes.iter().enumerate() {
            ks[a * n + r0..a * n + r0 + ROWS].copy_from_slice(v);
        }
    }
    for r in full..n {
        for (a, v) in solved.iter_mut().enumerate() {
            *v = [p[a * n + r]];
        }
        solve_lanes(l, &mut solved);
        for (a, v) in solved.iter().enumerate() {
            ks[a * n + r] = v[0];
        }
    }
    Ok((k, nis))
}

/// L Lᵀ x = b in place for L lanes of b at once (b[i][t]: entry i of right-hand side t), with
/// L(i, k), i ≥ k, at `l[k m + i]`: nalgebra's forward and backward sweeps, lane by lane.
#[inline(always)]
fn solve_lanes<const L: usize>(l: &[f64], b: &mut [[f64; L]]) {
    let m = b.len();
    for i in 0..m {
        let diag = l[i * m + i];
        let (head, tail) = b.split_at_mut(i + 1);
        // Index loops over the lanes (fixed size) unroll into vector operations.
        let mut coeff = head[i];
        for c in coeff.iter_mut() {
            *c /= diag;
        }
        head[i] = coeff;
        for (bj, &lji) in tail.iter_mut().zip(&l[i * m + i + 1..(i + 1) * m]) {
            for t in 0..L {
                // (−c) L(j, i) + y, as nalgebra's axpy (IEEE addition commutes).
                bj[t] += -coeff[t] * lji;
            }
        }
    }
    for i in (0..m).rev() {
        let (head, tail) = b.split_at_mut(i + 1);
        let d = dot_lanes(&l[i * m + i + 1..(i + 1) * m], tail);
        let diag = l[i * m + i];
        for t in 0..L {
            head[i][t] = (head[i][t] - d[t]) / diag;
        }
    }
}

/// nalgebra's dot product Σ x_k y_k (eight accumulators over blocks of eight, then the rest
/// in order), lane by lane.
#[inline(always)]
fn dot_lanes<const L: usize>(x: &[f64], y: &[[f64; L]]) -> [f64; L] {
    let len = x.len();
    let mut acc = [[0.0; L]; 8];
    let mut i = 0;
    while len - i >= 8 {
        for (s, a) in acc.iter_mut().enumerate() {
            for t in 0..L {
                a[t] += x[i + s] * y[i + s][t];
            }
        }
        i += 8;
    }
    let mut res = [0.0; L];
    for t in 0..L {
        res[t] += acc[0][t] + acc[4][t];
        res[t] += acc[1][t] + acc[5][t];
        res[t] += acc[2][t] + acc[6][t];
        res[t] += acc[3][t] + acc[7][t];
    }
    for (&xk, yk) in x[i..].iter().zip(&y[i..len]) {
        for t in 0..L {
            res[t] += xk * yk[t];
        }
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    /// K and the NIS are nalgebra's `cholesky().solve(..)` results to the bit, for P_y of sizes
    /// below, at and past the dot product's blocks of eight (1 to 19), symmetric only to
    /// rounding as a P_y summed from sigma points is, and gains with and without a remainder
    /// past the four rows solved together; a P_y that is not positive definite names its
    /// pivot.
    #[test]
    fn the_gain_is_nalgebras_cholesky_solve_to_the_bit() {
        let mut uniform = crate::test_rng::xorshift_uniform(0x2545_f491_4f6c_dd1du64);
        for m in 1..20 {
            let n = 3 + 2 * m;
            let a = DMatrix::from_fn(m, m, |_, _| uniform());
            let mut py = &a * a.transpose() + DMatrix::identity(m, m) * 0.1;
            // The upper triangle moved by a few ulps (nalgebra reads the lower one).
            for c in 1..m {
                for r in 0..c {
                    py[(r, c)] *= 1.0 + 4.0 * f64::EPSILON;
                }
            }
            let pxy = DMatrix::from_fn(n, m, |_, _| uniform() * 3.0);
            let nu = DVector::from_fn(m, |_, _| uniform());
            let (k, nis) = kalman_gain(py.clone(), &pxy, &nu, 0.0).unwrap();
            let chol = py.clone().cholesky().unwrap();
            let k_ref = chol.solve(&pxy.transpose()).transpose();
            let nis_ref = nu.dot(&chol.solve(&nu));
            let bits = |v: &DMatrix<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&k), bits(&k_ref), "K, m = {m}, n = {n}");
            assert_eq!(nis.to_bits(), nis_ref.to_bits(), "NIS, m = {m}");
            if m > 2 {
                let mut bad = py.clone();
                bad[(2, 2)] = -1.0;
                match kalman_gain(bad, &pxy, &nu, 0.0) {
                    Err(EstimateError::NotPositiveDefinite { pivot, .. }) => assert_eq!(pivot, 2),
                    other => panic!("an indefinite P_y gave {other:?}"),
                }
            }
        }
    }
}
