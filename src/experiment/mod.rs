//! Experiment files: raw TOML → a validated [`Experiment`] before anything runs.
//!
//! Unknown keys are errors (`deny_unknown_fields`), degrees appear only in fields named
//! `_deg` and are converted to radians here, paths are relative to the experiment file, and
//! every out-of-range value is an error naming its key. The schema is documented in the
//! README and in `experiments/paper_case.toml`.

mod estimation;
mod fit;
pub mod generated;
mod plant;
mod raw;
mod sections;
pub mod variant;

pub use crate::sim::Feedback;
pub use estimation::{DisturbanceSelection, DisturbanceSpec, EstimatorSpec, ImuSetup, PayloadSpec};
pub use plant::DEFAULT_THRUST_COEFFICIENT;
pub use variant::{estimator_name, Effect, EstimatorVariant};

use crate::control::lqr::{ControllerKind, DesignDomain, LqrWeights};
use crate::control::reference::ReferenceSchedule;
use crate::plant::PlantConfig;
use crate::vehicle::error::VehicleError;
use crate::vehicle::Vehicle;
use raw::{RawExperiment, Weight};
use std::path::{Path, PathBuf};

/// Why an experiment file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The file at `path` could not be read: `reason`.
    #[error("{}: cannot read the file: {reason}", path.display())]
    Read {
        /// The experiment file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The file at `path` is not valid experiment TOML: `reason`.
    #[error("{}: {reason}", path.display())]
    Parse {
        /// The experiment file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A key has a value that is not allowed.
    #[error("{}: {key}: {problem}", path.display())]
    Invalid {
        /// The experiment file.
        path: PathBuf,
        /// The key, as written in the file (e.g. `controller.q.position`).
        key: String,
        /// What is wrong with its value.
        problem: String,
    },
    /// The vehicle of the experiment file at `path` could not be loaded: `source`.
    #[error("{}: vehicle: {source}", path.display())]
    Vehicle {
        /// The experiment file.
        path: PathBuf,
        /// The underlying error.
        source: VehicleError,
    },
    /// The experiment is written for another vehicle than the one it is asked to fly.
    #[error("{}: does not fit the vehicle {vehicle}: {reason}", path.display())]
    DoesNotFit {
        /// The experiment file.
        path: PathBuf,
        /// The vehicle asked for: its name and file.
        vehicle: String,
        /// Why it does not fit.
        reason: String,
        /// The experiment needs a capability the vehicle lacks (full actuation), rather than
        /// being written for another geometry: no default set is generated in its place.
        needs_capability: bool,
    },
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
    /// s: bound on the total time the plant's joints spend at their hard stops (always
    /// judged; zero unless the file says otherwise: a run that reaches a joint limit fails).
    pub max_joint_limit_time: f64,
}

impl Criteria {
    /// The number of bounds set (`from_time` is a window, not a bound). An experiment with
    /// none could not fail, so it is refused rather than reported as a pass.
    pub fn count(&self) -> usize {
        [
            self.max_position_error,
            self.max_attitude_error,
            self.max_joint_error,
            self.max_position_rms,
            self.max_attitude_rms,
            self.max_joint_rms,
            self.max_saturation_time,
            self.max_position_rmse,
            self.max_attitude_rmse,
            self.max_joint_rmse,
            self.min_arm_clearance,
            self.min_ground_clearance,
        ]
        .iter()
        .filter(|c| c.is_some())
        .count()
    }
}

/// The controller part of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// LQR or LQR-I.
    pub kind: ControllerKind,
    /// Which Riccati equation designs the gain.
    pub domain: DesignDomain,
    /// Diagonal weights of the LQR cost.
    pub weights: LqrWeights,
    /// s
    pub control_dt: f64,
    /// Cancel the estimated disturbance through the input map (offset-free control).
    pub offset_free: bool,
    /// The controller learns of each `[[plant.rotor_failure]]` at its time (ideal fault
    /// detection and isolation) and allocates over the working rotors.
    pub rotor_failure_known: bool,
    /// s: how long after a failure the controller learns of it (0: at once).
    pub rotor_failure_detection_delay: f64,
}

