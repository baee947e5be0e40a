//! The command line as a user drives it: exit codes, JSON fields, files written.

mod common;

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
fn main_command_runs_the_whole_validation_and_writes_the_recordings() {
    let dir = common::tempdir().unwrap();
    let csv = dir.path().join("csv");
    let out = bin()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["--urdf", &root("urdf/muav.urdf"), "--json", "--out"])
        .arg(dir.path().join("rec"))
        .arg("--csv")
        .arg(&csv)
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
    assert_eq!(report["checks"][1]["name"], "engine hover");
    assert_eq!(report["checks"][1]["passed"], true);
    assert_eq!(report["agreement_verdict"], "agree");
    assert_eq!(report["experiments"].as_array().unwrap().len(), 13);
    assert_eq!(report["claims"].as_array().unwrap().len(), 7);
    // One column per configuration of the paper case (the integral-action claim has one).
    assert_eq!(report["claims"][0]["cells"].as_array().unwrap().len(), 3);
    let rec = dir.path().join("rec");
    let expected = [
        "hover.rrd",
        "arm_swing.rrd",
        "circle_tracking.rrd",
        "hover_gust.rrd",
        "near_ground.rrd",
        "paper_case.rrd",
        "paper_case_imu.rrd",
        "estimated_payload.rrd",
        "payload_mismatch.rrd",
        "realistic_actuators.rrd",
        "sensor_dropouts.rrd",
        "unmodelled_payload.rrd",
        "waypoint_tour.rrd",
        "windy_hover.rrd",
    ];
    for name in expected {
        let len = std::fs::metadata(rec.join(name)).unwrap().len();
        // The paper-case recording stays under 20 MB (issue 6).
        assert!(len > 1000 && len < 20_000_000, "{name}: {len} bytes");
    }
    // Nothing but finished recordings is left behind (no temporary files).
    let names: Vec<String> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| n.ends_with(".rrd") && !n.starts_with('.')),
        "{names:?}"
    );
    assert_eq!(names.len(), expected.len(), "{names:?}");
    let text = std::fs::read_to_string(csv.join("paper_case.csv")).unwrap();
    let header = text.lines().next().unwrap();
    for col in [
        "time [s]",
        "true_X [m]",
        "estimate_psi [rad]",
        "reference_q2 [rad]",
        "input_rotor_1 [N]",
        "measured_q1 [rad]",
    ] {
        assert!(header.contains(col), "CSV header lacks {col}");
    }
    assert_eq!(
        text.lines().count(),
        2002,
        "header and 2001 samples at 100 Hz"
    );
    // The filter's extra states, with their units: the IMU's biases, and the payload's
    // weight read back from the export (its mean from 10 s within 10 %, as
    // tests/disturbance.rs checks on the run itself).
    let imu = std::fs::read_to_string(csv.join("paper_case_imu.csv")).unwrap();
    let header = imu.lines().next().unwrap();
    for col in ["estimate_imu_bias_0 [rad/s]", "sigma_imu_bias_5 [m/s^2]"] {
        assert!(header.contains(col), "CSV header lacks {col}");
    }
    let payload = std::fs::read_to_string(csv.join("unmodelled_payload.csv")).unwrap();
    let mut lines = payload.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("CSV header lacks {name}"))
    };
    let (t, fz) = (col("time [s]"), col("estimate_force_z [N]"));
    col("sigma_joint_2 [N m]");
    let late: Vec<f64> = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[t].parse::<f64>().unwrap() >= 10.0)
        .map(|r| r[fz].parse().unwrap())
        .collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    let weight = 0.5 * 9.81;
    assert!(
        (mean + weight).abs() < 0.1 * weight,
        "estimated force_z {mean} N against the payload's {} N",
        -weight
    );
}

