//! The analytic Euler–Lagrange model of paper section 2, for any number n of arm joints.
//!
//! B(ξ) ξ̈ + C(ξ, ξ̇) ξ̇ + g(ξ) = u,  u = R̄ N F  (paper eqs. 26–28)
//!
//! It is built from the same [`Vehicle`] as the engine plant, and is generic over the scalar
//! (\[`Scalar`\]) so that exact derivatives come from automatic differentiation. The model is
//! immutable; [`ModelData`] is the scratch space of one evaluation (no allocation per call).
//!
//! Derivation (not transcription): every body k (base, links) has world-frame CoM velocity
//! v_k = J_v,k ξ̇ and angular velocity ω_k = J_ω,k ξ̇, built by the recursion in
//! [`Model::kinematics`]. Then
//! - B = Σ_k m_k J_v,kᵀ J_v,k + J_ω,kᵀ I_k^w J_ω,k (eqs. 15–21 in one line, I_k^w = R_k I_k R_kᵀ;
//!   erratum: eqs. 14 and 17 print R_l H R_l without the transpose on the right factor);
//! - C ξ̇ = Σ_k m_k J_v,kᵀ J̇_v,k ξ̇ + J_ω,kᵀ (I_k^w J̇_ω,k ξ̇ + ω_k × I_k^w ω_k), which equals the
//!   Christoffel form Σ Γ_ijk ξ̇_j ξ̇_k ([`christoffel`] builds the matrix and tests compare);
//! - g = ∂U/∂ξ with U = Σ_k m_k g e₃ᵀ c_k (Z up). Erratum: eqs. 23–25 print U = −m g e₃ᵀ p,
//!   the wrong sign for gravity along −Z;
//! - u = Σ_rotors J_v(point)ᵀ f_i + J_ω,0ᵀ τ_i + [0; τ_arm], which is R̄ N F with
//!   R̄ = diag(R_b, Qᵀ, I) because J_v(point) = [I, −[R r_i]× T, ·] and J_ω,0 = [0, T, 0]. The
//!   Ω matrix of eq. (28) is derived from the rotor positions and spins, not typed in.

pub mod integrate;

mod block_solve;
pub mod christoffel;
pub mod jacobian;
pub mod regressor;
pub mod terms;

use crate::math::rotation::{
    axis_angle_from, congruence3, cross, euler_rate_axes_from, lift, lift3, mat_vec, mul3,
    mul3_const, rotation_zyx_as_printed, rotation_zyx_from,
};
use crate::math::scalar::sin_cos;
use crate::math::scalar::{c, Real};
use crate::vehicle::state::StateLayout;
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, Matrix3, Vector3};
use std::ops::Range;

/// Why a model evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The mass matrix's factorization failed: B(ξ) is not positive definite.
    #[error("the mass matrix B(ξ) is not positive definite at pivot {pivot} (θ = {theta:.6} rad; the ZYX Euler angles are singular at θ = ±π/2)")]
    SingularMassMatrix {
        /// The pivot where the factorization failed.
        pivot: usize,
        /// rad: the pitch θ at the state.
        theta: f64,
    },
    /// A point payload names a body the model does not have.
    #[error("the point payload is carried by body {body}, but the model has {bodies} bodies (0 the base)")]
    PayloadBody {
        /// The body the payload names.
        body: usize,
        /// The model's number of bodies.
        bodies: usize,
    },
    /// A slice has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The length given.
        got: usize,
        /// The length the model needs.
        expected: usize,
    },
}

#[derive(Clone, Debug)]
struct BodyParams {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

#[derive(Clone, Debug)]
struct JointParams {
    /// The body it hangs from (0 the base), less than its child's index.
    parent: usize,
    /// A slider: q is a length along the axis, the child keeps the joint frame's orientation.
    prismatic: bool,
    translation: Vector3<f64>,
    rotation: Matrix3<f64>,
    axis: Vector3<f64>,
    /// [a]ₓ and [a]ₓ² of the axis (Rodrigues' formula, precomputed).
    axis_cross: Matrix3<f64>,
    axis_cross2: Matrix3<f64>,
}

#[derive(Clone, Debug)]
struct RotorParams {
    position: Vector3<f64>,
    axis: Vector3<f64>,
    /// σ c a: reaction torque per newton, base frame.
    torque_per_thrust: Vector3<f64>,
}

/// Planted defects: deliberate errors a user's model might contain, switched on one at a
/// time by the model-mismatch regression tests to show that the agreement check catches them.
/// All off by default ([`Model::new`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlantedDefects {
    /// R_b exactly as printed in eq. (4), with θ where φ belongs.
    pub printed_rotation: bool,
    /// Link inertia as printed in eqs. (14)/(17): R_b R_l H R_l R_bᵀ (no transpose on R_l).
    pub inertia_without_transpose: bool,
    /// Link rotational inertia H_l left out (point-mass links).
    pub no_link_rotational_inertia: bool,
    /// The Coriolis–centrifugal term C ξ̇ left out.
    pub no_coriolis: bool,
    /// The potential with the printed sign of eqs. (23)–(25) (gravity pulling up).
    pub printed_potential_sign: bool,
}

/// A point mass rigidly carried by one body: a grasped payload, whose mass the caller gives
/// at each evaluation ([`Model::accelerations_forced`]) so that it can be an estimated
/// state. A point mass m at p = o_k + R_k r on body k adds the kinetic energy ½ m |J_p ξ̇|²
/// and the potential m g e₃ᵀ p, hence (derived as the bodies' terms are, with no rotational
/// inertia of its own):
/// B += m J_pᵀ J_p, C ξ̇ += m J_pᵀ J̇_p ξ̇, g += m g J_pᵀ e₃, with J_p = J_v,c + J_ω × (p − c_k)
/// from body k's CoM Jacobians and J̇_p ξ̇ = a_c + α × (p − c_k) + ω × (ω × (p − c_k)) at ξ̈ = 0.
/// Its translation columns are the identity, so B keeps its block form with the translation
/// block (m_total + m) 1₃ and the same structured solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointPayload {
    /// The carrying body: 0 the base, k the k-th link (the body after joint k).
    pub body: usize,
    /// The payload's position in that body's frame (m).
    pub offset: Vector3<f64>,
}

/// What acts on the vehicle beside its inputs: a generalized-force disturbance in component
/// form (see [`Model::add_disturbance`]) and a point payload with its mass, each optional.
///
/// ```
/// use muav_validate::model::{Forcing, PointPayload};
/// use nalgebra::Vector3;
/// let tip = PointPayload { body: 2, offset: Vector3::new(0.0, 0.0, -0.2) };
/// let d = [0.0; 8];
/// let f = Forcing::disturbed(&d[..]).with_payload(&tip, 0.5);
/// assert!(f.disturbance.is_some() && f.payload.is_some());
/// assert!(Forcing::<f64>::NONE.payload.is_none());
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Forcing<'a, T> {
    /// The generalized-force disturbance, nq values.
    pub disturbance: Option<&'a [T]>,
    /// The carried point and its mass (kg).
    pub payload: Option<(&'a PointPayload, T)>,
}

impl<'a, T> Forcing<'a, T> {
    /// Neither: the inputs alone.
    pub const NONE: Self = Self {
        disturbance: None,
        payload: None,
    };

    /// A disturbance in component form.
    pub fn disturbed(disturbance: &'a [T]) -> Self {
        Self {
            disturbance: Some(disturbance),
            payload: None,
        }
    }

    /// The same forcing with the point payload `point` of mass `mass` carried too.
    pub fn with_payload(self, point: &'a PointPayload, mass: T) -> Self {
        Self {
            payload: Some((point, mass)),
            ..self
        }
    }
}

/// The body count the model's evaluation is compiled for with its sizes known (the base and
/// two arm links, the paper's vehicle); any other count but [`SIZED_BODIES_THREE_JOINTS`]
/// runs the same code with them read at run time.
const SIZED_BODIES: usize = 3;

