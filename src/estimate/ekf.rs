//! The extended Kalman filter with exact Jacobians: Φ = ∂F/∂x of the RK4-discretized model by
//! forward-mode automatic differentiation through the RK4 step (the paper calls the
//! Jacobians impractical; with AD they are one dual evaluation per column).

use super::{
    available_rows, check_measurement, kalman_gain, linear_update, symmetrize, Estimate,
    EstimateError, Estimator, EstimatorConfig, Measurement, ProcessModel, UpdateInfo,
};
use crate::model::{Model, ModelData};
use crate::sensor::MeasurementContext;
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

pub struct Ekf {
    process: ProcessModel,
    model: Model,
    data: ModelData<Dual64>,
    q: Vec<f64>,
    /// R* per sensor.
    r: Vec<Vec<f64>>,
    zeros: Vec<f64>,
    x: Vec<Dual64>,
    u: Vec<Dual64>,
    k: [Vec<Dual64>; 4],
    stage: Vec<Dual64>,
}

impl Ekf {
    pub fn new(model: &Model, config: &EstimatorConfig) -> Self {
        let n = model.layout().nx();
        let z = Dual64::from_re(0.0);
        Self {
            process: ProcessModel::new(model, config.dt),
            model: model.clone(),
            data: model.data(),
            q: config.process_noise.clone(),
            r: config.measurement_noise.clone(),
            zeros: vec![0.0; model.layout().nq()],
            x: vec![z; n],
            u: vec![z; model.layout().nu()],
            k: std::array::from_fn(|_| vec![z; n]),
            stage: vec![z; n],
        }
    }

    /// One RK4 step of `self.x` with dual numbers (the tangent carries one column of Φ).
    fn rk4_dual(&mut self, dt: f64) -> Result<(), crate::model::ModelError> {
        let h = Dual64::from_re(dt);
        let half = Dual64::from_re(0.5 * dt);
        let [k1, k2, k3, k4] = &mut self.k;
        self.model
            .derivative(&self.x, &self.u, &mut self.data, k1)?;
        for ((s, x), k) in self.stage.iter_mut().zip(&self.x).zip(k1.iter()) {
            *s = *x + half * *k;
        }
        self.model
            .derivative(&self.stage, &self.u, &mut self.data, k2)?;
        for ((s, x), k) in self.stage.iter_mut().zip(&self.x).zip(k2.iter()) {
            *s = *x + half * *k;
        }
        self.model
            .derivative(&self.stage, &self.u, &mut self.data, k3)?;
        for ((s, x), k) in self.stage.iter_mut().zip(&self.x).zip(k3.iter()) {
            *s = *x + h * *k;
        }
        self.model
            .derivative(&self.stage, &self.u, &mut self.data, k4)?;
        let sixth = Dual64::from_re(dt / 6.0);
        for i in 0..self.x.len() {
            self.x[i] += sixth * (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]);
        }
        Ok(())
    }
}

impl Estimator for Ekf {
    fn name(&self) -> &str {
        "ekf"
    }

    fn period(&self) -> f64 {
        self.process.dt
    }

    /// x⁻ = F(x, u), P⁻ = Φ P Φᵀ + Q*, Φ = ∂F/∂x exact. The position columns of Φ are the
    /// identity on p (f does not depend on p), so only the other columns are differentiated.
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        let n = estimate.x.len();
        let dt = self.process.dt;
        let mut phi = DMatrix::<f64>::identity(n, n);
        for (d, &v) in self.u.iter_mut().zip(inputs) {
            *d = Dual64::from_re(v);
        }
        for col in 3..n {
            for (d, &v) in self.x.iter_mut().zip(estimate.x.iter()) {
                *d = Dual64::from_re(v);
            }
            self.x[col].eps = 1.0;
            self.rk4_dual(dt)
                .map_err(|source| EstimateError::Model { time, source })?;
            for (row, d) in self.x.iter().enumerate() {
                phi[(row, col)] = d.eps;
            }
        }
        let mut x: Vec<f64> = estimate.x.iter().copied().collect();
        self.process.propagate(&mut x, inputs, time)?;
        let mut p = &phi * &estimate.p * phi.transpose();
        for (i, q) in self.q.iter().enumerate() {
            p[(i, i)] += q;
        }
        let x = DVector::from_vec(x);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok(Estimate {
            x,
            p: symmetrize(p),
        })
    }

    /// A selection updates in closed form (Joseph); any other measurement model through its
    /// Jacobian by central differences (step 1e-6 relative: truncation error ~1e-12 against
    /// the noise variances of ≥ 1e-8 a sensor has), P = P⁻ − K P_y Kᵀ symmetrized.
    fn update(
        &mut self,
        mut estimate: Estimate,
        measurement: Measurement,
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        check_measurement(&measurement, &self.r)?;
        let r_star = &self.r[measurement.index];
        let y = measurement.y;
        if let Some(sel) = measurement.sensor.selection() {
            let rows = available_rows(sel, y);
            let info = linear_update(&mut estimate, &rows, y, r_star, time)?;
            return Ok((estimate, info));
        }
        let rows: Vec<usize> = (0..y.len()).filter(|r| y[*r].is_finite()).collect();
        let m = rows.len();
        if m == 0 {
            return Ok((estimate, UpdateInfo::NONE));
        }
        let n = estimate.x.len();
        let bias = &self.zeros[..measurement.sensor.bias_states().min(self.zeros.len())];
        let context = MeasurementContext {
            inputs: measurement.inputs,
            disturbance: &self.zeros,
            bias,
        };
        let mut x: Vec<f64> = estimate.x.iter().copied().collect();
        let mut h0 = vec![0.0; y.len()];
        measurement.sensor.predict(&x, &context, &mut h0);
        let (mut hp, mut hm) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        let mut jac = DMatrix::zeros(m, n);
        for c in 0..n {
            let step = 1e-6 * x[c].abs().max(1.0);
            let keep = x[c];
            x[c] = keep + step;
            measurement.sensor.predict(&x, &context, &mut hp);
            x[c] = keep - step;
            measurement.sensor.predict(&x, &context, &mut hm);
            x[c] = keep;
            for (a, &r) in rows.iter().enumerate() {
                jac[(a, c)] = (hp[r] - hm[r]) / (2.0 * step);
            }
        }
        let pht = &estimate.p * jac.transpose();
        let mut py = &jac * &pht;
        for (a, &r) in rows.iter().enumerate() {
            py[(a, a)] += r_star[r];
        }
        let nu = DVector::from_fn(m, |a, _| y[rows[a]] - h0[rows[a]]);
        let (k, nis) = kalman_gain(py.clone(), &pht, &nu, time)?;
        estimate.x += &k * &nu;
        estimate.p = symmetrize(&estimate.p - &k * py * k.transpose());
        if estimate.x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok((estimate, UpdateInfo { nis, channels: m }))
    }
}
