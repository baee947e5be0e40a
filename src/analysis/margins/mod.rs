//! How much of each effect the model leaves out a configuration tolerates: measured on the
//! engine plant by bisection with the experiment's own criteria, and beside it the linear
//! prediction where one exists ([`crate::control::robustness`]).
//!
//! Method. For each effect, the experiment is flown with only that effect changed (the rest
//! of its `[plant]` as configured): first at zero (the effect off), which must pass; then at
//! a starting value doubled until a flight fails (or the cap passes: the margin is at least
//! the cap); then bisected between the last pass and the first failure to 2 % (whole engine
//! steps for the delay). The margin is the largest value that passed. This assumes one
//! pass/fail boundary along the effect; a non-monotone configuration (passing again beyond a
//! failure) is not searched for. Effects are flown in parallel, one bisection per thread.
//!
//! Wind and turbulence act on the vehicle only through drag; an experiment without drag
//! gets the reference drag for their margins (RotorPy's rotor drag, 1.19e-4 N per m/s per
//! rad/s in-plane and 2.32e-4 axial, and body drag 5e-3, 5e-3, 1e-2 N/(m/s)²), and the drag
//! scale multiplies the experiment's drag (or that reference).

pub mod stability;

use crate::control::robustness::{
    Actuation, ChannelMargin, ContinuousPlant, LinearFeedback, RobustnessError,
};
use crate::experiment::EstimatorVariant;
use crate::experiment::{Experiment, Feedback};
use crate::model::Model;
use crate::run::{run_experiment_with, Components, FromFile, RunError, RunOptions};
use rayon::prelude::*;
use serde::Serialize;
use stability::FlightFailure;

/// A relative disagreement beyond which the report flags a measured margin against its
/// linear prediction.
pub const DISAGREEMENT: f64 = 0.2;

pub use crate::experiment::variant::{Effect, REFERENCE_BODY_DRAG, REFERENCE_ROTOR_DRAG};

/// What bounds a measured margin.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Bound {
    /// The configuration fails even with the effect off: no margin.
    FailsWithout,
    /// Passed at `passing`, failed at `failing` (the margin lies between).
    Between {
        /// The largest value that passed (in the effect's unit).
        passing: f64,
        /// The smallest value that failed (in the effect's unit).
        failing: f64,
    },
    /// Passed up to the search's cap.
    AtLeast {
        /// The largest value that passed (in the effect's unit).
        passing: f64,
    },
}

/// One effect's measured margin.
#[derive(Clone, Debug, Serialize)]
pub struct MeasuredMargin {
    /// The effect searched along.
    pub effect: Effect,
    /// Unit of the effect's values (s, m/s, ×, N·m·s/rad or N·m).
    pub unit: &'static str,
    /// What bounds the margin.
    pub bound: Bound,
    /// Flights it took.
    pub trials: usize,
    /// What failed at the first failing value: the criteria not met, or the divergence.
    pub failed_by: Vec<String>,
    /// How the flight at the first failing value failed (none when nothing failed).
    pub failure: Option<FlightFailure>,
    /// The flights carry the reference drag (the experiment has none).
    pub reference_drag: bool,
    /// The criteria the flights were judged by.
    #[serde(skip)]
    pub judged: Vec<String>,
}

impl MeasuredMargin {
    /// The largest value that passed.
    pub fn passing(&self) -> Option<f64> {
        match self.bound {
            Bound::FailsWithout => None,
            Bound::Between { passing, .. } | Bound::AtLeast { passing } => Some(passing),
        }
    }
}

/// A linear stability limit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Limit {
    /// The loop loses stability at `value`.
    At {
        /// The effect's value (in its unit).
        value: f64,
    },
    /// Stable up to the search's cap.
    Beyond {
        /// The search's cap (in the effect's unit).
        cap: f64,
    },
}

impl Limit {
    fn of(found: Option<f64>) -> Self {
        found.map_or(Limit::Beyond { cap: LINEAR_CAP }, |value| Limit::At {
            value,
        })
    }

    /// The value where the loop loses stability; `None` when it is stable up to the cap.
    pub fn value(self) -> Option<f64> {
        match self {
            Limit::At { value } => Some(value),
            Limit::Beyond { .. } => None,
        }
    }
}

