//! Regression guard: the shipped experiments' results are bit-identical to the stored
//! digest (`tests/data/results_digest.json`). Any change of any bit of a trace, an estimate,
//! a criterion's value or a campaign trial changes the digest. A change that is meant to
//! alter results regenerates the file (`MUAV_UPDATE_DIGEST=1 cargo test --release --test
//! results_digest`) and says why in its commit.
//!
//! Beside the bits, the same runs' figures (every criterion's value, the final truth and
//! estimate, the estimation RMSEs, every number of the CI campaign's trials) are kept in
//! `tests/data/results_values.json` and must agree within 1e-12 relative (with a floor of
//! 1e-14 in SI units, see [`beyond_round_off`]): a change meant to
//! alter results only by rounding (a reordered but exact computation) regenerates the digest
//! but not this file, which then shows that the change stayed at round-off.

mod common;

use common::{manifest, Digest};
use muav_validate::experiment::{load_experiment, Experiment, Feedback};
use muav_validate::run::{run_experiment, RunOutcome};
use std::collections::BTreeMap;

fn outcome_digest(out: &RunOutcome) -> Digest {
    let mut d = Digest::default();
    let e = &out.engine;
    d.slice(&e.time);
    d.rows(&e.truth);
    d.rows(&e.setpoint);
    d.rows(&e.inputs);
    d.word(e.saturated.iter().filter(|s| **s).count() as u64);
    if let Some(s) = &out.shadow {
        d.rows(&s.truth);
        d.rows(&s.inputs);
    }
    if let (Some(tr), Some(m)) = (&out.engine.estimation, &out.estimation) {
        d.rows(&tr.estimate);
        d.rows(&tr.variance);
        for sensor in &out.engine.measurements {
            d.rows(&sensor.values);
        }
        for (nis, c) in &tr.nis {
            d.f64(*nis);
            d.word(*c as u64);
        }
        for (_, v) in &m.rmse {
            d.f64(*v);
        }
    }
    for c in &out.criteria {
        d.text(&c.name);
        d.f64(c.value);
    }
    d.word(u64::from(out.passed));
    d
}

fn runs() -> Vec<(String, Experiment, Feedback)> {
    let mut files: Vec<_> = std::fs::read_dir(manifest("experiments"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let exp = load_experiment(&f).unwrap();
        let name = exp.name.clone();
        out.push((
            format!("{name}/{:?}", exp.feedback),
            exp.clone(),
            exp.feedback,
        ));
        if exp.feedback == Feedback::Estimate {
            out.push((format!("{name}/Truth"), exp, Feedback::Truth));
        }
    }
    out
}

/// The CI campaign's trials as JSON, and its digest.
fn campaign() -> (serde_json::Value, String) {
    let path = manifest("tests/data/ci_campaign.toml");
    let exp = load_experiment(&path).unwrap();
    let spec = muav_validate::campaign::CampaignSpec::from_experiment(&exp).unwrap();
    let trials = muav_validate::campaign::run_campaign(&exp, &spec, None, Some(2), &|| {}).unwrap();
    let mut d = Digest::default();
    d.text(&serde_json::to_string(&trials).unwrap());
    (serde_json::to_value(&trials).unwrap(), d.hex())
}

/// A run's figures for the round-off comparison.
fn outcome_values(out: &RunOutcome) -> serde_json::Value {
    let last = |rows: &[Vec<f64>]| rows.last().cloned().unwrap_or_default();
    let criteria: BTreeMap<&str, f64> = out
        .criteria
        .iter()
        .map(|c| (c.name.as_str(), c.value))
        .collect();
    serde_json::json!({
        "passed": out.passed,
        "criteria": criteria,
        "final_truth": last(&out.engine.truth),
        "final_estimate": out.engine.estimation.as_ref().map(|t| last(&t.estimate)),
        "rmse": out.estimation.as_ref().map(|m| m.rmse.iter().map(|(_, v)| *v).collect::<Vec<_>>()),
    })
}

/// Where `now` differs from `stored` beyond round-off: numbers by more than 1e-12 of their
/// magnitude plus 1e-14 (a clearance: 5e-8, its query's precision), anything else at all. The magnitude of a number inside an array is the
/// array's largest (a state's component that happens to be near zero moves by the rounding
/// of the state, which is relative to the state's size, not to the component's).
fn beyond_round_off(
    path: &str,
    stored: &serde_json::Value,
    now: &serde_json::Value,
    scale: f64,
    out: &mut Vec<String>,
) {
    use serde_json::Value;
    // A closed-loop flight of 2,000 filter steps keeps an exact reordering's rounding
    // (1e-16 per operation) near 1e-14; 1e-12 is the bound.
    const RELATIVE: f64 = 1e-12;
    // The figures are SI (m, rad, m/s, N) and many are errors: differences of states of
    // order one, whose rounding is a few ulps of one (2.2e-16 each), whatever the size of the
    // difference. A final error of 1e-3 rad moves by 2e-15 when the angles it is the
    // difference of move by 9 ulps, which is round-off, not a result; 1e-14 is the floor.
    const ABSOLUTE: f64 = 1e-14;
    // A clearance is parry's GJK distance, which stops iterating once its bounds agree to
    // √(10 ε) = 4.7e-8 of the distance (`gjk::closest_points`): poses that move by round-off
    // can move it by anything below that, so it is compared to its own precision.
    const GJK_RELATIVE: f64 = 5e-8;
    match (stored, now) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            let size = scale.max(a.abs()).max(b.abs());
            let relative = if path.ends_with("clearance") {
                GJK_RELATIVE
            } else {
                RELATIVE
            };
            if (a - b).abs() > relative * size + ABSOLUTE {
                out.push(format!("{path}: {a:e} -> {b:e}"));
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            let size = a
                .iter()
                .filter_map(Value::as_f64)
                .fold(0.0_f64, |m, v| m.max(v.abs()));
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                beyond_round_off(&format!("{path}[{i}]"), x, y, size, out);
            }
        }
        (Value::Object(a), Value::Object(b)) if a.len() == b.len() => {
            for (k, x) in a {
                match b.get(k) {
                    Some(y) => beyond_round_off(&format!("{path}.{k}"), x, y, 0.0, out),
                    None => out.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (a, b) if a == b => {}
        (a, b) => out.push(format!("{path}: {a} -> {b}")),
    }
}

#[test]
fn shipped_experiments_and_the_ci_campaign_give_the_stored_results() {
    let mut now = BTreeMap::new();
    let mut values = serde_json::Map::new();
    for (key, exp, feedback) in runs() {
        let out = run_experiment(&exp, feedback, true).unwrap();
        now.insert(key.clone(), outcome_digest(&out).hex());
        values.insert(key, outcome_values(&out));
    }
    let (trials, digest) = campaign();
    now.insert("ci_campaign".to_string(), digest);
    values.insert("ci_campaign".to_string(), trials);
    let values = serde_json::Value::Object(values);
    let values_file = manifest("tests/data/results_values.json");
    if std::env::var_os("MUAV_UPDATE_VALUES").is_some() {
        std::fs::write(
            &values_file,
            serde_json::to_string_pretty(&values).unwrap() + "\n",
        )
        .unwrap();
    }
    let stored_values: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&values_file).unwrap()).unwrap();
    let mut moved = Vec::new();
    beyond_round_off("", &stored_values, &values, 0.0, &mut moved);
    assert!(
        moved.is_empty(),
        "results moved beyond round-off: {moved:?}"
    );
    let file = manifest("tests/data/results_digest.json");
    if std::env::var_os("MUAV_UPDATE_DIGEST").is_some() {
        std::fs::write(&file, serde_json::to_string_pretty(&now).unwrap() + "\n").unwrap();
        return;
    }
    let stored: BTreeMap<String, String> =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let changed: Vec<String> = now
        .iter()
        .filter(|(k, v)| stored.get(*k) != Some(v))
        .map(|(k, v)| {
            format!(
                "{k}: {} -> {v}",
                stored.get(k).map_or("(none)", |s| s.as_str())
            )
        })
        .collect();
    let missing: Vec<&String> = stored.keys().filter(|k| !now.contains_key(*k)).collect();
    assert!(
        changed.is_empty() && missing.is_empty(),
        "results changed: {changed:?}; missing: {missing:?}"
    );
}

