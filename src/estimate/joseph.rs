//! The Joseph-form covariance update P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ for a measurement
//! that selects state components (H row c picks state i_c, R diagonal), from the selection's
//! structure instead of dense products:
//!
//! - A = (I − K H) P⁻ = P⁻ − K P_H, with P_H the rows i_c of P⁻;
//! - A (I − K H)ᵀ + K R Kᵀ = A + Σ_c (r_c K[:, c] − A[:, i_c]) K[:, c]ᵀ, with the columns
//!   A[:, i_c] taken before the sum.
//!
//! That is 2 n² m + n m products (n states, m channels) instead of the 2 n³ + n² m + n m of
//! the dense form, the same quantity to rounding (a duplicated channel is a second term of each sum,
//! as it is a second row of H). The loops are plain IEEE arithmetic (no fused multiply-add;
//! Rust does not contract), so the bits are the same on every processor, which a general
//! matrix product, whose kernel is chosen at run time, does not give.

use super::symmetrize;
use crate::math::avx::avx_dispatch;
use nalgebra::DMatrix;

/// Joseph form P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ for the selection H of `rows`
/// ((measurement row, state index) pairs, R = diag(`r_diag`) indexed by measurement row),
/// symmetrized. P⁻ is taken by value and updated in its own buffer (the caller replaces
/// its estimate's P with the result; no copy).
///
/// ```
/// use muav_validate::estimate::joseph_covariance;
/// use nalgebra::DMatrix;
/// // One state measured with variance 1 from a prior of variance 1: the gain 1/2 halves it.
/// let p = joseph_covariance(DMatrix::from_element(1, 1, 1.0), &DMatrix::from_element(1, 1, 0.5), &[(0, 0)], &[1.0]);
/// assert_eq!(p[(0, 0)], 0.5);
/// ```
pub fn joseph_covariance(
    mut p: DMatrix<f64>,
    k: &DMatrix<f64>,
    rows: &[(usize, usize)],
    r_diag: &[f64],
) -> DMatrix<f64> {
    let n = p.nrows();
    debug_assert!(
        p.is_square() && k.shape() == (n, rows.len()),
        "P n × n, K n × m"
    );
    if n == 0 || rows.is_empty() {
        return symmetrize(p);
    }
    let mut scratch = vec![0.0; (n + 1) * rows.len()];
    joseph_in_place(
        p.as_mut_slice(),
        n,
        k.as_slice(),
        rows,
        r_diag,
        &mut scratch,
    );
    symmetrize(p)
}

avx_dispatch! {
    /// P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ in place (not symmetrized): `p` n × n (n ≥ 1) and
    /// `k` n × m column-major, `rows` the (measurement row, i_c) pairs, `r_diag` the variances
    /// by measurement row, `scratch` (n + 1)·m.
    fn joseph_in_place(
        p: &mut [f64],
        n: usize,
        k: &[f64],
        rows: &[(usize, usize)],
        r_diag: &[f64],
        scratch: &mut [f64],
    ) {
        joseph_kernel(p, n, k, rows, r_diag, scratch)
    }
}

#[inline(always)]
fn joseph_kernel(
    p: &mut [f64],
    n: usize,
    k: &[f64],
    rows: &[(usize, usize)],
    r_diag: &[f64],
    scratch: &mut [f64],
) {
    let m = rows.len();
    let (basis, weights) = scratch.split_at_mut(n * m);
    // A = P − K P_H, column by column: column s gains Σ_c K[:, c] (−P(i_c, s)) (adding the
    // negated product is subtracting it, to the bit).
    for s in 0..n {
        for (w, &(_, i)) in weights.iter_mut().zip(rows) {
            *w = -p[s * n + i];
        }
        add_weighted_columns(&mut p[s * n..(s + 1) * n], k, weights);
    }
    // W = K R − A Hᵀ, n × m column-major: column c is r_c K[:, c] − A[:, i_c].
    for (c, &(row, i)) in rows.iter().enumerate() {
        let r = r_diag[row];
        let (w, kc) = (&mut basis[c * n..(c + 1) * n], &k[c * n..(c + 1) * n]);
        for ((w, kv), a) in w.iter_mut().zip(kc).zip(&p[i * n..(i + 1) * n]) {
            *w = r * *kv - *a;
        }
    }
    // A + W Kᵀ, column by column: column s gains Σ_c W[:, c] K(s, c).
    for s in 0..n {
        for (c, w) in weights.iter_mut().enumerate() {
            *w = k[c * n + s];
        }
        add_weighted_columns(&mut p[s * n..(s + 1) * n], basis, weights);
    }
}

