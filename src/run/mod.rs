//! Running an experiment: its components (built from the file, or the caller's own), the
//! closed loop on the engine plant, its shadow on the analytic model, metrics and criteria.
//!
//! A run's components come from a [`Components`] factory, called once per flight (the engine
//! run, the model shadow, every campaign trial) with the experiment being flown. The default,
//! [`FromFile`], builds what the experiment file describes; a user's factory overrides the
//! parts it replaces and keeps the rest:
//!
//! ```no_run
//! use muav_validate::control::{ControlInput, ControlStatus, Controller, ControllerError};
//! use muav_validate::experiment::{load_experiment, Experiment, Feedback};
//! use muav_validate::model::Model;
//! use muav_validate::run::{run_experiment_with, Components, RunError, RunOptions};
//!
//! struct Hover(Vec<f64>);
//! impl Controller for Hover {
//!     fn name(&self) -> &str { "hover" }
//!     fn period(&self) -> f64 { 0.01 }
//!     fn update(&mut self, _: &ControlInput, out: &mut [f64]) -> Result<ControlStatus, ControllerError> {
//!         out.copy_from_slice(&self.0);
//!         Ok(ControlStatus::default())
//!     }
//! }
//!
//! struct Mine;
//! impl Components for Mine {
//!     fn controller(&self, exp: &Experiment, _: &Model) -> Result<Box<dyn Controller>, RunError> {
//!         let hover = exp.model_vehicle.total_mass() * 9.81 / 4.0;
//!         Ok(Box::new(Hover(vec![hover, hover, hover, hover, 0.0, 0.0])))
//!     }
//! }
//!
//! let exp = load_experiment("experiments/paper_case.toml".as_ref()).unwrap();
//! let out = run_experiment_with(&exp, &Mine, RunOptions::new(Feedback::Truth)).unwrap();
//! println!("passed: {}", out.passed);
//! ```

pub mod compare;
pub mod criteria;
pub mod metrics;
pub mod report;

