//! `margins`: the engine's margins beside the linearized loop's, and the report's verdict on
//! where they disagree.

mod common;

use common::{experiment, manifest};
use muav_validate::experiment::Feedback;
use muav_validate::margins::{
    configure, linear_feedback, linear_prediction, margins, Bound, Effect, Limit,
};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_muav-validate"))
}

/// With true-state feedback the paper case's limits are its stability limits: the engine's
/// delay and rotor-lag margins (whole engine steps; 2 % bisection) lie within 20 % of the
/// linearized loop's, and the report says they agree.
#[test]
fn truth_feedback_margins_of_the_paper_case_agree_with_the_linear_loop() {
    let out = bin()
        .args(["margins", "--experiment"])
        .arg(manifest("experiments/paper_case.toml"))
        .args([
            "--feedback",
            "truth",
            "--effect",
            "actuator_delay",
            "--effect",
            "rotor_time_constant",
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
    assert_eq!(r["feedback"], "truth");
    assert_eq!(r["measured"].as_array().unwrap().len(), 2);
    for m in r["measured"].as_array().unwrap() {
        assert_eq!(m["bound"]["kind"], "between", "{m}");
    }
    let comparisons = r["comparisons"].as_array().unwrap();
    assert_eq!(comparisons.len(), 2);
    for c in comparisons {
        let ratio = c["ratio"].as_f64().unwrap();
        assert!((0.8..=1.2).contains(&ratio), "{c}");
        assert_eq!(c["disagrees"], false, "{c}");
    }
    // Per input, the loop transfer's delay margin PM/ω_c and the closed-loop eigenvalues'
    // agree (two algorithms; within 3 %, the sampled delay's interpolation).
    for ch in r["linear"]["channels"].as_array().unwrap() {
        let (Some(a), Some(b)) = (
            ch["delay_margin"].as_f64(),
            ch["delay_margin_eigen"]["value"].as_f64(),
        ) else {
            continue;
        };
        assert!((a / b - 1.0).abs() < 0.03, "{ch}");
    }
}

/// The paper's filter fails its estimation criterion at a quarter of the loop's delay margin,
/// and the report flags the disagreement and says why.
#[test]
fn the_papers_filter_fails_its_estimation_criterion_long_before_the_delay_margin() {
    let exp = configure(&experiment("paper_case.toml"), Feedback::Estimate, None).unwrap();
    let r = margins(&exp, &[Effect::ActuatorDelay], Some(2)).unwrap();
    let c = &r.comparisons[0];
    assert!(c.disagrees && c.ratio < 0.5, "{c:?}");
    assert!(c.note.contains("estimation error"), "{}", c.note);
    assert!(
        r.measured[0].failed_by[0].contains("rmse"),
        "{:?}",
        r.measured[0]
    );
}

/// A configuration that fails with the effect off has no margin: the search says so rather
/// than report one (planted: an unreachable position bound).
#[test]
fn a_configuration_failing_without_the_effect_has_no_margin() {
    let mut exp = configure(&experiment("paper_case.toml"), Feedback::Truth, None).unwrap();
    exp.criteria.max_position_error = Some(1e-9);
    let m = muav_validate::margins::measure(&exp, Effect::JointCoulombFriction).unwrap();
    assert_eq!(m.bound, Bound::FailsWithout);
    assert_eq!(m.trials, 1);
    assert!(m.failed_by[0].contains("max_position_error"), "{m:?}");
}

/// The linear stability limits are limits: just inside, the linearized loop is stable, just
/// outside it is not.
#[test]
fn the_linear_delay_margin_separates_stable_from_unstable() {
    use muav_validate::control::robustness::Actuation;
    let exp = configure(&experiment("paper_case.toml"), Feedback::Truth, None).unwrap();
    let f = linear_feedback(&exp).unwrap();
    let p = linear_prediction(&exp, &f).unwrap();
    let Limit::At { value: d } = p.delay_margin else {
        panic!("no delay margin: {p:?}")
    };
    let radius = |delay| {
        f.spectral_radius(Actuation {
            delay,
            ..Actuation::default()
        })
        .unwrap()
    };
    assert!(radius(0.99 * d) < 1.0 && radius(1.01 * d) > 1.0, "{d}");
}

#[test]
fn margins_bad_input_exits_2() {
    let paper = manifest("experiments/paper_case.toml");
    let cases: [(&[&str], &str); 3] = [
        (
            &["--feedback", "truth", "--estimator", "ukf"],
            "truth feedback",
        ),
        (&["--effect", "rotor_lag"], "rotor_lag"),
        (&["--estimator", "ukf+bogus"], "bogus"),
    ];
    for (args, needle) in cases {
        let out = bin()
            .args(["margins", "--experiment"])
            .arg(&paper)
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    let out = bin()
        .args(["margins", "--experiment"])
        .arg(manifest("experiments/hover_gust.toml"))
        .args(["--feedback", "estimate"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("estimator"));
}
