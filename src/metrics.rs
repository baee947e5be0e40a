//! Closed-loop performance metrics from a [`LoopTrace`].

use crate::control::controller::wrap_angle;
use crate::sim::closed_loop::LoopTrace;
use crate::state::StateLayout;
use serde::Serialize;

/// Per-channel tracking metrics of e(t) = x(t) − x*(t) (yaw wrapped).
#[derive(Clone, Debug, Serialize)]
pub struct ChannelMetrics {
    pub channel: String,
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
}

/// Tracking error of channel `i` at sample `k`.
pub fn tracking_error(layout: &StateLayout, trace: &LoopTrace, k: usize, i: usize) -> f64 {
    let e = trace.truth[k][i] - trace.setpoint[k][i];
    if i == layout.yaw() {
        wrap_angle(e)
    } else {
        e
    }
}

/// Metrics of the pose channels (p, Φ, q) with the window starting at `from_time`.
pub fn run_metrics(
    layout: &StateLayout,
    trace: &LoopTrace,
    from_time: f64,
    control_dt: f64,
) -> RunMetrics {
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
    let thrusts = trace.inputs.iter().flat_map(|u| u[..4].iter().copied());
    let (min_t, max_t) = thrusts.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let saturation_time = trace.saturated.iter().filter(|s| **s).count() as f64 * control_dt;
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
    let joints: Vec<usize> = layout.joints().collect();
    RunMetrics {
        channels,
        peak_rotor_thrust: max_t,
        min_rotor_thrust: min_t,
        saturation_time,
        max_position_error_in_window: max_over(&[0, 1, 2], true),
        max_attitude_error_in_window: max_over(&[3, 4, 5], false),
        max_joint_error_in_window: max_over(&joints, false),
    }
}

/// max_t |x_a − x_b| per state channel over the common length of two runs.
pub fn max_difference(layout: &StateLayout, a: &LoopTrace, b: &LoopTrace) -> Vec<(String, f64)> {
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
