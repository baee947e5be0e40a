//! Experiment files: raw TOML → a validated [`Experiment`] before anything runs.
//!
//! Unknown keys are errors (`deny_unknown_fields`), degrees appear only in fields named
//! `_deg` and are converted to radians here, paths are relative to the experiment file, and
//! every out-of-range value is an error naming its key. The schema is documented in the
//! README and in `experiments/paper_case.toml`.

mod estimation;
mod plant;
mod raw;

pub use estimation::{DisturbanceSelection, DisturbanceSpec, EstimatorSpec, ImuSetup};
pub use plant::DEFAULT_THRUST_COEFFICIENT;

use crate::control::lqr::{integrated_outputs, ControllerKind, DesignDomain, LqrWeights};
use crate::error::VehicleError;
use crate::plant::PlantConfig;
use crate::reference::{Interpolation, ReferencePose, ReferenceSchedule, Waypoint};
use crate::state::StateLayout;
use crate::vehicle::{load_urdf, Vehicle, STANDARD_GRAVITY};
use raw::{RawExperiment, Weight};
use std::path::{Path, PathBuf};

/// Why an experiment file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{}: cannot read the file: {reason}", path.display())]
    Read { path: PathBuf, reason: String },
    #[error("{}: {reason}", path.display())]
    Parse { path: PathBuf, reason: String },
    #[error("{}: {key}: {problem}", path.display())]
    Invalid {
        path: PathBuf,
        key: String,
        problem: String,
    },
    #[error("{}: vehicle: {source}", path.display())]
    Vehicle { path: PathBuf, source: VehicleError },
}

/// Which state the controller is fed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Feedback {
    /// The engine's true state.
    Truth,
    /// The estimator's estimate (needs an `[estimator]` section).
    Estimate,
}

/// Pass criteria, judged from `from_time` to the end of the run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Criteria {
    /// s
    pub from_time: f64,
    /// m: bound on |p − p*| (Euclidean).
    pub max_position_error: Option<f64>,
    /// rad: bound on each of |φ|, |θ|, |ψ − ψ*|.
    pub max_attitude_error: Option<f64>,
    /// rad: bound on each |q_j − q_j*|.
    pub max_joint_error: Option<f64>,
    /// m: bound on the RMS of each of the X, Y and Z errors in the window.
    pub max_position_rms: Option<f64>,
    /// rad: bound on the RMS of each of the roll, pitch and yaw errors in the window.
    pub max_attitude_rms: Option<f64>,
    /// rad: bound on the RMS of each joint error in the window.
    pub max_joint_rms: Option<f64>,
    /// s: bound on the total time any input is saturated.
    pub max_saturation_time: Option<f64>,
    /// m: bound on the RMS position estimation error (per channel).
    pub max_position_rmse: Option<f64>,
    /// rad: bound on the RMS roll, pitch and yaw estimation error (per channel).
    pub max_attitude_rmse: Option<f64>,
    /// rad: bound on the RMS joint estimation error (per channel).
    pub max_joint_rmse: Option<f64>,
    /// m: the arm must stay at least this far from the base and the rotor disks all run.
    pub min_arm_clearance: Option<f64>,
    /// m: the vehicle's lowest point must stay at least this high above Z = 0 all run.
    pub min_ground_clearance: Option<f64>,
}

/// The controller part of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    pub kind: ControllerKind,
    pub domain: DesignDomain,
    pub weights: LqrWeights,
    /// s
    pub control_dt: f64,
    /// Cancel the estimated disturbance through the input map (offset-free control).
    pub offset_free: bool,
}

/// A validated experiment.
#[derive(Clone, Debug)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    pub source: PathBuf,
    /// The vehicle the controller and model are designed on.
    pub model_vehicle: Vehicle,
    /// The vehicle the engine plant is built from (the same unless `plant_urdf` is given).
    pub plant_vehicle: Vehicle,
    pub initial_state: Vec<f64>,
    pub reference: ReferenceSchedule,
    pub duration: f64,
    pub plant: PlantConfig,
    pub controller: ControllerSpec,
    pub feedback: Feedback,
    pub criteria: Criteria,
    pub estimator: Option<EstimatorSpec>,
    /// The IMU, when the experiment has one (with an estimator).
    pub imu: Option<ImuSetup>,
    /// External force/torque pulses on the engine base (the model does not know them).
    pub disturbances: Vec<crate::plant::actuated::Disturbance>,
    /// What the engine plant has beyond the model (every effect off by default).
    pub plant_effects: crate::plant::actuated::PlantEffects,
    /// The `[campaign]` table as written; validated by [`crate::campaign::CampaignSpec`].
    pub campaign: Option<toml::Table>,
}