/// One input channel's linear margins.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelPrediction {
    /// Name of the input (rotor or joint).
    pub input: String,
    /// The loop transfer's crossover and margins at this input.
    #[serde(flatten)]
    pub loop_transfer: ChannelMargin,
    /// s: the delay on this input alone and the lag of this rotor alone (none for a joint) at
    /// which the linearized loop loses stability (closed-loop eigenvalues).
    pub delay_margin_eigen: Limit,
    /// s: the lag of this rotor alone at which the linearized loop loses stability (`None` for a
    /// joint).
    pub lag_margin_eigen: Option<Limit>,
}

/// The linear predictions of the configuration's loop.
#[derive(Clone, Debug, Serialize)]
pub struct LinearPrediction {
    /// s: the loop's tick (the control period for truth feedback, the estimator's otherwise).
    pub tick: f64,
    /// Spectral radius of the nominal closed loop over one hyperperiod.
    pub spectral_radius: f64,
    /// s: every input delayed alike; every rotor lagged alike (what the engine's effects do).
    pub delay_margin: Limit,
    /// s: the rotor time constant, alike on every rotor, at which the linearized loop loses
    /// stability.
    pub lag_margin: Limit,
    /// Per input (single-rate loops only).
    pub channels: Option<Vec<ChannelPrediction>>,
}

/// A measured margin beside its linear prediction.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// The effect compared (actuator delay or rotor time constant).
    pub effect: Effect,
    /// The measured margin (the midpoint of its bracket) and the linear stability limit.
    pub measured: f64,
    /// The linear stability limit, in the effect's unit.
    pub predicted: f64,
    /// measured / predicted
    pub ratio: f64,
    /// Whether the ratio is off one by more than `DISAGREEMENT`.
    pub disagrees: bool,
    /// The linear loop's slowest mode at the measured margin: its spectral radius per tick
    /// and time constant (s).
    pub radius_at_measured: f64,
    /// s: the slowest mode's time constant at the measured margin (infinite when unstable).
    pub slowest_time_constant: f64,
    /// s: the slowest mode's time constant of the nominal loop (infinite when unstable).
    pub nominal_slowest_time_constant: f64,
    /// What explains the comparison, from how the flight at the failing value failed.
    pub note: String,
}

/// What a margins search judges each flight by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Judgement {
    /// The experiment's own criteria (its performance bounds), flown as the file says.
    Criteria,
    /// Stability only ([`stability`]): bounded, no estimator failure, no growing envelope,
    /// from a start at the first reference with a settled covariance.
    Stability,
}

/// The `margins` report.
#[derive(Clone, Debug, Serialize)]
pub struct MarginsReport {
    /// Name of the experiment.
    pub experiment: String,
    /// What each flight was judged by.
    pub judgement: Judgement,
    /// The experiment's file, as displayed.
    pub source: String,
    /// What the controller is fed: the true state or the estimate.
    pub feedback: Feedback,
    /// The estimator variant in the loop (estimate feedback only).
    pub estimator: Option<String>,
    /// s: the criteria's window starts here.
    pub criteria_from: f64,
    /// The criteria every flight is judged by (those of the experiment that apply to this
    /// configuration).
    pub criteria: Vec<String>,
    /// One measured margin per effect.
    pub measured: Vec<MeasuredMargin>,
    /// The linear predictions, when the linear loop could be built.
    pub linear: Option<LinearPrediction>,
    /// Why there is no linear prediction, when there is none.
    pub linear_unavailable: Option<String>,
    /// Each measured margin beside its linear prediction, where there is one (delay and lag).
    pub comparisons: Vec<Comparison>,
    /// Flights over every effect.
    pub trials: usize,
}

/// Why a margins search could not run.
#[derive(Debug, thiserror::Error)]
pub enum MarginsError {
    /// The experiment could not be configured, built or flown.
    #[error("{0}")]
    Run(#[from] RunError),
    /// An estimator variant was asked for an experiment without an estimator.
    #[error(
        "--estimator applies to estimate feedback: the experiment needs an [estimator] section"
    )]
    NoEstimator,
    /// An estimator variant was asked for together with truth feedback.
    #[error(
        "--estimator chooses the filter the controller is fed: it does not go with truth feedback"
    )]
    EstimatorWithTruth,
    /// The thread pool could not be built.
    #[error("cannot start the worker threads: {0}")]
    Threads(String),
}

