//! The trim along a moving reference: the state x_ff(t) and inputs F_ff(t) under which the
//! model flies the reference exactly, for the controller to regulate about.
//!
//! **The output tracked.** The reference gives the base origin's position p(t), the yaw ψ(t)
//! and the joint angles q(t) with their analytic derivatives
//! ([`crate::control::reference::ReferenceJets`]). The trim keeps those (to second order in
//! the arm's offset, below); what is left to choose is the roll and pitch (φ, θ) and the
//! inputs F.
//!
//! **The attitude.** Where the rotors' forces span three directions (a fully actuated
//! vehicle) any attitude can be held: the trim stays level, as the waypoint trims are. Where
//! every thrust is along body Z, the attitude follows from the acceleration by differential
//! flatness, and for a multirotor with an arm the flat output is the composite centre of
//! mass c, not the base origin: the external forces are the thrust and gravity, so
//! M c̈ = T R e₃ − M g e₃, and R e₃ (with the yaw, roll and pitch) is fixed by c̈ alone. In the
//! base origin's coordinates the same equations hold roll and pitch through their second
//! derivatives (c = p + R r(q), r the centre of mass's offset in the base frame): tracking
//! the base origin exactly is an internal second-order dynamics, not an algebraic map, and
//! solving it pointwise on a grid diverges (the first attempt at this module did). So the
//! flat output used is c, placed where the base origin follows the reference:
//! c(t) = p*(t) + R₀(t) r(q*(t)) with R₀ the attitude the base's own acceleration gives; the
//! base origin then misses the reference by (R₀ − R) r, second order in the arm's offset
//! (on the 1 m, 10 s circle's lap with the paper's arm, 9e-7 N left unrealised, and the trim
//! flown open loop on the model stays within 1e-7 m of the reference for 1 s). The attitude's rates and
//! accelerations are fourth-order differences of the attitude on the grid.
//!
//! **The inputs.** F = G⁺ (B ξ̈ + C ξ̇ + g), the least-norm inputs that realise the motion;
//! where those leave a limit and the inputs have a null space, the least-thrust ones
//! within the limits (as [`crate::control::trim::static_trim`] does at rest).
//!
//! **Feasibility.** Built before flight: a reference whose trim leaves an input's limits or
//! tilts beyond [`MAX_TRIM_TILT`] is refused with the time, the input and the excess.
//!
//! The trim is tabulated on a grid (5 ms by default) over the flight and interpolated
//! linearly; between grid points the error is h²/8 times the second derivative (for the
//! 1 m, 10 s circle about 1e-8 rad and 1e-7 N).

use crate::control::reference::{ReferenceJets, ReferenceSchedule};
use crate::control::trim::InputLimits;
use crate::model::{Model, ModelData, ModelError};
use crate::vehicle::state::StateLayout;
use nalgebra::{DMatrix, DVector};

/// rad: the largest tilt a trajectory's trim may need (30°). Beyond it the hover design's
/// linearization (the gain is designed level) is far from the motion it regulates.
pub const MAX_TRIM_TILT: f64 = 30.0 * std::f64::consts::PI / 180.0;

/// s: the default grid step of the tabulated trim.
pub const DEFAULT_STEP: f64 = 0.005;