/// A failing experiment makes the main command exit 1 and name the failed criterion.
#[test]
fn main_command_with_a_failing_experiment_exits_1() {
    let dir = common::tempdir().unwrap();
    let text = std::fs::read_to_string(root("experiments/hover_gust.toml")).unwrap();
    let strict = text
        .replace(
            "urdf = \"../urdf/muav.urdf\"",
            &format!("urdf = \"{}\"", root("urdf/muav.urdf")),
        )
        .replace("max_position_error = 0.001", "max_position_error = 1e-9");
    let path = dir.path().join("strict_gust.toml");
    std::fs::write(&path, strict).unwrap();
    let out = bin()
        .args(["--urdf", &root("urdf/muav.urdf"), "--out"])
        .arg(dir.path().join("rec"))
        .arg("--experiment")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("[FAIL] experiment hover_gust") && text.contains("max_position_error"),
        "{text}"
    );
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

/// `muav-validate --out DIR sweep …` once wrote into the subcommand's default directory,
/// ignoring DIR: an option of the main command beside a subcommand is refused, naming it.
#[test]
fn a_main_command_option_before_a_subcommand_exits_2_naming_it() {
    let dir = common::tempdir().unwrap();
    let target = dir.path().join("results");
    let cases: [(&str, Vec<String>); 3] = [
        (
            "--out",
            vec![
                "--out".into(),
                target.display().to_string(),
                "sweep".into(),
                "--quiet".into(),
                "--experiment".into(),
                root("tests/data/ci_campaign.toml"),
            ],
        ),
        (
            "--json",
            vec![
                "--json".into(),
                "run".into(),
                "--experiment".into(),
                root("experiments/paper_case.toml"),
            ],
        ),
        (
            "--record-rate",
            vec![
                "--record-rate".into(),
                "50".into(),
                "linearize".into(),
                "--experiment".into(),
                root("experiments/paper_case.toml"),
            ],
        ),
    ];
    for (flag, args) in cases {
        let out = bin().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) && err.contains("main command"), "{err}");
        assert!(out.stdout.is_empty(), "{flag}: nothing ran");
    }
    assert!(!target.exists(), "nothing written");
}