use crate::control::trim::static_trim;
use crate::control::Controller;
use crate::control::ControllerError;
use crate::estimate::observability::{observable_disturbances, DisturbanceObservability};
use crate::estimate::{build_estimator, AugmentationConfig, Estimate, EstimateError};
use crate::experiment::{DisturbanceSelection, Experiment, Feedback};
use crate::model::Model;
use crate::plant::{EnginePlant, PlantError};
use crate::run::criteria::{judge, Clearances, CriterionResult};
use crate::run::metrics::{
    estimation_metrics, max_difference, run_metrics, EstimationMetrics, RunMetrics,
};
use crate::sensor::imu::Imu;
use crate::sensor::pose::PoseSensor;
use crate::sensor::Sensor;
use crate::sim::closed_loop::{
    fly, fly_observed, EstimatorSetup, Flight, LoopError, LoopOptions, LoopSample, ModelPlant,
    SampleObserver,
};
use crate::sim::trace::{Divergence, Trace};
use crate::vehicle::clearance::{Clearance, ClearanceModel};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Why a run could not be built or flown.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The controller could not be built or failed.
    #[error("{0}")]
    Controller(#[from] ControllerError),
    /// The engine plant could not be built or failed.
    #[error("engine plant: {0}")]
    Plant(#[from] PlantError),
    /// The closed loop failed.
    #[error("{0}")]
    Loop(#[from] LoopError),
    /// The estimator could not be built or failed.
    #[error("estimator: {0}")]
    Estimator(#[from] EstimateError),
    /// An estimator is needed (estimate feedback) but the experiment has no `[estimator]` section.
    #[error("feedback \"estimate\" needs an estimator ([estimator] section in the experiment)")]
    NoEstimator,
    /// The plant vehicle cannot be held at the initial pose, where its actuators start.
    #[error("the plant's actuators start at its trim at the initial pose, and there is none: {0}")]
    InitialTrim(crate::control::trim::TrimError),
    /// A user's component factory failed.
    #[error("{component}: {source}")]
    Component {
        /// Which component failed, named with its experiment file.
        component: String,
        /// The component's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl RunError {
    /// Whether the experiment cannot be flown as written (bad input), rather than failing in
    /// flight: estimate feedback without an estimator, an initial pose the plant vehicle
    /// cannot be trimmed at, a reference the file's controller cannot be trimmed or designed
    /// at, or rates that are not whole multiples of each other. A user's component failing,
    /// the engine or the model failing, or a filter failing is not.
    pub fn is_input_error(&self) -> bool {
        use crate::sim::closed_loop::LoopError;
        let design = |e: &ControllerError| {
            matches!(
                e,
                ControllerError::Trim { .. }
                    | ControllerError::Design { .. }
                    | ControllerError::Trajectory(_)
            )
        };
        match self {
            RunError::NoEstimator | RunError::InitialTrim(_) => true,
            RunError::Controller(e) | RunError::Loop(LoopError::Controller(e)) => design(e),
            RunError::Loop(LoopError::Rates { .. }) => true,
            _ => false,
        }
    }
}

/// Builds a run's components from the experiment being flown (see the module
/// documentation). Every method defaults to what the experiment file describes.
pub trait Components: Sync {
    /// The controller.
    fn controller(&self, exp: &Experiment, model: &Model) -> Result<Box<dyn Controller>, RunError> {
        file_controller(exp, model)
    }
    /// The vehicle's sensors (none without an `[estimator]`).
    fn sensors(&self, exp: &Experiment, model: &Model) -> Result<Vec<Box<dyn Sensor>>, RunError> {
        file_sensors(exp, model)
    }
    /// The filter for these sensors and its initial estimate (none without an `[estimator]`).
    fn estimator(
        &self,
        exp: &Experiment,
        model: &Model,
        sensors: &mut [Box<dyn Sensor>],
    ) -> Result<Option<EstimatorSetup>, RunError> {
        file_estimator(exp, model, sensors)
    }
}

/// The components the experiment file describes.
#[derive(Clone, Copy, Debug, Default)]
pub struct FromFile;

impl Components for FromFile {}

/// The experiment's LQR / LQR-I, designed on `model` with the model vehicle's input limits.
pub fn file_controller(exp: &Experiment, model: &Model) -> Result<Box<dyn Controller>, RunError> {
    Ok(Box::new(exp.controller(model)?))
}

/// The paper's sensors (at `estimator.measurement_rate`) and the IMU when configured, when
/// the experiment has an `[estimator]`.
pub fn file_sensors(exp: &Experiment, model: &Model) -> Result<Vec<Box<dyn Sensor>>, RunError> {
    let Some(spec) = &exp.estimator else {
        return Ok(Vec::new());
    };
    let pose = PoseSensor::new(
        &model.layout(),
        spec.measurement_period,
        &spec.sensor_noise,
        spec.dropout,
        spec.seed,
    );
    let mut sensors: Vec<Box<dyn Sensor>> = vec![Box::new(pose)];
    if let Some(imu) = &exp.imu {
        let mut imu_spec = imu.spec.clone();
        // The IMU's noise stream follows the run's seed (a campaign varies it per trial).
        imu_spec.seed = crate::math::seed::mix_seed(spec.seed, imu_spec.seed);
        sensors.push(Box::new(Imu::new(imu_spec, model)));
    }
    Ok(sensors)
}

/// The extra filter states of `exp` for these sensors: the disturbance components (the
/// observable ones, decided at the first reference, or the listed ones, each checked), the
/// payload mass when it is a state, and the estimated sensor biases.
pub fn file_augmentation(
    exp: &Experiment,
    model: &Model,
    sensors: &mut [Box<dyn Sensor>],
) -> Result<(AugmentationConfig, Option<DisturbanceObservability>), RunError> {
    let Some(spec) = &exp.estimator else {
        return Ok((AugmentationConfig::default(), None));
    };
    let biases: Vec<(usize, Vec<f64>)> = match &exp.imu {
        Some(imu) if imu.estimate_biases => sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.name() == "imu")
            .map(|(i, s)| (i, s.bias_random_walk().to_vec()))
            .collect(),
        _ => Vec::new(),
    };
    let candidates: Vec<usize> = match &spec.disturbance.selection {
        DisturbanceSelection::None => Vec::new(),
        DisturbanceSelection::Observable => preferred_disturbance_order(&model.layout()),
        DisturbanceSelection::Listed(list) => preferred_disturbance_order(&model.layout())
            .into_iter()
            .filter(|c| list.contains(c))
            .collect(),
    };
    let payload = spec.payload.as_ref().map(|p| p.state);
    // With a payload state the selection runs even for no disturbance component: it checks
    // that the sensors see the payload's mass.
    let observability = if candidates.is_empty() && payload.is_none() {
        None
    } else {
        let pose = &exp.reference.waypoints[0].pose;
        let limits = crate::control::trim::InputLimits::from_vehicle(&exp.model_vehicle);
        let trim = static_trim(model, &limits, pose.position, pose.yaw, &pose.joints)
            .map_err(|source| ControllerError::Trim { time: 0.0, source })?;
        let o = observable_disturbances(
            model,
            &trim.state,
            &trim.inputs,
            sensors,
            &biases,
            payload.map(|p| p.point),
            &candidates,
        )
        .map_err(|e| RunError::Component {
            component: format!("{}: estimator.disturbance", exp.source.display()),
            source: Box::new(e),
        })?;
        if let (DisturbanceSelection::Listed(_), Some(name)) =
            (&spec.disturbance.selection, o.left_out_names.first())
        {
            return Err(RunError::Component {
                component: format!("{}: estimator.disturbance", exp.source.display()),
                source: format!(
                    "{name} is not observable with these sensors at the first reference (the augmented model loses rank with it); leave it out or use \"observable\""
                )
                .into(),
            });
        }
        Some(o)
    };
    let disturbance = observability
        .as_ref()
        .map(|o| {
            o.observable
                .iter()
                .map(|&c| (c, spec.disturbance.random_walk[c]))
                .collect()
        })
        .unwrap_or_default();
    Ok((
        AugmentationConfig {
            disturbance,
            payload,
            sensor_bias: biases,
        },
        observability,
    ))
}

/// The order in which disturbance components are offered to the observability selection:
/// the vertical force first (a mass or thrust mismatch, the failure that matters most), then
/// the torques the measured coordinates see directly (each joint, yaw), then roll and pitch
/// torques, and the horizontal forces last. With position-only sensing a horizontal force
/// trades off against a tilt (and the base and joint torques that hold the tilted pose), so
/// whichever comes later is the one left out: here the force, which an accelerometer sees.
pub fn preferred_disturbance_order(layout: &crate::vehicle::state::StateLayout) -> Vec<usize> {
    let [x, y, z] = layout.position_axes();
    let mut order = vec![z];
    order.extend(layout.joints());
    order.extend([layout.yaw(), layout.roll(), layout.pitch(), x, y]);
    order
}

/// The experiment's filter and its initial estimate: x̂(0) = x(0) + error, then the
/// disturbance's, the payload mass's and the biases' initial values, P(0) diagonal.
pub fn file_estimator(
    exp: &Experiment,
    model: &Model,
    sensors: &mut [Box<dyn Sensor>],
) -> Result<Option<EstimatorSetup>, RunError> {
    let Some(spec) = &exp.estimator else {
        return Ok(None);
    };
    let (augmentation, _) = file_augmentation(exp, model, sensors)?;
    let mut config = spec.config.clone();
    if let Some(imu) = &exp.imu {
        config.measurement_noise.push(imu.measurement_noise.clone());
    }
    config.augmentation = augmentation;
    let views: Vec<&dyn Sensor> = sensors.iter().map(|s| s.as_ref()).collect();
    let estimator = build_estimator(model, &config, &views)?;
    let mut x0: Vec<f64> = exp
        .initial_state
        .iter()
        .zip(&spec.initial_error)
        .map(|(x, e)| x + e)
        .collect();
    let mut p0 = spec.initial_variance.clone();
    for (c, _) in &config.augmentation.disturbance {
        x0.push(spec.disturbance.initial[*c]);
        p0.push(spec.disturbance.initial_std[*c].powi(2));
    }
    if let (Some(p), true) = (&spec.payload, config.augmentation.payload.is_some()) {
        x0.push(p.initial_mass);
        p0.push(p.initial_std.powi(2));
    }
    if let (Some(imu), false) = (&exp.imu, config.augmentation.sensor_bias.is_empty()) {
        x0.extend([0.0; 6]);
        p0.extend(imu.bias_std.iter().map(|s| s * s));
    }
    let initial = Estimate {
        x: DVector::from_vec(x0),
        p: DMatrix::from_diagonal(&DVector::from_vec(p0)),
    };
    Ok(Some(EstimatorSetup { estimator, initial }))
}

/// Engine-versus-model difference of the two closed loops.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelDifference {
    /// Name of the state channel.
    pub channel: String,
    /// max_t |x_engine − x_model| on the channel (m, rad, m/s or rad/s).
    pub max_difference: f64,
}

/// Everything a run produces.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    /// The engine run (with the estimator's side when a filter ran).
    pub engine: Trace,
    /// The analytic model's shadow run (true-state feedback), when asked for.
    pub shadow: Option<Trace>,
    /// Tracking, thrust and saturation metrics of the engine run.
    pub metrics: RunMetrics,
    /// Engine-versus-model difference per state channel (empty without the shadow run).
    pub engine_vs_model: Vec<ChannelDifference>,
    /// Every criterion the experiment sets, judged.
    pub criteria: Vec<CriterionResult>,
    /// Where and why the engine run left its bounds, if it did.
    pub diverged: Option<Divergence>,
    /// Whether the run passed: not diverged, no estimator failure, every criterion met.
    pub passed: bool,
    /// Estimation quality, when a filter ran.
    pub estimation: Option<EstimationMetrics>,
    /// Clearances along the engine run (aligned with `engine.time`), empty without
    /// collision shapes.
    pub clearance: Vec<Clearance>,
    /// m: smallest arm-to-base and ground clearance over the run.
    pub min_arm_clearance: f64,
    /// m: smallest ground clearance over the run (infinite without clearances).
    pub min_ground_clearance: f64,
}

/// What a run computes besides the engine flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// What the controller is fed.
    pub feedback: Feedback,
    /// Also fly the analytic model (the engine-versus-model comparison).
    pub shadow: bool,
    /// Compute the clearances at every sample even when no criterion asks for them.
    pub clearance: bool,
    /// Record the estimator's consistency figures (NEES, covariance eigenvalues).
    pub consistency: bool,
}

