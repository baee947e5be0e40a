//! The inertial-parameter regressor: the equations of motion written as linear in the bodies'
//! inertial parameters and the rotors' reaction coefficients,
//!
//! Y(ξ, ξ̇, ξ̈, F) π = b(ξ, F),
//!
//! where π holds, per body k, its ten parameters about its own frame origin (m, m·c, I_o:
//! mass, first moment, inertia about the origin, in the body's axes) and, per rotor, its signed
//! reaction coefficient κ_i = σ_i c_i (the reaction torque on the base is κ_i a_i T_i), and b
//! is what depends on the geometry alone: the rotors' thrusts through the Jacobians of their
//! points and the joint torques.
//!
//! Why a second algorithm beside [`super::Model`]: the model's code computes B ξ̈, C ξ̇ and g
//! from each body's centre-of-mass quantities; the regressor computes the same generalized
//! force body by body with the Newton–Euler equations about each body's frame origin
//! (Featherstone's form): with a_o the origin's acceleration, α the angular acceleration,
//! h = R m c and I = R I_o Rᵀ in world axes and ā = a_o + g e₃ (gravity folded in),
//!
//! f = m ā + α × h + ω × (ω × h),  n = I α + ω × (I ω) + h × ā,
//!
//! and Q = Σ_k J_v,o,kᵀ f_k + J_ω,kᵀ n_k, which is linear in (m, h, I_o). The kinematics (the
//! origins' Jacobians and bias accelerations) come from the model's own recursion run on the
//! vehicle with every centre of mass at its frame origin, so that they are the origins'.
//! The two are checked against each other at random states (the unit tests below): at a vehicle's own
//! parameters Y π − b equals the model's B ξ̈ + C ξ̇ + g − u to rounding. A model whose
//! equations differ from the rigid-body ones (a dropped term, a printed typo) is told from
//! one whose parameters are wrong by exactly this comparison (`analysis::diagnosis`).

use super::{Model, ModelData};
use crate::vehicle::state::StateLayout;
use crate::vehicle::Vehicle;
use nalgebra::{Matrix3, Vector3};

/// Parameters per body: m, m c_x, m c_y, m c_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz (the
/// inertia about the body's frame origin, in its axes).
pub const BODY_PARAMETERS: usize = 10;

