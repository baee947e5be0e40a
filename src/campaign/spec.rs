//! The `[campaign]` section of an experiment file, validated into a [`CampaignSpec`].
//!
//! ```toml
//! [campaign]
//! samples = 30                      # trials per (study, configuration)
//! seed = 7
//! sampling = "latin_hypercube"      # "random", "latin_hypercube" or "sobol"
//! controllers = ["lqr", "lqr_i"]
//! feedbacks = ["truth", "estimate"]
//! estimators = ["ukf", "ukf+disturbance", "ukf+disturbance+imu"]
//!                                   # for estimate feedback; default: the experiment's
//! bins = 5                          # offset bins of the success-rate curves
//!
//! [campaign.offset]                 # half-ranges of the initial offsets from the reference hover
//! position = [1.0, 1.0, 1.0]        # m
//! attitude_deg = [40.0, 40.0, 90.0]
//! joints_deg = [45.0, 45.0]
//! combined = true                   # also a study of all channels at once
//!
//! [campaign.mismatch]               # plant factors, each uniform in [1 − a, 1 + a] per trial
//! base_mass = 0.1
//!
//! [campaign.reference]              # reference perturbations, uniform in [−a, a] per trial
//! joints_deg = [10.0, 10.0]
//!
//! [campaign.effects]                # plant-side effects, uniform in [low, high] per trial
//! rotor_time_constant = [0.005, 0.05]   # s (the names and units of `margins`' effects)
//! wind_speed = [0.0, 3.0]               # m/s along +X
//! ```

use crate::control::lqr::ControllerKind;
pub use crate::experiment::variant::{estimator_name, Effect, EstimatorVariant};
use crate::experiment::{Experiment, Feedback};
use crate::vehicle::state::StateLayout;
use serde::Deserialize;
use std::path::PathBuf;

use super::sampling::Sampling;

