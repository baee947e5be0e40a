//! Time-stepping runs on the engine plant: the closed loop ([`closed_loop`]) producing a
//! [`trace::Trace`], and open-loop flights; no I/O here.

use crate::plant::{EnginePlant, PlantError};
pub mod closed_loop;
pub mod trace;

/// Which state the controller is fed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Feedback {
    /// The engine's true state.
    Truth,
    /// The estimator's estimate (needs an `[estimator]` section).
    Estimate,
}

/// An open-loop flight: time, state and the inputs held from that sample on.
#[derive(Clone, Debug, Default)]
pub struct OpenLoopTrace {
    /// s: the time of each sample.
    pub time: Vec<f64>,
    /// The plant state x at each sample (paper order).
    pub state: Vec<Vec<f64>>,
    /// The inputs F at each sample (the constant inputs of the flight).
    pub inputs: Vec<Vec<f64>>,
}

/// Flies the plant from its current state with constant `inputs` for `duration` seconds,
/// sampling the state every `sample_every` engine steps (and at the end).
pub fn fly_constant_inputs(
    plant: &mut EnginePlant,
    inputs: &[f64],
    duration: f64,
    sample_every: usize,
) -> Result<OpenLoopTrace, PlantError> {
    let dt = plant.config().dt;
    let steps = (duration / dt).round() as usize;
    let mut trace = OpenLoopTrace::default();
    let sample_every = sample_every.max(1);
    for k in 0..=steps {
        if k % sample_every == 0 || k == steps {
            trace.time.push(plant.time());
            trace.state.push(plant.state());
            trace.inputs.push(inputs.to_vec());
        }
        if k < steps {
            plant.step(inputs)?;
        }
    }
    Ok(trace)
}
