//! Weighted least squares on the stacked regressor: the full fit over the identifiable
//! subspace (the base parameters, from the singular values and a column-pivoted QR), fits of
//! a few parameters, and standard errors.
//!
//! Rows are weighted per generalized coordinate by the inverse of the coordinate's scale (the
//! RMS over the samples of its terms), so that forces, moments and joint torques count alike.
//! Standard errors are the heteroskedasticity-robust sandwich (HC0) with one block per sample:
//! the rows of one sample share its errors (a noisy attitude enters every row), the samples
//! do not, and no noise model is assumed beyond that.

use super::excitation::Sample;
use crate::model::regressor::Regressor;
use nalgebra::{DMatrix, DVector};

/// The weighted, stacked regressor of a set of samples.
#[derive(Clone, Debug)]
pub struct Stack {
    /// W Y, (samples × nq) × P.
    pub a: DMatrix<f64>,
    /// W b.
    pub b: DVector<f64>,
    /// Rows per sample (nq).
    pub rows_per_sample: usize,
}

/// The regressor rows of every sample, unweighted: (Y, b) stacked.
pub fn stack_rows(regressor: &Regressor, samples: &[Sample]) -> (DMatrix<f64>, DVector<f64>) {
    let nq = regressor.layout().nq();
    let np = regressor.parameter_count();
    let mut data = regressor.data();
    let mut a = DMatrix::zeros(samples.len() * nq, np);
    let mut b = DVector::zeros(samples.len() * nq);
    let (mut y, mut bs) = (vec![0.0; nq * np], vec![0.0; nq]);
    for (s, sample) in samples.iter().enumerate() {
        regressor.rows(
            &sample.state,
            &sample.accelerations,
            &sample.inputs,
            &mut data,
            &mut y,
            &mut bs,
        );
        for i in 0..nq {
            for j in 0..np {
                a[(s * nq + i, j)] = y[i * np + j];
            }
            b[s * nq + i] = bs[i];
        }
    }
    (a, b)
}

/// Per coordinate, the RMS over the samples of |Y π|² + |b|² (both sides of its equation):
/// the weights are their inverses.
pub fn coordinate_scales(a: &DMatrix<f64>, b: &DVector<f64>, pi: &[f64], nq: usize) -> Vec<f64> {
    let lhs = a * DVector::from_column_slice(pi);
    let samples = (b.len() / nq).max(1);
    (0..nq)
        .map(|i| {
            let s: f64 = (0..samples)
                .map(|k| lhs[k * nq + i].powi(2) + b[k * nq + i].powi(2))
                .sum();
            (s / samples as f64).sqrt().max(f64::MIN_POSITIVE)
        })
        .collect()
}

impl Stack {
    /// The weighted stack of rows (a, b) with per-coordinate `scales`.
    pub fn weighted(mut a: DMatrix<f64>, mut b: DVector<f64>, scales: &[f64]) -> Self {
        let nq = scales.len();
        for r in 0..a.nrows() {
            let w = 1.0 / scales[r % nq];
            a.row_mut(r).scale_mut(w);
            b[r] *= w;
        }
        Self {
            a,
            b,
            rows_per_sample: nq,
        }
    }

    /// W (Y π − b).
    pub fn residual(&self, pi: &[f64]) -> DVector<f64> {
        &self.a * DVector::from_column_slice(pi) - &self.b
    }

    /// The residual's RMS per row (dimensionless: a fraction of the equations' scale).
    pub fn rms(&self, pi: &[f64]) -> f64 {
        let r = self.residual(pi);
        (r.norm_squared() / r.len().max(1) as f64).sqrt()
    }
}

/// The least-squares δ minimizing |J δ + r| (SVD, singular values below 1e-12 of the largest
/// dropped) and its sandwich covariance with one block of `block` rows per sample, evaluated
/// at the residual after the step.
pub fn least_squares(
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    block: usize,
) -> (DVector<f64>, DMatrix<f64>) {
    let scale = DVector::from_iterator(
        j.ncols(),
        j.column_iter().map(|c| c.norm().max(f64::MIN_POSITIVE)),
    );
    let mut js = j.clone();
    for (k, mut c) in js.column_iter_mut().enumerate() {
        c /= scale[k];
    }
    let svd = js.clone().svd(true, true);
    let tol = 1e-12 * svd.singular_values.max();
    let ds = svd
        .solve(&(-r), tol)
        .unwrap_or_else(|_| DVector::zeros(j.ncols()));
    let after = r + &js * &ds;
    let cov_s = sandwich(&js, &after, block, tol);
    let delta = ds.component_div(&scale);
    let cov = DMatrix::from_fn(j.ncols(), j.ncols(), |a, b| {
        cov_s[(a, b)] / (scale[a] * scale[b])
    });
    (delta, cov)
}

