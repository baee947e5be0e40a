//! The campaign's rerun recording (static, no timeline):
//! - `factors/<factor>/…`, for every mismatch factor (`base_mass`, `link_mass`, `inertia`,
//!   `yaw_coefficient`, `thrust_limit`) and plant-side effect (`rotor_time_constant`, …) that
//!   varies over the trials: one scatter of each trial's final position error against the
//!   factor, coloured by outcome, one row per configuration (`factors/<factor>/<config>`),
//!   with its axes, ticks and row labels (`factors/<factor>/axes`, `…/labels/…`);
//! - `campaign/<config>/trials`, when the trials start from offsets: offset size (signed by
//!   its direction, the combined study's radius unsigned) against study, coloured by outcome,
//!   with the study names (`campaign/<config>/labels`); `curves/<config>/<study>/{rate,
//!   ci_low,ci_high}` the success rate per bin with its 95 % band; `initial/<config>` the
//!   initial positions in 3D;
//! - `report`: the campaign report as a Markdown document (its tables).
//!
//! Outcome colours: converged green, diverged red, saturated orange, failed grey. The default
//! layout shows the factor scatters in a grid (or, for offset campaigns, the offset views in
//! tabs beside the initial positions) next to the report.
//!
//! Plot planes: 2D views draw y downwards, so every plot here maps its values through
//! `Frame`, which puts larger values higher up.

use super::report::{report_markdown, CampaignReport};
use super::trial::{Outcome, TrialResult};
use crate::output::rrd::{Blueprint, Layout, RecordError, Recording, View, ViewKind};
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

/// A plant parameter that differs between trials: a mismatch factor or a plant-side effect.
struct Factor {
    key: String,
    title: String,
    unit: String,
    /// One value per trial (NaN where a trial does not carry it).
    values: Vec<f64>,
}

/// The mismatch factors and effects whose values differ between the trials.
fn varying_factors(trials: &[TrialResult]) -> Vec<Factor> {
    type Get = fn(&super::trial::MismatchFactors) -> f64;
    let mismatch: [(&str, &str, Get); 5] = [
        ("base_mass", "base mass", |m| m.base_mass),
        ("link_mass", "link mass", |m| m.link_mass),
        ("inertia", "inertia", |m| m.inertia),
        ("yaw_coefficient", "yaw coefficient", |m| m.yaw_coefficient),
        ("thrust_limit", "thrust limit", |m| m.thrust_limit),
    ];
    let mut factors: Vec<Factor> = mismatch
        .iter()
        .map(|(key, title, get)| Factor {
            key: key.to_string(),
            title: title.to_string(),
            unit: "× nominal".into(),
            values: trials.iter().map(|t| get(&t.plan.mismatch)).collect(),
        })
        .collect();
    for effect in crate::experiment::Effect::ALL {
        if trials
            .iter()
            .any(|t| t.plan.effects.iter().any(|(e, _)| *e == effect))
        {
            factors.push(Factor {
                key: effect.key().to_string(),
                title: effect.name().to_string(),
                unit: effect.unit().to_string(),
                values: trials
                    .iter()
                    .map(|t| {
                        t.plan
                            .effects
                            .iter()
                            .find(|(e, _)| *e == effect)
                            .map_or(f64::NAN, |(_, v)| *v)
                    })
                    .collect(),
            });
        }
    }
    factors.retain(|f| {
        let (lo, hi) = range(f.values.iter().copied());
        hi > lo
    });
    factors
}

/// (min, max) of the finite values; (∞, −∞) when there are none.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

/// Round tick positions covering [lo, hi]: steps of 1, 2 or 5 × 10ᵏ, about `n` of them.
fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label: as few digits as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let digits = (-step.abs().log10().floor()).max(0.0) as usize;
    format!("{v:.digits$}")
}

