//! Campaign results: the shard file, the report built from all trials, and its CSV files.
//! Every file is written to a temporary name beside its destination and renamed when
//! complete, so a crash never leaves a truncated result.

use super::roa::{curve, Curve};
use super::spec::{CampaignError, CampaignSpec, Study};
use super::trial::{Outcome, TrialResult};
use crate::vehicle::state::StateLayout;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Identifies the file format of shard files.
pub const SHARD_FORMAT: &str = "muav-validate campaign shard 1";

/// Slice `index` (1-based) of `count`: trials i with i mod count = index − 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based index of the slice.
    pub index: usize,
    /// Number of slices.
    pub count: usize,
}

impl Shard {
    /// Parses "K/N" with 1 ≤ K ≤ N.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| format!("--shard {text}: expected K/N, for example 2/8"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("--shard {text}: K is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {text}: N is not a whole number"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("--shard {text}: needs 1 ≤ K ≤ N"));
        }
        Ok(Self { index: k, count: n })
    }

    /// The trial indices of this shard among `total`.
    pub fn indices(&self, total: usize) -> impl Iterator<Item = usize> {
        (self.index - 1..total).step_by(self.count)
    }
}

/// One shard's trials (or all of them, as shard 1/1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// File format identifier: `SHARD_FORMAT`.
    pub format: String,
    /// Name of the experiment.
    pub experiment: String,
    /// FNV-1a hash of the experiment file and the URDFs it names.
    pub fingerprint: String,
    /// Number of trials of the whole campaign.
    pub total_trials: usize,
    /// Which slice of the trials this file holds.
    pub shard: Shard,
    /// The shard's trials, in index order.
    pub trials: Vec<TrialResult>,
}

/// Outcome counts of one configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OutcomeCounts {
    /// Label of the configuration (`Configuration::label`).
    pub configuration: String,
    /// Trials flown with the configuration.
    pub trials: usize,
    /// Trials that met every criterion.
    pub converged: usize,
    /// Trials that left the divergence bounds or whose filter failed.
    pub diverged: usize,
    /// Trials that missed a criterion with inputs at their limits for part of the run.
    pub saturated: usize,
    /// Trials that missed a criterion without saturating, or whose components faulted.
    pub failed: usize,
}

/// The campaign report: identical whether the trials ran in one process or in shards.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignReport {
    /// Name of the experiment.
    pub experiment: String,
    /// FNV-1a hash of the experiment file and the URDFs it names.
    pub fingerprint: String,
    /// Number of trials the report is built from.
    pub trials: usize,
    /// Samples per study (trials per study and configuration).
    pub samples_per_study: usize,
    /// How the unit-cube samples were drawn.
    pub sampling: super::sampling::Sampling,
    /// The campaign's seed.
    pub seed: u64,
    /// Label of each configuration.
    pub configurations: Vec<String>,
    /// Name of each study flown.
    pub studies: Vec<String>,
    /// Outcome counts, one per configuration.
    pub outcomes: Vec<OutcomeCounts>,
    /// Success-rate curves, one per configuration and study.
    pub curves: Vec<Curve>,
}

/// FNV-1a (64 bit) of a sequence of byte strings.
pub fn fnv1a(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for b in part.iter().chain(&[0xffu8]) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// The fingerprint of `exp`: its file and the URDFs of the model and the plant.
pub fn fingerprint(exp: &crate::experiment::Experiment) -> Result<String, CampaignError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|e| CampaignError::Io {
            path: p.to_path_buf(),
            reason: e.to_string(),
        })
    };
    let a = read(&exp.source)?;
    let b = read(&exp.model_vehicle.source)?;
    let c = read(&exp.plant_vehicle.source)?;
    Ok(fnv1a(&[&a, &b, &c]))
}

/// Builds the report from every trial of the campaign (in index order).
pub fn build_report(
    exp: &crate::experiment::Experiment,
    spec: &CampaignSpec,
    fingerprint: &str,
    trials: &[TrialResult],
) -> CampaignReport {
    let layout = exp.model_vehicle.layout();
    let studies = spec.flown_studies();
    let labels: Vec<String> = spec.configurations.iter().map(|c| c.label()).collect();
    let mut outcomes: Vec<OutcomeCounts> = labels
        .iter()
        .map(|l| OutcomeCounts {
            configuration: l.clone(),
            ..Default::default()
        })
        .collect();
    for t in trials {
        let o = &mut outcomes[t.plan.configuration];
        o.trials += 1;
        match t.outcome {
            Outcome::Converged => o.converged += 1,
            Outcome::Diverged => o.diverged += 1,
            Outcome::Saturated => o.saturated += 1,
            Outcome::Failed => o.failed += 1,
        }
    }
    let mut curves = Vec::new();
    for (c, label) in labels.iter().enumerate() {
        for (s, study) in studies.iter().enumerate() {
            let subset: Vec<&TrialResult> = trials
                .iter()
                .filter(|t| t.plan.configuration == c && t.plan.study == s)
                .collect();
            let (unit, range, angular) = match study {
                Study::Channel { index, .. } => (
                    layout.channel_unit(*index),
                    spec.offset_range[*index],
                    layout.is_angular(*index),
                ),
                Study::Combined => ("-", 1.0, false),
                Study::Nominal => ("-", 0.0, false),
            };
            curves.push(curve(
                label.clone(),
                study.name(),
                unit,
                range,
                angular,
                spec.bins,
                &subset,
            ));
        }
    }
    CampaignReport {
        experiment: exp.name.clone(),
        fingerprint: fingerprint.to_string(),
        trials: trials.len(),
        samples_per_study: spec.samples,
        sampling: spec.sampling,
        seed: spec.seed,
        configurations: labels,
        studies: studies.iter().map(Study::name).collect(),
        outcomes,
        curves,
    }
}

