//! The validated vehicle description: a free-floating base, a serial arm of `n ≥ 0` revolute
//! joints and `n_r ≥ 4` rotors of any position and thrust axis (their allocation matrix,
//! [`Vehicle::allocation_matrix`], is the one place the layout lives), all in SI units and radians, in the frames documented in
//! `urdf/muav.urdf`. It is the only source of physical parameters for the engine plant and the
//! analytic model; [`load_urdf`] is the only way to make one from a file.

pub mod allocation;
pub mod clearance;
pub mod error;
pub mod limits;
pub mod state;

mod urdf;
mod urdf_patch;

pub use urdf::{load_urdf, parse_urdf};
pub use urdf_patch::write_corrected_urdf;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::path::PathBuf;

/// Mass properties of one rigid body, in its own link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, expressed in the link frame axes (kg·m²).
    /// The URDF gives it in the `<inertial><origin rpy>` frame; the loader rotates it:
    /// I_link = R_rpy I_urdf R_rpyᵀ.
    pub inertia: Matrix3<f64>,
}

/// A drawable or collidable primitive, placed in its link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Name from the URDF `<visual>` or `<collision>` element, if it gave one.
    pub name: Option<String>,
    /// Pose of the primitive in the link frame.
    pub origin: Isometry3<f64>,
    /// The primitive's shape and dimensions.
    pub geometry: Geometry,
    /// RGBA colour in 0..1, if the URDF gave one.
    pub rgba: Option<[f32; 4]>,
}

/// Primitive geometry, URDF semantics (cylinders and capsules along their local Z).
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// Full edge lengths (m).
    Box {
        /// Edge lengths along local X, Y, Z (m).
        size: Vector3<f64>,
    },
    /// Cylinder along local Z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length along Z (m).
        length: f64,
    },
    /// Capsule along local Z: a cylinder with hemispherical caps.
    Capsule {
        /// Radius of the cylinder and of the caps (m).
        radius: f64,
        /// Length of the cylindrical segment between the cap centres (m).
        length: f64,
    },
    /// Sphere centred on the primitive's origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
}

/// One rigid body of the vehicle: the base or an arm link.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Link name from the URDF.
    pub name: String,
    /// Mass properties.
    pub inertial: Inertial,
    /// Shapes for drawing.
    pub visuals: Vec<Shape>,
    /// Shapes for collision and clearance checks.
    pub collisions: Vec<Shape>,
}

/// Joint limits from the URDF `<limit>` element, in the joint's unit (rad or m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad, or m for a prismatic joint); infinite for a continuous joint.
    pub lower: f64,
    /// Upper position limit (rad or m); infinite for a continuous joint.
    pub upper: f64,
    /// Largest torque (N·m), or force for a prismatic joint (N), the actuator gives.
    pub effort: f64,
    /// Largest speed (rad/s or m/s).
    pub velocity: f64,
}

/// What a joint's coordinate q moves: an angle about its axis or a length along it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// q (rad) turns the child about the axis (URDF `revolute` or `continuous`); its input is
    /// a torque (N·m).
    Revolute,
    /// q (m) slides the child along the axis (URDF `prismatic`); its input is a force (N).
    Prismatic,
}

impl JointKind {
    /// The SI unit of the coordinate, for messages and tables.
    pub fn unit(self) -> &'static str {
        match self {
            JointKind::Revolute => "rad",
            JointKind::Prismatic => "m",
        }
    }
}

/// An arm joint: joint `j` connects body `parent` (0 = base, always `< j + 1`) to body `j + 1`.
/// The joints form a tree rooted at the base, numbered depth first in the URDF's order, so
/// that every branch's joints are consecutive and a serial arm has `parent == j`.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmJoint {
    /// Joint name from the URDF.
    pub name: String,
    /// The body the joint hangs from (0 the base); less than the child's index `j + 1`.
    pub parent: usize,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`). The child link frame
    /// is the joint frame moved by q along or about `axis`:
    /// X_child = origin · Rot(axis, q) (revolute) or origin · Trans(q axis) (prismatic).
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame; positive q is right-handed about it or along it.
    pub axis: Vector3<f64>,
    /// Position, effort and velocity limits.
    pub limits: JointLimits,
}

impl ArmJoint {
    /// The child frame relative to the joint's parent frame at coordinate `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        let motion = match self.kind {
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_scaled_axis(self.axis * q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis * q),
                UnitQuaternion::identity(),
            ),
        };
        self.origin * motion
    }
}

