//! What a run measured: closed-loop performance from a [`Trace`], estimation quality from its
//! estimator's side, and engine-versus-model differences.

use crate::control::controller::wrap_angle;
use crate::sim::trace::{EstimationTrace, Trace};
use crate::vehicle::state::{Group, StateLayout};
use serde::Serialize;

/// Per-channel tracking metrics of e(t) = x(t) − x*(t) (yaw wrapped).
#[derive(Clone, Debug, Serialize)]
pub struct ChannelMetrics {
    /// Name of the pose channel.
    pub channel: String,
    /// Unit of the channel: m or rad.
    pub unit: String,
    /// e at the last sample.
    pub final_error: f64,
    /// max |e| from the criteria window start to the end.
    pub max_error_in_window: f64,
    /// First time after which |e| stays within the 2 % band: 2 % of |e(0)|, or of the
    /// peak |e| when e(0) = 0. None if it never settles.
    pub settling_time: Option<f64>,
    /// Largest excursion past the setpoint, in % of |e(0)|; None when e(0) = 0.
    pub overshoot_percent: Option<f64>,
}

/// Whole-run metrics.
#[derive(Clone, Debug, Serialize)]
pub struct RunMetrics {
    /// One entry per pose channel (p, Φ, q).
    pub channels: Vec<ChannelMetrics>,
    /// N
    pub peak_rotor_thrust: f64,
    /// N
    pub min_rotor_thrust: f64,
    /// s during which any input was clipped to its limit.
    pub saturation_time: f64,
    /// m: max |p − p*| from the window start on.
    pub max_position_error_in_window: f64,
    /// rad: max over roll, pitch and yaw error from the window start on.
    pub max_attitude_error_in_window: f64,
    /// rad: max over the joints from the window start on.
    pub max_joint_error_in_window: f64,
    /// m: the largest per-axis RMS of the position errors (X, Y, Z) in the window.
    pub rms_position_error_in_window: f64,
    /// rad: the largest per-channel RMS of the roll, pitch and yaw errors in the window.
    pub rms_attitude_error_in_window: f64,
    /// rad: the largest per-joint RMS error in the window.
    pub rms_joint_error_in_window: f64,
}

/// Tracking error of channel `i` at sample `k`.
pub fn tracking_error(layout: &StateLayout, trace: &Trace, k: usize, i: usize) -> f64 {
    let e = trace.truth[k][i] - trace.setpoint[k][i];
    if i == layout.yaw() {
        wrap_angle(e)
    } else {
        e
    }
}

/// Metrics of the pose channels (p, Φ, q) with the window starting at `from_time`.
pub fn run_metrics(layout: &StateLayout, trace: &Trace, from_time: f64) -> RunMetrics {
    let nq = layout.nq();
    let n = trace.time.len();
    let mut channels = Vec::with_capacity(nq);
    for i in 0..nq {
        let e: Vec<f64> = (0..n)
            .map(|k| tracking_error(layout, trace, k, i))
            .collect();
        let e0 = e.first().copied().unwrap_or(0.0);
        let peak = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let reference = if e0.abs() > 1e-12 { e0.abs() } else { peak };
        let band = 0.02 * reference;
        let settling_time = if reference == 0.0 {
            Some(0.0)
        } else {
            match e.iter().rposition(|v| v.abs() > band) {
                None => Some(0.0),
                Some(last) if last + 1 < n => Some(trace.time[last + 1]),
                Some(_) => None,
            }
        };
        let overshoot_percent = (e0.abs() > 1e-12).then(|| {
            let past = e.iter().map(|v| -v * e0.signum()).fold(0.0f64, f64::max);
            100.0 * past / e0.abs()
        });
        let max_error_in_window = if trace.time.iter().any(|t| *t >= from_time - 1e-12) {
            trace
                .time
                .iter()
                .zip(&e)
                .filter(|(t, _)| **t >= from_time - 1e-12)
                .fold(0.0f64, |m, (_, v)| m.max(v.abs()))
        } else {
            f64::INFINITY
        };
        channels.push(ChannelMetrics {
            channel: layout.channel_name(i),
            unit: layout.channel_unit(i).to_string(),
            final_error: e.last().copied().unwrap_or(f64::NAN),
            max_error_in_window,
            settling_time,
            overshoot_percent,
        });
    }
    let thrusts = trace
        .inputs
        .iter()
        .flat_map(|u| u[layout.rotor_inputs()].iter().copied());
    let (min_t, max_t) = thrusts.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let saturation_time =
        trace.saturated.iter().filter(|s| **s).count() as f64 * trace.sample_period;
    let window: Vec<usize> = (0..n)
        .filter(|&k| trace.time[k] >= from_time - 1e-12)
        .collect();
    let max_over = |idx: &[usize], norm: bool| -> f64 {
        window
            .iter()
            .map(|&k| {
                let e: Vec<f64> = idx
                    .iter()
                    .map(|&i| tracking_error(layout, trace, k, i))
                    .collect();
                if norm {
                    e.iter().map(|v| v * v).sum::<f64>().sqrt()
                } else {
                    e.iter().fold(0.0f64, |m, v| m.max(v.abs()))
                }
            })
            .fold(0.0f64, f64::max)
    };
    let group = |g: Group| -> Vec<usize> { layout.group_in_unit(g).collect() };
    let count = window.len().max(1) as f64;
    let worst_rms = |g: Group| -> f64 {
        layout
            .group_in_unit(g)
            .map(|i| {
                (window
                    .iter()
                    .map(|&k| tracking_error(layout, trace, k, i).powi(2))
                    .sum::<f64>()
                    / count)
                    .sqrt()
            })
            .fold(0.0f64, f64::max)
    };
    let empty_window = window.is_empty();
    let or_infinite = |v: f64| if empty_window { f64::INFINITY } else { v };
    RunMetrics {
        channels,
        peak_rotor_thrust: max_t,
        min_rotor_thrust: min_t,
        saturation_time,
        // A run stopped before the window opens has no sample in it: it met no bound.
        max_position_error_in_window: or_infinite(max_over(&group(Group::Position), true)),
        max_attitude_error_in_window: or_infinite(max_over(&group(Group::Attitude), false)),
        max_joint_error_in_window: or_infinite(max_over(&group(Group::Joints), false)),
        rms_position_error_in_window: or_infinite(worst_rms(Group::Position)),
        rms_attitude_error_in_window: or_infinite(worst_rms(Group::Attitude)),
        rms_joint_error_in_window: or_infinite(worst_rms(Group::Joints)),
    }
}

