//! Trim, linearization, discretization, controllability and the Riccati solutions of the
//! paper's 22-state LQR-I problem.

use muav_validate::control::linearize::{discretize, linearize, LinearizeError};
use muav_validate::control::lqr::{
    design_lqr, AugmentedSystems, ControllerKind, DesignDomain, DesignError, LqrWeights,
};
use muav_validate::control::riccati::{
    care_relative_residual, dare_relative_residual, solve_care, solve_dare,
};
use muav_validate::control::trim::{static_trim, InputLimits, TrimError};
use muav_validate::experiment::load_experiment;
use muav_validate::model::Model;
use muav_validate::vehicle::{load_urdf, Vehicle};
use nalgebra::DMatrix;
use std::path::Path;

fn file(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn paper() -> (Vehicle, Model) {
    let v = load_urdf(&file("urdf/muav.urdf")).unwrap();
    let m = Model::new(&v, 9.81);
    (v, m)
}

fn paper_weights() -> LqrWeights {
    let exp = load_experiment(&file("experiments/paper_case.toml")).unwrap();
    exp.controller.weights
}

#[test]
fn trim_at_the_paper_reference_is_an_equilibrium() {
    let (v, m) = paper();
    let t = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.0,
        &[0.0, std::f64::consts::FRAC_PI_2],
    )
    .unwrap();
    println!("trim residual {:.3e}, F* = {:?}", t.residual, t.inputs);
    // Rounding of an O(10 m/s²) balance.
    assert!(t.residual < 1e-12);
    // The bent elbow moves the CoM aft (−X): rotor 3 (aft) carries more than rotor 1.
    assert!(t.inputs[2] > t.inputs[0]);
    // Joint holding torques balance the link weights: joint 2 holds link 2 horizontal.
    assert!((t.inputs[5] - 0.2 * 9.81 * 0.1).abs() < 1e-12);
}

#[test]
fn infeasible_trim_names_the_rotor_and_the_excess() {
    let v = load_urdf(&file("urdf/muav.urdf")).unwrap();
    let m = Model::new(&v, 30.0);
    let err = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0; 3],
        0.0,
        &[0.0, 0.0],
    )
    .unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, TrimError::InputOutOfRange { .. }));
    assert!(msg.contains("rotor_1") && msg.contains("[0, 25]"), "{msg}");
}

#[test]
fn linearization_refuses_a_point_that_is_not_an_equilibrium() {
    let (v, m) = paper();
    let t = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.0,
        &[0.0, 0.0],
    )
    .unwrap();
    assert!(linearize(&m, &t.state, &t.inputs).is_ok());
    let mut off = t.inputs.clone();
    off[0] += 0.1;
    let err = linearize(&m, &t.state, &off).unwrap_err();
    assert!(
        matches!(err, LinearizeError::NotAnEquilibrium { .. }),
        "{err}"
    );
    println!("{err}");
}

/// The AD linearization at the trim against central finite differences of f.
#[test]
fn linearization_matches_central_differences_at_the_trim() {
    let (v, m) = paper();
    let t = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.3,
        &[0.2, 1.2],
    )
    .unwrap();
    let lin = linearize(&m, &t.state, &t.inputs).unwrap();
    let mut data = m.data::<f64>();
    let f = |x: &[f64], u: &[f64], d: &mut muav_validate::model::ModelData<f64>| {
        let mut o = vec![0.0; 16];
        m.derivative(x, u, d, &mut o).unwrap();
        o
    };
    let h = 1e-6;
    let mut worst = 0.0f64;
    for col in 0..22 {
        let (mut xp, mut xm, mut up, mut um) = (
            t.state.clone(),
            t.state.clone(),
            t.inputs.clone(),
            t.inputs.clone(),
        );
        if col < 16 {
            xp[col] += h;
            xm[col] -= h;
        } else {
            up[col - 16] += h;
            um[col - 16] -= h;
        }
        let (fp, fm) = (f(&xp, &up, &mut data), f(&xm, &um, &mut data));
        for row in 0..16 {
            let fd = (fp[row] - fm[row]) / (2.0 * h);
            let ad = if col < 16 {
                lin.a[(row, col)]
            } else {
                lin.b[(row, col - 16)]
            };
            worst = worst.max((fd - ad).abs());
        }
    }
    println!("max |A,B (AD) − central differences| = {worst:.3e}");
    // O(h²) truncation (~1e-12) plus rounding ~1e-16·|f|/h ≈ 1e-9.
    assert!(worst < 1e-7);
}

/// ZOH: A_d = e^{A dt}, B_d = ∫ e^{As} ds B, checked against RK4 of ẋ = A x + B u with u held.
#[test]
fn zoh_discretization_matches_integration_of_the_linear_system() {
    let (v, m) = paper();
    let t = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.0,
        &[0.0, 0.5],
    )
    .unwrap();
    let lin = linearize(&m, &t.state, &t.inputs).unwrap();
    let dt = 0.01;
    let d = discretize(&lin.a, &lin.b, dt).unwrap();
    let n = 16;
    // Columns: free response of each unit state, forced response of each unit input.
    let rhs = |x: &DMatrix<f64>, u: &DMatrix<f64>| &lin.a * x + &lin.b * u;
    let steps = 1000;
    let h = dt / steps as f64;
    let mut x = DMatrix::<f64>::identity(n, n);
    let zero_u = DMatrix::zeros(6, n);
    let mut xf = DMatrix::<f64>::zeros(n, 6);
    let unit_u = DMatrix::<f64>::identity(6, 6);
    for _ in 0..steps {
        let k1 = rhs(&x, &zero_u);
        let k2 = rhs(&(&x + &k1 * (h / 2.0)), &zero_u);
        let k3 = rhs(&(&x + &k2 * (h / 2.0)), &zero_u);
        let k4 = rhs(&(&x + &k3 * h), &zero_u);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        let g1 = rhs(&xf, &unit_u);
        let g2 = rhs(&(&xf + &g1 * (h / 2.0)), &unit_u);
        let g3 = rhs(&(&xf + &g2 * (h / 2.0)), &unit_u);
        let g4 = rhs(&(&xf + &g3 * h), &unit_u);
        xf += (g1 + g2 * 2.0 + g3 * 2.0 + g4) * (h / 6.0);
    }
    let ea = (&d.a - &x).amax();
    let eb = (&d.b - &xf).amax();
    println!("ZOH vs RK4: |ΔA_d| {ea:.3e}, |ΔB_d| {eb:.3e}");
    // RK4 at h = 1e-5 s is exact to ~1e-15 here; the Padé exponential to ~1e-14.
    assert!(ea < 1e-12 && eb < 1e-12);
}