/// The second body count compiled with its sizes known: a three-joint arm (the shipped
/// hexacopter's). Without it f costs it 1.8× the paper vehicle's instructions, with it
/// less (issue 37's target: 1.5×).
const SIZED_BODIES_THREE_JOINTS: usize = 4;

/// The immutable analytic model.
#[derive(Clone, Debug)]
pub struct Model {
    /// A zero generalized velocity, for the f64 evaluations at rest.
    zeros: Vec<f64>,
    defects: PlantedDefects,
    layout: StateLayout,
    gravity: f64,
    bodies: Vec<BodyParams>,
    joints: Vec<JointParams>,
    rotors: Vec<RotorParams>,
    /// kg: Σ m_k (the translation block of B).
    total_mass: f64,
}

/// Scratch space for one model evaluation with scalar `T`. Create once with
/// [`Model::data`], reuse for every call.
#[derive(Clone, Debug)]
pub struct ModelData<T: Real> {
    nq: usize,
    /// Body orientation R_k (link frame → world).
    pub rot: Vec<Matrix3<T>>,
    /// Body frame origin o_k (world).
    pub origin: Vec<Vector3<T>>,
    /// Body CoM c_k (world).
    pub com: Vec<Vector3<T>>,
    /// World inertia about the CoM, I_k^w.
    pub inertia: Vec<Matrix3<T>>,
    /// ω_k, world.
    pub omega: Vec<Vector3<T>>,
    /// v_k of the CoM, world.
    pub v_com: Vec<Vector3<T>>,
    /// J̇_ω,k ξ̇ (angular acceleration at ξ̈ = 0).
    alpha_bias: Vec<Vector3<T>>,
    /// J̇_v,k ξ̇ (CoM acceleration at ξ̈ = 0).
    a_com_bias: Vec<Vector3<T>>,
    /// Columns of J_v,k (CoM), body-major: jv[k * nq + i].
    jv: Vec<Vector3<T>>,
    /// Columns of J_ω,k.
    jw: Vec<Vector3<T>>,
    /// Columns of J_v of every body's frame origin, body-major as `jv` (recursion scratch).
    jv_origin: Vec<Vector3<T>>,
    /// Velocity and bias acceleration (at ξ̈ = 0) of every body's frame origin, world.
    v_origin: Vec<Vector3<T>>,
    a_origin_bias: Vec<Vector3<T>>,
    /// B(ξ).
    pub mass_matrix: DMatrix<T>,
    /// Schur complement of the translation block of B (scratch of the acceleration solve).
    schur: DMatrix<T>,
    /// Columns of J_p of a point payload ([`PointPayload`]; scratch).
    payload_jv: Vec<Vector3<T>>,
}

impl Model {
    /// Builds the model from the validated vehicle; `gravity` in m/s² along −Z.
    pub fn new(vehicle: &Vehicle, gravity: f64) -> Self {
        let bodies: Vec<BodyParams> = vehicle
            .bodies
            .iter()
            .map(|b| BodyParams {
                mass: b.inertial.mass,
                com: b.inertial.com,
                inertia: b.inertial.inertia,
            })
            .collect();
        let joints = vehicle
            .joints
            .iter()
            .map(|j| JointParams {
                parent: j.parent,
                prismatic: j.kind == crate::vehicle::JointKind::Prismatic,
                translation: j.origin.translation.vector,
                rotation: *j.origin.rotation.to_rotation_matrix().matrix(),
                axis: j.axis,
                axis_cross: j.axis.cross_matrix(),
                axis_cross2: j.axis.cross_matrix() * j.axis.cross_matrix(),
            })
            .collect();
        let rotors = vehicle
            .rotors
            .iter()
            .map(|r| RotorParams {
                position: r.position,
                axis: r.axis,
                torque_per_thrust: r.torque_per_thrust(),
            })
            .collect();
        let total_mass: f64 = bodies.iter().map(|b| b.mass).sum();
        let layout = vehicle.layout();
        Self {
            zeros: vec![0.0; layout.nq()],
            defects: PlantedDefects::default(),
            layout,
            gravity,
            bodies,
            joints,
            rotors,
            total_mass,
        }
    }

    /// The same model with planted defects switched on (regression tests of the agreement check).
    pub fn with_defects(mut self, defects: PlantedDefects) -> Self {
        self.defects = defects;
        self
    }

    /// The planted defects switched on (none by default).
    pub fn defects(&self) -> PlantedDefects {
        self.defects
    }

    /// The state layout of the model's vehicle.
    pub fn layout(&self) -> StateLayout {
        self.layout
    }

    /// The vehicle's total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// m/s²: gravitational acceleration, along −Z.
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// g as it enters U = Σ m g e₃ᵀ c (negated by the printed-potential defect).
    fn signed_gravity(&self) -> f64 {
        if self.defects.printed_potential_sign {
            -self.gravity
        } else {
            self.gravity
        }
    }

    /// Scratch space for scalar `T`.
    pub fn data<T: Real>(&self) -> ModelData<T> {
        let nb = self.bodies.len();
        let nq = self.layout.nq();
        let position = self.layout.position();
        let nr = self.layout.rotational().len();
        let z3 = Vector3::zeros();
        // Constant columns (see `kinematics`): translations e_i with J_ω = 0, the rest zero.
        let mut jv = vec![z3; nb * nq];
        for k in 0..nb {
            for (axis, i) in position.clone().enumerate() {
                jv[k * nq + i][axis] = T::one();
            }
        }
        let jv_origin = jv.clone();
        ModelData {
            nq,
            rot: vec![Matrix3::identity(); nb],
            origin: vec![z3; nb],
            com: vec![z3; nb],
            inertia: vec![Matrix3::zeros(); nb],
            omega: vec![z3; nb],
            v_com: vec![z3; nb],
            alpha_bias: vec![z3; nb],
            a_com_bias: vec![z3; nb],
            jv,
            jw: vec![z3; nb * nq],
            jv_origin,
            v_origin: vec![z3; nb],
            a_origin_bias: vec![z3; nb],
            mass_matrix: DMatrix::zeros(nq, nq),
            schur: DMatrix::zeros(nr, nr),
            payload_jv: vec![z3; nq],
        }
    }

    /// Forward kinematics, Jacobians and bias accelerations of every body at (ξ, ξ̇).
    ///
    /// Base: R₀ = R_b(Φ), ω₀ = T Φ̇ = φ̇ a₁ + θ̇ a₂ + ψ̇ a₃, J̇_ω,0 ξ̇ = θ̇ (ψ̇ a₃ × a₂) + φ̇ ((ψ̇ a₃ + θ̇ a₂) × a₁).
    /// Joint j (parent body p → body j+1): z = R_p R_o,j a_j.
    /// Revolute: r = R_p t_j, R_{j+1} = R_p R_o,j Rot(a_j, q_j),
    /// ω_{j+1} = ω_p + z q̇_j, α_{j+1} = α_p + (ω_p × z) q̇_j,
    /// o_{j+1} = o_p + r, a_o,{j+1} = a_o,p + α_p × r + ω_p × (ω_p × r).
    /// Prismatic: r = R_p t_j + z q_j, R_{j+1} = R_p R_o,j, ω and α the parent's,
    /// v_o,{j+1} = v_o,p + ω_p × r + z q̇_j, a_o,{j+1} = a_o,p + α_p × r + ω_p × (ω_p × r) + 2 (ω_p × z) q̇_j
    /// (ż = ω_p × z); its Jacobian column is J_v = z, J_ω = 0.
    /// CoM: d = R_k c_k, a_c = a_o + α × d + ω × (ω × d), J_v,c = J_v,o + J_ω × d.
    #[inline(always)]
    pub fn kinematics<T: Real>(&self, xi: &[T], xi_dot: &[T], d: &mut ModelData<T>) {
        match self.bodies.len() {
            SIZED_BODIES => self.kinematics_sized::<T, SIZED_BODIES>(xi, xi_dot, d),
            SIZED_BODIES_THREE_JOINTS => {
                self.kinematics_sized::<T, SIZED_BODIES_THREE_JOINTS>(xi, xi_dot, d)
            }
            _ => self.kinematics_sized::<T, 0>(xi, xi_dot, d),
        }
    }