#[test]
fn unwritable_output_directory_exits_with_code_2() {
    let dir = common::tempdir().unwrap();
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
    let dir = common::tempdir().unwrap();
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

#[test]
fn run_paper_case_passes_with_json() {
    let out = bin()
        .args([
            "run",
            "--experiment",
            &root("experiments/paper_case.toml"),
            "--feedback",
            "truth",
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
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["passed"], true);
    assert_eq!(r["metrics"]["channels"].as_array().unwrap().len(), 8);
    assert_eq!(r["engine_vs_model"].as_array().unwrap().len(), 16);
    // The paper's filter has no extra states.
    assert_eq!(r["estimation"]["extra_states"], serde_json::json!([]));
}

/// The JSON report carries the estimated disturbance: on the unmodelled payload the vertical
/// force settles on the payload's weight, as the CSV's `estimate_force_z` column does.
#[test]
fn run_json_reports_the_estimated_disturbance() {
    let out = bin()
        .args([
            "run",
            "--experiment",
            &root("experiments/unmodelled_payload.toml"),
            "--json",
        ])
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let extra = r["estimation"]["extra_states"].as_array().unwrap();
    let named = |n: &str| extra.iter().find(|x| x["name"] == n).unwrap();
    let fz = named("force_z");
    assert_eq!(fz["unit"], "N");
    // 0.5 kg × 9.81 m/s² down. The window opens at 2 s, after the filter has found the
    // weight (within 0.3 s); 10 % is the bound on the wrench after 10 s.
    let weight = 0.5 * 9.81;
    let mean = fz["window_mean"].as_f64().unwrap();
    assert!((mean + weight).abs() < 0.1 * weight, "force_z mean {mean}");
    let sigma = fz["final_sigma"].as_f64().unwrap();
    assert!(sigma > 0.0 && sigma < 0.1 * weight, "force_z σ {sigma}");
    // The paper case with the IMU also estimates the IMU's biases, in their channels' units.
    let out = bin()
        .args([
            "run",
            "--experiment",
            &root("experiments/paper_case_imu.toml"),
            "--json",
        ])
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let units: Vec<(&str, &str)> = r["estimation"]["extra_states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| (x["name"].as_str().unwrap(), x["unit"].as_str().unwrap()))
        .collect();
    for want in [("imu_bias_0", "rad/s"), ("imu_bias_3", "m/s^2")] {
        assert!(units.contains(&want), "{want:?} not in {units:?}");
    }
}

#[test]
fn failing_experiment_exits_1_and_names_the_criterion() {
    let dir = common::tempdir().unwrap();
    let text = std::fs::read_to_string(root("experiments/paper_case.toml")).unwrap();
    let strict = text
        .replace(
            "urdf = \"../urdf/muav.urdf\"",
            &format!("urdf = \"{}\"", root("urdf/muav.urdf")),
        )
        .replace("max_position_error = 0.05 ", "max_position_error = 1e-9 ");
    let path = dir.path().join("strict.toml");
    std::fs::write(&path, strict).unwrap();
    let out = bin()
        .arg("run")
        .arg("--experiment")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("max_position_error"));
}

#[test]
fn infeasible_trim_and_unknown_key_exit_2() {
    let out = bin()
        .args([
            "run",
            "--experiment",
            &root("tests/data/infeasible_trim.toml"),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("infeasible trim") && err.contains("rotor_1"),
        "{err}"
    );
    let out = bin()
        .args(["run", "--experiment", &root("tests/data/unknown_key.toml")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("duraton"));
    let out = bin()
        .args(["run", "--experiment", &root("tests/data/missing.toml")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// A trajectory whose trim leaves the input limits is refused before flight, naming the time
/// and the input.
#[test]
fn an_infeasible_trajectory_exits_2_naming_the_time_and_the_input() {
    let out = bin()
        .args([
            "run",
            "--experiment",
            &root("tests/data/infeasible_trajectory.toml"),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("the reference at t = ") && err.contains("beyond its limits"),
        "{err}"
    );
}

#[test]
fn linearize_json_has_the_documented_fields() {
    let out = bin()
        .args([
            "linearize",
            "--experiment",
            &root("experiments/paper_case.toml"),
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
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["x_star"].as_array().unwrap().len(), 16);
    assert_eq!(r["f_star"].as_array().unwrap().len(), 6);
    assert_eq!(r["continuous"]["A"].as_array().unwrap().len(), 16);
    assert_eq!(r["continuous"]["B"][0].as_array().unwrap().len(), 6);
    assert_eq!(r["discrete"]["A"].as_array().unwrap().len(), 16);
    assert_eq!(r["discrete"]["dt"], 0.01);
    assert_eq!(r["K"].as_array().unwrap().len(), 6);
    assert_eq!(r["K"][0].as_array().unwrap().len(), 22);
    assert_eq!(r["controllability"]["augmented_rank"], 22);
}

/// With `--urdf` the experiments fly that vehicle. The shipped ones are written for the
/// 2-joint arm, so for a 1- and a 3-joint arm they are skipped (each with the reason) and the
/// default set generated for the vehicle flies instead; the whole main command passes, the
/// report names the vehicle each experiment flew, and no paper claims are set beside a
/// vehicle that did not fly the paper case.
#[test]
fn main_command_flies_the_vehicle_passed_for_one_and_three_joints() {
    for (urdf, joints) in [
        ("tests/data/arm_1dof.urdf", 1),
        ("tests/data/arm_3dof.urdf", 3),
    ] {
        let dir = common::tempdir().unwrap();
        let out = bin()
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["--urdf", urdf, "--json", "--out"])
            .arg(dir.path())
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{urdf}: {}\n{}",
            String::from_utf8_lossy(&out.stderr),
            String::from_utf8_lossy(&out.stdout)
        );
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(report["vehicle"]["n_joints"], joints);
        assert_eq!(report["agreement_verdict"], "agree");
        assert_eq!(report["generated_set"], true);
        let skipped = report["skipped"].as_array().unwrap();
        // Thirteen written for the paper vehicle's geometry, lateral_push for a fully
        // actuated one and rotor_failure for one that survives losing rotor 1.
        assert_eq!(skipped.len(), 15, "{urdf}: {skipped:?}");
        assert!(skipped
            .iter()
            .all(|s| s["reason"].as_str().unwrap().contains("vehicle")));
        let flown = report["experiments"].as_array().unwrap();
        let names: Vec<&str> = flown
            .iter()
            .map(|e| e["experiment"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "generated_hover_hold",
                "generated_arm_step",
                "generated_waypoint_leg"
            ]
        );
        for e in flown {
            assert!(e["vehicle"].as_str().unwrap().contains(urdf), "{e}");
            assert_eq!(e["passed"], true, "{urdf}: {}", e["experiment"]);
            assert!(dir
                .path()
                .join(format!("{}.rrd", e["experiment"].as_str().unwrap()))
                .exists());
        }
        assert!(report["claims"].as_array().unwrap().is_empty());
    }
}

/// An experiment given explicitly that does not fit the vehicle is bad input (exit 2), named.
#[test]
fn an_explicit_experiment_for_another_joint_count_exits_2() {
    let dir = common::tempdir().unwrap();
    let out = bin()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "--urdf",
            "tests/data/arm_3dof.urdf",
            "--experiment",
            "experiments/paper_case.toml",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("paper_case.toml"), "{err}");
    assert!(err.contains("does not fit"), "{err}");
    assert!(err.contains("2 arm joints"), "{err}");
}

/// No vacuous pass: an experiment (or a campaign, which judges its trials by the experiment's
/// criteria) without any criterion could not fail, so it is refused with exit 2 naming
/// `criteria`, not run and reported as passed.
#[test]
fn an_experiment_without_criteria_exits_2_instead_of_passing() {
    let dir = common::tempdir().unwrap();
    let text = std::fs::read_to_string(root("experiments/hover_gust.toml")).unwrap();
    let head = text.split("[criteria]").next().unwrap().replace(
        "urdf = \"../urdf/muav.urdf\"",
        &format!("urdf = {:?}", root("urdf/muav.urdf")),
    );
    let file = dir.path().join("no_criteria.toml");
    std::fs::write(&file, head).unwrap();
    for args in [vec!["run", "--experiment"], vec!["sweep", "--experiment"]] {
        let out = bin().args(&args).arg(&file).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("no_criteria.toml") && err.contains("criteria"),
            "{err}"
        );
        assert!(err.contains("cannot fail"), "{err}");
    }
}

/// A reader that closes the pipe early (`muav-validate linearize … --json | head -c 1`) ends
/// the program quietly, by SIGPIPE as the shell's own tools end, never with a panic. The
/// pipe is shrunk to one page so that the 25 kB report cannot fit in it before it closes.
#[cfg(target_os = "linux")]
#[test]
fn a_closed_output_pipe_ends_the_program_without_a_panic() {
    use std::io::Read;
    use std::os::fd::AsRawFd;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let (mut reader, writer) = std::io::pipe().unwrap();
    // SAFETY: fcntl on a pipe descriptor this test owns; F_SETPIPE_SZ takes an int.
    let size = unsafe { libc::fcntl(writer.as_raw_fd(), libc::F_SETPIPE_SZ, 4096) };
    assert!(size >= 4096, "F_SETPIPE_SZ gave {size}");
    let child = bin()
        .args(["linearize", "--json", "--experiment"])
        .arg(root("experiments/paper_case.toml"))
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 1];
    reader.read_exact(&mut first).unwrap();
    drop(reader);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {stderr}",
        out.status
    );
}
