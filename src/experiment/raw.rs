//! The experiment file as written (serde), before validation. Unknown keys are rejected.

use crate::control::lqr::{ControllerKind, DesignDomain};
use crate::control::reference::Interpolation;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawExperiment {
    pub name: Option<String>,
    pub description: Option<String>,
    pub vehicle: RawVehicle,
    pub initial: RawInitial,
    pub reference: RawReference,
    pub simulation: RawSimulation,
    #[serde(default)]
    pub controller: RawController,
    #[serde(default)]
    pub criteria: RawCriteria,
    pub estimator: Option<RawEstimator>,
    pub imu: Option<RawImu>,
    pub plant: Option<RawPlant>,
    #[serde(default)]
    pub disturbance: Vec<RawDisturbance>,
    /// Validated by the campaign module (strictly, with its own schema).
    pub campaign: Option<toml::Table>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDisturbance {
    pub start: f64,
    pub duration: f64,
    pub force: Option<Vec<f64>>,
    pub torque: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEstimator {
    pub kind: Option<crate::estimate::EstimatorKind>,
    pub sqrt: Option<crate::estimate::SqrtMethod>,
    pub alpha: Option<f64>,
    pub beta: Option<f64>,
    pub kappa: Option<f64>,
    pub simplex_w0: Option<f64>,
    pub rate: Option<f64>,
    pub process_noise: Option<Vec<f64>>,
    pub measurement_noise: Option<Vec<f64>>,
    pub sensor_noise: Option<Vec<f64>>,
    pub dropout: Option<f64>,
    pub seed: Option<u64>,
    pub initial_position_error: Option<Vec<f64>>,
    pub initial_attitude_error_deg: Option<Vec<f64>>,
    pub initial_joint_error_deg: Option<Vec<f64>>,
    /// Prismatic joints' initial estimation errors (m), one per slider.
    pub initial_joint_error_m: Option<Vec<f64>>,
    pub initial_std_position: Option<f64>,
    pub initial_std_attitude_deg: Option<f64>,
    pub initial_std_joints_deg: Option<f64>,
    /// Prismatic joints' initial standard deviation (m).
    pub initial_std_joints_m: Option<f64>,
    pub initial_std_velocity: Option<f64>,
    pub initial_std_rates_deg: Option<f64>,
    pub rmse_from_time: Option<f64>,
    pub measurement_rate: Option<f64>,
    pub disturbance: Option<RawSelection>,
    pub disturbance_model: Option<RawDisturbanceModel>,
    pub payload: Option<RawPayload>,
}

/// `[estimator.payload]`: a point payload whose mass the filter estimates.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPayload {
    pub link: String,
    pub offset: Vec<f64>,
    pub initial_mass: Option<f64>,
    pub initial_std: f64,
    pub random_walk: f64,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlant {
    pub rotor_time_constant_up: Option<f64>,
    pub rotor_time_constant_down: Option<f64>,
    pub thrust_rate_limit: Option<f64>,
    pub actuator_delay: Option<f64>,
    #[serde(default)]
    pub sensor_latency: std::collections::BTreeMap<String, f64>,
    pub rotor_drag_in_plane: Option<f64>,
    pub rotor_drag_axial: Option<f64>,
    pub rotor_thrust_coefficient: Option<f64>,
    pub body_drag: Option<Vec<f64>>,
    pub wind: Option<Vec<f64>>,
    pub turbulence: Option<RawTurbulence>,
    pub ground_effect: Option<bool>,
    pub joint_viscous_friction: Option<Weight>,
    pub joint_coulomb_friction: Option<Weight>,
    pub rotor_failure: Option<Vec<RawRotorFailure>>,
}

/// `[[plant.rotor_failure]]`: a rotor (by name) stopping at a time.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotorFailure {
    pub rotor: String,
    pub time: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTurbulence {
    pub intensity: Option<Vec<f64>>,
    pub scale_length: Option<Vec<f64>>,
    pub wind_speed_20ft: Option<f64>,
    pub airspeed: Option<f64>,
    pub seed: Option<u64>,
}

/// `disturbance = "none" | "observable"` or a list of component names.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum RawSelection {
    Mode(String),
    List(Vec<String>),
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDisturbanceModel {
    pub force_random_walk: Option<f64>,
    pub torque_random_walk: Option<f64>,
    pub joint_random_walk: Option<f64>,
    pub initial_force: Option<Vec<f64>>,
    pub initial_torque: Option<Vec<f64>>,
    pub initial_joints: Option<Vec<f64>>,
    pub initial_std_force: Option<f64>,
    pub initial_std_torque: Option<f64>,
    pub initial_std_joints: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawImu {
    pub rate: f64,
    pub gyro_noise_density: Option<f64>,
    pub gyro_bias_random_walk: Option<f64>,
    pub accel_noise_density: Option<f64>,
    pub accel_bias_random_walk: Option<f64>,
    pub gyro_initial_bias: Option<Vec<f64>>,
    pub accel_initial_bias: Option<Vec<f64>>,
    pub estimate_biases: Option<bool>,
    pub gyro_bias_std: Option<f64>,
    pub accel_bias_std: Option<f64>,
    pub measurement_noise: Option<Vec<f64>>,
    pub dropout: Option<f64>,
    pub seed: Option<u64>,
    pub vertical_force: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicle {
    pub urdf: String,
    pub plant_urdf: Option<String>,
    pub full_actuation: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInitial {
    pub position: Vec<f64>,
    pub attitude_deg: Vec<f64>,
    pub joints_deg: Vec<f64>,
    /// Prismatic joints' positions (m), one per slider, when the arm has any.
    pub joints_m: Option<Vec<f64>>,
    pub velocity: Option<Vec<f64>>,
    pub attitude_rate_deg: Option<Vec<f64>>,
    pub joint_rates_deg: Option<Vec<f64>>,
    /// Prismatic joints' rates (m/s).
    pub joint_rates_m: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReference {
    pub position: Option<Vec<f64>>,
    pub yaw_deg: Option<f64>,
    pub joints_deg: Option<Vec<f64>>,
    pub joints_m: Option<Vec<f64>>,
    pub interpolation: Option<Interpolation>,
    pub waypoint: Option<Vec<RawWaypoint>>,
    pub path: Option<RawPath>,
}

/// `[reference.path]`: a parametric path for the base.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPath {
    pub kind: PathKind,
    pub center: Vec<f64>,
    pub radius: f64,
    pub period: f64,
    pub phase_deg: Option<f64>,
    pub ramp: Option<f64>,
    pub rise: Option<f64>,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PathKind {
    Circle,
    Lemniscate,
    Helix,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWaypoint {
    pub time: f64,
    pub position: Vec<f64>,
    pub yaw_deg: f64,
    pub joints_deg: Vec<f64>,
    pub joints_m: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSimulation {
    pub duration: f64,
    pub engine_dt: Option<f64>,
    pub substeps: Option<usize>,
    pub control_rate: Option<f64>,
    pub gravity: Option<f64>,
    pub feedback: Option<super::Feedback>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawController {
    pub kind: Option<ControllerKind>,
    pub design: Option<DesignDomain>,
    pub offset_free: Option<bool>,
    pub rotor_failure_known: Option<bool>,
    pub rotor_failure_detection_delay: Option<f64>,
    pub q: Option<RawStateWeights>,
    pub r: Option<RawInputWeights>,
}

/// A weight: one value for the whole group, or one per channel.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Weight {
    Scalar(f64),
    PerChannel(Vec<f64>),
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStateWeights {
    pub position: Option<Weight>,
    pub attitude: Option<Weight>,
    pub joints: Option<Weight>,
    pub velocity: Option<Weight>,
    pub attitude_rate: Option<Weight>,
    pub joint_rates: Option<Weight>,
    pub integral_position: Option<Weight>,
    pub integral_yaw: Option<Weight>,
    pub integral_joints: Option<Weight>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInputWeights {
    pub thrust: Option<Weight>,
    pub joint_torque: Option<Weight>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCriteria {
    pub from_time: Option<f64>,
    pub max_position_error: Option<f64>,
    pub max_attitude_error_deg: Option<f64>,
    pub max_joint_error_deg: Option<f64>,
    pub max_saturation_time: Option<f64>,
    pub max_position_rms: Option<f64>,
    pub max_attitude_rms_deg: Option<f64>,
    pub max_joint_rms_deg: Option<f64>,
    pub max_position_rmse: Option<f64>,
    pub max_attitude_rmse_deg: Option<f64>,
    pub max_joint_rmse_deg: Option<f64>,
    pub min_arm_clearance: Option<f64>,
    pub min_ground_clearance: Option<f64>,
    pub max_joint_limit_time: Option<f64>,
}