/// Why a campaign cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The experiment file at `path` has no `[campaign]` section.
    #[error("{}: the experiment has no [campaign] section", path.display())]
    Missing {
        /// The experiment, shard or output file.
        path: PathBuf,
    },
    /// The `[campaign]` table of `path` does not parse: `reason`.
    #[error("{}: campaign: {reason}", path.display())]
    Parse {
        /// The experiment, shard or output file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A `[campaign]` key has a value that is not allowed.
    #[error("{}: {key}: {problem}", path.display())]
    Invalid {
        /// The experiment file.
        path: PathBuf,
        /// The key, as `campaign.…`.
        key: String,
        /// What is wrong with its value.
        problem: String,
    },
    /// Reading or writing `path` failed, or the worker threads could not start: `reason`.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The experiment, shard or output file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// Shard files could not be merged (`path`: the offending file): `reason`.
    #[error("{}: cannot merge: {reason}", path.display())]
    Merge {
        /// The experiment, shard or output file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A trial could not be flown.
    #[error("{}: trial {index}: {reason}", path.display())]
    Trial {
        /// The experiment file.
        path: PathBuf,
        /// The trial's index.
        index: usize,
        /// Why the trial failed to run.
        reason: String,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCampaign {
    samples: usize,
    seed: Option<u64>,
    sampling: Option<Sampling>,
    controllers: Option<Vec<ControllerKind>>,
    feedbacks: Option<Vec<Feedback>>,
    estimators: Option<Vec<EstimatorVariant>>,
    bins: Option<usize>,
    duration: Option<f64>,
    #[serde(default)]
    offset: RawOffset,
    #[serde(default)]
    mismatch: RawMismatch,
    #[serde(default)]
    reference: RawReferencePerturbation,
    /// Plant-side effects, each uniform in [low, high] per trial.
    #[serde(default)]
    effects: std::collections::BTreeMap<String, Vec<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOffset {
    position: Option<Vec<f64>>,
    attitude_deg: Option<Vec<f64>>,
    joints_deg: Option<Vec<f64>>,
    velocity: Option<Vec<f64>>,
    attitude_rate_deg: Option<Vec<f64>>,
    joint_rates_deg: Option<Vec<f64>>,
    combined: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMismatch {
    base_mass: Option<f64>,
    link_mass: Option<f64>,
    inertia: Option<f64>,
    yaw_coefficient: Option<f64>,
    thrust_limit: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReferencePerturbation {
    position: Option<Vec<f64>>,
    yaw_deg: Option<f64>,
    joints_deg: Option<Vec<f64>>,
}

/// (key, values as written, state indices, scale to SI).
type OffsetGroup<'a> = (&'a str, &'a Option<Vec<f64>>, Vec<usize>, f64);

/// Relative half-ranges of the plant's parameter factors (0 = not perturbed).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MismatchRanges {
    /// Half-range of the base's mass factor.
    pub base_mass: f64,
    /// Half-range of the links' mass factor.
    pub link_mass: f64,
    /// Half-range of the inertia factor.
    pub inertia: f64,
    /// Half-range of the yaw-moment coefficient factor.
    pub yaw_coefficient: f64,
    /// Half-range of the maximum-thrust factor.
    pub thrust_limit: f64,
}

impl MismatchRanges {
    /// The five half-ranges in the order of [`super::trial::MismatchFactors`].
    pub fn as_array(&self) -> [f64; 5] {
        [
            self.base_mass,
            self.link_mass,
            self.inertia,
            self.yaw_coefficient,
            self.thrust_limit,
        ]
    }
}

/// One closed-loop configuration every sample is flown with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Configuration {
    /// LQR or LQR-I.
    pub controller: ControllerKind,
    /// What the controller is fed: the true state or the estimate.
    pub feedback: Feedback,
    /// The estimator, for estimate feedback.
    pub estimator: Option<EstimatorVariant>,
}

impl Configuration {
    /// "lqr_i / truth", "lqr / ukf", …
    pub fn label(&self) -> String {
        let c = match self.controller {
            ControllerKind::Lqr => "lqr",
            ControllerKind::LqrI => "lqr_i",
        };
        match self.estimator {
            None => format!("{c} / truth"),
            Some(e) => format!("{c} / {e}"),
        }
    }
}

/// What one study varies: a single state channel, or all offset channels at once.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Study {
    /// Offset along state channel `index` only: Δx_i = ± s · range_i, s ∈ [0, 1].
    Channel {
        /// The channel's index in the state x.
        index: usize,
        /// The channel's name.
        name: String,
    },
    /// All channels: Δx = s · range ∘ d with d uniform on the unit sphere, so s is the radius
    /// in the norm ‖Δx ⊘ range‖₂.
    Combined,
    /// No offsets (a campaign over mismatches, references or noise only): every trial starts
    /// at the reference hover.
    Nominal,
}

impl Study {
    /// The study's name: the state channel's, "combined" or "nominal".
    pub fn name(&self) -> String {
        match self {
            Study::Channel { name, .. } => name.clone(),
            Study::Combined => "combined".into(),
            Study::Nominal => "nominal".into(),
        }
    }
}

/// A validated campaign.
#[derive(Clone, Debug)]
pub struct CampaignSpec {
    /// Trials per (study, configuration).
    pub samples: usize,
    /// Seed of the unit-cube samples and the noise seeds (default 1).
    pub seed: u64,
    /// How the unit-cube samples are drawn.
    pub sampling: Sampling,
    /// Every (controller, feedback, estimator) configuration, each once.
    pub configurations: Vec<Configuration>,
    /// Offset bins of the success-rate curves (default: the smaller of `samples` and 5).
    pub bins: usize,
    /// s: each trial's duration (the experiment's unless overridden).
    pub duration: f64,
    /// Half-range of the initial offset per state channel (SI, radians); 0 = not varied.
    pub offset_range: Vec<f64>,
    /// The offset studies: one per varied channel, then the combined one if asked for.
    pub studies: Vec<Study>,
    /// Relative half-ranges of the plant's parameter factors.
    pub mismatch: MismatchRanges,
    /// Half-ranges of the reference perturbation: position (m), yaw (rad), joints (rad).
    pub reference_position: [f64; 3],
    /// rad: half-range of the reference yaw perturbation.
    pub reference_yaw: f64,
    /// rad: half-ranges of the reference joint perturbations, one per joint.
    pub reference_joints: Vec<f64>,
    /// Plant-side effects drawn per trial: (effect, low, high), in [`Effect::ALL`]'s order.
    pub effects: Vec<(Effect, f64, f64)>,
}

/// Unit-cube dimensions a trial draws: offset size, sign, sphere direction (nx), five
/// mismatch factors, three reference positions, reference yaw, n reference joints, then one
/// per plant-side effect (none unless the campaign has `[campaign.effects]`).
pub fn sample_dimensions(layout: &StateLayout, effects: usize) -> usize {
    2 + layout.nx() + 5 + 4 + layout.joints().len() + effects
}

impl CampaignSpec {
    /// Validates `exp`'s `[campaign]` table.
    pub fn from_experiment(exp: &Experiment) -> Result<Self, CampaignError> {
        let path = exp.source.clone();
        let table = exp
            .campaign
            .clone()
            .ok_or(CampaignError::Missing { path: path.clone() })?;
        let raw: RawCampaign =
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| CampaignError::Parse {
                    path: path.clone(),
                    reason: e.to_string().trim_end().replace('\n', " "),
                })?;
        let invalid = |key: &str, problem: String| CampaignError::Invalid {
            path: path.clone(),
            key: format!("campaign.{key}"),
            problem,
        };
        let layout = exp.model_vehicle.layout();
        let (bins, duration) = sample_counts(&raw, exp, &invalid)?;
        let configurations = configurations(&raw, exp, &invalid)?;
        let offset_range = offset_ranges(&raw.offset, &layout, &invalid)?;
        let studies = studies(&offset_range, &layout, raw.offset.combined, &invalid)?;
        let mismatch = mismatch_ranges(&raw.mismatch, &invalid)?;
        let (reference_position, reference_yaw, reference_joints) =
            reference_perturbation(&raw.reference, layout.joints().len(), &invalid)?;
        check_joint_reach(exp, &layout, &offset_range, &reference_joints, &invalid)?;
        let effects = effect_ranges(&raw.effects, &invalid)?;
        let sampling = raw.sampling.unwrap_or(Sampling::LatinHypercube);
        let dims = sample_dimensions(&layout, effects.len());
        sampling
            .check(raw.samples, dims)
            .map_err(|problem| invalid("sampling", problem))?;
        Ok(Self {
            samples: raw.samples,
            seed: raw.seed.unwrap_or(1),
            sampling,
            configurations,
            bins,
            duration,
            offset_range,
            studies,
            mismatch,
            reference_position,
            reference_yaw,
            reference_joints,
            effects,
        })
    }

    /// Studies actually flown: the offset studies, or one nominal study without offsets.
    pub fn flown_studies(&self) -> Vec<Study> {
        if self.studies.is_empty() {
            vec![Study::Nominal]
        } else {
            self.studies.clone()
        }
    }

    /// Total number of trials.
    pub fn trial_count(&self) -> usize {
        self.flown_studies().len() * self.samples * self.configurations.len()
    }
}

/// Builds the error for a `[campaign]` key.
type Invalid<'a> = &'a dyn Fn(&str, String) -> CampaignError;

/// The sample and bin counts and the flight duration.
fn sample_counts(
    raw: &RawCampaign,
    exp: &Experiment,
    invalid: Invalid<'_>,
) -> Result<(usize, f64), CampaignError> {
    if raw.samples == 0 || raw.samples > 1 << 16 {
        return Err(invalid(
            "samples",
            format!("{} must lie in 1..=65536", raw.samples),
        ));
    }
    let bins = raw.bins.unwrap_or(raw.samples.min(5));
    if bins == 0 || bins > raw.samples {
        return Err(invalid(
            "bins",
            format!("{bins} must lie in 1..=samples ({})", raw.samples),
        ));
    }
    let duration = raw.duration.unwrap_or(exp.duration);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(invalid("duration", format!("{duration} must be positive")));
    }
    if duration <= exp.criteria.from_time {
        return Err(invalid(
            "duration",
            format!(
                "{duration} s ends before the criteria window starts (criteria.from_time = {} s)",
                exp.criteria.from_time
            ),
        ));
    }
    Ok((bins, duration))
}

/// Every (controller, feedback, estimator) configuration, each once.
fn configurations(
    raw: &RawCampaign,
    exp: &Experiment,
    invalid: Invalid<'_>,
) -> Result<Vec<Configuration>, CampaignError> {
    let controllers = raw.controllers.clone().unwrap_or(vec![exp.controller.kind]);
    let feedbacks = raw.feedbacks.clone().unwrap_or(vec![exp.feedback]);
    let default_estimator = exp.estimator.as_ref().map(|e| EstimatorVariant {
        kind: e.config.kind,
        disturbance: e.disturbance.selection != crate::experiment::DisturbanceSelection::None,
        offset_free: exp.controller.offset_free,
        imu: exp.imu.is_some(),
    });
    let estimators = match (raw.estimators.clone(), default_estimator) {
        (Some(v), _) => v,
        (None, Some(k)) => vec![k],
        (None, None) => Vec::new(),
    };
    if controllers.is_empty() || feedbacks.is_empty() {
        return Err(invalid(
            "controllers",
            "controllers and feedbacks need at least one entry each".into(),
        ));
    }
    let mut configurations = Vec::new();
    for &controller in &controllers {
        for &feedback in &feedbacks {
            match feedback {
                Feedback::Truth => configurations.push(Configuration {
                    controller,
                    feedback,
                    estimator: None,
                }),
                Feedback::Estimate => {
                    if exp.estimator.is_none() {
                        return Err(invalid(
                            "feedbacks",
                            "\"estimate\" needs the experiment's [estimator] section".into(),
                        ));
                    }
                    if estimators.is_empty() {
                        return Err(invalid(
                            "estimators",
                            "estimate feedback needs at least one estimator".into(),
                        ));
                    }
                    for &e in &estimators {
                        configurations.push(Configuration {
                            controller,
                            feedback,
                            estimator: Some(e),
                        });
                    }
                }
            }
        }
    }
    for (i, c) in configurations.iter().enumerate() {
        if configurations[..i].contains(c) {
            return Err(invalid(
                "controllers",
                format!("configuration {} appears twice", c.label()),
            ));
        }
    }

    Ok(configurations)
}

/// The half-range of every state channel's initial offset, SI and radians.
fn offset_ranges(
    raw: &RawOffset,
    layout: &StateLayout,
    invalid: Invalid<'_>,
) -> Result<Vec<f64>, CampaignError> {
    // Offsets, SI and radians inside.
    let deg = 1f64.to_radians();
    let mut offset_range = vec![0.0; layout.nx()];
    let groups: [OffsetGroup; 6] = [
        (
            "offset.position",
            &raw.position,
            layout.position().collect(),
            1.0,
        ),
        (
            "offset.attitude_deg",
            &raw.attitude_deg,
            layout.attitude().collect(),
            deg,
        ),
        (
            "offset.joints_deg",
            &raw.joints_deg,
            layout.joints().collect(),
            deg,
        ),
        (
            "offset.velocity",
            &raw.velocity,
            layout.linear_velocity().collect(),
            1.0,
        ),
        (
            "offset.attitude_rate_deg",
            &raw.attitude_rate_deg,
            layout.attitude_rate().collect(),
            deg,
        ),
        (
            "offset.joint_rates_deg",
            &raw.joint_rates_deg,
            layout.joint_rates().collect(),
            deg,
        ),
    ];
    for (key, values, indices, scale) in groups {
        let Some(values) = values else { continue };
        if values.len() != indices.len() {
            return Err(invalid(
                key,
                format!("needs {} values, got {}", indices.len(), values.len()),
            ));
        }
        for (&i, &v) in indices.iter().zip(values) {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(key, format!("{v} must be finite and ≥ 0")));
            }
            offset_range[i] = v * scale;
        }
    }
    if offset_range[layout.position()].iter().any(|r| *r >= 500.0) {
        return Err(invalid(
            "offset.position",
            "position offsets must stay below 500 m (the divergence bound is 1 km)".into(),
        ));
    }
    if offset_range[layout.roll()].max(offset_range[layout.pitch()]) >= 80f64.to_radians() {
        return Err(invalid(
            "offset.attitude_deg",
            "roll and pitch offsets must stay below 80° (the divergence bound)".into(),
        ));
    }
    Ok(offset_range)
}

