//! The unscented Kalman filter of paper eqs. (35)–(46), with the scaled symmetric set
//! (2n + 1 points) or the spherical simplex (n + 2 points), and a Cholesky or SVD square root.

use super::sigma::{matrix_sqrt, SigmaSet};
use super::{
    available_rows, symmetrize, Estimate, EstimateError, Estimator, EstimatorConfig, EstimatorKind,
    ProcessModel, SqrtMethod, UpdateInfo,
};
use crate::control::lqr::measured_channels;
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

pub struct Ukf {
    process: ProcessModel,
    set: SigmaSet,
    sqrt: SqrtMethod,
    q: Vec<f64>,
    r: Vec<f64>,
    measured: Vec<usize>,
    name: &'static str,
    /// Propagated sigma points (columns), reused between steps.
    chi: DMatrix<f64>,
    column: Vec<f64>,
}

impl Ukf {
    pub fn new(model: &Model, config: &EstimatorConfig) -> Result<Self, EstimateError> {
        let n = model.layout().nx();
        let (set, name) = match config.kind {
            EstimatorKind::UkfSimplex => (
                SigmaSet::spherical_simplex(n, config.simplex_w0),
                "ukf-simplex",
            ),
            _ => (
                SigmaSet::scaled_symmetric(n, config.alpha, config.beta, config.kappa),
                match config.sqrt {
                    SqrtMethod::Cholesky => "ukf-cholesky",
                    SqrtMethod::Svd => "ukf-svd",
                },
            ),
        };
        let set = set.map_err(EstimateError::Config)?;
        let points = set.len();
        Ok(Self {
            process: ProcessModel::new(model, config.dt),
            set,
            sqrt: config.sqrt,
            q: config.process_noise.clone(),
            r: config.measurement_noise.clone(),
            measured: measured_channels(&model.layout()),
            name,
            chi: DMatrix::zeros(n, points),
            column: vec![0.0; n],
        })
    }

    /// Sigma points of (x, P) into `self.chi` (eqs. 35 and 39).
    fn generate(
        &mut self,
        estimate: &Estimate,
        what: &'static str,
        time: f64,
    ) -> Result<(), EstimateError> {
        let s = matrix_sqrt(&estimate.p, self.sqrt)
            .map_err(|pivot| EstimateError::NotPositiveDefinite { time, what, pivot })?;
        self.chi = &s * &self.set.points;
        for mut c in self.chi.column_iter_mut() {
            c += &estimate.x;
        }
        Ok(())
    }

    /// Weighted mean of the columns of `m`.
    fn mean(&self, m: &DMatrix<f64>) -> DVector<f64> {
        let mut mean = DVector::zeros(m.nrows());
        for (i, w) in self.set.wm.iter().enumerate() {
            mean.axpy(*w, &m.column(i), 1.0);
        }
        mean
    }
}

impl Estimator for Ukf {
    fn name(&self) -> &'static str {
        self.name
    }

    /// Eqs. (36)–(38) with Q* added: χ'ᵢ = F(χᵢ, u), x⁻ = Σ Wᵐ χ'ᵢ, P⁻ = Σ Wᶜ (χ' − x⁻)(χ' − x⁻)ᵀ + Q*.
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        self.generate(&estimate, "P (prediction sigma points)", time)?;
        for i in 0..self.chi.ncols() {
            self.column.copy_from_slice(self.chi.column(i).as_slice());
            self.process.propagate(&mut self.column, inputs, time)?;
            self.chi.column_mut(i).copy_from_slice(&self.column);
        }
        let x = self.mean(&self.chi);
        let n = x.len();
        let mut p = DMatrix::from_diagonal(&DVector::from_column_slice(&self.q));
        for (i, w) in self.set.wc.iter().enumerate() {
            let d = self.chi.column(i) - &x;
            p.syger(*w, &d, &d, 1.0);
        }
        // syger fills the lower triangle only.
        for r in 0..n {
            for c in r + 1..n {
                p[(r, c)] = p[(c, r)];
            }
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok(Estimate { x, p })
    }

    /// Eqs. (39)–(45) on the available channels; the covariance in Joseph form (module doc).
    fn update(
        &mut self,
        estimate: Estimate,
        y: &[f64],
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        let rows = available_rows(&self.measured, y);
        let m = rows.len();
        if m == 0 {
            return Ok((
                estimate,
                UpdateInfo {
                    nis: 0.0,
                    channels: 0,
                },
            ));
        }
        self.generate(&estimate, "P⁻ (update sigma points)", time)?;
        let npts = self.chi.ncols();
        // Eq. (40): ŷᵢ = H χᵢ.
        let ys = DMatrix::from_fn(m, npts, |r, i| self.chi[(rows[r].1, i)]);
        let y_mean = self.mean(&ys);
        let x_mean = self.mean(&self.chi);
        let n = x_mean.len();
        let mut py = DMatrix::zeros(m, m);
        let mut pxy = DMatrix::zeros(n, m);
        for (i, w) in self.set.wc.iter().enumerate() {
            let dy = ys.column(i) - &y_mean;
            let dx = self.chi.column(i) - &x_mean;
            py += &dy * dy.transpose() * *w;
            pxy += &dx * dy.transpose() * *w;
        }
        for (c, &(r, _)) in rows.iter().enumerate() {
            py[(c, c)] += self.r[r];
        }
        let chol = py
            .clone()
            .cholesky()
            .ok_or(EstimateError::NotPositiveDefinite {
                time,
                what: "innovation covariance P_y",
                pivot: 0,
            })?;
        let nu = DVector::from_fn(m, |c, _| y[rows[c].0] - y_mean[c]);
        let nis = nu.dot(&chol.solve(&nu));
        // Eq. (44): K = P_xy P_y⁻¹.
        let k = chol.solve(&pxy.transpose()).transpose();
        let x = &estimate.x + &k * &nu;
        // Joseph form with the linear H (equals eq. 46 here).
        let mut ikh = DMatrix::<f64>::identity(n, n);
        for (c, &(_, i)) in rows.iter().enumerate() {
            for row in 0..n {
                ikh[(row, i)] -= k[(row, c)];
            }
        }
        let mut kr = k.clone();
        for (c, &(r, _)) in rows.iter().enumerate() {
            kr.column_mut(c).scale_mut(self.r[r]);
        }
        let p = symmetrize(&ikh * &estimate.p * ikh.transpose() + &kr * k.transpose());
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok((Estimate { x, p }, UpdateInfo { nis, channels: m }))
    }
}
