//! A user's own controller flown through the harness: the geometric tracking controller on
//! SE(3) of Lee, Leok and McClamroch ("Geometric tracking control of a quadrotor UAV on
//! SE(3)", CDC 2010) for the base, and a model-based PD on the arm joints, written only
//! against the crate's public API.
//!
//! It flies `experiments/paper_case.toml` and `experiments/circle_tracking.toml` (true-state
//! feedback) and `experiments/waypoint_tour.toml` on the engine plant, judges each against the experiment's
//! own criteria, writes `geometric_<experiment>.rrd` recordings and runs a small Monte Carlo
//! campaign of initial offsets on plants with base-mass errors:
//!
//! ```sh
//! cargo run --release --example geometric_controller -- [OUT_DIR] [--no-campaign]
//! ```
//!
//! `OUT_DIR` defaults to `recordings/`. Exit code 0 when both experiments pass, 1 when one
//! fails, 2 on bad input (a usage error, an unreadable file, an infeasible vehicle).
//!
//! # The controller
//!
//! Base (Lee et al. 2010, eqs. 15–20, in this crate's Z-up world frame, so gravity enters
//! with the opposite sign): with e_x = p − p_d, e_v = ṗ − ṗ_d and the position integral e_i,
//!
//! - F_d = −k_x e_x − k_v e_v − k_i e_i + m g e₃ + m ẍ_d (m the whole vehicle's mass, ẍ_d the
//!   reference's acceleration), its tilt from
//!   e₃ limited to `max_tilt`; e_i = ∫ e_x dt, bounded and held while an input saturates (the
//!   integral of Lee's later papers; the 2010 controller has none);
//! - b₃d = F_d / |F_d|, b₁d = (cos ψ_d, sin ψ_d, 0), R_d = [b₂d × b₃d, b₂d, b₃d] with
//!   b₂d = b₃d × b₁d / |b₃d × b₁d|; thrust f = F_d · R e₃;
//! - e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨, e_Ω = Ω − Rᵀ R_d Ω_d, Ω_d = (R_dᵀ Ṙ_d)^∨ with Ṙ_d from
//!   Ḟ_d = m j_d − k_x e_v (the reference's jerk j_d from [`ControlInput::derivatives`], and
//!   the position error's rate; the velocity error's rate is an unmeasured acceleration and
//!   is left out); Ω̇_d is taken as zero (it would need the snap and the error's jerk);
//! - M = −J (K_R e_R + K_Ω e_Ω) + Ω × J Ω − J (Ω̂ Rᵀ R_d Ω_d) + f (c × e₃), with J the whole
//!   vehicle's inertia about its centre of mass c (base frame) at the current joint angles.
//!   The last term is the feedforward of the arm's reaction: the thrust acts at the base
//!   origin, not at the composite centre of mass the vehicle rotates about. Without it (and
//!   without the integral) the vehicle settles level but off the reference, by the position
//!   error whose tilt command balances the arm's gravity moment: 4.7 cm on the paper case,
//!   4.0 mm on the waypoint tour (which then fails its 2 mm).
//!
//! Gains are per-axis natural frequencies and damping ratios (K_R = diag ω², K_Ω = diag 2ζω):
//! yaw's only actuator is the rotors' drag torque (c = 0.8 mm per newton, at most ≈ 0.04 N·m
//! at hover), so its bandwidth is about a seventh of roll's and pitch's.
//!
//! Rotors: [f; M] = A T with A's columns [a_z; r × a + σ c a] per rotor, inverted once; when
//! the thrusts leave their limits the yaw moment is scaled down first (to zero if need be:
//! the axis with the least authority gives way), then the thrusts are clipped, and the
//! update reports saturation. Joints:
//! τ = g_q(ξ) + (C ξ̇)_q + B_qq(ξ) (q̈_d + ω_q² (q_d − q) + 2 ζ_q ω_q (q̇_d − q̇)) + B_qp(ξ) ẍ_d
//! (ẍ_d the base's reference acceleration, which the arm rides on),
//! gravity, Coriolis and the joint block of the mass matrix from the analytic model, clipped
//! to ±effort.

