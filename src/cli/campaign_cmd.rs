//! `muav-validate sweep` (run a campaign or one shard of it) and `muav-validate merge`.
//!
//! A whole campaign writes, into `--out`: `<name>.campaign.json` (report and trials),
//! `<name>.trials.csv`, `<name>.curves.csv` and `<name>.campaign.rrd`. A shard writes only
//! `<name>.shard-K-of-N.json`; `merge` turns the shard files into the same four files.
//! While it runs, every finished trial is in the journal beside them (`<name>.journal` or
//! `<name>.shard-K-of-N.journal`, see [`crate::campaign::journal`]); `--resume` goes on from
//! it, and it is removed once the files are written.

use super::{print_json, Failure};
use crate::campaign::journal::{Journal, JournalHeader};
use crate::campaign::report::{
    curves_csv, merge_shards, report_text, trials_csv, write_atomically, ShardFile,
};
use crate::campaign::{
    build_report, run_campaign_journaled, shard_file, CampaignResults, CampaignSpec, Shard,
    TrialResult,
};
use crate::experiment::{load_experiment, Experiment};
use std::path::{Path, PathBuf};

/// What `sweep` was asked to do.
pub struct SweepOptions {
    pub experiment: PathBuf,
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub shard: Option<Shard>,
    pub resume: bool,
    pub json: bool,
    pub quiet: bool,
}

fn bad<E: std::fmt::Display>(e: E) -> Failure {
    Failure::BadInput(e.to_string())
}

fn prepare(out: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(out)
        .map_err(|e| Failure::BadInput(format!("{}: cannot create: {e}", out.display())))?;
    super::check_writable_file(&out.join("probe"))
}

/// Runs `sweep`.
pub fn sweep(o: &SweepOptions) -> Result<(), Failure> {
    let exp = load_experiment(&o.experiment).map_err(bad)?;
    let spec = CampaignSpec::from_experiment(&exp).map_err(bad)?;
    let fingerprint = crate::campaign::report::fingerprint(&exp).map_err(bad)?;
    prepare(&o.out)?;
    let journal_path = o.out.join(match o.shard {
        Some(s) => format!("{}.shard-{}-of-{}.journal", exp.name, s.index, s.count),
        None => format!("{}.journal", exp.name),
    });
    let header = JournalHeader::new(&exp.name, &fingerprint, spec.trial_count(), o.shard);
    let (journal, done) = if o.resume {
        Journal::resume(&journal_path, &header).map_err(bad)?
    } else {
        (
            Journal::create(&journal_path, &header).map_err(bad)?,
            Default::default(),
        )
    };
    let count = match o.shard {
        Some(s) => s.indices(spec.trial_count()).count(),
        None => spec.trial_count(),
    };
    if o.resume {
        eprintln!(
            "resuming from {}: {} of {count} trials already finished",
            journal_path.display(),
            done.len()
        );
    }
    let count = count - done.len().min(count);
    let bar = if o.quiet || o.json {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(count as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:30}] {pos}/{len} trials, {per_sec}, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b.set_message(exp.name.clone());
        b
    };
    let progress = || bar.inc(1);
    let trials = run_campaign_journaled(
        &exp,
        &spec,
        &crate::run::FromFile,
        o.shard,
        o.threads,
        &progress,
        Some(&journal),
        done,
    )
    .map_err(bad)?;
    bar.finish_and_clear();
    let written = sweep_files(&exp, &spec, &fingerprint, trials, o);
    if written.is_ok() {
        // Every trial is in the final files now.
        let _ = std::fs::remove_file(&journal_path);
    }
    written
}

