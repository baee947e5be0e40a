//! Control hot paths (issue 4 targets): CARE and DARE on the 22-state LQR-I problem
//! (≤ 2 ms each), one controller update, and a whole 20 s paper-case run with true-state
//! feedback, engine at 1 kHz and control at 100 Hz (≤ 0.3 s). Issue 37: the prioritised
//! allocation under thrust limits for eight rotors (≤ 20 µs), warm and cold, and for four (the
//! closed form).

use criterion::{criterion_group, criterion_main, Criterion};
use muav_validate::control::linearize::{discretize, linearize};
use muav_validate::control::lqr::{integrated_outputs, AugmentedSystems, ControllerKind};
use muav_validate::control::riccati::{solve_care, solve_dare};
use muav_validate::control::{ControlInput, Controller};
use muav_validate::experiment::{load_experiment, Feedback};
use muav_validate::model::Model;
use muav_validate::run::run_experiment;
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::path::Path;

fn control(c: &mut Criterion) {
    let exp =
        load_experiment(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/paper_case.toml"))
            .unwrap();
    let model = Model::new(&exp.model_vehicle, 9.81);
    let controller = exp.controller(&model).unwrap();
    let trim = &controller.trims()[0];
    let lin = linearize(&model, &trim.state, &trim.inputs).unwrap();
    let d = discretize(&lin.a, &lin.b, 0.01).unwrap();
    let measured = integrated_outputs(&model.layout());
    let aug = AugmentedSystems::new(&lin, &d, &measured, ControllerKind::LqrI);
    let (ac, bc, ad, bd) = (&aug.a_c, &aug.b_c, &aug.a_d, &aug.b_d);
    let q = DMatrix::from_diagonal(&DVector::from_vec(exp.controller.weights.q_diagonal()));
    let r = DMatrix::from_diagonal(&DVector::from_vec(exp.controller.weights.input.clone()));
    c.bench_function("CARE 22-state LQR-I", |b| {
        b.iter(|| solve_care(black_box(ac), bc, &q, &r).unwrap())
    });
    c.bench_function("DARE 22-state LQR-I", |b| {
        b.iter(|| solve_dare(black_box(ad), bd, &q, &r).unwrap())
    });

    let mut ctl = controller;
    let x = exp.initial_state.clone();
    let reference = exp.reference.setpoint(&model.layout(), 1.0);
    let jets = exp.reference.jets(1.0);
    let mut u = vec![0.0; model.layout().nu()];
    c.bench_function("LQR-I controller update", |b| {
        b.iter(|| {
            let input = ControlInput {
                time: black_box(1.0),
                state: black_box(&x),
                disturbance: None,
                reference: &reference,
                derivatives: &jets,
            };
            ctl.update(&input, &mut u).unwrap()
        })
    });

    // Truth feedback without the estimator (the paper case's UKF is benchmarked in
    // benches/estimators.rs).
    let mut truth = exp.clone();
    truth.estimator = None;
    let mut group = c.benchmark_group("paper case");
    group.sample_size(10);
    group.bench_function(
        "20 s run, truth feedback, engine 1 kHz, control 100 Hz",
        |b| b.iter(|| run_experiment(black_box(&truth), Feedback::Truth, false).unwrap()),
    );
    group.finish();
}

/// A coaxial octocopter's allocation matrix: four arms of 0.3 m, two rotors on each (upper
/// and lower, opposite spins), rows Fx Fy Fz Mx My Mz.
fn coaxial_octocopter() -> DMatrix<f64> {
    let mut a = DMatrix::zeros(6, 8);
    for k in 0..8 {
        let angle = (45.0 + 90.0 * (k / 2) as f64).to_radians();
        let (x, y) = (0.3 * angle.cos(), 0.3 * angle.sin());
        let sigma = if (k + k / 2) % 2 == 0 { -1.0 } else { 1.0 };
        a[(2, k)] = 1.0;
        a[(3, k)] = y;
        a[(4, k)] = -x;
        a[(5, k)] = sigma * 0.016;
    }
    a
}

fn allocation(c: &mut Criterion) {
    use muav_validate::control::allocation::PrioritisedAllocation;
    let a = coaxial_octocopter();
    let mut alloc = PrioritisedAllocation::new(&a, &[0.0; 8], &[10.0; 8]);
    // A hover at 5 N per rotor with a yaw demand that pushes four rotors past their limit:
    // the first level (yaw scaled) decides.
    let command: Vec<f64> = (0..8)
        .map(|k| if (k + k / 2) % 2 == 0 { 11.0 } else { 1.0 })
        .collect();
    // Warm: the same saturated command on every step, so each call starts from the last
    // one's set of rotors on a limit (a flight saturated over several control steps).
    c.bench_function("allocation under limits (8 rotors, yaw saturated)", |b| {
        let mut t = command.clone();
        b.iter(|| {
            t.copy_from_slice(&command);
            alloc.limit(black_box(&mut t));
            black_box(t[0])
        })
    });
    // Cold: every call starts with every rotor free (the first saturated step).
    c.bench_function(
        "allocation under limits (8 rotors, yaw saturated, cold)",
        |b| {
            let mut t = command.clone();
            b.iter(|| {
                t.copy_from_slice(&command);
                alloc.forget_warm_start();
                alloc.limit(black_box(&mut t));
                black_box(t[0])
            })
        },
    );
    assert_eq!(
        alloc.last_path(),
        muav_validate::control::allocation::AllocationPath::ActiveSet,
        "the benchmark's programme is answered by the active-set solver"
    );
    let mut quad = DMatrix::zeros(6, 4);
    for (k, (x, y, sigma)) in [
        (0.33, 0.0, -1.0),
        (0.0, -0.33, 1.0),
        (-0.33, 0.0, -1.0),
        (0.0, 0.33, 1.0),
    ]
    .into_iter()
    .enumerate()
    {
        quad[(2, k)] = 1.0;
        quad[(3, k)] = y;
        quad[(4, k)] = -x;
        quad[(5, k)] = sigma * 8e-4;
    }
    let mut alloc4 = PrioritisedAllocation::new(&quad, &[0.0; 4], &[25.0; 4]);
    let command4 = [26.0, 10.0, 26.0, 10.0];
    c.bench_function("allocation under limits (4 rotors, closed form)", |b| {
        b.iter(|| {
            let mut t = command4;
            alloc4.limit(black_box(&mut t));
            t
        })
    });
}

criterion_group!(benches, control, allocation);
criterion_main!(benches);