/// Why no trim along the reference exists.
#[derive(Debug, thiserror::Error)]
pub enum FeedforwardError {
    /// An input leaves its limits.
    #[error(
        "the reference at t = {time:.3} s needs {input} = {value:.4}, {excess:.4} beyond its limits [{lower}, {upper}]"
    )]
    InputOutOfRange {
        /// s
        time: f64,
        /// The input's name.
        input: String,
        /// N or N·m: what the trim needs.
        value: f64,
        /// N or N·m
        lower: f64,
        /// N or N·m
        upper: f64,
        /// N or N·m: by how much the limit is passed.
        excess: f64,
    },
    /// The attitude would tilt beyond [`MAX_TRIM_TILT`].
    #[error(
        "the reference at t = {time:.3} s needs a tilt of {tilt_deg:.2}°, {excess_deg:.2}° beyond the {bound_deg:.0}° bound"
    )]
    Tilt {
        /// s
        time: f64,
        /// degrees (a message field)
        tilt_deg: f64,
        /// degrees
        bound_deg: f64,
        /// degrees
        excess_deg: f64,
    },
    /// The input map at the reference is singular beyond use.
    #[error("no inputs realise the reference at t = {time:.3} s (singular input map)")]
    NoInputs {
        /// s
        time: f64,
    },
    /// The rotors' forces span neither one direction nor three.
    #[error(
        "the rotors' forces span {rank} directions: no trim along a trajectory (1 or 3 needed)"
    )]
    ForceRank {
        /// The rank of the allocation's force rows.
        rank: usize,
    },
    /// Every thrust is along one body axis, but not body Z.
    #[error(
        "every thrust is along the body axis {axis:?}, not body Z: no trim along a trajectory"
    )]
    ThrustAxis {
        /// The axis (base frame).
        axis: [f64; 3],
    },
    /// The horizon or step is not positive and finite.
    #[error("horizon {horizon} s and step {step} s must be positive and finite")]
    Grid {
        /// s
        horizon: f64,
        /// s
        step: f64,
    },
    /// The model could not be evaluated.
    #[error("model evaluation failed: {0}")]
    Model(#[from] ModelError),
}

/// The trim along a reference, tabulated over [0, horizon].
#[derive(Clone, Debug)]
pub struct TrajectoryTrim {
    step: f64,
    /// Grid points (the first at t = −PAD step: differences need neighbours).
    count: usize,
    nx: usize,
    nu: usize,
    states: Vec<f64>,
    inputs: Vec<f64>,
    /// N or N·m: |G F − (B ξ̈ + C ξ̇ + g)|∞ at each grid point.
    residuals: Vec<f64>,
}

/// Grid points before t = 0 and after the horizon: the attitude takes a second difference
/// and its rates another, each reaching two points either side.
const PAD: usize = 4;

impl TrajectoryTrim {
    /// The trim of `schedule` on `model` over [0, `horizon`] s at grid `step`, checked
    /// against `limits` and [`MAX_TRIM_TILT`].
    pub fn new(
        model: &Model,
        limits: &InputLimits,
        schedule: &ReferenceSchedule,
        horizon: f64,
        step: f64,
    ) -> Result<Self, FeedforwardError> {
        if !(horizon > 0.0 && horizon.is_finite() && step > 0.0 && step.is_finite()) {
            return Err(FeedforwardError::Grid { horizon, step });
        }
        let layout = model.layout();
        let under_actuated = under_actuated(model)?;
        let count = (horizon / step).ceil() as usize + 1 + 2 * PAD;
        let time = |k: usize| (k as f64 - PAD as f64) * step;
        let mut jets = ReferenceJets::zeros(layout.n_joints);
        let references: Vec<ReferenceJets> = (0..count)
            .map(|k| {
                schedule.jets_into(time(k), &mut jets);
                jets.clone()
            })
            .collect();
        let tilt: Vec<[f64; 2]> = if under_actuated {
            flat_attitude(model, &references, step)
        } else {
            // Fully actuated: level, as the waypoint trims are.
            vec![[0.0; 2]; count]
        };
        let rates = differences(&tilt, step);
        let mut solver = PoseSolver::new(model, limits);
        let (nx, nu) = (layout.nx(), layout.nu());
        let mut states = vec![0.0; count * nx];
        let mut inputs = vec![0.0; count * nu];
        let mut residuals = vec![0.0; count];
        for k in 0..count {
            let x = &mut states[k * nx..(k + 1) * nx];
            let f = &mut inputs[k * nu..(k + 1) * nu];
            residuals[k] = solver.trim_into(&references[k], tilt[k], rates[k], x, f, time(k))?;
        }
        Ok(Self {
            step,
            count,
            nx,
            nu,
            states,
            inputs,
            residuals,
        })
    }