impl RunOptions {
    /// Everything recorded, no shadow.
    pub fn new(feedback: Feedback) -> Self {
        Self {
            feedback,
            shadow: false,
            clearance: true,
            consistency: true,
        }
    }
}

/// Flies `exp` with the components its file describes (and, if `shadow`, on the model too).
pub fn run_experiment(
    exp: &Experiment,
    feedback: Feedback,
    shadow: bool,
) -> Result<RunOutcome, RunError> {
    run_experiment_with(
        exp,
        &FromFile,
        RunOptions {
            shadow,
            ..RunOptions::new(feedback)
        },
    )
}

/// The components of one flight of `exp`.
pub fn build_flight(
    exp: &Experiment,
    model: &Model,
    components: &dyn Components,
    feedback: Feedback,
) -> Result<Flight, RunError> {
    let controller = components.controller(exp, model)?;
    let mut sensors = components.sensors(exp, model)?;
    let estimator = components.estimator(exp, model, &mut sensors)?;
    if feedback == Feedback::Estimate && estimator.is_none() {
        return Err(RunError::NoEstimator);
    }
    let sensor_latency = sensors
        .iter()
        .map(|s| exp.plant_effects.latency_of(s.name()))
        .collect();
    Ok(Flight {
        controller,
        sensors,
        estimator,
        feedback,
        reference: exp.reference.clone(),
        sensor_latency,
    })
}

