//! The sampled LQR / LQR-I controller flying a reference schedule:
//! u = sat(F*(t) − K [x − x*(t); z]),  z_{k+1} = z_k + dt (y_k − y*(t)) unless saturated,
//! with the yaw error wrapped to (−π, π].
//!
//! Saturation keeps what matters to stay airborne: when the commanded rotor thrusts leave
//! their limits, the body wrench they stand for, w = A F_rotors (the allocation matrix), is
//! given up in order of importance ([`crate::control::allocation`]): first the yaw moment is
//! scaled down (yaw authority is the rotors' weak drag torque), then roll and pitch (and a
//! fully actuated vehicle's lateral force), and only then are the thrusts clipped. Clipping
//! each rotor on its own would turn a large yaw demand into lost roll control. Joint torques
//! clip at ±effort. The integrator is frozen while any input is
//! limited (conditional integration anti-windup).
//!
//! Offset-free control ([`LqrController::with_disturbance_cancellation`]): when the estimator
//! estimates a disturbance d (component form, see [`Model::add_disturbance`]), the inputs
//! also cancel it through the input map at the reference: Δu = −G⁺ D d, the least-squares
//! solution of G Δu = −D d on the actuated directions. What the inputs cannot produce (for
//! a quadcopter a horizontal force: every thrust is along body Z) is left, and reported in
//! [`ControlStatus::uncancelled`]; LQR-I's integrators hold the position against it by
//! tilting.

use crate::control::allocation::PrioritisedAllocation;
use crate::control::feedforward::{TrajectoryTrim, DEFAULT_STEP};
use crate::control::lqr::{design_lqr, ControllerKind, DesignDomain, LqrDesign, LqrWeights};
use crate::control::reference::ReferenceSchedule;
use crate::control::trim::{static_trim, InputLimits, Trim};
use crate::control::{ControlInput, ControlStatus, Controller, ControllerError};
use crate::model::Model;
use std::f64::consts::PI;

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
    /// The rotors' prioritised allocation under their thrust limits.
    allocation: PrioritisedAllocation,
    /// Current setpoint (x*, F*).
    x_star: Vec<f64>,
    f_star: Vec<f64>,
    error: Vec<f64>,
    /// Offset-free control: per waypoint, −G⁺ D (nu × nq) and the residual map (I − G G⁺) D.
    cancellation: Option<Vec<(nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>)>>,
    /// Rotor failures the controller is told of, (time in s, rotor index), not yet applied.
    known_failures: Vec<(f64, usize)>,
    /// The trim along a smooth or parametric reference, and its sampled state.
    feedforward: Option<(TrajectoryTrim, Vec<f64>)>,
}

/// −G⁺ D and (I − G G⁺) D at the pose ξ: the input correction that cancels a disturbance
/// in component form by least squares, and what is left of it.
pub fn cancellation_maps(
    model: &Model,
    xi: &[f64],
) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
    let nq = model.layout().nq();
    let g = model.input_matrix(xi);
    let mut data = model.data::<f64>();
    let zeros = vec![0.0; nq];
    model.kinematics(xi, &zeros, &mut data);
    let mut d = nalgebra::DMatrix::zeros(nq, nq);
    let mut unit = vec![0.0; nq];
    let mut column = vec![0.0; nq];
    for c in 0..nq {
        unit.fill(0.0);
        unit[c] = 1.0;
        column.fill(0.0);
        model.add_disturbance(&data, &unit, &mut column);
        d.column_mut(c).copy_from_slice(&column);
    }
    let svd = g.clone().svd(true, true);
    let tol = 1e-12 * svd.singular_values.max().max(f64::MIN_POSITIVE);
    let pinv = svd
        .pseudo_inverse(tol)
        .unwrap_or_else(|_| nalgebra::DMatrix::zeros(g.ncols(), g.nrows()));
    let correction = -(&pinv * &d);
    let residual = &d + &g * &correction;
    (correction, residual)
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
        let rotors = layout.rotor_inputs();
        let allocation = PrioritisedAllocation::new(
            &model.allocation_matrix(),
            &limits.lower[rotors.clone()],
            &limits.upper[rotors],
        );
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
            allocation,
            error: vec![0.0; na],
            cancellation: None,
            known_failures: Vec::new(),
            feedforward: None,
        })
    }

    /// The same controller told of rotor failures, (time in s, rotor index) each: from a
    /// failure's time on it allocates the wrench its gain commands over the working rotors
    /// (the failed one held at zero thrust), giving up yaw first where they cannot make it.
    /// This is ideal fault detection and isolation: the failure is known the moment it
    /// happens. The gain and the trims stay those of the full vehicle.
    pub fn with_known_rotor_failures(mut self, failures: Vec<(f64, usize)>) -> Self {
        self.known_failures = failures;
        self
    }

    /// Along a smooth or parametric reference, regulate about the trim along it
    /// ([`TrajectoryTrim`], tabulated over [0, `horizon`] s): the attitude and inputs that
    /// realise the reference's accelerations, x_ff(t) and F_ff(t), so that
    /// u = F_ff − K [x − x_ff; z] with the waypoint's gain. Refused (an error naming the time
    /// and the input or the tilt) when that trim leaves the limits. Step and linear
    /// references are unchanged (their trims stay the waypoints' static ones).
    pub fn with_trajectory_feedforward(mut self, horizon: f64) -> Result<Self, ControllerError> {
        let s = &self.schedule;
        if s.path.is_some() || s.interpolation.spline_order().is_some() {
            let trim = TrajectoryTrim::new(&self.model, &self.limits, s, horizon, DEFAULT_STEP)?;
            self.feedforward = Some((trim, vec![0.0; self.model.layout().nx()]));
        }
        Ok(self)
    }

    /// The trim along the reference, when the controller regulates about one.
    pub fn trajectory_trim(&self) -> Option<&TrajectoryTrim> {
        self.feedforward.as_ref().map(|(t, _)| t)
    }

    /// Offset-free control: also cancel the estimated disturbance through the input map (see
    /// the module documentation).
    pub fn with_disturbance_cancellation(mut self) -> Self {
        let coordinates = self.model.layout().coordinates();
        self.cancellation = Some(
            self.trims
                .iter()
                .map(|t| cancellation_maps(&self.model, &t.state[coordinates.clone()]))
                .collect(),
        );
        self
    }

    /// The LQR design at each waypoint, in schedule order.
    pub fn designs(&self) -> &[LqrDesign] {
        &self.designs
    }

    /// The trim at each waypoint, in schedule order.
    pub fn trims(&self) -> &[Trim] {
        &self.trims
    }

    /// LQR or LQR-I.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// Control period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The integral state z.
    pub fn integral(&self) -> &[f64] {
        &self.integral
    }
}