    /// N or N·m: the largest generalized force the trim's inputs leave unrealised at the grid
    /// points in [from, to] s: what placing the flat output by the base's own attitude
    /// costs (zero for a fully actuated vehicle up to rounding). It is largest where the
    /// reference's fifth or sixth derivative jumps (the ends of a path's ramp, the knots of a
    /// minimum-jerk spline): the attitude that keeps the base origin on the reference then
    /// needs c⁽⁴⁾, hence p⁽⁶⁾, and the inputs jump there for a grid step (on the paper's
    /// vehicle at the 10 s circle's start, 0.08 N unrealised and 1.2 N of roll differential).
    pub fn residual_over(&self, from: f64, to: f64) -> f64 {
        (PAD..self.count - PAD)
            .filter(|&k| (from..=to).contains(&((k - PAD) as f64 * self.step)))
            .map(|k| self.residuals[k])
            .fold(0.0, f64::max)
    }

    /// s: the last time tabulated.
    pub fn horizon(&self) -> f64 {
        (self.count - 1 - PAD) as f64 * self.step
    }

    /// x_ff(t) and F_ff(t) into `state` (nx) and `inputs` (nu), interpolated linearly; false
    /// (and nothing written) outside [0, horizon].
    pub fn sample_into(&self, t: f64, state: &mut [f64], inputs: &mut [f64]) -> bool {
        let Some((k, w)) = self.bracket(t) else {
            return false;
        };
        lerp(&self.states, self.nx, k, w, state);
        lerp(&self.inputs, self.nu, k, w, inputs);
        true
    }

    /// F_ff(t) alone (see [`Self::sample_into`]).
    pub fn inputs_into(&self, t: f64, inputs: &mut [f64]) -> bool {
        let Some((k, w)) = self.bracket(t) else {
            return false;
        };
        lerp(&self.inputs, self.nu, k, w, inputs);
        true
    }

    /// The grid interval holding `t` and the weight of its right end.
    fn bracket(&self, t: f64) -> Option<(usize, f64)> {
        if !(0.0..=self.horizon()).contains(&t) {
            return None;
        }
        let s = t / self.step + PAD as f64;
        let k = (s.floor() as usize).min(self.count - 2);
        Some((k, s - k as f64))
    }
}

/// Row k of `table` (rows of n) moved toward row k + 1 by `w`, into `out`.
fn lerp(table: &[f64], n: usize, k: usize, w: f64, out: &mut [f64]) {
    let (a, b) = (&table[k * n..(k + 1) * n], &table[(k + 1) * n..(k + 2) * n]);
    for (o, (x, y)) in out.iter_mut().zip(a.iter().zip(b)) {
        *o = x + w * (y - x);
    }
}

/// Whether every thrust acts along one body axis (true: the attitude follows from the
/// acceleration) or the rotors' forces span three directions (false: fully actuated, the
/// attitude is free). The one axis must be body Z, the axis a level hover trims with; other
/// layouts are refused.
fn under_actuated(model: &Model) -> Result<bool, FeedforwardError> {
    let a = model.allocation_matrix();
    let force = a.rows(0, 3).into_owned();
    let svd = force.clone().svd(true, false);
    let tol = 1e-9 * svd.singular_values.max().max(f64::MIN_POSITIVE);
    match svd.rank(tol) {
        3 => Ok(false),
        1 => {
            let u = svd.u.as_ref().expect("U was asked for");
            let k = svd.singular_values.imax();
            let axis = u.column(k);
            if (axis[2].abs() - 1.0).abs() > 1e-9 {
                return Err(FeedforwardError::ThrustAxis {
                    axis: [axis[0], axis[1], axis[2]],
                });
            }
            Ok(true)
        }
        rank => Err(FeedforwardError::ForceRank { rank }),
    }
}

