//! The square-root UKF (van der Merwe and Wan, 2001): the lower Cholesky factor S of P is
//! propagated directly, by a QR decomposition of the weighted sigma-point deviations and
//! sqrt(Q*), and rank-1 updates for the central point and the measurement correction; P is
//! never factored again, so it stays positive definite by construction.

use super::sigma::{cholesky_rank1, SigmaSet};
use super::{
    available_rows, check_measurement, Augmentation, Estimate, EstimateError, Estimator,
    EstimatorConfig, FilterLayout, Measurement, ProcessModel, SigmaSetError, UpdateInfo,
};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

/// The square-root unscented Kalman filter (module documentation).
pub struct SrUkf {
    process: ProcessModel,
    set: SigmaSet,
    q_sqrt: Vec<f64>,
    /// √R* per sensor, and R* itself (for the dimension checks).
    r_sqrt: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    layout: FilterLayout,
    described: Augmentation,
    /// Lower factor carried with the estimate of the last call (P = S Sᵀ).
    s: Option<DMatrix<f64>>,
    column: Vec<f64>,
}

impl SrUkf {
    /// The filter of `config` on `model`; `sensor_names` name the sensor-bias states in
    /// reports. Errors when the sigma-point set cannot be built or has a negative outer weight.
    pub fn new(
        model: &Model,
        config: &EstimatorConfig,
        sensor_names: &[&str],
    ) -> Result<Self, EstimateError> {
        let layout = FilterLayout::new(&model.layout(), &config.augmentation);
        let n = layout.n;
        let set = SigmaSet::scaled_symmetric(n, config.alpha, config.beta, config.kappa)?;
        if set.wm[1..].iter().any(|w| *w < 0.0) {
            return Err(SigmaSetError::NegativeOuterWeights.into());
        }
        Ok(Self {
            process: ProcessModel::augmented(model, config.dt, &config.augmentation),
            set,
            q_sqrt: config
                .process_noise
                .iter()
                .copied()
                .chain(config.augmentation.process_noise(config.dt))
                .map(|v| v.sqrt())
                .collect(),
            r_sqrt: config
                .measurement_noise
                .iter()
                .map(|r| r.iter().map(|v| v.sqrt()).collect())
                .collect(),
            r: config.measurement_noise.clone(),
            described: config.augmentation.describe(&model.layout(), sensor_names),
            layout,
            s: None,
            column: vec![0.0; n],
        })
    }

    /// The factor of `p`: reused from the last step when `p` is the covariance it returned.
    fn factor(&mut self, p: &DMatrix<f64>, time: f64) -> Result<DMatrix<f64>, EstimateError> {
        if let Some(s) = &self.s {
            let back = s * s.transpose();
            if (&back - p).amax() <= 1e-12 * p.amax().max(1e-300) {
                return Ok(s.clone());
            }
        }
        p.clone()
            .cholesky()
            .map(|c| c.l())
            .ok_or(EstimateError::NotPositiveDefinite {
                time,
                what: "P (square-root UKF initial factor)",
                pivot: 0,
            })
    }

    /// S from the columns of `dev` (already weighted by √W) and extra diagonal square roots,
    /// by QR: [dev, diag]ᵀ = Q R ⇒ S = Rᵀ, then the central point's rank-1 term.
    fn qr_factor(
        dev: &DMatrix<f64>,
        diag: &[f64],
        centre: &mut [f64],
        wc0: f64,
        time: f64,
        what: &'static str,
    ) -> Result<DMatrix<f64>, EstimateError> {
        let (n, k) = (dev.nrows(), dev.ncols());
        let extra = diag.iter().filter(|d| **d > 0.0).count();
        let mut compound = DMatrix::zeros(k + extra, n);
        compound
            .view_mut((0, 0), (k, n))
            .copy_from(&dev.transpose());
        let mut row = k;
        for (i, d) in diag.iter().enumerate() {
            if *d > 0.0 {
                compound[(row, i)] = *d;
                row += 1;
            }
        }
        let r = compound.qr().r();
        let mut s = r.transpose();
        // Make the diagonal positive (QR fixes the factor up to column signs).
        for c in 0..n {
            if s[(c, c)] < 0.0 {
                s.column_mut(c).neg_mut();
            }
        }
        let sign = wc0.signum();
        for v in centre.iter_mut() {
            *v *= wc0.abs().sqrt();
        }
        cholesky_rank1(&mut s, centre, sign)
            .map_err(|pivot| EstimateError::NotPositiveDefinite { time, what, pivot })?;
        Ok(s)
    }
}

impl Estimator for SrUkf {
    fn checks_own_covariance(&self) -> bool {
        true
    }
    fn name(&self) -> &str {
        "srukf"
    }

    fn period(&self) -> f64 {
        self.process.dt
    }

