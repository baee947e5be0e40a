//! Monte Carlo campaigns: many trials of one experiment with sampled initial offsets, plant
//! mismatches, reference perturbations, noise seeds, controllers and feedbacks, run on every
//! core and shardable across machines; the region of attraction they map.
//!
//! Results do not depend on the number of threads or shards: each trial is a pure function
//! of the experiment, the campaign and its index (see [`trial`]).

pub mod journal;
pub mod recording;
pub mod report;
pub mod roa;
pub mod sampling;
pub mod spec;
pub mod trial;

pub use report::{build_report, CampaignReport, Shard, ShardFile, SHARD_FORMAT};
pub use spec::{CampaignError, CampaignSpec, Configuration, EstimatorVariant, Study};
pub use trial::{Outcome, TrialResult};

use crate::experiment::Experiment;
use rayon::prelude::*;

/// Runs the trials of `shard` (all of them if None) on `threads` threads (all cores if None),
/// calling `progress` after each trial. Trials come back in index order.
pub fn run_campaign(
    exp: &Experiment,
    spec: &CampaignSpec,
    shard: Option<Shard>,
    threads: Option<usize>,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, CampaignError> {
    run_campaign_with(exp, spec, &crate::run::FromFile, shard, threads, progress)
}

/// [`run_campaign`] with the caller's components (every trial builds its own from the
/// trial's experiment).
pub fn run_campaign_with(
    exp: &Experiment,
    spec: &CampaignSpec,
    components: &dyn crate::run::Components,
    shard: Option<Shard>,
    threads: Option<usize>,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, CampaignError> {
    run_campaign_journaled(
        exp,
        spec,
        components,
        shard,
        threads,
        progress,
        None,
        std::collections::BTreeMap::new(),
    )
}

/// [`run_campaign_with`] going on from `done` (trials already finished, by index, e.g. read
/// back from a journal): only the missing trials of the shard run, each appended to
/// `journal` as it finishes. Trials come back in index order, the finished ones included,
/// identical to an uninterrupted run's.
#[allow(clippy::too_many_arguments)]
pub fn run_campaign_journaled(
    exp: &Experiment,
    spec: &CampaignSpec,
    components: &dyn crate::run::Components,
    shard: Option<Shard>,
    threads: Option<usize>,
    progress: &(dyn Fn() + Sync),
    journal: Option<&journal::Journal>,
    mut done: std::collections::BTreeMap<usize, TrialResult>,
) -> Result<Vec<TrialResult>, CampaignError> {
    let layout = exp.model_vehicle.layout();
    let points = trial::study_points(spec, &layout);
    let total = spec.trial_count();
    let indices: Vec<usize> = match shard {
        Some(s) => s.indices(total).collect(),
        None => (0..total).collect(),
    };
    let missing: Vec<usize> = indices
        .iter()
        .copied()
        .filter(|i| !done.contains_key(i))
        .collect();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    let pool = builder.build().map_err(|e| CampaignError::Io {
        path: exp.source.clone(),
        reason: format!("cannot start the worker threads: {e}"),
    })?;
    let results: Vec<Result<TrialResult, CampaignError>> = pool.install(|| {
        missing
            .par_iter()
            .map(|&i| {
                let r = trial::run_trial(exp, spec, &points, i, components).map_err(|e| {
                    CampaignError::Trial {
                        path: exp.source.clone(),
                        index: i,
                        reason: e.to_string(),
                    }
                })?;
                if let Some(j) = journal {
                    j.append(&r).map_err(|e| CampaignError::Io {
                        path: j.path().to_path_buf(),
                        reason: e.to_string(),
                    })?;
                }
                progress();
                Ok(r)
            })
            .collect()
    });
    for r in results {
        let t = r?;
        done.insert(t.plan.index, t);
    }
    Ok(indices.iter().filter_map(|i| done.remove(i)).collect())
}

/// The shard file of `trials`.
pub fn shard_file(
    exp: &Experiment,
    spec: &CampaignSpec,
    fingerprint: &str,
    shard: Shard,
    trials: Vec<TrialResult>,
) -> ShardFile {
    ShardFile {
        format: SHARD_FORMAT.to_string(),
        experiment: exp.name.clone(),
        fingerprint: fingerprint.to_string(),
        total_trials: spec.trial_count(),
        shard,
        trials,
    }
}

/// The campaign's result document: the report and every trial.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CampaignResults {
    /// The campaign report.
    pub report: CampaignReport,
    /// Every trial, in index order.
    pub trials: Vec<TrialResult>,
}
