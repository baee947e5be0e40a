//! The extended Kalman filter with exact Jacobians: Φ = ∂F/∂x of the RK4-discretized model by
//! forward-mode automatic differentiation through the RK4 step (the paper calls the
//! Jacobians impractical; with AD they are one dual evaluation per column).

use super::{
    available_rows, check_measurement, kalman_gain, linear_update, symmetrize, Augmentation,
    Estimate, EstimateError, Estimator, EstimatorConfig, FilterLayout, Measurement, ProcessModel,
    UpdateInfo,
};
use crate::model::{Model, ModelData};
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

pub struct Ekf {
    process: ProcessModel,
    model: Model,
    data: ModelData<Dual64>,
    /// Q* of the whole filter state (the plant part, then the extra states' σ² dt).
    q: Vec<f64>,
    /// R* per sensor.
    r: Vec<Vec<f64>>,
    layout: FilterLayout,
    described: Augmentation,
    x: Vec<Dual64>,
    /// The disturbance in component form (duals; zero where not estimated).
    dist: Vec<Dual64>,
    u: Vec<Dual64>,
    k: [Vec<Dual64>; 4],
    stage: Vec<Dual64>,
}

impl Ekf {
    pub fn new(model: &Model, config: &EstimatorConfig, sensor_names: &[&str]) -> Self {
        let l = model.layout();
        let n = l.nx();
        let z = Dual64::from_re(0.0);
        let mut q = config.process_noise.clone();
        q.extend(config.augmentation.process_noise(config.dt));
        Self {
            process: ProcessModel::augmented(model, config.dt, &config.augmentation),
            model: model.clone(),
            data: model.data(),
            q,
            r: config.measurement_noise.clone(),
            layout: FilterLayout::new(&l, &config.augmentation),
            described: config.augmentation.describe(&l, sensor_names),
            x: vec![z; n],
            dist: vec![z; l.nq()],
            u: vec![z; l.nu()],
            k: std::array::from_fn(|_| vec![z; n]),
            stage: vec![z; n],
        }
    }

    fn derivative(&mut self, which: usize, out: usize) -> Result<(), crate::model::ModelError> {
        let [k1, k2, k3, k4] = &mut self.k;
        let x = if which == 0 { &self.x } else { &self.stage };
        let out = match out {
            0 => k1,
            1 => k2,
            2 => k3,
            _ => k4,
        };
        if self.layout.augmentation.disturbance.is_empty() {
            self.model.derivative(x, &self.u, &mut self.data, out)
        } else {
            self.model
                .derivative_disturbed(x, &self.u, &self.dist, &mut self.data, out)
        }
    }

    /// One RK4 step of `self.x` with dual numbers (the tangent carries one column of Φ).
    fn rk4_dual(&mut self, dt: f64) -> Result<(), crate::model::ModelError> {
        let h = Dual64::from_re(dt);
        let half = Dual64::from_re(0.5 * dt);
        self.derivative(0, 0)?;
        for ((s, x), k) in self.stage.iter_mut().zip(&self.x).zip(self.k[0].iter()) {
            *s = *x + half * *k;
        }
        self.derivative(1, 1)?;
        for ((s, x), k) in self.stage.iter_mut().zip(&self.x).zip(self.k[1].iter()) {
            *s = *x + half * *k;
        }
        self.derivative(1, 2)?;
        for ((s, x), k) in self.stage.iter_mut().zip(&self.x).zip(self.k[2].iter()) {
            *s = *x + h * *k;
        }
        self.derivative(1, 3)?;
        let sixth = Dual64::from_re(dt / 6.0);
        let [k1, k2, k3, k4] = &self.k;
        for i in 0..self.x.len() {
            self.x[i] += sixth * (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]);
        }
        Ok(())
    }
}

impl Estimator for Ekf {
    fn checks_own_covariance(&self) -> bool {
        true
    }
    fn name(&self) -> &str {
        "ekf"
    }

    fn period(&self) -> f64 {
        self.process.dt
    }

    fn augmentation(&self) -> Augmentation {
        self.described.clone()
    }

    /// z⁻ = F(z, u), P⁻ = Φ P Φᵀ + Q*, Φ = ∂F/∂z exact. The columns of the position and of
    /// the sensor biases are the identity (f depends on neither), the disturbance and bias
    /// rows too (random walks), so only the other columns of the plant rows are
    /// differentiated.
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        let n = estimate.x.len();
        let nx = self.layout.nx;
        let nd = self.layout.augmentation.disturbance.len();
        let dt = self.process.dt;
        let mut phi = DMatrix::<f64>::identity(n, n);
        for (d, &v) in self.u.iter_mut().zip(inputs) {
            *d = Dual64::from_re(v);
        }
        let mut components = vec![0.0; self.dist.len()];
        self.layout
            .disturbance_of(estimate.x.as_slice(), &mut components);
        for col in (3..nx).chain(nx..nx + nd) {
            for (d, &v) in self.x.iter_mut().zip(estimate.x.iter()) {
                *d = Dual64::from_re(v);
            }
            for (d, &v) in self.dist.iter_mut().zip(&components) {
                *d = Dual64::from_re(v);
            }
            if col < nx {
                self.x[col].eps = 1.0;
            } else {
                let c = self.layout.augmentation.disturbance[col - nx].0;
                self.dist[c].eps = 1.0;
            }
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
        let (index, inputs) = (measurement.index, measurement.inputs);
        let mut x: Vec<f64> = estimate.x.iter().copied().collect();
        let mut h0 = vec![0.0; y.len()];
        let sensor = measurement.sensor;
        self.layout
            .predict_measurement(&x, sensor, index, inputs, &mut h0);
        let (mut hp, mut hm) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        let mut jac = DMatrix::zeros(m, n);
        for c in 0..n {
            let step = 1e-6 * x[c].abs().max(1.0);
            let keep = x[c];
            x[c] = keep + step;
            self.layout
                .predict_measurement(&x, sensor, index, inputs, &mut hp);
            x[c] = keep - step;
            self.layout
                .predict_measurement(&x, sensor, index, inputs, &mut hm);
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
