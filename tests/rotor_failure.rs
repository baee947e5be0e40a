//! Rotor failure (`experiments/rotor_failure.toml`: rotor 1 stops at 5 s, the controller told
//! of it). The PPNNPN hexacopter holds its hover within 0.5 m from 5 s after the failure; the
//! standard alternating hexacopter and the quadcopter, flown on the same failure, lose it,
//! each reported with the time it happened.

mod common;

use common::manifest;
use muav_validate::experiment::{load_experiment, load_experiment_for, ExperimentError, Feedback};
use muav_validate::run::{run_experiment, RunOutcome};
use muav_validate::vehicle::load_urdf;

const FAILURE_TIME: f64 = 5.0;
const BOUND: f64 = 0.5;

/// s: the first sample after the failure with the position error beyond the bound, or when
/// the run was stopped, whichever came first.
fn lost_at(out: &RunOutcome) -> Option<f64> {
    let t = &out.engine;
    let drift = t
        .time
        .iter()
        .zip(t.truth.iter().zip(&t.setpoint))
        .find(|(time, (x, r))| {
            **time >= FAILURE_TIME
                && (0..3).map(|i| (x[i] - r[i]).powi(2)).sum::<f64>().sqrt() > BOUND
        })
        .map(|(time, _)| *time);
    match (drift, out.diverged.as_ref().map(|d| d.time)) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn max_error_after(out: &RunOutcome, from: f64) -> f64 {
    let t = &out.engine;
    t.time
        .iter()
        .zip(t.truth.iter().zip(&t.setpoint))
        .filter(|(time, _)| **time >= from)
        .map(|(_, (x, r))| (0..3).map(|i| (x[i] - r[i]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn the_ppnnpn_hexacopter_survives_a_rotor_failure() {
    let exp = load_experiment(&manifest("experiments/rotor_failure.toml")).unwrap();
    let out = run_experiment(&exp, Feedback::Truth, false).unwrap();
    let after = max_error_after(&out, FAILURE_TIME + 5.0);
    let whole = max_error_after(&out, FAILURE_TIME);
    println!(
        "PPNNPN, rotor 1 out at {FAILURE_TIME} s: position error at most {whole:.4} m after the \
         failure, {after:.4} m from 5 s after it; passed {}",
        out.passed
    );
    assert!(out.passed, "{:?} {:?}", out.criteria, out.diverged);
    assert!(after <= BOUND);
    // The failure did happen: the rotor gives nothing from its time on.
    let i = out
        .engine
        .time
        .iter()
        .position(|t| *t > FAILURE_TIME + 0.1)
        .unwrap();
    let sample = &out.engine.actuators[i];
    assert_eq!(sample.thrust[0], 0.0);

    // Not told of the failure, the same controller keeps commanding the stopped rotor.
    let text = std::fs::read_to_string(manifest("experiments/rotor_failure.toml"))
        .unwrap()
        .replace("rotor_failure_known = true", "rotor_failure_known = false")
        .replace("rotor_failure_detection_delay = 0.1", "")
        .replace("../urdf/", &format!("{}/", manifest("urdf").display()));
    let dir = std::env::temp_dir().join(format!("muav-rotor-failure-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rotor_failure_unknown.toml");
    std::fs::write(&path, text).unwrap();
    let unaware = run_experiment(&load_experiment(&path).unwrap(), Feedback::Truth, false).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    println!(
        "PPNNPN, the failure not known to the controller: passed {}, lost at {:?} s, error \
         from 5 s after {:.4} m",
        unaware.passed,
        lost_at(&unaware),
        max_error_after(&unaware, FAILURE_TIME + 5.0)
    );
}

#[test]
fn the_standard_hexacopter_and_the_quadcopter_lose_the_hover_and_say_when() {
    for file in [
        "tests/data/rotor_failure_standard.toml",
        "tests/data/rotor_failure_quad.toml",
    ] {
        let exp = load_experiment(&manifest(file)).unwrap();
        let out = run_experiment(&exp, Feedback::Truth, false).unwrap();
        let lost = lost_at(&out);
        println!(
            "{file}: passed {}, lost at {lost:?} s (diverged: {:?}), criteria {:?}",
            out.passed, out.diverged, out.criteria
        );
        assert!(!out.passed, "{file} survived");
        let lost = lost.expect("a failed run left the bound or diverged");
        assert!(
            lost >= FAILURE_TIME,
            "{file}: lost at {lost} s, before the failure"
        );
    }
}

#[test]
fn the_failure_experiment_is_not_flown_on_a_vehicle_that_cannot_survive_it() {
    for urdf in ["urdf/hexa_firefly.urdf", "urdf/muav.urdf"] {
        let v = load_urdf(&manifest(urdf)).unwrap();
        match load_experiment_for(&manifest("experiments/rotor_failure.toml"), Some(&v)) {
            Err(ExperimentError::DoesNotFit {
                reason,
                needs_capability,
                ..
            }) => {
                // The quadcopter's arm has two joints: that reason comes first.
                println!("{urdf}: {reason}");
                assert!(
                    reason.contains("rotor_1") || reason.contains("arm joints"),
                    "{reason}"
                );
                if urdf.contains("hexa") {
                    assert!(
                        needs_capability && reason.contains("controllable"),
                        "{reason}"
                    );
                }
            }
            other => panic!("{urdf}: {other:?}"),
        }
    }
}