/// The configuration `margins` measures: `exp` with `feedback`, and `variant` applied.
pub fn configure(
    exp: &Experiment,
    feedback: Feedback,
    variant: Option<EstimatorVariant>,
) -> Result<Experiment, MarginsError> {
    let mut e = exp.clone();
    e.feedback = feedback;
    if let Some(v) = variant {
        let est = e.estimator.as_mut().ok_or(MarginsError::NoEstimator)?;
        v.apply(est, &mut e.imu, &mut e.controller);
    }
    match feedback {
        Feedback::Estimate if e.estimator.is_none() => return Err(RunError::NoEstimator.into()),
        // The estimator is not in the loop: it is not flown and its criteria do not apply
        // (as in a campaign's truth-feedback trials).
        Feedback::Truth => {
            if variant.is_some() {
                return Err(MarginsError::EstimatorWithTruth);
            }
            e.estimator = None;
            e.imu = None;
            e.controller.offset_free = false;
        }
        Feedback::Estimate => {}
    }
    Ok(e)
}

/// How the flights of a search are flown and judged: the experiment's criteria, or
/// stability from a settled start ([`stability`]).
pub enum Mode {
    /// Each flight flown as the file says, judged by the experiment's criteria.
    Criteria,
    /// Each flight started from a settled covariance at the first reference, judged by stability
    /// only.
    Stability(stability::SettledStart),
}

/// One flight's outcome.
struct Flown {
    passed: bool,
    /// What failed, as text (the criteria not met, or what the run did).
    failed_by: Vec<String>,
    failure: Option<FlightFailure>,
    /// The criteria judged (criteria mode), or the stability judgement's name.
    judged: Vec<String>,
}

/// One flight of `exp` in `mode`.
fn fly(exp: &Experiment, mode: &Mode) -> Result<Flown, RunError> {
    let components: &dyn Components = match mode {
        Mode::Criteria => &FromFile,
        Mode::Stability(settled) => settled,
    };
    let out = run_experiment_with(
        exp,
        components,
        RunOptions {
            feedback: exp.feedback,
            shadow: false,
            clearance: false,
            consistency: false,
        },
    )?;
    if let Mode::Stability(_) = mode {
        let layout = exp.model_vehicle.layout();
        let verdict = stability::judge(&layout, &out.engine, stability::driven(exp));
        return Ok(Flown {
            passed: verdict.is_none(),
            failed_by: verdict.iter().map(|(_, text)| text.clone()).collect(),
            failure: verdict.map(|(f, _)| f),
            judged: vec!["stability (bounded, no estimator failure, no growing envelope)".into()],
        });
    }
    let mut failed_by: Vec<String> = out
        .criteria
        .iter()
        .filter(|c| !c.passed)
        .map(|c| format!("{} ({:.4} > {:.4} {})", c.name, c.value, c.limit, c.unit))
        .collect();
    let mut failure = FlightFailure::of_trace(&out.engine);
    if let Some(d) = &out.diverged {
        failed_by.insert(0, format!("diverged at {:.2} s ({:?})", d.time, d.reason));
    }
    if failure.is_none() {
        if let Some(reason) = out.estimation.as_ref().and_then(|e| e.failure.clone()) {
            failed_by.insert(0, format!("estimator failed ({reason})"));
            failure = Some(FlightFailure::Estimator {
                time: exp.duration,
                reason,
            });
        }
    }
    if failure.is_none() && !out.passed {
        failure = Some(FlightFailure::Criteria);
    }
    Ok(Flown {
        passed: out.passed,
        failed_by,
        failure,
        judged: out.criteria.iter().map(|c| c.name.clone()).collect(),
    })
}

/// Bisects one effect with the experiment's criteria (see the module documentation).
pub fn measure(exp: &Experiment, effect: Effect) -> Result<MeasuredMargin, RunError> {
    measure_in(exp, effect, &Mode::Criteria)
}

