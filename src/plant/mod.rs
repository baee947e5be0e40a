//! The ground-truth engine plant: the vehicle as a rapier3d-f64 reduced-coordinate multibody.
//! The only module that touches rapier (and its glam types).
//!
//! Every engine default that changes the physics is neutralized here:
//! - the multibody's default joint damping (0.1 on every free angular DOF, the base's included)
//!   is set to zero, and armature and joint friction are zero;
//! - gravity is set along −Z explicitly (rapier's default is −Y);
//! - sleeping is disabled; no colliders are created, so there are no contacts, self-contacts or
//!   CCD, and no collider mass is added;
//! - user forces are reset before every step (rapier keeps them otherwise);
//! - mass properties are applied by a zero-length step at construction (before it, rapier's
//!   Jacobians put every CoM at its link origin);
//! - the plant vehicle's joint position limits are the arm's hard stops: rapier's multibody
//!   joint limits (an inelastic one-sided velocity constraint with its default, effectively
//!   rigid, position correction), active only once a joint reaches its limit, and every
//!   contact with a stop is logged ([`LimitContact`]).
//!
//! The root rigid body sits at the base centre of mass (rapier integrates a free root's
//! position with its CoM velocity); [`EnginePlant::state`] converts back to the base frame.
//! Inputs F = [T₁ … T_{n_r}, τ₁ … τ_n] are held over a step: thrust T_i along the rotor axis at the
//! rotor position, its reaction torque σ_i c T_i about the axis, and each joint torque as
//! +τ z on the child and −τ z on the parent.

use crate::math::rotation::{euler_rate_matrix, euler_zyx_from_matrix, rotation_zyx, unwrap_near};
use crate::vehicle::state::StateLayout;
use crate::vehicle::{JointKind, Vehicle, STANDARD_GRAVITY};
use nalgebra::{DMatrix, Matrix3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::prelude::*;

pub mod actuated;
pub mod effects;

/// The base's motion in the world frame, read from the engine.
#[derive(Clone, Copy, Debug)]
pub struct BaseKinematics {
    /// Base origin (m).
    pub position: Vector3<f64>,
    /// Base frame → world.
    pub rotation: Matrix3<f64>,
    /// Velocity of the base origin (m/s).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// The base CoM in the base frame (m).
    pub com_offset: Vector3<f64>,
}

/// Step size, substeps and gravity of the engine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantConfig {
    /// Engine step (s).
    pub dt: f64,
    /// rapier substeps per step (`num_solver_iterations`).
    pub substeps: usize,
    /// Gravity along −Z (m/s²).
    pub gravity: f64,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            substeps: 1,
            gravity: STANDARD_GRAVITY,
        }
    }
}

/// Errors of the engine plant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The configured engine step is not positive and finite.
    #[error("engine step {dt} s must be positive and finite")]
    BadStep {
        /// s: the configured step.
        dt: f64,
    },
    /// The configured substeps are zero.
    #[error("engine substeps must be at least 1")]
    BadSubsteps,
    /// A slice has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The length given.
        got: usize,
        /// The length the plant needs.
        expected: usize,
    },
    /// An argument has a non-finite entry.
    #[error("{what} entry {index} is not finite")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// The entry's index.
        index: usize,
    },
    /// The engine's generalized velocity became non-finite after a step.
    #[error("the engine state became non-finite at t = {time:.6} s")]
    Diverged {
        /// s: simulated time at the end of the failing step.
        time: f64,
    },
    /// The engine rejected a multibody joint while the plant was built.
    #[error("the engine could not build the multibody joint '{joint}'")]
    Build {
        /// The joint's name.
        joint: String,
    },
}

/// World-frame mass and motion of one engine link, read through the engine's own kinematics.
#[derive(Clone, Copy, Debug)]
pub struct LinkState {
    /// kg: the link's mass.
    pub mass: f64,
    /// CoM position (world).
    pub com: Vector3<f64>,
    /// Link frame orientation (world).
    pub rotation: Matrix3<f64>,
    /// Inertia about the CoM, world axes.
    pub inertia: Matrix3<f64>,
    /// CoM velocity (world).
    pub velocity: Vector3<f64>,
    /// Angular velocity (world).
    pub angular_velocity: Vector3<f64>,
}