/// A rectangle of a 2D scene (y down) and the data range it shows (larger y drawn higher).
struct Frame {
    /// Scene rectangle: left, top, width, height.
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn point(&self, x: f64, y: f64) -> [f64; 2] {
        let fx = (x - self.x.0) / (self.x.1 - self.x.0);
        let fy = ((y - self.y.0) / (self.y.1 - self.y.0)).clamp(0.0, 1.0);
        [
            self.left + fx * self.width,
            self.top + (1.0 - fy) * self.height,
        ]
    }
    fn outline(&self) -> Vec<[f64; 2]> {
        let (l, t, r, b) = (
            self.left,
            self.top,
            self.left + self.width,
            self.top + self.height,
        );
        vec![[l, t], [r, t], [r, b], [l, b], [l, t]]
    }
}

/// Scene layout of a row chart: `rows` frames stacked, labels on the left, x ticks below.
const ROW_HEIGHT: f64 = 100.0;
const ROW_GAP: f64 = 24.0;
const PLOT_WIDTH: f64 = 1000.0;
const LABEL_MARGIN: f64 = 40.0;
const AXIS_COLOR: [u8; 4] = [150, 150, 160, 255];
const TEXT_COLOR: [u8; 4] = [220, 220, 225, 255];

/// Logs the scatter of one factor: per configuration a row of final position error (log
/// scale) against the factor. Returns the view that shows it.
fn record_factor(
    rec: &Recording,
    factor: &Factor,
    report: &CampaignReport,
    trials: &[TrialResult],
) -> View {
    let root = format!("factors/{}", factor.key);
    let (x_lo, x_hi) = range(factor.values.iter().copied());
    let pad = 0.03 * (x_hi - x_lo);
    let x = (x_lo - pad, x_hi + pad);
    // Final position error, log10, over whole decades covering every trial (floored at a
    // millionth of the largest, so that a noise-free run does not squash the rest).
    let errors: Vec<f64> = trials
        .iter()
        .map(|t| t.final_position_error.max(1e-12))
        .collect();
    let (e_lo, e_hi) = range(errors.iter().copied());
    let top = e_hi.log10().ceil();
    let bottom = e_lo.log10().floor().max(top - 6.0).min(top - 1.0);
    let mut outlines = Vec::new();
    let mut row_label_at = Vec::new();
    let mut row_labels = Vec::new();
    let mut decade_at = Vec::new();
    let mut decade_labels = Vec::new();
    let frames: Vec<Frame> = (0..report.configurations.len())
        .map(|c| Frame {
            left: 0.0,
            top: c as f64 * (ROW_HEIGHT + ROW_GAP) + ROW_GAP,
            width: PLOT_WIDTH,
            height: ROW_HEIGHT,
            x,
            y: (bottom, top),
        })
        .collect();
    for (c, (label, frame)) in report.configurations.iter().zip(&frames).enumerate() {
        let mine: Vec<usize> = (0..trials.len())
            .filter(|&i| trials[i].plan.configuration == c && factor.values[i].is_finite())
            .collect();
        let points: Vec<[f64; 2]> = mine
            .iter()
            .map(|&i| frame.point(factor.values[i], errors[i].log10()))
            .collect();
        let colors: Vec<[u8; 4]> = mine
            .iter()
            .map(|&i| outcome_color(trials[i].outcome))
            .collect();
        rec.log_points_2d(&format!("{root}/{}", slug(label)), &points, &colors, -3.5);
        outlines.push(frame.outline());
        // Labels are centred on their point in screen pixels: above the row's middle they
        // cannot run off the view's left edge however long the configuration's name.
        row_label_at.push([frame.left + frame.width / 2.0, frame.top - ROW_GAP / 2.0]);
        row_labels.push(label.clone());
        // Decade marks at the right end of every row, labelled on the first row only (the
        // rows share the scale; labels on every row would overlap their neighbours').
        for d in [bottom, top] {
            let [px, py] = frame.point(x.1, d);
            outlines.push(vec![[px, py], [px + 12.0, py]]);
            if c == 0 {
                decade_at.push([px + 40.0, py]);
                decade_labels.push(format!("1e{d:.0} m"));
            }
        }
    }
    // The x axis: ticks below the last row, with values.
    let last = frames.last();
    let step_ticks = ticks(x_lo, x_hi, 5);
    let step = if step_ticks.len() > 1 {
        step_ticks[1] - step_ticks[0]
    } else {
        1.0
    };
    let mut tick_at = Vec::new();
    let mut tick_labels = Vec::new();
    if let Some(frame) = last {
        for v in &step_ticks {
            let [px, py] = frame.point(*v, bottom);
            outlines.push(vec![[px, py], [px, py + 10.0]]);
            tick_at.push([px, py + LABEL_MARGIN * 0.6]);
            tick_labels.push(tick_label(*v, step));
        }
        tick_at.push([
            PLOT_WIDTH / 2.0,
            frame.top + ROW_HEIGHT + LABEL_MARGIN * 1.5,
        ]);
        tick_labels.push(format!("{} [{}]", factor.title, factor.unit));
    }
    // Grid lines at the ticks through every row, faint.
    let mut grid = Vec::new();
    for frame in &frames {
        for v in &step_ticks {
            let [px, py] = frame.point(*v, bottom);
            grid.push(vec![[px, py], [px, py - ROW_HEIGHT]]);
        }
    }
    rec.log_line_strips_2d(
        &format!("{root}/axes/grid"),
        &grid,
        [90, 90, 100, 255],
        -1.0,
    );
    rec.log_line_strips_2d(&format!("{root}/axes/frames"), &outlines, AXIS_COLOR, -1.5);
    rec.log_labels_2d(
        &format!("{root}/labels/configurations"),
        &row_label_at,
        &row_labels,
        TEXT_COLOR,
    );
    rec.log_labels_2d(
        &format!("{root}/labels/x"),
        &tick_at,
        &tick_labels,
        TEXT_COLOR,
    );
    rec.log_labels_2d(
        &format!("{root}/labels/error"),
        &decade_at,
        &decade_labels,
        TEXT_COLOR,
    );
    // The viewer draws a label downwards from its point, about 20 pixels for one line: the
    // x axis's title (1.5 margins below the last row) needs two more margins below it, or a
    // grid cell of about 380 pixels (a scale of 0.27 pixels per unit) clips it.
    let height = frames.len() as f64 * (ROW_HEIGHT + ROW_GAP) + ROW_GAP + 3.5 * LABEL_MARGIN;
    View::new(
        ViewKind::Spatial2D,
        format!(
            "final position error [m, log] against {} [{}]",
            factor.title, factor.unit
        ),
        format!("/{root}"),
    )
    .with_bounds([-20.0, PLOT_WIDTH + 120.0, 0.0, height])
}