use muav_validate::campaign::report::{build_report, fnv1a, OutcomeCounts};
use muav_validate::campaign::{run_campaign_with, CampaignSpec};
use muav_validate::control::trim::InputLimits;
use muav_validate::control::{ControlInput, ControlStatus, Controller, ControllerError};
use muav_validate::experiment::{load_experiment, parse_experiment, Experiment, Feedback};
use muav_validate::math::rotation::{euler_rate_matrix, rotation_zyx};
use muav_validate::model::{Model, ModelData};
use muav_validate::output::run_recording::record_run;
use muav_validate::run::criteria::CriterionResult;
use muav_validate::run::{run_experiment_with, Components, RunError, RunOptions};
use muav_validate::vehicle::state::StateLayout;
use muav_validate::vehicle::Vehicle;

/// This example allocates for a quadcopter: four rotors, their 4 × 4 mixer inverted.
const ROTORS: usize = 4;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The controller's gains: natural frequencies (rad/s) and damping ratios of each loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricGains {
    /// Position loop: k_x = m ω², k_v = 2 m ζ ω.
    pub position_frequency: f64,
    pub position_damping: f64,
    /// Position integral, as the factor c in k_i = c m ω³ (0 switches it off; the linearized
    /// loop s³ + 2ζω s² + ω² s + c ω³ is stable for c < 2ζ).
    pub position_integral: f64,
    /// m·s: bound on each component of the position integral (anti-windup).
    pub position_integral_limit: f64,
    /// rad: the commanded thrust direction stays within this angle of vertical.
    pub max_tilt: f64,
    /// Attitude loop per body axis (roll, pitch, yaw).
    pub attitude_frequency: [f64; 3],
    pub attitude_damping: [f64; 3],
    /// Joint loops.
    pub joint_frequency: f64,
    pub joint_damping: f64,
}

/// The gains the example flies with.
///
/// - Position 2 rad/s, critically damped: the paper case starts 1.2 m from its reference and
///   this keeps the thrusts mostly within [0, 25] N with the tilt bound at 35°. The integral
///   (c = 0.25: slowest closed-loop poles (−0.29 ± 0.30 i) ω, a time constant of 1.7 s)
///   removes what the feedforward cannot know, such as the campaign's base-mass errors.
/// - Roll and pitch 10 rad/s, critically damped (Lee et al. fly 10.4 rad/s on the same
///   inertia), a tenth of the 100 Hz control rate.
/// - Yaw 1.5 rad/s with ζ = 1.2: at 5° of error it asks J ω² e ≈ 0.03 N·m, within the drag
///   torque the rotors have at hover; larger errors are rate-limited by the allocation.
/// - Joints 8 rad/s, critically damped, on the model's joint inertia: fast against the base
///   loops they disturb, slow against the control rate (ω h = 0.08).
impl Default for GeometricGains {
    fn default() -> Self {
        Self {
            position_frequency: 2.0,
            position_damping: 1.0,
            position_integral: 0.25,
            position_integral_limit: 0.5,
            max_tilt: 35f64.to_radians(),
            attitude_frequency: [10.0, 10.0, 1.5],
            attitude_damping: [1.0, 1.0, 1.2],
            joint_frequency: 8.0,
            joint_damping: 1.0,
        }
    }
}