/// Writes the shard file, or the four result files, and prints what was written.
fn sweep_files(
    exp: &Experiment,
    spec: &CampaignSpec,
    fingerprint: &str,
    trials: Vec<TrialResult>,
    o: &SweepOptions,
) -> Result<(), Failure> {
    match o.shard {
        Some(s) => {
            let file = shard_file(exp, spec, fingerprint, s, trials);
            let path = o.out.join(format!(
                "{}.shard-{}-of-{}.json",
                exp.name, s.index, s.count
            ));
            let text = serde_json::to_string_pretty(&file).map_err(bad)?;
            write_atomically(&path, text.as_bytes()).map_err(bad)?;
            if o.json {
                print_json(
                    &serde_json::json!({ "shard_file": path.display().to_string(),
                    "trials": file.trials.len() }),
                )
            } else {
                println!(
                    "shard {}/{} of campaign {}: {} of {} trials written to {}",
                    s.index,
                    s.count,
                    exp.name,
                    file.trials.len(),
                    file.total_trials,
                    path.display()
                );
                Ok(())
            }
        }
        None => finish(exp, spec, fingerprint, trials, &o.out, o.json),
    }
}

/// Writes the four result files and prints the report.
fn finish(
    exp: &Experiment,
    spec: &CampaignSpec,
    fingerprint: &str,
    trials: Vec<TrialResult>,
    out: &Path,
    json: bool,
) -> Result<(), Failure> {
    let report = build_report(exp, spec, fingerprint, &trials);
    let layout = exp.model_vehicle.layout();
    let stem = out.join(&exp.name);
    let with = |ext: &str| PathBuf::from(format!("{}.{ext}", stem.display()));
    let results = CampaignResults {
        report: report.clone(),
        trials,
    };
    let text = serde_json::to_string_pretty(&results).map_err(bad)?;
    write_atomically(&with("campaign.json"), text.as_bytes()).map_err(bad)?;
    write_atomically(
        &with("trials.csv"),
        trials_csv(&layout, &results.trials).as_bytes(),
    )
    .map_err(bad)?;
    write_atomically(&with("curves.csv"), curves_csv(&report).as_bytes()).map_err(bad)?;
    let initial: Vec<[f64; 3]> = results
        .trials
        .iter()
        .map(|t| crate::campaign::trial::initial_position(exp, &t.plan))
        .collect();
    crate::campaign::recording::record_campaign(
        &with("campaign.rrd"),
        &report,
        &results.trials,
        &initial,
    )
    .map_err(bad)?;
    if json {
        print_json(&report)
    } else {
        print!("{}", report_text(&report));
        println!(
            "  written: {}.{{campaign.json,trials.csv,curves.csv,campaign.rrd}}",
            stem.display()
        );
        Ok(())
    }
}

/// Runs `merge`: the experiment file is needed again to rebuild the report (its fingerprint
/// must match the shards').
pub fn merge(experiment: &Path, shards: &[PathBuf], out: &Path, json: bool) -> Result<(), Failure> {
    let exp = load_experiment(experiment).map_err(bad)?;
    let spec = CampaignSpec::from_experiment(&exp).map_err(bad)?;
    let fingerprint = crate::campaign::report::fingerprint(&exp).map_err(bad)?;
    let mut files = Vec::new();
    for p in shards {
        let text = std::fs::read_to_string(p)
            .map_err(|e| Failure::BadInput(format!("{}: cannot read: {e}", p.display())))?;
        let f: ShardFile = serde_json::from_str(&text).map_err(|e| {
            Failure::BadInput(format!("{}: not a campaign shard file: {e}", p.display()))
        })?;
        files.push((p.clone(), f));
    }
    let (_, fp, total, trials) = merge_shards(&files).map_err(bad)?;
    if fp != fingerprint || total != spec.trial_count() {
        return Err(Failure::BadInput(format!(
            "{}: the shards (fingerprint {fp}, {total} trials) were not run from this experiment \
             and its URDFs as they are now (fingerprint {fingerprint}, {} trials)",
            experiment.display(),
            spec.trial_count()
        )));
    }
    prepare(out)?;
    finish(&exp, &spec, &fingerprint, trials, out, json)
}
