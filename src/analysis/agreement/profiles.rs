//! Open-loop input profiles that excite the model terms the agreement check must see: thrust
//! perturbations (translation, roll, pitch, yaw), arm torque chirps through large angles
//! (coupling, Coriolis, link inertia), and a yaw manoeuvre with the arm bent (yaw moment,
//! rotated link inertia). Each starts at rest at a static trim and lasts 5 s.
//!
//! The profiles are generated for the vehicle at hand, so that any arm is excited alike and
//! none tumbles: thrust amplitudes are fractions of the hover thrust per rotor; each joint's
//! chirp torque is its own inertia (the mass matrix's diagonal at the pose) times the angular
//! acceleration of a 0.2 rad swing at the middle of its band; the rotor patterns of pure
//! moments come from the vehicle's rotor mixer; poses keep a tenth of each joint's range from
//! its limits. An open-loop floating base drifts and, once an arm's reactions are large
//! enough, tumbles (a 3-joint arm with a roll joint does within 5 s), and a tumbling motion
//! cannot be compared. So every profile carries a weak stabilizing state feedback on the
//! rotors, the same law on both sides: an LQR on the base's tilt and position about the
//! initial trim, with yaw and the joints left nearly free so that the excitation is not
//! undone, and a damping torque on each joint (damping ratio 0.3 at the middle of its band,
//! so that a chirp passing a hanging link's pendulum frequency does not swing it over the
//! top). The engine applies it from its state at each of its steps (held over the step),
//! the model continuously (at every RK4 stage), so their trajectories still converge at the
//! engine's first order; a wrong model still flies a different closed loop.

use crate::control::linearize::{discretize, linearize, LinearizeError};
use crate::control::riccati::{solve_dare, RiccatiError};
use crate::control::trim::{static_trim, InputLimits, TrimError};
use crate::model::Model;
use crate::vehicle::Vehicle;
use nalgebra::Vector3;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::f64::consts::TAU;

/// What is added to the trim inputs over time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Excitation {
    /// δT_i = a sin(2π f_i t + i), f = 0.7, 1.1, 1.3, 1.7 Hz, a = 0.7 % of the hover thrust.
    ThrustPerturbation,
    /// δτ_j = a_j sin(chirp through joint j's band), with a rotor moment couple cancelling
    /// the first joint's reaction on the base.
    ArmChirp,
    /// A pure yaw couple of 26 % of the hover thrust at 0.3 Hz plus a 0.26 % roll couple at
    /// 0.9 Hz.
    YawManoeuvre,
    /// For identification (`analysis::diagnosis`): every rotor its own sum of three sines
    /// (no two rotors share a frequency, so that each rotor's thrust is told from the others'),
    /// roll and pitch couples of two sines each, a yaw couple of two sines, and on each joint a two-sine torque sized for a 0.5 rad swing
    /// (the arm through much of its range), the first joint's reaction cancelled as in
    /// [`Excitation::ArmChirp`].
    Identification,
}

/// Chirp bands (Hz) of the joints, in turn.
const BANDS: [(f64, f64); 4] = [(0.3, 1.5), (0.5, 2.0), (0.4, 1.7), (0.6, 2.2)];
/// rad: the swing each joint's chirp torque aims at, at the middle of its band.
const SWING: f64 = 0.2;

/// The swing a joint's excitation aims at, in the joint's unit: `angle` (rad) for a revolute
/// joint; for a slider, whose stroke may be a few centimetres, an eighth of its stroke (m)
/// times `angle / SWING`, so that it stays clear of its stops as a revolute joint's 0.2 rad
/// does of a range of radians.
fn swing(joint: &crate::vehicle::ArmJoint, angle: f64) -> f64 {
    match joint.kind {
        crate::vehicle::JointKind::Revolute => angle,
        crate::vehicle::JointKind::Prismatic => {
            0.125 * (joint.limits.upper - joint.limits.lower) * angle / SWING
        }
    }
}