impl GeometricGains {
    /// Every gain finite and positive (the integral and its bound non-negative), the tilt
    /// bound in (0, 90°).
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("position_frequency", self.position_frequency),
            ("position_damping", self.position_damping),
            ("joint_frequency", self.joint_frequency),
            ("joint_damping", self.joint_damping),
        ]
        .into_iter()
        .chain(
            ["roll", "pitch", "yaw"]
                .into_iter()
                .zip(self.attitude_frequency)
                .chain(
                    ["roll", "pitch", "yaw"]
                        .into_iter()
                        .zip(self.attitude_damping),
                ),
        );
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("gain {name} = {v} must be finite and positive"));
            }
        }
        for (name, v) in [
            ("position_integral", self.position_integral),
            ("position_integral_limit", self.position_integral_limit),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("gain {name} = {v} must be finite and non-negative"));
            }
        }
        if !(self.max_tilt > 0.0 && self.max_tilt < std::f64::consts::FRAC_PI_2) {
            return Err(format!(
                "max_tilt = {} rad must lie in (0, π/2)",
                self.max_tilt
            ));
        }
        Ok(())
    }
}

/// The geometric SE(3) controller with the arm's PD (see the module documentation).
pub struct GeometricController {
    layout: StateLayout,
    period: f64,
    gravity: f64,
    gains: GeometricGains,
    /// The model's vehicle: composite mass, centre of mass and inertia at each update.
    vehicle: Vehicle,
    model: Model,
    data: ModelData<f64>,
    /// A⁻¹: [f; M] → rotor thrusts.
    allocation_inverse: Matrix4<f64>,
    limits: InputLimits,
    /// m·s: ∫ e_x dt.
    integral: Vector3<f64>,
    /// The last update saturated (the integral holds still).
    was_saturated: bool,
}

fn invalid(what: impl Into<String>) -> RunError {
    RunError::Component {
        component: "geometric controller".into(),
        source: what.into().into(),
    }
}

/// The rotor allocation A: [thrust along body Z; moments about the base origin] = A T.
/// Every rotor must thrust along body +Z (Lee's controller commands a thrust along b₃).
pub fn rotor_allocation(vehicle: &Vehicle) -> Result<Matrix4<f64>, String> {
    if vehicle.n_rotors() != ROTORS {
        return Err(format!(
            "this example's allocation is a quadcopter's: {} rotors, it needs {ROTORS}",
            vehicle.n_rotors()
        ));
    }
    let mut a = Matrix4::zeros();
    for (col, rotor) in vehicle.rotors.iter().enumerate() {
        if (rotor.axis - Vector3::z()).norm() > 1e-9 {
            return Err(format!(
                "{}: thrust axis {:?} is not the body Z axis; this allocation assumes it",
                rotor.name,
                rotor.axis.as_slice()
            ));
        }
        let m = rotor.moment_per_thrust();
        a[(0, col)] = rotor.axis.z;
        a[(1, col)] = m.x;
        a[(2, col)] = m.y;
        a[(3, col)] = m.z;
    }
    Ok(a)
}

impl GeometricController {
    /// The controller for `exp`, at the experiment's control rate, on `model`.
    pub fn new(exp: &Experiment, model: &Model, gains: GeometricGains) -> Result<Self, RunError> {
        gains.validate().map_err(invalid)?;
        let vehicle = exp.model_vehicle.clone();
        if model.layout().n_joints != vehicle.n_joints() {
            return Err(invalid(format!(
                "the model has {} joints, the experiment's vehicle {}",
                model.layout().n_joints,
                vehicle.n_joints()
            )));
        }
        let allocation = rotor_allocation(&vehicle).map_err(invalid)?;
        let allocation_inverse = allocation
            .try_inverse()
            .ok_or_else(|| invalid("the rotor allocation matrix is singular"))?;
        let period = exp.controller.control_dt;
        if !(period.is_finite() && period > 0.0) {
            return Err(invalid(format!("control period {period} s")));
        }
        Ok(Self {
            layout: model.layout(),
            period,
            gravity: model.gravity(),
            gains,
            limits: InputLimits::from_vehicle(&vehicle),
            vehicle,
            model: model.clone(),
            data: model.data::<f64>(),
            allocation_inverse,
            integral: Vector3::zeros(),
            was_saturated: false,
        })
    }