/// Bisects one effect, each flight flown and judged in `mode`.
pub fn measure_in(
    exp: &Experiment,
    effect: Effect,
    mode: &Mode,
) -> Result<MeasuredMargin, RunError> {
    let mut trials = 0usize;
    let mut try_value = |v: f64| -> Result<Flown, RunError> {
        trials += 1;
        fly(&effect.apply(exp, v), mode)
    };
    let first = fly(&effect.apply(exp, 0.0), mode)?;
    let judged = first.judged.clone();
    let done = |bound, trials: usize, failed: Option<Flown>| {
        let (failed_by, failure) = failed.map_or((Vec::new(), None), |f| (f.failed_by, f.failure));
        MeasuredMargin {
            effect,
            unit: effect.unit(),
            bound,
            trials: trials + 1,
            failed_by,
            failure,
            reference_drag: effect.uses_reference_drag(exp),
            judged: judged.clone(),
        }
    };
    if !first.passed {
        return Ok(done(Bound::FailsWithout, 0, Some(first)));
    }
    let delay = effect == Effect::ActuatorDelay;
    let step = exp.plant.dt;
    let snap = |v: f64| {
        if delay {
            (v / step).round().max(1.0) * step
        } else {
            v
        }
    };
    let (start, cap) = effect.range();
    let (mut lo, mut v) = (0.0, snap(start));
    let (mut hi, mut failed) = loop {
        let flown = try_value(v)?;
        if !flown.passed {
            break (v, flown);
        }
        lo = v;
        if v >= cap {
            return Ok(done(Bound::AtLeast { passing: lo }, trials, None));
        }
        v = snap((2.0 * v).min(cap));
    };
    loop {
        let mid = if delay {
            let (a, b) = ((lo / step).round(), (hi / step).round());
            if b - a <= 1.0 {
                break;
            }
            ((a + b) / 2.0).floor() * step
        } else {
            if hi - lo <= 0.02 * hi {
                break;
            }
            if lo > 0.0 {
                (lo * hi).sqrt()
            } else {
                0.5 * hi
            }
        };
        let flown = try_value(mid)?;
        if flown.passed {
            lo = mid;
        } else {
            (hi, failed) = (mid, flown);
        }
    }
    Ok(done(
        Bound::Between {
            passing: lo,
            failing: hi,
        },
        trials,
        Some(failed),
    ))
}

/// The linear loop of the configuration (truth: state feedback at the control period;
/// estimate: the LQG loop at the estimator period).
pub fn linear_feedback(exp: &Experiment) -> Result<LinearFeedback, MarginsError> {
    let rotors = exp.model_vehicle.n_rotors();
    match exp.feedback {
        Feedback::Truth => {
            let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
            let controller = exp.controller(&model).map_err(RunError::from)?;
            let design = &controller.designs()[0];
            let integrated = if design.k.ncols() > design.continuous.a.nrows() {
                design.measured.clone()
            } else {
                Vec::new()
            };
            Ok(LinearFeedback::State {
                plant: ContinuousPlant {
                    a: design.continuous.a.clone(),
                    b: design.continuous.b.clone(),
                    rotors,
                },
                k: design.k.clone(),
                integrated,
                dt: exp.controller.control_dt,
            })
        }
        Feedback::Estimate => {
            let l = crate::analysis::prediction::linear_loop(exp)?;
            let plant = ContinuousPlant {
                a: l.a_continuous,
                b: l.b_continuous,
                rotors,
            };
            LinearFeedback::estimate(plant, l.linear, l.period).map_err(|e| {
                MarginsError::Run(RunError::Component {
                    component: format!("{}: linear margins", exp.source.display()),
                    source: Box::new(e),
                })
            })
        }
    }
}

/// s: the delays and lags the linear search goes up to.
const LINEAR_CAP: f64 = 2.0;