impl Experiment {
    /// The experiment's controller, designed on `model` with the model vehicle's input limits
    /// (what the designer knows; the engine plant clips to its own).
    pub fn controller(
        &self,
        model: &crate::model::Model,
    ) -> Result<crate::control::controller::LqrController, crate::control::ControllerError> {
        let c = crate::control::controller::LqrController::new(
            model,
            crate::control::trim::InputLimits::from_vehicle(&self.model_vehicle),
            self.reference.clone(),
            &self.controller.weights,
            self.controller.kind,
            self.controller.domain,
            self.controller.control_dt,
        )?;
        Ok(if self.controller.offset_free {
            c.with_disturbance_cancellation()
        } else {
            c
        })
    }
}

/// Default LQR weights (Bryson's rule, Q_ii = 1/(acceptable deviation)², R_ii = 1/(acceptable
/// input deviation)²): 10 cm; 0.1 rad roll and pitch, 0.05 rad yaw; 0.05 rad joints;
/// 0.5 m/s; 1 rad/s roll and pitch rates, 0.5 rad/s yaw rate; 1 rad/s joint rates; 0.2 m·s
/// position integrals, 0.1 rad·s yaw and joint integrals; 5 N of thrust and 0.5 N·m of joint
/// torque. Yaw is weighted more because its only actuator is the rotors' drag torque
/// (c = 0.8 mm per newton): with the roll/pitch weights it rings for ~20 s. These settle the
/// paper case in ~7 s with the thrusts clipped for 0.4 s; much heavier position or yaw
/// weights saturate the rotors long enough to tip the vehicle past 80°.
pub mod default_weights {
    pub const POSITION: &[f64] = &[100.0];
    pub const ATTITUDE: &[f64] = &[100.0, 100.0, 400.0];
    pub const JOINTS: &[f64] = &[400.0];
    pub const VELOCITY: &[f64] = &[4.0];
    pub const ATTITUDE_RATE: &[f64] = &[1.0, 1.0, 4.0];
    pub const JOINT_RATES: &[f64] = &[1.0];
    pub const INTEGRAL_POSITION: &[f64] = &[25.0];
    pub const INTEGRAL_YAW: &[f64] = &[100.0];
    pub const INTEGRAL_JOINTS: &[f64] = &[100.0];
    pub const THRUST: &[f64] = &[0.04];
    pub const JOINT_TORQUE: &[f64] = &[4.0];
}

struct Ctx<'a> {
    path: &'a Path,
}

impl Ctx<'_> {
    fn invalid(&self, key: &str, problem: impl Into<String>) -> ExperimentError {
        ExperimentError::Invalid {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            problem: problem.into(),
        }
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, ExperimentError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("{v} is not a finite number")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, ExperimentError> {
        if self.finite(key, v)? > 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("{v} must be positive")))
        }
    }

    fn vec3(&self, key: &str, v: &[f64]) -> Result<[f64; 3], ExperimentError> {
        match v {
            [a, b, c] => Ok([
                self.finite(key, *a)?,
                self.finite(key, *b)?,
                self.finite(key, *c)?,
            ]),
            _ => Err(self.invalid(key, format!("needs 3 values, got {}", v.len()))),
        }
    }

    fn joints(
        &self,
        key: &str,
        v: &[f64],
        n: usize,
        scale: f64,
    ) -> Result<Vec<f64>, ExperimentError> {
        if v.len() != n {
            return Err(self.invalid(
                key,
                format!("needs {n} values (one per arm joint), got {}", v.len()),
            ));
        }
        v.iter()
            .map(|x| self.finite(key, *x).map(|x| x * scale))
            .collect()
    }

    fn weight(
        &self,
        key: &str,
        w: Option<&Weight>,
        default: &[f64],
        len: usize,
        positive: bool,
    ) -> Result<Vec<f64>, ExperimentError> {
        let values = match w {
            None if default.len() == len => default.to_vec(),
            None => vec![default[0]; len],
            Some(Weight::Scalar(v)) => vec![*v; len],
            Some(Weight::PerChannel(v)) => {
                if v.len() != len {
                    return Err(
                        self.invalid(key, format!("needs 1 or {len} values, got {}", v.len()))
                    );
                }
                v.clone()
            }
        };
        for v in &values {
            let ok = v.is_finite() && if positive { *v > 0.0 } else { *v >= 0.0 };
            if !ok {
                return Err(self.invalid(
                    key,
                    format!(
                        "{v} must be finite and {}",
                        if positive { "> 0" } else { "≥ 0" }
                    ),
                ));
            }
        }
        Ok(values)
    }
}

