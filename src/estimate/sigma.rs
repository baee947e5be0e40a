//! Sigma-point sets and matrix square roots.

use super::{SigmaSetError, SqrtMethod};
use crate::math::avx::avx_dispatch;
use nalgebra::{DMatrix, DVector};

/// Unit sigma points σ_i (columns, in units of the square root of P) with mean and covariance
/// weights: the points are x + S σ_i with S Sᵀ = P.
#[derive(Clone, Debug)]
pub struct SigmaSet {
    /// Unit sigma points σ_i, one column per point (n × points).
    pub points: DMatrix<f64>,
    /// Mean weights, one per point.
    pub wm: Vec<f64>,
    /// Covariance weights, one per point.
    pub wc: Vec<f64>,
    /// γ of the scaled symmetric set, whose points are 0, +γ e_i, −γ e_i: the sigma points
    /// are then x and x ± γ S_i, with no product by `points` needed.
    pub symmetric_gamma: Option<f64>,
}

avx_dispatch! {
    /// The symmetric set's offset points from x and the columns of S (column-major, n × n):
    /// column j of `plus` is x + γ S_j and of `minus` x − γ S_j, entry by entry as d = γ S(r, j),
    /// x(r) + d and x(r) − d. Compiled for AVX when the processor has it (the same operations per
    /// entry, IEEE lane by lane, so the same bits either way).
    pub fn symmetric_points(x: &[f64], s: &[f64], gamma: f64, plus: &mut [f64], minus: &mut [f64]) {
        symmetric_points_with(x, s, gamma, plus, minus)
    }
}

#[inline(always)]
fn symmetric_points_with(x: &[f64], s: &[f64], gamma: f64, plus: &mut [f64], minus: &mut [f64]) {
    let n = x.len();
    let columns = s.chunks_exact(n).zip(plus.chunks_exact_mut(n));
    for ((sj, pj), mj) in columns.zip(minus.chunks_exact_mut(n)) {
        // Equal lengths, so the loop below has no bounds checks and vectorizes.
        let (sj, pj, mj) = (&sj[..n], &mut pj[..n], &mut mj[..n]);
        for r in 0..n {
            let d = gamma * sj[r];
            pj[r] = x[r] + d;
            mj[r] = x[r] - d;
        }
    }
}

avx_dispatch! {
    /// Lower Cholesky factor of the n × n column-major matrix `a` in place: on entry its lower
    /// triangle (i ≥ k at k n + i) holds A's, on return L's; the strict upper triangle is neither
    /// read nor written. Column by column (left-looking), each entry with nalgebra's
    /// `Cholesky::new` operations in its order, A(i, j) − Σₖ L(i, k) L(j, k) over k ascending, then
    /// ÷ L(j, j), or √ on the diagonal: so L is nalgebra's factor to the bit. A column's entries
    /// are independent sums, so they run in vector lanes (AVX when the processor has it). Err: the
    /// first non-positive (or NaN) pivot, where nalgebra returns None.
    pub fn cholesky_lower_in_place(a: &mut [f64], n: usize) -> Result<(), usize> {
        cholesky_lower_with(a, n)
    }
}

#[inline(always)]
fn cholesky_lower_with(a: &mut [f64], n: usize) -> Result<(), usize> {
    /// Entries of a column summed together, one vector register.
    const ROWS: usize = 4;
    let a = &mut a[..n * n];
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let (head, below) = rest[..n].split_at_mut(j + 1);
        let mut diag = head[j];
        for l_k in done.chunks_exact(n) {
            let v = l_k[j];
            diag -= v * v;
        }
        if diag.is_nan() || diag <= 0.0 {
            return Err(j);
        }
        let ljj = diag.sqrt();
        head[j] = ljj;
        // Four rows at a time, each sum held in a register over k.
        let mut blocks = below.chunks_exact_mut(ROWS);
        let mut i0 = j + 1;
        for block in &mut blocks {
            let mut acc: [f64; ROWS] = (&*block).try_into().expect("a block of ROWS");
            for l_k in done.chunks_exact(n) {
                let ljk = l_k[j];
                let lik: [f64; ROWS] = l_k[i0..i0 + ROWS].try_into().expect("ROWS rows");
                // Index loops over the fixed size unroll into vector operations.
                for t in 0..ROWS {
                    acc[t] -= lik[t] * ljk;
                }
            }
            for t in 0..ROWS {
                block[t] = acc[t] / ljj;
            }
            i0 += ROWS;
        }
        for (t, v) in blocks.into_remainder().iter_mut().enumerate() {
            let mut acc = *v;
            for l_k in done.chunks_exact(n) {
                acc -= l_k[i0 + t] * l_k[j];
            }
            *v = acc / ljj;
        }
    }
    Ok(())
}

