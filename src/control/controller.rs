//! The sampled LQR / LQR-I controller flying a reference schedule:
//! u = sat(F*(t) − K [x − x*(t); z]),  z_{k+1} = z_k + dt (y_k − y*(t)) unless saturated,
//! with the yaw error wrapped to (−π, π].
//!
//! Saturation keeps what matters to stay airborne: when the commanded rotor thrusts leave
//! their limits, the body wrench they stand for, [T, τx, τy, τz] = M F_rotors (the rotor
//! mixer), is given up in order of importance: first the yaw moment is scaled down (yaw
//! authority is the rotors' weak drag torque), then roll and pitch, and only then are the
//! thrusts clipped. Clipping each rotor on its own would turn a large yaw demand into lost
//! roll control. Joint torques clip at ±effort. The integrator is frozen while any input is
//! limited (conditional integration anti-windup).

use crate::control::lqr::{
    design_lqr, ControllerKind, DesignDomain, DesignError, LqrDesign, LqrWeights,
};
use crate::control::trim::{static_trim, InputLimits, Trim, TrimError};
use crate::model::Model;
use std::f64::consts::PI;

/// A reference pose: position (m), yaw (rad), joint angles (rad); level attitude, at rest.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferencePose {
    pub position: [f64; 3],
    pub yaw: f64,
    pub joints: Vec<f64>,
}

/// A reference pose from time `time` (s) on.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    pub time: f64,
    pub pose: ReferencePose,
}

/// How the reference moves between waypoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Held until the next waypoint.
    Step,
    /// Linear in every coordinate between waypoints: re-trimmed at every control update, with
    /// the segment's rates as the setpoint velocities.
    Linear,
}

/// Waypoints sorted by time; the first at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSchedule {
    pub waypoints: Vec<Waypoint>,
    pub interpolation: Interpolation,
}

impl ReferenceSchedule {
    /// One fixed pose.
    pub fn constant(pose: ReferencePose) -> Self {
        Self {
            waypoints: vec![Waypoint { time: 0.0, pose }],
            interpolation: Interpolation::Step,
        }
    }

    /// Index of the waypoint in force at `t`.
    pub fn segment(&self, t: f64) -> usize {
        self.waypoints
            .iter()
            .rposition(|w| w.time <= t + 1e-12)
            .unwrap_or(0)
    }

    /// The pose at `t`.
    pub fn pose_at(&self, t: f64) -> ReferencePose {
        let k = self.segment(t);
        let a = &self.waypoints[k];
        match (self.interpolation, self.waypoints.get(k + 1)) {
            (Interpolation::Linear, Some(b)) => {
                let s = ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0);
                let lerp = |x: f64, y: f64| x + s * (y - x);
                ReferencePose {
                    position: std::array::from_fn(|i| lerp(a.pose.position[i], b.pose.position[i])),
                    yaw: lerp(a.pose.yaw, b.pose.yaw),
                    joints: a
                        .pose
                        .joints
                        .iter()
                        .zip(&b.pose.joints)
                        .map(|(x, y)| lerp(*x, *y))
                        .collect(),
                }
            }
            _ => a.pose.clone(),
        }
    }
}

/// Why a controller could not be built or updated.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error("reference at t = {time} s: {source}")]
    Trim { time: f64, source: TrimError },
    #[error("design at the reference of t = {time} s: {source}")]
    Design { time: f64, source: DesignError },
}

/// What the controller did at one update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlStatus {
    /// Some input was clipped to its limit.
    pub saturated: bool,
}

/// The sampled controller.
pub struct LqrController {
    model: Model,
    limits: InputLimits,
    schedule: ReferenceSchedule,
    kind: ControllerKind,
    /// One design per waypoint (gain scheduling at the waypoints).
    designs: Vec<LqrDesign>,
    trims: Vec<Trim>,
    dt: f64,
    integral: Vec<f64>,
    saturated: bool,
    /// Rotor mixer and its inverse (None when the rotor layout is singular: plain clipping).
    mixer: Option<(nalgebra::Matrix4<f64>, nalgebra::Matrix4<f64>)>,
    /// Current setpoint (x*, F*).
    x_star: Vec<f64>,
    f_star: Vec<f64>,
    error: Vec<f64>,
}