    /// [`Self::kinematics`] for `NB` bodies known at compile time (0: any number): the same
    /// operations in the same order, over slices cut once to their lengths, so that with `NB`
    /// known the loops unroll and their indices are checked at compile time.
    #[inline(always)]
    fn kinematics_sized<T: Real, const NB: usize>(
        &self,
        xi: &[T],
        xi_dot: &[T],
        d: &mut ModelData<T>,
    ) {
        let (nb, l) = self.sized::<NB>();
        let nq = l.nq();
        let (roll, pitch, yaw) = (l.roll(), l.pitch(), l.yaw());
        let (position, rotational) = (l.position(), l.rotational());
        let (xi, xi_dot) = (&xi[..nq], &xi_dot[..nq]);
        let (bodies, joints) = (&self.bodies[..nb], &self.joints[..nb - 1]);
        let ModelData {
            rot: out_rot,
            origin: out_origin,
            com: out_com,
            inertia: out_inertia,
            omega: out_omega,
            v_com: out_v_com,
            alpha_bias: out_alpha,
            a_com_bias: out_a_com,
            jv,
            jw,
            jv_origin: jvo,
            v_origin: out_v_origin,
            a_origin_bias: out_a_origin,
            ..
        } = d;
        let (out_rot, out_origin, out_com, out_inertia) = (
            &mut out_rot[..nb],
            &mut out_origin[..nb],
            &mut out_com[..nb],
            &mut out_inertia[..nb],
        );
        let (out_omega, out_v_com, out_alpha, out_a_com) = (
            &mut out_omega[..nb],
            &mut out_v_com[..nb],
            &mut out_alpha[..nb],
            &mut out_a_com[..nb],
        );
        let (out_v_origin, out_a_origin) = (&mut out_v_origin[..nb], &mut out_a_origin[..nb]);
        let (jv, jw, jvo) = (&mut jv[..nb * nq], &mut jw[..nb * nq], &mut jvo[..nb * nq]);
        let (phi, theta, psi) = (xi[roll], xi[pitch], xi[yaw]);
        let (dphi, dtheta, dpsi) = (xi_dot[roll], xi_dot[pitch], xi_dot[yaw]);
        let (sc_phi, sc_theta, sc_psi) = (sin_cos(phi), sin_cos(theta), sin_cos(psi));
        let [a1, a2, a3] = euler_rate_axes_from(sc_theta, sc_psi);

        let base_rot = if self.defects.printed_rotation {
            rotation_zyx_as_printed(phi, theta, psi)
        } else {
            rotation_zyx_from(sc_phi, sc_theta, sc_psi)
        };
        // Base columns. The translation columns are J_v = e_i, J_ω = 0 for every body, the
        // base origin's attitude columns are zero, and the columns of joints that are not a
        // body's ancestors are zero for it: all are set once in [`Self::data`] and never
        // written here, so only the attitude columns and those of ancestor joints are computed.
        jw[roll] = a1;
        jw[pitch] = a2;
        jw[yaw] = a3;

        for k in 0..nb {
            let (rot, origin, omega, alpha, v_origin, a_origin) = if k == 0 {
                (
                    base_rot,
                    Vector3::from_column_slice(&xi[position.clone()]),
                    a1 * dphi + a2 * dtheta + a3 * dpsi,
                    cross(&a3, &a2) * (dpsi * dtheta)
                        + cross(&(a3 * dpsi + a2 * dtheta), &a1) * dphi,
                    Vector3::from_column_slice(&xi_dot[position.clone()]),
                    Vector3::zeros(),
                )
            } else {
                // Body k hangs from joint k − 1, whose parent p < k is already done.
                let j = &joints[k - 1];
                let p = j.parent;
                let joint = l.joint(k - 1);
                let (qj, dqj) = (xi[joint], xi_dot[joint]);
                let (p_rot, p_omega, p_alpha) = (out_rot[p], out_omega[p], out_alpha[p]);
                let joint_frame = mul3_const(&p_rot, &j.rotation);
                let z = mat_vec(&joint_frame, &lift(&j.axis));
                let mut r = mat_vec(&p_rot, &lift(&j.translation));
                if j.prismatic {
                    r += z * qj;
                }
                // Summed as a_p + (α × r + ω × (ω × r)), the order of the serial recursion.
                let mut a_origin =
                    out_a_origin[p] + (cross(&p_alpha, &r) + cross(&p_omega, &cross(&p_omega, &r)));
                let mut v_origin = out_v_origin[p] + cross(&p_omega, &r);
                // Jacobian columns of the ancestors: the origin moves with the parent's.
                for i in rotational.start..l.joint(p) {
                    let jw_p = jw[p * nq + i];
                    jvo[k * nq + i] = jvo[p * nq + i] + cross(&jw_p, &r);
                    jw[k * nq + i] = jw_p;
                }
                let kinematics = if j.prismatic {
                    // Slides along z: ṙ gains z q̇, whose rate ω × z q̇ doubles the Coriolis term.
                    a_origin += cross(&p_omega, &z) * (dqj + dqj);
                    v_origin += z * dqj;
                    jvo[k * nq + joint] = z;
                    jw[k * nq + joint] = Vector3::zeros();
                    (joint_frame, p_omega, p_alpha)
                } else {
                    jvo[k * nq + joint] = Vector3::zeros();
                    jw[k * nq + joint] = z;
                    (
                        mul3(
                            &joint_frame,
                            &axis_angle_from(&j.axis_cross, &j.axis_cross2, sin_cos(qj)),
                        ),
                        p_omega + z * dqj,
                        p_alpha + cross(&p_omega, &z) * dqj,
                    )
                };
                let (rot, omega, alpha) = kinematics;
                (rot, out_origin[p] + r, omega, alpha, v_origin, a_origin)
            };
            let body = &bodies[k];
            let dcom = mat_vec(&rot, &lift(&body.com));
            out_rot[k] = rot;
            out_origin[k] = origin;
            out_com[k] = origin + dcom;
            out_inertia[k] = if k == 0 {
                congruence3(&rot, &body.inertia)
            } else if self.defects.no_link_rotational_inertia {
                Matrix3::zeros()
            } else if self.defects.inertia_without_transpose {
                let rel = base_rot.transpose() * rot;
                base_rot * rel * lift3::<T>(&body.inertia) * rel * base_rot.transpose()
            } else {
                congruence3(&rot, &body.inertia)
            };
            out_omega[k] = omega;
            out_v_origin[k] = v_origin;
            out_a_origin[k] = a_origin;
            out_v_com[k] = v_origin + cross(&omega, &dcom);
            out_alpha[k] = alpha;
            out_a_com[k] = a_origin + cross(&alpha, &dcom) + cross(&omega, &cross(&omega, &dcom));
            // Body k moves with the attitude and its ancestor joints, all before joint k.
            for i in rotational.start..l.joint(k) {
                jv[k * nq + i] = jvo[k * nq + i] + cross(&jw[k * nq + i], &dcom);
            }
        }
    }

    /// The number of bodies and the layout, as constants when `NB` is not 0.
    #[inline(always)]
    fn sized<const NB: usize>(&self) -> (usize, StateLayout) {
        if NB == 0 {
            (self.bodies.len(), self.layout)
        } else {
            debug_assert_eq!(self.bodies.len(), NB);
            (
                NB,
                StateLayout {
                    n_joints: NB - 1,
                    ..self.layout
                },
            )
        }
    }