/// Reads and validates an experiment file.
pub fn load_experiment(path: &Path) -> Result<Experiment, ExperimentError> {
    let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_experiment(&text, path)
}

/// Validates experiment TOML; relative paths resolve against `path`'s directory.
pub fn parse_experiment(text: &str, path: &Path) -> Result<Experiment, ExperimentError> {
    let raw: RawExperiment = toml::from_str(text).map_err(|e| ExperimentError::Parse {
        path: path.to_path_buf(),
        reason: e
            .to_string()
            .trim_end()
            .replace('\n', " ")
            .replace("  ", " "),
    })?;
    let ctx = Ctx { path };
    let dir = path.parent().unwrap_or(Path::new("."));
    let resolve = |p: &str| {
        if Path::new(p).is_absolute() {
            PathBuf::from(p)
        } else {
            dir.join(p)
        }
    };
    let vehicle_err = |source| ExperimentError::Vehicle {
        path: path.to_path_buf(),
        source,
    };
    let model_vehicle = load_urdf(&resolve(&raw.vehicle.urdf)).map_err(vehicle_err)?;
    let plant_vehicle = match &raw.vehicle.plant_urdf {
        Some(p) => {
            let v = load_urdf(&resolve(p)).map_err(vehicle_err)?;
            if v.n_joints() != model_vehicle.n_joints() {
                return Err(ctx.invalid(
                    "vehicle.plant_urdf",
                    format!(
                        "has {} arm joints, the model vehicle {}",
                        v.n_joints(),
                        model_vehicle.n_joints()
                    ),
                ));
            }
            v
        }
        None => model_vehicle.clone(),
    };
    let n = model_vehicle.n_joints();
    let layout = StateLayout::new(n);
    let deg = 1f64.to_radians();

    // Initial state.
    let i = &raw.initial;
    let mut x0 = Vec::with_capacity(layout.nx());
    x0.extend(ctx.vec3("initial.position", &i.position)?);
    x0.extend(
        ctx.vec3("initial.attitude_deg", &i.attitude_deg)?
            .map(|v| v * deg),
    );
    x0.extend(ctx.joints("initial.joints_deg", &i.joints_deg, n, deg)?);
    x0.extend(ctx.vec3(
        "initial.velocity",
        i.velocity.as_deref().unwrap_or(&[0.0; 3]),
    )?);
    x0.extend(
        ctx.vec3(
            "initial.attitude_rate_deg",
            i.attitude_rate_deg.as_deref().unwrap_or(&[0.0; 3]),
        )?
        .map(|v| v * deg),
    );
    x0.extend(ctx.joints(
        "initial.joint_rates_deg",
        i.joint_rates_deg.as_deref().unwrap_or(&vec![0.0; n]),
        n,
        deg,
    )?);
    if x0[4].abs() >= 80.0 * deg || x0[3].abs() >= 80.0 * deg {
        return Err(ctx.invalid("initial.attitude_deg", "roll and pitch must be within ±80°"));
    }

    // Simulation.
    let s = &raw.simulation;
    let duration = ctx.positive("simulation.duration", s.duration)?;
    if duration > 3600.0 {
        return Err(ctx.invalid(
            "simulation.duration",
            format!("{duration} s is longer than an hour"),
        ));
    }
    let engine_dt = ctx.positive("simulation.engine_dt", s.engine_dt.unwrap_or(1e-3))?;
    if engine_dt > 0.01 {
        return Err(ctx.invalid(
            "simulation.engine_dt",
            format!("{engine_dt} s: the engine step must be at most 0.01 s"),
        ));
    }
    let substeps = s.substeps.unwrap_or(1);
    if !(1..=100).contains(&substeps) {
        return Err(ctx.invalid(
            "simulation.substeps",
            format!("{substeps} must be between 1 and 100"),
        ));
    }
    let control_rate = ctx.positive("simulation.control_rate", s.control_rate.unwrap_or(100.0))?;
    let control_dt = 1.0 / control_rate;
    let ratio = control_dt / engine_dt;
    if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio {
        return Err(ctx.invalid(
            "simulation.control_rate",
            format!("the control period {control_dt} s must be a whole number of engine steps of {engine_dt} s"),
        ));
    }
    let gravity = ctx.positive("simulation.gravity", s.gravity.unwrap_or(STANDARD_GRAVITY))?;

    // Reference.
    let r = &raw.reference;
    let pose = |key: &str,
                p: &[f64],
                yaw: f64,
                joints: &[f64]|
     -> Result<ReferencePose, ExperimentError> {
        Ok(ReferencePose {
            position: ctx.vec3(&format!("{key}.position"), p)?,
            yaw: ctx.finite(&format!("{key}.yaw_deg"), yaw)? * deg,
            joints: ctx.joints(&format!("{key}.joints_deg"), joints, n, deg)?,
        })
    };
    let waypoints = match (&r.position, &r.waypoint) {
        (Some(p), None) => vec![Waypoint {
            time: 0.0,
            pose: pose(
                "reference",
                p,
                r.yaw_deg.unwrap_or(0.0),
                r.joints_deg.as_deref().unwrap_or(&vec![0.0; n]),
            )?,
        }],
        (None, Some(list)) if !list.is_empty() => {
            let mut out = Vec::new();
            for (k, w) in list.iter().enumerate() {
                let key = format!("reference.waypoint[{k}]");
                let time = ctx.finite(&format!("{key}.time"), w.time)?;
                if k == 0 && time != 0.0 {
                    return Err(ctx.invalid(
                        &format!("{key}.time"),
                        "the first waypoint must be at time 0",
                    ));
                }
                if let Some(prev) = out.last().map(|p: &Waypoint| p.time) {
                    if time <= prev {
                        return Err(ctx.invalid(
                            &format!("{key}.time"),
                            format!("{time} s must be later than the previous waypoint ({prev} s)"),
                        ));
                    }
                }
                if time > duration {
                    return Err(ctx.invalid(
                        &format!("{key}.time"),
                        format!("{time} s is after the end of the run ({duration} s)"),
                    ));
                }
                out.push(Waypoint {
                    time,
                    pose: pose(&key, &w.position, w.yaw_deg, &w.joints_deg)?,
                });
            }
            out
        }
        (Some(_), Some(_)) => {
            return Err(ctx.invalid(
                "reference",
                "give either position/yaw_deg/joints_deg or [[reference.waypoint]], not both",
            ))
        }
        _ => {
            return Err(ctx.invalid(
                "reference",
                "give position/yaw_deg/joints_deg or at least one [[reference.waypoint]]",
            ))
        }
    };
    if r.waypoint.is_none() && r.interpolation.is_some() {
        return Err(ctx.invalid(
            "reference.interpolation",
            "only meaningful with [[reference.waypoint]]",
        ));
    }
    let reference = ReferenceSchedule {
        waypoints,
        interpolation: r.interpolation.unwrap_or(Interpolation::Step),
    };

    // Controller.
    use default_weights as dw;
    let c = &raw.controller;
    let kind = c.kind.unwrap_or(ControllerKind::LqrI);
    let domain = c.design.unwrap_or(DesignDomain::Discrete);
    let qw = c.q.clone().unwrap_or_default();
    let rw = c.r.clone().unwrap_or_default();
    let mut q = Vec::new();
    q.extend(ctx.weight(
        "controller.q.position",
        qw.position.as_ref(),
        dw::POSITION,
        3,
        false,
    )?);
    q.extend(ctx.weight(
        "controller.q.attitude",
        qw.attitude.as_ref(),
        dw::ATTITUDE,
        3,
        false,
    )?);
    q.extend(ctx.weight(
        "controller.q.joints",
        qw.joints.as_ref(),
        dw::JOINTS,
        n,
        false,
    )?);
    q.extend(ctx.weight(
        "controller.q.velocity",
        qw.velocity.as_ref(),
        dw::VELOCITY,
        3,
        false,
    )?);
    q.extend(ctx.weight(
        "controller.q.attitude_rate",
        qw.attitude_rate.as_ref(),
        dw::ATTITUDE_RATE,
        3,
        false,
    )?);
    q.extend(ctx.weight(
        "controller.q.joint_rates",
        qw.joint_rates.as_ref(),
        dw::JOINT_RATES,
        n,
        false,
    )?);
    let integral_keys = [
        qw.integral_position.is_some(),
        qw.integral_yaw.is_some(),
        qw.integral_joints.is_some(),
    ];
    match kind {
        ControllerKind::LqrI => {
            q.extend(ctx.weight(
                "controller.q.integral_position",
                qw.integral_position.as_ref(),
                dw::INTEGRAL_POSITION,
                3,
                false,
            )?);
            q.extend(ctx.weight(
                "controller.q.integral_yaw",
                qw.integral_yaw.as_ref(),
                dw::INTEGRAL_YAW,
                1,
                false,
            )?);
            q.extend(ctx.weight(
                "controller.q.integral_joints",
                qw.integral_joints.as_ref(),
                dw::INTEGRAL_JOINTS,
                n,
                false,
            )?);
        }
        ControllerKind::Lqr => {
            if integral_keys.iter().any(|k| *k) {
                return Err(ctx.invalid(
                    "controller.q",
                    "integral weights are only used by kind = \"lqr_i\"",
                ));
            }
        }
    }
    debug_assert_eq!(integrated_outputs(&layout).len(), 4 + n);
    let mut rv = ctx.weight(
        "controller.r.thrust",
        rw.thrust.as_ref(),
        dw::THRUST,
        4,
        true,
    )?;
    rv.extend(ctx.weight(
        "controller.r.joint_torque",
        rw.joint_torque.as_ref(),
        dw::JOINT_TORQUE,
        n,
        true,
    )?);

    // Criteria.
    let cr = &raw.criteria;
    let opt_pos = |key: &str, v: Option<f64>, scale: f64| -> Result<Option<f64>, ExperimentError> {
        v.map(|v| ctx.positive(key, v).map(|v| v * scale))
            .transpose()
    };
    let from_time = ctx.finite("criteria.from_time", cr.from_time.unwrap_or(0.0))?;
    if !(0.0..=duration).contains(&from_time) {
        return Err(ctx.invalid(
            "criteria.from_time",
            format!("{from_time} s is outside the run (0 to {duration} s)"),
        ));
    }
    let criteria = Criteria {
        from_time,
        max_position_error: opt_pos("criteria.max_position_error", cr.max_position_error, 1.0)?,
        max_attitude_error: opt_pos(
            "criteria.max_attitude_error_deg",
            cr.max_attitude_error_deg,
            deg,
        )?,
        max_joint_error: opt_pos("criteria.max_joint_error_deg", cr.max_joint_error_deg, deg)?,
        max_position_rms: opt_pos("criteria.max_position_rms", cr.max_position_rms, 1.0)?,
        max_attitude_rms: opt_pos(
            "criteria.max_attitude_rms_deg",
            cr.max_attitude_rms_deg,
            deg,
        )?,
        max_joint_rms: opt_pos("criteria.max_joint_rms_deg", cr.max_joint_rms_deg, deg)?,
        max_saturation_time: opt_pos("criteria.max_saturation_time", cr.max_saturation_time, 1.0)?,
        max_position_rmse: opt_pos("criteria.max_position_rmse", cr.max_position_rmse, 1.0)?,
        max_attitude_rmse: opt_pos(
            "criteria.max_attitude_rmse_deg",
            cr.max_attitude_rmse_deg,
            deg,
        )?,
        max_joint_rmse: opt_pos("criteria.max_joint_rmse_deg", cr.max_joint_rmse_deg, deg)?,
        min_arm_clearance: cr
            .min_arm_clearance
            .map(|v| ctx.finite("criteria.min_arm_clearance", v))
            .transpose()?,
        min_ground_clearance: cr
            .min_ground_clearance
            .map(|v| ctx.finite("criteria.min_ground_clearance", v))
            .transpose()?,
    };
    let estimator = match &raw.estimator {
        None => None,
        Some(e) => Some(estimation::estimator_spec(
            &ctx,
            e,
            raw.imu.as_ref(),
            &layout,
            control_dt,
            engine_dt,
            duration,
        )?),
    };
    if c.offset_free == Some(true)
        && estimator
            .as_ref()
            .is_none_or(|e| e.disturbance.selection == DisturbanceSelection::None)
    {
        return Err(ctx.invalid(
            "controller.offset_free",
            "cancels the estimated disturbance: it needs an [estimator] with disturbance states (estimator.disturbance)",
        ));
    }
    let imu = raw
        .imu
        .as_ref()
        .map(|i| estimation::imu_setup(&ctx, i, engine_dt, estimator.as_ref().map(|e| e.config.dt)))
        .transpose()?;
    let feedback = s.feedback.unwrap_or(if estimator.is_some() {
        Feedback::Estimate
    } else {
        Feedback::Truth
    });
    if feedback == Feedback::Estimate && estimator.is_none() {
        return Err(ctx.invalid(
            "simulation.feedback",
            "\"estimate\" needs an [estimator] section",
        ));
    }
    let mut disturbances = Vec::new();
    for (k, d) in raw.disturbance.iter().enumerate() {
        let key = format!("disturbance[{k}]");
        let start = ctx.finite(&format!("{key}.start"), d.start)?;
        let dur = ctx.positive(&format!("{key}.duration"), d.duration)?;
        if start < 0.0 || start >= duration {
            return Err(ctx.invalid(
                &format!("{key}.start"),
                format!("{start} s is outside the run (0 to {duration} s)"),
            ));
        }
        disturbances.push(crate::plant::actuated::Disturbance {
            start,
            duration: dur,
            force: ctx.vec3(
                &format!("{key}.force"),
                d.force.as_deref().unwrap_or(&[0.0; 3]),
            )?,
            torque: ctx.vec3(
                &format!("{key}.torque"),
                d.torque.as_deref().unwrap_or(&[0.0; 3]),
            )?,
        });
    }
    let sensor_names: Vec<&str> = match (&estimator, &imu) {
        (None, _) => Vec::new(),
        (Some(_), None) => vec!["pose"],
        (Some(_), Some(_)) => vec!["pose", "imu"],
    };
    let plant_effects = match &raw.plant {
        None => crate::plant::actuated::PlantEffects::default(),
        Some(p) => plant::plant_effects(
            &ctx,
            p,
            engine_dt,
            n,
            reference.waypoints[0].pose.position[2],
            &sensor_names,
        )?,
    };
    let has_rmse = criteria.max_position_rmse.is_some()
        || criteria.max_attitude_rmse.is_some()
        || criteria.max_joint_rmse.is_some();
    if has_rmse && estimator.is_none() {
        return Err(ctx.invalid(
            "criteria",
            "estimation RMSE criteria need an [estimator] section",
        ));
    }

    let name = raw.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "experiment".into())
    });
    Ok(Experiment {
        name,
        description: raw.description.clone().unwrap_or_default(),
        source: path.to_path_buf(),
        model_vehicle,
        plant_vehicle,
        initial_state: x0,
        reference,
        duration,
        plant: PlantConfig {
            dt: engine_dt,
            substeps,
            gravity,
        },
        controller: ControllerSpec {
            kind,
            domain,
            weights: LqrWeights { q, r: rv },
            control_dt,
            offset_free: c.offset_free.unwrap_or(false),
        },
        feedback,
        criteria,
        estimator,
        imu,
        disturbances,
        plant_effects,
        campaign: raw.campaign.clone(),
    })
}