/// One study per offset channel, and the combined one when asked for.
fn studies(
    offset_range: &[f64],
    layout: &StateLayout,
    combined: Option<bool>,
    invalid: Invalid<'_>,
) -> Result<Vec<Study>, CampaignError> {
    let mut studies: Vec<Study> = offset_range
        .iter()
        .enumerate()
        .filter(|(_, r)| **r > 0.0)
        .map(|(index, _)| Study::Channel {
            index,
            name: layout.channel_name(index),
        })
        .collect();
    if combined.unwrap_or(false) {
        if studies.len() < 2 {
            return Err(invalid(
                "offset.combined",
                "a combined study needs offsets on at least two channels".into(),
            ));
        }
        studies.push(Study::Combined);
    }
    // A campaign without offsets still makes sense (mismatch or noise only): one nominal
    // study from the reference hover (see `flown_studies`).
    Ok(studies)
}

/// The plant's parameter half-ranges.
fn mismatch_ranges(m: &RawMismatch, invalid: Invalid<'_>) -> Result<MismatchRanges, CampaignError> {
    let mismatch = MismatchRanges {
        base_mass: m.base_mass.unwrap_or(0.0),
        link_mass: m.link_mass.unwrap_or(0.0),
        inertia: m.inertia.unwrap_or(0.0),
        yaw_coefficient: m.yaw_coefficient.unwrap_or(0.0),
        thrust_limit: m.thrust_limit.unwrap_or(0.0),
    };
    for (key, a) in [
        ("mismatch.base_mass", mismatch.base_mass),
        ("mismatch.link_mass", mismatch.link_mass),
        ("mismatch.inertia", mismatch.inertia),
        ("mismatch.yaw_coefficient", mismatch.yaw_coefficient),
        ("mismatch.thrust_limit", mismatch.thrust_limit),
    ] {
        if !(a.is_finite() && (0.0..0.9).contains(&a)) {
            return Err(invalid(
                key,
                format!("{a} must lie in [0, 0.9) (a relative half-range; factors stay positive)"),
            ));
        }
    }
    Ok(mismatch)
}

