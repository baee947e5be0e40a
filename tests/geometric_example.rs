//! The geometric-controller example (`examples/geometric_controller.rs`), a user's controller
//! written against the public API, keeps working: it flies the paper case, the waypoint tour
//! and the circle within their own criteria, writes the recordings and runs its campaign; on
//! the circle, with the reference's acceleration and jerk fed forward, it tracks within 1 mm
//! RMS per axis.

mod common;

#[path = "../examples/geometric_controller.rs"]
#[allow(dead_code)]
mod geometric_controller;

use geometric_controller::{parse_args, run, GeometricGains};
use muav_validate::output::rrd::read_recording;

#[test]
fn the_geometric_example_passes_both_experiments_records_them_and_runs_its_campaign() {
    let dir = common::tempdir().unwrap();
    let summary = run(dir.path(), true).unwrap();
    print!("{}", summary.table());

    let names: Vec<&str> = summary
        .experiments
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(names, ["paper_case", "waypoint_tour", "circle_tracking"]);
    for e in &summary.experiments {
        assert!(e.passed, "{}: {:?}", e.name, e.criteria);
        assert!(e.diverged.is_none(), "{}: {:?}", e.name, e.diverged);
        assert!(
            e.criteria.iter().all(|c| c.passed),
            "{}: every criterion of the file holds",
            e.name
        );
        let expected = dir.path().join(format!("geometric_{}.rrd", e.name));
        assert_eq!(e.recording, expected);
        let size = std::fs::metadata(&expected).unwrap().len();
        assert_eq!(size, e.recording_size);
        // A 20–30 s run at 100 Hz with the vehicle's meshes and every plot: megabytes.
        assert!(size > 500_000, "{}: recording of {size} bytes", e.name);
        let contents = read_recording(&expected).unwrap();
        for entity in ["/world/engine/base_link", "/events"] {
            assert!(
                contents.entity_paths.contains(entity),
                "{}: {entity} missing from the recording",
                e.name
            );
        }
        // The true state is plotted (whatever the plot layout names its groups).
        assert!(
            contents
                .entity_paths
                .iter()
                .any(|p| p.starts_with("/plots/") && p.ends_with("/X/truth")),
            "{}: no plot of the true X",
            e.name
        );
    }
    // The paper case judges its estimator too (the file's UKF runs beside the true-state loop),
    // and the joint-limit time that every run is judged on.
    assert_eq!(summary.experiments[0].criteria.len(), 9);
    // The circle, with acceleration and jerk feedforward: within 1 mm RMS per axis from 5 s
    // (the file's own bound is 2 cm, set for the estimate feedback).
    let circle = &summary.experiments[2];
    let rms = circle
        .criteria
        .iter()
        .find(|c| c.name == "max_position_rms")
        .expect("the circle bounds the RMS");
    println!(
        "geometric, circle, truth: worst per-axis RMS {:.3e} m",
        rms.value
    );
    assert!(rms.value <= 1e-3, "{} m", rms.value);

    let campaign = summary.campaign.as_ref().expect("the campaign ran");
    assert_eq!(
        campaign.trials, 16,
        "4 studies × 4 samples × 1 configuration"
    );
    assert_eq!(campaign.outcomes.len(), 1);
    let o = &campaign.outcomes[0];
    assert_eq!(o.trials, 16);
    assert_eq!(o.converged + o.saturated + o.failed + o.diverged, 16);
    assert_eq!(o.diverged, 0, "no trial diverges: {o:?}");
    assert!(summary.passed());
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let args = |a: &[&str]| parse_args(&a.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    assert_eq!(
        args(&[]).unwrap(),
        Some((std::path::PathBuf::from("recordings"), true))
    );
    assert_eq!(
        args(&["out", "--no-campaign"]).unwrap(),
        Some((std::path::PathBuf::from("out"), false))
    );
    assert_eq!(args(&["--help"]).unwrap(), None);
    assert!(args(&["--bogus"]).is_err());
    assert!(args(&["a", "b"]).is_err());
    let bad = GeometricGains {
        position_frequency: f64::NAN,
        ..GeometricGains::default()
    };
    assert!(bad.validate().is_err());
    let bad = GeometricGains {
        max_tilt: 2.0,
        ..GeometricGains::default()
    };
    assert!(bad.validate().is_err());
}

#[test]
fn the_allocation_is_the_models_rotor_mixer() {
    let exp = common::experiment("paper_case.toml");
    let model = muav_validate::model::Model::new(&exp.model_vehicle, exp.plant.gravity);
    let a = geometric_controller::rotor_allocation(&exp.model_vehicle).unwrap();
    // The model's allocation matrix, rows Fz Mx My Mz.
    let mixer = model.allocation_matrix().select_rows(&[2, 3, 4, 5]);
    assert!(
        (nalgebra::DMatrix::from_column_slice(4, 4, a.as_slice()) - mixer)
            .abs()
            .max()
            < 1e-15,
        "{a}"
    );
}