/// column += Σ_c basis[:, c] weights[c] (`basis` column-major with the column's length),
/// each entry summed over c in order; four entries at a time, kept in a register across c.
#[inline(always)]
fn add_weighted_columns(column: &mut [f64], basis: &[f64], weights: &[f64]) {
    let n = column.len();
    let (blocks, rest) = column.as_chunks_mut::<4>();
    for (b, block) in blocks.iter_mut().enumerate() {
        let mut acc = *block;
        for (col, &w) in basis.chunks_exact(n).zip(weights) {
            let x = col.as_chunks::<4>().0[b];
            for t in 0..4 {
                acc[t] += x[t] * w;
            }
        }
        *block = acc;
    }
    let r0 = n - rest.len();
    for (t, a) in rest.iter_mut().enumerate() {
        for (col, &w) in basis.chunks_exact(n).zip(weights) {
            *a += col[r0 + t] * w;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense form, (I − K H) P (I − K H)ᵀ + K R Kᵀ with H and R as matrices.
    fn dense(
        p: &DMatrix<f64>,
        k: &DMatrix<f64>,
        rows: &[(usize, usize)],
        r: &[f64],
    ) -> DMatrix<f64> {
        let n = p.nrows();
        let h = DMatrix::from_fn(rows.len(), n, |c, s| f64::from(u8::from(rows[c].1 == s)));
        let rm = DMatrix::from_fn(rows.len(), rows.len(), |a, b| {
            if a == b {
                r[rows[a].0]
            } else {
                0.0
            }
        });
        let ikh = DMatrix::identity(n, n) - k * &h;
        symmetrize(&ikh * p * ikh.transpose() + k * rm * k.transpose())
    }

    fn random_case(
        uniform: &mut impl FnMut() -> f64,
        n: usize,
        rows: &[(usize, usize)],
    ) -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
        let a = DMatrix::from_fn(n, n, |_, _| uniform());
        let p = &a * a.transpose() + DMatrix::identity(n, n) * 0.1;
        let k = DMatrix::from_fn(n, rows.len(), |_, _| uniform());
        let r: Vec<f64> = (0..rows.len() + 2)
            .map(|_| 0.01 + uniform().abs())
            .collect();
        (p, k, r)
    }

    /// The structured update is the dense formula to rounding (entries within 1e-13 of the
    /// largest: a few hundred operations of rounding 1.1e-16 each, relative to that size) for
    /// the paper's 16 states and 6 channels, a disturbance-aware 24, a duplicated channel
    /// (two sensors on one state), no channel, and measurement rows out of state order.
    #[test]
    fn the_structured_update_is_the_dense_formula() {
        let mut uniform = crate::test_rng::xorshift_uniform(0x9e37_79b9_7f4a_7c15u64);
        let cases: [(usize, Vec<(usize, usize)>); 7] = [
            (16, vec![(0, 0), (1, 1), (2, 2), (3, 5), (4, 6), (5, 7)]),
            (24, vec![(0, 0), (1, 1), (2, 2), (3, 5), (4, 6), (5, 7)]),
            (17, vec![(0, 0), (1, 1), (2, 2), (3, 5), (4, 6), (5, 7)]),
            (16, vec![(0, 2), (1, 2), (2, 7)]),
            (8, vec![]),
            (5, vec![(3, 4), (0, 1), (1, 0)]),
            (7, vec![(0, 6), (1, 3)]),
        ];
        for (n, rows) in cases {
            let (p, k, r) = random_case(&mut uniform, n, &rows);
            let got = joseph_covariance(p.clone(), &k, &rows, &r);
            let want = dense(&p, &k, &rows, &r);
            let size = want.amax();
            let worst = (&got - &want).amax();
            assert!(
                worst <= 1e-13 * size,
                "n = {n}, rows {rows:?}: {worst:e} of {size:e}"
            );
            assert_eq!(got, got.transpose(), "symmetric to the bit");
        }
    }

    /// With the optimal gain K = P Hᵀ (H P Hᵀ + R)⁻¹ (the filters' case, where K R − A Hᵀ
    /// nearly cancels) the update is still the dense formula, and it is P − K H P, the
    /// simple form, to rounding.
    #[test]
    fn with_the_optimal_gain_it_is_the_dense_and_the_simple_form() {
        let mut uniform = crate::test_rng::xorshift_uniform(0x5851_f42d_4c95_7f2du64);
        let rows = vec![(0, 0), (1, 1), (2, 2), (3, 5), (4, 6), (5, 7)];
        let (p, _, r) = random_case(&mut uniform, 16, &rows);
        let h = DMatrix::from_fn(rows.len(), 16, |c, s| f64::from(u8::from(rows[c].1 == s)));
        let rm = DMatrix::from_fn(6, 6, |a, b| if a == b { r[rows[a].0] } else { 0.0 });
        let k = &p * h.transpose() * (&h * &p * h.transpose() + rm).try_inverse().unwrap();
        let got = joseph_covariance(p.clone(), &k, &rows, &r);
        let size = p.amax();
        let dense_gap = (&got - dense(&p, &k, &rows, &r)).amax();
        assert!(dense_gap <= 1e-13 * size, "{dense_gap:e} of {size:e}");
        let simple = symmetrize(&p - &k * &h * &p);
        let simple_gap = (&got - simple).amax();
        assert!(simple_gap <= 1e-12 * size, "{simple_gap:e} of {size:e}");
    }

    /// The AVX entry and the kernel as compiled without it give the same bits (IEEE lanes,
    /// no fused multiply-add either way).
    #[test]
    fn the_avx_path_is_the_plain_kernel_to_the_bit() {
        let mut uniform = crate::test_rng::xorshift_uniform(0x1405_7b7e_f767_814fu64);
        for (n, rows) in [
            (16, vec![(0, 0), (1, 1), (2, 2), (3, 5), (4, 6), (5, 7)]),
            (17, vec![(0, 3), (1, 3)]),
        ] {
            let (p, k, r) = random_case(&mut uniform, n, &rows);
            let mut scratch = vec![0.0; (n + 1) * rows.len()];
            let mut dispatched = p.clone();
            joseph_in_place(
                dispatched.as_mut_slice(),
                n,
                k.as_slice(),
                &rows,
                &r,
                &mut scratch,
            );
            let mut plain = p.clone();
            joseph_kernel(
                plain.as_mut_slice(),
                n,
                k.as_slice(),
                &rows,
                &r,
                &mut scratch,
            );
            let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&dispatched), bits(&plain), "n = {n}");
        }
    }

    /// The comparison can fail: the update without its K R Kᵀ term (the gain's noise left
    /// out), or with one channel's state index off by one, is not the dense formula.
    #[test]
    fn a_dropped_noise_term_or_a_wrong_index_is_caught() {
        let mut uniform = crate::test_rng::xorshift_uniform(0x2545_f491_4f6c_dd1du64);
        let rows = vec![(0, 0), (1, 1), (2, 2), (3, 5), (4, 6), (5, 7)];
        let (p, k, r) = random_case(&mut uniform, 16, &rows);
        let want = dense(&p, &k, &rows, &r);
        let tolerance = 1e-13 * want.amax();
        let no_noise = joseph_covariance(p.clone(), &k, &rows, &vec![0.0; r.len()]);
        assert!((&no_noise - &want).amax() > 1e3 * tolerance);
        let mut shifted = rows.clone();
        shifted[3].1 = 4;
        let wrong_index = joseph_covariance(p.clone(), &k, &shifted, &r);
        assert!((&wrong_index - &want).amax() > 1e3 * tolerance);
    }
}
