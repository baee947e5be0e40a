//! Structural properties of the analytic model that hold for any correct Euler–Lagrange model,
//! checked at seeded random states, plus two algorithms cross-checked against each other.

mod common;

use muav_validate::math::rotation::{euler_rate_matrix, rotation_zyx};
use muav_validate::model::christoffel::{coriolis_matrix, mass_matrix_rate};
use muav_validate::model::integrate::Rk4;
use muav_validate::model::jacobian::Jacobians;
use muav_validate::model::Model;
use muav_validate::vehicle::load_urdf;
use nalgebra::{DMatrix, Matrix3};
use num_dual::Dual64;
use rand::{rngs::StdRng, Rng, SeedableRng};
use std::path::Path;

fn model(file: &str, gravity: f64) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    Model::new(&load_urdf(&path).unwrap(), gravity)
}

fn paper_model() -> Model {
    model("urdf/muav.urdf", 9.81)
}

/// A random state away from the Euler singularity (|θ| ≤ 1.2 rad).
fn random_state(rng: &mut StdRng, nq: usize) -> Vec<f64> {
    let mut x = Vec::with_capacity(2 * nq);
    for i in 0..nq {
        x.push(match i {
            0..=2 => rng.random_range(-2.0..2.0),
            4 => rng.random_range(-1.2..1.2),
            _ => rng.random_range(-3.0..3.0),
        });
    }
    for _ in 0..nq {
        x.push(rng.random_range(-2.0..2.0));
    }
    x
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for file in [
        "urdf/muav.urdf",
        "tests/data/arm_1dof.urdf",
        "tests/data/arm_3dof.urdf",
    ] {
        let m = model(file, 9.81);
        let nq = m.layout().nq();
        let mut rng = StdRng::seed_from_u64(1);
        let mut data = m.data::<f64>();
        for _ in 0..200 {
            let x = random_state(&mut rng, nq);
            let b = m.mass_matrix(&x[..nq], &mut data);
            assert!((&b - b.transpose()).norm() <= 1e-14 * b.norm());
            let eig = b.symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "{file}: B not positive definite at {x:?}");
        }
    }
}

#[test]
fn christoffel_coriolis_makes_bdot_minus_2c_skew_and_matches_the_fast_path() {
    let m = paper_model();
    let nq = m.layout().nq();
    let mut rng = StdRng::seed_from_u64(2);
    let mut data = m.data::<f64>();
    for _ in 0..50 {
        let x = random_state(&mut rng, nq);
        let (xi, xi_dot) = x.split_at(nq);
        let c = coriolis_matrix(&m, xi, xi_dot);
        let bdot = mass_matrix_rate(&m, xi, xi_dot);
        let n = &bdot - &c * 2.0;
        // Exact derivatives: only rounding remains (~1e-15 of the entries).
        assert!(
            (&n + n.transpose()).norm() <= 1e-12 * bdot.norm().max(1.0),
            "Ḃ − 2C not skew"
        );
        let fast = m.coriolis_vector(xi, xi_dot, &mut data);
        let slow = &c * nalgebra::DVector::from_column_slice(xi_dot);
        let err = slow
            .iter()
            .zip(&fast)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            err <= 1e-12 * slow.amax().max(1.0),
            "C ξ̇ fast path differs by {err:.3e}"
        );
    }
}

#[test]
fn gravity_vector_is_the_gradient_of_the_potential() {
    let m = paper_model();
    let nq = m.layout().nq();
    let mut rng = StdRng::seed_from_u64(3);
    let mut data = m.data::<f64>();
    let mut ddata = m.data::<Dual64>();
    for _ in 0..50 {
        let x = random_state(&mut rng, nq);
        let g = m.gravity_vector(&x[..nq], &mut data);
        for k in 0..nq {
            let xi: Vec<Dual64> = (0..nq)
                .map(|i| {
                    if i == k {
                        Dual64::from_re(x[i]).derivative()
                    } else {
                        Dual64::from_re(x[i])
                    }
                })
                .collect();
            let zeros = vec![Dual64::from_re(0.0); nq];
            m.kinematics(&xi, &zeros, &mut ddata);
            let du = m.potential_energy(&ddata).eps;
            assert!(
                (du - g[k]).abs() < 1e-12 * g[0..3].iter().fold(1.0, |a: f64, b| a.max(b.abs())),
                "∂U/∂ξ_{k} = {du} vs g = {}",
                g[k]
            );
        }
    }
}