#[test]
fn paper_case_is_controllable_plain_and_augmented() {
    let (v, m) = paper();
    let t = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.0,
        &[0.0, std::f64::consts::FRAC_PI_2],
    )
    .unwrap();
    let d = design_lqr(
        &m,
        &t,
        &paper_weights(),
        ControllerKind::LqrI,
        DesignDomain::Discrete,
        0.01,
    )
    .unwrap();
    assert_eq!(
        (d.controllability_plain.rank, d.controllability_plain.states),
        (16, 16)
    );
    assert_eq!(
        (
            d.controllability_augmented.rank,
            d.controllability_augmented.states
        ),
        (22, 22)
    );
}

#[test]
fn uncontrollable_yaw_is_reported_with_its_mode() {
    // The loader refuses the vehicle: no rotor command makes a yaw moment.
    let refused = load_urdf(&file("tests/data/no_yaw_moment.urdf")).unwrap_err();
    let msg = refused.to_string();
    assert!(
        msg.contains("not controllable") && msg.contains("Mz"),
        "{msg}"
    );
    // Built in code (the loader's check bypassed), the same vehicle reaches the design, which
    // must then say what is wrong.
    let mut v = load_urdf(&file("urdf/muav.urdf")).unwrap();
    for r in &mut v.rotors {
        r.yaw_moment_coefficient = 0.0;
    }
    let m = Model::new(&v, 9.81);
    // static_trim refuses this vehicle (its input map is singular: rank 5 of 6) ...
    let err = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.0,
        &[0.0, 0.0],
    )
    .unwrap_err();
    assert!(
        matches!(err, TrimError::SingularInputMap { rank: 5, needed: 6 }),
        "{err}"
    );
    // ... but the arm-down hover is still an equilibrium (equal thrusts, no joint torque); the
    // design must then name the uncontrollable yaw modes (a double eigenvalue at 0).
    let hover = 4.74 * 9.81 / 4.0;
    let mut state = vec![0.0; 16];
    state[2] = 2.0;
    let t = muav_validate::control::trim::Trim {
        state,
        inputs: vec![hover, hover, hover, hover, 0.0, 0.0],
        residual: 0.0,
    };
    let err = design_lqr(
        &m,
        &t,
        &paper_weights(),
        ControllerKind::LqrI,
        DesignDomain::Discrete,
        0.01,
    )
    .unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, DesignError::Uncontrollable { .. }));
    assert!(
        msg.contains("rank 14 of 16") && msg.contains("uncontrollable mode"),
        "{msg}"
    );
}

/// CARE and DARE on the paper's 22-state LQR-I problem: relative residual ≤ 1e-10, P
/// symmetric positive semidefinite, closed loop strictly stable.
#[test]
fn riccati_solutions_of_the_22_state_problem() {
    let (v, m) = paper();
    let t = static_trim(
        &m,
        &InputLimits::from_vehicle(&v),
        [0.0, 0.0, 2.0],
        0.0,
        &[0.0, std::f64::consts::FRAC_PI_2],
    )
    .unwrap();
    let lin = linearize(&m, &t.state, &t.inputs).unwrap();
    let d = discretize(&lin.a, &lin.b, 0.01).unwrap();
    let measured = [0usize, 1, 2, 5, 6, 7];
    let aug = AugmentedSystems::new(&lin, &d, &measured, ControllerKind::LqrI);
    let (ac, bc, ad, bd) = (&aug.a_c, &aug.b_c, &aug.a_d, &aug.b_d);
    let w = paper_weights();
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.q_diagonal()));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.input.clone()));
    let care = solve_care(ac, bc, &q, &r).unwrap();
    let dare = solve_dare(ad, bd, &q, &r).unwrap();
    let rc = care_relative_residual(ac, bc, &q, &r, &care.p);
    let rd = dare_relative_residual(ad, bd, &q, &r, &dare.p);
    println!("CARE relative residual {rc:.3e}, DARE relative residual {rd:.3e}");
    assert!(rc <= 1e-10 && rd <= 1e-10);
    for p in [&care.p, &dare.p] {
        assert!((p - p.transpose()).amax() <= 1e-12 * p.amax());
        assert!(p.clone().symmetric_eigen().eigenvalues.min() >= -1e-12 * p.amax());
    }
    let cl_c = (ac - bc * &care.k).complex_eigenvalues();
    let cl_d = (ad - bd * &dare.k).complex_eigenvalues();
    let max_re = cl_c.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    let rho = cl_d.iter().map(|l| l.norm()).fold(0.0, f64::max);
    println!("continuous closed loop max Re λ = {max_re:.4e}; sampled closed loop spectral radius {rho:.6}");
    assert!(max_re < 0.0 && rho < 1.0);
}