    /// B(ξ) into `d.mass_matrix`, after [`Self::kinematics`]: Σ m J_vᵀ J_v + J_ωᵀ I^w J_ω.
    ///
    /// Structure used (exact): every body's translation columns are J_v = e_i, J_ω = 0, and
    /// its base-rotation columns are J_ω = a_i, J_v = a_i × ρ_k with ρ_k = c_k − o the CoM
    /// relative to the base origin. Hence the translation block is m_total 1, the
    /// translation–rotation block has columns a_i × Σ m_k ρ_k, and the rotation block is
    /// a_iᵀ J a_j with the composite inertia about o, J = Σ (I_k + m_k (|ρ_k|² 1 − ρ_k ρ_kᵀ)).
    /// Only the joint columns need per-body sums.
    #[inline(always)]
    fn assemble_mass_matrix<T: Real>(&self, d: &mut ModelData<T>) {
        match self.bodies.len() {
            SIZED_BODIES => self.assemble_mass_matrix_sized::<T, SIZED_BODIES>(d),
            SIZED_BODIES_THREE_JOINTS => {
                self.assemble_mass_matrix_sized::<T, SIZED_BODIES_THREE_JOINTS>(d)
            }
            _ => self.assemble_mass_matrix_sized::<T, 0>(d),
        }
    }

    /// [`Self::assemble_mass_matrix`] for `NB` bodies known at compile time (0: any), as
    /// [`Self::kinematics_sized`]; B's entry (i, j) is its column-major buffer's i + nq j.
    #[inline(always)]
    fn assemble_mass_matrix_sized<T: Real, const NB: usize>(&self, d: &mut ModelData<T>) {
        let (nb, l) = self.sized::<NB>();
        let nq = l.nq();
        let (position, attitude, rotational) = (l.position(), l.attitude(), l.rotational());
        let first_joint = l.joints().start;
        let bodies = &self.bodies[..nb];
        let ModelData {
            com,
            inertia,
            origin,
            jv,
            jw,
            mass_matrix,
            ..
        } = d;
        let (com, inertia) = (&com[..nb], &inertia[..nb]);
        let (jv, jw) = (&jv[..nb * nq], &jw[..nb * nq]);
        let bm = &mut mass_matrix.as_mut_slice()[..nq * nq];
        let at = |i: usize, j: usize| i + nq * j;
        bm.fill(T::zero());
        for i in position.clone() {
            bm[at(i, i)] = c(self.total_mass);
        }
        let o = origin[0];
        let mut composite = Matrix3::<T>::zeros();
        let mut first_moment = Vector3::<T>::zeros();
        for (k, body) in bodies.iter().enumerate() {
            let m: T = c(body.mass);
            let rho = com[k] - o;
            let rr = rho.dot(&rho);
            let ik = &inertia[k];
            // Written out: nalgebra's outer product and temporaries cost more than the sums.
            for a in 0..3 {
                for b in 0..3 {
                    let diagonal = if a == b { rr } else { T::zero() };
                    composite[(a, b)] += ik[(a, b)] + m * (diagonal - rho[a] * rho[b]);
                }
            }
            first_moment += rho * m;
            // Joint columns of body k: the joints before k (up to, excluding, joint k).
            let active = l.joint(k);
            for j in first_joint..active {
                let v = jv[k * nq + j] * m;
                for (axis, i) in position.clone().enumerate() {
                    bm[at(i, j)] += v[axis];
                }
            }
            for i in rotational.start..active {
                if i.max(first_joint) >= active {
                    continue;
                }
                let jvi = jv[k * nq + i] * m;
                let ijwi = mat_vec(ik, &jw[k * nq + i]);
                for j in i.max(first_joint)..active {
                    let v = jvi.dot(&jv[k * nq + j]) + ijwi.dot(&jw[k * nq + j]);
                    bm[at(i, j)] += v;
                }
            }
        }
        for i in attitude.clone() {
            let ai = jw[i];
            let col = cross(&ai, &first_moment);
            for (axis, r) in position.clone().enumerate() {
                bm[at(r, i)] = col[axis];
            }
            let jai = mat_vec(&composite, &ai);
            for j in i..attitude.end {
                bm[at(i, j)] = jai.dot(&jw[j]);
            }
        }
        for i in 0..nq {
            for j in 0..i {
                bm[at(i, j)] = bm[at(j, i)];
            }
        }
    }

    /// B(ξ) (n+6 square, symmetric positive definite away from θ = ±π/2).
    pub fn mass_matrix<T: Real>(&self, xi: &[T], d: &mut ModelData<T>) -> DMatrix<T> {
        let zeros = vec![T::zero(); self.layout.nq()];
        self.kinematics(xi, &zeros, d);
        self.assemble_mass_matrix(d);
        d.mass_matrix.clone()
    }

    /// C(ξ, ξ̇) ξ̇ + g(ξ) into `out`, after [`Self::kinematics`] at (ξ, ξ̇).
    #[inline(always)]
    fn bias_and_gravity<T: Real>(
        &self,
        d: &ModelData<T>,
        with_velocity: bool,
        with_gravity: bool,
        out: &mut [T],
    ) {
        match self.bodies.len() {
            SIZED_BODIES => {
                self.bias_and_gravity_sized::<T, SIZED_BODIES>(d, with_velocity, with_gravity, out)
            }
            SIZED_BODIES_THREE_JOINTS => self
                .bias_and_gravity_sized::<T, SIZED_BODIES_THREE_JOINTS>(
                    d,
                    with_velocity,
                    with_gravity,
                    out,
                ),
            _ => self.bias_and_gravity_sized::<T, 0>(d, with_velocity, with_gravity, out),
        }
    }

    /// [`Self::bias_and_gravity`] for `NB` bodies known at compile time (0: any).
    #[inline(always)]
    fn bias_and_gravity_sized<T: Real, const NB: usize>(
        &self,
        d: &ModelData<T>,
        with_velocity: bool,
        with_gravity: bool,
        out: &mut [T],
    ) {
        let (nb, l) = self.sized::<NB>();
        let nq = l.nq();
        let (position, first_rotational) = (l.position(), l.rotational().start);
        let out = &mut out[..nq];
        let bodies = &self.bodies[..nb];
        let (inertia, omega) = (&d.inertia[..nb], &d.omega[..nb]);
        let (alpha_bias, a_com_bias) = (&d.alpha_bias[..nb], &d.a_com_bias[..nb]);
        let (jv, jw) = (&d.jv[..nb * nq], &d.jw[..nb * nq]);
        out.iter_mut().for_each(|o| *o = T::zero());
        for (k, body) in bodies.iter().enumerate() {
            let m: T = c(body.mass);
            let force = if with_velocity {
                a_com_bias[k] * m
            } else {
                Vector3::zeros()
            } + if with_gravity {
                Vector3::new(T::zero(), T::zero(), m * c::<T>(self.signed_gravity()))
            } else {
                Vector3::zeros()
            };
            let torque = if with_velocity {
                let iw = mat_vec(&inertia[k], &omega[k]);
                mat_vec(&inertia[k], &alpha_bias[k]) + cross(&omega[k], &iw)
            } else {
                Vector3::zeros()
            };
            // Translation columns: J_v = e_i, J_ω = 0.
            for (o, f) in out[position.clone()].iter_mut().zip(force.iter()) {
                *o += *f;
            }
            // The attitude and joints 0 .. k (up to, excluding, joint k).
            for i in first_rotational..l.joint(k) {
                out[i] += jv[k * nq + i].dot(&force) + jw[k * nq + i].dot(&torque);
            }
        }
    }

    /// The Coriolis–centrifugal vector C(ξ, ξ̇) ξ̇.
    pub fn coriolis_vector<T: Real>(&self, xi: &[T], xi_dot: &[T], d: &mut ModelData<T>) -> Vec<T> {
        self.kinematics(xi, xi_dot, d);
        let mut out = vec![T::zero(); self.layout.nq()];
        self.bias_and_gravity(d, true, false, &mut out);
        out
    }

    /// The gravity vector g(ξ) = ∂U/∂ξ, U = Σ m_k g e₃ᵀ c_k.
    pub fn gravity_vector<T: Real>(&self, xi: &[T], d: &mut ModelData<T>) -> Vec<T> {
        let zeros = vec![T::zero(); self.layout.nq()];
        self.kinematics(xi, &zeros, d);
        let mut out = vec![T::zero(); self.layout.nq()];
        self.bias_and_gravity(d, false, true, &mut out);
        out
    }

    /// Potential energy U = Σ m_k g c_k,z (J).
    pub fn potential_energy<T: Real>(&self, d: &ModelData<T>) -> T {
        self.bodies
            .iter()
            .enumerate()
            .map(|(k, b)| d.com[k].z * c::<T>(b.mass * self.signed_gravity()))
            .fold(T::zero(), |a, b| a + b)
    }