impl SigmaSet {
    /// Scaled symmetric set (paper eq. 35): 2n + 1 points x, x ± √(n+λ) S_i, λ = α²(n+κ) − n,
    /// W₀ᵐ = λ/(n+λ), W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(n+λ)).
    pub fn scaled_symmetric(
        n: usize,
        alpha: f64,
        beta: f64,
        kappa: f64,
    ) -> Result<Self, SigmaSetError> {
        let nf = n as f64;
        let lambda = alpha * alpha * (nf + kappa) - nf;
        if (nf + lambda).is_nan() || nf + lambda <= 0.0 {
            return Err(SigmaSetError::Spread {
                n_plus_lambda: nf + lambda,
                alpha,
                kappa,
            });
        }
        let gamma = (nf + lambda).sqrt();
        let mut points = DMatrix::zeros(n, 2 * n + 1);
        for i in 0..n {
            points[(i, 1 + i)] = gamma;
            points[(i, 1 + n + i)] = -gamma;
        }
        let wi = 1.0 / (2.0 * (nf + lambda));
        let mut wm = vec![wi; 2 * n + 1];
        let mut wc = wm.clone();
        wm[0] = lambda / (nf + lambda);
        wc[0] = wm[0] + 1.0 - alpha * alpha + beta;
        Ok(Self {
            points,
            wm,
            wc,
            symmetric_gamma: Some(gamma),
        })
    }

    /// Spherical simplex set (Julier 2003): n + 2 points, W₀ free in [0, 1),
    /// Wᵢ = (1 − W₀)/(n + 1), built dimension by dimension so that every point but the centre
    /// lies on a sphere; mean and covariance are matched exactly.
    pub fn spherical_simplex(n: usize, w0: f64) -> Result<Self, SigmaSetError> {
        if !(0.0..1.0).contains(&w0) {
            return Err(SigmaSetError::SimplexWeight(w0));
        }
        let w = (1.0 - w0) / (n as f64 + 1.0);
        let mut points = DMatrix::zeros(n, n + 2);
        // j = 1
        points[(0, 1)] = -1.0 / (2.0 * w).sqrt();
        points[(0, 2)] = 1.0 / (2.0 * w).sqrt();
        for j in 2..=n {
            let jf = j as f64;
            let c = 1.0 / (jf * (jf + 1.0) * w).sqrt();
            for i in 1..=j {
                points[(j - 1, i)] = -c;
            }
            points[(j - 1, j + 1)] = jf * c;
        }
        let mut wm = vec![w; n + 2];
        wm[0] = w0;
        let wc = wm.clone();
        Ok(Self {
            points,
            wm,
            wc,
            symmetric_gamma: None,
        })
    }

    /// Number of sigma points.
    pub fn len(&self) -> usize {
        self.wm.len()
    }

    /// Whether the set has no points.
    pub fn is_empty(&self) -> bool {
        self.wm.is_empty()
    }
}

