//! The one trace type of a run: what the loop saw at every sample, no I/O.

use crate::sensor::Channel;
use serde::Serialize;

/// Why a run was stopped early.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceReason {
    /// A state channel became NaN or infinite.
    NonFinite,
    /// Roll or pitch beyond 80° (near the Euler singularity; no hovering vehicle recovers).
    Tilt,
    /// More than 1 km from the origin.
    Distance,
    /// The engine plant failed a step.
    Plant(String),
    /// The estimator failed (its error).
    Estimator(String),
    /// A component (controller, estimator, sensor) handed the loop numbers it cannot use:
    /// a non-finite input, a covariance that is not symmetric positive definite, a
    /// non-finite estimate. The run stops there; campaigns count it as `failed`.
    Fault(String),
}

impl std::fmt::Display for DivergenceReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DivergenceReason::NonFinite => write!(f, "non-finite state"),
            DivergenceReason::Tilt => write!(f, "tilt beyond 80°"),
            DivergenceReason::Distance => write!(f, "more than 1 km from the origin"),
            DivergenceReason::Plant(e) => write!(f, "{e}"),
            DivergenceReason::Estimator(e) => write!(f, "estimator failed: {e}"),
            DivergenceReason::Fault(e) => write!(f, "{e}"),
        }
    }
}

/// Where and why a run was stopped early.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    /// s
    pub time: f64,
    /// The first state channel out of bounds (none when the plant or the estimator failed).
    pub channel: Option<String>,
    /// Its value (SI, rad), when a channel is named.
    pub value: Option<f64>,
    /// Why the run was stopped.
    pub reason: DivergenceReason,
}

/// One sensor's measurements over a run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SensorTrace {
    /// The sensor's name.
    pub sensor: String,
    /// The sensor's channels, in the order of each row of `values`.
    pub channels: Vec<Channel>,
    /// s
    pub time: Vec<f64>,
    /// One row per sample (NaN for lost channels).
    pub values: Vec<Vec<f64>>,
}

/// The estimator's side of a run, sampled with the run (one row per sample).
#[derive(Clone, Debug, Default)]
pub struct EstimationTrace {
    /// The estimator's name.
    pub estimator: String,
    /// The plant-state part of the estimate x̂ (paper order).
    pub estimate: Vec<Vec<f64>>,
    /// Diagonal of P for the plant-state part.
    pub variance: Vec<Vec<f64>>,
    /// The estimator's extra states (disturbance, biases; see its augmentation) and their
    /// variances; empty rows when it has none.
    pub augmented: Vec<Vec<f64>>,
    /// Variances of the extra states, one row per sample.
    pub augmented_variance: Vec<Vec<f64>>,
    /// Names of the extra states, and their units (a disturbance force's N, a torque's N m,
    /// a sensor bias its channel's unit).
    pub augmented_names: Vec<String>,
    /// Units of the extra states.
    pub augmented_units: Vec<&'static str>,
    /// NIS summed over the updates of each sample, and the channels used (its dof).
    pub nis: Vec<(f64, usize)>,
    /// NEES (x̂ − x)ᵀ P⁻¹ (x̂ − x) of the plant-state part at each sample (empty when the run
    /// did not record consistency figures).
    pub nees: Vec<f64>,
    /// Smallest eigenvalue of P and |P − Pᵀ|max seen over the run.
    pub min_eigenvalue: f64,
    /// Largest |P − Pᵀ|max seen over the run.
    pub max_asymmetry: f64,
    /// Why the estimator stopped, if it failed.
    pub failure: Option<String>,
    /// Mean wall time per predict + updates (µs).
    pub step_micros: f64,
}

/// A closed-loop run: one row per sample (the estimator's period when a filter runs, else the
/// control period).
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// s
    pub time: Vec<f64>,
    /// True plant state.
    pub truth: Vec<Vec<f64>>,
    /// The reference's setpoint x*(t) at each sample's time.
    pub setpoint: Vec<Vec<f64>>,
    /// Inputs commanded from each sample on.
    pub inputs: Vec<Vec<f64>>,
    /// The controller clipped an input at its last update.
    pub saturated: Vec<bool>,
    /// The disturbance the controller could not cancel at its last update
    /// ([`crate::control::ControlStatus::uncancelled`]).
    pub uncancelled: Vec<f64>,
    /// s between samples.
    pub sample_period: f64,
    /// Where and why the run was stopped early; none for a run that went to its end.
    pub diverged: Option<Divergence>,
    /// The filter's estimate, when one runs (in the loop or beside it).
    pub estimation: Option<EstimationTrace>,
    /// Every sensor's measurements (at the samples they were handed to the estimator).
    pub measurements: Vec<SensorTrace>,
    /// The thrust the rotors delivered and the wind, per sample, when the plant models its
    /// actuators and environment (empty otherwise).
    pub actuators: Vec<crate::plant::actuated::ActuatorSample>,
    /// Every contact of a joint with its hard stop on the plant (empty: none reached).
    pub limit_contacts: Vec<crate::plant::LimitContact>,
}