    /// Generalized input u(ξ, F) = R̄ N F, added into `out` (after kinematics at ξ).
    ///
    /// The rotor forces f_r act at o + a_r and the drag torques τ_r on the base, so with the
    /// resultant F = Σ f_r and its moment about the base origin τ = Σ (a_r × f_r + τ_r),
    /// u_i = J_v,o,iᵀ F + J_ω,iᵀ τ (since (J_ω × a)·f = J_ω·(a × f)).
    #[inline(always)]
    fn add_generalized_input<T: Real>(&self, d: &ModelData<T>, inputs: &[T], out: &mut [T]) {
        let rot = &d.rot[0];
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for (r, &thrust) in self.rotors.iter().zip(inputs) {
            let f = lift::<T>(&r.axis) * thrust;
            moment += cross(&lift(&r.position), &f) + lift::<T>(&r.torque_per_thrust) * thrust;
            force += f;
        }
        let force = mat_vec(rot, &force);
        let moment = mat_vec(rot, &moment);
        let l = self.layout;
        let position = l.position();
        for (i, o) in out.iter_mut().enumerate().take(l.base().end) {
            *o += d.jv_origin_base(i, &position).dot(&force) + d.jw[i].dot(&moment);
        }
        for (j, &tau) in inputs[l.joint_input(0)..].iter().enumerate() {
            out[l.joint(j)] += tau;
        }
    }

    /// u(ξ, F) = R̄ N F (paper eq. 27).
    pub fn generalized_input<T: Real>(
        &self,
        xi: &[T],
        inputs: &[T],
        d: &mut ModelData<T>,
    ) -> Vec<T> {
        let zeros = vec![T::zero(); self.layout.nq()];
        self.kinematics(xi, &zeros, d);
        let mut out = vec![T::zero(); self.layout.nq()];
        self.add_generalized_input(d, inputs, &mut out);
        out
    }

    /// ξ̈ = B⁻¹ (u − C ξ̇ − g) into `xi_ddot`.
    #[inline(always)]
    pub fn accelerations<T: Real>(
        &self,
        x: &[T],
        inputs: &[T],
        d: &mut ModelData<T>,
        xi_ddot: &mut [T],
    ) -> Result<(), ModelError> {
        self.accelerations_forced(x, inputs, Forcing::NONE, d, xi_ddot)
    }

    /// ξ̈ under `forcing` ([`Forcing`]): with a disturbance in component form, and of the
    /// vehicle carrying a point payload of the given mass (kg, a scalar so that it can be an
    /// estimated state; see [`PointPayload`]). [`Forcing::NONE`] is [`Self::accelerations`],
    /// a payload of zero mass the same forcing without it, to the bit.
    #[inline(always)]
    pub fn accelerations_forced<T: Real>(
        &self,
        x: &[T],
        inputs: &[T],
        Forcing {
            disturbance,
            payload,
        }: Forcing<'_, T>,
        d: &mut ModelData<T>,
        xi_ddot: &mut [T],
    ) -> Result<(), ModelError> {
        let nq = self.layout.nq();
        self.check_lengths(x.len(), inputs.len())?;
        if let Some((point, _)) = payload {
            if point.body >= self.bodies.len() {
                return Err(ModelError::PayloadBody {
                    body: point.body,
                    bodies: self.bodies.len(),
                });
            }
        }
        if let Some(dist) = disturbance {
            if dist.len() != nq {
                return Err(ModelError::Dimension {
                    what: "disturbance",
                    got: dist.len(),
                    expected: nq,
                });
            }
        }
        let (xi, xi_dot) = x.split_at(nq);
        self.kinematics(xi, xi_dot, d);
        self.assemble_mass_matrix(d);
        self.bias_and_gravity(d, !self.defects.no_coriolis, true, xi_ddot);
        for v in xi_ddot.iter_mut() {
            *v = -*v;
        }
        self.add_generalized_input(d, inputs, xi_ddot);
        if let Some(dist) = disturbance {
            self.add_disturbance(d, dist, xi_ddot);
        }
        let inv_m = match payload {
            None => c(1.0 / self.total_mass),
            Some((point, mass)) => {
                self.add_point_mass(d, point, mass, !self.defects.no_coriolis, xi_ddot);
                T::one() / (c::<T>(self.total_mass) + mass)
            }
        };
        self.solve_mass_matrix_with(d, inv_m, xi_ddot)
            .map_err(|pivot| ModelError::SingularMassMatrix {
                pivot,
                theta: xi[self.layout.pitch()].real_part(),
            })
    }

    /// Adds a point mass `mass` at `point` ([`PointPayload`], whose body the caller checked)
    /// after [`Self::assemble_mass_matrix`]: m J_pᵀ J_p into B, and −m J_pᵀ (J̇_p ξ̇ + g e₃)
    /// into `out` (the right-hand side u − C ξ̇ − g), the velocity term only `with_velocity`.
    #[inline(always)]
    fn add_point_mass<T: Real>(
        &self,
        d: &mut ModelData<T>,
        point: &PointPayload,
        mass: T,
        with_velocity: bool,
        out: &mut [T],
    ) {
        let l = self.layout;
        let nq = l.nq();
        let k = point.body;
        // Columns the body moves with: the translations, the attitude and joints 0 .. k.
        let (position, moving) = (l.position(), l.rotational().start..l.joint(k));
        let ModelData {
            rot,
            omega,
            alpha_bias,
            a_com_bias,
            jv,
            jw,
            mass_matrix,
            payload_jv,
            ..
        } = d;
        // p − c_k = R_k (r − c_k,local), from the body's own CoM.
        let arm = mat_vec(&rot[k], &lift(&(point.offset - self.bodies[k].com)));
        for i in moving.clone() {
            payload_jv[i] = jv[k * nq + i] + cross(&jw[k * nq + i], &arm);
        }
        let bm = mass_matrix.as_mut_slice();
        let at = |i: usize, j: usize| i + nq * j;
        for i in position.clone() {
            bm[at(i, i)] += mass;
        }
        for j in moving.clone() {
            let v = payload_jv[j] * mass;
            for (axis, i) in position.clone().enumerate() {
                bm[at(i, j)] += v[axis];
                bm[at(j, i)] += v[axis];
            }
            for i in moving.start..=j {
                let b = v.dot(&payload_jv[i]);
                bm[at(i, j)] += b;
                if i != j {
                    bm[at(j, i)] += b;
                }
            }
        }
        let w = omega[k];
        let acceleration = if with_velocity {
            a_com_bias[k] + cross(&alpha_bias[k], &arm) + cross(&w, &cross(&w, &arm))
        } else {
            Vector3::zeros()
        };
        let force =
            (acceleration + Vector3::new(T::zero(), T::zero(), c(self.signed_gravity()))) * mass;
        for (o, f) in out[position].iter_mut().zip(force.iter()) {
            *o -= *f;
        }
        for i in moving {
            out[i] -= payload_jv[i].dot(&force);
        }
    }

    /// Adds the generalized force of a disturbance into `out` (after kinematics at ξ). The
    /// disturbance is in component form, nq values: a force F (world frame, N) at the base
    /// origin, a torque τ_b (body frame, N·m) on the base, and one torque per arm joint (N·m),
    /// entering like the inputs do: u_i += J_v,o,iᵀ F + J_ω,0,iᵀ (R_b τ_b), u_{6+j} += τ_j.
    /// Any generalized force has exactly one such form (the map is square and invertible
    /// away from the Euler singularity).
    #[inline(always)]
    pub fn add_disturbance<T: Real>(&self, d: &ModelData<T>, dist: &[T], out: &mut [T]) {
        let l = self.layout;
        let position = l.position();
        let force = Vector3::from_column_slice(&dist[position.clone()]);
        let moment = d.rot[0] * Vector3::from_column_slice(&dist[l.attitude()]);
        for (i, o) in out.iter_mut().enumerate().take(l.base().end) {
            *o += d.jv_origin_base(i, &position).dot(&force) + d.jw[i].dot(&moment);
        }
        for (o, t) in out.iter_mut().zip(dist).skip(l.joints().start) {
            *o += *t;
        }
    }

