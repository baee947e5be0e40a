//! Smooth references from the experiment file: splines through waypoints and parametric
//! paths parse into schedules whose setpoints follow them, fly on the engine, and bad
//! parameters are refused naming the key.

mod common;

use common::manifest;
use muav_validate::control::trajectory::Curve;
use muav_validate::experiment::{
    load_experiment, parse_experiment, Experiment, ExperimentError, Feedback,
};
use muav_validate::run::{run_experiment, RunOutcome};

/// `experiments/<file>` with `from` replaced by `to` and its `../urdf/` paths made absolute.
fn edited(file: &str, from: &str, to: &str) -> Result<Experiment, ExperimentError> {
    let text = std::fs::read_to_string(manifest("experiments").join(file)).unwrap();
    assert!(text.contains(from), "{from}");
    let text = text
        .replacen(from, to, 1)
        .replace("../urdf/", &format!("{}/", manifest("urdf").display()));
    parse_experiment(&text, &manifest("experiments").join("edited.toml"))
}

const PAPER_REFERENCE: &str = "[reference]
position = [0.0, 0.0, 2.0]        # m
yaw_deg = 0.0
joints_deg = [0.0, 90.0]
";

fn circle(extra: &str) -> String {
    format!(
        "[reference]
yaw_deg = 0.0
joints_deg = [0.0, 90.0]

[reference.path]
kind = \"circle\"
center = [0.0, 0.0, 2.0]
radius = 1.0
period = 10.0
ramp = 2.0
{extra}
"
    )
}

#[test]
fn a_circle_path_parses_into_the_setpoint_and_flies() {
    let mut e = edited("paper_case.toml", PAPER_REFERENCE, &circle("")).unwrap();
    let path = e.reference.path.clone().expect("the path");
    assert_eq!(path.curve, Curve::Circle);
    let layout = e.model_vehicle.layout();
    let x = e.reference.setpoint(&layout, 7.0);
    let p = path.position_jets(7.0);
    for (k, i) in layout.position().enumerate() {
        assert_eq!(x[i], p[k][0]);
    }
    for (k, i) in layout.linear_velocity().enumerate() {
        assert_eq!(x[i], p[k][1]);
    }
    // The first pose is the path's start: the vehicle starts on the circle.
    assert_eq!(e.reference.waypoints[0].pose.position, [1.0, 0.0, 2.0]);
    // Flown with the true state for 12 s (the paper case's weights, about the trim along
    // the circle; the paper case starts 1.2 m from the circle and its integrators are still
    // settling at 6 s): it follows the circle.
    e.duration = 12.0;
    e.criteria.from_time = 6.0;
    let out = run_experiment(&e, Feedback::Truth, false).unwrap();
    let worst = out.metrics.max_position_error_in_window;
    println!("circle, truth feedback, paper weights: worst position error {worst:.4} m from 6 s");
    assert!(worst.is_finite() && worst < 0.1, "{worst}");
}

/// The RMS of the base position error per axis (X, Y, Z) from `from` s.
fn rms_per_axis(out: &RunOutcome, e: &Experiment, from: f64) -> [f64; 3] {
    let layout = e.model_vehicle.layout();
    let t = &out.engine;
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for (k, time) in t.time.iter().enumerate() {
        if *time < from {
            continue;
        }
        n += 1;
        for (axis, i) in layout.position().enumerate() {
            sum[axis] += (t.truth[k][i] - t.setpoint[k][i]).powi(2);
        }
    }
    assert!(n > 100, "{n} samples in the window");
    sum.map(|s| (s / n as f64).sqrt())
}