/// The linear predictions of `f`, the linear loop of `exp` ([`linear_feedback`]).
pub fn linear_prediction(
    exp: &Experiment,
    f: &LinearFeedback,
) -> Result<LinearPrediction, RobustnessError> {
    let names = crate::control::trim::InputLimits::from_vehicle(&exp.model_vehicle).names;
    let tick = match f {
        LinearFeedback::State { dt, .. } => *dt,
        LinearFeedback::Estimate { tick, .. } => *tick,
    };
    let channels = match f.channel_margins()? {
        Some(margins) => Some(
            margins
                .into_iter()
                .enumerate()
                .map(|(i, m)| {
                    Ok(ChannelPrediction {
                        input: names.get(i).cloned().unwrap_or_else(|| format!("u{i}")),
                        loop_transfer: m,
                        delay_margin_eigen: Limit::of(f.delay_margin(Some(i), LINEAR_CAP)?),
                        lag_margin_eigen: (i < exp.model_vehicle.n_rotors())
                            .then(|| f.lag_margin(Some(i), LINEAR_CAP).map(Limit::of))
                            .transpose()?,
                    })
                })
                .collect::<Result<Vec<_>, RobustnessError>>()?,
        ),
        None => None,
    };
    Ok(LinearPrediction {
        tick,
        spectral_radius: f.spectral_radius(Actuation::default())?,
        delay_margin: Limit::of(f.delay_margin(None, LINEAR_CAP)?),
        lag_margin: Limit::of(f.lag_margin(None, LINEAR_CAP)?),
        channels,
    })
}

fn compare(
    exp: &Experiment,
    f: &LinearFeedback,
    m: &MeasuredMargin,
    predicted: f64,
) -> Result<Comparison, RobustnessError> {
    let measured = match m.bound {
        Bound::Between { passing, failing } => 0.5 * (passing + failing),
        Bound::AtLeast { passing } => passing,
        Bound::FailsWithout => 0.0,
    };
    let act = match m.effect {
        Effect::ActuatorDelay => Actuation {
            delay: measured,
            ..Actuation::default()
        },
        _ => Actuation {
            rotor_time_constant: measured,
            ..Actuation::default()
        },
    };
    let tick = match f {
        LinearFeedback::State { dt, .. } => *dt,
        LinearFeedback::Estimate { tick, .. } => *tick,
    };
    let rho = f.spectral_radius(act)?;
    let period = match f {
        LinearFeedback::Estimate { linear, .. } => {
            crate::control::lqg::hyperperiod(linear) as f64 * tick
        }
        LinearFeedback::State { .. } => tick,
    };
    let nominal = f.spectral_radius(Actuation::default())?;
    let time_constant = |rho: f64| {
        if rho < 1.0 {
            -period / rho.ln()
        } else {
            f64::INFINITY
        }
    };
    let nominal_slowest = time_constant(nominal);
    let slowest = time_constant(rho);
    let ratio = measured / predicted;
    let disagrees = (ratio - 1.0).abs() > DISAGREEMENT;
    let from = exp.criteria.from_time;
    let what = m.effect.name();
    let first = m.failed_by.first().map_or("", String::as_str);
    let within = format!(
        "within {:.0} %: the engine's limit is the linearized loop's stability limit",
        DISAGREEMENT * 100.0
    );
    // What the flight at the failing value did decides the explanation.
    let note = match &m.failure {
        _ if !disagrees => within,
        Some(FlightFailure::Diverged { time, reason }) if ratio < 1.0 => format!(
            "the flight at the failing value diverged ({reason} at {time:.2} s): the loop on the \
             engine loses stability at {:.0} % of the linearized loop's limit; the linear \
             prediction misses what destabilizes it there (the loop's nonlinearity or a start \
             the linearization does not see)",
            ratio * 100.0
        ),
        Some(FlightFailure::Estimator { time, reason }) if ratio < 1.0 => format!(
            "the estimator failed at the failing value ({reason} at {time:.2} s): the filter \
             breaks down at {:.0} % of the linearized loop's stability limit, which assumes a \
             filter that keeps working",
            ratio * 100.0
        ),
        Some(FlightFailure::Growing { trend }) if ratio < 1.0 => format!(
            "the error envelope grows at the failing value ({:.1}× from the first quarter to \
             the last, {:.3}/s): the loop on the engine is unstable at {:.0} % of the \
             linearized loop's limit",
            trend.growth,
            trend.rate,
            ratio * 100.0
        ),
        Some(FlightFailure::Unbounded { what }) if ratio < 1.0 => format!(
            "the flight at the failing value left its bounds ({what}) at {:.0} % of the \
             linearized loop's limit",
            ratio * 100.0
        ),
        _ if ratio < 1.0 && first.contains("rmse") => format!(
            "the first failure is the estimation error ({first}): the filter's model has no \
             {what}, so it mispredicts the motion and its estimate drifts while the loop is \
             far from unstable; a stability margin does not bound estimation accuracy, so \
             the linear margin overstates what this configuration tolerates {:.1}-fold",
            1.0 / ratio
        ),
        _ if ratio < 1.0 => format!(
            "the control errors leave the criteria while the run stays bounded and the \
             linearized loop is still stable (its slowest mode's time constant is \
             {slowest:.2} s at the engine's limit, {nominal_slowest:.2} s without the {what}; \
             criteria from {from} s): the criteria bound performance, not stability, so the \
             linear margin overstates what this configuration tolerates {:.1}-fold",
            1.0 / ratio
        ),
        _ => format!(
            "the engine passes beyond the linear stability limit ({:.0} %): the loop's \
             nonlinearity (saturation, a bounded oscillation) keeps the errors inside the \
             judgement where the linearized loop grows without bound",
            ratio * 100.0
        ),
    };
    Ok(Comparison {
        effect: m.effect,
        measured,
        predicted,
        ratio,
        disagrees,
        radius_at_measured: rho,
        slowest_time_constant: slowest,
        nominal_slowest_time_constant: nominal_slowest,
        note,
    })
}

