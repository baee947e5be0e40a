//! The campaign's rerun recording: per configuration a scatter of the trials (offset size
//! against study, coloured by outcome), the success-rate curves with their 95 % bands, and the
//! initial positions in 3D; the report as a text document.
//!
//! Plot planes: 2D views draw y downwards, so rates are logged as y = −rate (up is better)
//! and study rows as y = study index (top row first).

use super::report::{report_text, CampaignReport};
use super::trial::{Outcome, TrialResult};
use crate::rrd::{RecordError, Recording};
use std::path::{Path, PathBuf};

/// Colour of an outcome: converged green, diverged red, saturated orange, failed grey.
pub fn outcome_color(o: Outcome) -> [u8; 4] {
    match o {
        Outcome::Converged => [40, 170, 60, 255],
        Outcome::Diverged => [220, 40, 40, 255],
        Outcome::Saturated => [240, 150, 20, 255],
        Outcome::Failed => [120, 120, 140, 255],
    }
}

/// "lqr_i / ukf" → "lqr_i_ukf" (an entity path component).
pub fn slug(label: &str) -> String {
    label
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect::<String>()
        .replace("__", "_")
}

/// Writes the recording of `report` and its `trials` to `path` (complete or not at all).
pub fn record_campaign(
    path: &Path,
    report: &CampaignReport,
    trials: &[TrialResult],
    initial_positions: &[[f64; 3]],
) -> Result<PathBuf, RecordError> {
    let rec = Recording::create(path, "muav-validate campaign")?;
    let mut views = Vec::new();
    for (c, label) in report.configurations.iter().enumerate() {
        let s = slug(label);
        let mine: Vec<(usize, &TrialResult)> = trials
            .iter()
            .enumerate()
            .filter(|(_, t)| t.plan.configuration == c)
            .collect();
        let points: Vec<[f64; 2]> = mine
            .iter()
            .map(|(_, t)| {
                let sign = t
                    .plan
                    .offset
                    .iter()
                    .find(|v| **v != 0.0)
                    .map_or(1.0, |v| v.signum());
                let x = if report.studies[t.plan.study] == "combined" {
                    t.plan.offset_size
                } else {
                    sign * t.plan.offset_size
                };
                [x, t.plan.study as f64 * 0.25]
            })
            .collect();
        let colors: Vec<[u8; 4]> = mine.iter().map(|(_, t)| outcome_color(t.outcome)).collect();
        rec.log_points_2d(&format!("campaign/{s}/trials"), &points, &colors, 0.01);
        let p3: Vec<[f64; 3]> = mine.iter().map(|(i, _)| initial_positions[*i]).collect();
        rec.log_points_3d(&format!("initial/{s}"), &p3, &colors, 0.02);
        for curve in report.curves.iter().filter(|k| &k.configuration == label) {
            let base = format!("curves/{s}/{}", curve.study);
            let mid = |b: &super::roa::Bin| 0.5 * (b.lo + b.hi);
            let rate: Vec<[f64; 2]> = curve
                .bins
                .iter()
                .filter(|b| b.trials > 0)
                .map(|b| [mid(b), -b.rate])
                .collect();
            let low: Vec<[f64; 2]> = curve.bins.iter().map(|b| [mid(b), -b.ci_low]).collect();
            let high: Vec<[f64; 2]> = curve.bins.iter().map(|b| [mid(b), -b.ci_high]).collect();
            rec.log_line_strip_2d(&format!("{base}/rate"), &rate, [30, 90, 200, 255]);
            rec.log_line_strip_2d(&format!("{base}/ci_low"), &low, [30, 90, 200, 90]);
            rec.log_line_strip_2d(&format!("{base}/ci_high"), &high, [30, 90, 200, 90]);
        }
        views.push((format!("trials {label}"), format!("/campaign/{s}")));
        views.push((format!("success rate {label}"), format!("/curves/{s}")));
    }
    rec.log_text_document("report", &report_text(report));
    if let Err(e) = rec.send_plot_blueprint("/initial", &views) {
        rec.abandon();
        return Err(e);
    }
    rec.finish()
}
