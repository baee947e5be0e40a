//! `muav-validate margins`: the largest value of each plant-side effect a configuration
//! still passes, beside the linear predictions (method in [`crate::analysis::margins`]).

use super::{print_json, Failure};
use crate::analysis::margins::{
    configure, margins_judged, Bound, Effect, Judgement, Limit, MarginsReport,
};
use crate::campaign::EstimatorVariant;
use crate::experiment::{load_experiment, Feedback};
use std::fmt::Write;
use std::path::PathBuf;

/// What `margins` was asked to do.
pub(super) struct Options {
    pub experiment: PathBuf,
    pub feedback: Option<Feedback>,
    pub estimator: Option<EstimatorVariant>,
    /// Empty: every effect.
    pub effects: Vec<Effect>,
    pub threads: Option<usize>,
    /// Judge stability only ([`crate::analysis::margins::stability`]).
    pub stability: bool,
    pub json: bool,
}

/// Runs `margins`; exit 0 when it ran (the margins are results, not checks).
pub(super) fn run(o: &Options) -> Result<(), Failure> {
    let (path, feedback, estimator) = (&o.experiment, o.feedback, o.estimator);
    let effects = if o.effects.is_empty() {
        Effect::ALL.to_vec()
    } else {
        o.effects.clone()
    };
    let exp = load_experiment(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    let feedback = feedback.unwrap_or(if estimator.is_some() {
        Feedback::Estimate
    } else {
        exp.feedback
    });
    let exp = configure(&exp, feedback, estimator)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
    let judgement = if o.stability {
        Judgement::Stability
    } else {
        Judgement::Criteria
    };
    let report = margins_judged(&exp, &effects, o.threads, judgement)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
    if o.json {
        print_json(&report)
    } else {
        print!("{}", report_text(&report));
        Ok(())
    }
}

fn limit(l: Option<Limit>) -> String {
    match l {
        Some(Limit::At { value: v }) => value(Some(v), "s"),
        Some(Limit::Beyond { cap }) => format!("> {}", value(Some(cap), "s")),
        None => "n/a".into(),
    }
}

fn value(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(v) if unit == "s" && v < 1.0 => format!("{:.1} ms", v * 1e3),
        Some(v) if unit == "s" => format!("{v:.2} s"),
        Some(v) => format!("{v:.4} {unit}"),
        None => "-".into(),
    }
}

/// The report as text.
pub fn report_text(r: &MarginsReport) -> String {
    let mut s = String::new();
    let judged = match r.judgement {
        Judgement::Criteria => format!("the experiment's criteria (from {} s)", r.criteria_from),
        Judgement::Stability => format!(
            "stability only ({} s from the first reference, settled start)",
            crate::analysis::margins::stability::DURATION
        ),
    };
    let _ = writeln!(
        s,
        "margins of {} ({}), feedback {:?}{}; {judged}, {} flights",
        r.experiment,
        r.source,
        r.feedback,
        r.estimator
            .as_ref()
            .map(|e| format!(" ({e})"))
            .unwrap_or_default(),
        r.trials
    );
    let _ = writeln!(s, "  judged by: {}", r.criteria.join(", "));
    let _ = writeln!(
        s,
        "  {:<33} {:>16} {:>16} {:>7}  first failure",
        "effect", "passes up to", "fails at", "flights"
    );
    for m in &r.measured {
        let (pass, fail) = match m.bound {
            Bound::FailsWithout => ("fails without it".to_string(), "0".to_string()),
            Bound::Between { passing, failing } => {
                (value(Some(passing), m.unit), value(Some(failing), m.unit))
            }
            Bound::AtLeast { passing } => {
                (format!("≥ {}", value(Some(passing), m.unit)), "-".into())
            }
        };
        let _ = writeln!(
            s,
            "  {:<33} {:>16} {:>16} {:>7}  {}",
            if m.reference_drag {
                format!("{} (ref. drag)", m.effect.name())
            } else {
                m.effect.name().to_string()
            },
            pass,
            fail,
            m.trials,
            m.failed_by.first().map_or("", String::as_str)
        );
    }
    match (&r.linear, &r.linear_unavailable) {
        (Some(l), _) => {
            let _ = writeln!(
                s,
                "linear prediction (the loop linearized at the first reference, tick {} s, \
                 spectral radius {:.5}): unstable beyond a delay of {} on every input, a rotor \
                 time constant of {} on every rotor",
                l.tick,
                l.spectral_radius,
                limit(Some(l.delay_margin)),
                limit(Some(l.lag_margin))
            );
            match &l.channels {
                Some(channels) => {
                    let _ = writeln!(
                        s,
                        "  {:<10} {:>15} {:>13} {:>17} {:>15} {:>13}",
                        "input",
                        "crossover",
                        "phase margin",
                        "delay PM/ω_c",
                        "delay (eigen)",
                        "lag (eigen)"
                    );
                    for c in channels {
                        let t = &c.loop_transfer;
                        let _ = writeln!(
                            s,
                            "  {:<10} {:>15} {:>13} {:>17} {:>15} {:>13}",
                            c.input,
                            t.crossover.map_or("-".into(), |w| format!("{w:.2} rad/s")),
                            t.phase_margin_deg
                                .map_or("-".into(), |p| format!("{p:.1}°")),
                            value(t.delay_margin, "s"),
                            limit(Some(c.delay_margin_eigen)),
                            limit(c.lag_margin_eigen),
                        );
                    }
                }
                None => {
                    let _ = writeln!(
                        s,
                        "  (multi-rate loop: it is periodic, so per-input loop transfers are not \
                         given)"
                    );
                }
            }
        }
        (None, Some(why)) => {
            let _ = writeln!(s, "no linear prediction: {why}");
        }
        (None, None) => {}
    }
    if r.measured.iter().any(|m| m.reference_drag) {
        let _ = writeln!(
            s,
            "  (ref. drag: the experiment has no drag, so these flights carry the reference \
             drag, rotor 1.19e-4 / 2.32e-4 N per m/s per rad/s, body 5e-3, 5e-3, 1e-2 N/(m/s)²)"
        );
    }
    for c in &r.comparisons {
        let _ = writeln!(
            s,
            "{}: engine {} against linear {} (ratio {:.2}){}: {}",
            c.effect.name(),
            value(Some(c.measured), "s"),
            value(Some(c.predicted), "s"),
            c.ratio,
            if c.disagrees {
                " — DISAGREE by more than 20 %"
            } else {
                ""
            },
            c.note
        );
    }
    s
}
