//! The extended Kalman filter with exact Jacobians: Φ = ∂F/∂x of the RK4-discretized model by
//! forward-mode automatic differentiation through the RK4 step (the paper calls the
//! Jacobians impractical; with AD they are one evaluation of the step per [`DIRECTIONS`]
//! columns, with a value carrying that many tangents, `crate::math::tangent::Tangent`).

use super::{
    available_rows, check_measurement, kalman_gain, linear_update, symmetrize, Augmentation,
    Estimate, EstimateError, Estimator, EstimatorConfig, FilterLayout, Measurement, ProcessModel,
    UpdateInfo,
};
use crate::math::scalar::Real;
use crate::math::tangent::Tangent;
use crate::model::integrate::Rk4;
use crate::model::{Forcing, Model, ModelData, ModelError};
use nalgebra::{DMatrix, DVector};

/// The extended Kalman filter (module documentation).
pub struct Ekf {
    process: ProcessModel,
    model: Model,
    /// Q* of the whole filter state (the plant part, then the extra states' σ² dt).
    q: Vec<f64>,
    /// R* per sensor.
    r: Vec<Vec<f64>>,
    layout: FilterLayout,
    described: Augmentation,
    /// The RK4 step in [`DIRECTIONS`] tangent directions at once (Φ's columns).
    step: TangentStep<Tangent<DIRECTIONS>>,
}

/// Columns of Φ differentiated per pass of the model: for the paper's n = 16 (10 columns)
/// one pass; with disturbance states (18), two. Measured on a noisy machine: 4 per pass was
/// 27 % slower than 8; over six interleaved runs the EKF step took 1.20× the UKF step with 16
/// per pass and 1.31× with 8 (when 13 columns were differentiated).
pub const DIRECTIONS: usize = 10;

/// The EKF's RK4 step in a derivative-carrying scalar, with its buffers: the integrator and
/// the model data, the state, the disturbance (component form; zero where not estimated)
/// and the inputs, seeded by the caller.
struct TangentStep<T: Real> {
    rk: Rk4<T>,
    data: ModelData<T>,
    x: Vec<T>,
    dist: Vec<T>,
    u: Vec<T>,
    disturbed: bool,
}

impl<T: Real> TangentStep<T> {
    fn new(model: &Model, disturbed: bool) -> Self {
        let l = model.layout();
        let z = T::zero();
        Self {
            rk: Rk4::new(l.nx()),
            data: model.data(),
            x: vec![z; l.nx()],
            dist: vec![z; l.nq()],
            u: vec![z; l.nu()],
            disturbed,
        }
    }

    /// One RK4 step of `self.x` (the value and the tangents together), compiled for AVX when
    /// the processor has it.
    fn step(&mut self, model: &Model, dt: f64) -> Result<(), ModelError> {
        let forcing = Forcing {
            disturbance: self.disturbed.then_some(&self.dist[..]),
            payload: None,
        };
        self.rk
            .step_lanes(model, &mut self.data, &mut self.x, &self.u, forcing, dt)
    }
}

/// What a differentiated column of Φ seeds: a plant state or a disturbance component.
#[derive(Clone, Copy, Debug)]
enum Seed {
    State(usize),
    Disturbance(usize),
}

/// The `d`-th differentiated column of Φ = ∂F/∂z, in order: the plant's rotational
/// coordinates (attitude and joints), their rates, then the estimated disturbance components.
/// Returns the filter column and what it seeds. The position and linear velocity columns are
/// not differentiated ([`Ekf::translation_columns`]).
fn direction(layout: &FilterLayout, d: usize) -> (usize, Seed) {
    let l = &layout.layout;
    let (coordinates, rates) = (l.rotational(), l.attitude_rate().start..l.nx());
    let (nc, nr) = (coordinates.len(), rates.len());
    if d < nc {
        let i = coordinates.start + d;
        (i, Seed::State(i))
    } else if d < nc + nr {
        let i = rates.start + d - nc;
        (i, Seed::State(i))
    } else {
        let j = d - nc - nr;
        (
            layout.nx + j,
            Seed::Disturbance(layout.augmentation.disturbance[j].0),
        )
    }
}

impl Ekf {
    /// The filter of `config` on `model`; `sensor_names` name the sensor-bias states in
    /// reports.
    pub fn new(model: &Model, config: &EstimatorConfig, sensor_names: &[&str]) -> Self {
        let l = model.layout();
        let mut q = config.process_noise.clone();
        q.extend(config.augmentation.process_noise(config.dt));
        let layout = FilterLayout::new(&l, &config.augmentation);
        let disturbed = !layout.augmentation.disturbance.is_empty();
        Self {
            process: ProcessModel::augmented(model, config.dt, &config.augmentation),
            model: model.clone(),
            q,
            r: config.measurement_noise.clone(),
            layout,
            described: config.augmentation.describe(&l, sensor_names),
            step: TangentStep::new(model, disturbed),
        }
    }