/// max_t |x_a − x_b| per state channel over the common length of two runs.
pub fn max_difference(layout: &StateLayout, a: &Trace, b: &Trace) -> Vec<(String, f64)> {
    (0..layout.nx())
        .map(|i| {
            let d = a
                .truth
                .iter()
                .zip(&b.truth)
                .map(|(x, y)| (x[i] - y[i]).abs())
                .fold(0.0f64, f64::max);
            (layout.channel_name(i), d)
        })
        .collect()
}

/// Estimation quality of a run.
#[derive(Clone, Debug, Serialize)]
pub struct EstimationMetrics {
    /// The estimator's name.
    pub estimator: String,
    /// s: RMSE window start
    pub from_time: f64,
    /// RMS of x̂ − x per state channel over the window (SI, rad)
    pub rmse: Vec<(String, f64)>,
    /// Mean NEES over the window and its degrees of freedom (nx)
    pub mean_nees: f64,
    /// Degrees of freedom of the NEES (nx).
    pub nees_dof: usize,
    /// Mean NIS over the window, mean channels per update, and the 95 % band of the mean of
    /// that many chi-square samples (Wilson–Hilferty)
    pub mean_nis: f64,
    /// Mean number of measurement channels per update.
    pub nis_dof: f64,
    /// 95 % band (low, high) of the mean NIS.
    pub nis_band_95: (f64, f64),
    /// Whether the mean NIS lies inside its 95 % band.
    pub nis_in_band: bool,
    /// Smallest eigenvalue of P and largest |P − Pᵀ| over the run
    pub min_covariance_eigenvalue: f64,
    /// Largest |P − Pᵀ| over the run.
    pub max_covariance_asymmetry: f64,
    /// µs per predict + update (wall time, informative only)
    pub step_micros: f64,
    /// Why the estimator stopped, if it failed.
    pub failure: Option<String>,
    /// The estimator's extra states (disturbance components, sensor biases), in its order;
    /// empty when it has none.
    pub extra_states: Vec<ExtraStateMetrics>,
}

/// One extra state of the estimator over a run: what it settled on and how sure it was.
#[derive(Clone, Debug, Serialize)]
pub struct ExtraStateMetrics {
    /// e.g. `force_z`, `joint_2`, `imu_bias_0`
    pub name: String,
    /// N for a disturbance force, N m for a torque, a bias its channel's unit
    pub unit: String,
    /// Mean and standard deviation of the estimate over the window (SI)
    pub window_mean: f64,
    /// Standard deviation of the estimate over the window (SI).
    pub window_std: f64,
    /// The last estimate and its σ = √P (SI)
    pub final_value: f64,
    /// σ = √P of the last estimate (SI).
    pub final_sigma: f64,
}

impl EstimationMetrics {
    /// The largest RMSE over the channels of group `g`.
    pub fn worst_rmse(&self, layout: &StateLayout, g: Group) -> f64 {
        layout
            .group_in_unit(g)
            .map(|i| self.rmse[i].1)
            .fold(0.0f64, f64::max)
    }
}