    fn fail(&self, time: f64, what: String) -> ControllerError {
        ControllerError::Other {
            controller: self.name().into(),
            time,
            source: what.into(),
        }
    }

    /// Rotor thrusts for thrust `f` and body moment `m`: the yaw moment is scaled down first
    /// when the thrusts leave their limits, then they are clipped. Returns whether either
    /// happened.
    fn allocate(&self, f: f64, m: &Vector3<f64>, out: &mut [f64]) -> bool {
        let without_yaw = self.allocation_inverse * Vector4::new(f, m.x, m.y, 0.0);
        let yaw_only = self.allocation_inverse * Vector4::new(0.0, 0.0, 0.0, m.z);
        let (lo, hi) = (&self.limits.lower, &self.limits.upper);
        // Largest s in [0, 1] with lo ≤ T₀ + s T_z ≤ hi, when T₀ itself is feasible.
        let feasible = (0..ROTORS).all(|i| without_yaw[i] >= lo[i] && without_yaw[i] <= hi[i]);
        let mut s: f64 = if feasible { 1.0 } else { 0.0 };
        if feasible {
            for i in 0..ROTORS {
                let (t0, tz) = (without_yaw[i], yaw_only[i]);
                if tz > 0.0 {
                    s = s.min((hi[i] - t0) / tz);
                } else if tz < 0.0 {
                    s = s.min((lo[i] - t0) / tz);
                }
            }
            s = s.max(0.0);
        }
        let mut saturated = s < 1.0;
        for i in 0..ROTORS {
            let t = without_yaw[i] + s * yaw_only[i];
            out[i] = t.clamp(lo[i], hi[i]);
            saturated |= out[i] != t;
        }
        saturated
    }
}

/// v^∨ of a skew-symmetric matrix.
fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

impl Controller for GeometricController {
    fn name(&self) -> &str {
        "geometric-se3"
    }

    fn period(&self) -> f64 {
        self.period
    }

