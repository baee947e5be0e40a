//! Time-stepping runs on the engine plant, producing a [`Trace`]; no I/O here.

use crate::plant::{EnginePlant, PlantError};
use crate::rotation::rotation_zyx;
use crate::vehicle::Vehicle;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Sampled time series of a run: time, state and the inputs held from that sample on.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub time: Vec<f64>,
    pub state: Vec<Vec<f64>>,
    pub inputs: Vec<Vec<f64>>,
}

/// World poses of every body frame at state x (base, then links).
pub fn world_poses(vehicle: &Vehicle, x: &[f64]) -> Vec<Isometry3<f64>> {
    let r = rotation_zyx(x[3], x[4], x[5]);
    let base = Isometry3::from_parts(
        Translation3::from(Vector3::new(x[0], x[1], x[2])),
        UnitQuaternion::from_matrix(&r),
    );
    let n = vehicle.n_joints();
    vehicle
        .body_poses(&x[6..6 + n])
        .into_iter()
        .map(|p| base * p)
        .collect()
}

/// Flies the plant from its current state with constant `inputs` for `duration` seconds,
/// sampling the state every `sample_every` engine steps (and at the end).
pub fn fly_constant_inputs(
    plant: &mut EnginePlant,
    inputs: &[f64],
    duration: f64,
    sample_every: usize,
) -> Result<Trace, PlantError> {
    let dt = plant.config().dt;
    let steps = (duration / dt).round() as usize;
    let mut trace = Trace::default();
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

pub mod closed_loop;