/// s: the step the stabilizing feedback is designed at.
const FEEDBACK_STEP: f64 = 1e-3;

/// One open-loop experiment for the agreement check.
#[derive(Clone, Debug)]
pub struct InputProfile {
    /// Profile name: `thrust_perturbation`, `arm_chirp` or `yaw_manoeuvre`.
    pub name: String,
    /// What is added to the trim inputs over time.
    pub excitation: Excitation,
    /// Initial state (at rest, at the trim pose).
    pub initial_state: Vec<f64>,
    /// Trim inputs F* of the initial pose.
    pub trim_inputs: Vec<f64>,
    /// s
    pub duration: f64,
    /// The stabilizing feedback: δF = −K (x − x(0)) (nu × nx: the rotors' LQR rows, the
    /// joints' damping).
    pub feedback: DMatrix<f64>,
    /// N: amplitude of the thrust perturbation (per rotor) or of the yaw couple.
    pub thrust_amplitude: f64,
    /// N: amplitude of the second couple: the roll couple of the yaw manoeuvre, the yaw couple
    /// of the identification profile.
    pub roll_amplitude: f64,
    /// N·m, per joint: the chirp torques.
    pub joint_amplitudes: Vec<f64>,
    /// Rotor thrusts (N) of a unit moment couple (N·m) about the first joint's axis, yaw
    /// and roll, with no net thrust (zero where the mixer cannot make it).
    pub couple_first_joint: Vec<f64>,
    /// Rotor pattern of a yaw couple, scaled to a largest entry of one (N per N of amplitude).
    pub couple_yaw: Vec<f64>,
    /// Rotor pattern of a roll couple, scaled to a largest entry of one (N per N of amplitude).
    pub couple_roll: Vec<f64>,
    /// Rotor pattern of a pitch couple, scaled to a largest entry of one (N per N of amplitude).
    pub couple_pitch: Vec<f64>,
}

fn chirp(t: f64, f0: f64, f1: f64, duration: f64) -> f64 {
    (TAU * (f0 * t + (f1 - f0) * t * t / (2.0 * duration))).sin()
}

impl InputProfile {
    /// F(t, x) into `out`: the excitation plus the stabilizing feedback.
    pub fn inputs_at(&self, t: f64, x: &[f64], out: &mut [f64]) {
        self.excitation_at(t, out);
        for (r, o) in out.iter_mut().enumerate().take(self.feedback.nrows()) {
            let mut d = 0.0;
            for (c, (xi, x0)) in x.iter().zip(&self.initial_state).enumerate() {
                d += self.feedback[(r, c)] * (xi - x0);
            }
            *o -= d;
        }
    }