/// A square root S of the symmetric positive definite P (S Sᵀ = P); Err(pivot) if P is not
/// positive definite.
pub fn matrix_sqrt(p: &DMatrix<f64>, method: SqrtMethod) -> Result<DMatrix<f64>, usize> {
    match method {
        SqrtMethod::Cholesky => p
            .clone()
            .cholesky()
            .map(|c| c.l())
            .ok_or_else(|| first_bad_pivot(p)),
        SqrtMethod::Svd => {
            // For a symmetric positive semidefinite P the SVD is its eigendecomposition,
            // P = U Σ Uᵀ; computing it as such keeps U and V identical where singular values
            // repeat. An eigenvalue below −1e-12 max(Σ) means P is indefinite.
            let eig = p.clone().symmetric_eigen();
            let top = eig.eigenvalues.amax();
            if !top.is_finite() {
                return Err(0);
            }
            if let Some(i) = eig
                .eigenvalues
                .iter()
                .position(|l| *l < -1e-12 * top || !l.is_finite())
            {
                return Err(i);
            }
            let s = DVector::from_iterator(
                eig.eigenvalues.len(),
                eig.eigenvalues.iter().map(|v| v.max(0.0).sqrt()),
            );
            Ok(&eig.eigenvectors * DMatrix::from_diagonal(&s))
        }
    }
}

fn first_bad_pivot(p: &DMatrix<f64>) -> usize {
    // Leading principal minor that fails.
    for k in 1..=p.nrows() {
        if p.view((0, 0), (k, k)).into_owned().cholesky().is_none() {
            return k - 1;
        }
    }
    0
}

