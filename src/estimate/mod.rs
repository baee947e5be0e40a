//! State estimation from position, yaw and joint measurements (paper section 4).
//!
//! Filters are small types behind one trait, [`Estimator`]: the estimate goes in and comes
//! out. Every filter predicts through the same discretized analytic model (RK4 over the
//! estimator period with the input held, paper eq. 33) and measures through the same linear
//! y = H x + v (eq. 34, H selects X, Y, Z, ψ, q). A dropped measurement channel (NaN) is left
//! out of that update. Covariance updates use the Joseph form
//! P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ, which for this linear H equals the paper's eq. (46)
//! P = P⁻ − K P_y Kᵀ (the sigma points reproduce P⁻ exactly, so P_y = H P⁻ Hᵀ + R) but keeps P
//! symmetric positive semidefinite under rounding.

pub mod ekf;
pub mod sensors;
pub mod sigma;
pub mod srukf;
pub mod ukf;

use crate::integrate::Rk4;
use crate::model::{Model, ModelData, ModelError};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A state estimate: mean and covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub x: DVector<f64>,
    pub p: DMatrix<f64>,
}

/// What one measurement update saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateInfo {
    /// Normalized innovation squared νᵀ P_y⁻¹ ν.
    pub nis: f64,
    /// Channels used (its chi-square degrees of freedom).
    pub channels: usize,
}

/// Why a filter step failed, with the step's time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error("t = {time:.4} s: {what} is not positive definite (pivot {pivot}): the covariance lost definiteness")]
    NotPositiveDefinite {
        time: f64,
        what: &'static str,
        pivot: usize,
    },
    #[error("t = {time:.4} s: the {what} decomposition failed")]
    Decomposition { time: f64, what: &'static str },
    #[error("t = {time:.4} s: process model: {source}")]
    Model { time: f64, source: ModelError },
    #[error("t = {time:.4} s: the estimate became non-finite")]
    NonFinite { time: f64 },
    #[error("{0}")]
    Config(String),
}

/// A state estimator.
pub trait Estimator {
    /// Short name for reports ("ukf-cholesky", "ekf", …).
    fn name(&self) -> &'static str;
    /// Propagates the estimate over one estimator period with `inputs` held; `time` is the end
    /// of the period (for messages).
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError>;
    /// Corrects with measurement `y` (NaN entries are dropped channels).
    fn update(
        &mut self,
        estimate: Estimate,
        y: &[f64],
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError>;
}

/// Which filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Scaled symmetric UKF, 2n + 1 points (the paper's).
    Ukf,
    /// Spherical-simplex UKF, n + 2 points.
    UkfSimplex,
    /// Square-root UKF (Cholesky factor propagated by QR and rank-1 updates).
    SrUkf,
    /// Extended Kalman filter with exact Jacobians of the discretized model (AD).
    Ekf,
}

/// Matrix square root used for the sigma points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SqrtMethod {
    /// Lower Cholesky factor L, P = L Lᵀ (columns of L).
    Cholesky,
    /// U Σ^{1/2} from the SVD P = U Σ Uᵀ (the paper's).
    Svd,
}

/// Filter settings.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorConfig {
    pub kind: EstimatorKind,
    pub sqrt: SqrtMethod,
    /// Scaled unscented transform: λ = α²(n + κ) − n, β for the prior's kurtosis.
    pub alpha: f64,
    pub beta: f64,
    pub kappa: f64,
    /// Spherical simplex: weight of the central point, 0 ≤ W₀ < 1.
    pub simplex_w0: f64,
    /// Q* diagonal (per estimator step), nx values.
    pub process_noise: Vec<f64>,
    /// R* diagonal, ny values.
    pub measurement_noise: Vec<f64>,
    /// Estimator period (s).
    pub dt: f64,
}

/// The paper's Q* (section 5): 1e-5 on the three linear velocities, 1e-6 on the attitude and
/// joint rates, 0 elsewhere.
pub fn paper_process_noise(nx: usize) -> Vec<f64> {
    let nq = nx / 2;
    (0..nx)
        .map(|i| match i {
            i if i < nq => 0.0,
            i if i < nq + 3 => 1e-5,
            _ => 1e-6,
        })
        .collect()
}

/// The paper's R*: 1e-3 for X, Y, Z, ψ and 1e-4 for each joint.
pub fn paper_measurement_noise(ny: usize) -> Vec<f64> {
    (0..ny).map(|i| if i < 4 { 1e-3 } else { 1e-4 }).collect()
}

/// The discretized process model: RK4 over one estimator period with the input held.
#[derive(Clone, Debug)]
pub struct ProcessModel {
    pub model: Model,
    data: ModelData<f64>,
    rk: Rk4,
    pub dt: f64,
}

impl ProcessModel {
    pub fn new(model: &Model, dt: f64) -> Self {
        Self {
            model: model.clone(),
            data: model.data(),
            rk: Rk4::new(model.layout().nx()),
            dt,
        }
    }