/// What the plant's actuators deliver at t = 0, the state of its delay line and its rotors'
/// lag: the plant vehicle's static trim at the initial pose (position, yaw and joint angles,
/// level and at rest), the input that held the vehicle there before the run began. A vehicle
/// flying at t = 0 has its actuators there; hover thrust on every rotor and no joint torque
/// would instead fly the first d seconds of a delayed plant on an input it cannot correct
/// (at joints (0°, 90°) the paper's trim has unequal thrusts and 0.2 N·m at each joint). Not
/// the controller's first command: that depends on the estimate's initial error, and a
/// delay line filled with it would replay a command no controller gave before t = 0.
pub fn initial_actuation(exp: &Experiment) -> Result<Vec<f64>, RunError> {
    let plant_model = Model::new(&exp.plant_vehicle, exp.plant.gravity);
    let l = plant_model.layout();
    let x = &exp.initial_state;
    let position = [
        x[l.position().start],
        x[l.position().start + 1],
        x[l.position().start + 2],
    ];
    let joints: Vec<f64> = l.joints().map(|i| x[i]).collect();
    let limits = crate::control::trim::InputLimits::from_vehicle(&exp.plant_vehicle);
    static_trim(&plant_model, &limits, position, x[l.yaw()], &joints)
        .map(|t| t.inputs)
        .map_err(RunError::InitialTrim)
}