/// One contact of a joint with its hard stop: from the step it reached its limit to the step
/// it left it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LimitContact {
    /// The joint's index in the arm and its name.
    pub joint: usize,
    /// The joint's name.
    pub name: String,
    /// "lower" or "upper".
    pub side: &'static str,
    /// rad: the limit.
    pub limit: f64,
    /// s: the contact's start (the end of the step that reached the limit) and end (the end
    /// of the last step at it; the run's end for a contact still held).
    pub start: f64,
    /// s: the contact's end (the end of the last step at it; the run's end for a contact
    /// still held).
    pub end: f64,
    /// rad: the farthest the joint went past its limit.
    pub overshoot: f64,
    /// rad/s: the joint's speed towards the stop at the start of the step that reached it.
    pub impact_speed: f64,
    /// s: the time spent at the stop (the steps at it).
    pub duration: f64,
}

/// Per joint: its limits and the contact under way, if any.
#[derive(Clone, Debug)]
struct StopState {
    name: String,
    lower: f64,
    upper: f64,
    open: Option<LimitContact>,
}

/// rad: a joint this close to its limit is at its stop (rapier enables the stop's constraint
/// once the joint is past it and pushes it back to within round-off of it).
const AT_LIMIT: f64 = 1e-9;

struct RotorForce {
    position: Vector3<f64>,
    axis: Vector3<f64>,
    torque_per_thrust: Vector3<f64>,
}

/// The rapier multibody plant.
pub struct EnginePlant {
    world: PhysicsWorld,
    layout: StateLayout,
    config: PlantConfig,
    /// Rigid bodies: base first, then links in joint order.
    bodies: Vec<RigidBodyHandle>,
    multibody: MultibodyIndex,
    /// Assembly index of each arm joint's DOF in the generalized velocity.
    joint_dofs: Vec<usize>,
    /// Joint axis in each parent's rapier frame.
    joint_axes_parent: Vec<Vector3<f64>>,
    /// Each joint's parent body (0 the base) and whether it slides (its input a force).
    joint_parents: Vec<usize>,
    joint_prismatic: Vec<bool>,
    rotors: Vec<RotorForce>,
    /// Base CoM in the base frame.
    base_com: Vector3<f64>,
    time: f64,
    last_yaw: f64,
    /// Extra world-frame force and torque on the base (e.g. a gust), held until changed.
    external_wrench: (Vector3<f64>, Vector3<f64>),
    /// World-frame acceleration of the base origin over the last step (none before one).
    base_acceleration: Option<Vector3<f64>>,
    /// The joints' hard stops and the contacts with them so far.
    stops: Vec<StopState>,
    contacts: Vec<LimitContact>,
    /// Scratch: the joints' rates before a step (their impact speeds).
    rates_before: Vec<f64>,
}

fn v(x: &Vector3<f64>) -> DVec3 {
    DVec3::new(x.x, x.y, x.z)
}
fn nv(x: DVec3) -> Vector3<f64> {
    Vector3::new(x.x, x.y, x.z)
}
fn q(r: &UnitQuaternion<f64>) -> DQuat {
    DQuat::from_xyzw(r.i, r.j, r.k, r.w)
}
fn sdp(m: &rapier3d_f64::parry::utils::SdpMatrix3<f64>) -> Matrix3<f64> {
    Matrix3::new(
        m.m11, m.m12, m.m13, m.m12, m.m22, m.m23, m.m13, m.m23, m.m33,
    )
}
fn pose(t: &Vector3<f64>, r: &UnitQuaternion<f64>) -> Pose {
    Pose::from_parts(v(t), q(r))
}

