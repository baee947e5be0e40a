//! The extended Kalman filter with exact Jacobians: Φ = ∂F/∂x of the RK4-discretized model by
//! forward-mode automatic differentiation through the RK4 step (the paper calls the
//! Jacobians impractical; with AD they are one dual evaluation per column).

use super::{
    available_rows, linear_update, symmetrize, Estimate, EstimateError, Estimator, EstimatorConfig,
    ProcessModel, UpdateInfo,
};
use crate::control::lqr::measured_channels;
use crate::model::{Model, ModelData};
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

pub struct Ekf {
    process: ProcessModel,
    model: Model,
    data: ModelData<Dual64>,
    q: Vec<f64>,
    r: Vec<f64>,
    measured: Vec<usize>,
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
            measured: measured_channels(&model.layout()),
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
    fn name(&self) -> &'static str {
        "ekf"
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

    fn update(
        &mut self,
        mut estimate: Estimate,
        y: &[f64],
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        let rows = available_rows(&self.measured, y);
        let info = linear_update(&mut estimate, &rows, y, &self.r, time)?;
        Ok((estimate, info))
    }
}