    /// The open-loop excitation: F* plus the profile's perturbation at `t`.
    pub fn excitation_at(&self, t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.trim_inputs);
        let rotors = self.couple_yaw.len();
        match self.excitation {
            Excitation::ThrustPerturbation => {
                for (i, f) in THRUST_FREQUENCIES.iter().cycle().take(rotors).enumerate() {
                    // Past eight rotors the frequencies repeat, a quarter-hertz apart.
                    let f = f + 0.25 * (i / THRUST_FREQUENCIES.len()) as f64;
                    out[i] += self.thrust_amplitude * (TAU * f * t + i as f64).sin();
                }
            }
            Excitation::ArmChirp => {
                for (j, a) in self.joint_amplitudes.iter().enumerate() {
                    let (f0, f1) = BANDS[j % BANDS.len()];
                    let tau = a * chirp(t, f0, f1, self.duration);
                    out[rotors + j] += tau;
                    if j == 0 {
                        // The first joint reacts on the base with −τ about its axis: the
                        // rotors add the opposite couple, so the base does not tumble.
                        for (o, c) in out.iter_mut().zip(&self.couple_first_joint) {
                            *o += tau * c;
                        }
                    }
                }
            }
            Excitation::YawManoeuvre => {
                let yaw = self.thrust_amplitude * (TAU * 0.3 * t).sin();
                let roll = self.roll_amplitude * (TAU * 0.9 * t).sin();
                for (o, (cy, cr)) in out[..rotors]
                    .iter_mut()
                    .zip(self.couple_yaw.iter().zip(&self.couple_roll))
                {
                    *o += yaw * cy + roll * cr;
                }
            }
            Excitation::Identification => self.identification_at(t, out),
        }
    }

    /// [`Excitation::Identification`]'s perturbation added into `out`.
    fn identification_at(&self, t: f64, out: &mut [f64]) {
        let rotors = self.couple_yaw.len();
        for (i, o) in out[..rotors].iter_mut().enumerate() {
            let spread = 1.0 + 0.13 * i as f64;
            *o += self.thrust_amplitude
                * IDENTIFICATION_FREQUENCIES
                    .iter()
                    .enumerate()
                    .map(|(k, f)| (TAU * f * spread * t + (i + 2 * k) as f64).sin())
                    .sum::<f64>()
                / IDENTIFICATION_FREQUENCIES.len() as f64;
        }
        let yaw = self.roll_amplitude
            * (0.6 * (TAU * 0.27 * t).sin() + 0.4 * (TAU * 0.71 * t + 1.0).sin());
        // Roll and pitch couples at frequencies high enough that the base barely tilts: each
        // pair of opposite rotors thrusts differentially, so that each rotor's coefficient is
        // told from its opposite's (their mean thrusts are alike). The roll couple is twice
        // the pitch couple: with both at the smaller amplitude, or both at the larger, the
        // coefficients of rotors 2 and 4 (on the Y axis) were not told apart under the pose
        // noise (tests/diagnosis.rs); with this pair they are.
        let roll =
            2.0 * self.thrust_amplitude * ((TAU * 1.53 * t).sin() + (TAU * 2.29 * t + 0.7).sin());
        let pitch =
            self.thrust_amplitude * ((TAU * 1.79 * t + 1.3).sin() + (TAU * 2.61 * t + 2.1).sin());
        for (o, (cy, (cr, cp))) in out[..rotors].iter_mut().zip(
            self.couple_yaw
                .iter()
                .zip(self.couple_roll.iter().zip(&self.couple_pitch)),
        ) {
            *o += yaw * cy + roll * cr + pitch * cp;
        }
        for (j, a) in self.joint_amplitudes.iter().enumerate() {
            let (f0, f1) = BANDS[j % BANDS.len()];
            let phase = j as f64;
            let tau = a * 0.5 * ((TAU * f0 * t + phase).sin() + (TAU * f1 * t + 2.0 * phase).sin());
            out[rotors + j] += tau;
            if j == 0 {
                for (o, c) in out.iter_mut().zip(&self.couple_first_joint) {
                    *o += tau * c;
                }
            }
        }
    }
}

/// Hz: the thrust perturbation's frequency for each rotor (no two rotors share one).
const THRUST_FREQUENCIES: [f64; 8] = [0.7, 1.1, 1.3, 1.7, 1.9, 2.3, 0.9, 1.5];

/// Hz: the identification profile's three rotor frequencies (each rotor's scaled by
/// 1 + 0.13 i, so that no two rotors share one).
const IDENTIFICATION_FREQUENCIES: [f64; 3] = [0.23, 0.61, 1.37];

/// rad: the swing the identification profile's joint torques aim at, at the low end of each
/// joint's band.
const IDENTIFICATION_SWING: f64 = 0.5;