/// Sense of rotation of a rotor, seen from above along its thrust axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Spin {
    /// Angular velocity along +thrust axis: the drag reacts on the body with −c·T about it.
    Ccw,
    /// Angular velocity along −thrust axis: the drag reacts on the body with +c·T about it.
    Cw,
}

impl Spin {
    /// Sign of the reaction yaw torque per unit c·T: −1 for ccw, +1 for cw.
    pub fn reaction_sign(self) -> f64 {
        match self {
            Spin::Ccw => -1.0,
            Spin::Cw => 1.0,
        }
    }
}

/// One rotor, fixed to the base.
#[derive(Clone, Debug, PartialEq)]
pub struct Rotor {
    /// Rotor name, from its `<muav_rotor>` element.
    pub name: String,
    /// Rotor number 1..n_r, its column in the allocation matrix (for the paper's vehicle, the
    /// columns of its Ω matrix, eq. 28).
    pub index: usize,
    /// Thrust point in the base frame (m).
    pub position: Vector3<f64>,
    /// Unit thrust direction in the base frame.
    pub axis: Vector3<f64>,
    /// Sense of rotation, which sets the sign of the reaction torque.
    pub spin: Spin,
    /// Yaw-moment coefficient c = d/b (m): reaction torque magnitude per newton of thrust.
    pub yaw_moment_coefficient: f64,
    /// Lower thrust limit (N); negative for a reversible rotor.
    pub thrust_min: f64,
    /// Upper thrust limit (N).
    pub thrust_max: f64,
    /// Disk radius (m), for drawing and clearance.
    pub radius: f64,
}

impl Rotor {
    /// Reaction torque on the base per newton of thrust, in the base frame: σ c a.
    pub fn torque_per_thrust(&self) -> Vector3<f64> {
        self.axis * (self.spin.reaction_sign() * self.yaw_moment_coefficient)
    }

    /// Moment about the base origin per newton of thrust, in the base frame: r × a + σ c a.
    pub fn moment_per_thrust(&self) -> Vector3<f64> {
        self.position.cross(&self.axis) + self.torque_per_thrust()
    }
}

/// The validated vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Robot name from the URDF.
    pub name: String,
    /// The file it was loaded from (for messages).
    pub source: PathBuf,
    /// `bodies[0]` is the base, `bodies[j + 1]` the child of `joints[j]`.
    pub bodies: Vec<Body>,
    /// The arm joints, a tree numbered depth first from the base; `joints[j]` connects
    /// `bodies[joints[j].parent]` to `bodies[j + 1]`.
    pub joints: Vec<ArmJoint>,
    /// Sorted by index 1..n_r, n_r ≥ 4.
    pub rotors: Vec<Rotor>,
}

/// Standard gravity (m/s²), the default for every plant and model.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Composite mass properties of the whole vehicle, in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompositeMass {
    /// Total mass (kg).
    pub mass: f64,
    /// Centre of mass in the base frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the composite centre of mass, base axes (kg·m²).
    pub inertia: Matrix3<f64>,
}

impl Vehicle {
    /// Number of arm joints n.
    pub fn n_joints(&self) -> usize {
        self.joints.len()
    }

    /// Number of rotors n_r.
    pub fn n_rotors(&self) -> usize {
        self.rotors.len()
    }