/// Merges shard files into the full, index-ordered trial list, checking that they belong to
/// one campaign and cover every trial exactly once.
pub fn merge_shards(
    files: &[(PathBuf, ShardFile)],
) -> Result<(String, String, usize, Vec<TrialResult>), CampaignError> {
    let merge_err = |path: &Path, reason: String| CampaignError::Merge {
        path: path.to_path_buf(),
        reason,
    };
    let (first_path, first) = files.first().ok_or_else(|| CampaignError::Merge {
        path: PathBuf::from("-"),
        reason: "no shard files given".into(),
    })?;
    let total = first.total_trials;
    let mut slots: Vec<Option<TrialResult>> = vec![None; total];
    for (path, f) in files {
        if f.format != SHARD_FORMAT {
            return Err(merge_err(
                path,
                format!("format {:?} is not {SHARD_FORMAT:?}", f.format),
            ));
        }
        if f.fingerprint != first.fingerprint || f.total_trials != total {
            return Err(merge_err(
                path,
                format!(
                    "belongs to another campaign (fingerprint {}, {} trials) than {} ({}, {} trials)",
                    f.fingerprint,
                    f.total_trials,
                    first_path.display(),
                    first.fingerprint,
                    total
                ),
            ));
        }
        for t in &f.trials {
            let i = t.plan.index;
            if i >= total {
                return Err(merge_err(
                    path,
                    format!("trial {i} is beyond the campaign's {total}"),
                ));
            }
            if slots[i].is_some() {
                return Err(merge_err(path, format!("trial {i} appears in two shards")));
            }
            slots[i] = Some(t.clone());
        }
    }
    let missing: Vec<usize> = (0..total).filter(|&i| slots[i].is_none()).collect();
    if let Some(&i) = missing.first() {
        return Err(merge_err(
            first_path,
            format!(
                "{} of {total} trials are missing (the first is trial {i}); is a shard absent?",
                missing.len()
            ),
        ));
    }
    Ok((
        first.experiment.clone(),
        first.fingerprint.clone(),
        total,
        slots.into_iter().flatten().collect(),
    ))
}

/// Writes `bytes` to `path` completely or not at all ([`crate::output::export::write_atomically`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CampaignError> {
    crate::output::export::write_atomically(path, |w| w.write_all(bytes)).map_err(|e| {
        CampaignError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        }
    })
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:e}")).unwrap_or_default()
}

/// One row per trial: plan, outcome and errors (SI units, radians).
pub fn trials_csv(layout: &StateLayout, trials: &[TrialResult]) -> String {
    let mut s = String::from("index,study,sample,configuration,offset_size");
    for i in 0..layout.nx() {
        let _ = write!(
            s,
            ",offset_{} [{}]",
            layout.channel_name(i),
            layout.channel_unit(i)
        );
    }
    s.push_str(
        ",base_mass_factor,link_mass_factor,inertia_factor,yaw_coefficient_factor,thrust_limit_factor,\
         noise_seed,outcome,diverged_time [s],diverged_channel,simulated [s],final_position_error [m],\
         final_attitude_error [rad],final_joint_error [rad],peak_position_error [m],\
         peak_attitude_error [rad],peak_joint_error [rad],settling_time [s],saturation_time [s]",
    );
    let effects: Vec<crate::experiment::Effect> = trials
        .first()
        .map(|t| t.plan.effects.iter().map(|(e, _)| *e).collect())
        .unwrap_or_default();
    for e in &effects {
        let _ = write!(s, ",{} [{}]", e.key(), e.unit());
    }
    s.push('\n');
    for t in trials {
        let p = &t.plan;
        let _ = write!(
            s,
            "{},{},{},{},{:e}",
            p.index, p.study, p.sample, p.configuration, p.offset_size
        );
        for v in &p.offset {
            let _ = write!(s, ",{v:e}");
        }
        let m = &p.mismatch;
        let outcome = serde_json::to_value(t.outcome)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let _ = write!(
            s,
            ",{:e},{:e},{:e},{:e},{:e},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e}",
            m.base_mass,
            m.link_mass,
            m.inertia,
            m.yaw_coefficient,
            m.thrust_limit,
            p.noise_seed,
            outcome,
            opt(t.diverged_time),
            t.diverged_channel.clone().unwrap_or_default(),
            t.simulated,
            t.final_position_error,
            t.final_attitude_error,
            t.final_joint_error,
            t.peak_position_error,
            t.peak_attitude_error,
            t.peak_joint_error,
            opt(t.settling_time),
            t.saturation_time,
        );
        for (_, v) in &p.effects {
            let _ = write!(s, ",{v:e}");
        }
        s.push('\n');
    }
    s
}

