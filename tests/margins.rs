//! `margins`: the engine's margins beside the linearized loop's, and the report's verdict on
//! where they disagree.

mod common;

use common::{experiment, manifest};
use muav_validate::analysis::margins::{
    configure, linear_feedback, linear_prediction, margins, Bound, Effect, Limit,
};
use muav_validate::experiment::Feedback;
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

/// The paper's filter fails its estimation criterion at half the loop's delay margin (45 ms
/// against 88.6 ms), and the report flags the disagreement and says why.
#[test]
fn the_papers_filter_fails_its_estimation_criterion_long_before_the_delay_margin() {
    let exp = configure(&experiment("paper_case.toml"), Feedback::Estimate, None).unwrap();
    let r = margins(&exp, &[Effect::ActuatorDelay], Some(2)).unwrap();
    let c = &r.comparisons[0];
    assert!(c.disagrees && c.ratio < 0.6, "{c:?}");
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
    let m = muav_validate::analysis::margins::measure(&exp, Effect::JointCoulombFriction).unwrap();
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

/// A delayed plant started at a trim gets no start-up kick: its delay line holds the trim's
/// input, so over the first d seconds, before the controller's first command arrives, the
/// vehicle stays where it was (within 1e-6; the engine's own agreement with the model's trim
/// is 1e-7). Started with hover thrust on every rotor and no joint torque in the line, as
/// before, the same run moved 0.098 rad in 50 ms.
#[test]
fn a_delayed_plant_started_at_its_trim_does_not_move_before_the_first_command() {
    use muav_validate::control::trim::{static_trim, InputLimits};
    use muav_validate::run::{initial_actuation, run_experiment_with, FromFile, RunOptions};
    let mut exp = configure(&experiment("paper_case.toml"), Feedback::Truth, None).unwrap();
    let model = muav_validate::model::Model::new(&exp.model_vehicle, exp.plant.gravity);
    let pose = exp.reference.waypoints[0].pose.clone();
    let trim = static_trim(
        &model,
        &InputLimits::from_vehicle(&exp.model_vehicle),
        pose.position,
        pose.yaw,
        &pose.joints,
    )
    .unwrap();
    // The trim at joints (0°, 90°) is far from hover thrust and zero torque.
    let hover = exp.model_vehicle.total_mass() * exp.plant.gravity / 4.0;
    exp.initial_state = trim.state.clone();
    let inputs = initial_actuation(&exp).unwrap();
    assert!(
        (inputs[0] - hover).abs() > 0.2 && inputs[5].abs() > 0.1,
        "{inputs:?}"
    );
    exp.duration = 0.1;
    let layout = model.layout();
    let moved = |exp: &muav_validate::experiment::Experiment, until: f64| {
        let options = RunOptions {
            feedback: Feedback::Truth,
            shadow: false,
            clearance: false,
            consistency: false,
        };
        let out = run_experiment_with(exp, &FromFile, options).unwrap();
        let mut worst = 0.0f64;
        for (t, x) in out.engine.time.iter().zip(&out.engine.truth) {
            if *t <= until {
                for i in layout.attitude().chain(layout.joints()) {
                    worst = worst.max((x[i] - trim.state[i]).abs());
                }
            }
        }
        worst
    };
    let delay = 0.05;
    exp.plant_effects.actuator_delay_steps = (delay / exp.plant.dt).round() as usize;
    let delayed = moved(&exp, delay);
    assert!(delayed < 1e-6, "moved {delayed} rad in the first {delay} s");
    // Planted: the same plant with its delay line filled with hover thrust and no joint
    // torque (the old start), fed the trim for the same 50 steps, is caught by the check.
    let kick = |line: &[f64]| {
        use muav_validate::plant::actuated::ActuatedPlant;
        let mut engine =
            muav_validate::plant::EnginePlant::new(&exp.plant_vehicle, exp.plant).unwrap();
        engine.set_state(&trim.state).unwrap();
        let mut plant = ActuatedPlant::new(
            &mut engine,
            &exp.plant_vehicle,
            &[],
            &exp.plant_effects,
            line,
        );
        for _ in 0..exp.plant_effects.actuator_delay_steps {
            plant.step(&trim.inputs).unwrap();
        }
        let x = plant.plant.state();
        layout
            .attitude()
            .chain(layout.joints())
            .map(|i| (x[i] - trim.state[i]).abs())
            .fold(0.0, f64::max)
    };
    let mut hover_line = vec![0.0; inputs.len()];
    hover_line[..4].fill(hover);
    let (from_trim, from_hover) = (kick(&inputs), kick(&hover_line));
    println!("moved over the delay: run {delayed:.2e} rad, plant from the trim {from_trim:.2e}, from hover {from_hover:.3}");
    assert!(from_trim < 1e-6, "{from_trim}");
    assert!(
        from_hover > 1e-2,
        "the planted start moved only {from_hover} rad"
    );
    let undelayed = {
        let mut e = exp.clone();
        e.plant_effects.actuator_delay_steps = 0;
        moved(&e, delay)
    };
    assert!(undelayed < 1e-6, "without a delay it moved {undelayed} rad");
}

/// In stability mode the engine's delay limit is the linearized loop's: a stability flight
/// (noise-free, nudged off the trim, settled covariance) at 90 % of the linear delay margin
/// passes and one at 110 % fails, with true-state feedback and with the paper's UKF.
#[test]
fn stability_flights_pass_inside_the_linear_delay_margin_and_fail_outside() {
    use muav_validate::analysis::margins::stability::{
        driven, judge, settled_covariance, stability_experiment, SettledStart,
    };
    use muav_validate::run::{run_experiment_with, RunOptions};
    for feedback in [Feedback::Truth, Feedback::Estimate] {
        let exp = configure(&experiment("paper_case.toml"), feedback, None).unwrap();
        let f = linear_feedback(&exp).unwrap();
        let Limit::At { value: margin } = linear_prediction(&exp, &f).unwrap().delay_margin else {
            panic!("no linear delay margin")
        };
        let stab = stability_experiment(&exp).unwrap();
        let settled = SettledStart {
            covariance: settled_covariance(&stab).unwrap(),
        };
        let layout = stab.model_vehicle.layout();
        for (factor, stable) in [(0.9, true), (1.1, false)] {
            // Whole engine steps, rounded away from the margin.
            let steps = factor * margin / stab.plant.dt;
            let steps = if stable { steps.floor() } else { steps.ceil() };
            let e = Effect::ActuatorDelay.apply(&stab, steps * stab.plant.dt);
            let options = RunOptions {
                feedback,
                shadow: false,
                clearance: false,
                consistency: false,
            };
            let out = run_experiment_with(&e, &settled, options).unwrap();
            let verdict = judge(&layout, &out.engine, driven(&e));
            assert_eq!(
                verdict.is_none(),
                stable,
                "{feedback:?} at {steps} ms (linear margin {margin}): {verdict:?}"
            );
        }
    }
}