/// Roll and pitch at every grid point by the flatness of the composite centre of mass c:
/// M c̈ = T R e₃ − M g e₃ gives R e₃ = (c̈ + g e₃) / |c̈ + g e₃|, and with the yaw, φ and θ.
/// c = p + R r(q), r the centre of mass's offset in the base frame at the joint angles; its
/// acceleration is taken with R from the base's own acceleration (R₀ e₃ ∥ p̈ + g e₃), by
/// five-point differences of the explicit R₀(t) r(q(t)). What that leaves out,
/// d²/dt² ((R − R₀) r), is second order in the arm's offset (see the module documentation
/// for its size).
fn flat_attitude(model: &Model, references: &[ReferenceJets], step: f64) -> Vec<[f64; 2]> {
    let layout = model.layout();
    let g = model.gravity();
    let mut data = model.data::<f64>();
    let mut xi = vec![0.0; layout.nq()];
    let zeros = vec![0.0; layout.nq()];
    let accel = |r: &ReferenceJets| {
        nalgebra::Vector3::from(std::array::from_fn::<f64, 3, _>(|i| r.position[i][2]))
    };
    let offsets: Vec<nalgebra::Vector3<f64>> = references
        .iter()
        .map(|r| {
            for (j, jet) in r.joints.iter().enumerate() {
                xi[layout.joint(j)] = jet[0];
            }
            model.kinematics(&xi, &zeros, &mut data);
            let offset = model.composite_com(&data);
            let [phi, theta] = tilt_along(&accel(r), r.yaw[0], g);
            crate::math::rotation::rotation_zyx(phi, theta, r.yaw[0]) * offset
        })
        .collect();
    let n = references.len();
    (0..n)
        .map(|k| {
            let second = if k >= 2 && k + 2 < n {
                (-offsets[k - 2] + offsets[k - 1] * 16.0 - offsets[k] * 30.0
                    + offsets[k + 1] * 16.0
                    - offsets[k + 2])
                    / (12.0 * step * step)
            } else {
                nalgebra::Vector3::zeros()
            };
            tilt_along(&(accel(&references[k]) + second), references[k].yaw[0], g)
        })
        .collect()
}

/// (φ, θ) of the ZYX attitude with yaw ψ whose body Z is along a + g e₃ (Z up).
fn tilt_along(a: &nalgebra::Vector3<f64>, psi: f64, g: f64) -> [f64; 2] {
    let b = (a + nalgebra::Vector3::z() * g).normalize();
    let (s, c) = psi.sin_cos();
    // R e₃ = Rz(ψ) (cos φ sin θ, −sin φ, cos φ cos θ).
    let (bx, by) = (c * b.x + s * b.y, -s * b.x + c * b.y);
    [(-by).clamp(-1.0, 1.0).asin(), bx.atan2(b.z)]
}

/// [φ̇, θ̇] and [φ̈, θ̈] at every grid point from the angles by five-point central
/// differences (error h⁴/30 f⁽⁵⁾ and h⁴/90 f⁽⁶⁾), three-point ones at the grid's two ends.
fn differences(tilt: &[[f64; 2]], h: f64) -> Vec<[[f64; 2]; 2]> {
    let n = tilt.len();
    (0..n)
        .map(|k| {
            let mut out = [[0.0; 2]; 2];
            for a in 0..2 {
                let f = |i: usize| tilt[i][a];
                if k >= 2 && k + 2 < n {
                    out[0][a] =
                        (f(k - 2) - 8.0 * f(k - 1) + 8.0 * f(k + 1) - f(k + 2)) / (12.0 * h);
                    out[1][a] = (-f(k - 2) + 16.0 * f(k - 1) - 30.0 * f(k) + 16.0 * f(k + 1)
                        - f(k + 2))
                        / (12.0 * h * h);
                } else if k >= 1 && k + 1 < n {
                    out[0][a] = (f(k + 1) - f(k - 1)) / (2.0 * h);
                    out[1][a] = (f(k + 1) - 2.0 * f(k) + f(k - 1)) / (h * h);
                }
            }
            out
        })
        .collect()
}

/// The per-time solve of the inputs, given the motion.
struct PoseSolver<'a> {
    model: &'a Model,
    limits: &'a InputLimits,
    layout: StateLayout,
    data: ModelData<f64>,
    xi: Vec<f64>,
    xi_dot: Vec<f64>,
    xi_ddot: Vec<f64>,
}

/// The generalized force the motion needs, w = B ξ̈ + C ξ̇ + g, and the input map G.
struct Demand {
    w: DVector<f64>,
    g: DMatrix<f64>,
}

impl<'a> PoseSolver<'a> {
    fn new(model: &'a Model, limits: &'a InputLimits) -> Self {
        let layout = model.layout();
        let nq = layout.nq();
        Self {
            model,
            limits,
            layout,
            data: model.data::<f64>(),
            xi: vec![0.0; nq],
            xi_dot: vec![0.0; nq],
            xi_ddot: vec![0.0; nq],
        }
    }