/// The (row, column) of each inertia parameter, in the order of [`BODY_PARAMETERS`] from 4.
pub const INERTIA_ENTRIES: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// The ten standard parameters of a body of mass `mass`, centre of mass `com` and inertia
/// `inertia_com` about it (all in the body's frame): (m, m c, I_c + m (|c|² 1 − c cᵀ)).
pub fn standard_parameters(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> [f64; 10] {
    let io = inertia_com + (Matrix3::identity() * com.dot(com) - com * com.transpose()) * mass;
    let mut p = [0.0; BODY_PARAMETERS];
    p[0] = mass;
    for a in 0..3 {
        p[1 + a] = mass * com[a];
    }
    for (e, &(r, c)) in INERTIA_ENTRIES.iter().enumerate() {
        p[4 + e] = io[(r, c)];
    }
    p
}

/// The regressor of one vehicle's geometry (joint frames and axes, rotor points, axes and
/// number); see the module documentation.
#[derive(Clone, Debug)]
pub struct Regressor {
    /// The vehicle with every centre of mass at its frame origin: its kinematics are the
    /// origins'.
    kinematic: Model,
    layout: StateLayout,
    gravity: f64,
    bodies: usize,
    /// (position, unit thrust axis) per rotor, base frame.
    rotors: Vec<(Vector3<f64>, Vector3<f64>)>,
}

/// Scratch space of [`Regressor::rows`].
#[derive(Clone, Debug)]
pub struct RegressorData {
    model: ModelData<f64>,
}

impl Regressor {
    /// The regressor of `vehicle`'s geometry, gravity `gravity` (m/s², along −Z).
    pub fn new(vehicle: &Vehicle, gravity: f64) -> Self {
        let mut origins = vehicle.clone();
        for b in &mut origins.bodies {
            b.inertial.com = Vector3::zeros();
        }
        Self {
            kinematic: Model::new(&origins, gravity),
            layout: vehicle.layout(),
            gravity,
            bodies: vehicle.bodies.len(),
            rotors: vehicle
                .rotors
                .iter()
                .map(|r| (r.position, r.axis))
                .collect(),
        }
    }

    /// The number of parameters: ten per body, one per rotor.
    pub fn parameter_count(&self) -> usize {
        BODY_PARAMETERS * self.bodies + self.rotors.len()
    }

    /// The column of rotor `i`'s reaction coefficient.
    pub fn rotor_column(&self, i: usize) -> usize {
        BODY_PARAMETERS * self.bodies + i
    }

    /// The state layout.
    pub fn layout(&self) -> StateLayout {
        self.layout
    }

    /// The parameter vector π of `vehicle` (its bodies' standard parameters, then its rotors'
    /// signed reaction coefficients σ c).
    pub fn parameters_of(vehicle: &Vehicle) -> Vec<f64> {
        let mut p = Vec::with_capacity(BODY_PARAMETERS * vehicle.bodies.len() + vehicle.n_rotors());
        for b in &vehicle.bodies {
            let i = &b.inertial;
            p.extend(standard_parameters(i.mass, &i.com, &i.inertia));
        }
        for r in &vehicle.rotors {
            p.push(r.spin.reaction_sign() * r.yaw_moment_coefficient);
        }
        p
    }

    /// Scratch space.
    pub fn data(&self) -> RegressorData {
        RegressorData {
            model: self.kinematic.data(),
        }
    }

    /// Y (nq rows of `y`, row-major: `y[i * P + j]`, P = [`Self::parameter_count`]) and b at
    /// the state `x` = [ξ; ξ̇], accelerations `xi_ddot` and inputs `inputs` = [T; τ].
    pub fn rows(
        &self,
        x: &[f64],
        xi_ddot: &[f64],
        inputs: &[f64],
        data: &mut RegressorData,
        y: &mut [f64],
        b: &mut [f64],
    ) {
        let l = self.layout;
        let nq = l.nq();
        let np = self.parameter_count();
        let d = &mut data.model;
        self.kinematic.kinematics(&x[..nq], &x[nq..2 * nq], d);
        y[..nq * np].fill(0.0);
        b[..nq].fill(0.0);
        let ge3 = Vector3::new(0.0, 0.0, self.gravity);
        for k in 0..self.bodies {
            let (jv, jw) = (&d.jv[k * nq..(k + 1) * nq], &d.jw[k * nq..(k + 1) * nq]);
            let mut a_o = d.a_com_bias[k];
            let mut alpha = d.alpha_bias[k];
            for i in 0..nq {
                a_o += jv[i] * xi_ddot[i];
                alpha += jw[i] * xi_ddot[i];
            }
            let abar = a_o + ge3;
            let (rot, w) = (d.rot[k], d.omega[k]);
            let mut wrench = [(Vector3::zeros(), Vector3::zeros()); BODY_PARAMETERS];
            wrench[0].0 = abar;
            for a in 0..3 {
                let e = rot.column(a).into_owned();
                wrench[1 + a] = (alpha.cross(&e) + w.cross(&w.cross(&e)), e.cross(&abar));
            }
            for (e, &(r, c)) in INERTIA_ENTRIES.iter().enumerate() {
                let mut unit = Matrix3::zeros();
                unit[(r, c)] = 1.0;
                unit[(c, r)] = 1.0;
                let iw = rot * unit * rot.transpose();
                wrench[4 + e].1 = iw * alpha + w.cross(&(iw * w));
            }
            for i in 0..nq {
                let row = &mut y[i * np + k * BODY_PARAMETERS..i * np + (k + 1) * BODY_PARAMETERS];
                for (out, (f, n)) in row.iter_mut().zip(&wrench) {
                    *out = jv[i].dot(f) + jw[i].dot(n);
                }
            }
        }
        // Rotors on the base: the thrust through the Jacobian of its point into b, the
        // reaction torque's column (moved to the left-hand side) into Y.
        let rot = d.rot[0];
        let (jv0, jw0) = (&d.jv[..nq], &d.jw[..nq]);
        for (r, ((p, axis), &thrust)) in self.rotors.iter().zip(inputs).enumerate() {
            let force = rot * axis * thrust;
            let arm = rot * p;
            let col = self.rotor_column(r);
            for i in 0..nq {
                b[i] += (jv0[i] + jw0[i].cross(&arm)).dot(&force);
                y[i * np + col] = -jw0[i].dot(&force);
            }
        }
        for (j, &tau) in inputs[l.joint_input(0)..].iter().enumerate() {
            b[l.joint(j)] += tau;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::terms::EquationTerms;
    use crate::vehicle::load_urdf;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    fn vehicle(name: &str) -> Vehicle {
        load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(name)).unwrap()
    }

    /// The largest |Y π − b − (B ξ̈ + C ξ̇ + g − u)| / scale over seeded random states,
    /// accelerations and inputs, the model's terms from `model`.
    fn discrepancy(v: &Vehicle, model: &Model) -> f64 {
        let reg = Regressor::new(v, 9.81);
        let pi = Regressor::parameters_of(v);
        let (nq, np) = (reg.layout().nq(), reg.parameter_count());
        let mut rd = reg.data();
        let mut md = model.data::<f64>();
        let mut terms = EquationTerms::new(nq);
        let mut rng = StdRng::seed_from_u64(7);
        let (mut y, mut b) = (vec![0.0; nq * np], vec![0.0; nq]);
        let mut worst = 0.0f64;
        for _ in 0..20 {
            // Any state away from θ = ±π/2: the identity holds everywhere else.
            let x: Vec<f64> = (0..2 * nq)
                .map(|i| {
                    if i == 4 {
                        rng.random_range(-1.2..1.2)
                    } else {
                        rng.random_range(-2.0..2.0)
                    }
                })
                .collect();
            let acc: Vec<f64> = (0..nq).map(|_| rng.random_range(-5.0..5.0)).collect();
            let u: Vec<f64> = (0..reg.layout().nu())
                .map(|i| {
                    if i < 4 {
                        rng.random_range(5.0..18.0)
                    } else {
                        rng.random_range(-0.5..0.5)
                    }
                })
                .collect();
            reg.rows(&x, &acc, &u, &mut rd, &mut y, &mut b);
            model.equation_terms(&x, &u, &acc, &mut md, &mut terms);
            for i in 0..nq {
                let yp: f64 = (0..np).map(|j| y[i * np + j] * pi[j]).sum();
                let scale = terms.scale(i).max(1.0);
                worst = worst.max(((yp - b[i]) - terms.residual(i)).abs() / scale);
            }
        }
        worst
    }

    /// At a vehicle's own parameters the regressor's equations are the model's, to rounding,
    /// for the paper's arm, one and three joints, a wrist and a yaw shoulder.
    #[test]
    fn the_regressor_at_a_vehicles_parameters_is_the_models_equation() {
        for name in [
            "urdf/muav.urdf",
            "tests/data/arm_1dof.urdf",
            "tests/data/arm_3dof.urdf",
            "tests/data/muav_wrist.urdf",
            "tests/data/muav_yaw_shoulder.urdf",
        ] {
            let v = vehicle(name);
            let e = discrepancy(&v, &Model::new(&v, 9.81));
            assert!(e < 1e-12, "{name}: {e:e}");
        }
    }

    /// ... and the comparison sees a model whose equations are not the rigid-body ones.
    #[test]
    fn the_comparison_fails_for_a_model_without_coriolis() {
        let v = vehicle("urdf/muav.urdf");
        let wrong = Model::new(&v, 9.81).with_defects(crate::model::PlantedDefects {
            no_coriolis: true,
            ..Default::default()
        });
        let e = discrepancy(&v, &wrong);
        assert!(e > 1e-3, "{e:e}");
    }

    /// The standard parameters of a body: the parallel-axis theorem, checked on a point mass.
    #[test]
    fn standard_parameters_of_a_point_mass_are_its_parallel_axis_inertia() {
        let p = standard_parameters(2.0, &Vector3::new(0.0, 0.0, -0.5), &Matrix3::zeros());
        assert_eq!(&p[..4], &[2.0, 0.0, 0.0, -1.0]);
        assert_eq!(&p[4..], &[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]);
    }
}