impl Controller for LqrController {
    fn name(&self) -> &str {
        match self.kind {
            ControllerKind::Lqr => "lqr",
            ControllerKind::LqrI => "lqr-i",
        }
    }

    fn period(&self) -> f64 {
        self.dt
    }

    /// u = sat(F* − K [x − x*; z]) for the fed state, then the integrator advances. The
    /// setpoint x* is the loop's reference; the gain is the design of the waypoint in force
    /// and F* the trim at the reference pose (re-trimmed while a linear segment moves).
    fn update(
        &mut self,
        input: &ControlInput,
        out: &mut [f64],
    ) -> Result<ControlStatus, ControllerError> {
        let t = input.time;
        let x = input.state;
        if self.known_failures.iter().any(|(time, _)| t >= *time) {
            // Once per failure: the allocation loses the rotor.
            let (now, later): (Vec<_>, Vec<_>) =
                self.known_failures.iter().partition(|(time, _)| t >= *time);
            for (_, rotor) in now {
                self.allocation = self.allocation.with_rotor_stopped(rotor);
            }
            self.known_failures = later;
        }
        let segment = self.schedule.segment(t);
        self.x_star.copy_from_slice(input.reference);
        // The trim's state at t; its inputs at the middle of the hold that starts now (held
        // for dt, the inputs act on average at t + dt/2: sampled at t they lag the trim by
        // half a period, 1.3e-4 rad of the tilt on the 10 s circle, 1.2 mm of position).
        let along = match &mut self.feedforward {
            Some((trim, state)) => {
                trim.sample_into(t, state, &mut self.f_star)
                    && trim.inputs_into((t + 0.5 * self.dt).min(trim.horizon()), &mut self.f_star)
            }
            None => false,
        };
        if along {
            // The reference's pose and rates stay; the attitude is the trim's.
            let (_, state) = self.feedforward.as_ref().expect("sampled above");
            let l = self.model.layout();
            for i in l.tilt() {
                self.x_star[i] = state[i];
                self.x_star[l.rate_of(i)] = state[l.rate_of(i)];
            }
        } else if self.schedule.is_moving(t) {
            let l = self.model.layout();
            let r = input.reference;
            let position = r[l.position()]
                .try_into()
                .expect("three position coordinates");
            let joints: Vec<f64> = l.joints().map(|i| r[i]).collect();
            let trim = static_trim(&self.model, &self.limits, position, r[l.yaw()], &joints)
                .map_err(|source| ControllerError::Trim { time: t, source })?;
            self.f_star.copy_from_slice(&trim.inputs);
        } else {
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
        let mut uncancelled = 0.0f64;
        if let (Some(maps), Some(d)) = (&self.cancellation, input.disturbance) {
            let (correction, residual) = &maps[segment];
            for (r, o) in out.iter_mut().enumerate() {
                *o += (0..d.len()).map(|c| correction[(r, c)] * d[c]).sum::<f64>();
            }
            for row in 0..residual.nrows() {
                let left: f64 = (0..d.len()).map(|c| residual[(row, c)] * d[c]).sum();
                uncancelled = uncancelled.max(left.abs());
            }
        }
        let mut saturated = self
            .allocation
            .limit(&mut out[self.model.layout().rotor_inputs()]);
        // The joint torques (the rotor thrusts are limited above).
        for (r, o) in out
            .iter_mut()
            .enumerate()
            .skip(self.model.layout().joint_input(0))
        {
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
        Ok(ControlStatus {
            saturated,
            uncancelled,
        })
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