/// Flies `exp` on the engine plant (with its plant-side effects) with `components`, handing
/// every sample to `observer`: the engine flight of [`run_experiment_with`] without its
/// judgement. With [`LoopOptions::keep_samples`] off, a flight of any length runs in constant
/// memory and the observer is what sees it.
pub fn fly_engine(
    exp: &Experiment,
    model: &Model,
    components: &dyn Components,
    feedback: Feedback,
    options: LoopOptions,
    observer: &mut dyn SampleObserver,
) -> Result<Trace, RunError> {
    let layout = model.layout();
    let mut flight = build_flight(exp, model, components, feedback)?;
    let mut engine_plant = EnginePlant::new(&exp.plant_vehicle, exp.plant)?;
    engine_plant.set_state(&exp.initial_state)?;
    let initial_inputs = initial_actuation(exp)?;
    let mut plant = crate::plant::actuated::ActuatedPlant::new(
        &mut engine_plant,
        &exp.plant_vehicle,
        &exp.disturbances,
        &exp.plant_effects,
        &initial_inputs,
    );
    Ok(fly_observed(
        &mut plant,
        &mut flight,
        layout,
        exp.duration,
        options,
        observer,
    )?)
}

/// Flies `exp` on the engine with `components` (and on the model when `options.shadow`),
/// then measures and judges the run.
pub fn run_experiment_with(
    exp: &Experiment,
    components: &dyn Components,
    options: RunOptions,
) -> Result<RunOutcome, RunError> {
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let layout = model.layout();
    let loop_options = LoopOptions {
        consistency: options.consistency,
        keep_samples: true,
    };
    let engine = fly_engine(
        exp,
        &model,
        components,
        options.feedback,
        loop_options,
        &mut |_: &LoopSample<'_>| {},
    )?;
    let estimation = exp
        .estimator
        .as_ref()
        .map_or(Some(2.0), |s| Some(s.rmse_from_time))
        .and_then(|from| estimation_metrics(&layout, &engine, from));
    let shadow = if options.shadow {
        let mut shadow_flight = build_flight(exp, &model, components, Feedback::Truth)?;
        shadow_flight.sensors.clear();
        shadow_flight.estimator = None;
        let mut m = ModelPlant::new(&model, &exp.initial_state, exp.plant.dt);
        Some(fly(
            &mut m,
            &mut shadow_flight,
            layout,
            exp.duration,
            loop_options,
        )?)
    } else {
        None
    };
    let metrics = run_metrics(&layout, &engine, exp.criteria.from_time);
    let engine_vs_model = shadow
        .as_ref()
        .map(|s| {
            max_difference(&layout, &engine, s)
                .into_iter()
                .map(|(channel, max_difference)| ChannelDifference {
                    channel,
                    max_difference,
                })
                .collect()
        })
        .unwrap_or_default();
    let c = &exp.criteria;
    let wanted =
        options.clearance || c.min_arm_clearance.is_some() || c.min_ground_clearance.is_some();
    let clearance: Vec<Clearance> = if wanted {
        let clearance_model = ClearanceModel::new(&exp.plant_vehicle);
        if clearance_model.has_arm_and_base_shapes() {
            engine.truth.iter().map(|x| clearance_model.at(x)).collect()
        } else {
            Vec::new()
        }
    } else {
        Vec::new()
    };
    let min_arm_clearance = clearance
        .iter()
        .map(|c| c.arm_to_base)
        .fold(f64::INFINITY, f64::min);
    let min_ground_clearance = clearance
        .iter()
        .map(|c| c.ground)
        .fold(f64::INFINITY, f64::min);
    let criteria = judge(
        c,
        &layout,
        &metrics,
        estimation.as_ref(),
        Clearances {
            arm: min_arm_clearance,
            ground: min_ground_clearance,
            joint_limit_time: engine
                .limit_contacts
                .iter()
                .fold(0.0, |t, c| t + c.duration),
        },
    );
    let diverged = engine.diverged.clone();
    let estimator_ok = estimation.as_ref().is_none_or(|m| m.failure.is_none());
    let passed = diverged.is_none() && estimator_ok && criteria.iter().all(|c| c.passed);
    Ok(RunOutcome {
        engine,
        shadow,
        metrics,
        engine_vs_model,
        criteria,
        diverged,
        passed,
        estimation,
        clearance,
        min_arm_clearance,
        min_ground_clearance,
    })
}