/// The reference's perturbation half-ranges: position (m), yaw and joints (rad).
fn reference_perturbation(
    r: &RawReferencePerturbation,
    n: usize,
    invalid: Invalid<'_>,
) -> Result<([f64; 3], f64, Vec<f64>), CampaignError> {
    let deg = 1f64.to_radians();
    let reference_position = match &r.position {
        None => [0.0; 3],
        Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite() && *x >= 0.0) => {
            [v[0], v[1], v[2]]
        }
        Some(v) => {
            return Err(invalid(
                "reference.position",
                format!("needs 3 finite values ≥ 0, got {v:?}"),
            ))
        }
    };
    let reference_yaw = match r.yaw_deg {
        None => 0.0,
        Some(v) if v.is_finite() && v >= 0.0 => v * deg,
        Some(v) => {
            return Err(invalid(
                "reference.yaw_deg",
                format!("{v} must be finite and ≥ 0"),
            ))
        }
    };
    let reference_joints = match &r.joints_deg {
        None => vec![0.0; n],
        Some(v) if v.len() == n && v.iter().all(|x| x.is_finite() && *x >= 0.0) => {
            v.iter().map(|x| x * deg).collect()
        }
        Some(v) => {
            return Err(invalid(
                "reference.joints_deg",
                format!("needs {n} finite values ≥ 0 (one per joint), got {v:?}"),
            ))
        }
    };
    Ok((reference_position, reference_yaw, reference_joints))
}