/// Why the profiles could not be generated for a vehicle.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// The static trim of the initial pose could not be found.
    #[error(transparent)]
    Trim(#[from] TrimError),
    /// Linearizing the model for the stabilizing feedback failed.
    #[error("the profiles' stabilizing feedback: {0}")]
    Linearize(#[from] LinearizeError),
    /// The stabilizing feedback's Riccati equation could not be solved.
    #[error("the profiles' stabilizing feedback: {0}")]
    Riccati(#[from] RiccatiError),
}

/// How hard a profile drives the vehicle: level 0 is the standard profile; each level above
/// halves every excitation amplitude and quadruples the stabilizing feedback's state
/// weights (and doubles the joints' damping ratio, up to critical), so a vehicle whose
/// standard profile leaves the bounds or is not resolved by the ladder is flown smaller and
/// better stabilised ([`Conditioning`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ProfileLevel {
    /// The level: 0 is the standard profile.
    pub level: usize,
    /// × the standard amplitudes: 2^−level.
    pub amplitude_scale: f64,
    /// × the standard state weights: 4^level.
    pub feedback_scale: f64,
    /// The joints' damping ratio: 0.3 · 2^level, at most 1.
    pub damping_ratio: f64,
}

impl ProfileLevel {
    /// The scales of level `level` (the exponents capped at 30).
    pub fn new(level: usize) -> Self {
        let l = level.min(30) as i32;
        Self {
            level,
            amplitude_scale: 0.5f64.powi(l),
            feedback_scale: 4f64.powi(l),
            damping_ratio: (0.3 * 2f64.powi(l)).min(1.0),
        }
    }
}

/// The highest level tried before a profile is judged as it is.
pub const MAX_LEVEL: usize = 4;

/// How a profile was made to fit the vehicle: the level flown and why each lower one was
/// refused (it left a bound, or the ladder did not resolve it to the tolerance).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conditioning {
    /// The level flown.
    pub level: ProfileLevel,
    /// One reason per refused level, lowest first.
    pub refused: Vec<String>,
    /// Whether the level flown met every bound and the extrapolation-error bound (false only
    /// when even [`MAX_LEVEL`] did not).
    pub conditioned: bool,
}

/// State weights of the stabilizing feedback, per unit of the state (Bryson): the base's
/// tilt and position held, yaw and the joints nearly free.
fn feedback_weights(model: &Model) -> Vec<f64> {
    let layout = model.layout();
    (0..layout.nx())
        .map(|i| {
            if layout.joints().contains(&i) || layout.joint_rates().contains(&i) {
                1e-4
            } else if i == layout.yaw() || i == layout.yaw_rate() {
                1e-3
            } else if layout.attitude().contains(&i) {
                100.0
            } else {
                1.0
            }
        })
        .collect()
}

/// The stabilizing feedback of a profile starting at (x*, F*): a discrete LQR at
/// [`FEEDBACK_STEP`] with [`feedback_weights`] (scaled by the level) over every input, the
/// joint torques priced at a tenth of each joint's effort, plus damping on each joint.
///
/// With the joints' state weights this small, the joint rows do almost nothing to a stable
/// joint mode (an expensive-control LQR leaves stable poles where they are) but stabilize an
/// unstable one (it mirrors them): a link held up against gravity, or a wrist whose axis the
/// arm's pose has turned nearly vertical, which rotor feedback alone tumbles.
fn stabilizing_feedback(
    model: &Model,
    vehicle: &Vehicle,
    x_star: &[f64],
    f_star: &[f64],
    level: ProfileLevel,
) -> Result<DMatrix<f64>, ProfileError> {
    let layout = model.layout();
    let (nu, rotors) = (layout.nu(), layout.n_rotors);
    let lin = linearize(model, x_star, f_star)?;
    let d = discretize(&lin.a, &lin.b, FEEDBACK_STEP)?;
    let q = DMatrix::from_diagonal(&DVector::from_vec(
        feedback_weights(model)
            .into_iter()
            .map(|w| w * level.feedback_scale)
            .collect(),
    ));
    let effort: Vec<f64> = vehicle.joints.iter().map(|j| j.limits.effort).collect();
    let r = DMatrix::from_diagonal(&DVector::from_fn(nu, |i, _| {
        if i < rotors {
            1.0
        } else {
            (0.1 * effort[i - rotors]).powi(-2)
        }
    }));
    let mut feedback = solve_dare(&d.a, &d.b, &q, &r)?.k;
    let mut data = model.data::<f64>();
    let b = model.mass_matrix(&x_star[..layout.nq()], &mut data);
    for (j, (q, rate)) in layout.joints().zip(layout.joint_rates()).enumerate() {
        let (f0, f1) = BANDS[j % BANDS.len()];
        feedback[(rotors + j, rate)] +=
            2.0 * level.damping_ratio * b[(q, q)] * TAU * 0.5 * (f0 + f1);
    }
    Ok(feedback)
}

