//! Regression guard: the shipped experiments' results are bit-identical to the stored
//! digest (`tests/data/results_digest.json`). Any change of any bit of a trace, an estimate,
//! a criterion's value or a campaign trial changes the digest. A change that is meant to
//! alter results regenerates the file (`MUAV_UPDATE_DIGEST=1 cargo test --release --test
//! results_digest`) and says why in its commit.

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

fn campaign_digest() -> String {
    let path = manifest("tests/data/ci_campaign.toml");
    let exp = load_experiment(&path).unwrap();
    let spec = muav_validate::campaign::CampaignSpec::from_experiment(&exp).unwrap();
    let trials = muav_validate::campaign::run_campaign(&exp, &spec, None, Some(2), &|| {}).unwrap();
    let mut d = Digest::default();
    d.text(&serde_json::to_string(&trials).unwrap());
    d.hex()
}

#[test]
fn shipped_experiments_and_the_ci_campaign_give_the_stored_results() {
    let mut now = BTreeMap::new();
    for (key, exp, feedback) in runs() {
        let out = run_experiment(&exp, feedback, true).unwrap();
        now.insert(key, outcome_digest(&out).hex());
    }
    now.insert("ci_campaign".to_string(), campaign_digest());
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