    fn augmentation(&self) -> Augmentation {
        self.described.clone()
    }

    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        let s = self.factor(&estimate.p, time)?;
        let n = estimate.x.len();
        let mut chi = &s * &self.set.points;
        for mut c in chi.column_iter_mut() {
            c += &estimate.x;
        }
        let every: Vec<usize> = (0..chi.ncols()).collect();
        self.process
            .propagate_columns(&mut chi, &every, inputs, time)?;
        let mut x = DVector::zeros(n);
        for (i, w) in self.set.wm.iter().enumerate() {
            x.axpy(*w, &chi.column(i), 1.0);
        }
        let k = chi.ncols() - 1;
        let dev = DMatrix::from_fn(n, k, |r, c| {
            self.set.wc[c + 1].sqrt() * (chi[(r, c + 1)] - x[r])
        });
        let mut centre: Vec<f64> = (0..n).map(|r| chi[(r, 0)] - x[r]).collect();
        let s_new = Self::qr_factor(
            &dev,
            &self.q_sqrt,
            &mut centre,
            self.set.wc[0],
            time,
            "predicted factor",
        )?;
        let p = &s_new * s_new.transpose();
        self.s = Some(s_new);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok(Estimate { x, p })
    }

    fn update(
        &mut self,
        estimate: Estimate,
        measurement: Measurement,
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        check_measurement(&measurement, &self.r)?;
        let y = measurement.y;
        let selection = measurement.sensor.selection().map(|s| available_rows(s, y));
        let rows: Vec<(usize, usize)> = match &selection {
            Some(rows) => rows.clone(),
            None => (0..y.len())
                .filter(|r| y[*r].is_finite())
                .map(|r| (r, usize::MAX))
                .collect(),
        };
        let m = rows.len();
        if m == 0 {
            return Ok((estimate, UpdateInfo::NONE));
        }
        let s = self.factor(&estimate.p, time)?;
        let n = estimate.x.len();
        let mut chi = &s * &self.set.points;
        for mut c in chi.column_iter_mut() {
            c += &estimate.x;
        }
        let npts = chi.ncols();
        let ys = match &selection {
            Some(_) => DMatrix::from_fn(m, npts, |r, i| chi[(rows[r].1, i)]),
            None => {
                let mut full = vec![0.0; y.len()];
                let mut ys = DMatrix::zeros(m, npts);
                for i in 0..npts {
                    self.column.copy_from_slice(chi.column(i).as_slice());
                    self.layout.predict_measurement(
                        &self.column,
                        measurement.sensor,
                        measurement.index,
                        measurement.inputs,
                        &mut full,
                    );
                    for (a, &(r, _)) in rows.iter().enumerate() {
                        ys[(a, i)] = full[r];
                    }
                }
                ys
            }
        };
        let mut y_mean = DVector::zeros(m);
        let mut x_mean = DVector::zeros(n);
        for (i, w) in self.set.wm.iter().enumerate() {
            y_mean.axpy(*w, &ys.column(i), 1.0);
            x_mean.axpy(*w, &chi.column(i), 1.0);
        }
        let dev = DMatrix::from_fn(m, npts - 1, |r, c| {
            self.set.wc[c + 1].sqrt() * (ys[(r, c + 1)] - y_mean[r])
        });
        let r_sqrt: Vec<f64> = rows
            .iter()
            .map(|(r, _)| self.r_sqrt[measurement.index][*r])
            .collect();
        let mut centre: Vec<f64> = (0..m).map(|r| ys[(r, 0)] - y_mean[r]).collect();
        let sy = Self::qr_factor(
            &dev,
            &r_sqrt,
            &mut centre,
            self.set.wc[0],
            time,
            "innovation factor S_y",
        )?;
        let mut pxy = DMatrix::zeros(n, m);
        for (i, w) in self.set.wc.iter().enumerate() {
            let dx = chi.column(i) - &x_mean;
            let dy = ys.column(i) - &y_mean;
            pxy += &dx * dy.transpose() * *w;
        }
        // K = P_xy (S_y S_yᵀ)⁻¹ by two triangular solves.
        let syt = sy.transpose();
        let a =
            sy.solve_lower_triangular(&pxy.transpose())
                .ok_or(EstimateError::Decomposition {
                    time,
                    what: "S_y triangular solve",
                })?;
        let kt = syt
            .solve_upper_triangular(&a)
            .ok_or(EstimateError::Decomposition {
                time,
                what: "S_y triangular solve",
            })?;
        let k = kt.transpose();
        let nu = DVector::from_fn(m, |c, _| y[rows[c].0] - y_mean[c]);
        let w = sy
            .solve_lower_triangular(&nu)
            .ok_or(EstimateError::Decomposition {
                time,
                what: "S_y triangular solve",
            })?;
        let nis = w.norm_squared();
        let x = &estimate.x + &k * &nu;
        // S ← downdates by the columns of U = K S_y.
        let u = &k * &sy;
        let mut s_new = s;
        for c in 0..m {
            let mut v: Vec<f64> = u.column(c).iter().copied().collect();
            cholesky_rank1(&mut s_new, &mut v, -1.0).map_err(|pivot| {
                EstimateError::NotPositiveDefinite {
                    time,
                    what: "updated factor (downdate)",
                    pivot,
                }
            })?;
        }
        let p = &s_new * s_new.transpose();
        self.s = Some(s_new);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok((Estimate { x, p }, UpdateInfo { nis, channels: m }))
    }
}
