//! Sigma-point sets and matrix square roots.

use super::{SigmaSetError, SqrtMethod};
use nalgebra::{DMatrix, DVector};

/// Unit sigma points σ_i (columns, in units of the square root of P) with mean and covariance
/// weights: the points are x + S σ_i with S Sᵀ = P.
#[derive(Clone, Debug)]
pub struct SigmaSet {
    pub points: DMatrix<f64>,
    pub wm: Vec<f64>,
    pub wc: Vec<f64>,
    /// γ of the scaled symmetric set, whose points are 0, +γ e_i, −γ e_i: the sigma points
    /// are then x and x ± γ S_i, with no product by `points` needed.
    pub symmetric_gamma: Option<f64>,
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

    pub fn len(&self) -> usize {
        self.wm.len()
    }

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
