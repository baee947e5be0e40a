//! The Kalman gain K = P_xy P_y⁻¹ (eq. 44) and the NIS νᵀ P_y⁻¹ ν from one Cholesky
//! factorization of P_y, without allocating a factorization, a transpose or a solution per
//! call: P_y is factored where it lies ([`crate::model::cholesky_factor_in_place`], nalgebra's
//! `Cholesky::new` to the bit) and each row of P_xy is solved in a kept scratch vector.
//!
//! The solves are nalgebra's `Cholesky::solve` operation for operation, so K and the NIS are
//! the bits it gives (a test compares them at sizes on both sides of its 8-way dot product):
//! forward, column by column (b_i ÷ L_ii, then b_j ← (−b_i) L_ji + b_j for j > i);
//! backward, b_i ← (b_i − L_{i+1..,i} · b_{i+1..}) ÷ L_ii, with nalgebra's dot product (eight
//! partial sums over whole blocks of eight, folded 0+4, 1+5, 2+6, 3+7, then the rest in order).

use super::EstimateError;
use crate::model::cholesky_factor_in_place;
use nalgebra::{DMatrix, DVector};

/// K = P_xy P_y⁻¹ and νᵀ P_y⁻¹ ν. Fails, naming the pivot, when P_y is not positive definite.
pub fn kalman_gain(
    py: DMatrix<f64>,
    pxy: &DMatrix<f64>,
    nu: &DVector<f64>,
    time: f64,
) -> Result<(DMatrix<f64>, f64), EstimateError> {
    let mut l = py;
    let m = l.nrows();
    // nalgebra reads P_y's lower triangle; the in-place factor reads the upper one (buffer
    // i m + k, k ≤ i). A P_y summed from sigma points is symmetric only to rounding, so the
    // lower triangle is mirrored up first.
    let buffer = l.as_mut_slice();
    for i in 0..m {
        for k in 0..i {
            buffer[i * m + k] = buffer[k * m + i];
        }
    }
    cholesky_factor_in_place(&mut l).map_err(|pivot| EstimateError::NotPositiveDefinite {
        time,
        what: "innovation covariance P_y",
        pivot,
    })?;
    // L(i, k) at buffer index i m + k (see `cholesky_factor_in_place`).
    let factor = l.as_slice();
    let mut b: Vec<f64> = nu.iter().copied().collect();
    solve(factor, m, &mut b);
    let nis = dot(m, |k| nu[k], |k| b[k]);
    let n = pxy.nrows();
    let mut k = DMatrix::zeros(n, m);
    for r in 0..n {
        for (a, v) in b.iter_mut().enumerate() {
            *v = pxy[(r, a)];
        }
        solve(factor, m, &mut b);
        for (a, v) in b.iter().enumerate() {
            k[(r, a)] = *v;
        }
    }
    Ok((k, nis))
}

/// L Lᵀ x = b in place, in nalgebra's order (see the module's note).
// Indexed loops: they read as the sweeps' formulas and keep nalgebra's operation order.
#[allow(clippy::needless_range_loop)]
fn solve(factor: &[f64], m: usize, b: &mut [f64]) {
    let l = |i: usize, k: usize| factor[i * m + k];
    for i in 0..m {
        let coeff = b[i] / l(i, i);
        b[i] = coeff;
        for j in i + 1..m {
            // nalgebra's axpy, (−b_i) L_ji + b_j (addition commutes in IEEE arithmetic).
            b[j] += -coeff * l(j, i);
        }
    }
    for i in (0..m).rev() {
        let below = i + 1;
        let d = dot(m - below, |k| l(below + k, i), |k| b[below + k]);
        b[i] = (b[i] - d) / l(i, i);
    }
}

/// nalgebra's dot product of two length-`len` vectors, operation for operation.
#[inline(always)]
fn dot(len: usize, x: impl Fn(usize) -> f64, y: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0; 8];
    let mut i = 0;
    while len - i >= 8 {
        for (lane, a) in acc.iter_mut().enumerate() {
            *a += x(i + lane) * y(i + lane);
        }
        i += 8;
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for k in i..len {
        res += x(k) * y(k);
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    /// K and the NIS are nalgebra's `cholesky().solve(..)` results to the bit, for P_y of sizes
    /// below, at and past the dot product's blocks of eight (1 to 19), symmetric only to
    /// rounding, and many gain rows; a P_y that is not positive definite names its pivot.
    #[test]
    fn the_gain_is_nalgebras_cholesky_solve_to_the_bit() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for m in 1..20 {
            let n = 3 + 2 * m;
            let a = DMatrix::from_fn(m, m, |_, _| uniform());
            let mut py = &a * a.transpose() + DMatrix::identity(m, m) * 0.1;
            // Symmetric only to rounding, as a P_y summed from sigma points is: the upper
            // triangle moved by a few ulps (nalgebra reads the lower one).
            for c in 1..m {
                for r in 0..c {
                    py[(r, c)] *= 1.0 + 4.0 * f64::EPSILON;
                }
            }
            let pxy = DMatrix::from_fn(n, m, |_, _| uniform() * 3.0);
            let nu = DVector::from_fn(m, |_, _| uniform());
            let (k, nis) = kalman_gain(py.clone(), &pxy, &nu, 0.0).unwrap();
            let chol = py.cholesky().unwrap();
            let k_ref = chol.solve(&pxy.transpose()).transpose();
            let nis_ref = nu.dot(&chol.solve(&nu));
            let bits = |v: &DMatrix<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&k), bits(&k_ref), "K, m = {m}");
            assert_eq!(nis.to_bits(), nis_ref.to_bits(), "NIS, m = {m}");
        }
        let mut py = DMatrix::identity(4, 4);
        py[(2, 2)] = -1.0;
        let failed = kalman_gain(py, &DMatrix::zeros(5, 4), &DVector::zeros(4), 1.5);
        assert!(
            matches!(
                failed,
                Err(EstimateError::NotPositiveDefinite { pivot: 2, .. })
            ),
            "{failed:?}"
        );
    }
}
