//! Whether a gain schedule holds along its motion: the frozen-pose check of a scheduled LQR.
//!
//! [`LqrController`](super::controller::LqrController) designs one gain per waypoint and
//! flies each segment with the gain of the waypoint it starts from. Along a moving segment
//! the vehicle is at poses no design saw. At each pose checked ([`SAMPLES_PER_SEGMENT`] per
//! moving segment, and every waypoint) the model is trimmed and linearized there, sampled at
//! the control rate, and closed with the gain in force at that time: the loop holds the
//! motion only if each of these frozen-pose loops is stable. The check is necessary, not
//! sufficient (a slow enough motion through stable frozen loops is stable; a fast one need not
//! be), which is why the flight is still judged on the engine.

use super::linearize::{discretize, linearize, LinearizeError};
use super::lqr::{integrated_outputs, AugmentedSystems, ControllerKind, LqrDesign};
use super::riccati::spectral_radius;
use super::trim::{static_trim, InputLimits};
use super::ControllerError;
use crate::control::reference::ReferenceSchedule;
use crate::model::Model;

/// Poses checked inside each moving segment (besides its ends).
pub const SAMPLES_PER_SEGMENT: usize = 8;

/// The check's outcome: the worst frozen-pose loop.
#[derive(Clone, Debug, PartialEq)]
pub struct ScheduleCheck {
    /// The largest spectral radius of a frozen-pose closed loop (one control period).
    pub worst_radius: f64,
    /// s: the reference time of that pose.
    pub worst_time: f64,
    /// Poses checked.
    pub poses: usize,
}

impl ScheduleCheck {
    /// Every frozen-pose loop stable.
    pub fn holds(&self) -> bool {
        self.worst_radius < 1.0
    }
}

/// The frozen-pose check of a controller flying `reference` on `model` with `designs` (one
/// per waypoint, [`LqrController::designs`](super::controller::LqrController::designs)) of
/// `kind` at `control_dt` (module documentation).
pub fn check_schedule(
    model: &Model,
    limits: &InputLimits,
    reference: &ReferenceSchedule,
    designs: &[LqrDesign],
    kind: ControllerKind,
    control_dt: f64,
) -> Result<ScheduleCheck, ControllerError> {
    let trim_at = |time: f64| {
        let pose = reference.pose_at(time);
        static_trim(model, limits, pose.position, pose.yaw, &pose.joints)
            .map_err(|source| ControllerError::Trim { time, source })
    };
    let measured = integrated_outputs(&model.layout());
    let mut check = ScheduleCheck {
        worst_radius: 0.0,
        worst_time: 0.0,
        poses: 0,
    };
    for (k, _, time) in reference.checkpoints(SAMPLES_PER_SEGMENT) {
        let design_error = |source| ControllerError::Design { time, source };
        let trim = trim_at(time)?;
        let lin =
            linearize(model, &trim.state, &trim.inputs).map_err(|e| design_error(e.into()))?;
        let d = discretize(&lin.a, &lin.b, control_dt).map_err(|e| design_error(e.into()))?;
        let aug = AugmentedSystems::new(&lin, &d, &measured, kind);
        let closed = &aug.a_d - &aug.b_d * &designs[k].k;
        let radius = spectral_radius(&closed).unwrap_or(f64::INFINITY);
        check.poses += 1;
        if radius > check.worst_radius || !radius.is_finite() {
            check.worst_radius = radius;
            check.worst_time = time;
        }
    }
    Ok(check)
}

/// The linear prediction of a scheduled loop's tracking error: the sampled loop linearized
/// about the moving reference, flown from an initial error (see [`linear_response`]).
#[derive(Clone, Debug)]
pub struct LinearResponse {
    /// s: the control ticks.
    pub time: Vec<f64>,
    /// x − x*(t) at each tick (nx values, SI and radians).
    pub error: Vec<Vec<f64>>,
}

/// Worst figures of a [`LinearResponse`] over a window, as the criteria measure a flight
/// (position: the norm of the three errors; attitude and joints: the largest channel; RMS:
/// the worst channel's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResponseFigures {
    /// m: the largest position error norm.
    pub max_position: f64,
    /// rad: the largest attitude error of any channel.
    pub max_attitude: f64,
    /// rad: the largest joint error of any channel.
    pub max_joint: f64,
    /// m: the worst position channel's RMS error.
    pub rms_position: f64,
    /// rad: the worst attitude channel's RMS error.
    pub rms_attitude: f64,
    /// rad: the worst joint channel's RMS error.
    pub rms_joint: f64,
}

