//! The engine hover check of the main command: the vehicle's static trim (analytic model) at
//! 1 m, flown open loop on the engine plant for 5 s with the trim's constant inputs. An exact
//! equilibrium of the model is one of the engine only if both describe the same vehicle, so
//! any drift beyond rounding is an imbalance between the trim and the engine.

use crate::control::trim::{static_trim, InputLimits, TrimError};
use crate::model::Model;
use crate::output::rrd::{Blueprint, Layout, RecordError, Recording, View, ViewKind};
use crate::plant::{EnginePlant, PlantConfig, PlantError};
use crate::sim::{fly_constant_inputs, OpenLoopTrace};
use crate::vehicle::{world_poses, Vehicle, STANDARD_GRAVITY};
use std::path::{Path, PathBuf};

/// Seconds of hover flown.
pub const HOVER_DURATION: f64 = 5.0;

/// m and rad: the engine holds an exact equilibrium to rounding (about 1e-10 over 10 s in the
/// fidelity tests); 1e-6 flags any real imbalance between the trim and the engine (a 1 %
/// thrust error moves the base by about 1.2 m in 5 s).
pub const HOVER_TOLERANCE: f64 = 1e-6;

/// Engine steps between samples of the trace (50 Hz at the engine's 1 kHz).
const SAMPLE_EVERY: usize = 20;

/// Why the hover check could not run, or failed in flight.
#[derive(Debug, thiserror::Error)]
pub enum HoverError {
    /// No static trim was found for the model vehicle (`vehicle`: its file).
    #[error("{vehicle}: {source}")]
    Trim {
        /// The vehicle file.
        vehicle: PathBuf,
        /// The underlying error.
        source: TrimError,
    },
    /// The engine plant of `vehicle` could not be built or set to the trim state.
    #[error("{vehicle}: {source}")]
    Plant {
        /// The plant vehicle's file.
        vehicle: PathBuf,
        /// The plant's error.
        source: PlantError,
    },
    /// The engine failed during the flight (a validation failure, not bad input).
    #[error("engine hover: {0}")]
    Flight(PlantError),
}

/// The hover flown and its verdict.
#[derive(Debug)]
pub struct HoverCheck {
    /// s: the hover flown.
    pub duration: f64,
    /// Largest |p − p_trim| of any position coordinate over the flight (m).
    pub max_position_error: f64,
    /// Largest deviation of any attitude angle or joint from the trim (rad).
    pub max_angle_error: f64,
    /// m and rad: the bound on both errors.
    pub tolerance: f64,
    /// Whether both errors are below the tolerance.
    pub passed: bool,
    /// The flight, sampled at 50 Hz.
    pub trace: OpenLoopTrace,
}

/// Trims `model_vehicle` (the analytic model) at 1 m, yaw 0, joints 0, and flies that trim on
/// the engine built from `plant_vehicle` (the same vehicle for the main command's check; a
/// different one shows the check failing).
pub fn hover_check(
    model_vehicle: &Vehicle,
    plant_vehicle: &Vehicle,
) -> Result<HoverCheck, HoverError> {
    let model = Model::new(model_vehicle, STANDARD_GRAVITY);
    let zeros = vec![0.0; model_vehicle.n_joints()];
    let limits = InputLimits::from_vehicle(model_vehicle);
    let trim = static_trim(&model, &limits, [0.0, 0.0, 1.0], 0.0, &zeros).map_err(|source| {
        HoverError::Trim {
            vehicle: model_vehicle.source.clone(),
            source,
        }
    })?;
    let plant_error = |source| HoverError::Plant {
        vehicle: plant_vehicle.source.clone(),
        source,
    };
    let mut plant = EnginePlant::new(plant_vehicle, PlantConfig::default()).map_err(plant_error)?;
    plant.set_state(&trim.state).map_err(plant_error)?;
    let trace = fly_constant_inputs(&mut plant, &trim.inputs, HOVER_DURATION, SAMPLE_EVERY)
        .map_err(HoverError::Flight)?;
    let l = model.layout();
    let (mut max_position_error, mut max_angle_error) = (0.0f64, 0.0f64);
    for x in &trace.state {
        for i in l.coordinates() {
            let e = (x[i] - trim.state[i]).abs();
            if l.position().contains(&i) {
                max_position_error = max_position_error.max(e);
            } else {
                max_angle_error = max_angle_error.max(e);
            }
        }
    }
    Ok(HoverCheck {
        duration: HOVER_DURATION,
        max_position_error,
        max_angle_error,
        tolerance: HOVER_TOLERANCE,
        passed: max_position_error < HOVER_TOLERANCE && max_angle_error < HOVER_TOLERANCE,
        trace,
    })
}

/// Writes the hover's recording (the vehicle's poses, its position and rotor thrusts over
/// time, with a default layout of the three) to `path`, complete or not at all.
pub fn record_hover(
    path: &Path,
    vehicle: &Vehicle,
    check: &HoverCheck,
) -> Result<PathBuf, RecordError> {
    let l = vehicle.layout();
    let limits = InputLimits::from_vehicle(vehicle);
    let recording = Recording::create(path, "muav-validate")?;
    recording.log_vehicle_shapes("world/engine", vehicle, None);
    let trace = &check.trace;
    for ((t, x), u) in trace.time.iter().zip(&trace.state).zip(&trace.inputs) {
        recording.set_time(*t);
        recording.log_vehicle_poses("world/engine", vehicle, &world_poses(vehicle, x));
        for i in l.position() {
            recording.log_scalar(&format!("plots/position/{}", l.channel_name(i)), x[i]);
        }
        for (name, thrust) in limits.names.iter().zip(u).take(l.n_rotors) {
            recording.log_scalar(&format!("plots/thrust/{name}"), *thrust);
        }
    }
    // The default layout: the vehicle beside its position and the rotors' thrusts.
    let plots = Layout::Vertical(
        vec![
            View::new(ViewKind::TimeSeries, "position [m]", "/plots/position").into(),
            View::new(ViewKind::TimeSeries, "rotor thrust [N]", "/plots/thrust").into(),
        ],
        vec![0.5, 0.5],
    );
    let blueprint = Blueprint {
        root: Layout::Horizontal(
            vec![
                View::new(ViewKind::Spatial3D, "world", "/world").into(),
                plots,
            ],
            vec![0.45, 0.55],
        ),
        timeline: Some("sim_time".into()),
        collapse_side_panels: true,
    };
    if let Err(e) = recording.send_blueprint(&blueprint) {
        recording.abandon();
        return Err(e);
    }
    recording.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;

    fn vehicle(path: &str) -> Vehicle {
        load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
    }

    /// The shipped vehicle's trim holds on the engine to rounding; flown on a plant with
    /// heavier links (a model that does not describe the engine's vehicle), the same trim
    /// drifts far beyond the tolerance and the check fails.
    #[test]
    fn the_hover_holds_on_its_own_engine_and_fails_on_a_heavier_plant() {
        let v = vehicle("urdf/muav.urdf");
        let own = hover_check(&v, &v).unwrap();
        assert!(own.passed, "{own:?}");
        assert!(own.max_position_error < 1e-8 && own.max_angle_error < 1e-8);
        assert_eq!(own.trace.time.len(), own.trace.state.len());
        let heavy = hover_check(&v, &vehicle("tests/data/heavy_links.urdf")).unwrap();
        assert!(!heavy.passed);
        assert!(
            heavy.max_position_error > 1e3 * HOVER_TOLERANCE,
            "{heavy:?}"
        );
    }
}