    fn update(
        &mut self,
        input: &ControlInput,
        out: &mut [f64],
    ) -> Result<ControlStatus, ControllerError> {
        let l = self.layout;
        let t = input.time;
        let (x, r) = (input.state, input.reference);
        if x.len() < l.nx() || r.len() < l.nx() || out.len() != l.nu() {
            return Err(self.fail(
                t,
                format!(
                    "state {} / reference {} / inputs {} values, expected {} / {} / {}",
                    x.len(),
                    r.len(),
                    out.len(),
                    l.nx(),
                    l.nx(),
                    l.nu()
                ),
            ));
        }
        if let Some(i) = (0..l.nx()).find(|&i| !(x[i].is_finite() && r[i].is_finite())) {
            return Err(self.fail(
                t,
                format!(
                    "{} is not finite in the state or reference",
                    l.channel_name(i)
                ),
            ));
        }
        let g = &self.gains;
        let vec3 = |v: &[f64]| Vector3::new(v[0], v[1], v[2]);
        let e3 = Vector3::z();

        // The base: attitude, body rates, and the whole vehicle's mass properties.
        let [phi, theta] = l.tilt().map(|i| x[i]);
        let psi = x[l.yaw()];
        let rot = rotation_zyx(phi, theta, psi);
        let euler_rates = vec3(&x[l.attitude_rate()]);
        let omega = rot.transpose() * euler_rate_matrix(theta, psi) * euler_rates;
        let q = &x[l.joints()];
        let composite = self.vehicle.composite_mass(q);
        let (mass, com, inertia) = (composite.mass, composite.com, composite.inertia);

        // Position loop (eqs. 15–16), with the integral of later work and a tilt bound.
        let e_x = vec3(&x[l.position()]) - vec3(&r[l.position()]);
        let e_v = vec3(&x[l.linear_velocity()]) - vec3(&r[l.linear_velocity()]);
        let w = g.position_frequency;
        let (k_x, k_v) = (mass * w * w, 2.0 * mass * g.position_damping * w);
        let k_i = mass * w.powi(3) * g.position_integral;
        if k_i > 0.0 && !self.was_saturated {
            let bound = g.position_integral_limit;
            self.integral = (self.integral + e_x * self.period).map(|v| v.clamp(-bound, bound));
        }
        // The reference's acceleration and jerk (zero for step and linear references). The
        // command is held for a period, so the acceleration is taken at its middle,
        // a_d + j_d T/2 (at t it lags by half a period: 1.2 mm on the 10 s circle).
        let jets = input.derivatives;
        let j_d = Vector3::from(std::array::from_fn::<f64, 3, _>(|i| jets.position[i][3]));
        let a_d = Vector3::from(std::array::from_fn::<f64, 3, _>(|i| jets.position[i][2]))
            + j_d * (0.5 * self.period);
        let mut f_d =
            -k_x * e_x - k_v * e_v - k_i * self.integral + mass * (self.gravity * e3 + a_d);
        // Keep the commanded direction within max_tilt of vertical (and pointing up).
        let vertical = f_d.z.max(0.1 * mass * self.gravity);
        let horizontal = Vector3::new(f_d.x, f_d.y, 0.0);
        let max_horizontal = vertical * g.max_tilt.tan();
        let scale = if horizontal.norm() > max_horizontal {
            max_horizontal / horizontal.norm()
        } else {
            1.0
        };
        f_d = horizontal * scale + vertical * e3;
        let b3d = f_d.normalize();
        let psi_d = r[l.yaw()];
        let b1d = Vector3::new(psi_d.cos(), psi_d.sin(), 0.0);
        let cross = b3d.cross(&b1d);
        let b2d = cross.normalize();
        let rot_d = Matrix3::from_columns(&[b2d.cross(&b3d), b2d, b3d]);
        let f = f_d.dot(&(rot * e3));

        // Ω_d = (R_dᵀ Ṙ_d)^∨, Ṙ_d from the derivative of F_d: the reference's jerk and the
        // position error's rate (the velocity error's rate, an acceleration, is not measured).
        let f_d_dot = mass * j_d - k_x * e_v;
        let b3d_dot = (f_d_dot - b3d * b3d.dot(&f_d_dot)) / f_d.norm();
        let b1d_dot = Vector3::new(-psi_d.sin(), psi_d.cos(), 0.0) * r[l.yaw_rate()];
        let cross_dot = b3d_dot.cross(&b1d) + b3d.cross(&b1d_dot);
        let b2d_dot = (cross_dot - b2d * b2d.dot(&cross_dot)) / cross.norm();
        let b1c_dot = b2d_dot.cross(&b3d) + b2d.cross(&b3d_dot);
        let rot_d_dot = Matrix3::from_columns(&[b1c_dot, b2d_dot, b3d_dot]);

        // Attitude loop (eqs. 17–20).
        let omega_d = vee(&(rot_d.transpose() * rot_d_dot));
        let e_r = 0.5 * vee(&(rot_d.transpose() * rot - rot.transpose() * rot_d));
        let omega_d_body = rot.transpose() * rot_d * omega_d;
        let e_omega = omega - omega_d_body;
        let k_r = Vector3::from(g.attitude_frequency.map(|w| w * w));
        let k_w = Vector3::from(std::array::from_fn::<f64, 3, _>(|k| {
            2.0 * g.attitude_damping[k] * g.attitude_frequency[k]
        }));
        let angular = -(k_r.component_mul(&e_r) + k_w.component_mul(&e_omega));
        let moment = inertia * angular + omega.cross(&(inertia * omega))
            - inertia * omega.cross(&omega_d_body)
            // The thrust acts at the base origin, the vehicle turns about its centre of mass.
            + f * com.cross(&e3);
        let mut saturated = self.allocate(f, &moment, out);

        // The arm: model-based PD with gravity and Coriolis feedforward.
        let xi = &x[l.coordinates()];
        let xi_dot = &x[l.velocities()];
        let gravity = self.model.gravity_vector(xi, &mut self.data);
        let coriolis = self.model.coriolis_vector(xi, xi_dot, &mut self.data);
        let mass_matrix = self.model.mass_matrix(xi, &mut self.data);
        let (wq, zq) = (g.joint_frequency, g.joint_damping);
        let desired: Vec<f64> = (0..l.n_joints)
            .map(|j| {
                let (i, di) = (l.joint(j), l.rate_of(l.joint(j)));
                jets.joints[j][2] + wq * wq * (r[i] - x[i]) + 2.0 * zq * wq * (r[di] - x[di])
            })
            .collect();
        for j in 0..l.n_joints {
            let i = l.joint(j);
            // The arm's own acceleration, and the base's that it rides on (the reference's).
            let inertial: f64 = (0..l.n_joints)
                .map(|k| mass_matrix[(i, l.joint(k))] * desired[k])
                .sum::<f64>()
                + l.position()
                    .enumerate()
                    .map(|(axis, p)| mass_matrix[(i, p)] * a_d[axis])
                    .sum::<f64>();
            let tau = gravity[i] + coriolis[i] + inertial;
            let u = l.joint_input(j);
            out[u] = tau.clamp(self.limits.lower[u], self.limits.upper[u]);
            saturated |= out[u] != tau;
        }
        if let Some(u) = out.iter().position(|v| !v.is_finite()) {
            return Err(self.fail(t, format!("input {} is not finite", self.limits.names[u])));
        }
        self.was_saturated = saturated;
        Ok(ControlStatus {
            saturated,
            uncancelled: 0.0,
        })
    }
}

