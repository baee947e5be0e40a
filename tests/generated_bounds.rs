//! The generated experiments' bounds come from their own linear designs, before they fly
//! (`prediction::generated_bounds`): every vehicle's correct flight passes them, and a flight
//! with a detuned gain fails them.

mod common;

use common::manifest;
use muav_validate::analysis::prediction::{generated_set, GENERATED_MARGIN};
use muav_validate::experiment::Experiment;
use muav_validate::run::run_experiment;
use muav_validate::vehicle::load_urdf;

/// The vehicles CI flies the generated set for, and the paper's (whose shipped experiments
/// fit it, so the main command does not fly the set for it).
const VEHICLES: [&str; 5] = [
    "urdf/muav.urdf",
    "tests/data/arm_1dof.urdf",
    "tests/data/arm_3dof.urdf",
    "tests/data/muav_wrist.urdf",
    "tests/data/muav_yaw_shoulder.urdf",
];

/// The set generated for `file`, with its bounds.
fn set(file: &str) -> Vec<Experiment> {
    generated_set(&load_urdf(&manifest(file)).unwrap()).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Every bound is its prediction times the margin (or the floor), so a correct flight passes
/// each: measured over predicted printed for each figure (15 flights, about 10 s).
#[test]
fn a_correct_flight_passes_the_bounds_of_its_design() {
    let mut failed = Vec::new();
    for file in VEHICLES {
        for e in set(file) {
            let out = run_experiment(&e, e.feedback, false).unwrap();
            for c in out
                .criteria
                .iter()
                .filter(|c| !c.name.contains("clearance"))
            {
                let predicted = c.limit / GENERATED_MARGIN;
                println!(
                    "{file} {} {}: measured {:.3e}, bound {:.3e} ({:.2} of the prediction)",
                    e.name,
                    c.name,
                    c.value,
                    c.limit,
                    c.value / predicted.max(f64::MIN_POSITIVE)
                );
                if !c.passed {
                    failed.push(format!("{file} {} {}", e.name, c.name));
                }
            }
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

/// Planted: each experiment flown with a detuned gain, against the bounds set from the gains
/// as designed. The truth-fed ones with the controller's input weights 30× (a sluggish loop
/// that still holds the vehicle); the estimate-fed leg with the filter's gain detuned (its
/// measurement noise R* 100× too small), because its figures are noise-driven: the
/// controller's weights 30× or 1/30 leave them within the bounds (measured 0.3–0.6 of them),
/// the noise floor barely depending on the gain over that range.
#[test]
fn a_detuned_flight_fails_the_bounds_of_the_design() {
    for file in [
        "tests/data/arm_1dof.urdf",
        "tests/data/muav_yaw_shoulder.urdf",
    ] {
        for mut e in set(file) {
            if let Some(spec) = e.estimator.as_mut() {
                for r in spec.config.measurement_noise.iter_mut().flatten() {
                    *r *= 0.01;
                }
            } else {
                e.controller
                    .weights
                    .input
                    .iter_mut()
                    .for_each(|r| *r *= 30.0);
            }
            let out = run_experiment(&e, e.feedback, false).unwrap();
            for c in &out.criteria {
                println!(
                    "{file} {} detuned {}: {:.3e} against {:.3e}",
                    e.name, c.name, c.value, c.limit
                );
            }
            assert!(!out.passed, "{file} {}: {:#?}", e.name, out.criteria);
        }
    }
}