impl LqrController {
    /// Trims and designs at every waypoint.
    pub fn new(
        model: &Model,
        limits: InputLimits,
        schedule: ReferenceSchedule,
        weights: &LqrWeights,
        kind: ControllerKind,
        domain: DesignDomain,
        dt: f64,
    ) -> Result<Self, ControllerError> {
        let mut designs = Vec::new();
        let mut trims = Vec::new();
        for w in &schedule.waypoints {
            let trim = static_trim(model, &limits, w.pose.position, w.pose.yaw, &w.pose.joints)
                .map_err(|source| ControllerError::Trim {
                    time: w.time,
                    source,
                })?;
            let design = design_lqr(model, &trim, weights, kind, domain, dt).map_err(|source| {
                ControllerError::Design {
                    time: w.time,
                    source,
                }
            })?;
            designs.push(design);
            trims.push(trim);
        }
        let layout = model.layout();
        let ny = designs[0].measured.len();
        let na = if kind == ControllerKind::LqrI {
            layout.nx() + ny
        } else {
            layout.nx()
        };
        Ok(Self {
            model: model.clone(),
            limits,
            x_star: trims[0].state.clone(),
            f_star: trims[0].inputs.clone(),
            schedule,
            kind,
            designs,
            trims,
            dt,
            integral: vec![0.0; ny],
            saturated: false,
            mixer: {
                let m = model.rotor_mixer();
                m.try_inverse().map(|inv| (m, inv))
            },
            error: vec![0.0; na],
        })
    }

    pub fn designs(&self) -> &[LqrDesign] {
        &self.designs
    }

    pub fn trims(&self) -> &[Trim] {
        &self.trims
    }

    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// Control period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The setpoint (x*, F*) last used.
    pub fn setpoint(&self) -> (&[f64], &[f64]) {
        (&self.x_star, &self.f_star)
    }

    /// The integral state z.
    pub fn integral(&self) -> &[f64] {
        &self.integral
    }

    /// Computes the inputs for state `x` at time `t` into `out`, then advances the integrator.
    pub fn update(
        &mut self,
        t: f64,
        x: &[f64],
        out: &mut [f64],
    ) -> Result<ControlStatus, ControllerError> {
        let segment = self.schedule.segment(t);
        if self.schedule.interpolation == Interpolation::Linear
            && segment + 1 < self.schedule.waypoints.len()
        {
            let pose = self.schedule.pose_at(t);
            let trim = static_trim(
                &self.model,
                &self.limits,
                pose.position,
                pose.yaw,
                &pose.joints,
            )
            .map_err(|source| ControllerError::Trim { time: t, source })?;
            self.x_star.copy_from_slice(&trim.state);
            self.f_star.copy_from_slice(&trim.inputs);
            // The setpoint moves: its velocity is the segment's rate, so that the state
            // feedback does not brake the motion it is asked to follow.
            let (a, b) = (
                &self.schedule.waypoints[segment],
                &self.schedule.waypoints[segment + 1],
            );
            let span = b.time - a.time;
            let l = self.model.layout();
            let nq = l.nq();
            for i in 0..3 {
                self.x_star[nq + i] = (b.pose.position[i] - a.pose.position[i]) / span;
            }
            self.x_star[nq + l.yaw()] = (b.pose.yaw - a.pose.yaw) / span;
            for (j, (qa, qb)) in a.pose.joints.iter().zip(&b.pose.joints).enumerate() {
                self.x_star[nq + 6 + j] = (qb - qa) / span;
            }
        } else {
            self.x_star.copy_from_slice(&self.trims[segment].state);
            self.f_star.copy_from_slice(&self.trims[segment].inputs);
        }
        let k = &self.designs[segment].k;
        let nx = x.len();
        let yaw = self.model.layout().yaw();
        for (i, (e, (xi, si))) in self
            .error
            .iter_mut()
            .zip(x.iter().zip(&self.x_star))
            .enumerate()
        {
            *e = if i == yaw {
                wrap_angle(xi - si)
            } else {
                xi - si
            };
        }
        if self.kind == ControllerKind::LqrI {
            self.error[nx..].copy_from_slice(&self.integral);
        }
        for (r, o) in out.iter_mut().enumerate() {
            let mut v = self.f_star[r];
            for (c, e) in self.error.iter().enumerate() {
                v -= k[(r, c)] * e;
            }
            *o = v;
        }
        let mut saturated = self.limit_rotors(out);
        for (r, o) in out.iter_mut().enumerate().skip(4) {
            let clipped = o.clamp(self.limits.lower[r], self.limits.upper[r]);
            saturated |= clipped != *o;
            *o = clipped;
        }
        if self.kind == ControllerKind::LqrI && !saturated {
            let measured = &self.designs[segment].measured;
            for (z, &i) in self.integral.iter_mut().zip(measured) {
                *z += self.dt * self.error[i];
            }
        }
        self.saturated = saturated;
        Ok(ControlStatus { saturated })
    }
}

