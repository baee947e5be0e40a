//! Control hot paths (issue 4 targets): CARE and DARE on the 22-state LQR-I problem
//! (≤ 2 ms each), one controller update, and a whole 20 s paper-case run with true-state
//! feedback, engine at 1 kHz and control at 100 Hz (≤ 0.3 s).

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
    let mut u = vec![0.0; model.layout().nu()];
    c.bench_function("LQR-I controller update", |b| {
        b.iter(|| {
            let input = ControlInput {
                time: black_box(1.0),
                state: black_box(&x),
                disturbance: None,
                reference: &reference,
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

criterion_group!(benches, control);
criterion_main!(benches);