impl LinearResponse {
    /// The figures over t ≥ `from_time`.
    pub fn figures(
        &self,
        layout: &crate::vehicle::state::StateLayout,
        from_time: f64,
    ) -> ResponseFigures {
        use crate::vehicle::state::Group;
        let window: Vec<&Vec<f64>> = self
            .time
            .iter()
            .zip(&self.error)
            .filter(|(t, _)| **t >= from_time - 1e-12)
            .map(|(_, e)| e)
            .collect();
        let n = window.len().max(1) as f64;
        let largest = |g: Group| {
            window
                .iter()
                .flat_map(|e| layout.group(g).map(|i| e[i].abs()))
                .fold(0.0f64, f64::max)
        };
        let worst_rms = |g: Group| {
            layout
                .group(g)
                .map(|i| (window.iter().map(|e| e[i] * e[i]).sum::<f64>() / n).sqrt())
                .fold(0.0f64, f64::max)
        };
        let max_position = window
            .iter()
            .map(|e| layout.position().map(|i| e[i] * e[i]).sum::<f64>().sqrt())
            .fold(0.0f64, f64::max);
        ResponseFigures {
            max_position,
            max_attitude: largest(Group::Attitude),
            max_joint: largest(Group::Joints),
            rms_position: worst_rms(Group::Position),
            rms_attitude: worst_rms(Group::Attitude),
            rms_joint: worst_rms(Group::Joints),
        }
    }
}

/// The tracking error the linearized loop predicts for a controller flying `reference` on
/// `model` with `designs` (one per waypoint) from `initial` (a state) for `duration`.
///
/// At each control tick t_k the loop is linearized at the trim of the reference pose
/// (A_d, B_d sampled at `control_dt`, integrators appended as the design appends them), and
/// the error e = x − x*(t) advances as e⁺ = A_d e + B_d δu + w, δu = −K [e; z]: the gain
/// of the waypoint in force, as [`LqrController`](super::controller::LqrController) flies
/// it. The forcing w = Φ(x*(t_k), F*(t_k)) − x*(t_{k+1}) is one step of the nonlinear model
/// from the setpoint on its trim inputs, against the next setpoint: what the moving
/// reference asks that its static trim does not give (the rate steps at the waypoints, the
/// arm's reaction while it moves). Saturation is not modelled: the prediction is the
/// linear design's, the flight is judged against it.
#[allow(clippy::too_many_arguments)]
pub fn linear_response(
    model: &Model,
    limits: &InputLimits,
    reference: &ReferenceSchedule,
    designs: &[LqrDesign],
    kind: ControllerKind,
    control_dt: f64,
    initial: &[f64],
    duration: f64,
) -> Result<LinearResponse, ControllerError> {
    let layout = model.layout();
    let nx = layout.nx();
    let measured = integrated_outputs(&layout);
    let ticks = (duration / control_dt).round() as usize;
    let mut data = model.data::<f64>();
    let mut rk = crate::model::integrate::Rk4::new(nx);
    let mut setpoint = reference.setpoint(&layout, 0.0);
    let mut next = vec![0.0; nx];
    let mut flowed = vec![0.0; nx];
    let mut error: Vec<f64> = initial.iter().zip(&setpoint).map(|(x, s)| x - s).collect();
    error[layout.yaw()] = super::controller::wrap_angle(error[layout.yaw()]);
    let na = if kind == ControllerKind::LqrI {
        nx + measured.len()
    } else {
        nx
    };
    let mut augmented = nalgebra::DVector::zeros(na);
    augmented.rows_mut(0, nx).copy_from_slice(&error);
    let mut out = LinearResponse {
        time: Vec::with_capacity(ticks + 1),
        error: Vec::with_capacity(ticks + 1),
    };
    let mut loop_at: Option<(Vec<f64>, AugmentedSystems, Vec<f64>)> = None;
    for k in 0..=ticks {
        let time = k as f64 * control_dt;
        out.time.push(time);
        out.error
            .push(augmented.rows(0, nx).iter().copied().collect());
        if k == ticks {
            break;
        }
        let pose = reference.pose_at(time);
        let pose_key: Vec<f64> = pose
            .position
            .iter()
            .chain(std::iter::once(&pose.yaw))
            .chain(&pose.joints)
            .copied()
            .collect();
        if loop_at.as_ref().is_none_or(|(key, _, _)| *key != pose_key) {
            let design_error = |source| ControllerError::Design { time, source };
            let trim = static_trim(model, limits, pose.position, pose.yaw, &pose.joints)
                .map_err(|source| ControllerError::Trim { time, source })?;
            let lin =
                linearize(model, &trim.state, &trim.inputs).map_err(|e| design_error(e.into()))?;
            let d = discretize(&lin.a, &lin.b, control_dt).map_err(|e| design_error(e.into()))?;
            loop_at = Some((
                pose_key,
                AugmentedSystems::new(&lin, &d, &measured, kind),
                trim.inputs,
            ));
        }
        let (_, aug, inputs) = loop_at.as_ref().expect("set above");
        let gain = &designs[reference.segment(time)].k;
        let du = -(gain * &augmented);
        augmented = &aug.a_d * &augmented + &aug.b_d * du;
        reference.setpoint_into(&layout, time, &mut setpoint);
        flowed.copy_from_slice(&setpoint);
        rk.step(model, &mut data, &mut flowed, inputs, control_dt)
            .map_err(|e| ControllerError::Design {
                time,
                source: LinearizeError::from(e).into(),
            })?;
        reference.setpoint_into(&layout, time + control_dt, &mut next);
        for i in 0..nx {
            augmented[i] += flowed[i] - next[i];
        }
    }
    Ok(out)
}
