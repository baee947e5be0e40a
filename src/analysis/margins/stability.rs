//! The stability-only judgement of `margins --stability`: whether a flight's loop is stable,
//! not whether it meets the experiment's performance criteria.
//!
//! A stability flight starts at rest at the trim of the experiment's first reference, holds
//! that reference for [`DURATION`], and is nudged off it by [`PERTURBATION_POSITION`] and
//! [`PERTURBATION_ANGLE_DEG`] so that every mode is excited (a loop started exactly at its
//! equilibrium would never show an unstable one). Its sensors are noise-free (no noise, no
//! bias random walk, no dropouts; a constant IMU bias stays): a loop's stability does not
//! depend on the noise that drives it, and without noise a stable loop brings the nudge back
//! to its trim while an unstable one grows from it, with nothing in between to blur the
//! boundary. A filter in the loop starts with zero error and a settled covariance: the
//! covariance at the end of the same flight with the effect off, so that the start carries no
//! transient of the experiment's initial uncertainty. It passes when it is
//! - bounded: not diverged (the loop's own 80° and 1 km bounds), within [`MAX_POSITION`] and
//!   [`MAX_ATTITUDE`] of the reference all run;
//! - without estimator failure;
//! - without a growing envelope ([`envelope_trend`]): the error's oscillation over the
//!   flight's last quarter smaller than over its first (a stable loop's decays; one a little
//!   past its stability limit grows too slowly to leave a position bound in a flight of this
//!   length, but it grows) and, in a noise-free flight, not held above the nudge (a loop that
//!   grew into an oscillation bounded by saturation sits far above it, at its level). A flight driven by
//!   turbulence is stationary, not decaying: there the last quarter may be up to
//!   [`DRIVEN_GROWTH_LIMIT`] times the first.

use crate::control::reference::ReferenceSchedule;
use crate::control::trim::{static_trim, InputLimits};
use crate::estimate::Estimate;
use crate::experiment::{Experiment, Feedback};
use crate::model::Model;
use crate::run::{Components, FromFile, RunError};
use crate::sim::closed_loop::{EstimatorSetup, LoopOptions, LoopSample};
use crate::sim::trace::{DivergenceReason, Trace};
use crate::vehicle::state::StateLayout;
use nalgebra::DMatrix;
use serde::Serialize;

/// s: a stability flight's length.
pub const DURATION: f64 = 60.0;
/// The nudge off the trim at t = 0: 1 cm on each axis, 0.5° in roll, pitch and yaw and on
/// every joint. Small enough that the loop stays linear, far above the engine's agreement
/// with the model's trim (1e-7).
pub const PERTURBATION_POSITION: f64 = 0.01;
/// Degrees: the nudge off the trim in roll, pitch, yaw and on every joint.
pub const PERTURBATION_ANGLE_DEG: f64 = 0.5;
/// The bounds of a bounded flight: m and rad from the reference.
pub const MAX_POSITION: f64 = 1.0;
/// rad: the largest deviation of any attitude angle (yaw wrapped) from the reference of a bounded
/// flight.
pub const MAX_ATTITUDE: f64 = 0.5;
/// The largest growth of the envelope from the first quarter to the last that a flight driven
/// by turbulence is allowed: twice, seven times the spread of a stationary loop's (the two
/// quarters' RMS over 15 s each differ by about 10 % in their logarithm; a loop growing at
/// 0.015/s gains twice over the 45 s between the quarters). A noise-free flight must decay.
pub const DRIVEN_GROWTH_LIMIT: f64 = 2.0;
/// The error's scales in the envelope: 1 cm, 1°, 1° (so that one number weighs position,
/// attitude and joints alike).
const SCALE_POSITION: f64 = 0.01;
const SCALE_ANGLE: f64 = std::f64::consts::PI / 180.0;