/// Measures the margins of `effects` of `exp` (configured by [`configure`]) on `threads`
/// threads (all cores if `None`), with the linear predictions, judged by the experiment's
/// criteria.
pub fn margins(
    exp: &Experiment,
    effects: &[Effect],
    threads: Option<usize>,
) -> Result<MarginsReport, MarginsError> {
    margins_judged(exp, effects, threads, Judgement::Criteria)
}

/// [`margins`] judged as `judgement` says: in stability mode every flight is `exp`'s
/// stability flight ([`stability::stability_experiment`]) from a settled covariance.
pub fn margins_judged(
    exp: &Experiment,
    effects: &[Effect],
    threads: Option<usize>,
    judgement: Judgement,
) -> Result<MarginsReport, MarginsError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| MarginsError::Threads(e.to_string()))?;
    let (flown, mode) = match judgement {
        Judgement::Criteria => (exp.clone(), Mode::Criteria),
        Judgement::Stability => {
            let stab = stability::stability_experiment(exp)?;
            let covariance = stability::settled_covariance(&stab)?;
            (
                stab,
                Mode::Stability(stability::SettledStart { covariance }),
            )
        }
    };
    let (measured, linear) = pool.install(|| {
        rayon::join(
            || {
                effects
                    .par_iter()
                    .map(|&e| measure_in(&flown, e, &mode))
                    .collect::<Result<Vec<_>, RunError>>()
            },
            || linear_feedback(exp).map(|f| (linear_prediction(exp, &f), f)),
        )
    });
    let measured = measured?;
    let (linear, linear_unavailable, comparisons) = match linear {
        Ok((Ok(prediction), f)) => {
            let mut comparisons = Vec::new();
            for m in &measured {
                let predicted = match m.effect {
                    Effect::ActuatorDelay => prediction.delay_margin.value(),
                    Effect::RotorTimeConstant => prediction.lag_margin.value(),
                    _ => None,
                };
                if let (Some(p), Some(_)) = (predicted, m.passing()) {
                    if let Ok(c) = compare(exp, &f, m, p) {
                        comparisons.push(c);
                    }
                }
            }
            (Some(prediction), None, comparisons)
        }
        Ok((Err(e), _)) => (None, Some(e.to_string()), Vec::new()),
        Err(e) => (None, Some(e.to_string()), Vec::new()),
    };
    Ok(MarginsReport {
        experiment: exp.name.clone(),
        judgement,
        source: exp.source.display().to_string(),
        feedback: exp.feedback,
        estimator: exp
            .estimator
            .as_ref()
            .filter(|_| exp.feedback == Feedback::Estimate)
            .map(|e| {
                let mut v = EstimatorVariant::plain(e.config.kind);
                v.disturbance =
                    e.disturbance.selection != crate::experiment::DisturbanceSelection::None;
                v.offset_free = exp.controller.offset_free;
                v.imu = exp.imu.is_some();
                v.to_string()
            }),
        criteria_from: exp.criteria.from_time,
        criteria: measured
            .first()
            .map(|m| m.judged.clone())
            .unwrap_or_default(),
        trials: measured.iter().map(|m| m.trials).sum(),
        measured,
        linear,
        linear_unavailable,
        comparisons,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::load_experiment;

    /// The paper case with true-state feedback and its linear loop.
    fn paper() -> (Experiment, LinearFeedback) {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/paper_case.toml");
        let exp = configure(&load_experiment(&path).unwrap(), Feedback::Truth, None).unwrap();
        let f = linear_feedback(&exp).unwrap();
        (exp, f)
    }

    /// A delay search that failed at 4 ms (the linear margin is 9 ms: ratio 0.44) as `failure`.
    fn failed_at_4_ms(failure: FlightFailure, failed_by: &str) -> MeasuredMargin {
        MeasuredMargin {
            effect: Effect::ActuatorDelay,
            unit: "s",
            bound: Bound::Between {
                passing: 0.003,
                failing: 0.005,
            },
            trials: 5,
            failed_by: vec![failed_by.into()],
            failure: Some(failure),
            reference_drag: false,
            judged: Vec::new(),
        }
    }

    /// The note follows what the flight at the failing value did: planted, each kind of
    /// failure gets its own explanation, and only a flight that met no criterion but stayed
    /// bounded is said to be limited by performance.
    #[test]
    fn the_note_explains_what_the_failing_flight_did() {
        let (exp, f) = paper();
        let predicted = 0.009;
        let note = |failure, failed_by| {
            compare(&exp, &f, &failed_at_4_ms(failure, failed_by), predicted)
                .unwrap()
                .note
        };
        let performance = "bound performance, not stability";
        let diverged = note(
            FlightFailure::Diverged {
                time: 2.04,
                reason: "tilt beyond 80° (theta)".into(),
            },
            "diverged at 2.04 s",
        );
        assert!(
            diverged.contains("diverged (tilt beyond 80° (theta) at 2.04 s)"),
            "{diverged}"
        );
        assert!(!diverged.contains(performance), "{diverged}");
        let estimator = note(
            FlightFailure::Estimator {
                time: 3.0,
                reason: "covariance not positive definite".into(),
            },
            "estimator failed",
        );
        assert!(estimator.contains("the estimator failed"), "{estimator}");
        assert!(!estimator.contains(performance), "{estimator}");
        let growing = note(
            FlightFailure::Growing {
                trend: stability::EnvelopeTrend {
                    first: 1.0,
                    last: 3.0,
                    growth: 3.0,
                    rate: 0.024,
                },
            },
            "growing envelope",
        );
        assert!(growing.contains("envelope grows") && !growing.contains(performance));
        let unbounded = note(
            FlightFailure::Unbounded {
                what: "1.2 m from the reference".into(),
            },
            "unbounded",
        );
        assert!(unbounded.contains("left its bounds") && !unbounded.contains(performance));
        let rmse = note(
            FlightFailure::Criteria,
            "max_attitude_rmse_deg (1.03 > 1.00 deg)",
        );
        assert!(rmse.contains("estimation error"), "{rmse}");
        let criteria = note(
            FlightFailure::Criteria,
            "max_joint_error_deg (1.5 > 1.0 deg)",
        );
        assert!(criteria.contains(performance), "{criteria}");
        // Within 20 % the note says they agree, whatever failed.
        let mut close = failed_at_4_ms(FlightFailure::Criteria, "max_joint_error_deg");
        close.bound = Bound::Between {
            passing: 0.0085,
            failing: 0.0095,
        };
        let agrees = compare(&exp, &f, &close, predicted).unwrap();
        assert!(
            !agrees.disagrees && agrees.note.starts_with("within 20 %"),
            "{}",
            agrees.note
        );
    }
}