    /// Φ into `phi` (identity on entry): the differentiated columns [`DIRECTIONS`] at a
    /// time, each pass one RK4 step of the value with that many tangents.
    fn jacobian(
        &mut self,
        z: &[f64],
        components: &[f64],
        inputs: &[f64],
        phi: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        let l = &self.layout.layout;
        let count = l.rotational().len()
            + (l.attitude_rate().start..l.nx()).len()
            + self.layout.augmentation.disturbance.len();
        let step = &mut self.step;
        for first in (0..count).step_by(DIRECTIONS) {
            for (d, &v) in step.x.iter_mut().zip(z) {
                *d = Tangent::from_re(v);
            }
            for (d, &v) in step.dist.iter_mut().zip(components) {
                *d = Tangent::from_re(v);
            }
            for (d, &v) in step.u.iter_mut().zip(inputs) {
                *d = Tangent::from_re(v);
            }
            let lanes = DIRECTIONS.min(count - first);
            for k in 0..lanes {
                match direction(&self.layout, first + k).1 {
                    Seed::State(i) => step.x[i].eps[k] = 1.0,
                    Seed::Disturbance(c) => step.dist[c].eps[k] = 1.0,
                }
            }
            step.step(&self.model, self.process.dt)?;
            for k in 0..lanes {
                let col = direction(&self.layout, first + k).0;
                for (row, t) in step.x.iter().enumerate() {
                    phi[(row, col)] = t.eps[k];
                }
            }
        }
        self.translation_columns(phi);
        Ok(())
    }