/// One row per curve bin.
pub fn curves_csv(report: &CampaignReport) -> String {
    let mut s = String::from(
        "configuration,study,unit,offset_lo,offset_hi,trials,converged,rate,ci_low,ci_high\n",
    );
    for c in &report.curves {
        for b in &c.bins {
            let _ = writeln!(
                s,
                "{},{},{},{:e},{:e},{},{},{},{:e},{:e}",
                c.configuration,
                c.study,
                c.unit,
                b.lo * c.range,
                b.hi * c.range,
                b.trials,
                b.converged,
                if b.rate.is_nan() {
                    String::new()
                } else {
                    format!("{:e}", b.rate)
                },
                b.ci_low,
                b.ci_high
            );
        }
    }
    s
}

/// One table of the report: its column headers, which columns are numbers (right-aligned)
/// and its rows.
struct Table {
    header: &'static [&'static str],
    numeric: &'static [bool],
    rows: Vec<Vec<String>>,
}

impl Table {
    /// Plain text, every column as wide as its widest cell, indented by two spaces.
    fn text(&self, s: &mut String) {
        let widths: Vec<usize> = (0..self.header.len())
            .map(|c| {
                self.rows
                    .iter()
                    .map(|r| r[c].chars().count())
                    .chain([self.header[c].chars().count()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |s: &mut String, cells: &[&str]| {
            let mut out = String::new();
            for (c, cell) in cells.iter().enumerate() {
                let w = widths[c];
                let _ = if self.numeric[c] {
                    write!(out, "  {cell:>w$}")
                } else {
                    write!(out, "  {cell:<w$}")
                };
            }
            let _ = writeln!(s, "{}", out.trim_end());
        };
        line(s, self.header);
        for row in &self.rows {
            line(s, &row.iter().map(String::as_str).collect::<Vec<_>>());
        }
    }

    /// A Markdown table (numbers right-aligned).
    fn markdown(&self, s: &mut String) {
        let _ = writeln!(s, "| {} |", self.header.join(" | "));
        let rule: Vec<&str> = self
            .numeric
            .iter()
            .map(|n| if *n { "---:" } else { ":---" })
            .collect();
        let _ = writeln!(s, "|{}|", rule.join("|"));
        for row in &self.rows {
            let _ = writeln!(s, "| {} |", row.join(" | "));
        }
    }
}

fn report_title(report: &CampaignReport) -> String {
    format!(
        "campaign {}: {} trials ({} samples per study, {:?} sampling, seed {}), fingerprint {}",
        report.experiment,
        report.trials,
        report.samples_per_study,
        report.sampling,
        report.seed,
        report.fingerprint
    )
}

const ROA_TITLE: &str = "region of attraction: largest offset with ≥ 95 % convergence in every \
                         bin up to it (pooled rate and 95 % Wilson interval)";

fn outcome_table(report: &CampaignReport) -> Table {
    Table {
        header: &[
            "configuration",
            "trials",
            "converged",
            "diverged",
            "saturated",
            "failed",
        ],
        numeric: &[false, true, true, true, true, true],
        rows: report
            .outcomes
            .iter()
            .map(|o| {
                let mut row = vec![o.configuration.clone()];
                row.extend(
                    [o.trials, o.converged, o.diverged, o.saturated, o.failed]
                        .iter()
                        .map(usize::to_string),
                );
                row
            })
            .collect(),
    }
}

fn curve_table(report: &CampaignReport) -> Table {
    let rows = report
        .curves
        .iter()
        .map(|c| {
            let largest = match (c.largest_offset_95, c.largest_offset_95_deg) {
                (_, Some(d)) if c.unit == "rad/s" => format!("{d:.1} deg/s"),
                (_, Some(d)) => format!("{d:.1} deg"),
                (Some(v), None) => format!("{v:.3} {}", c.unit),
                (None, _) if c.range == 0.0 => "-".into(),
                (None, _) => "none".into(),
            };
            let pooled = if c.pooled_trials > 0 {
                format!(
                    "{}/{} [{:.2},{:.2}]",
                    c.pooled_converged, c.pooled_trials, c.pooled_ci_low, c.pooled_ci_high
                )
            } else {
                "-".into()
            };
            let rates: Vec<String> = c
                .bins
                .iter()
                .map(|b| {
                    if b.trials == 0 {
                        "-".into()
                    } else {
                        format!("{:.2}", b.rate)
                    }
                })
                .collect();
            vec![
                c.configuration.clone(),
                c.study.clone(),
                largest,
                c.largest_offset_95
                    .map(|v| format!("{:.0} %", 100.0 * v / c.range))
                    .unwrap_or_else(|| "-".into()),
                pooled,
                rates.join(" "),
            ]
        })
        .collect();
    Table {
        header: &[
            "configuration",
            "study",
            "largest",
            "of range",
            "pooled",
            "per-bin rate",
        ],
        numeric: &[false, false, true, true, true, false],
        rows,
    }
}

/// The text tables of the report (the terminal's).
pub fn report_text(report: &CampaignReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", report_title(report));
    outcome_table(report).text(&mut s);
    let _ = writeln!(s, "  {ROA_TITLE}");
    curve_table(report).text(&mut s);
    s
}

/// The report as Markdown (the recording's text view renders its tables at any width).
pub fn report_markdown(report: &CampaignReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "**{}**\n", report_title(report));
    outcome_table(report).markdown(&mut s);
    let _ = writeln!(s, "\n**{ROA_TITLE}**\n");
    curve_table(report).markdown(&mut s);
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::roa::Bin;

    fn report() -> CampaignReport {
        let counts = |configuration: &str, converged| OutcomeCounts {
            configuration: configuration.into(),
            trials: 40,
            converged,
            diverged: 40 - converged,
            ..Default::default()
        };
        let bin = Bin {
            lo: 0.0,
            hi: 1.0,
            trials: 4,
            converged: 4,
            rate: 1.0,
            ci_low: 0.51,
            ci_high: 1.0,
        };
        let curve = |configuration: &str| Curve {
            configuration: configuration.into(),
            study: "phi".into(),
            unit: "rad".into(),
            range: 0.2,
            bins: vec![
                bin.clone(),
                Bin {
                    trials: 0,
                    ..bin.clone()
                },
            ],
            largest_offset_95: Some(0.1),
            largest_offset_95_deg: Some(5.7),
            pooled_converged: 4,
            pooled_trials: 4,
            pooled_ci_low: 0.51,
            pooled_ci_high: 1.0,
        };
        let long = "lqr_i / ukf+disturbance+offset_free";
        CampaignReport {
            experiment: "paper_case".into(),
            fingerprint: "0123".into(),
            trials: 80,
            samples_per_study: 40,
            sampling: super::super::sampling::Sampling::Sobol,
            seed: 7,
            configurations: vec!["lqr / truth".into(), long.into()],
            studies: vec!["phi".into()],
            outcomes: vec![counts("lqr / truth", 40), counts(long, 38)],
            curves: vec![curve("lqr / truth"), curve(long)],
        }
    }

    /// The terminal's tables stay aligned whatever the length of a configuration's name:
    /// every line of a table ends at the same column (numbers right-aligned).
    #[test]
    fn the_text_tables_align_beside_a_long_configuration_name() {
        let text = report_text(&report());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1 + 3 + 1 + 3, "{text}");
        let width = |l: &str| l.chars().count();
        assert!(
            lines[1..4].iter().all(|l| width(l) == width(lines[1])),
            "{text}"
        );
        assert!(lines[3].starts_with("  lqr_i / ukf+disturbance+offset_free  "));
        assert!(
            lines[3].ends_with("  40         38         2          0       0"),
            "{text}"
        );
        assert!(
            lines[7].contains("5.7 deg") && lines[7].ends_with("1.00 -"),
            "{text}"
        );
    }

    /// The recording's Markdown: one table row per configuration, every row as many cells
    /// as its header, with the same figures as the text.
    #[test]
    fn the_markdown_tables_have_a_row_per_configuration_and_every_cell() {
        let md = report_markdown(&report());
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
        assert_eq!(rows.len(), 2 * (2 + 2), "{md}");
        for r in &rows {
            assert_eq!(r.matches('|').count(), 7, "{r}");
        }
        assert_eq!(
            rows[3],
            "| lqr_i / ukf+disturbance+offset_free | 40 | 38 | 2 | 0 | 0 |"
        );
        assert!(rows[1].starts_with("|:---|---:|"));
        assert!(md.contains("| lqr / truth | phi | 5.7 deg | 50 % | 4/4 [0.51,1.00] | 1.00 - |"));
    }
}
