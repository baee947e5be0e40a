//! What only a fully actuated vehicle can do: `experiments/lateral_push.toml` flies the tilted
//! hexacopter 1 m sideways and holds a 3 N lateral push with the base level; the quadcopter
//! flown on the same file must tilt by the push's angle and fails, with the reason.

mod common;

use common::manifest;
use muav_validate::experiment::{load_experiment, load_experiment_for, ExperimentError, Feedback};
use muav_validate::run::run_experiment;
use muav_validate::vehicle::load_urdf;

/// deg: the largest roll or pitch over the whole flight.
fn max_tilt_deg(out: &muav_validate::run::RunOutcome) -> f64 {
    out.engine
        .truth
        .iter()
        .map(|x| x[3].abs().max(x[4].abs()))
        .fold(0.0, f64::max)
        .to_degrees()
}

#[test]
fn the_tilted_hexacopter_holds_the_push_level_and_the_quadcopter_must_tilt() {
    let exp = load_experiment(&manifest("experiments/lateral_push.toml")).unwrap();
    let out = run_experiment(&exp, Feedback::Truth, false).unwrap();
    let tilt = max_tilt_deg(&out);
    println!(
        "tilted hexacopter: max tilt {tilt:.4}° over the flight, passed {}",
        out.passed
    );
    assert!(out.passed, "{:?}", out.criteria);
    assert!(tilt < 0.5, "the base tilted {tilt:.3}°");

    // The quadcopter on the same file (the flag that refuses it taken out): it holds the push
    // only by leaning, atan(3 N / m g), and fails the attitude bound.
    let text = std::fs::read_to_string(manifest("experiments/lateral_push.toml"))
        .unwrap()
        .replace(
            "../urdf/hexa_tilted.urdf",
            &manifest("urdf/muav.urdf").display().to_string(),
        )
        .replace("full_actuation = true", "");
    let dir = std::env::temp_dir().join(format!("muav-lateral-push-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("lateral_push_quadcopter.toml");
    std::fs::write(&path, text).unwrap();
    let quad = load_experiment(&path).unwrap();
    let out = run_experiment(&quad, Feedback::Truth, false).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let lean = (3.0f64 / (4.74 * 9.81)).atan().to_degrees();
    let final_roll = out.engine.truth.last().unwrap()[3].to_degrees().abs();
    println!(
        "quadcopter: final roll {final_roll:.3}° (push angle {lean:.3}°), passed {}",
        out.passed
    );
    assert!(!out.passed);
    let attitude = out
        .criteria
        .iter()
        .find(|c| c.name == "max_attitude_error_deg")
        .unwrap();
    assert!(!attitude.passed && attitude.value > 0.5, "{attitude:?}");
    assert!(
        max_tilt_deg(&out) > 0.8 * lean,
        "the quadcopter leaned only {:.3}°",
        max_tilt_deg(&out)
    );

    // The main command does not fly it on a vehicle that is not fully actuated.
    let v = load_urdf(&manifest("urdf/muav.urdf")).unwrap();
    match load_experiment_for(&manifest("experiments/lateral_push.toml"), Some(&v)) {
        Err(ExperimentError::DoesNotFit { reason, .. }) => {
            assert!(reason.contains("rank 4"), "{reason}")
        }
        other => panic!("{:?}", other.map(|e| e.name)),
    }
}