/// (JᵀJ)⁺ (Σ_s J_sᵀ r_s r_sᵀ J_s) (JᵀJ)⁺, blocks of `block` rows.
pub fn sandwich(j: &DMatrix<f64>, r: &DVector<f64>, block: usize, tol: f64) -> DMatrix<f64> {
    let n = j.ncols();
    let gram = j.transpose() * j;
    let bread = gram
        .pseudo_inverse(tol * tol)
        .unwrap_or_else(|_| DMatrix::zeros(n, n));
    let mut meat = DMatrix::zeros(n, n);
    let mut g = DVector::zeros(n);
    for s in 0..r.len() / block.max(1) {
        let rows = j.rows(s * block, block);
        g.gemv_tr(1.0, &rows, &r.rows(s * block, block), 0.0);
        meat.ger(1.0, &g, &g, 1.0);
    }
    &bread * meat * &bread
}

/// The full fit: π over its identifiable subspace, from `prior` (the model's π) by the
/// minimum-norm correction in column-scaled coordinates.
#[derive(Clone, Debug)]
pub struct FullFit {
    /// Numerical rank of the stacked regressor (the number of base parameters).
    pub rank: usize,
    /// Singular values of the column-scaled regressor, largest first.
    pub singular_values: Vec<f64>,
    /// σ_max / σ_rank of the column-scaled regressor.
    pub condition_number: f64,
    /// Per standard parameter: whether it is identifiable on its own (its unit vector lies in
    /// the row space), whether its column is excited at all.
    pub individually_identifiable: Vec<bool>,
    /// Per standard parameter: whether the excitation touches it (a nonzero column).
    pub excited: Vec<bool>,
    /// The fitted π.
    pub estimate: Vec<f64>,
    /// Its sandwich covariance (meaningful on the identifiable subspace).
    pub covariance: DMatrix<f64>,
    /// The residual RMS after the fit.
    pub rms: f64,
    /// The column scales used.
    pub column_scale: Vec<f64>,
}

/// Singular values below this fraction of the largest count as zero: exact dependencies of the
/// regressor leave ~1e-14; the weakest excited direction of these flights is above 1e-6.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// The full fit of `stack` from `prior`.
pub fn full_fit(stack: &Stack, prior: &[f64]) -> FullFit {
    let np = stack.a.ncols();
    let col: Vec<f64> = stack.a.column_iter().map(|c| c.norm()).collect();
    let biggest = col.iter().cloned().fold(0.0f64, f64::max);
    let excited: Vec<bool> = col.iter().map(|c| *c > 1e-12 * biggest).collect();
    let column_scale: Vec<f64> = col
        .iter()
        .zip(&excited)
        .map(|(c, e)| if *e { *c } else { 1.0 })
        .collect();
    let mut a = stack.a.clone();
    for (k, mut c) in a.column_iter_mut().enumerate() {
        c /= column_scale[k];
    }
    let r0 = stack.residual(prior);
    // QR first: the SVD of the small triangular factor, not of the tall stack.
    let qr = a.clone().qr();
    let rt = qr.r();
    let mut qtr = -r0.clone();
    qr.q_tr_mul(&mut qtr);
    let svd = rt.svd(true, true);
    let sv: Vec<f64> = svd.singular_values.iter().cloned().collect();
    let smax = sv.iter().cloned().fold(0.0f64, f64::max);
    let tol = RANK_TOLERANCE * smax;
    let rank = sv.iter().filter(|s| **s > tol).count();
    let smin = sv
        .iter()
        .cloned()
        .filter(|s| *s > tol)
        .fold(f64::INFINITY, f64::min);
    let ds = svd
        .solve(&qtr.rows(0, np).into_owned(), tol)
        .unwrap_or_else(|_| DVector::zeros(np));
    // Null space: the right singular vectors of the dropped singular values.
    let vt = svd.v_t.clone().unwrap_or_else(|| DMatrix::identity(np, np));
    let individually_identifiable = (0..np)
        .map(|i| {
            excited[i]
                && (0..np)
                    .filter(|&k| sv[k] <= tol)
                    .map(|k| vt[(k, i)].powi(2))
                    .sum::<f64>()
                    .sqrt()
                    < 1e-6
        })
        .collect();
    let after = &r0 + &a * &ds;
    let cov_s = sandwich(&a, &after, stack.rows_per_sample, tol);
    let estimate: Vec<f64> = (0..np)
        .map(|i| prior[i] + ds[i] / column_scale[i])
        .collect();
    let covariance = DMatrix::from_fn(np, np, |i, j| {
        cov_s[(i, j)] / (column_scale[i] * column_scale[j])
    });
    FullFit {
        rank,
        condition_number: smax / smin,
        singular_values: sv,
        individually_identifiable,
        excited,
        rms: stack.rms(&estimate),
        estimate,
        covariance,
        column_scale,
    }
}

