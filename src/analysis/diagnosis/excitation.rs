//! The identification flights: the engine plant flown through the identification profiles
//! (`agreement::profiles::identification_profile`), and at every sample the state, the
//! inputs held over the next step and the engine's generalized accelerations there.
//!
//! The accelerations are taken as the per-term check takes them
//! (`agreement::per_term::acceleration_discrepancy`): from the recorded state, one engine step
//! at h = 1e-6 s and one at 2h, each a first-order velocity change, Richardson-extrapolated as
//! 2 a(h) − a(2h) (error ~1e-9 relative), not as the flight's own (v_{k+1} − v_k)/dt, which is
//! the acceleration plus O(dt).

use crate::analysis::agreement::profiles::{
    identification_profile, leaves_bounds, InputProfile, ProfileLevel, MAX_LEVEL,
};
use crate::analysis::agreement::Trajectory;
use crate::model::Model;
use crate::plant::{EnginePlant, PlantConfig, PlantError};
use crate::vehicle::state::StateLayout;
use crate::vehicle::Vehicle;
use serde::Serialize;

/// One recorded sample: the state, the inputs over the next step, the accelerations.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// x = [ξ; ξ̇] (as recorded: with the pose noise when it was added).
    pub state: Vec<f64>,
    /// F = [T; τ] held over the step from this sample.
    pub inputs: Vec<f64>,
    /// ξ̈ from the engine at the true state.
    pub accelerations: Vec<f64>,
}

/// One identification flight as flown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Flight {
    /// The profile's name.
    pub profile: String,
    /// The level it was flown at (see `ProfileLevel`).
    pub level: usize,
    /// Why each lower level was refused.
    pub refused: Vec<String>,
    /// Samples recorded.
    pub samples: usize,
    /// rad: the range each joint swept (max − min).
    pub joint_sweep: Vec<f64>,
    /// rad: the largest roll and pitch magnitude.
    pub max_tilt: f64,
}

/// s: the engine step of the flights.
pub const FLIGHT_STEP: f64 = 1e-3;
/// s: the sampling period of the recorded samples.
pub const SAMPLE_PERIOD: f64 = 0.01;
/// s: the Richardson step of the accelerations.
const ACCELERATION_STEP: f64 = 1e-6;
/// Identification profiles flown (the standard profiles' three poses).
pub const FLIGHTS: usize = 3;

/// Why the identification flights could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum ExcitationError {
    /// The engine failed.
    #[error("identification flight '{profile}': {source}")]
    Engine {
        /// The profile.
        profile: String,
        /// The plant's error.
        source: PlantError,
    },
    /// The profile could not be generated from the model.
    #[error("identification profile {which}: {source}")]
    Profile {
        /// The pose index.
        which: usize,
        /// Why.
        source: crate::analysis::agreement::profiles::ProfileError,
    },
}

/// The engine's ξ̈ at (x, F): 2 a(h) − a(2h) from two plants at steps h and 2h.
fn accelerations(
    fine: &mut EnginePlant,
    coarse: &mut EnginePlant,
    layout: &StateLayout,
    x: &[f64],
    inputs: &[f64],
) -> Result<Vec<f64>, PlantError> {
    let mut a = vec![0.0; layout.nq()];
    for (plant, weight) in [(fine, 2.0), (coarse, -1.0)] {
        plant.set_state(x)?;
        let x0 = plant.state();
        plant.step(inputs)?;
        let x1 = plant.state();
        let h = plant.config().dt;
        for (k, i) in layout.velocities().enumerate() {
            a[k] += weight * (x1[i] - x0[i]) / h;
        }
    }
    Ok(a)
}