/// Wilson–Hilferty approximation of the chi-square quantile with k degrees of freedom at the
/// standard-normal quantile z: k (1 − 2/(9k) + z √(2/(9k)))³ (relative error < 1e-3 for k ≥ 10).
pub fn chi_square_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Estimation metrics of a run with a filter, window from `from_time`.
pub fn estimation_metrics(
    layout: &StateLayout,
    trace: &Trace,
    from_time: f64,
) -> Option<EstimationMetrics> {
    let tr = trace.estimation.as_ref()?;
    let n = tr.estimate.len().min(trace.time.len());
    let window: Vec<usize> = (0..n)
        .filter(|&k| trace.time[k] >= from_time - 1e-12)
        .collect();
    let count = window.len().max(1) as f64;
    let rmse = (0..layout.nx())
        .map(|i| {
            let ss: f64 = window
                .iter()
                .map(|&k| (tr.estimate[k][i] - trace.truth[k][i]).powi(2))
                .sum();
            (layout.channel_name(i), (ss / count).sqrt())
        })
        .collect();
    // NaN when the run did not record consistency figures.
    let mean_nees = if tr.nees.len() == trace.time.len() {
        window.iter().map(|&k| tr.nees[k]).sum::<f64>() / count
    } else {
        f64::NAN
    };
    let nis: Vec<(f64, usize)> = window
        .iter()
        .filter_map(|&k| tr.nis.get(k).copied())
        .filter(|(_, c)| *c > 0)
        .collect();
    let samples = nis.len().max(1) as f64;
    let mean_nis = nis.iter().map(|(v, _)| v).sum::<f64>() / samples;
    let total_dof: f64 = nis.iter().map(|(_, c)| *c as f64).sum();
    let nis_dof = total_dof / samples;
    let band = if total_dof > 0.0 {
        (
            chi_square_quantile(total_dof, -1.959_964) / samples,
            chi_square_quantile(total_dof, 1.959_964) / samples,
        )
    } else {
        (0.0, 0.0)
    };
    Some(EstimationMetrics {
        estimator: tr.estimator.clone(),
        from_time,
        rmse,
        mean_nees,
        nees_dof: layout.nx(),
        mean_nis,
        nis_dof,
        nis_band_95: band,
        nis_in_band: mean_nis >= band.0 && mean_nis <= band.1,
        min_covariance_eigenvalue: tr.min_eigenvalue,
        max_covariance_asymmetry: tr.max_asymmetry,
        step_micros: tr.step_micros,
        failure: tr.failure.clone(),
        extra_states: extra_state_metrics(tr, &window),
    })
}

/// [`ExtraStateMetrics`] of every extra state, over the samples `window` (NaN when the
/// window is empty; the σ of a negative variance, which a failing filter can leave, is NaN).
fn extra_state_metrics(tr: &EstimationTrace, window: &[usize]) -> Vec<ExtraStateMetrics> {
    let last = tr.augmented.len().checked_sub(1);
    tr.augmented_names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let values: Vec<f64> = window
                .iter()
                .filter_map(|&k| tr.augmented.get(k).and_then(|row| row.get(i)))
                .copied()
                .collect();
            let count = values.len() as f64;
            let window_mean = values.iter().sum::<f64>() / count;
            let window_var = values
                .iter()
                .map(|v| (v - window_mean).powi(2))
                .sum::<f64>()
                / count;
            let at_end = |rows: &[Vec<f64>]| {
                last.and_then(|k| rows.get(k))
                    .and_then(|row| row.get(i))
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            ExtraStateMetrics {
                name: name.clone(),
                unit: tr.augmented_units.get(i).copied().unwrap_or("").to_string(),
                window_mean,
                window_std: window_var.sqrt(),
                final_value: at_end(&tr.augmented),
                final_sigma: at_end(&tr.augmented_variance).sqrt(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trace with two extra states over four samples, the window the last three.
    fn trace() -> EstimationTrace {
        EstimationTrace {
            augmented: vec![
                vec![100.0, 0.0],
                vec![1.0, 2.0],
                vec![2.0, 2.0],
                vec![3.0, 2.0],
            ],
            augmented_variance: vec![vec![9.0, 9.0]; 3]
                .into_iter()
                .chain([vec![0.25, -1.0]])
                .collect(),
            augmented_names: vec!["force_z".into(), "joint_1".into()],
            augmented_units: vec!["N", "N m"],
            ..Default::default()
        }
    }

    #[test]
    fn extra_states_report_the_window_and_the_last_estimate() {
        let m = extra_state_metrics(&trace(), &[1, 2, 3]);
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].name.as_str(), m[0].unit.as_str()), ("force_z", "N"));
        // The first sample (100) is outside the window: including it moves the mean to 26.5.
        assert_eq!(m[0].window_mean, 2.0);
        assert!((m[0].window_std - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((m[0].final_value, m[0].final_sigma), (3.0, 0.5));
        assert_eq!((m[1].window_mean, m[1].window_std), (2.0, 0.0));
        // A negative variance left by a failing filter is not reported as a σ.
        assert!(m[1].final_sigma.is_nan());
    }

    #[test]
    fn extra_states_without_samples_are_nan_not_zero() {
        let mut tr = trace();
        tr.augmented.clear();
        tr.augmented_variance.clear();
        let m = extra_state_metrics(&tr, &[]);
        assert_eq!(m.len(), 2);
        assert!(m
            .iter()
            .all(|x| x.window_mean.is_nan() && x.final_value.is_nan()));
        assert!(extra_state_metrics(&EstimationTrace::default(), &[0]).is_empty());
    }
}