/// Rank-1 Cholesky update (sign > 0) or downdate (sign < 0) of the lower factor L in place:
/// L Lᵀ ← L Lᵀ + sign · v vᵀ. Err(pivot) if a downdate would lose definiteness.
pub fn cholesky_rank1(l: &mut DMatrix<f64>, v: &mut [f64], sign: f64) -> Result<(), usize> {
    let n = l.nrows();
    for k in 0..n {
        let lkk = l[(k, k)];
        let r2 = lkk * lkk + sign * v[k] * v[k];
        if r2.is_nan() || r2 <= 0.0 {
            return Err(k);
        }
        let r = r2.sqrt();
        let c = r / lkk;
        let s = v[k] / lkk;
        l[(k, k)] = r;
        for i in k + 1..n {
            l[(i, k)] = (l[(i, k)] + sign * s * v[i]) / c;
            v[i] = c * v[i] - s * l[(i, k)];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moments(set: &SigmaSet) -> (DVector<f64>, DMatrix<f64>) {
        let n = set.points.nrows();
        let mut mean = DVector::zeros(n);
        for (i, w) in set.wm.iter().enumerate() {
            mean += set.points.column(i) * *w;
        }
        let mut cov = DMatrix::zeros(n, n);
        for (i, w) in set.wc.iter().enumerate() {
            let d = set.points.column(i) - &mean;
            cov += &d * d.transpose() * *w;
        }
        (mean, cov)
    }

    /// The column-wise factor is nalgebra's Cholesky factor to the bit (sizes with and without
    /// a remainder past the vector width), leaves the strict upper triangle alone, and reports
    /// the first failing pivot.
    #[test]
    fn cholesky_lower_in_place_is_nalgebras_factor_to_the_bit() {
        for n in [28, 16, 7, 1] {
            let b = DMatrix::from_fn(n, n, |i, j| (((i * 7 + j * 3) % 11) as f64 - 5.0) * 1e-3);
            let p = &b * b.transpose() + DMatrix::<f64>::identity(n, n) * 1e-4;
            let expected = p.clone().cholesky().unwrap().l();
            let mut a = p.clone();
            for j in 1..n {
                for i in 0..j {
                    a[(i, j)] = 7.0; // not read, not written
                }
            }
            cholesky_lower_in_place(a.as_mut_slice(), n).unwrap();
            for j in 0..n {
                for i in 0..n {
                    let want = if i >= j { expected[(i, j)] } else { 7.0 };
                    assert_eq!(a[(i, j)].to_bits(), want.to_bits(), "n = {n}, ({i}, {j})");
                }
            }
            if n > 3 {
                let mut indefinite = p.clone();
                indefinite[(3, 3)] = -1.0;
                assert_eq!(
                    cholesky_lower_in_place(indefinite.as_mut_slice(), n),
                    Err(3)
                );
                indefinite[(3, 3)] = f64::NAN;
                assert_eq!(
                    cholesky_lower_in_place(indefinite.as_mut_slice(), n),
                    Err(3)
                );
            }
        }
    }

    /// The offset points are x ± γ S_j entry by entry, to the bit (sizes with and without a
    /// remainder past the vector width), and the symmetric set's points γ e_i agree with them.
    #[test]
    fn symmetric_points_are_the_plain_loop_to_the_bit() {
        for n in [16, 7, 28, 1] {
            let value = |i: usize| ((i as f64) * 0.917).sin() * (1.0 + (i % 3) as f64);
            let x: Vec<f64> = (0..n).map(value).collect();
            let s: Vec<f64> = (0..n * n).map(|i| value(i + 500) * 1e-2).collect();
            let gamma = (n as f64 + 0.5).sqrt();
            let (mut plus, mut minus) = (vec![0.0; n * n], vec![0.0; n * n]);
            symmetric_points(&x, &s, gamma, &mut plus, &mut minus);
            for j in 0..n {
                for r in 0..n {
                    let d = gamma * s[j * n + r];
                    assert_eq!((x[r] + d).to_bits(), plus[j * n + r].to_bits(), "n = {n}");
                    assert_eq!((x[r] - d).to_bits(), minus[j * n + r].to_bits(), "n = {n}");
                }
            }
        }
    }

    /// Both sets reproduce zero mean and identity covariance (the β term of the scaled set
    /// only adds to W₀ᶜ, whose point is the mean itself).
    #[test]
    fn sigma_sets_match_the_first_two_moments() {
        for set in [
            SigmaSet::scaled_symmetric(16, 1.0, 2.0, 0.0).unwrap(),
            SigmaSet::scaled_symmetric(16, 0.5, 2.0, 1.0).unwrap(),
            SigmaSet::spherical_simplex(16, 0.0).unwrap(),
            SigmaSet::spherical_simplex(16, 0.3).unwrap(),
        ] {
            let (mean, cov) = moments(&set);
            assert!((set.wm.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            assert!(mean.amax() < 1e-12, "mean {mean}");
            assert!((cov - DMatrix::<f64>::identity(16, 16)).amax() < 1e-12);
        }
        assert_eq!(SigmaSet::spherical_simplex(16, 0.0).unwrap().len(), 18);
        assert_eq!(
            SigmaSet::scaled_symmetric(16, 1.0, 2.0, 0.0).unwrap().len(),
            33
        );
    }

    #[test]
    fn square_roots_reproduce_the_matrix_and_refuse_indefinite_ones() {
        let a = DMatrix::from_fn(5, 5, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let p = &a * a.transpose() + DMatrix::<f64>::identity(5, 5) * 0.1;
        for m in [SqrtMethod::Cholesky, SqrtMethod::Svd] {
            let s = matrix_sqrt(&p, m).unwrap();
            assert!((&s * s.transpose() - &p).amax() < 1e-12);
        }
        let mut bad = p.clone();
        bad[(2, 2)] = -1.0;
        assert!(matrix_sqrt(&bad, SqrtMethod::Cholesky).is_err());
        assert!(matrix_sqrt(&bad, SqrtMethod::Svd).is_err());
    }

    #[test]
    fn rank1_update_and_downdate_match_the_direct_factor() {
        let a = DMatrix::from_fn(4, 4, |i, j| ((i * 5 + j * 2) % 7) as f64 / 3.0);
        let p = &a * a.transpose() + DMatrix::<f64>::identity(4, 4);
        let v = [0.3, -0.2, 0.5, 0.1];
        let mut l = p.clone().cholesky().unwrap().l();
        let mut w = v;
        cholesky_rank1(&mut l, &mut w, 1.0).unwrap();
        let vv = DVector::from_column_slice(&v);
        assert!((&l * l.transpose() - (&p + &vv * vv.transpose())).amax() < 1e-12);
        let mut w = v;
        cholesky_rank1(&mut l, &mut w, -1.0).unwrap();
        assert!((&l * l.transpose() - &p).amax() < 1e-12);
        // Downdating by more than P holds fails.
        let mut w = [10.0, 0.0, 0.0, 0.0];
        assert!(cholesky_rank1(&mut l, &mut w, -1.0).is_err());
    }
}