    /// The columns of the linear velocity, without differentiating: f depends on neither the
    /// position nor the linear velocity (uniform gravity, no drag in the model, a world-frame
    /// force disturbance), so over one RK4 step of ṗ = v the position moves by dt per unit of
    /// velocity, ∂pᵢ/∂vᵢ = dt, and nothing else depends on v; vᵢ's own entry is 1, as `phi`
    /// holds on entry. (The automatic differentiation of the step gives dt/6 · (1 + 2 + 2 + 1),
    /// the same value up to its rounding: the unit test
    /// `phi_is_one_dual_per_column_in_every_column` checks these entries within 2 ulp of it
    /// and every other entry to the bit.)
    fn translation_columns(&self, phi: &mut DMatrix<f64>) {
        let l = &self.layout.layout;
        for (p, v) in l.position().zip(l.linear_velocity()) {
            phi[(p, v)] = self.process.dt;
        }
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
    /// rows too (random walks), and those of the linear velocity are known in closed form
    /// (`Ekf::translation_columns`), so only the other columns of the plant rows are
    /// differentiated.
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        let n = estimate.x.len();
        let mut phi = DMatrix::<f64>::identity(n, n);
        let mut components = vec![0.0; self.step.dist.len()];
        self.layout
            .disturbance_of(estimate.x.as_slice(), &mut components);
        self.jacobian(estimate.x.as_slice(), &components, inputs, &mut phi)
            .map_err(|source| EstimateError::Model { time, source })?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;
    use num_dual::Dual64;
    use std::path::Path;

    /// The paper vehicle's model and inputs away from the hover trim.
    fn paper_model_and_inputs() -> (Model, Vec<f64>) {
        let v = load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap();
        let model = Model::new(&v, 9.81);
        let u = (0..model.layout().nu())
            .map(|i| 0.3 + 0.05 * i as f64)
            .collect();
        (model, u)
    }

    /// Φ's columns from the multi-direction pass are, to the bit, those of one `Dual64` RK4
    /// step per column (the EKF's earlier algorithm), with and without a disturbance, at a
    /// state away from every symmetry (each column's rounding differs).
    #[test]
    fn tangent_passes_give_the_columns_of_one_dual_per_column() {
        let (model, u) = paper_model_and_inputs();
        let l = model.layout();
        let (nx, nq) = (l.nx(), l.nq());
        let z: Vec<f64> = (0..nx).map(|i| 0.1 * (i as f64 + 1.0).sin()).collect();
        let dist: Vec<f64> = (0..nq).map(|i| 0.02 * (i as f64 - 2.5)).collect();
        for disturbed in [false, true] {
            // Every direction the filter can ask for: the non-position states, then every
            // disturbance component.
            let dirs: Vec<Seed> = (l.position().end..nx)
                .map(Seed::State)
                .chain((0..nq).map(Seed::Disturbance))
                .collect();
            let mut lanes = TangentStep::<Tangent<DIRECTIONS>>::new(&model, disturbed);
            let mut one = TangentStep::<Dual64>::new(&model, disturbed);
            for chunk in dirs.chunks(DIRECTIONS) {
                lanes.x = z.iter().map(|v| Tangent::from_re(*v)).collect();
                lanes.dist = dist.iter().map(|v| Tangent::from_re(*v)).collect();
                lanes.u = u.iter().map(|v| Tangent::from_re(*v)).collect();
                for (k, d) in chunk.iter().enumerate() {
                    match *d {
                        Seed::State(i) => lanes.x[i].eps[k] = 1.0,
                        Seed::Disturbance(c) => lanes.dist[c].eps[k] = 1.0,
                    }
                }
                lanes.step(&model, 0.01).unwrap();
                for (k, d) in chunk.iter().enumerate() {
                    one.x = z.iter().map(|v| Dual64::from_re(*v)).collect();
                    one.dist = dist.iter().map(|v| Dual64::from_re(*v)).collect();
                    one.u = u.iter().map(|v| Dual64::from_re(*v)).collect();
                    match *d {
                        Seed::State(i) => one.x[i].eps = 1.0,
                        Seed::Disturbance(c) => one.dist[c].eps = 1.0,
                    }
                    one.step(&model, 0.01).unwrap();
                    for (row, (a, b)) in lanes.x.iter().zip(&one.x).enumerate() {
                        assert_eq!(a.re.to_bits(), b.re.to_bits(), "value {row}");
                        assert_eq!(
                            a.eps[k].to_bits(),
                            b.eps.to_bits(),
                            "∂x{row}/∂{d:?} (disturbed {disturbed})"
                        );
                    }
                }
            }
        }
    }

    /// Every column of the EKF's Φ, differentiated or not, is to the bit the column of one
    /// `Dual64` RK4 step seeded in that state (or disturbance component), with and without
    /// disturbance states: the translation columns' closed form and the identity columns
    /// included.
    #[test]
    fn phi_is_one_dual_per_column_in_every_column() {
        use crate::estimate::{AugmentationConfig, EstimatorKind, SqrtMethod};
        let (model, u) = paper_model_and_inputs();
        let l = model.layout();
        let (nx, nq) = (l.nx(), l.nq());
        let dt = 0.01;
        let all: Vec<(usize, f64)> = (0..nq).map(|c| (c, 0.1)).collect();
        for disturbance in [
            Vec::new(),
            all.clone(),
            vec![all[1], all[2], all[5], all[7]],
        ] {
            let config = EstimatorConfig {
                kind: EstimatorKind::Ekf,
                sqrt: SqrtMethod::Cholesky,
                alpha: 1.0,
                beta: 2.0,
                kappa: 0.0,
                simplex_w0: 0.0,
                process_noise: vec![1e-6; nx],
                measurement_noise: vec![vec![1e-3; 6]],
                dt,
                augmentation: AugmentationConfig {
                    disturbance: disturbance.clone(),
                    payload: None,
                    sensor_bias: Vec::new(),
                },
            };
            let mut ekf = Ekf::new(&model, &config, &["pose"]);
            let n = nx + disturbance.len();
            let z: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0).sin()).collect();
            let mut components = vec![0.0; nq];
            for (j, (c, _)) in disturbance.iter().enumerate() {
                components[*c] = z[nx + j];
            }
            let mut phi = DMatrix::<f64>::identity(n, n);
            ekf.jacobian(&z, &components, &u, &mut phi).unwrap();
            let mut one = TangentStep::<Dual64>::new(&model, !disturbance.is_empty());
            for col in 0..n {
                one.x = z[..nx].iter().map(|v| Dual64::from_re(*v)).collect();
                one.dist = components.iter().map(|v| Dual64::from_re(*v)).collect();
                one.u = u.iter().map(|v| Dual64::from_re(*v)).collect();
                match col.checked_sub(nx) {
                    None => one.x[col].eps = 1.0,
                    Some(j) => one.dist[disturbance[j].0].eps = 1.0,
                }
                one.step(&model, dt).unwrap();
                for (row, b) in one.x.iter().enumerate() {
                    if l.linear_velocity().any(|v| v == col) && l.position().any(|p| p == row) {
                        // ∂p/∂v = dt written plainly: the dual's dt/6 · 6 within its rounding.
                        let axis = col - l.linear_velocity().start;
                        let expected = if axis == row - l.position().start {
                            dt
                        } else {
                            0.0
                        };
                        assert_eq!(phi[(row, col)], expected, "Φ[{row}, {col}]");
                        assert!((phi[(row, col)] - b.eps).abs() <= 2.0 * f64::EPSILON * dt);
                        continue;
                    }
                    assert_eq!(
                        phi[(row, col)].to_bits(),
                        b.eps.to_bits(),
                        "Φ[{row}, {col}] = {} against {} ({} disturbance states)",
                        phi[(row, col)],
                        b.eps,
                        disturbance.len()
                    );
                }
                // The disturbance rows are random walks: the identity.
                for row in nx..n {
                    let expected = if row == col { 1.0 } else { 0.0 };
                    assert_eq!(phi[(row, col)].to_bits(), f64::to_bits(expected));
                }
            }
        }
    }
}