/// The component factory: the geometric controller, and the experiment file's sensors and
/// estimator (the defaults of [`Components`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct WithGeometric(pub GeometricGains);

impl Components for WithGeometric {
    fn controller(&self, exp: &Experiment, model: &Model) -> Result<Box<dyn Controller>, RunError> {
        Ok(Box::new(GeometricController::new(exp, model, self.0)?))
    }
}

/// One experiment's result.
#[derive(Clone, Debug)]
pub struct ExperimentResult {
    pub name: String,
    pub passed: bool,
    /// Why the run stopped early, if it diverged.
    pub diverged: Option<String>,
    pub criteria: Vec<CriterionResult>,
    /// s during which an input was clipped.
    pub saturation_time: f64,
    pub recording: PathBuf,
    /// bytes
    pub recording_size: u64,
    /// s of wall-clock time for the flight.
    pub wall_time: f64,
}

/// The campaign's result.
#[derive(Clone, Debug)]
pub struct CampaignSummary {
    pub name: String,
    pub trials: usize,
    pub studies: Vec<String>,
    /// One row per configuration (here one: true-state feedback).
    pub outcomes: Vec<OutcomeCounts>,
    /// s of wall-clock time.
    pub wall_time: f64,
}

/// Everything [`run`] did.
#[derive(Clone, Debug)]
pub struct Summary {
    pub experiments: Vec<ExperimentResult>,
    pub campaign: Option<CampaignSummary>,
}

impl Summary {
    /// Every experiment passed its criteria.
    pub fn passed(&self) -> bool {
        self.experiments.iter().all(|e| e.passed)
    }