/// Rotation taking +X to the unit vector `axis` (rapier revolute joints turn about their X).
fn align_x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = −X: a half turn about Z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Mass properties exactly as in the vehicle: principal moments and frame from the tensor.
fn mass_properties(com: &Vector3<f64>, mass: f64, inertia: &Matrix3<f64>) -> MassProperties {
    let eig = inertia.symmetric_eigen();
    let mut frame = eig.eigenvectors;
    let mut moments = eig.eigenvalues;
    if frame.determinant() < 0.0 {
        frame.swap_columns(1, 2);
        moments.swap_rows(1, 2);
    }
    let rot = UnitQuaternion::from_matrix(&frame);
    MassProperties::with_principal_inertia_frame(
        v(com),
        mass,
        DVec3::new(moments[0], moments[1], moments[2]),
        q(&rot),
    )
}

impl EnginePlant {
    /// Builds the multibody from the vehicle, at rest at the origin with q = 0.
    pub fn new(vehicle: &Vehicle, config: PlantConfig) -> Result<Self, PlantError> {
        Self::build(vehicle, config, false)
    }

    /// Planted defect for regression tests: the same plant with rapier's default multibody
    /// damping left on. Never use it as a plant.
    #[doc(hidden)]
    pub fn new_with_default_damping_for_tests(
        vehicle: &Vehicle,
        config: PlantConfig,
    ) -> Result<Self, PlantError> {
        Self::build(vehicle, config, true)
    }

    fn build(
        vehicle: &Vehicle,
        config: PlantConfig,
        keep_default_damping: bool,
    ) -> Result<Self, PlantError> {
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(PlantError::BadStep { dt: config.dt });
        }
        if config.substeps == 0 {
            return Err(PlantError::BadSubsteps);
        }
        let mut world = PhysicsWorld::new();
        world.gravity = DVec3::new(0.0, 0.0, -config.gravity);
        world.integration_parameters.dt = config.dt;
        world.integration_parameters.num_solver_iterations = config.substeps;

        let base = vehicle.base();
        let base_com = base.inertial.com;
        // Body poses at q = 0 (base frame = world at construction).
        let poses = vehicle.body_poses(&vec![0.0; vehicle.n_joints()]);
        let mut bodies = Vec::new();
        for (k, body) in vehicle.bodies.iter().enumerate() {
            let (frame_t, frame_r, com) = if k == 0 {
                (base_com, UnitQuaternion::identity(), Vector3::zeros())
            } else {
                (
                    poses[k].translation.vector,
                    poses[k].rotation,
                    body.inertial.com,
                )
            };
            let rb = RigidBodyBuilder::dynamic()
                .pose(pose(&frame_t, &frame_r))
                .can_sleep(false)
                .additional_mass_properties(mass_properties(
                    &com,
                    body.inertial.mass,
                    &body.inertial.inertia,
                ))
                .build();
            bodies.push(world.bodies.insert(rb));
        }
        let mut joint_axes_parent = Vec::new();
        for (j, joint) in vehicle.joints.iter().enumerate() {
            // Parent rapier frame relative to the parent URDF frame: the base's is shifted to its CoM.
            let parent_shift = if joint.parent == 0 {
                -base_com
            } else {
                Vector3::zeros()
            };
            let align = align_x_to(&joint.axis);
            let frame1_t = parent_shift + joint.origin.translation.vector;
            let frame1_r = joint.origin.rotation * align;
            // The joint's free axis is the aligned frame's X: AngX turns, LinX slides.
            let (mask, free) = match joint.kind {
                JointKind::Revolute => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
            };
            let mut builder = GenericJointBuilder::new(mask)
                .local_frame1(pose(&frame1_t, &frame1_r))
                .local_frame2(pose(&Vector3::zeros(), &align));
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            if lo.is_finite() && hi.is_finite() {
                builder = builder.limits(free, [lo, hi]);
            }
            let data = builder.build();
            world
                .multibody_joints
                .insert(bodies[joint.parent], bodies[j + 1], data, true)
                .ok_or_else(|| PlantError::Build {
                    joint: joint.name.clone(),
                })?;
            joint_axes_parent.push(joint.origin.rotation * joint.axis);
        }
        let rotors = vehicle
            .rotors
            .iter()
            .map(|r| RotorForce {
                position: r.position,
                axis: r.axis,
                torque_per_thrust: r.torque_per_thrust(),
            })
            .collect();