/// An orthonormal basis of the column space of `a` (its columns scaled to unit norm first, the
/// singular values below [`RANK_TOLERANCE`] of the largest dropped).
pub fn range_basis(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut s = a.clone();
    for mut c in s.column_iter_mut() {
        let n = c.norm();
        if n > 0.0 {
            c /= n;
        }
    }
    let qr = s.qr();
    let svd = qr.r().svd(true, false);
    let smax = svd.singular_values.max();
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&k| svd.singular_values[k] > RANK_TOLERANCE * smax)
        .collect();
    let u = svd
        .u
        .unwrap_or_else(|| DMatrix::identity(a.ncols(), a.ncols()));
    let q = qr.q();
    let mut basis = DMatrix::zeros(a.nrows(), keep.len());
    for (c, &k) in keep.iter().enumerate() {
        basis.set_column(c, &(&q * u.column(k)));
    }
    basis
}

/// One base parameter: a standard parameter plus the combination of the dependent ones it
/// absorbs (column-pivoted QR: the first `rank` pivots are the base columns, each dependent
/// column a combination of them, β = R₁₁⁻¹ R₁₂ unscaled).
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParameter {
    /// The standard parameter the combination is named after.
    pub lead: usize,
    /// (standard parameter, coefficient) of the dependent parameters it absorbs.
    pub absorbs: Vec<(usize, f64)>,
}

/// The base parameters of `stack` (of rank `rank`, column scales `scale`).
pub fn base_parameters(
    stack: &Stack,
    rank: usize,
    scale: &[f64],
    excited: &[bool],
) -> Vec<BaseParameter> {
    let np = stack.a.ncols();
    let mut a = stack.a.clone();
    for (k, mut c) in a.column_iter_mut().enumerate() {
        c /= scale[k];
    }
    let qr = a.col_piv_qr();
    let r = qr.r();
    // The columns' order in A P: the permutation applied to a row of their indices.
    let mut idx = DMatrix::from_fn(1, np, |_, k| k as f64);
    qr.p().permute_columns(&mut idx);
    let order: Vec<usize> = idx.iter().map(|&i| i as usize).collect();
    let rank = rank.min(np);
    let r11 = r.view((0, 0), (rank, rank)).into_owned();
    let r12 = r.view((0, rank), (rank, np - rank)).into_owned();
    let beta = r11
        .solve_upper_triangular(&r12)
        .unwrap_or_else(|| DMatrix::zeros(rank, np - rank));
    (0..rank)
        .map(|i| {
            let lead = order[i];
            let absorbs = (0..np - rank)
                .filter_map(|j| {
                    let dep = order[rank + j];
                    let coef = beta[(i, j)] * scale[lead] / scale[dep];
                    (excited[dep] && beta[(i, j)].abs() > 1e-8).then_some((dep, coef))
                })
                .collect();
            BaseParameter { lead, absorbs }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known solution: y = 2 x₀ − x₁ on a grid, a third column equal to the first; the
    /// full fit finds rank 2, the sum of the collinear pair, neither alone.
    #[test]
    fn the_full_fit_finds_the_rank_and_the_collinear_pair() {
        let n = 40;
        let mut a = DMatrix::zeros(n, 3);
        let mut b = DVector::zeros(n);
        for k in 0..n {
            let (x0, x1) = ((k as f64 * 0.37).sin(), (k as f64 * 0.11).cos());
            a[(k, 0)] = x0;
            a[(k, 1)] = x1;
            a[(k, 2)] = x0;
            b[k] = 2.0 * x0 - x1;
        }
        let stack = Stack {
            a,
            b,
            rows_per_sample: 1,
        };
        let fit = full_fit(&stack, &[0.0, 0.0, 0.0]);
        assert_eq!(fit.rank, 2);
        assert_eq!(fit.individually_identifiable, vec![false, true, false]);
        assert!((fit.estimate[0] + fit.estimate[2] - 2.0).abs() < 1e-12);
        assert!((fit.estimate[1] + 1.0).abs() < 1e-12);
        assert!(fit.rms < 1e-12);
        let base = base_parameters(&stack, fit.rank, &fit.column_scale, &fit.excited);
        assert_eq!(base.len(), 2);
        let pair = base.iter().find(|p| p.lead == 0 || p.lead == 2).unwrap();
        assert_eq!(pair.absorbs.len(), 1);
        assert!((pair.absorbs[0].1 - 1.0).abs() < 1e-12, "{pair:?}");
    }

    /// The sandwich standard error of a mean of independent unit-variance samples is 1/√n.
    #[test]
    fn the_sandwich_error_of_a_mean_is_the_standard_error() {
        let n = 4000;
        let j = DMatrix::from_element(n, 1, 1.0);
        // A deterministic ±1 sequence: the residual about its mean has variance 1.
        let r = DVector::from_fn(n, |k, _| if (k * 7919) % 13 < 6 { 1.0 } else { -1.0 });
        let mean = r.mean();
        let (delta, cov) = least_squares(&j, &r, 1);
        assert!((delta[0] + mean).abs() < 1e-12);
        let expect = (1.0 - mean * mean) / n as f64;
        assert!(
            (cov[(0, 0)] / expect - 1.0).abs() < 1e-9,
            "{} vs {expect}",
            cov[(0, 0)]
        );
    }
}