/// Logs the offset-size view of configuration `c` (offset size against study) and its
/// success-rate curves; returns the two views.
fn record_offsets(
    rec: &Recording,
    c: usize,
    label: &str,
    report: &CampaignReport,
    trials: &[TrialResult],
    initial_positions: &[[f64; 3]],
) -> [View; 2] {
    let s = slug(label);
    let mine: Vec<(usize, &TrialResult)> = trials
        .iter()
        .enumerate()
        .filter(|(_, t)| t.plan.configuration == c)
        .collect();
    // x: offset size in [−1, 1] of the study's range; one row per study.
    let row = |study: usize| study as f64 * (ROW_HEIGHT * 0.6);
    let to_scene = |x: f64, study: usize| [PLOT_WIDTH / 2.0 * (1.0 + x), row(study)];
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
            to_scene(x, t.plan.study)
        })
        .collect();
    let colors: Vec<[u8; 4]> = mine.iter().map(|(_, t)| outcome_color(t.outcome)).collect();
    rec.log_points_2d(&format!("campaign/{s}/trials"), &points, &colors, -3.5);
    let n = report.studies.len();
    let mut lines: Vec<Vec<[f64; 2]>> = (0..n)
        .map(|k| vec![to_scene(-1.0, k), to_scene(1.0, k)])
        .collect();
    let bottom = row(n.saturating_sub(1)) + ROW_HEIGHT * 0.4;
    let mut at = Vec::new();
    let mut labels = Vec::new();
    for v in [-1.0, -0.5, 0.0, 0.5, 1.0] {
        let [px, _] = to_scene(v, 0);
        lines.push(vec![[px, bottom - 10.0], [px, bottom]]);
        at.push([px, bottom + 20.0]);
        labels.push(format!("{v:+.1}"));
    }
    at.push([PLOT_WIDTH / 2.0, bottom + 55.0]);
    labels.push("offset size (fraction of the study's range, signed by direction)".into());
    for (k, study) in report.studies.iter().enumerate() {
        at.push([to_scene(-1.0, k)[0] - 60.0, row(k)]);
        labels.push(study.clone());
    }
    rec.log_line_strips_2d(
        &format!("campaign/{s}/axes"),
        &lines,
        [90, 90, 100, 255],
        -1.0,
    );
    rec.log_labels_2d(&format!("campaign/{s}/labels"), &at, &labels, TEXT_COLOR);
    let p3: Vec<[f64; 3]> = mine.iter().map(|(i, _)| initial_positions[*i]).collect();
    rec.log_points_3d(&format!("initial/{s}"), &p3, &colors, 0.02);
    for curve in report.curves.iter().filter(|k| k.configuration == label) {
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
    [
        View::new(
            ViewKind::Spatial2D,
            format!("trials {label}: offset size against study"),
            format!("/campaign/{s}"),
        )
        .with_bounds([-200.0, PLOT_WIDTH + 40.0, -40.0, bottom + 80.0]),
        View::new(
            ViewKind::Spatial2D,
            format!("success rate {label}"),
            format!("/curves/{s}"),
        ),
    ]
}