        let multibody = match world.multibody_joints.rigid_body_link(bodies[0]) {
            Some(link) => link.multibody,
            None => {
                // No arm: make the base a one-link multibody so that it integrates the same way.
                return Err(PlantError::Build {
                    joint: "(an arm with no joints is not supported by the engine plant)".into(),
                });
            }
        };
        let mut plant = Self {
            world,
            layout: vehicle.layout(),
            config,
            bodies,
            multibody,
            joint_dofs: Vec::new(),
            joint_axes_parent,
            joint_parents: vehicle.joints.iter().map(|j| j.parent).collect(),
            joint_prismatic: vehicle
                .joints
                .iter()
                .map(|j| j.kind == JointKind::Prismatic)
                .collect(),
            rotors,
            base_com,
            time: 0.0,
            last_yaw: 0.0,
            external_wrench: (Vector3::zeros(), Vector3::zeros()),
            base_acceleration: None,
            stops: vehicle
                .joints
                .iter()
                .map(|j| StopState {
                    name: j.name.clone(),
                    lower: j.limits.lower,
                    upper: j.limits.upper,
                    open: None,
                })
                .collect(),
            contacts: Vec::new(),
            rates_before: vec![0.0; vehicle.n_joints()],
        };
        {
            let mb = plant.multibody_mut();
            if !keep_default_damping {
                mb.damping_mut().fill(0.0);
            }
            mb.armature_mut().fill(0.0);
            mb.frictions_mut().fill(0.0);
        }
        // Apply the mass properties (a zero-length step only applies user changes).
        plant.zero_length_step();
        let joint_dofs = (1..plant.bodies.len())
            .map(|k| {
                let link_id = plant
                    .world
                    .multibody_joints
                    .rigid_body_link(plant.bodies[k])
                    .map(|l| l.id)
                    .unwrap_or(0);
                plant
                    .multibody()
                    .link(link_id)
                    .map(|l| l.assembly_id())
                    .unwrap_or(0)
            })
            .collect();
        plant.joint_dofs = joint_dofs;
        Ok(plant)
    }

    fn multibody(&self) -> &Multibody {
        self.world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("the plant's multibody exists for its lifetime")
    }

    fn multibody_mut(&mut self) -> &mut Multibody {
        self.world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("the plant's multibody exists for its lifetime")
    }

    fn zero_length_step(&mut self) {
        let dt = self.world.integration_parameters.dt;
        self.world.integration_parameters.dt = 0.0;
        self.world.step();
        self.world.integration_parameters.dt = dt;
        self.refresh_kinematics();
    }

    /// Re-runs the engine's forward kinematics so poses and Jacobians match the coordinates.
    fn refresh_kinematics(&mut self) {
        let mb_index = self.multibody;
        let world = &mut self.world;
        if let Some(mb) = world.multibody_joints.get_multibody_mut(mb_index) {
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
    }

    /// The state layout of the plant's vehicle.
    pub fn layout(&self) -> StateLayout {
        self.layout
    }

    /// The step, substeps and gravity the plant was built with.
    pub fn config(&self) -> PlantConfig {
        self.config
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the state x = [p, Φ, q, ṗ, Φ̇, q̇] (paper coordinates, SI, radians).
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), PlantError> {
        let l = self.layout;
        check(x, l.nx(), "state")?;
        let r = rotation_zyx(x[l.roll()], x[l.pitch()], x[l.yaw()]);
        let rot = UnitQuaternion::from_matrix(&r);
        let p = Vector3::from_column_slice(&x[l.position()]);
        let root_t = p + r * self.base_com;
        let base = self.bodies[0];
        self.world.bodies[base].set_position(pose(&root_t, &rot), true);
        // Joint coordinates by displacement from their current values.
        let ndofs = self.multibody().ndofs();
        let mut disp = vec![0.0; ndofs];
        let current = self.joint_angles();
        for (j, &dof) in self.joint_dofs.iter().enumerate() {
            disp[dof] = x[l.joint(j)] - current[j];
        }
        let joint_dofs = self.joint_dofs.clone();
        let omega = euler_rate_matrix(x[l.pitch()], x[l.yaw()])
            * Vector3::from_column_slice(&x[l.attitude_rate()]);
        let v_origin = Vector3::from_column_slice(&x[l.linear_velocity()]);
        let v_com = v_origin + omega.cross(&(r * self.base_com));
        {
            let mb = self.multibody_mut();
            // The root's displacement is zero: its pose is read from the rigid body.
            mb.apply_displacements(&disp);
            let mut vel = mb.generalized_velocity_mut();
            for i in 0..3 {
                vel[i] = v_com[i];
                vel[3 + i] = omega[i];
            }
            for (j, &dof) in joint_dofs.iter().enumerate() {
                vel[dof] = x[l.rate_of(l.joint(j))];
            }
        }
        self.refresh_kinematics();
        self.last_yaw = x[l.yaw()];
        self.base_acceleration = None;
        self.contacts.clear();
        for stop in &mut self.stops {
            stop.open = None;
        }
        Ok(())
    }

    /// World-frame velocity of the base origin, v_com − ω × (R c_b), for base rotation `rot`.
    fn base_origin_velocity(&self, rot: &Matrix3<f64>) -> Vector3<f64> {
        let vel = self.multibody().generalized_velocity();
        let v_com = Vector3::new(vel[0], vel[1], vel[2]);
        let omega = Vector3::new(vel[3], vel[4], vel[5]);
        v_com - omega.cross(&(rot * self.base_com))
    }

    fn base_rotation(&self) -> Matrix3<f64> {
        let rq = self.world.bodies[self.bodies[0]].rotation();
        let rot =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(rq.w, rq.x, rq.y, rq.z));
        *rot.to_rotation_matrix().matrix()
    }

    /// The base's position, orientation and velocities (world frame).
    pub fn base_kinematics(&self) -> BaseKinematics {
        let rotation = self.base_rotation();
        let root = nv(self.world.bodies[self.bodies[0]].translation());
        let vel = self.multibody().generalized_velocity();
        let omega = Vector3::new(vel[3], vel[4], vel[5]);
        BaseKinematics {
            position: root - rotation * self.base_com,
            rotation,
            velocity: self.base_origin_velocity(&rotation),
            angular_velocity: omega,
            com_offset: self.base_com,
        }
    }

    /// Joint friction by the engine's own machinery: per joint, a viscous damping
    /// coefficient (N·m·s/rad, the multibody's implicit per-DOF damping) and a Coulomb limit
    /// (N·m, its dry-friction constraint, MuJoCo's `frictionloss`). Missing entries are zero.
    pub fn set_joint_friction(&mut self, viscous: &[f64], coulomb: &[f64]) {
        let dofs = self.joint_dofs.clone();
        let mb = self.multibody_mut();
        for (j, &dof) in dofs.iter().enumerate() {
            mb.damping_mut()[dof] = viscous.get(j).copied().unwrap_or(0.0);
            mb.frictions_mut()[dof] = coulomb.get(j).copied().unwrap_or(0.0);
        }
    }

    /// World-frame acceleration of the base origin over the last step (m/s²): the engine's
    /// own velocity change divided by the step, what an accelerometer at the base origin
    /// responds to (with gravity). None before the first step after a [`Self::set_state`].
    pub fn base_acceleration(&self) -> Option<[f64; 3]> {
        self.base_acceleration.map(|a| [a.x, a.y, a.z])
    }

    fn joint_angles(&self) -> Vec<f64> {
        (0..self.joint_parents.len())
            .map(|j| self.joint_angle(j))
            .collect()
    }

    /// The state in paper coordinates; ψ is unwrapped to stay continuous between calls.
    pub fn state(&mut self) -> Vec<f64> {
        let l = self.layout;
        let mut x = vec![0.0; l.nx()];
        let rb = &self.world.bodies[self.bodies[0]];
        let rq = rb.rotation();
        let rot =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(rq.w, rq.x, rq.y, rq.z));
        let r = *rot.to_rotation_matrix().matrix();
        let root = nv(rb.translation());
        let p = root - r * self.base_com;
        let mut euler = euler_zyx_from_matrix(&r);
        euler[2] = unwrap_near(euler[2], self.last_yaw);
        self.last_yaw = euler[2];
        x[l.position()].copy_from_slice(p.as_slice());
        x[l.attitude()].copy_from_slice(&euler);
        let q = self.joint_angles();
        x[l.joints()].copy_from_slice(&q);
        let mb = self.multibody();
        let vel = mb.generalized_velocity();
        let v_com = Vector3::new(vel[0], vel[1], vel[2]);
        let omega = Vector3::new(vel[3], vel[4], vel[5]);
        let v_origin = v_com - omega.cross(&(r * self.base_com));
        let t = euler_rate_matrix(euler[1], euler[2]);
        let euler_rates = t
            .try_inverse()
            .map(|ti| ti * omega)
            .unwrap_or_else(|| Vector3::repeat(f64::NAN));
        x[l.linear_velocity()].copy_from_slice(v_origin.as_slice());
        x[l.attitude_rate()].copy_from_slice(euler_rates.as_slice());
        for (j, &dof) in self.joint_dofs.iter().enumerate() {
            x[l.rate_of(l.joint(j))] = vel[dof];
        }
        x
    }

    /// An extra world-frame force (N, at the base CoM) and torque (N·m) on the base, held until
    /// changed.
    pub fn set_external_wrench(&mut self, force: Vector3<f64>, torque: Vector3<f64>) {
        self.external_wrench = (force, torque);
    }

    /// Advances one engine step with the inputs held: F = [T₁ … T_{n_r}, τ₁ … τ_n].
    pub fn step(&mut self, inputs: &[f64]) -> Result<(), PlantError> {
        check(inputs, self.layout.nu(), "input")?;
        for &h in &self.bodies {
            let rb = &mut self.world.bodies[h];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        // Rotors on the base.
        let base_h = self.bodies[0];
        let (rot, root) = {
            let rb = &self.world.bodies[base_h];
            let rq = rb.rotation();
            let rot =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(rq.w, rq.x, rq.y, rq.z));
            (*rot.to_rotation_matrix().matrix(), nv(rb.translation()))
        };
        let origin = root - rot * self.base_com;
        let mut force = self.external_wrench.0;
        let mut torque = self.external_wrench.1;
        let com = root;
        for (r, &thrust) in self.rotors.iter().zip(inputs) {
            let f = rot * r.axis * thrust;
            let point = origin + rot * r.position;
            force += f;
            torque += (point - com).cross(&f) + rot * r.torque_per_thrust * thrust;
        }
        {
            let rb = &mut self.world.bodies[base_h];
            rb.add_force(v(&force), true);
            rb.add_torque(v(&torque), true);
        }
        // Joint inputs: a torque +τ z on the child and −τ z on the parent, or for a slider a
        // force +τ z on the child and −τ z on the parent, both at the child's frame origin
        // (one line of action, so that the pair has no moment).
        for (j, &tau) in inputs[self.layout.n_rotors..].iter().enumerate() {
            let parent = self.bodies[self.joint_parents[j]];
            let child = self.bodies[j + 1];
            let pr = self.world.bodies[parent].rotation();
            let prot =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(pr.w, pr.x, pr.y, pr.z));
            let z = prot * self.joint_axes_parent[j];
            if self.joint_prismatic[j] {
                let point = self.world.bodies[child].translation();
                self.world.bodies[child].add_force_at_point(v(&(z * tau)), point, true);
                self.world.bodies[parent].add_force_at_point(v(&(-z * tau)), point, true);
            } else {
                self.world.bodies[child].add_torque(v(&(z * tau)), true);
                self.world.bodies[parent].add_torque(v(&(-z * tau)), true);
            }
        }
        let v_before = self.base_origin_velocity(&rot);
        {
            let mb = self
                .world
                .multibody_joints
                .get_multibody(self.multibody)
                .expect("the plant's multibody exists for its lifetime");
            let vel = mb.generalized_velocity();
            for (r, &dof) in self.rates_before.iter_mut().zip(&self.joint_dofs) {
                *r = vel[dof];
            }
        }
        self.world.step();
        self.time += self.config.dt;
        let mb = self.multibody();
        if mb.generalized_velocity().iter().any(|x| !x.is_finite()) {
            return Err(PlantError::Diverged { time: self.time });
        }
        self.log_stops();
        let rot_after = self.base_rotation();
        self.base_acceleration =
            Some((self.base_origin_velocity(&rot_after) - v_before) / self.config.dt);
        Ok(())
    }

    /// Updates the contacts with the joints' stops after a step (no allocation unless a
    /// contact starts).
    fn log_stops(&mut self) {
        let (time, dt) = (self.time, self.config.dt);
        for j in 0..self.stops.len() {
            let q = self.joint_angle(j);
            let stop = &mut self.stops[j];
            let (side, limit, past) = if q >= stop.upper - AT_LIMIT {
                ("upper", stop.upper, q - stop.upper)
            } else if q <= stop.lower + AT_LIMIT {
                ("lower", stop.lower, stop.lower - q)
            } else {
                if let Some(done) = stop.open.take() {
                    self.contacts.push(done);
                }
                continue;
            };
            match &mut stop.open {
                Some(c) if c.side == side => {
                    c.end = time;
                    c.duration += dt;
                    c.overshoot = c.overshoot.max(past);
                }
                open => {
                    if let Some(done) = open.take() {
                        self.contacts.push(done);
                    }
                    let towards = if side == "upper" { 1.0 } else { -1.0 };
                    *open = Some(LimitContact {
                        joint: j,
                        name: stop.name.clone(),
                        side,
                        limit,
                        start: time,
                        end: time,
                        overshoot: past.max(0.0),
                        impact_speed: (towards * self.rates_before[j]).max(0.0),
                        duration: dt,
                    });
                }
            }
        }
    }

    /// Joint `j`'s coordinate (rad, or m for a slider), from the multibody's coordinates
    /// (rapier's are [linear X, Y, Z, angular X, Y, Z]; the free axis is X).
    fn joint_angle(&self, j: usize) -> f64 {
        let id = self
            .world
            .multibody_joints
            .rigid_body_link(self.bodies[j + 1])
            .map(|l| l.id)
            .unwrap_or(0);
        let coordinate = if self.joint_prismatic[j] { 0 } else { 3 };
        self.multibody()
            .link(id)
            .map(|l| l.joint().coords()[coordinate])
            .unwrap_or(f64::NAN)
    }

    /// Every contact of a joint with its stop so far, the one under way included (its end
    /// is the last step at the stop).
    pub fn limit_contacts(&self) -> Vec<LimitContact> {
        let mut all = self.contacts.clone();
        all.extend(self.stops.iter().filter_map(|s| s.open.clone()));
        all.sort_by(|a, b| a.start.total_cmp(&b.start).then(a.joint.cmp(&b.joint)));
        all
    }

    /// Mass, pose and motion of every link (base first) from the engine's own forward
    /// kinematics and body Jacobians at the current coordinates.
    pub fn link_states(&mut self) -> Vec<LinkState> {
        self.refresh_kinematics();
        let mb = self.multibody();
        let vel = mb.generalized_velocity().into_owned();
        self.bodies
            .iter()
            .map(|&h| {
                let rb = &self.world.bodies[h];
                let id = self
                    .world
                    .multibody_joints
                    .rigid_body_link(h)
                    .map(|l| l.id)
                    .unwrap_or(0);
                let twist = mb.body_jacobian(id) * &vel;
                let rq = rb.rotation();
                let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    rq.w, rq.x, rq.y, rq.z,
                ));
                let mp = rb.mass_properties();
                LinkState {
                    mass: rb.mass(),
                    com: nv(mp.world_com),
                    rotation: *rot.to_rotation_matrix().matrix(),
                    inertia: sdp(&mp.effective_angular_inertia()),
                    velocity: Vector3::new(twist[0], twist[1], twist[2]),
                    angular_velocity: Vector3::new(twist[3], twist[4], twist[5]),
                }
            })
            .collect()
    }

    /// The engine's generalized mass matrix in its own coordinates
    /// ([v_com, ω, q̇] of the root, then the joints): Σ J_kᵀ M_k J_k.
    pub fn engine_mass_matrix(&mut self) -> DMatrix<f64> {
        let links = self.link_states();
        let mb = self.multibody();
        let n = mb.ndofs();
        let mut m = DMatrix::zeros(n, n);
        for (k, &h) in self.bodies.iter().enumerate() {
            let id = self
                .world
                .multibody_joints
                .rigid_body_link(h)
                .map(|l| l.id)
                .unwrap_or(0);
            let j = mb.body_jacobian(id);
            let mut mk = DMatrix::zeros(6, 6);
            for i in 0..3 {
                mk[(i, i)] = links[k].mass;
            }
            mk.view_mut((3, 3), (3, 3)).copy_from(&links[k].inertia);
            m += j.transpose() * mk * j;
        }
        m
    }

    /// G(x) with ν = G ξ̇: the engine's generalized velocity ν = [v_com,root; ω; q̇] (world
    /// axes) from the paper's ξ̇ = [ṗ; Φ̇; q̇]: v_com = ṗ − [R c_b]× T Φ̇, ω = T Φ̇.
    /// The model's B(ξ) must equal Gᵀ M_engine G.
    pub fn paper_velocity_map(&self, x: &[f64]) -> DMatrix<f64> {
        let l = self.layout;
        let nq = l.nq();
        let ndofs = 6 + self.joint_dofs.len();
        let r = rotation_zyx(x[l.roll()], x[l.pitch()], x[l.yaw()]);
        let t = euler_rate_matrix(x[l.pitch()], x[l.yaw()]);
        // Columns: the paper's coordinates; rows: the engine's [v_com; ω; q̇].
        let (p0, a0) = (l.position().start, l.attitude().start);
        let arm = (r * self.base_com).cross_matrix();
        let mut g = DMatrix::zeros(ndofs, nq);
        g.view_mut((0, p0), (3, 3)).fill_with_identity();
        g.view_mut((0, a0), (3, 3)).copy_from(&(-arm * t));
        g.view_mut((3, a0), (3, 3)).copy_from(&t);
        for (j, &dof) in self.joint_dofs.iter().enumerate() {
            g[(dof, l.joint(j))] = 1.0;
        }
        g
    }

    /// The engine's mass matrix at state x mapped to the paper's coordinates, Gᵀ M G.
    pub fn mass_matrix_in_paper_coordinates(
        &mut self,
        x: &[f64],
    ) -> Result<DMatrix<f64>, PlantError> {
        self.set_state(x)?;
        let m = self.engine_mass_matrix();
        let g = self.paper_velocity_map(x);
        Ok(g.transpose() * m * g)
    }

    /// Index of each arm joint in the engine's generalized coordinates.
    pub fn joint_dofs(&self) -> &[usize] {
        &self.joint_dofs
    }
}

fn check(values: &[f64], expected: usize, what: &'static str) -> Result<(), PlantError> {
    if values.len() != expected {
        return Err(PlantError::Dimension {
            what,
            got: values.len(),
            expected,
        });
    }
    if let Some(index) = values.iter().position(|x| !x.is_finite()) {
        return Err(PlantError::NonFinite { what, index });
    }
    Ok(())
}
