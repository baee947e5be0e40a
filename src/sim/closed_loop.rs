//! The sampled closed loop: the plant steps at its own rate, the controller updates at the
//! control rate and its inputs are held in between (zero-order hold). The same loop flies the
//! engine plant and, as a shadow, the analytic model (RK4 at the engine step).

use crate::control::controller::{ControllerError, LqrController};
use crate::integrate::Rk4;
use crate::model::{Model, ModelData, ModelError};
use crate::plant::{EnginePlant, PlantError};
use crate::state::StateLayout;

/// A plant the loop can fly.
pub trait LoopPlant {
    fn state(&mut self) -> Vec<f64>;
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError>;
    /// Plant step (s).
    fn dt(&self) -> f64;
}

impl LoopPlant for EnginePlant {
    fn state(&mut self) -> Vec<f64> {
        EnginePlant::state(self)
    }
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError> {
        EnginePlant::step(self, inputs).map_err(LoopError::Plant)
    }
    fn dt(&self) -> f64 {
        self.config().dt
    }
}

/// A world-frame force (N, at the base CoM) and torque (N·m) on the base during
/// [start, start + duration).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Disturbance {
    pub start: f64,
    pub duration: f64,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

/// The engine plant with a schedule of external disturbances (gusts) applied step by step,
/// and its actuators: each input is clipped to the plant vehicle's own limits (which differ
/// from the controller's when a campaign perturbs the rotors' thrust limits).
pub struct DisturbedPlant<'a> {
    pub plant: &'a mut EnginePlant,
    pub disturbances: &'a [Disturbance],
    pub actuator_limits: &'a crate::control::trim::InputLimits,
    /// Scratch for the clipped inputs (no allocation per step).
    pub clipped: Vec<f64>,
}

impl LoopPlant for DisturbedPlant<'_> {
    fn state(&mut self) -> Vec<f64> {
        self.plant.state()
    }
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError> {
        let t = self.plant.time() + 0.5 * self.plant.config().dt;
        let (mut f, mut m) = (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros());
        for d in self.disturbances {
            if t >= d.start && t < d.start + d.duration {
                f += nalgebra::Vector3::from(d.force);
                m += nalgebra::Vector3::from(d.torque);
            }
        }
        self.plant.set_external_wrench(f, m);
        let limits = self.actuator_limits;
        self.clipped.clear();
        self.clipped.extend(
            inputs
                .iter()
                .zip(limits.lower.iter().zip(&limits.upper))
                .map(|(u, (lo, hi))| u.clamp(*lo, *hi)),
        );
        EnginePlant::step(self.plant, &self.clipped).map_err(LoopError::Plant)
    }
    fn dt(&self) -> f64 {
        self.plant.config().dt
    }
}

/// The analytic model as a plant, integrated by RK4 with the inputs held over each step.
pub struct ModelPlant {
    model: Model,
    data: ModelData<f64>,
    rk: Rk4,
    x: Vec<f64>,
    dt: f64,
}

impl ModelPlant {
    pub fn new(model: &Model, x0: &[f64], dt: f64) -> Self {
        Self {
            model: model.clone(),
            data: model.data(),
            rk: Rk4::new(x0.len()),
            x: x0.to_vec(),
            dt,
        }
    }
}

impl LoopPlant for ModelPlant {
    fn state(&mut self) -> Vec<f64> {
        self.x.clone()
    }
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError> {
        self.rk
            .step(&self.model, &mut self.data, &mut self.x, inputs, self.dt)
            .map_err(LoopError::Model)
    }
    fn dt(&self) -> f64 {
        self.dt
    }
}

#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error("engine plant: {0}")]
    Plant(PlantError),
    #[error("model plant: {0}")]
    Model(ModelError),
    #[error("controller: {0}")]
    Controller(#[from] ControllerError),
    #[error(
        "the control period {control_dt} s is not a whole number of plant steps of {plant_dt} s"
    )]
    Rates { control_dt: f64, plant_dt: f64 },
}

/// Where and why a run was stopped early.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Divergence {
    /// s
    pub time: f64,
    /// The first channel out of bounds.
    pub channel: String,
    pub value: f64,
    pub reason: String,
}

/// A closed-loop run sampled at the control rate.
#[derive(Clone, Debug, Default)]
pub struct LoopTrace {
    pub time: Vec<f64>,
    /// True plant state at each control update.
    pub truth: Vec<Vec<f64>>,
    /// Setpoint x* in force at each update.
    pub setpoint: Vec<Vec<f64>>,
    /// Inputs applied from each update on.
    pub inputs: Vec<Vec<f64>>,
    pub saturated: Vec<bool>,
    pub diverged: Option<Divergence>,
}

