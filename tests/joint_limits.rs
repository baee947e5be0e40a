//! Joint limits: a pose outside them is bad input; on the engine a joint stops at its limit,
//! and the run reports the contact and fails on `max_joint_limit_time`.

mod common;

use muav_validate::experiment::{load_experiment, Feedback};
use muav_validate::run::run_experiment;
use std::process::Command;

/// `experiments/paper_case.toml` with its URDF path absolute and `edit` applied, in `dir`.
fn paper_case_with(dir: &std::path::Path, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(common::manifest("experiments/paper_case.toml")).unwrap();
    let urdf = common::manifest("urdf/muav.urdf");
    let text = text.replace(
        "urdf = \"../urdf/muav.urdf\"",
        &format!("urdf = \"{}\"", urdf.display()),
    );
    let path = dir.join("case.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

const ELBOW: &str =
    "<child link=\"link_2\"/>\n    <axis xyz=\"0 1 0\"/>\n    <limit lower=\"-2.6\" upper=\"2.6\"";

/// The paper's vehicle with its elbow's upper stop at 1.4 rad (80.2°), in `dir`.
fn tight_elbow(dir: &std::path::Path) -> std::path::PathBuf {
    let urdf = std::fs::read_to_string(common::manifest("urdf/muav.urdf")).unwrap();
    assert!(urdf.contains(ELBOW), "the elbow's limit line moved");
    let plant = dir.join("tight_elbow.urdf");
    std::fs::write(
        &plant,
        urdf.replace(ELBOW, &ELBOW.replace("upper=\"2.6\"", "upper=\"1.4\"")),
    )
    .unwrap();
    plant
}

/// The paper case, 6 s, flown on `plant`.
fn on_plant(dir: &std::path::Path, plant: &std::path::Path) -> std::path::PathBuf {
    paper_case_with(dir, |t| {
        t.replacen(
            "# plant_urdf = \"../tests/data/heavy_links.urdf\"",
            &format!("plant_urdf = \"{}\"", plant.display()),
            1,
        )
        .replace("duration = 20.0", "duration = 6.0")
        .replace("from_time = 15.0", "from_time = 4.0")
    })
}

#[test]
fn a_reference_outside_the_joint_limits_exits_2_naming_the_joint() {
    let dir = common::tempdir().unwrap();
    // The elbow is limited to ±2.6 rad (±148.97°).
    let path = paper_case_with(dir.path(), |t| {
        t.replacen("joints_deg = [0.0, 90.0]", "joints_deg = [0.0, 170.0]", 1)
    });
    let out = Command::new(env!("CARGO_BIN_EXE_muav-validate"))
        .args(["run", "--experiment"])
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for part in [
        "reference.joints_deg",
        "joint_2",
        "170.00°",
        "148.97°",
        "case.toml",
    ] {
        assert!(err.contains(part), "'{part}' missing from: {err}");
    }
    // The initial state is checked too.
    let path = paper_case_with(dir.path(), |t| {
        t.replacen("joints_deg = [0.0, 55.0]", "joints_deg = [-160.0, 55.0]", 1)
    });
    let err = load_experiment(&path).unwrap_err().to_string();
    assert!(
        err.contains("initial.joints_deg") && err.contains("joint_1"),
        "{err}"
    );
}

#[test]
fn the_engine_stops_a_joint_at_its_limit_and_the_run_reports_it() {
    let dir = common::tempdir().unwrap();
    // The plant's elbow stops at 1.4 rad (80.2°), short of the 90° reference the model (limits
    // ±2.6 rad) accepts: the controller drives the elbow into its stop and holds it there.
    let path = on_plant(dir.path(), &tight_elbow(dir.path()));
    let exp = load_experiment(&path).unwrap();
    let out = run_experiment(&exp, Feedback::Truth, false).unwrap();
    let contacts = &out.engine.limit_contacts;
    assert!(!contacts.is_empty(), "no contact recorded");
    let c = &contacts[0];
    assert_eq!((c.joint, c.name.as_str(), c.side), (1, "joint_2", "upper"));
    assert_eq!(c.limit, 1.4);
    // The stop holds: past it by at most the solver's constraint softness (a few mrad).
    let q2 = muav_validate::vehicle::state::StateLayout::new(4, 2)
        .joints()
        .nth(1)
        .unwrap();
    let peak = out
        .engine
        .truth
        .iter()
        .map(|x| x[q2])
        .fold(f64::MIN, f64::max);
    assert!(
        peak < 1.4 + 0.01,
        "the elbow reached {peak} rad past its 1.4 rad stop"
    );
    assert!(c.overshoot >= 0.0 && c.overshoot < 0.01, "{c:?}");
    let held: f64 = contacts.iter().map(|c| c.duration).sum();
    assert!(held > 1.0, "held {held} s"); // pushed against it for most of the run
    let crit = out
        .criteria
        .iter()
        .find(|c| c.name == "max_joint_limit_time")
        .expect("the criterion is always judged");
    assert!(
        !crit.passed && (crit.value - held).abs() < 1e-12,
        "{crit:?}"
    );
    assert!(!out.passed);
    // Without the tight stop the same run touches no limit and passes the criterion.
    let free = load_experiment(&paper_case_with(dir.path(), |t| {
        t.replace("duration = 20.0", "duration = 6.0")
            .replace("from_time = 15.0", "from_time = 4.0")
    }))
    .unwrap();
    let out = run_experiment(&free, Feedback::Truth, false).unwrap();
    assert!(out.engine.limit_contacts.is_empty());
    let crit = out
        .criteria
        .iter()
        .find(|c| c.name == "max_joint_limit_time")
        .unwrap();
    assert!(crit.passed && crit.value == 0.0);
}

#[test]
fn the_run_report_names_the_contact() {
    let dir = common::tempdir().unwrap();
    let path = on_plant(dir.path(), &tight_elbow(dir.path()));
    let out = Command::new(env!("CARGO_BIN_EXE_muav-validate"))
        .args(["run", "--feedback", "truth", "--experiment"])
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{text}{err}");
    assert!(
        text.contains("JOINT AT ITS STOP: joint_2 at its upper limit 80.21°"),
        "{text}"
    );
    assert!(text.contains("[FAIL] max_joint_limit_time"), "{text}");
    // (The filter, run beside the truth feedback, fails soon after the stop: its model has
    // none. The run's failure names that first; the criterion still reports the contact.)
    assert!(err.contains("validation failed"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_muav-validate"))
        .args(["run", "--feedback", "truth", "--json", "--experiment"])
        .arg(&path)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let contacts = json["joint_limit_contacts"].as_array().unwrap();
    assert!(contacts
        .iter()
        .all(|c| c["name"] == "joint_2" && c["side"] == "upper"));
    let held: f64 = contacts
        .iter()
        .map(|c| c["duration"].as_f64().unwrap())
        .sum();
    assert!(held > 1.0, "{contacts:?}");
}