    /// The state and input layout: x = [ξ; ξ̇] with ξ = [p; Φ; q], F = [T₁ … T_{n_r}, τ₁ … τ_n].
    pub fn layout(&self) -> state::StateLayout {
        let prismatic = self
            .joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.kind == JointKind::Prismatic)
            .fold(0u64, |mask, (i, _)| mask | 1 << i);
        state::StateLayout::new(self.n_rotors(), self.n_joints()).with_prismatic(prismatic)
    }

    /// The base body, `bodies[0]`.
    pub fn base(&self) -> &Body {
        &self.bodies[0]
    }

    /// kg: sum of every body's mass.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertial.mass).sum()
    }

    /// Poses of every body frame in the base frame at joint coordinates `q` (forward
    /// kinematics): X_0 = I, X_{j+1} = X_parent(j) · T_j(q_j), T_j being [`ArmJoint::transform`].
    ///
    /// # Panics
    /// If `q.len()` differs from the number of joints (a programming error, not user input).
    pub fn body_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.n_joints(), "one coordinate per joint");
        let mut poses = Vec::with_capacity(self.bodies.len());
        poses.push(Isometry3::identity());
        for (joint, &qj) in self.joints.iter().zip(q) {
            let x = poses[joint.parent] * joint.transform(qj);
            poses.push(x);
        }
        poses
    }

    /// Whether any joint is prismatic.
    pub fn has_prismatic_joint(&self) -> bool {
        self.joints.iter().any(|j| j.kind == JointKind::Prismatic)
    }

    /// Whether the arm is one serial chain (every joint hangs from the previous one's child).
    pub fn is_serial(&self) -> bool {
        self.joints
            .iter()
            .enumerate()
            .all(|(j, joint)| joint.parent == j)
    }

    /// Total mass, centre of mass and inertia about it (base frame) at joint angles `q`:
    /// I = Σ R_k I_k R_kᵀ + m_k (|d_k|² 1 − d_k d_kᵀ), d_k = c_k − c.
    pub fn composite_mass(&self, q: &[f64]) -> CompositeMass {
        let poses = self.body_poses(q);
        let mass = self.total_mass();
        let coms: Vec<Vector3<f64>> = poses
            .iter()
            .zip(&self.bodies)
            .map(|(x, b)| x.transform_point(&b.inertial.com.into()).coords)
            .collect();
        let com = coms
            .iter()
            .zip(&self.bodies)
            .map(|(c, b)| c * b.inertial.mass)
            .sum::<Vector3<f64>>()
            / mass;
        let mut inertia = Matrix3::zeros();
        for ((x, b), c) in poses.iter().zip(&self.bodies).zip(&coms) {
            let r = x.rotation.to_rotation_matrix();
            let d = c - com;
            inertia += r.matrix() * b.inertial.inertia * r.matrix().transpose()
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.inertial.mass;
        }
        CompositeMass { mass, com, inertia }
    }

    /// Hover thrust per rotor (N) when the whole weight is shared equally: m g / n_r.
    pub fn hover_thrust_per_rotor(&self, gravity: f64) -> f64 {
        self.total_mass() * gravity / self.n_rotors() as f64
    }
}

/// Rotation from URDF roll-pitch-yaw (fixed axes X, Y, Z): R = Rz(y) Ry(p) Rx(r).
pub fn rotation_from_rpy(rpy: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

/// World poses of every body frame at state x (base, then links).
pub fn world_poses(vehicle: &Vehicle, x: &[f64]) -> Vec<nalgebra::Isometry3<f64>> {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    let layout = vehicle.layout();
    let [phi, theta] = layout.tilt().map(|i| x[i]);
    let r = crate::math::rotation::rotation_zyx(phi, theta, x[layout.yaw()]);
    let p = layout.position();
    let base = Isometry3::from_parts(
        Translation3::from(Vector3::new(x[p.start], x[p.start + 1], x[p.start + 2])),
        UnitQuaternion::from_matrix(&r),
    );
    vehicle
        .body_poses(&x[layout.joints()])
        .into_iter()
        .map(|p| base * p)
        .collect()
}