    /// The result table (angles in degrees).
    pub fn table(&self) -> String {
        let mut s = String::new();
        for e in &self.experiments {
            let _ = writeln!(
                s,
                "{:<16} {}  (saturated {:.2} s, flown in {:.1} s, {} : {} kB)",
                e.name,
                if e.passed { "PASSED" } else { "FAILED" },
                e.saturation_time,
                e.wall_time,
                e.recording.display(),
                e.recording_size / 1024
            );
            if let Some(d) = &e.diverged {
                let _ = writeln!(s, "    diverged: {d}");
            }
            for c in &e.criteria {
                let relation = if c.name.starts_with("min_") {
                    ">="
                } else {
                    "<="
                };
                let _ = writeln!(
                    s,
                    "    {:<24} {:>12.4e} {:<3} {} {:<10.4e} {}",
                    c.name,
                    c.value,
                    c.unit,
                    relation,
                    c.limit,
                    if c.passed { "ok" } else { "FAIL" }
                );
            }
        }
        if let Some(c) = &self.campaign {
            let _ = writeln!(
                s,
                "campaign {}: {} trials ({}) in {:.1} s",
                c.name,
                c.trials,
                c.studies.join(", "),
                c.wall_time
            );
            for o in &c.outcomes {
                let _ = writeln!(
                    s,
                    "    {:<10} trials {:>3}  converged {:>3}  saturated {:>3}  failed {:>3}  diverged {:>3}",
                    feedback_of(&o.configuration),
                    o.trials,
                    o.converged,
                    o.saturated,
                    o.failed,
                    o.diverged
                );
            }
        }
        s
    }
}

/// The feedback part of a campaign configuration's label ("lqr_i / truth" → "truth"): the
/// label names the file's controller kind, which this factory replaces.
fn feedback_of(label: &str) -> &str {
    label.rsplit(" / ").next().unwrap_or(label)
}

/// The shipped experiments (this crate's `experiments/`).
pub fn experiments_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")
}

/// Flies `exp` with `feedback` and the geometric controller, writes
/// `out_dir/geometric_<name>.rrd` and judges the run.
pub fn fly(
    exp: &Experiment,
    feedback: Feedback,
    gains: GeometricGains,
    out_dir: &Path,
) -> Result<ExperimentResult, Box<dyn Error>> {
    let start = Instant::now();
    let out = run_experiment_with(exp, &WithGeometric(gains), RunOptions::new(feedback))?;
    let wall_time = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(out_dir)
        .map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    // One recorded sample every 10 ms (the main command's 100 Hz).
    let every = ((0.01 / exp.controller.control_dt).round() as usize).max(1);
    let path = out_dir.join(format!("geometric_{}.rrd", exp.name));
    let recording = record_run(exp, &out, &path, every)?;
    let recording_size = std::fs::metadata(&recording)
        .map_err(|e| format!("{}: {e}", recording.display()))?
        .len();
    Ok(ExperimentResult {
        name: exp.name.clone(),
        passed: out.passed,
        diverged: out.diverged.as_ref().map(|d| {
            format!(
                "at {:.3} s, {} ({})",
                d.time,
                d.channel.as_deref().unwrap_or("-"),
                d.reason
            )
        }),
        criteria: out.criteria,
        saturation_time: out.metrics.saturation_time,
        recording,
        recording_size,
        wall_time,
    })
}

/// The campaign: hover at the paper's reference with the arm at (0°, 90°), initial offsets
/// of up to 2 m in X, 60° in roll, 60° in yaw and all of them at once, four samples each, on
/// plants whose base mass differs from the model's by up to ±5 % (16 trials of 10 s,
/// true-state feedback). Its criteria are the paper case's bounds, from 8 s on. The mass
/// error is what the position integral is for: the model-based feedforward cannot know it.
pub const CAMPAIGN: &str = r#"
name = "geometric_offsets"
description = "Initial offsets recovered by the geometric SE(3) controller"

[vehicle]
urdf = "../urdf/muav.urdf"

[initial]
position = [0.0, 0.0, 2.0]
attitude_deg = [0.0, 0.0, 0.0]
joints_deg = [0.0, 90.0]

[reference]
position = [0.0, 0.0, 2.0]
yaw_deg = 0.0
joints_deg = [0.0, 90.0]

[simulation]
duration = 10.0
engine_dt = 0.001
control_rate = 100.0
feedback = "truth"

[controller]
kind = "lqr_i"   # the file's own controller; the geometric factory replaces it