    /// Fills ξ, ξ̇, ξ̈ from the reference and the tilt (angles, [rates, accelerations]).
    fn set_motion(&mut self, r: &ReferenceJets, tilt: [f64; 2], rates: [[f64; 2]; 2]) {
        let l = self.layout;
        for (axis, jet) in r.position.iter().enumerate() {
            let i = l.position().start + axis;
            (self.xi[i], self.xi_dot[i], self.xi_ddot[i]) = (jet[0], jet[1], jet[2]);
        }
        for (a, i) in l.tilt().into_iter().enumerate() {
            (self.xi[i], self.xi_dot[i], self.xi_ddot[i]) = (tilt[a], rates[0][a], rates[1][a]);
        }
        let y = l.yaw();
        (self.xi[y], self.xi_dot[y], self.xi_ddot[y]) = (r.yaw[0], r.yaw[1], r.yaw[2]);
        for (j, jet) in r.joints.iter().enumerate() {
            let i = l.joint(j);
            (self.xi[i], self.xi_dot[i], self.xi_ddot[i]) = (jet[0], jet[1], jet[2]);
        }
    }

    fn demand(&mut self) -> Demand {
        let m = self.model;
        let b = m.mass_matrix(&self.xi, &mut self.data);
        let c = m.coriolis_vector(&self.xi, &self.xi_dot, &mut self.data);
        let g = m.gravity_vector(&self.xi, &mut self.data);
        let mut w = &b * DVector::from_column_slice(&self.xi_ddot);
        for (wi, (ci, gi)) in w.iter_mut().zip(c.iter().zip(&g)) {
            *wi += ci + gi;
        }
        Demand {
            w,
            g: m.input_matrix(&self.xi),
        }
    }