/// `exp` as a stability flight (module documentation), before the settled covariance.
pub fn stability_experiment(exp: &Experiment) -> Result<Experiment, RunError> {
    let mut e = exp.clone();
    let first = exp.reference.waypoints[0].pose.clone();
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let limits = InputLimits::from_vehicle(&exp.model_vehicle);
    let trim = static_trim(&model, &limits, first.position, first.yaw, &first.joints)
        .map_err(|source| crate::control::ControllerError::Trim { time: 0.0, source })?;
    let layout = model.layout();
    let mut x0 = trim.state;
    let angle = PERTURBATION_ANGLE_DEG.to_radians();
    for i in layout.position() {
        x0[i] += PERTURBATION_POSITION;
    }
    for i in layout.attitude().chain(layout.joints()) {
        x0[i] += angle;
    }
    e.initial_state = x0;
    e.reference = ReferenceSchedule::constant(first);
    e.duration = DURATION;
    e.criteria.from_time = e.criteria.from_time.min(DURATION);
    if let Some(est) = e.estimator.as_mut() {
        est.initial_error.iter_mut().for_each(|v| *v = 0.0);
        est.rmse_from_time = est.rmse_from_time.min(DURATION);
        // The simulated sensor's noise, not the filter's R*, which stays as designed.
        est.sensor_noise.iter_mut().for_each(|v| *v = 0.0);
        est.dropout = 0.0;
    }
    if let Some(imu) = e.imu.as_mut() {
        let s = &mut imu.spec;
        s.gyro_noise_density = 0.0;
        s.gyro_bias_random_walk = 0.0;
        s.accel_noise_density = 0.0;
        s.accel_bias_random_walk = 0.0;
        s.dropout = 0.0;
    }
    Ok(e)
}

/// The components of a stability flight: the file's, with the filter started at the true
/// state and the settled covariance.
pub struct SettledStart {
    /// The filter's initial covariance (`None`: the file's).
    pub covariance: Option<DMatrix<f64>>,
}

impl Components for SettledStart {
    fn estimator(
        &self,
        exp: &Experiment,
        model: &Model,
        sensors: &mut [Box<dyn crate::sensor::Sensor>],
    ) -> Result<Option<EstimatorSetup>, RunError> {
        let Some(mut setup) = FromFile.estimator(exp, model, sensors)? else {
            return Ok(None);
        };
        if let Some(p) = &self.covariance {
            if p.shape() != setup.initial.p.shape() {
                return Err(RunError::Component {
                    component: format!("{}: settled covariance", exp.source.display()),
                    source: format!(
                        "{}×{} for a filter of {} states",
                        p.nrows(),
                        p.ncols(),
                        setup.initial.x.len()
                    )
                    .into(),
                });
            }
            setup.initial.p = p.clone();
        }
        Ok(Some(setup))
    }
}

/// The covariance at the end of `exp`'s stability flight with the file's initial covariance
/// (None without a filter in the loop).
pub fn settled_covariance(exp: &Experiment) -> Result<Option<DMatrix<f64>>, RunError> {
    if exp.feedback != Feedback::Estimate || exp.estimator.is_none() {
        return Ok(None);
    }
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let mut last: Option<Estimate> = None;
    let options = LoopOptions {
        consistency: false,
        keep_samples: false,
    };
    let mut observe = |s: &LoopSample<'_>| {
        if let Some(e) = s.estimate {
            last = Some(e.clone());
        }
    };
    let trace =
        crate::run::fly_engine(exp, &model, &FromFile, exp.feedback, options, &mut observe)?;
    if let Some(d) = trace.diverged {
        return Err(RunError::Component {
            component: format!("{}: settled covariance", exp.source.display()),
            source: format!(
                "the flight with the effect off did not settle: stopped at {:.2} s ({})",
                d.time, d.reason
            )
            .into(),
        });
    }
    Ok(last.map(|e| e.p))
}

/// The trend of a flight's error envelope: the RMS of its oscillation (about each quarter's
/// mean) over the first and the last quarter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EnvelopeTrend {
    /// The error's RMS (dimensionless: in cm and degrees, `scaled_error`) over the first
    /// and the last quarter of the flight.
    pub first: f64,
    /// The error's RMS over the last quarter (same units as `first`).
    pub last: f64,
    /// last / first.
    pub growth: f64,
    /// 1/s: the growth as a rate, ln(growth) over the time between the quarters' centres.
    pub rate: f64,
}

