//! The vehicle summary printed by `muav-validate inspect` (text or JSON). The JSON fields are a
//! documented interface (docs/json.md, "inspect --json").

use crate::control::trim::{static_trim, InputLimits};
use crate::model::Model;
use crate::vehicle::Vehicle;
use serde::Serialize;

/// One body (the base or a link) of the vehicle summary.
#[derive(Debug, Serialize)]
pub struct BodySummary {
    /// Link name from the URDF.
    pub name: String,
    /// kg
    pub mass: f64,
    /// CoM in the link frame (m)
    pub com: [f64; 3],
    /// Inertia about the CoM, link axes (kg·m²), row-major 3×3
    pub inertia: [[f64; 3]; 3],
}

/// One arm joint of the vehicle summary.
#[derive(Debug, Serialize)]
pub struct JointSummary {
    /// Joint name from the URDF.
    pub name: String,
    /// Name of the parent body.
    pub parent: String,
    /// Name of the child body.
    pub child: String,
    /// Revolute (q in rad, input in N·m) or prismatic (q in m, input in N).
    pub kind: crate::vehicle::JointKind,
    /// Unit axis in the joint frame.
    pub axis: [f64; 3],
    /// Joint frame's origin in the parent link frame (m).
    pub origin_xyz: [f64; 3],
    /// rad, or m for a prismatic joint
    pub lower: f64,
    /// rad, or m for a prismatic joint
    pub upper: f64,
    /// N·m, or N for a prismatic joint
    pub effort: f64,
    /// rad/s, or m/s for a prismatic joint
    pub velocity: f64,
}

/// One rotor of the vehicle summary.
#[derive(Debug, Serialize)]
pub struct RotorSummary {
    /// Rotor number 1..n_r (its column of the allocation matrix).
    pub index: usize,
    /// Rotor name.
    pub name: String,
    /// base frame (m)
    pub position: [f64; 3],
    /// Unit thrust direction in the base frame.
    pub axis: [f64; 3],
    /// Sense of rotation, seen from above along the thrust axis.
    pub spin: crate::vehicle::Spin,
    /// m
    pub yaw_moment_coefficient: f64,
    /// N
    pub thrust_min: f64,
    /// N
    pub thrust_max: f64,
}

/// The vehicle summary of `inspect`.
#[derive(Debug, Serialize)]
pub struct VehicleSummary {
    /// Vehicle name.
    pub name: String,
    /// The vehicle's URDF path, as displayed.
    pub source: String,
    /// Number of arm joints.
    pub n_joints: usize,
    /// m/s², along −Z
    pub gravity: f64,
    /// kg
    pub total_mass: f64,
    /// Number of rotors n_r.
    pub n_rotors: usize,
    /// N: total weight shared equally by the rotors, m g / n_r
    pub hover_thrust_per_rotor: f64,
    /// N and N·m: static trim F* = [T₁..T_{n_r}, τ₁..τ_n] for the arm at q = 0, level, at rest
    pub hover_trim_inputs_arm_at_zero: Vec<f64>,
    /// composite CoM in the base frame at q = 0 (m)
    pub composite_com_at_zero: [f64; 3],
    /// Every body, the base first.
    pub bodies: Vec<BodySummary>,
    /// Every arm joint, from the base outwards.
    pub joints: Vec<JointSummary>,
    /// Every rotor.
    pub rotors: Vec<RotorSummary>,
    /// The allocation matrix A (6 × n_r, rows Fx Fy Fz Mx My Mz): body wrench = A T.
    pub allocation_matrix: Vec<[f64; 6]>,
    /// What A actuates, its margins at hover and with each rotor stopped.
    pub actuation: crate::vehicle::allocation::Actuation,
}

fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl VehicleSummary {
    /// The summary of `vehicle` under `gravity` (m/s²); fails if its static trim at q = 0 cannot be
    /// found.
    pub fn new(vehicle: &Vehicle, gravity: f64) -> Result<Self, crate::control::trim::TrimError> {
        let model = Model::new(vehicle, gravity);
        let zeros = vec![0.0; vehicle.n_joints()];
        let trim = static_trim(
            &model,
            &InputLimits::from_vehicle(vehicle),
            [0.0; 3],
            0.0,
            &zeros,
        )?;
        Ok(Self {
            name: vehicle.name.clone(),
            source: vehicle.source.display().to_string(),
            n_joints: vehicle.n_joints(),
            n_rotors: vehicle.n_rotors(),
            gravity,
            total_mass: vehicle.total_mass(),
            hover_thrust_per_rotor: vehicle.hover_thrust_per_rotor(gravity),
            hover_trim_inputs_arm_at_zero: trim.inputs,
            composite_com_at_zero: arr(&vehicle.composite_mass(&zeros).com),
            bodies: vehicle
                .bodies
                .iter()
                .map(|b| BodySummary {
                    name: b.name.clone(),
                    mass: b.inertial.mass,
                    com: arr(&b.inertial.com),
                    inertia: std::array::from_fn(|i| {
                        std::array::from_fn(|j| b.inertial.inertia[(i, j)])
                    }),
                })
                .collect(),
            joints: vehicle
                .joints
                .iter()
                .enumerate()
                .map(|(j, jt)| JointSummary {
                    name: jt.name.clone(),
                    parent: vehicle.bodies[jt.parent].name.clone(),
                    child: vehicle.bodies[j + 1].name.clone(),
                    kind: jt.kind,
                    axis: arr(&jt.axis),
                    origin_xyz: arr(&jt.origin.translation.vector),
                    lower: jt.limits.lower,
                    upper: jt.limits.upper,
                    effort: jt.limits.effort,
                    velocity: jt.limits.velocity,
                })
                .collect(),
            rotors: vehicle
                .rotors
                .iter()
                .map(|r| RotorSummary {
                    index: r.index,
                    name: r.name.clone(),
                    position: arr(&r.position),
                    axis: arr(&r.axis),
                    spin: r.spin,
                    yaw_moment_coefficient: r.yaw_moment_coefficient,
                    thrust_min: r.thrust_min,
                    thrust_max: r.thrust_max,
                })
                .collect(),
            allocation_matrix: {
                let a = vehicle.allocation_matrix();
                (0..a.ncols())
                    .map(|c| std::array::from_fn(|r| a[(r, c)]))
                    .collect()
            },
            actuation: crate::vehicle::allocation::Actuation::of(vehicle, gravity),
        })
    }

    /// Human-readable form.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "vehicle '{}' from {}", self.name, self.source);
        let _ = writeln!(s, "  total mass            {:.4} kg", self.total_mass);
        let _ = writeln!(
            s,
            "  hover thrust / rotor  {:.4} N  (m g / {}, g = {} m/s²)",
            self.hover_thrust_per_rotor, self.n_rotors, self.gravity
        );
        let _ = writeln!(s, "  arm joints            {}", self.n_joints);
        let _ = writeln!(s, "  bodies:");
        for b in &self.bodies {
            let i = b.inertia;
            let _ = writeln!(
                s,
                "    {:<12} m = {:.4} kg  com = ({:+.4}, {:+.4}, {:+.4}) m  I = diag({:.4e}, {:.4e}, {:.4e}) kg·m²",
                b.name, b.mass, b.com[0], b.com[1], b.com[2], i[0][0], i[1][1], i[2][2]
            );
        }
        let _ = writeln!(s, "  joints:");
        for j in &self.joints {
            let (kind, unit, effort) = match j.kind {
                crate::vehicle::JointKind::Revolute => ("", "rad", "N·m"),
                crate::vehicle::JointKind::Prismatic => ("  prismatic", "m", "N"),
            };
            let _ = writeln!(
                s,
                "    {:<12} {} → {}{kind}  axis ({:+.3}, {:+.3}, {:+.3})  limits [{:.3}, {:.3}] {unit}  effort {} {effort}",
                j.name, j.parent, j.child, j.axis[0], j.axis[1], j.axis[2], j.lower, j.upper, j.effort
            );
        }
        let _ = writeln!(
            s,
            "  rotors (thrust along axis, reaction −c·T for ccw, +c·T for cw):"
        );
        for r in &self.rotors {
            let _ = writeln!(
                s,
                "    {} {:<8} at ({:+.3}, {:+.3}, {:+.3}) m  spin {:?}  c = {:.4e} m  thrust [{}, {}] N",
                r.index, r.name, r.position[0], r.position[1], r.position[2], r.spin, r.yaw_moment_coefficient, r.thrust_min, r.thrust_max
            );
        }
        let f = &self.hover_trim_inputs_arm_at_zero;
        let _ = writeln!(
            s,
            "  hover trim at q = 0: {}",
            f.iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        self.write_actuation(&mut s);
        s
    }

    /// The allocation matrix, its rank and directions, and the rotor-failure table.
    fn write_actuation(&self, s: &mut String) {
        use crate::vehicle::allocation::WRENCH_AXES;
        use std::fmt::Write;
        let act = &self.actuation;
        let _ = writeln!(
            s,
            "  allocation matrix A (body wrench = A T; columns rotor 1..{}):",
            self.n_rotors
        );
        for (r, axis) in WRENCH_AXES.iter().enumerate() {
            let row: Vec<String> = self
                .allocation_matrix
                .iter()
                .map(|c| format!("{:+.4}", c[r]))
                .collect();
            let _ = writeln!(s, "    {axis:<3} [{}]", row.join(" "));
        }
        let _ = writeln!(
            s,
            "  rank {} ({}): actuated wrench directions (Fx Fy Fz Mx My Mz):",
            act.rank,
            act.class()
        );
        for d in &act.directions {
            let v: Vec<String> = d.iter().map(|x| format!("{x:+.3}")).collect();
            let _ = writeln!(s, "    ({})", v.join(", "));
        }
        let verdict = |m: &Option<crate::vehicle::allocation::HoverMargins>| match m {
            None => "cannot hover".to_string(),
            Some(m) if m.controllable() => "controllable".to_string(),
            Some(m) if m.controllable_without_yaw() => "controllable only with yaw given up".into(),
            Some(_) => "not controllable".to_string(),
        };
        let _ = writeln!(s, "  at hover, every rotor: {}", verdict(&act.hover));
        let _ = writeln!(s, "  with one rotor stopped:");
        for (name, m) in &act.single_failure {
            let _ = writeln!(s, "    {name:<10} {}", verdict(m));
        }
    }
}