    /// ∂ξ̈/∂d = B(ξ)⁻¹ D(ξ) into `out` (nq × nq), exact: ξ̈ is affine in the disturbance.
    pub fn acceleration_disturbance_jacobian(
        &self,
        xi: &[f64],
        d: &mut ModelData<f64>,
        out: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        let nq = self.layout.nq();
        let columns: Vec<usize> = (0..nq).collect();
        let mut unit = vec![0.0; nq];
        let mut flat = vec![0.0; nq * nq];
        self.acceleration_disturbance_columns(xi, d, &columns, &mut unit, &mut flat)?;
        for (c, column) in flat.chunks_exact(nq).enumerate() {
            for (r, v) in column.iter().enumerate() {
                out[(r, c)] = *v;
            }
        }
        Ok(())
    }

    /// The columns `columns` of ∂ξ̈/∂d = B(ξ)⁻¹ D(ξ) (component form, see
    /// [`Self::add_disturbance`]), one after the other into `out` (nq values each), without
    /// allocating: `unit` is nq values of scratch, and every column index is below nq. ξ̈ is affine in d, so ξ̈(d + δd) =
    /// ξ̈(d) + (∂ξ̈/∂d) δd exactly (in exact arithmetic).
    pub fn acceleration_disturbance_columns(
        &self,
        xi: &[f64],
        d: &mut ModelData<f64>,
        columns: &[usize],
        unit: &mut [f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let nq = self.layout.nq();
        for (what, got, expected) in [
            ("configuration", xi.len(), nq),
            ("disturbance scratch", unit.len(), nq),
            ("disturbance columns", out.len(), nq * columns.len()),
        ] {
            if got != expected {
                return Err(ModelError::Dimension {
                    what,
                    got,
                    expected,
                });
            }
        }
        self.kinematics(xi, &self.zeros, d);
        self.assemble_mass_matrix(d);
        for (&c, column) in columns.iter().zip(out.chunks_exact_mut(nq)) {
            unit.fill(0.0);
            unit[c] = 1.0;
            column.fill(0.0);
            self.add_disturbance(d, unit, column);
        }
        // All columns against one factorization of B (each solved as alone).
        self.solve_mass_matrix(d, out)
            .map_err(|pivot| ModelError::SingularMassMatrix {
                pivot,
                theta: xi[self.layout.pitch()],
            })
    }

    /// Solves B x = b in place (after [`Self::assemble_mass_matrix`]) by the block structure
    /// B = [m 1₃, A; Aᵀ, D] (m the total mass):
    /// (D − AᵀA/m) x₂ = b₂ − Aᵀ b₁/m by Cholesky, then x₁ = (b₁ − A x₂)/m.
    /// The Schur complement of an SPD matrix is SPD; a failed pivot is reported in B's rows.
    /// `b` holds one or more right-hand sides of nq values, one after the other; the
    /// fixed-size form factors B once for all of them, each solved as it is alone.
    #[inline(always)]
    fn solve_mass_matrix<T: Real>(&self, d: &mut ModelData<T>, b: &mut [T]) -> Result<(), usize> {
        self.solve_mass_matrix_with(d, c(1.0 / self.total_mass), b)
    }

    /// [`Self::solve_mass_matrix`] with the translation block's inverse mass `inv_m` given
    /// (1 / (m_total + m) with a point payload of mass m).
    #[inline(always)]
    fn solve_mass_matrix_with<T: Real>(
        &self,
        d: &mut ModelData<T>,
        inv_m: T,
        b: &mut [T],
    ) -> Result<(), usize> {
        // Translation block: the position rows; the rest: the rotational coordinates.
        let (position, rotational) = (self.layout.position(), self.layout.rotational());
        let (r0, nr) = (rotational.start, rotational.len());
        // The fixed-size form for up to four joints (bit-identical to the loop below).
        debug_assert_eq!((position.start, position.end, r0), (0, 3, 3));
        match nr {
            3 => return block_solve::solve_fixed::<T, 3>(&d.mass_matrix, inv_m, b),
            4 => return block_solve::solve_fixed::<T, 4>(&d.mass_matrix, inv_m, b),
            5 => return block_solve::solve_fixed::<T, 5>(&d.mass_matrix, inv_m, b),
            6 => return block_solve::solve_fixed::<T, 6>(&d.mass_matrix, inv_m, b),
            7 => return block_solve::solve_fixed::<T, 7>(&d.mass_matrix, inv_m, b),
            _ => {}
        }
        for rhs in b.chunks_exact_mut(self.layout.nq()) {
            self.solve_mass_matrix_generic(d, inv_m, rhs)?;
        }
        Ok(())
    }

    /// [`Self::solve_mass_matrix`] for any size (the Schur complement in `d`'s scratch).
    #[inline(always)]
    fn solve_mass_matrix_generic<T: Real>(
        &self,
        d: &mut ModelData<T>,
        inv_m: T,
        b: &mut [T],
    ) -> Result<(), usize> {
        let (position, rotational) = (self.layout.position(), self.layout.rotational());
        let (r0, nr) = (rotational.start, rotational.len());
        let ModelData {
            mass_matrix: bm,
            schur,
            ..
        } = d;
        for i in 0..nr {
            for j in i..nr {
                let mut s = bm[(r0 + i, r0 + j)];
                for k in position.clone() {
                    s -= bm[(k, r0 + i)] * bm[(k, r0 + j)] * inv_m;
                }
                schur[(i, j)] = s;
                schur[(j, i)] = s;
            }
        }
        let (b1, b2) = b.split_at_mut(r0);
        for (i, v) in b2.iter_mut().enumerate() {
            for (k, bk) in b1.iter().enumerate() {
                *v -= bm[(k, r0 + i)] * *bk * inv_m;
            }
        }
        cholesky_solve_in_place(schur, b2).map_err(|pivot| pivot + r0)?;
        for (k, v) in b1.iter_mut().enumerate() {
            let mut s = *v;
            for (i, x2) in b2.iter().enumerate() {
                s -= bm[(k, r0 + i)] * *x2;
            }
            *v = s * inv_m;
        }
        Ok(())
    }

    /// ẋ = f(x, F) = [ξ̇; B⁻¹(u − C ξ̇ − g)] into `x_dot`.
    #[inline(always)]
    pub fn derivative<T: Real>(
        &self,
        x: &[T],
        inputs: &[T],
        d: &mut ModelData<T>,
        x_dot: &mut [T],
    ) -> Result<(), ModelError> {
        self.derivative_forced(x, inputs, Forcing::NONE, d, x_dot)
    }

    /// ẋ = f(x, F) = [ξ̇; ξ̈] under `forcing`: a disturbance, a payload, both or neither
    /// ([`Self::accelerations_forced`]).
    #[inline(always)]
    pub fn derivative_forced<T: Real>(
        &self,
        x: &[T],
        inputs: &[T],
        forcing: Forcing<'_, T>,
        d: &mut ModelData<T>,
        x_dot: &mut [T],
    ) -> Result<(), ModelError> {
        let nq = self.layout.nq();
        if x_dot.len() != 2 * nq {
            return Err(ModelError::Dimension {
                what: "state derivative",
                got: x_dot.len(),
                expected: 2 * nq,
            });
        }
        self.check_lengths(x.len(), inputs.len())?;
        let (top, bottom) = x_dot.split_at_mut(nq);
        top.copy_from_slice(&x[nq..]);
        self.accelerations_forced(x, inputs, forcing, d, bottom)
    }

    fn check_lengths(&self, nx: usize, nu: usize) -> Result<(), ModelError> {
        if nx != self.layout.nx() {
            return Err(ModelError::Dimension {
                what: "state",
                got: nx,
                expected: self.layout.nx(),
            });
        }
        if nu != self.layout.nu() {
            return Err(ModelError::Dimension {
                what: "input",
                got: nu,
                expected: self.layout.nu(),
            });
        }
        Ok(())
    }

    /// Kinetic energy ½ ξ̇ᵀ B ξ̇ computed body by body from the kinematics at (ξ, ξ̇).
    pub fn kinetic_energy<T: Real>(&self, d: &ModelData<T>) -> T {
        let half: T = c(0.5);
        self.bodies
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let v = d.v_com[k];
                let w = d.omega[k];
                (v.dot(&v) * c::<T>(b.mass) + w.dot(&(d.inertia[k] * w))) * half
            })
            .fold(T::zero(), |a, b| a + b)
    }
    /// The whole vehicle's centre of mass c = Σ m_k c_k / Σ m_k (world, m), after
    /// [`Self::kinematics`].
    pub fn composite_com(&self, d: &ModelData<f64>) -> Vector3<f64> {
        let weighted = self
            .bodies
            .iter()
            .zip(&d.com)
            .fold(Vector3::zeros(), |a, (b, c)| a + c * b.mass);
        weighted / self.total_mass
    }

    /// Linear momentum Σ m_k v_k and angular momentum about the system CoM (world frame).
    pub fn momenta(&self, d: &ModelData<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let mass = self.total_mass;
        let com = self
            .bodies
            .iter()
            .enumerate()
            .map(|(k, b)| d.com[k] * b.mass)
            .sum::<Vector3<f64>>()
            / mass;
        let mut p = Vector3::zeros();
        let mut l = Vector3::zeros();
        for (k, b) in self.bodies.iter().enumerate() {
            p += d.v_com[k] * b.mass;
            l += cross(&(d.com[k] - com), &(d.v_com[k] * b.mass)) + d.inertia[k] * d.omega[k];
        }
        (p, l)
    }

    /// The model's allocation matrix A (6 × n_r): body wrench [F; M] = A T, force in the base
    /// frame and moment about the base origin (as [`crate::vehicle::Vehicle::allocation_matrix`],
    /// from the model's own rotor parameters; for the paper vehicle rows 3–6 are Ω of eq. 28).
    pub fn allocation_matrix(&self) -> DMatrix<f64> {
        let mut a = DMatrix::zeros(6, self.rotors.len());
        for (c, r) in self.rotors.iter().enumerate() {
            let moment = cross(&r.position, &r.axis) + r.torque_per_thrust;
            for k in 0..3 {
                a[(k, c)] = r.axis[k];
                a[(3 + k, c)] = moment[k];
            }
        }
        a
    }

    /// The input matrix G = ∂u/∂F at ξ ((n+6) × (n+4)); u = G F is linear in F.
    pub fn input_matrix(&self, xi: &[f64]) -> DMatrix<f64> {
        let mut d = self.data::<f64>();
        let mut m = DMatrix::zeros(self.layout.nq(), self.layout.nu());
        self.input_matrix_into(xi, &mut d, &mut m);
        m
    }

    /// G = ∂u/∂F at ξ into `out`, without allocating: rotor i's column is
    /// [J_v(point_i)ᵀ R a_i + J_ω,0ᵀ R σ_i c_i a_i], joint j's is e_{6+j}.
    pub fn input_matrix_into(&self, xi: &[f64], d: &mut ModelData<f64>, out: &mut DMatrix<f64>) {
        self.kinematics(xi, &self.zeros, d);
        self.input_columns(d, out);
    }

    /// G into `out` from kinematics already computed in `d`.
    fn input_columns(&self, d: &ModelData<f64>, out: &mut DMatrix<f64>) {
        let l = self.layout;
        let position = l.position();
        out.fill(0.0);
        let rot = &d.rot[0];
        for (col, r) in self.rotors.iter().enumerate() {
            let arm = rot * r.position;
            let force = rot * r.axis;
            let torque = rot * r.torque_per_thrust;
            for i in l.base() {
                let jv_point = d.jv_origin_base(i, &position) + cross(&d.jw[i], &arm);
                out[(i, col)] = jv_point.dot(&force) + d.jw[i].dot(&torque);
            }
        }
        for j in 0..l.n_joints {
            out[(l.joint(j), l.joint_input(j))] = 1.0;
        }
    }

    /// ∂ξ̈/∂F = B(ξ)⁻¹ G(ξ) into `out` (nq × nu), exact: ξ̈ is affine in F.
    /// `g_scratch` must be nq × nu.
    pub fn acceleration_input_jacobian(
        &self,
        xi: &[f64],
        d: &mut ModelData<f64>,
        g_scratch: &mut DMatrix<f64>,
        column: &mut [f64],
        out: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        let nq = self.layout.nq();
        self.kinematics(xi, &self.zeros, d);
        self.assemble_mass_matrix(d);
        self.input_columns(d, g_scratch);
        // Factor once (the first solve), reuse the factor for the other columns.
        for col in 0..self.layout.nu() {
            for (i, c) in column.iter_mut().enumerate().take(nq) {
                *c = g_scratch[(i, col)];
            }
            if col == 0 {
                cholesky_solve_in_place(&mut d.mass_matrix, &mut column[..nq]).map_err(
                    |pivot| ModelError::SingularMassMatrix {
                        pivot,
                        theta: xi[self.layout.pitch()],
                    },
                )?;
            } else {
                cholesky_solve_factored(&d.mass_matrix, &mut column[..nq]);
            }
            for (i, c) in column.iter().enumerate().take(nq) {
                out[(i, col)] = *c;
            }
        }
        Ok(())
    }
}