/// Rotor thrusts of the moment couple `moment` (base frame, N·m) with no net force: the
/// least-norm thrusts of that wrench through the allocation matrix; zero if no thrusts make it.
fn couple(model: &Model, moment: Vector3<f64>) -> Vec<f64> {
    let a = model.allocation_matrix();
    let wrench = [0.0, 0.0, 0.0, moment.x, moment.y, moment.z];
    crate::control::allocation::least_norm_thrusts(&a, &wrench)
        .unwrap_or_else(|| vec![0.0; a.ncols()])
}

/// The pattern of `c` scaled to a largest entry of one (N per N of amplitude).
fn unit_pattern(c: Vec<f64>) -> Vec<f64> {
    let m = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if m > 0.0 {
        c.into_iter().map(|v| v / m).collect()
    } else {
        c
    }
}

/// The three profiles' names, excitations, yaw and joint poses (before clamping).
const KINDS: [(&str, Excitation, f64, [f64; 2]); 3] = [
    (
        "thrust_perturbation",
        Excitation::ThrustPerturbation,
        0.3,
        [0.4, 0.6],
    ),
    ("arm_chirp", Excitation::ArmChirp, 0.0, [0.5, -0.5]),
    (
        "yaw_manoeuvre",
        Excitation::YawManoeuvre,
        -0.2,
        [0.3, std::f64::consts::FRAC_PI_2],
    ),
];

/// The number of standard profiles.
pub const PROFILE_COUNT: usize = KINDS.len();

/// Standard profile `which` (0 thrust, 1 arm chirp, 2 yaw) for `vehicle` at `level`.
pub fn profile(
    vehicle: &Vehicle,
    model: &Model,
    which: usize,
    level: ProfileLevel,
) -> Result<InputProfile, ProfileError> {
    let (name, excitation, psi, values) = KINDS[which % KINDS.len()];
    let limits = InputLimits::from_vehicle(vehicle);
    let hover = vehicle.hover_thrust_per_rotor(model.gravity());
    // Each joint's pose, kept a tenth of its range inside its limits.
    let q: Vec<f64> = vehicle
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            let margin = 0.1 * (hi - lo);
            values[j % values.len()].clamp(lo + margin, hi - margin)
        })
        .collect();
    let first_axis = vehicle
        .joints
        .first()
        .map(|j| j.origin.rotation * j.axis)
        .unwrap_or_else(Vector3::z);
    let trim = static_trim(model, &limits, [0.0, 0.0, 2.0], psi, &q)?;
    // Joint inertias at the pose (the mass matrix's joint diagonal).
    let layout = model.layout();
    let mut d = model.data::<f64>();
    let b = model.mass_matrix(&trim.state[..layout.nq()], &mut d);
    let scale = level.amplitude_scale;
    let joint_amplitudes = vehicle
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let (f0, f1) = BANDS[j % BANDS.len()];
            let w = TAU * 0.5 * (f0 + f1);
            let row = layout.joints().nth(j).unwrap_or(0);
            scale * (b[(row, row)] * swing(joint, SWING) * w * w).min(0.5 * joint.limits.effort)
        })
        .collect();
    let feedback = stabilizing_feedback(model, vehicle, &trim.state, &trim.inputs, level)?;
    Ok(InputProfile {
        name: name.into(),
        excitation,
        initial_state: trim.state,
        trim_inputs: trim.inputs,
        duration: 5.0,
        feedback,
        thrust_amplitude: scale
            * match excitation {
                Excitation::YawManoeuvre => 0.26 * hover,
                _ => 0.007 * hover,
            },
        roll_amplitude: scale * 0.0026 * hover,
        joint_amplitudes,
        couple_first_joint: couple(model, first_axis),
        couple_yaw: unit_pattern(couple(model, Vector3::z())),
        couple_roll: unit_pattern(couple(model, Vector3::x())),
        couple_pitch: unit_pattern(couple(model, Vector3::y())),
    })
}