/// The error at one sample, in units of 1 cm and 1°: position, attitude (yaw wrapped) and
/// joints from the setpoint, into `e` (one entry per coordinate).
fn scaled_error(layout: &StateLayout, x: &[f64], setpoint: &[f64], e: &mut Vec<f64>) {
    e.clear();
    for i in layout.position() {
        e.push((x[i] - setpoint[i]) / SCALE_POSITION);
    }
    for i in layout.attitude().chain(layout.joints()) {
        let mut d = x[i] - setpoint[i];
        if i == layout.yaw() {
            d = crate::control::controller::wrap_angle(d);
        }
        e.push(d / SCALE_ANGLE);
    }
}

/// The nudge's own size in the envelope's units (`scaled_error` of the initial offset).
pub fn nudge_size(layout: &StateLayout) -> f64 {
    let angles = layout.attitude().count() + layout.joints().count();
    (layout.position().count() as f64 * (PERTURBATION_POSITION / SCALE_POSITION).powi(2)
        + angles as f64 * (PERTURBATION_ANGLE_DEG.to_radians() / SCALE_ANGLE).powi(2))
    .sqrt()
}

/// The envelope's trend over `trace`: the RMS of the error (`scaled_error`) about its mean
/// over the last quarter against the first (None for a trace shorter than four samples).
///
/// About the mean, so that a stable loop settling at a constant offset from the reference
/// (a model error the integral action does not reach) decays like one settling on it. A
/// stable noise-free loop's envelope decays from the nudge (to the engine's agreement with
/// the model's trim, 1e-10 here); one driven by turbulence stays at its level. An unstable
/// loop grows, and one that grew into an oscillation bounded by saturation sits far above
/// the nudge: a comparison of the quarters catches both, where a slope over the second half
/// would pass the oscillation.
pub fn envelope_trend(layout: &StateLayout, trace: &Trace) -> Option<EnvelopeTrend> {
    let n = trace
        .time
        .len()
        .min(trace.truth.len())
        .min(trace.setpoint.len());
    if n < 4 {
        return None;
    }
    let quarter = n / 4;
    let mut e = Vec::new();
    let rms = |range: std::ops::Range<usize>, e: &mut Vec<f64>| {
        let len = range.len() as f64;
        let (mut sum, mut sum_sq) = (Vec::new(), Vec::new());
        for k in range {
            scaled_error(layout, &trace.truth[k], &trace.setpoint[k], e);
            sum.resize(e.len(), 0.0);
            sum_sq.resize(e.len(), 0.0);
            for (i, v) in e.iter().enumerate() {
                sum[i] += v;
                sum_sq[i] += v * v;
            }
        }
        let variance: f64 = sum
            .iter()
            .zip(&sum_sq)
            .map(|(s, q)| (q / len - (s / len).powi(2)).max(0.0))
            .sum();
        variance.sqrt()
    };
    let (first, last) = (rms(0..quarter, &mut e), rms(n - quarter..n, &mut e));
    let growth = last / first.max(f64::MIN_POSITIVE);
    let span = trace.time[n - quarter / 2 - 1] - trace.time[quarter / 2];
    Some(EnvelopeTrend {
        first,
        last,
        growth,
        rate: growth.ln() / span,
    })
}

/// How a flight failed, for the report to explain what the run did.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum FlightFailure {
    /// The loop diverged (tilt, distance, a non-finite state, the plant failed).
    Diverged {
        /// s: when the loop diverged.
        time: f64,
        /// What went wrong.
        reason: String,
    },
    /// The estimator failed or handed back an estimate the loop cannot use.
    Estimator {
        /// s: when the estimator failed.
        time: f64,
        /// What went wrong.
        reason: String,
    },
    /// Stability mode: the flight left a bound without diverging.
    Unbounded {
        /// What left its bound, and by how much.
        what: String,
    },
    /// Stability mode: the error envelope grows.
    Growing {
        /// The envelope's trend over the flight.
        trend: EnvelopeTrend,
    },
    /// The experiment's criteria were not met by a flight that neither diverged nor lost
    /// its estimator.
    Criteria,
}

