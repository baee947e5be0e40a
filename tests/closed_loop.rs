//! LQR-I flying the engine plant with true-state feedback: the paper case, integral action
//! against a payload mismatch, and a time-varying reference.

use muav_validate::control::lqr::ControllerKind;
use muav_validate::experiment::{load_experiment, parse_experiment, Experiment, Feedback};
use muav_validate::run::metrics::tracking_error;
use muav_validate::run::run_experiment;
use muav_validate::vehicle::state::StateLayout;
use std::path::Path;

fn experiment(name: &str) -> Experiment {
    load_experiment(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("experiments")
            .join(name),
    )
    .unwrap()
}

/// Paper case, engine plant, truth feedback: from t = 15 s to 20 s, |p − p*| < 1 mm, |φ|,
/// |θ|, |ψ − ψ*| < 0.05°, |q − q*| < 0.05° (the paper reports "better than 2°" and 1°).
#[test]
fn paper_case_with_truth_feedback_meets_the_acceptance_bounds() {
    let exp = experiment("paper_case.toml");
    let out = run_experiment(&exp, Feedback::Truth, true).unwrap();
    let m = &out.metrics;
    println!(
        "window from 15 s: position {:.3e} m, attitude {:.3e} deg, joints {:.3e} deg; saturated {:.2} s",
        m.max_position_error_in_window,
        m.max_attitude_error_in_window.to_degrees(),
        m.max_joint_error_in_window.to_degrees(),
        m.saturation_time
    );
    for c in &m.channels {
        println!(
            "  {:<6} final {:+.3e} settling {:?} overshoot {:?}",
            c.channel, c.final_error, c.settling_time, c.overshoot_percent
        );
    }
    assert!(out.diverged.is_none());
    assert!(m.max_position_error_in_window < 1e-3);
    assert!(m.max_attitude_error_in_window < 0.05f64.to_radians());
    assert!(m.max_joint_error_in_window < 0.05f64.to_radians());
    assert!(out.passed);
    // The shadow run on the model converges too and ends at the same pose.
    let shadow = out.shadow.as_ref().unwrap();
    let last = shadow.truth.last().unwrap();
    let engine_last = out.engine.truth.last().unwrap();
    for i in 0..8 {
        assert!(
            (last[i] - engine_last[i]).abs() < 1e-4,
            "channel {i}: shadow {} vs engine {}",
            last[i],
            engine_last[i]
        );
    }
}

fn mismatch_run(kind: ControllerKind) -> (f64, f64) {
    let mut exp = experiment("payload_mismatch.toml");
    if kind == ControllerKind::Lqr {
        exp.controller.kind = ControllerKind::Lqr;
        exp.controller.weights.integral.clear();
    }
    let out = run_experiment(&exp, Feedback::Truth, false).unwrap();
    assert!(out.diverged.is_none());
    let layout = StateLayout::new(4, 2);
    let last = out.engine.time.len() - 1;
    let pos = (0..3)
        .map(|i| tracking_error(&layout, &out.engine, last, i).powi(2))
        .sum::<f64>()
        .sqrt();
    let joints = (6..8)
        .map(|i| tracking_error(&layout, &out.engine, last, i).abs())
        .fold(0.0, f64::max);
    (pos, joints)
}

/// Plant links 10 % heavier than the model's: plain LQR keeps a steady-state error, LQR-I
/// removes it (the paper's claim for integral action).
#[test]
fn integral_action_removes_the_steady_state_error_of_a_heavier_payload() {
    let (lqr_pos, lqr_q) = mismatch_run(ControllerKind::Lqr);
    let (lqri_pos, lqri_q) = mismatch_run(ControllerKind::LqrI);
    println!("final error, plant links +10 %: LQR {lqr_pos:.3e} m / {:.3e} deg; LQR-I {lqri_pos:.3e} m / {:.3e} deg", lqr_q.to_degrees(), lqri_q.to_degrees());
    // LQR: the trim is wrong for the heavier arm and nothing integrates the error away.
    assert!(lqr_pos > 1e-3 && lqr_q > 0.05f64.to_radians());
    // LQR-I: within the paper-case bounds, and at least 100× smaller.
    assert!(lqri_pos < 1e-4 && lqri_q < 0.01f64.to_radians());
    assert!(lqr_pos > 100.0 * lqri_pos && lqr_q > 100.0 * lqri_q);
}

