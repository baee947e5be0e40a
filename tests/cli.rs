//! The command line as a user drives it: exit codes, JSON fields, files written.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_muav-validate"))
}

fn root(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .display()
        .to_string()
}

#[test]
fn main_command_flies_the_hover_and_writes_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["--urdf", &root("urdf/muav.urdf"), "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["passed"], true);
    assert_eq!(report["hover"]["passed"], true);
    assert!(report["hover"]["max_position_error"].as_f64().unwrap() < 1e-6);
    let rrd = dir.path().join("hover.rrd");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 1000);
    // Nothing but the finished recording is left in the directory.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn inspect_json_reports_total_mass_and_hover_thrust() {
    let out = bin()
        .args(["inspect", "--urdf", &root("urdf/muav.urdf"), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((s["total_mass"].as_f64().unwrap() - 4.74).abs() < 1e-12);
    assert!((s["hover_thrust_per_rotor"].as_f64().unwrap() - 4.74 * 9.81 / 4.0).abs() < 1e-12);
    assert_eq!(s["n_joints"], 2);
    assert_eq!(s["rotors"].as_array().unwrap().len(), 4);
    assert_eq!(s["rotors"][1]["spin"], "cw");
}

#[test]
fn bad_input_exits_with_code_2_and_names_the_problem() {
    let out = bin()
        .args([
            "inspect",
            "--urdf",
            &root("tests/data/missing_inertial.urdf"),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("missing_inertial.urdf") && err.contains("link_2"),
        "{err}"
    );

    let out = bin()
        .args(["--urdf", &root("tests/data/nope.urdf")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));

    assert_eq!(bin().output().unwrap().status.code(), Some(2), "no --urdf");
    assert_eq!(
        bin().arg("--bogus").output().unwrap().status.code(),
        Some(2),
        "unknown flag"
    );
}

#[test]
fn help_explains_the_options_and_exits_0() {
    let out = bin().arg("--help").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in ["--urdf", "--out", "--json", "inspect", "Exit codes"] {
        assert!(text.contains(needle), "help lacks {needle}");
    }
}

#[test]
fn unwritable_output_directory_exits_with_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let out = bin()
        .args(["--urdf", &root("urdf/muav.urdf"), "--out"])
        .arg(blocker.join("sub"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("output directory"));
}

#[test]
fn agree_reports_agree_for_the_correct_model_and_saves_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("agree.rrd");
    let out = bin()
        .args([
            "agree",
            "--urdf",
            &root("urdf/muav.urdf"),
            "--json",
            "--save",
        ])
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["verdict"], "agree");
    assert_eq!(r["trajectories"]["profiles"].as_array().unwrap().len(), 3);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
}

#[test]
fn agree_with_a_wrong_model_exits_1_and_names_channels() {
    let out = bin()
        .args([
            "agree",
            "--urdf",
            &root("urdf/muav.urdf"),
            "--model-urdf",
            &root("tests/data/heavy_links.urdf"),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("verdict: mismatch"), "{text}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("per-term check") && err.contains("channels"),
        "{err}"
    );
}

#[test]
fn model_prints_the_documented_terms() {
    let state = "0,0,1,0.1,0.2,0.3,0.5,-0.5,0,0,0,0.1,0,0,0.2,0";
    let out = bin()
        .args([
            "model",
            "--urdf",
            &root("urdf/muav.urdf"),
            "--state",
            state,
            "--input",
            "11,12,11,12,0.1,0",
            "--json",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let b = m["B"].as_array().unwrap();
    assert_eq!(b.len(), 8);
    assert!(
        (b[0][0].as_f64().unwrap() - 4.74).abs() < 1e-12,
        "B₁₁ is the total mass"
    );
    for key in ["C_xi_dot", "g", "xi_ddot"] {
        assert_eq!(m[key].as_array().unwrap().len(), 8, "{key}");
    }
    assert!(
        (m["g"][2].as_f64().unwrap() - 4.74 * 9.81).abs() < 1e-9,
        "g_Z is the weight"
    );

    let bad = bin()
        .args([
            "model",
            "--urdf",
            &root("urdf/muav.urdf"),
            "--state",
            "1,2,3",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("needs 16"));
}