impl<T: Real> ModelData<T> {
    /// Column i of J_v of the base origin: the unit vector of the axis of position
    /// coordinate i, zero for any other coordinate.
    #[inline]
    fn jv_origin_base(&self, i: usize, position: &Range<usize>) -> Vector3<T> {
        let mut e = Vector3::zeros();
        if position.contains(&i) {
            e[i - position.start] = T::one();
        }
        e
    }

    /// Number of generalized coordinates this scratch space was made for.
    pub fn nq(&self) -> usize {
        self.nq
    }
}

/// Solves A x = b in place for symmetric positive definite A (Cholesky, A overwritten by L).
/// Returns the failing pivot index if A is not positive definite.
#[inline(always)]
pub fn cholesky_solve_in_place<T: Real>(a: &mut DMatrix<T>, b: &mut [T]) -> Result<(), usize> {
    cholesky_factor_in_place(a)?;
    cholesky_solve_factored(a, b);
    Ok(())
}

/// Factors symmetric positive definite A = L Lᵀ in place. It reads buffer entries i n + k for
/// k ≤ i (column i's upper part: for a symmetric A, row i's lower part A(i, k)) and writes
/// L(i, k) there; the rest of the buffer is neither read nor written. Every entry gets
/// nalgebra's `Cholesky::new` operations in its order (A(i, j) − Σₖ L(i, k) L(j, k) over k
/// ascending, then ÷ L(j, j) or √), so L is its factor to the bit. Returns the first non-positive (or NaN) pivot, as nalgebra's None.
#[inline(always)]
pub fn cholesky_factor_in_place<T: Real>(a: &mut DMatrix<T>) -> Result<(), usize> {
    let n = a.nrows();
    // The matrix is symmetric, so its column-major buffer read row by row is the same
    // matrix: L(i, k) is kept at s[i n + k]. Row by row (Cholesky–Banachiewicz), every inner
    // product runs over contiguous row slices.
    let s = a.as_mut_slice();
    for i in 0..n {
        let (done, rest) = s.split_at_mut(i * n);
        let row_i = &mut rest[..n];
        for j in 0..i {
            let row_j = &done[j * n..j * n + j + 1];
            let mut acc = row_i[j];
            for (x, y) in row_i[..j].iter().zip(&row_j[..j]) {
                acc -= *x * *y;
            }
            row_i[j] = acc / row_j[j];
        }
        let mut diag = row_i[i];
        for v in &row_i[..i] {
            diag -= *v * *v;
        }
        if !diag.is_positive_number() {
            return Err(i);
        }
        row_i[i] = diag.square_root();
    }
    Ok(())
}