/// The waypoint tour (position, yaw and arm motion, linear ramps): tracking error below
/// 0.1 m and 5° on every pose channel while the reference moves (the LQR-I follows the ramps
/// with the setpoint velocities), and the experiment's final criteria (2 mm, 0.1°, 0.1° from
/// 26 s) met.
#[test]
fn time_varying_reference_is_tracked() {
    let exp = experiment("waypoint_tour.toml");
    let out = run_experiment(&exp, Feedback::Truth, false).unwrap();
    let layout = StateLayout::new(4, 2);
    let mut worst_pos = 0.0f64;
    let mut worst_ang = 0.0f64;
    for k in 0..out.engine.time.len() {
        let pos = (0..3)
            .map(|i| tracking_error(&layout, &out.engine, k, i).powi(2))
            .sum::<f64>()
            .sqrt();
        let ang = (3..8)
            .map(|i| tracking_error(&layout, &out.engine, k, i).abs())
            .fold(0.0, f64::max);
        worst_pos = worst_pos.max(pos);
        worst_ang = worst_ang.max(ang);
    }
    println!(
        "waypoint tour: worst tracking error {worst_pos:.3e} m, {:.3} deg; criteria {:?}",
        worst_ang.to_degrees(),
        out.criteria
    );
    assert!(worst_pos < 0.1 && worst_ang < 5f64.to_radians());
    assert!(out.passed, "{:?}", out.criteria);
}

/// Bad experiment files are refused before anything runs, naming the key.
#[test]
fn experiment_errors_name_the_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let unknown = load_experiment(&dir.join("unknown_key.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        unknown.contains("unknown_key.toml") && unknown.contains("duraton"),
        "{unknown}"
    );
    let rate = load_experiment(&dir.join("bad_rate.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        rate.contains("simulation.control_rate") && rate.contains("whole number"),
        "{rate}"
    );
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/paper_case.toml"),
    )
    .unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/edited.toml");
    let bad = text.replace("joints_deg = [0.0, 55.0]", "joints_deg = [0.0]");
    let err = parse_experiment(&bad, &path).unwrap_err().to_string();
    assert!(
        err.contains("initial.joints_deg") && err.contains("needs 2"),
        "{err}"
    );
    let bad = text.replace("duration = 20.0", "duration = -1.0");
    let err = parse_experiment(&bad, &path).unwrap_err().to_string();
    assert!(
        err.contains("simulation.duration") && err.contains("positive"),
        "{err}"
    );
    let bad = text.replace("thrust = 0.16 ", "thrust = 0.0 ");
    let err = parse_experiment(&bad, &path).unwrap_err().to_string();
    assert!(err.contains("controller.r.thrust"), "{err}");
}

/// The gust and arm-swing experiments: the base stays close during the disturbance and the
/// arm motion (10 cm and 3 cm), and both settle to their criteria; the shadow model, which
/// does not know the gust, parts from the engine by at least the gust's displacement.
#[test]
fn gust_and_arm_swing_are_rejected() {
    for (name, bound) in [("hover_gust.toml", 0.1), ("arm_swing.toml", 0.03)] {
        let exp = experiment(name);
        let out = run_experiment(&exp, Feedback::Truth, true).unwrap();
        let layout = StateLayout::new(4, 2);
        let worst = (0..out.engine.time.len())
            .map(|k| {
                (0..3)
                    .map(|i| tracking_error(&layout, &out.engine, k, i).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let model_gap = out
            .engine_vs_model
            .iter()
            .take(3)
            .map(|d| d.max_difference)
            .fold(0.0, f64::max);
        println!("{name}: worst position error {worst:.3e} m, engine vs model {model_gap:.3e} m, criteria {:?}", out.criteria.iter().map(|c| (c.name.clone(), c.value)).collect::<Vec<_>>());
        assert!(worst < bound, "{name}: {worst}");
        assert!(out.passed, "{name}");
        if name == "hover_gust.toml" {
            assert!(
                model_gap > 0.01,
                "the model should not know the gust: {model_gap}"
            );
        } else {
            assert!(
                model_gap < 1e-3,
                "arm swing: engine and model closed loops agree: {model_gap}"
            );
        }
    }
}

/// An arm that sweeps through a propeller disk fails the experiment on clearance even though
/// the controller converges; the shipped arm motions keep their 5 mm.
#[test]
fn arm_through_a_propeller_fails_on_clearance() {
    let bad = load_experiment(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm_through_propeller.toml"),
    )
    .unwrap();
    let out = run_experiment(&bad, Feedback::Truth, false).unwrap();
    let clearance = out
        .criteria
        .iter()
        .find(|c| c.name == "min_arm_clearance")
        .unwrap();
    println!(
        "arm through the propeller: min clearance {:.3e} m; other criteria {:?}",
        out.min_arm_clearance,
        out.criteria
            .iter()
            .filter(|c| c.name != "min_arm_clearance")
            .map(|c| c.passed)
            .collect::<Vec<_>>()
    );
    assert!(!clearance.passed && out.min_arm_clearance == 0.0);
    assert!(
        out.criteria
            .iter()
            .filter(|c| c.name != "min_arm_clearance")
            .all(|c| c.passed),
        "the controller itself converges"
    );
    assert!(!out.passed);
    let swing = run_experiment(&experiment("arm_swing.toml"), Feedback::Truth, false).unwrap();
    assert!(swing.min_arm_clearance > 0.005 && swing.passed);
}