/// Bounds beyond which a run is declared diverged: tilt beyond 80° (near the Euler
/// singularity, and no hovering vehicle recovers from it), 1 km from the origin, or a
/// non-finite state.
fn divergence(layout: &StateLayout, t: f64, x: &[f64]) -> Option<Divergence> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Some(Divergence {
            time: t,
            channel: layout.channel_name(i),
            value: x[i],
            reason: "non-finite state".into(),
        });
    }
    for i in [3usize, 4] {
        if x[i].abs() > 80f64.to_radians() {
            return Some(Divergence {
                time: t,
                channel: layout.channel_name(i),
                value: x[i],
                reason: "tilt beyond 80°".into(),
            });
        }
    }
    for (i, xi) in x.iter().enumerate().take(3) {
        if xi.abs() > 1e3 {
            return Some(Divergence {
                time: t,
                channel: layout.channel_name(i),
                value: *xi,
                reason: "more than 1 km from the origin".into(),
            });
        }
    }
    None
}

/// Flies `plant` (already at its initial state) under `controller` for `duration` seconds.
pub fn fly<P: LoopPlant>(
    plant: &mut P,
    controller: &mut LqrController,
    layout: StateLayout,
    duration: f64,
) -> Result<LoopTrace, LoopError> {
    let plant_dt = plant.dt();
    let control_dt = controller.dt();
    let ratio = control_dt / plant_dt;
    let per_update = ratio.round() as usize;
    if per_update == 0 || (ratio - per_update as f64).abs() > 1e-9 * ratio {
        return Err(LoopError::Rates {
            control_dt,
            plant_dt,
        });
    }
    let updates = (duration / control_dt).round() as usize;
    let mut trace = LoopTrace::default();
    let mut inputs = vec![0.0; layout.nu()];
    for k in 0..=updates {
        let t = k as f64 * control_dt;
        let x = plant.state();
        if let Some(d) = divergence(&layout, t, &x) {
            trace.diverged = Some(d);
            break;
        }
        let status = controller.update(t, &x, &mut inputs)?;
        trace.time.push(t);
        trace.truth.push(x);
        trace.setpoint.push(controller.setpoint().0.to_vec());
        trace.inputs.push(inputs.clone());
        trace.saturated.push(status.saturated);
        if k == updates {
            break;
        }
        for _ in 0..per_update {
            if let Err(e) = plant.step(&inputs) {
                trace.diverged = Some(Divergence {
                    time: t,
                    channel: "-".into(),
                    value: f64::NAN,
                    reason: e.to_string(),
                });
                return Ok(trace);
            }
        }
    }
    Ok(trace)
}

/// The estimator side of a run: the filter, its sensor and its initial estimate.
pub struct EstimationSetup {
    pub estimator: Box<dyn crate::estimate::Estimator>,
    pub sensor: crate::estimate::sensors::Sensor,
    pub initial: crate::estimate::Estimate,
    /// Estimator period (s): a whole number of plant steps, dividing the control period.
    pub dt: f64,
    /// Feed the controller the estimate (true) or the true state (false).
    pub feedback_estimate: bool,
    /// Record the consistency figures (NEES at every update, the covariance's smallest
    /// eigenvalue and asymmetry every 100th); campaigns that do not report them skip them.
    pub consistency: bool,
}

/// A run with a state estimator, sampled at the estimator rate.
#[derive(Clone, Debug, Default)]
pub struct EstimatedTrace {
    /// Time, truth, setpoint (at the last control update), inputs, saturation.
    pub loop_trace: LoopTrace,
    /// Estimate after each update.
    pub estimate: Vec<Vec<f64>>,
    /// Diagonal of P after each update.
    pub variance: Vec<Vec<f64>>,
    /// Measurement (NaN for dropped channels).
    pub measurement: Vec<Vec<f64>>,
    /// NIS and channels used at each update.
    pub nis: Vec<(f64, usize)>,
    /// NEES (x̂ − x)ᵀ P⁻¹ (x̂ − x) at each update.
    pub nees: Vec<f64>,
    /// Smallest eigenvalue of P and |P − Pᵀ|max seen over the run.
    pub min_eigenvalue: f64,
    pub max_asymmetry: f64,
    /// Why the estimator stopped, if it failed.
    pub estimator_failure: Option<String>,
    pub estimator: &'static str,
    /// Mean wall time per predict + update (µs).
    pub step_micros: f64,
}