/// Writes the recording of `report` and its `trials` to `path` (complete or not at all).
pub fn record_campaign(
    path: &Path,
    report: &CampaignReport,
    trials: &[TrialResult],
    initial_positions: &[[f64; 3]],
) -> Result<PathBuf, RecordError> {
    let rec = Recording::create(path, "muav-validate campaign")?;
    let factors = varying_factors(trials);
    let factor_views: Vec<Layout> = factors
        .iter()
        .map(|f| record_factor(&rec, f, report, trials).into())
        .collect();
    let offsets = trials.iter().any(|t| t.plan.offset_size > 0.0);
    let mut offset_views: Vec<Layout> = Vec::new();
    for (c, label) in report.configurations.iter().enumerate() {
        let [scatter, curves] = record_offsets(&rec, c, label, report, trials, initial_positions);
        offset_views.push(scatter.into());
        offset_views.push(curves.into());
    }
    rec.log_markdown_document("report", &report_markdown(report));
    let report_view: Layout = View::new(ViewKind::TextDocument, "report", "/report").into();
    let initial: Layout = View::new(ViewKind::Spatial3D, "initial positions", "/initial").into();
    let root = match (factor_views.is_empty(), offsets) {
        // A mismatch (or effects) campaign from one hover: the factor scatters and the report
        // (wide enough for its tables beside the long configuration names).
        (false, false) => {
            let columns = if factor_views.len() > 4 { 3 } else { 2 };
            Layout::Horizontal(
                vec![Layout::Grid(columns, factor_views), report_view],
                vec![0.7, 0.3],
            )
        }
        // Offsets and factors both vary: the factor scatters above the offset views.
        (false, true) => Layout::Horizontal(
            vec![
                Layout::Vertical(
                    vec![Layout::Grid(3, factor_views), Layout::Tabs(offset_views)],
                    vec![0.55, 0.45],
                ),
                Layout::Vertical(vec![initial, report_view], vec![0.4, 0.6]),
            ],
            vec![0.75, 0.25],
        ),
        // An offset campaign (or noise only): the offset views beside the initial positions.
        (true, _) => Layout::Horizontal(
            vec![
                Layout::Tabs(offset_views),
                Layout::Vertical(vec![initial, report_view], vec![0.5, 0.5]),
            ],
            vec![0.6, 0.4],
        ),
    };
    let blueprint = Blueprint {
        root,
        timeline: None,
        collapse_side_panels: true,
    };
    if let Err(e) = rec.send_blueprint(&blueprint) {
        rec.abandon();
        return Err(e);
    }
    rec.finish()
}