/// A validated experiment.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// The experiment's name (the file's stem unless the file names it).
    pub name: String,
    /// The file's description (empty if none).
    pub description: String,
    /// The experiment file's path.
    pub source: PathBuf,
    /// The vehicle the controller and model are designed on.
    pub model_vehicle: Vehicle,
    /// The vehicle the engine plant is built from (the same unless `plant_urdf` is given).
    pub plant_vehicle: Vehicle,
    /// State at t = 0 (nx values, SI and radians).
    pub initial_state: Vec<f64>,
    /// The reference the controller tracks.
    pub reference: ReferenceSchedule,
    /// s: the run's length.
    pub duration: f64,
    /// The engine plant's step, substeps and gravity.
    pub plant: PlantConfig,
    /// The controller's kind, design domain, weights and period.
    pub controller: ControllerSpec,
    /// What the controller is fed: the true state or the estimate.
    pub feedback: Feedback,
    /// Pass criteria.
    pub criteria: Criteria,
    /// The estimator, when the experiment has an `[estimator]` section.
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
    /// The frozen-pose check of the experiment's controller along its reference
    /// ([`crate::control::schedule`]).
    pub fn check_schedule(
        &self,
    ) -> Result<crate::control::schedule::ScheduleCheck, crate::control::ControllerError> {
        let (model, limits, controller) = self.designed_controller()?;
        crate::control::schedule::check_schedule(
            &model,
            &limits,
            &self.reference,
            controller.designs(),
            controller.kind(),
            controller.dt(),
        )
    }

    /// The model vehicle's model, its input limits and the experiment's controller designed on
    /// them: what the linear checks of the design take.
    fn designed_controller(
        &self,
    ) -> Result<
        (
            crate::model::Model,
            crate::vehicle::limits::InputLimits,
            crate::control::controller::LqrController,
        ),
        crate::control::ControllerError,
    > {
        let model = crate::model::Model::new(&self.model_vehicle, self.plant.gravity);
        let controller = self.controller(&model)?;
        let limits = crate::vehicle::limits::InputLimits::from_vehicle(&self.model_vehicle);
        Ok((model, limits, controller))
    }

    /// The tracking error the experiment's linear design predicts over its duration, from its
    /// initial state ([`crate::control::schedule::linear_response`]; noise-free: the
    /// estimator's share is [`crate::analysis::prediction::noise_floor`]'s).
    pub fn linear_response(
        &self,
    ) -> Result<crate::control::schedule::LinearResponse, crate::control::ControllerError> {
        let (model, limits, controller) = self.designed_controller()?;
        crate::control::schedule::linear_response(
            &model,
            &limits,
            &self.reference,
            controller.designs(),
            controller.kind(),
            controller.dt(),
            &self.initial_state,
            self.duration,
        )
    }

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
        )?
        .with_trajectory_feedforward(self.duration)?;
        let c = if self.controller.offset_free {
            c.with_disturbance_cancellation()
        } else {
            c
        };
        Ok(if self.controller.rotor_failure_known {
            c.with_known_rotor_failures(
                self.plant_effects
                    .rotor_failures
                    .iter()
                    .map(|f| {
                        (
                            f.time + self.controller.rotor_failure_detection_delay,
                            f.rotor,
                        )
                    })
                    .collect(),
            )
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
    /// Q weights on the position errors (1/m²), one value for every axis.
    pub const POSITION: &[f64] = &[100.0];
    /// Q weights on roll, pitch and yaw (1/rad²).
    pub const ATTITUDE: &[f64] = &[100.0, 100.0, 400.0];
    /// Q weights on the joint angles (1/rad²), one value for every joint.
    pub const JOINTS: &[f64] = &[400.0];
    /// Q weights on the linear velocity ((s/m)²), one value for every axis.
    pub const VELOCITY: &[f64] = &[4.0];
    /// Q weights on the roll, pitch and yaw rates ((s/rad)²).
    pub const ATTITUDE_RATE: &[f64] = &[1.0, 1.0, 4.0];
    /// Q weights on the joint rates ((s/rad)²), one value for every joint.
    pub const JOINT_RATES: &[f64] = &[1.0];
    /// LQR-I weights on the position integrals (1/(m·s)²), one value for every axis.
    pub const INTEGRAL_POSITION: &[f64] = &[25.0];
    /// LQR-I weight on the yaw integral (1/(rad·s)²).
    pub const INTEGRAL_YAW: &[f64] = &[100.0];
    /// LQR-I weights on the joint integrals (1/(rad·s)²), one value for every joint.
    pub const INTEGRAL_JOINTS: &[f64] = &[100.0];
    /// R weights on the rotor thrusts (1/N²), one value for every rotor.
    pub const THRUST: &[f64] = &[0.04];
    /// R weights on the joint torques (1/(N·m)²), one value for every joint.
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

    /// One value per arm joint (SI) from a `_deg` list, one value per revolute joint in
    /// order (times `deg_scale`), and its `_m` sibling, one per prismatic joint in order
    /// (`prismatic` bit j: joint j slides). An arm without sliders takes the `_deg` list
    /// alone, as [`Self::joints`]; a missing `_m` list is `default_m` if given.
    #[allow(clippy::too_many_arguments)]
    fn joint_values(
        &self,
        (key_deg, deg): (&str, &[f64]),
        (key_m, m): (&str, Option<&[f64]>),
        default_m: Option<f64>,
        prismatic: u64,
        n: usize,
        deg_scale: f64,
    ) -> Result<Vec<f64>, ExperimentError> {
        let slides = (0..n).filter(|j| prismatic >> j & 1 == 1).count();
        if slides == 0 {
            if m.is_some() {
                return Err(self.invalid(key_m, "the arm has no prismatic joint"));
            }
            return self.joints(key_deg, deg, n, deg_scale);
        }
        let turns = n - slides;
        if deg.len() != turns {
            return Err(self.invalid(
                key_deg,
                format!(
                    "needs {turns} values, one per revolute joint (the arm's {slides} prismatic joints take theirs, in m, from {key_m}), got {}",
                    deg.len()
                ),
            ));
        }
        let defaults;
        let m = match (m, default_m) {
            (Some(m), _) => m,
            (None, Some(d)) => {
                defaults = vec![d; slides];
                &defaults[..]
            }
            (None, None) => {
                return Err(self.invalid(
                    key_m,
                    format!("needs {slides} values (m), one per prismatic joint"),
                ))
            }
        };
        if m.len() != slides {
            return Err(self.invalid(
                key_m,
                format!(
                    "needs {slides} values (m), one per prismatic joint, got {}",
                    m.len()
                ),
            ));
        }
        let (mut turn, mut slide) = (deg.iter(), m.iter());
        (0..n)
            .map(|j| {
                if prismatic >> j & 1 == 1 {
                    let v = *slide.next().expect("counted above");
                    self.finite(key_m, v)
                } else {
                    let v = *turn.next().expect("counted above");
                    self.finite(key_deg, v).map(|v| v * deg_scale)
                }
            })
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

/// Reads and validates an experiment file for the vehicle its `[vehicle]` section names.
pub fn load_experiment(path: &Path) -> Result<Experiment, ExperimentError> {
    load_experiment_for(path, None)
}

/// Reads and validates an experiment file; with `vehicle` (the one of `--urdf`) the
/// experiment flies that vehicle instead of its own (see [`parse_experiment_for`]).
pub fn load_experiment_for(
    path: &Path,
    vehicle: Option<&Vehicle>,
) -> Result<Experiment, ExperimentError> {
    let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_experiment_for(&text, path, vehicle)
}

/// Validates experiment TOML; relative paths resolve against `path`'s directory.
pub fn parse_experiment(text: &str, path: &Path) -> Result<Experiment, ExperimentError> {
    parse_experiment_for(text, path, None)
}

/// Validates experiment TOML for `vehicle` when given: it flies that vehicle (model and
/// plant) unless its `[vehicle]` section names the same file, in which case it is used as
/// written. An experiment written for another joint count, or whose `plant_urdf` is a
/// variant of another vehicle, is [`ExperimentError::DoesNotFit`].
pub fn parse_experiment_for(
    text: &str,
    path: &Path,
    vehicle: Option<&Vehicle>,
) -> Result<Experiment, ExperimentError> {
    let raw: RawExperiment = toml::from_str(text).map_err(|e| ExperimentError::Parse {
        path: path.to_path_buf(),
        reason: e
            .to_string()
            .trim_end()
            .replace('\n', " ")
            .replace("  ", " "),
    })?;
    let ctx = Ctx { path };
    let (model_vehicle, plant_vehicle, substituted) = sections::vehicles(&ctx, &raw, vehicle)?;
    let layout = model_vehicle.layout();
    let initial_state = sections::initial_state(&ctx, &raw.initial, &layout)?;
    let sim = sections::simulation(&ctx, &raw.simulation)?;
    let (duration, engine_dt) = (sim.duration, sim.plant.dt);
    let reference = sections::reference(&ctx, &raw.reference, &layout, duration)?;
    let controller = sections::controller(&ctx, &raw.controller, &layout, sim.control_dt)?;
    let criteria = sections::criteria(&ctx, &raw.criteria, duration)?;
    // Every pose inside the joint limits; on a vehicle the experiment was not written for,
    // clear of the ground and the base too (else it does not fit: the main command skips it).
    let waypoints_written = raw.reference.waypoint.is_some();
    let fits = fit::joint_limits(
        &model_vehicle,
        &initial_state,
        &reference,
        waypoints_written,
    )
    .and_then(|()| match substituted {
        true => fit::geometry(&plant_vehicle, &reference, &criteria, waypoints_written),
        false => Ok(()),
    });
    if let Err(m) = fits {
        return Err(match substituted {
            true => ExperimentError::DoesNotFit {
                path: path.to_path_buf(),
                vehicle: format!(
                    "{} ({})",
                    model_vehicle.name,
                    model_vehicle.source.display()
                ),
                reason: format!("{}: {}", m.key, m.problem),
                needs_capability: false,
            },
            false => ctx.invalid(&m.key, m.problem),
        });
    }
    let (estimator, imu, feedback) =
        estimation_sections(&ctx, &raw, &model_vehicle, &sim, controller.offset_free)?;
    let disturbances = sections::disturbances(&ctx, &raw.disturbance, duration)?;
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
            &plant_vehicle,
            (reference.waypoints[0].pose.position[2], duration),
            &sensor_names,
        )?,
    };
    if controller.rotor_failure_known && plant_effects.rotor_failures.is_empty() {
        return Err(ctx.invalid(
            "controller.rotor_failure_known",
            "no [[plant.rotor_failure]] is given for the controller to know of",
        ));
    }
    let has_rmse = criteria.max_position_rmse.is_some()
        || criteria.max_attitude_rmse.is_some()
        || criteria.max_joint_rmse.is_some();
    if has_rmse && estimator.is_none() {
        return Err(ctx.invalid(
            "criteria",
            "estimation RMSE criteria need an [estimator] section",
        ));
    }
    if criteria.count() == 0 {
        return Err(ctx.invalid(
            "criteria",
            "no criterion is set: a run without one cannot fail, so it would pass whatever it did; give at least one bound (e.g. max_position_error)",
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
        initial_state,
        reference,
        duration,
        plant: sim.plant,
        controller,
        feedback,
        criteria,
        estimator,
        imu,
        disturbances,
        plant_effects,
        campaign: raw.campaign.clone(),
    })
}

/// `[estimator]`, `[imu]` and the feedback: the estimator and IMU validated against the run's
/// rates, offset-free control only with disturbance states, estimate feedback only with an
/// estimator.
fn estimation_sections(
    ctx: &Ctx,
    raw: &RawExperiment,
    vehicle: &Vehicle,
    sim: &sections::Simulation,
    offset_free: bool,
) -> Result<(Option<EstimatorSpec>, Option<ImuSetup>, Feedback), ExperimentError> {
    let (duration, engine_dt) = (sim.duration, sim.plant.dt);
    let estimator = raw
        .estimator
        .as_ref()
        .map(|e| {
            estimation::estimator_spec(
                ctx,
                e,
                raw.imu.as_ref(),
                vehicle,
                sim.control_dt,
                engine_dt,
                duration,
            )
        })
        .transpose()?;
    if offset_free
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
        .map(|i| estimation::imu_setup(ctx, i, engine_dt, estimator.as_ref().map(|e| e.config.dt)))
        .transpose()?;
    let feedback = raw.simulation.feedback.unwrap_or(if estimator.is_some() {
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
    Ok((estimator, imu, feedback))
}