[criteria]
from_time = 8.0
max_position_error = 0.05
max_attitude_error_deg = 2.0
max_joint_error_deg = 1.0

[campaign]
samples = 4
seed = 7
bins = 2
feedbacks = ["truth"]

[campaign.offset]
position = [2.0, 0.0, 0.0]
attitude_deg = [60.0, 0.0, 60.0]
combined = true

[campaign.mismatch]
base_mass = 0.05
"#;

/// Runs [`CAMPAIGN`] with the geometric controller on every core.
pub fn campaign(gains: GeometricGains) -> Result<CampaignSummary, Box<dyn Error>> {
    // Relative paths in the text resolve against this (nonexistent) file's directory.
    let source = experiments_dir().join("geometric_offsets.toml");
    let exp = parse_experiment(CAMPAIGN, &source)?;
    let spec = CampaignSpec::from_experiment(&exp)?;
    let start = Instant::now();
    let trials = run_campaign_with(&exp, &spec, &WithGeometric(gains), None, None, &|| {})?;
    let wall_time = start.elapsed().as_secs_f64();
    let report = build_report(&exp, &spec, &fnv1a(&[CAMPAIGN.as_bytes()]), &trials);
    Ok(CampaignSummary {
        name: exp.name,
        trials: report.trials,
        studies: report.studies,
        outcomes: report.outcomes,
        wall_time,
    })
}

/// Flies the paper case and the circle (true-state feedback) and the waypoint tour with the
/// default gains, recording into `out_dir`, and, if `with_campaign`, the campaign.
pub fn run(out_dir: &Path, with_campaign: bool) -> Result<Summary, Box<dyn Error>> {
    let gains = GeometricGains::default();
    let dir = experiments_dir();
    let mut experiments = Vec::new();
    for (file, feedback) in [
        ("paper_case.toml", Some(Feedback::Truth)),
        ("waypoint_tour.toml", None),
        ("circle_tracking.toml", Some(Feedback::Truth)),
    ] {
        let exp = load_experiment(&dir.join(file))?;
        let feedback = feedback.unwrap_or(exp.feedback);
        experiments.push(fly(&exp, feedback, gains, out_dir)?);
    }
    let campaign = if with_campaign {
        Some(campaign(gains)?)
    } else {
        None
    };
    Ok(Summary {
        experiments,
        campaign,
    })
}

/// The command line.
pub const USAGE: &str = "usage: geometric_controller [OUT_DIR] [--no-campaign]";

/// `[OUT_DIR] [--no-campaign]`: the recordings' directory (default `recordings/`) and whether
/// to run the campaign; `None` for `--help`.
pub fn parse_args(args: &[String]) -> Result<Option<(PathBuf, bool)>, String> {
    let mut dir = None;
    let mut with_campaign = true;
    for a in args {
        match a.as_str() {
            "--no-campaign" => with_campaign = false,
            "-h" | "--help" => return Ok(None),
            s if s.starts_with('-') => return Err(format!("unknown option {s}\n{USAGE}")),
            s if dir.is_none() => dir = Some(PathBuf::from(s)),
            s => return Err(format!("unexpected argument {s}\n{USAGE}")),
        }
    }
    let dir = dir.unwrap_or_else(|| PathBuf::from("recordings"));
    Ok(Some((dir, with_campaign)))
}

fn main() -> std::process::ExitCode {
    use std::process::ExitCode;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (dir, with_campaign) = match parse_args(&args) {
        Ok(Some(parsed)) => parsed,
        Ok(None) => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("geometric_controller: {e}");
            return ExitCode::from(2);
        }
    };
    match run(&dir, with_campaign) {
        Ok(summary) => {
            print!("{}", summary.table());
            ExitCode::from(if summary.passed() { 0 } else { 1 })
        }
        Err(e) => {
            eprintln!("geometric_controller: {e}");
            ExitCode::from(2)
        }
    }
}