/// The round-off comparison can fail: a number moved by 1e-11 of its magnitude, a small
/// one by 1e-13, a changed flag, a missing key and a clearance moved by 1e-7 are reported;
/// 1e-13 of a number's size, a near-zero state component moved by 1e-13 of its state's
/// size, a small error moved by 5e-15 and a clearance moved by 1e-9 are not.
#[test]
fn the_round_off_comparison_flags_what_moved_more() {
    use serde_json::json;
    let stored = json!({"a": {"v": 2.0, "ok": true, "x": [1.0, 1e-9]}});
    let check = |now: serde_json::Value| {
        let mut out = Vec::new();
        beyond_round_off("", &stored, &now, 0.0, &mut out);
        out
    };
    assert!(
        check(json!({"a": {"v": 2.0 + 2e-13, "ok": true, "x": [1.0, 1e-9 + 1e-13]}})).is_empty()
    );
    assert_eq!(
        check(json!({"a": {"v": 2.0 + 2e-11, "ok": true, "x": [1.0, 1e-9]}})).len(),
        1
    );
    assert_eq!(
        check(json!({"a": {"v": 2.0, "ok": false, "x": [1.0, 1e-9]}})).len(),
        1
    );
    assert_eq!(
        check(json!({"a": {"v": 2.0, "ok": true, "x": [1.0, 2e-9]}})).len(),
        1
    );
    assert_eq!(check(json!({"a": {"v": 2.0, "ok": true}})).len(), 1);
    let small = json!({"e": 1e-3});
    let moved = |now: serde_json::Value| {
        let mut out = Vec::new();
        beyond_round_off("", &small, &now, 0.0, &mut out);
        out.len()
    };
    assert_eq!(moved(json!({"e": 1e-3 + 5e-15})), 0);
    assert_eq!(moved(json!({"e": 1e-3 + 1e-13})), 1);
    // A clearance within its GJK precision passes, beyond it not; the same move elsewhere
    // is reported.
    let clearance = json!({"min_arm_clearance": 0.02, "max_error": 0.02});
    let moved = |now: serde_json::Value| {
        let mut out = Vec::new();
        beyond_round_off("", &clearance, &now, 0.0, &mut out);
        out
    };
    let near = moved(json!({"min_arm_clearance": 0.02 * (1.0 + 1e-9), "max_error": 0.02}));
    assert!(near.is_empty(), "{near:?}");
    let far = moved(json!({"min_arm_clearance": 0.02 * (1.0 + 1e-7), "max_error": 0.02}));
    assert_eq!(far.len(), 1);
    let elsewhere = moved(json!({"min_arm_clearance": 0.02, "max_error": 0.02 * (1.0 + 1e-9)}));
    assert_eq!(elsewhere.len(), 1);
}