    /// The trim state and inputs at one grid time, checked for feasibility; the largest
    /// component of the generalized force the inputs leave unrealised.
    fn trim_into(
        &mut self,
        r: &ReferenceJets,
        tilt: [f64; 2],
        rates: [[f64; 2]; 2],
        state: &mut [f64],
        inputs: &mut [f64],
        time: f64,
    ) -> Result<f64, FeedforwardError> {
        let l = self.layout;
        let tilt_angle = (tilt[0].cos() * tilt[1].cos()).clamp(-1.0, 1.0).acos();
        if tilt_angle > MAX_TRIM_TILT && time >= 0.0 {
            let deg = 180.0 / std::f64::consts::PI;
            return Err(FeedforwardError::Tilt {
                time,
                tilt_deg: tilt_angle * deg,
                bound_deg: MAX_TRIM_TILT * deg,
                excess_deg: (tilt_angle - MAX_TRIM_TILT) * deg,
            });
        }
        self.set_motion(r, tilt, rates);
        state[l.coordinates()].copy_from_slice(&self.xi);
        state[l.velocities()].copy_from_slice(&self.xi_dot);
        let d = self.demand();
        let svd = d.g.clone().svd(true, true);
        let tol = 1e-12 * svd.singular_values.max().max(f64::MIN_POSITIVE);
        let rank = svd.rank(tol);
        let f = svd
            .solve(&d.w, tol)
            .map_err(|_| FeedforwardError::NoInputs { time })?;
        inputs.copy_from_slice(f.as_slice());
        if let Some(err) = crate::control::trim::out_of_range(inputs, self.limits) {
            let within = (rank < l.nu())
                .then(|| {
                    crate::control::trim::least_thrust_within_limits(
                        &d.g,
                        &d.w,
                        self.limits,
                        &svd,
                        tol,
                    )
                })
                .flatten();
            match within {
                Some(f) => inputs.copy_from_slice(&f),
                None if time < 0.0 => {}
                None => {
                    let crate::control::trim::TrimError::InputOutOfRange {
                        input,
                        value,
                        lower,
                        upper,
                        excess,
                    } = err
                    else {
                        unreachable!("out_of_range gives InputOutOfRange")
                    };
                    return Err(FeedforwardError::InputOutOfRange {
                        time,
                        input,
                        value,
                        lower,
                        upper,
                        excess,
                    });
                }
            }
        }
        let realised = &d.g * DVector::from_column_slice(inputs);
        Ok((realised - &d.w).amax())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::{Interpolation, ReferencePose, Waypoint};
    use crate::control::trajectory::{Curve, ParametricPath};
    use crate::model::integrate::Rk4;

    fn paper_model() -> Model {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let v = crate::vehicle::load_urdf(&root.join("urdf/muav.urdf")).unwrap();
        Model::new(&v, 9.81)
    }

    fn limits(model: &Model) -> InputLimits {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let v = crate::vehicle::load_urdf(&root.join("urdf/muav.urdf")).unwrap();
        assert_eq!(v.rotors.len(), model.layout().n_rotors);
        InputLimits::from_vehicle(&v)
    }

    /// The 1 m circle at 2 m with the arm at (0°, 90°), `period` s per lap, a 2 s ramp.
    fn circle(period: f64) -> ReferenceSchedule {
        circle_ramped(period, 2.0)
    }

    fn circle_ramped(period: f64, ramp: f64) -> ReferenceSchedule {
        let pose = ReferencePose {
            position: [0.0, 0.0, 2.0],
            yaw: 0.0,
            joints: vec![0.0, std::f64::consts::FRAC_PI_2],
        };
        let mut s = ReferenceSchedule::new(vec![Waypoint { time: 0.0, pose }], Interpolation::Step)
            .unwrap();
        s.path = Some(ParametricPath {
            curve: Curve::Circle,
            center: [0.0, 0.0, 2.0],
            radius: 1.0,
            period,
            phase: 0.0,
            ramp,
        });
        s
    }

    /// Largest base-position distance from the reference over 1 s of open-loop flight on the
    /// model from the trim at `t0`, with the inputs `inputs(t)`.
    fn open_loop_error(
        model: &Model,
        trim: &TrajectoryTrim,
        schedule: &ReferenceSchedule,
        t0: f64,
        inputs: impl Fn(f64) -> Vec<f64>,
    ) -> f64 {
        let l = model.layout();
        let mut x = vec![0.0; l.nx()];
        let mut f = vec![0.0; l.nu()];
        assert!(trim.sample_into(t0, &mut x, &mut f));
        let mut rk4 = Rk4::new(l.nx());
        let mut data = model.data::<f64>();
        let dt = 1e-3;
        let mut worst = 0.0f64;
        for k in 0..1000 {
            let t = t0 + k as f64 * dt;
            let stages = [inputs(t), inputs(t + 0.5 * dt), inputs(t + dt)];
            rk4.step_varying(
                model,
                &mut data,
                &mut x,
                [&stages[0], &stages[1], &stages[2]],
                dt,
            )
            .unwrap();
            let r = schedule.jets(t + dt);
            for axis in 0..3 {
                worst = worst.max((x[l.position().start + axis] - r.position[axis][0]).abs());
            }
        }
        worst
    }

    #[test]
    fn the_trim_flown_open_loop_on_the_model_follows_the_circle() {
        let model = paper_model();
        let limits = limits(&model);
        let schedule = circle(10.0);
        let trim = TrajectoryTrim::new(&model, &limits, &schedule, 8.0, DEFAULT_STEP).unwrap();
        let nu = model.layout().nu();
        let feedforward = |t: f64| {
            let mut x = vec![0.0; model.layout().nx()];
            let mut f = vec![0.0; nu];
            assert!(trim.sample_into(t, &mut x, &mut f));
            f
        };
        // In the ramp (accelerating along the path) and on the lap at full speed. 1 mm over
        // 1 s is an acceleration error below 2 mm/s²: 0.2 mrad of tilt.
        for t0 in [1.0, 5.0] {
            let error = open_loop_error(&model, &trim, &schedule, t0, feedforward);
            assert!(error < 1e-3, "open-loop error {error} m from t = {t0} s");
        }
        // The planted defect: the same start with the inputs of the level hover at that
        // point (what the waypoint trims give) leaves the circle by millimetres.
        let hover = |t: f64| {
            let p = schedule.jets(t).position.map(|j| j[0]);
            crate::control::trim::static_trim(
                &model,
                &limits,
                p,
                0.0,
                &[0.0, std::f64::consts::FRAC_PI_2],
            )
            .unwrap()
            .inputs
        };
        let error = open_loop_error(&model, &trim, &schedule, 5.0, hover);
        assert!(error > 3e-3, "hover inputs stay within {error} m");
        // What the flat output's placement leaves unrealised: on the lap the second-order
        // term, about 1e-6 N; where the path's fifth derivative jumps (the ramp's two ends)
        // centinewtons, for a few grid points.
        let lap = trim.residual_over(3.0, 8.0);
        assert!(lap < 1e-5, "unrealised on the lap: {lap} N");
        assert!(trim.residual_over(0.0, 8.0) < 0.2);
    }

    #[test]
    fn the_trim_tilts_toward_the_centre_by_the_centripetal_acceleration() {
        let model = paper_model();
        let limits = limits(&model);
        let trim = TrajectoryTrim::new(&model, &limits, &circle(10.0), 8.0, DEFAULT_STEP).unwrap();
        let l = model.layout();
        let (mut x, mut f) = (vec![0.0; l.nx()], vec![0.0; l.nu()]);
        let mut hover = x.clone();
        let mut hover_f = f.clone();
        assert!(trim.sample_into(0.0, &mut hover, &mut hover_f));
        // At t = 5 s the ramp is over: 1 m at 2π/10 rad/s, a = 0.395 m/s² toward the centre.
        assert!(trim.sample_into(5.0, &mut x, &mut f));
        let [roll, pitch] = l.tilt().map(|i| x[i] - hover[i]);
        let tilt = (roll * roll + pitch * pitch).sqrt();
        let expected = (4.0 * std::f64::consts::PI.powi(2) / 100.0 / 9.81).atan();
        // The arm's share of the attitude changes the tilt by well under a percent.
        assert!(
            (tilt - expected).abs() < 0.02 * expected,
            "tilt {tilt} vs {expected}"
        );
        assert!(!trim.sample_into(8.1, &mut x, &mut f));
    }

    #[test]
    fn an_infeasible_reference_is_refused_with_its_time_and_input() {
        let model = paper_model();
        let mut limits = limits(&model);
        // 2.5 s per lap, reached over 8 s: 6.3 m/s² toward the centre, a 33° tilt (the rotor
        // limits widened, so that the tilt, not a thrust, is what is refused).
        let fast = circle_ramped(2.5, 8.0);
        let mut wide = limits.clone();
        for r in model.layout().rotor_inputs() {
            (wide.lower[r], wide.upper[r]) = (-1e3, 1e3);
        }
        let err = TrajectoryTrim::new(&model, &wide, &fast, 12.0, DEFAULT_STEP).unwrap_err();
        let FeedforwardError::Tilt { time, tilt_deg, .. } = err else {
            panic!("{err}")
        };
        assert!(time > 0.0 && tilt_deg > 30.0, "{time} {tilt_deg}");
        assert!(err.to_string().contains("beyond the 30° bound"), "{err}");
        // Thrust limits just above the hover: the circle leaves them (at t = 0 already: where
        // the path's fifth derivative jumps, the base-origin output makes the roll
        // acceleration, and the thrusts, jump; see `residual_over`).
        let hover = crate::control::trim::static_trim(
            &model,
            &limits,
            [0.0, 0.0, 2.0],
            0.0,
            &[0.0, std::f64::consts::FRAC_PI_2],
        )
        .unwrap();
        for r in model.layout().rotor_inputs() {
            limits.upper[r] = hover.inputs[r] * 1.0002;
        }
        let err =
            TrajectoryTrim::new(&model, &limits, &circle(10.0), 6.0, DEFAULT_STEP).unwrap_err();
        let FeedforwardError::InputOutOfRange {
            time,
            input,
            excess,
            ..
        } = &err
        else {
            panic!("{err}")
        };
        assert!(*time >= 0.0 && *excess > 0.0, "{err}");
        assert!(err.to_string().contains(input.as_str()), "{err}");
    }
}