/// Joint offsets and reference perturbations must keep the arm inside its limits.
fn check_joint_reach(
    exp: &Experiment,
    layout: &StateLayout,
    offset_range: &[f64],
    reference_joints: &[f64],
    invalid: Invalid<'_>,
) -> Result<(), CampaignError> {
    let reference = &exp.reference.waypoints;
    for (j, joint) in exp.model_vehicle.joints.iter().enumerate() {
        let lim = &joint.limits;
        let reach = offset_range[layout.joints().nth(j).unwrap_or(0)] + reference_joints[j];
        for w in reference {
            let q = w.pose.joints[j];
            if q - reach < lim.lower || q + reach > lim.upper {
                return Err(invalid(
                    "offset.joints_deg",
                    format!(
                        "joint {} ({}): reference {:.1}° ± {:.1}° leaves its limits [{:.1}°, {:.1}°]",
                        j + 1,
                        joint.name,
                        q.to_degrees(),
                        reach.to_degrees(),
                        lim.lower.to_degrees(),
                        lim.upper.to_degrees()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The plant-side effects' ranges, in `Effect::ALL`'s order.
fn effect_ranges(
    raw: &std::collections::BTreeMap<String, Vec<f64>>,
    invalid: Invalid<'_>,
) -> Result<Vec<(Effect, f64, f64)>, CampaignError> {
    let mut effects = Vec::new();
    for (key, range) in raw {
        let effect: Effect = key
            .parse()
            .map_err(|problem| invalid(&format!("effects.{key}"), problem))?;
        match range[..] {
            [lo, hi] if lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi => {
                effects.push((effect, lo, hi));
            }
            _ => {
                return Err(invalid(
                    &format!("effects.{key}"),
                    format!(
                        "needs [low, high] with 0 ≤ low ≤ high ({}), got {range:?}",
                        effect.unit()
                    ),
                ))
            }
        }
    }
    effects.sort_by_key(|(e, _, _)| Effect::ALL.iter().position(|x| x == e));
    Ok(effects)
}