impl FlightFailure {
    /// The divergence of a trace as a failure: an estimator's as such.
    pub fn of_trace(trace: &Trace) -> Option<Self> {
        let d = trace.diverged.as_ref()?;
        Some(match &d.reason {
            DivergenceReason::Estimator(_) | DivergenceReason::Fault(_) => {
                FlightFailure::Estimator {
                    time: d.time,
                    reason: d.reason.to_string(),
                }
            }
            r => FlightFailure::Diverged {
                time: d.time,
                reason: match &d.channel {
                    Some(c) => format!("{r} ({c})"),
                    None => r.to_string(),
                },
            },
        })
    }
}

/// Whether a flight is driven by a stochastic plant effect (turbulence), so that its envelope
/// is stationary rather than decaying (module documentation).
pub fn driven(exp: &Experiment) -> bool {
    exp.plant_effects.turbulence.is_some()
}

/// The stability judgement of a flight (`driven`: by turbulence): None when it passes.
pub fn judge(layout: &StateLayout, trace: &Trace, driven: bool) -> Option<(FlightFailure, String)> {
    if let Some(f) = FlightFailure::of_trace(trace) {
        let text = match &f {
            FlightFailure::Diverged { time, reason } => {
                format!("diverged at {time:.2} s ({reason})")
            }
            FlightFailure::Estimator { time, reason } => {
                format!("estimator failed at {time:.2} s ({reason})")
            }
            _ => unreachable!("of_trace gives a divergence or an estimator failure"),
        };
        return Some((f, text));
    }
    let failure = trace.estimation.as_ref().and_then(|e| e.failure.clone());
    if let Some(reason) = failure {
        return Some((
            FlightFailure::Estimator {
                time: trace.time.last().copied().unwrap_or(0.0),
                reason: reason.clone(),
            },
            format!("estimator failed ({reason})"),
        ));
    }
    for (t, (x, r)) in trace
        .time
        .iter()
        .zip(trace.truth.iter().zip(&trace.setpoint))
    {
        let dp = layout
            .position()
            .map(|i| (x[i] - r[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let da = layout
            .attitude()
            .map(|i| {
                let d = x[i] - r[i];
                if i == layout.yaw() {
                    crate::control::controller::wrap_angle(d).abs()
                } else {
                    d.abs()
                }
            })
            .fold(0.0, f64::max);
        if dp > MAX_POSITION || da > MAX_ATTITUDE {
            let what = format!(
                "{dp:.3} m and {:.1}° from the reference at {t:.2} s (bounds {MAX_POSITION} m, {:.0}°)",
                da.to_degrees(),
                MAX_ATTITUDE.to_degrees()
            );
            return Some((
                FlightFailure::Unbounded { what: what.clone() },
                format!("unbounded: {what}"),
            ));
        }
    }
    let trend = envelope_trend(layout, trace)?;
    let nudge = nudge_size(layout);
    let problem = if driven {
        (trend.growth > DRIVEN_GROWTH_LIMIT)
            .then(|| format!("limit {DRIVEN_GROWTH_LIMIT}× with turbulence"))
    } else if trend.growth >= 1.0 {
        Some("a noise-free loop must decay".to_string())
    } else {
        // Held at its level (not decayed by half) above the nudge: an oscillation bounded by
        // saturation, not a large transient still decaying.
        (trend.last > nudge && trend.growth > 0.5).then(|| {
            format!("held above the nudge's {nudge:.2}: an oscillation bounded by saturation")
        })
    };
    problem.map(|why| {
        let text = format!(
            "growing envelope: RMS {:.3} → {:.3} (in cm and °) from the first quarter to the last, {:.2}× ({:.4}/s; {why})",
            trend.first, trend.last, trend.growth, trend.rate
        );
        (FlightFailure::Growing { trend }, text)
    })
}