/// The identification profile at pose `which` (the poses of the standard profiles: 0, 1, 2)
/// for `vehicle` at `level`: [`Excitation::Identification`], 6 s, rotor sines of 5 % of the
/// hover thrust, roll and pitch couples of up to 20 % and 10 % at 1.5–2.6 Hz, a yaw couple of 15 %, joint torques sized for a 0.5 rad swing at the low end
/// of each joint's band (at most half its effort), with the standard profiles' stabilizing
/// feedback.
pub fn identification_profile(
    vehicle: &Vehicle,
    model: &Model,
    which: usize,
    level: ProfileLevel,
) -> Result<InputProfile, ProfileError> {
    let mut p = profile(vehicle, model, which, level)?;
    let hover = vehicle.hover_thrust_per_rotor(model.gravity());
    let layout = model.layout();
    let mut d = model.data::<f64>();
    let b = model.mass_matrix(&p.initial_state[..layout.nq()], &mut d);
    p.joint_amplitudes = vehicle
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let w = TAU * BANDS[j % BANDS.len()].0;
            let row = layout.joint(j);
            level.amplitude_scale
                * (b[(row, row)] * swing(joint, IDENTIFICATION_SWING) * w * w)
                    .min(0.5 * joint.limits.effort)
        })
        .collect();
    p.name = format!("identification_{which}");
    p.excitation = Excitation::Identification;
    p.duration = 6.0;
    p.thrust_amplitude = level.amplitude_scale * 0.05 * hover;
    p.roll_amplitude = level.amplitude_scale * 0.15 * hover;
    Ok(p)
}

/// The three standard profiles (level 0), generated for `vehicle` on its reference `model`
/// (see the module documentation).
pub fn standard_profiles(
    vehicle: &Vehicle,
    model: &Model,
) -> Result<Vec<InputProfile>, ProfileError> {
    (0..KINDS.len())
        .map(|k| profile(vehicle, model, k, ProfileLevel::new(0)))
        .collect()
}

/// Bounds a profile's engine motion must stay within to be compared: far enough from the
/// trim that every term of the model is exercised, near enough that the motion stays the
/// gentle manoeuvre the profile is meant to be (a tumbling or spinning vehicle is not
/// resolved by any step the ladder can afford).
pub mod bounds {
    /// m from the start.
    pub const POSITION: f64 = 0.5;
    /// rad of roll or pitch.
    pub const TILT: f64 = 0.35;
    /// rad of yaw from the start. Nothing in the dynamics depends on the yaw itself
    /// (gravity is along Z), so a slow yaw drift (the arm's reactions on a base whose yaw
    /// the feedback leaves nearly free) is harmless; a quarter turn bounds the manoeuvre.
    pub const YAW: f64 = std::f64::consts::FRAC_PI_2;
    /// rad/s of any Euler-angle rate.
    pub const ATTITUDE_RATE: f64 = 3.0;
    /// The joints stay this fraction of their range inside their limits (the engine stops a
    /// joint at its limit; the model knows no limits).
    pub const JOINT_MARGIN: f64 = 0.01;
    /// The extrapolation's own error on every channel stays below this fraction of the
    /// channel's tolerance, so that a correct model is called agreeing with room, and a
    /// defect's discrepancy is judged against little more than the tolerance.
    pub const ERROR_FRACTION: f64 = 0.1;
}