    /// x ← F(x, u) in place.
    pub fn propagate(
        &mut self,
        x: &mut [f64],
        inputs: &[f64],
        time: f64,
    ) -> Result<(), EstimateError> {
        self.rk
            .step(&self.model, &mut self.data, x, inputs, self.dt)
            .map_err(|source| EstimateError::Model { time, source })
    }
}

/// The measured channels (indices into x) and the available rows of a measurement.
pub fn available_rows(measured: &[usize], y: &[f64]) -> Vec<(usize, usize)> {
    measured
        .iter()
        .enumerate()
        .filter(|(r, _)| y[*r].is_finite())
        .map(|(r, &i)| (r, i))
        .collect()
}

/// Kalman update for the linear measurement with the available rows (r, state index):
/// K = P⁻ Hᵀ P_y⁻¹, P_y = H P⁻ Hᵀ + R, Joseph-form covariance. Returns the NIS.
pub fn linear_update(
    estimate: &mut Estimate,
    rows: &[(usize, usize)],
    y: &[f64],
    r_diag: &[f64],
    time: f64,
) -> Result<UpdateInfo, EstimateError> {
    let m = rows.len();
    if m == 0 {
        return Ok(UpdateInfo {
            nis: 0.0,
            channels: 0,
        });
    }
    let n = estimate.x.len();
    let p = &estimate.p;
    // P Hᵀ: columns of P at the measured indices.
    let pht = DMatrix::from_fn(n, m, |i, c| p[(i, rows[c].1)]);
    let mut py = DMatrix::from_fn(m, m, |a, b| p[(rows[a].1, rows[b].1)]);
    for (c, &(r, _)) in rows.iter().enumerate() {
        py[(c, c)] += r_diag[r];
    }
    let nu = DVector::from_fn(m, |c, _| y[rows[c].0] - estimate.x[rows[c].1]);
    let (k, nis) = kalman_gain(py, &pht, &nu, time)?;
    estimate.x += &k * &nu;
    estimate.p = joseph_covariance(&estimate.p, &k, rows, r_diag);
    if estimate.x.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::NonFinite { time });
    }
    Ok(UpdateInfo { nis, channels: m })
}

/// K = P_xy P_y⁻¹ (eq. 44) and the NIS νᵀ P_y⁻¹ ν, by one Cholesky factorization of P_y.
pub fn kalman_gain(
    py: DMatrix<f64>,
    pxy: &DMatrix<f64>,
    nu: &DVector<f64>,
    time: f64,
) -> Result<(DMatrix<f64>, f64), EstimateError> {
    let chol = py.cholesky().ok_or(EstimateError::NotPositiveDefinite {
        time,
        what: "innovation covariance P_y",
        pivot: 0,
    })?;
    let nis = nu.dot(&chol.solve(nu));
    let k = chol.solve(&pxy.transpose()).transpose();
    Ok((k, nis))
}

/// Joseph form P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ for the selection H of `rows`
/// ((measurement row, state index) pairs), symmetrized.
pub fn joseph_covariance(
    p: &DMatrix<f64>,
    k: &DMatrix<f64>,
    rows: &[(usize, usize)],
    r_diag: &[f64],
) -> DMatrix<f64> {
    let n = p.nrows();
    let mut ikh = DMatrix::<f64>::identity(n, n);
    for (c, &(_, i)) in rows.iter().enumerate() {
        for row in 0..n {
            ikh[(row, i)] -= k[(row, c)];
        }
    }
    let mut kr = k.clone();
    for (c, &(r, _)) in rows.iter().enumerate() {
        kr.column_mut(c).scale_mut(r_diag[r]);
    }
    symmetrize(&ikh * p * ikh.transpose() + &kr * k.transpose())
}

/// (P + Pᵀ)/2.
pub fn symmetrize(p: DMatrix<f64>) -> DMatrix<f64> {
    let t = p.transpose();
    (p + t) * 0.5
}

/// Builds the configured filter.
pub fn build_estimator(
    model: &Model,
    config: &EstimatorConfig,
) -> Result<Box<dyn Estimator>, EstimateError> {
    let layout = model.layout();
    if config.process_noise.len() != layout.nx() {
        return Err(EstimateError::Config(format!(
            "process noise needs {} values",
            layout.nx()
        )));
    }
    let ny = crate::control::lqr::measured_channels(&layout).len();
    if config.measurement_noise.len() != ny {
        return Err(EstimateError::Config(format!(
            "measurement noise needs {ny} values"
        )));
    }
    Ok(match config.kind {
        EstimatorKind::Ukf | EstimatorKind::UkfSimplex => Box::new(ukf::Ukf::new(model, config)?),
        EstimatorKind::SrUkf => Box::new(srukf::SrUkf::new(model, config)?),
        EstimatorKind::Ekf => Box::new(ekf::Ekf::new(model, config)),
    })
}