/// Solves L Lᵀ x = b in place, with L from [`cholesky_solve_in_place`] (L(i, k) at buffer
/// index i n + k): forward along the rows of L, backward along them too (column sweeps of Lᵀ).
#[inline(always)]
pub fn cholesky_solve_factored<T: Real>(l: &DMatrix<T>, b: &mut [T]) {
    let n = l.nrows();
    let s = l.as_slice();
    for i in 0..n {
        let row = &s[i * n..i * n + i + 1];
        let mut acc = b[i];
        for (x, y) in row[..i].iter().zip(&b[..i]) {
            acc -= *x * *y;
        }
        b[i] = acc / row[i];
    }
    for i in (0..n).rev() {
        let row = &s[i * n..i * n + i + 1];
        let xi = b[i] / row[i];
        b[i] = xi;
        for (bk, lik) in b[..i].iter_mut().zip(&row[..i]) {
            *bk -= *lik * xi;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The hand-written factorization solves an SPD system like nalgebra's own Cholesky, and
    /// reports the first non-positive pivot of an indefinite one.
    #[test]
    fn cholesky_solve_matches_nalgebra_and_names_the_failing_pivot() {
        for n in [1usize, 2, 5, 8] {
            let g = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 3) % 7) as f64 - 3.0);
            let a = &g * g.transpose() + DMatrix::<f64>::identity(n, n) * 0.5;
            let b: Vec<f64> = (0..n).map(|i| i as f64 - 1.5).collect();
            let expected = a
                .clone()
                .cholesky()
                .unwrap()
                .solve(&DVector::from_vec(b.clone()));
            let mut x = b.clone();
            let mut f = a.clone();
            cholesky_solve_in_place(&mut f, &mut x).unwrap();
            for i in 0..n {
                assert!(
                    (x[i] - expected[i]).abs() < 1e-12 * (1.0 + expected[i].abs()),
                    "n = {n}"
                );
            }
            // The factor solves further right-hand sides.
            let mut y = vec![1.0; n];
            cholesky_solve_factored(&f, &mut y);
            let e2 = a
                .clone()
                .cholesky()
                .unwrap()
                .solve(&DVector::from_element(n, 1.0));
            assert!((DVector::from_vec(y) - e2).amax() < 1e-12);
        }
        let mut indefinite =
            DMatrix::from_row_slice(3, 3, &[4.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        let mut b = vec![1.0; 3];
        assert_eq!(cholesky_solve_in_place(&mut indefinite, &mut b), Err(1));
    }

    /// The fixed-size block solve (up to four joints) gives the generic loop's result to the
    /// bit, and fails at the same pivot of an indefinite B.
    /// The evaluation compiled for three bodies (the paper's vehicle) gives the bits of the same
    /// code with the sizes read at run time: kinematics, Jacobians, B and C ξ̇ + g at seeded
    /// states, and with each planted defect that changes the kinematics or the inertia.
    #[test]
    fn sized_evaluation_is_bit_identical_to_the_run_time_sized_one() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let vehicle = crate::vehicle::load_urdf(&root.join("urdf/muav.urdf")).unwrap();
        let defects = [
            PlantedDefects::default(),
            PlantedDefects {
                printed_rotation: true,
                ..PlantedDefects::default()
            },
            PlantedDefects {
                inertia_without_transpose: true,
                ..PlantedDefects::default()
            },
        ];
        for planted in defects {
            let model = Model::new(&vehicle, 9.81).with_defects(planted);
            assert_eq!(model.bodies.len(), SIZED_BODIES);
            let nq = model.layout().nq();
            let (mut sized, mut run_time) = (model.data::<f64>(), model.data::<f64>());
            let mut uniform = crate::test_rng::xorshift_uniform(0x853c_49e6_748f_ea9bu64);
            for case in 0..50 {
                let xi: Vec<f64> = (0..nq).map(|_| 1.5 * uniform()).collect();
                let rate: Vec<f64> = (0..nq).map(|_| 3.0 * uniform()).collect();
                model.kinematics_sized::<f64, SIZED_BODIES>(&xi, &rate, &mut sized);
                model.kinematics_sized::<f64, 0>(&xi, &rate, &mut run_time);
                model.assemble_mass_matrix_sized::<f64, SIZED_BODIES>(&mut sized);
                model.assemble_mass_matrix_sized::<f64, 0>(&mut run_time);
                let (mut b_sized, mut b_run_time) = (vec![0.0; nq], vec![0.0; nq]);
                model.bias_and_gravity_sized::<f64, SIZED_BODIES>(&sized, true, true, &mut b_sized);
                model.bias_and_gravity_sized::<f64, 0>(&run_time, true, true, &mut b_run_time);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let fields = |d: &ModelData<f64>| {
                    let mut all: Vec<f64> = Vec::new();
                    for k in 0..d.rot.len() {
                        all.extend(d.rot[k].iter());
                        all.extend(d.inertia[k].iter());
                        for v in [d.origin[k], d.com[k], d.omega[k], d.v_com[k]] {
                            all.extend(v.iter());
                        }
                        all.extend(d.alpha_bias[k].iter().chain(d.a_com_bias[k].iter()));
                    }
                    for v in d.jv.iter().chain(&d.jw) {
                        all.extend(v.iter());
                    }
                    all.extend(d.mass_matrix.iter());
                    bits(&all)
                };
                let what = format!("{planted:?}, case {case}");
                assert_eq!(fields(&sized), fields(&run_time), "{what}");
                assert_eq!(bits(&b_sized), bits(&b_run_time), "{what}");
            }
        }
    }

    #[test]
    fn fixed_size_mass_matrix_solve_is_bit_identical_to_the_generic_one() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        for file in [
            "tests/data/arm_1dof.urdf",
            "urdf/muav.urdf",
            "tests/data/arm_3dof.urdf",
        ] {
            let vehicle = crate::vehicle::load_urdf(&root.join(file)).unwrap();
            let model = Model::new(&vehicle, 9.81);
            let nq = model.layout().nq();
            let mut d = model.data::<f64>();
            for case in 0..20 {
                let xi: Vec<f64> = (0..nq)
                    .map(|i| ((case * 7 + i * 3) % 11) as f64 * 0.13 - 0.6)
                    .collect();
                let rate: Vec<f64> = (0..nq).map(|i| 0.1 * i as f64 - 0.2).collect();
                model.kinematics(&xi, &rate, &mut d);
                model.assemble_mass_matrix(&mut d);
                let b: Vec<f64> = (0..nq).map(|i| (i as f64 * 1.7).sin()).collect();
                let (mut fixed, mut generic) = (b.clone(), b.clone());
                model.solve_mass_matrix(&mut d, &mut fixed).unwrap();
                let inv_m = 1.0 / model.total_mass;
                model
                    .solve_mass_matrix_generic(&mut d, inv_m, &mut generic)
                    .unwrap();
                assert_eq!(fixed, generic, "{file}, case {case}");
                // Three right-hand sides at once (one factorization): each as alone.
                let mut many: Vec<f64> = (0..3 * nq).map(|i| (i as f64 * 0.9).cos()).collect();
                let alone: Vec<f64> = many
                    .chunks(nq)
                    .flat_map(|rhs| {
                        let mut x = rhs.to_vec();
                        model.solve_mass_matrix(&mut d, &mut x).unwrap();
                        x
                    })
                    .collect();
                model.solve_mass_matrix(&mut d, &mut many).unwrap();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&many), bits(&alone), "{file}, case {case}: many");
            }
            // An indefinite B (a negative inertia planted on the second rotational pivot).
            let r1 = model.layout().rotational().start + 1;
            d.mass_matrix[(r1, r1)] = -1.0;
            let (mut fixed, mut generic) = (vec![1.0; nq], vec![1.0; nq]);
            let inv_m = 1.0 / model.total_mass;
            let failed = model.solve_mass_matrix(&mut d, &mut fixed);
            assert_eq!(failed, Err(r1), "{file}");
            assert_eq!(
                failed,
                model.solve_mass_matrix_generic(&mut d, inv_m, &mut generic),
                "{file}: the same pivot"
            );
        }
    }
}