/// Flies `plant` under `controller` with the estimator in the loop.
pub fn fly_estimated<P: LoopPlant>(
    plant: &mut P,
    controller: &mut LqrController,
    mut setup: EstimationSetup,
    layout: StateLayout,
    duration: f64,
) -> Result<EstimatedTrace, LoopError> {
    let plant_dt = plant.dt();
    let control_dt = controller.dt();
    let per_tick = (setup.dt / plant_dt).round() as usize;
    let ticks_per_control = (control_dt / setup.dt).round() as usize;
    if per_tick == 0 || ((setup.dt / plant_dt) - per_tick as f64).abs() > 1e-9 * per_tick as f64 {
        return Err(LoopError::Rates {
            control_dt: setup.dt,
            plant_dt,
        });
    }
    if ticks_per_control == 0
        || ((control_dt / setup.dt) - ticks_per_control as f64).abs()
            > 1e-9 * ticks_per_control as f64
    {
        return Err(LoopError::Rates {
            control_dt,
            plant_dt: setup.dt,
        });
    }
    let ticks = (duration / setup.dt).round() as usize;
    let ny = crate::control::lqr::measured_channels(&layout).len();
    let mut out = EstimatedTrace {
        min_eigenvalue: f64::INFINITY,
        estimator: setup.estimator.name(),
        ..Default::default()
    };
    let mut y = vec![0.0; ny];
    let mut inputs = vec![0.0; layout.nu()];
    let mut status = crate::control::controller::ControlStatus::default();
    let mut est = Some(setup.initial.clone());
    let mut busy = std::time::Duration::ZERO;
    let mut steps = 0u32;
    for k in 0..=ticks {
        let t = k as f64 * setup.dt;
        let x = plant.state();
        if let Some(d) = divergence(&layout, t, &x) {
            out.loop_trace.diverged = Some(d);
            break;
        }
        setup.sensor.measure(&x, &mut y);
        // Predict over the last period with the held input, then update.
        if let Some(e) = est.take() {
            let started = std::time::Instant::now();
            let result = if k == 0 {
                Ok(e)
            } else {
                setup.estimator.predict(e, &inputs, t)
            }
            .and_then(|e| setup.estimator.update(e, &y, t));
            busy += started.elapsed();
            steps += 1;
            match result {
                Ok((e, info)) => {
                    out.nis.push((info.nis, info.channels));
                    est = Some(e);
                }
                Err(err) => out.estimator_failure = Some(err.to_string()),
            }
        }
        let Some(e) = est.as_ref() else {
            out.loop_trace.diverged = Some(Divergence {
                time: t,
                channel: "-".into(),
                value: f64::NAN,
                reason: format!(
                    "estimator failed: {}",
                    out.estimator_failure.clone().unwrap_or_default()
                ),
            });
            break;
        };
        if setup.consistency {
            // Consistency bookkeeping.
            let err = DVectorF::from_fn(x.len(), |i, _| e.x[i] - x[i]);
            let nees =
                e.p.clone()
                    .cholesky()
                    .map(|c| err.dot(&c.solve(&err)))
                    .unwrap_or(f64::INFINITY);
            // Definiteness is checked at every update by the NEES Cholesky above (a failure gives
            // an infinite NEES, and the filter itself fails at its next factorization); the
            // smallest eigenvalue and the asymmetry are sampled every
            // 100th update (an eigen-decomposition costs as much as a fifth of a filter step).
            if k % 100 == 0 || k == ticks {
                let eig = e.p.clone().symmetric_eigen().eigenvalues.min();
                out.min_eigenvalue = out.min_eigenvalue.min(eig);
                out.max_asymmetry = out.max_asymmetry.max((&e.p - e.p.transpose()).amax());
            }
            out.nees.push(nees);
        }
        out.estimate.push(e.x.iter().copied().collect());
        out.variance.push(e.p.diagonal().iter().copied().collect());
        out.measurement.push(y.clone());
        if k % ticks_per_control == 0 {
            let fed: Vec<f64> = if setup.feedback_estimate {
                e.x.iter().copied().collect()
            } else {
                x.clone()
            };
            status = controller.update(t, &fed, &mut inputs)?;
        }
        let lt = &mut out.loop_trace;
        lt.time.push(t);
        lt.truth.push(x);
        lt.setpoint.push(controller.setpoint().0.to_vec());
        lt.inputs.push(inputs.clone());
        lt.saturated.push(status.saturated);
        if k == ticks {
            break;
        }
        for _ in 0..per_tick {
            if let Err(e) = plant.step(&inputs) {
                out.loop_trace.diverged = Some(Divergence {
                    time: t,
                    channel: "-".into(),
                    value: f64::NAN,
                    reason: e.to_string(),
                });
                return Ok(out);
            }
        }
    }
    out.step_micros = if steps > 0 {
        busy.as_secs_f64() * 1e6 / steps as f64
    } else {
        0.0
    };
    Ok(out)
}

type DVectorF = nalgebra::DVector<f64>;