impl LqrController {
    /// Brings the rotor thrusts `out[0..4]` within their limits by giving up yaw, then roll
    /// and pitch, then clipping (module doc). Returns whether anything was limited.
    fn limit_rotors(&self, out: &mut [f64]) -> bool {
        let (lo, hi) = (&self.limits.lower[..4], &self.limits.upper[..4]);
        let within = |t: &nalgebra::Vector4<f64>| {
            (0..4).all(|i| t[i] >= lo[i] - 1e-12 && t[i] <= hi[i] + 1e-12)
        };
        let t = nalgebra::Vector4::new(out[0], out[1], out[2], out[3]);
        if within(&t) {
            return false;
        }
        if let Some((m, inv)) = &self.mixer {
            let w = m * t;
            // Largest s in [0, 1] with inv [w0, w1, w2, s w3] within limits, if any.
            let largest_scale =
                |base: nalgebra::Vector4<f64>, dir: nalgebra::Vector4<f64>| -> Option<f64> {
                    let a = inv * base;
                    let b = inv * dir;
                    let (mut s_lo, mut s_hi) = (0.0f64, 1.0f64);
                    for i in 0..4 {
                        if b[i].abs() < 1e-15 {
                            if a[i] < lo[i] - 1e-12 || a[i] > hi[i] + 1e-12 {
                                return None;
                            }
                            continue;
                        }
                        let (p, q) = ((lo[i] - a[i]) / b[i], (hi[i] - a[i]) / b[i]);
                        s_lo = s_lo.max(p.min(q));
                        s_hi = s_hi.min(p.max(q));
                    }
                    (s_lo <= s_hi).then_some(s_hi)
                };
            let yaw_free = nalgebra::Vector4::new(w[0], w[1], w[2], 0.0);
            let yaw = nalgebra::Vector4::new(0.0, 0.0, 0.0, w[3]);
            if let Some(s) = largest_scale(yaw_free, yaw) {
                let t = inv * (yaw_free + yaw * s);
                out[..4].copy_from_slice(t.as_slice());
                return true;
            }
            let thrust_only = nalgebra::Vector4::new(w[0], 0.0, 0.0, 0.0);
            let tilt = nalgebra::Vector4::new(0.0, w[1], w[2], 0.0);
            if let Some(s) = largest_scale(thrust_only, tilt) {
                let t = inv * (thrust_only + tilt * s);
                out[..4].copy_from_slice(t.as_slice());
                return true;
            }
        }
        for i in 0..4 {
            out[i] = out[i].clamp(lo[i], hi[i]);
        }
        true
    }
}

/// Wraps an angle difference to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}