/// Flies `profile` on a fresh engine plant of `vehicle`; returns the trajectory on the sample
/// grid (for the bounds check) and the samples.
fn fly(
    vehicle: &Vehicle,
    profile: &InputProfile,
    gravity: f64,
) -> Result<(Trajectory, Vec<Sample>), PlantError> {
    let config = |dt| PlantConfig {
        dt,
        substeps: 1,
        gravity,
    };
    let mut plant = EnginePlant::new(vehicle, config(FLIGHT_STEP))?;
    let mut fine = EnginePlant::new(vehicle, config(ACCELERATION_STEP))?;
    let mut coarse = EnginePlant::new(vehicle, config(2.0 * ACCELERATION_STEP))?;
    let layout = plant.layout();
    plant.set_state(&profile.initial_state)?;
    let per_sample = (SAMPLE_PERIOD / FLIGHT_STEP).round() as usize;
    let count = (profile.duration / SAMPLE_PERIOD).round() as usize;
    let mut inputs = profile.trim_inputs.clone();
    let (mut traj, mut samples) = (Trajectory::default(), Vec::with_capacity(count));
    for s in 0..count {
        for k in 0..per_sample {
            let t = (s * per_sample + k) as f64 * FLIGHT_STEP;
            let x = plant.state();
            profile.inputs_at(t, &x, &mut inputs);
            if k == 0 {
                if x.iter().chain(&inputs).any(|v| !v.is_finite()) {
                    traj.time.push(t);
                    traj.states.push(x);
                    return Ok((traj, samples));
                }
                let a = accelerations(&mut fine, &mut coarse, &layout, &x, &inputs)?;
                traj.time.push(t);
                traj.states.push(x.clone());
                samples.push(Sample {
                    state: x,
                    inputs: inputs.clone(),
                    accelerations: a,
                });
            }
            plant.step(&inputs)?;
        }
    }
    Ok((traj, samples))
}

/// The flight record of a trajectory.
fn summarize(vehicle: &Vehicle, traj: &Trajectory) -> (Vec<f64>, f64) {
    let layout = vehicle.layout();
    let sweep = (0..vehicle.n_joints())
        .map(|j| {
            let q = traj.states.iter().map(|x| x[layout.joint(j)]);
            let (lo, hi) = q.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            hi - lo
        })
        .collect();
    let tilt = traj
        .states
        .iter()
        .flat_map(|x| layout.tilt().map(|i| x[i].abs()))
        .fold(0.0f64, f64::max);
    (sweep, tilt)
}

/// Flies the identification profiles on the engine plant of `plant_vehicle`, designed on
/// `design` (the rigid-body model of the model's parameters), each at the lowest level whose
/// flight stays within the agreement profiles' bounds. Flights run in parallel.
pub fn identification_flights(
    plant_vehicle: &Vehicle,
    design: &Model,
    design_vehicle: &Vehicle,
) -> Result<Vec<(Flight, Vec<Sample>)>, ExcitationError> {
    use rayon::prelude::*;
    let layout = design.layout();
    (0..FLIGHTS)
        .into_par_iter()
        .map(|which| {
            let mut refused = Vec::new();
            let mut level = 0;
            loop {
                let profile =
                    identification_profile(design_vehicle, design, which, ProfileLevel::new(level))
                        .map_err(|source| ExcitationError::Profile { which, source })?;
                let (traj, samples) =
                    fly(plant_vehicle, &profile, design.gravity()).map_err(|source| {
                        ExcitationError::Engine {
                            profile: profile.name.clone(),
                            source,
                        }
                    })?;
                let left = leaves_bounds(plant_vehicle, &layout, &profile, &traj);
                match left {
                    Some(why) if level < MAX_LEVEL => {
                        refused.push(format!("level {level}: {why}"));
                        level += 1;
                    }
                    _ => {
                        let samples = match left {
                            // A flight that leaves the bounds at every level is not used: its
                            // samples may hold a joint at its stop, which the model knows nothing of.
                            Some(why) => {
                                refused
                                    .push(format!("level {level}: {why}; the flight is not used"));
                                Vec::new()
                            }
                            None => samples,
                        };
                        let (joint_sweep, max_tilt) = summarize(plant_vehicle, &traj);
                        let flight = Flight {
                            profile: profile.name.clone(),
                            level,
                            refused,
                            samples: samples.len(),
                            joint_sweep,
                            max_tilt,
                        };
                        return Ok((flight, samples));
                    }
                }
            }
        })
        .collect()
}