/// Eq. (27)–(28): the input map is R̄ N with R̄ = diag(R_b, Qᵀ, I), N = diag(Ω, I) and the
/// paper's Ω for rotors at distance l with yaw coefficient c.
#[test]
fn input_map_equals_the_papers_r_bar_n() {
    let m = paper_model();
    let (l, c) = (0.33, 8.004e-4);
    let omega = DMatrix::from_row_slice(
        6,
        4,
        &[
            0., 0., 0., 0., 0., 0., 0., 0., 1., 1., 1., 1., 0., -l, 0., l, -l, 0., l, 0., -c, c,
            -c, c,
        ],
    );
    let mut n = DMatrix::zeros(8, 6);
    n.view_mut((0, 0), (6, 4)).copy_from(&omega);
    n[(6, 4)] = 1.0;
    n[(7, 5)] = 1.0;
    let mut rng = StdRng::seed_from_u64(4);
    for _ in 0..50 {
        let x = random_state(&mut rng, 8);
        let r = rotation_zyx(x[3], x[4], x[5]);
        let q: Matrix3<f64> = r.transpose() * euler_rate_matrix(x[4], x[5]);
        let mut r_bar = DMatrix::zeros(8, 8);
        r_bar.view_mut((0, 0), (3, 3)).copy_from(&r);
        r_bar.view_mut((3, 3), (3, 3)).copy_from(&q.transpose());
        r_bar[(6, 6)] = 1.0;
        r_bar[(7, 7)] = 1.0;
        let expected = r_bar * &n;
        let got = m.input_matrix(&x[..8]);
        assert!(
            (&got - &expected).amax() < 1e-14,
            "input map differs:\n{got}\n{expected}"
        );
    }
}

/// Torque-free, gravity-free motion: RK4 at dt = 1e-3 keeps energy and both momenta to 1e-8
/// relative over 10 s (its local error is O((ω dt)⁵) ≈ 1e-13 per step for ω ~ 3 rad/s).
#[test]
fn rk4_model_conserves_energy_and_momenta() {
    let m = model("urdf/muav.urdf", 0.0);
    let mut x = vec![
        0.1, -0.2, 1.0, 0.2, -0.1, 0.3, 0.4, -0.6, 0.3, -0.2, 0.1, 0.8, -0.5, 1.2, 2.0, -3.0,
    ];
    let mut data = m.data::<f64>();
    let invariants = |x: &[f64], data: &mut muav_validate::model::ModelData<f64>| {
        m.kinematics(&x[..8], &x[8..], data);
        let (p, h) = m.momenta(data);
        (m.kinetic_energy(data), p, h)
    };
    let (e0, p0, h0) = invariants(&x, &mut data);
    let mut rk = Rk4::new(16);
    for _ in 0..10_000 {
        rk.step(&m, &mut data, &mut x, &[0.0; 6], 1e-3).unwrap();
    }
    let (e, p, h) = invariants(&x, &mut data);
    let drift = [
        ((e - e0) / e0).abs(),
        (p - p0).norm() / p0.norm(),
        (h - h0).norm() / h0.norm(),
    ];
    println!(
        "RK4 model drift over 10 s at dt = 1e-3: KE {:.2e}, P {:.2e}, H {:.2e}",
        drift[0], drift[1], drift[2]
    );
    assert!(drift.iter().all(|d| *d < 1e-8), "{drift:?}");
}

/// The kinetic energy computed body by body equals ½ ξ̇ᵀ B ξ̇ (two algorithms).
#[test]
fn kinetic_energy_matches_the_mass_matrix_quadratic_form() {
    let m = paper_model();
    let mut rng = StdRng::seed_from_u64(5);
    let mut data = m.data::<f64>();
    for _ in 0..50 {
        let x = random_state(&mut rng, 8);
        let b = m.mass_matrix(&x[..8], &mut data);
        let v = nalgebra::DVector::from_column_slice(&x[8..]);
        let quad = 0.5 * (v.transpose() * &b * &v)[0];
        m.kinematics(&x[..8], &x[8..], &mut data);
        let ke = m.kinetic_energy(&data);
        assert!((quad - ke).abs() < 1e-12 * ke.max(1.0));
    }
}

/// AD Jacobians against central finite differences (truncation O(h²) ≈ 1e-10 at h = 1e-5,
/// rounding ≈ 1e-16/h = 1e-11 per unit of f: 1e-6 relative is a safe bound).
#[test]
fn ad_jacobians_match_central_differences() {
    let m = paper_model();
    let mut rng = StdRng::seed_from_u64(6);
    let mut data = m.data::<f64>();
    let mut jac = Jacobians::new(&m);
    for _ in 0..10 {
        let x = random_state(&mut rng, 8);
        let u = common::random_hover_inputs(&mut rng);
        jac.evaluate(&m, &x, &u).unwrap();
        let h = 1e-5;
        let f = |x: &[f64], u: &[f64], data: &mut muav_validate::model::ModelData<f64>| {
            let mut out = vec![0.0; 16];
            m.derivative(x, u, data, &mut out).unwrap();
            out
        };
        let scale = jac.a.amax().max(jac.b.amax()).max(1.0);
        for col in 0..22 {
            let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u.clone(), u.clone());
            if col < 16 {
                xp[col] += h;
                xm[col] -= h;
            } else {
                up[col - 16] += h;
                um[col - 16] -= h;
            }
            let fp = f(&xp, &up, &mut data);
            let fm = f(&xm, &um, &mut data);
            for row in 0..16 {
                let fd = (fp[row] - fm[row]) / (2.0 * h);
                let ad = if col < 16 {
                    jac.a[(row, col)]
                } else {
                    jac.b[(row, col - 16)]
                };
                assert!(
                    (fd - ad).abs() < 1e-6 * scale,
                    "({row}, {col}): AD {ad} vs FD {fd}"
                );
            }
        }
    }
}