#[test]
fn the_circle_flown_about_its_trim_tracks_within_2_mm_per_axis_and_the_waypoint_one_does_not() {
    let e = load_experiment(&manifest("experiments").join("circle_tracking.toml")).unwrap();
    assert!(e.reference.path.is_some());
    let out = run_experiment(&e, Feedback::Truth, false).unwrap();
    assert!(out.diverged.is_none(), "{:?}", out.diverged);
    let rms = rms_per_axis(&out, &e, 5.0);
    println!("circle_tracking, LQR-I about the trim, truth: RMS per axis {rms:?} m from 5 s");
    // The acceptance bound: 2 mm per axis with the default (the fixture's) weights.
    assert!(rms.iter().all(|r| *r <= 2e-3), "{rms:?}");

    // The same circle as 161 linear waypoints: no acceleration in the reference, the trims
    // level at rest, so only the error can tilt the vehicle (4.0 cm per axis).
    let w = load_experiment(&manifest("tests/data").join("circle_waypoints.toml")).unwrap();
    let out = run_experiment(&w, Feedback::Truth, false).unwrap();
    let baseline = rms_per_axis(&out, &w, 5.0);
    println!("circle as linear waypoints, truth: RMS per axis {baseline:?} m from 5 s");
    assert!(baseline[0] > 0.02 && baseline[1] > 0.02, "{baseline:?}");
}

#[test]
fn a_circle_too_fast_for_the_thrust_or_the_tilt_bound_is_refused_naming_time_and_input() {
    // 2.5 s per lap: 6.3 m/s² toward the centre, a 33° tilt; reached over the 2 s ramp the
    // roll acceleration needs a rotor to pull first.
    let e = edited("circle_tracking.toml", "period = 10.0", "period = 2.5").unwrap();
    let err = e.controller(&muav_validate::model::Model::new(
        &e.model_vehicle,
        e.plant.gravity,
    ));
    let text = err.err().expect("refused").to_string();
    assert!(
        text.contains("the reference at t = ") && text.contains("needs rotor_"),
        "{text}"
    );
}

#[test]
fn minimum_jerk_waypoints_build_splines_through_the_waypoints() {
    for kind in ["minimum_jerk", "minimum_snap"] {
        let e = edited(
            "waypoint_tour.toml",
            "interpolation = \"linear\"",
            &format!("interpolation = \"{kind}\""),
        )
        .unwrap();
        assert!(e.reference.splines.is_some(), "{kind}");
        let layout = e.model_vehicle.layout();
        for w in &e.reference.waypoints {
            let x = e.reference.setpoint(&layout, w.time);
            for (k, i) in layout.position().enumerate() {
                assert!(
                    (x[i] - w.pose.position[k]).abs() < 1e-9,
                    "{kind} at {}",
                    w.time
                );
            }
        }
        let jets = e.reference.jets(4.0);
        assert!(
            jets.position[0][2].abs() > 0.0,
            "{kind}: accelerating mid-tour"
        );
    }
}

#[test]
fn bad_paths_and_splines_are_refused_naming_the_key() {
    let cases: Vec<(String, &str)> = vec![
        (circle("rise = 0.5"), "reference.path.rise"),
        (
            circle("").replace("kind = \"circle\"", "kind = \"helix\""),
            "reference.path.rise",
        ),
        (
            circle("").replace("radius = 1.0", "radius = -1.0"),
            "reference.path.radius",
        ),
        (
            circle("").replace("period = 10.0", "period = 0.0"),
            "reference.path.period",
        ),
        (
            circle("").replace("ramp = 2.0", "ramp = -1.0"),
            "reference.path.ramp",
        ),
        (
            circle("").replace("kind = \"circle\"", "kind = \"square\""),
            "kind",
        ),
        (
            circle("").replace("[reference]\n", "[reference]\nposition = [0.0, 0.0, 2.0]\n"),
            "reference.path",
        ),
        (
            "[reference]
interpolation = \"minimum_snap\"

[[reference.waypoint]]
time = 0.0
position = [0.0, 0.0, 2.0]
yaw_deg = 0.0
joints_deg = [0.0, 90.0]
"
            .to_string(),
            "reference.interpolation",
        ),
    ];
    for (reference, key) in cases {
        let err = edited("paper_case.toml", PAPER_REFERENCE, &reference)
            .err()
            .unwrap_or_else(|| panic!("accepted: {reference}"));
        let text = err.to_string();
        assert!(text.contains(key), "{key} not named: {text}");
    }
}