/// The first bound `trajectory` (the engine's flight of `p` at one step) leaves, if any.
pub fn leaves_bounds(
    vehicle: &Vehicle,
    layout: &crate::vehicle::state::StateLayout,
    p: &InputProfile,
    trajectory: &super::Trajectory,
) -> Option<String> {
    let x0 = &p.initial_state;
    for (t, x) in trajectory.time.iter().zip(&trajectory.states) {
        let fail = |what: String| Some(format!("{what} at t = {t:.2} s"));
        if x.iter().any(|v| !v.is_finite()) {
            return fail("a non-finite state".into());
        }
        let dp = layout
            .position()
            .map(|i| (x[i] - x0[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if dp > bounds::POSITION {
            return fail(format!(
                "{dp:.3} m from the start (bound {} m)",
                bounds::POSITION
            ));
        }
        for i in layout.tilt() {
            if x[i].abs() > bounds::TILT {
                return fail(format!(
                    "{} {:.3} rad (bound {} rad)",
                    layout.channel_name(i),
                    x[i],
                    bounds::TILT
                ));
            }
        }
        let dyaw = (x[layout.yaw()] - x0[layout.yaw()]).abs();
        if dyaw > bounds::YAW {
            return fail(format!(
                "yaw {dyaw:.3} rad from the start (bound {} rad)",
                bounds::YAW
            ));
        }
        for i in layout.attitude_rate() {
            if x[i].abs() > bounds::ATTITUDE_RATE {
                return fail(format!(
                    "{} {:.3} rad/s (bound {} rad/s)",
                    layout.channel_name(i),
                    x[i],
                    bounds::ATTITUDE_RATE
                ));
            }
        }
        for (j, joint) in vehicle.joints.iter().enumerate() {
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            let q = x[layout.joint(j)];
            if (hi - lo).is_finite() {
                let margin = bounds::JOINT_MARGIN * (hi - lo);
                if q < lo + margin || q > hi - margin {
                    return fail(format!(
                        "joint '{}' at {q:.3} {}, within {:.0} % of its range of its limits [{lo}, {hi}]",
                        joint.name,
                        joint.kind.unit(),
                        100.0 * bounds::JOINT_MARGIN
                    ));
                }
            }
            let rate = x[layout.rate_of(layout.joint(j))].abs();
            if rate > joint.limits.velocity {
                return fail(format!(
                    "joint '{}' at {rate:.3} {unit}/s, beyond its speed limit {} {unit}/s",
                    joint.name,
                    joint.limits.velocity,
                    unit = joint.kind.unit()
                ));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;

    fn paper() -> Vehicle {
        load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap()
    }

    /// The generated couples are pure moments: no net thrust, the moment asked for.
    #[test]
    fn the_couples_are_pure_moments() {
        let v = paper();
        let model = Model::new(&v, 9.81);
        let a = model.allocation_matrix();
        let c = couple(&model, Vector3::new(0.0, 1.0, 0.0));
        let w = a * nalgebra::DVector::from_vec(c);
        let want = nalgebra::DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        assert!((&w - want).amax() < 1e-12, "{w}");
        // The paper vehicle's yaw couple alternates with the spins.
        let yaw = unit_pattern(couple(&model, Vector3::z()));
        assert!(yaw.iter().all(|t| (t.abs() - 1.0).abs() < 1e-9), "{yaw:?}");
    }

    /// For the paper vehicle the generated chirp torques are the hand-tuned ones within 15 %
    /// (0.15 and 0.03 N·m).
    #[test]
    fn the_chirp_torques_scale_with_each_joints_inertia() {
        let v = paper();
        let p = standard_profiles(&v, &Model::new(&v, 9.81)).unwrap();
        let a = &p[1].joint_amplitudes;
        assert!(
            (a[0] / 0.15 - 1.0).abs() < 0.15 && (a[1] / 0.03 - 1.0).abs() < 0.15,
            "{a:?}"
        );
    }
}
