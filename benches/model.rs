//! The analytic model's hot paths (issue 3 targets): one evaluation of f(x, F) (≤ 2 µs), its
//! exact Jacobians with respect to x and F by automatic differentiation (≤ 50 µs), one RK4 step.
//! Issue 14 sets f at ≤ 400 ns; the filters evaluate it four states at a time
//! (`batch::Batch<4>`, see the README's performance section for both figures).
//! Issue 37: f for the hexacopter with a 3-joint arm within 1.5× the quadcopter's with 2.

use criterion::{criterion_group, criterion_main, Criterion};
use muav_validate::model::integrate::Rk4;
use muav_validate::model::jacobian::Jacobians;
use muav_validate::model::Model;
use muav_validate::vehicle::load_urdf;
use std::hint::black_box;
use std::path::Path;

fn model_benches(c: &mut Criterion) {
    let v = load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap();
    let model = Model::new(&v, 9.81);
    let x = [
        0.1, -0.2, 1.0, 0.05, -0.03, 0.2, 0.3, 0.9, 0.1, 0.0, 0.0, 0.2, -0.1, 0.3, 0.5, -0.4,
    ];
    let u = [11.7, 11.6, 11.6, 11.7, 0.1, -0.05];
    let mut data = model.data::<f64>();
    let mut xdot = [0.0; 16];
    c.bench_function("model f(x, F) (n = 2)", |b| {
        b.iter(|| {
            model
                .derivative(black_box(&x), black_box(&u), &mut data, &mut xdot)
                .unwrap()
        })
    });
    let mut jac = Jacobians::new(&model);
    c.bench_function("model Jacobians A, B by AD (n = 2)", |b| {
        b.iter(|| jac.evaluate(&model, black_box(&x), black_box(&u)).unwrap())
    });
    let mut rk = Rk4::new(16);
    c.bench_function("model RK4 step (n = 2)", |b| {
        b.iter(|| {
            let mut xs = x;
            rk.step(&model, &mut data, &mut xs, black_box(&u), 1e-3)
                .unwrap();
            xs
        })
    });
}

/// f(x, F) for the Firefly hexacopter with its 3-joint arm (six rotors, four bodies).
fn hexacopter_f(c: &mut Criterion) {
    let v =
        load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/hexa_firefly.urdf")).unwrap();
    let model = Model::new(&v, 9.81);
    let x = [
        0.1, -0.2, 1.0, 0.05, -0.03, 0.2, 0.3, 0.9, -0.4, 0.1, 0.0, 0.0, 0.2, -0.1, 0.3, 0.5, -0.4,
        0.2,
    ];
    let u = [2.9, 3.0, 2.9, 3.0, 2.95, 2.9, 0.1, -0.05, 0.02];
    let mut data = model.data::<f64>();
    let mut xdot = [0.0; 18];
    c.bench_function("model f(x, F) (hexacopter, n = 3)", |b| {
        b.iter(|| {
            model
                .derivative(black_box(&x), black_box(&u), &mut data, &mut xdot)
                .unwrap()
        })
    });
}

criterion_group!(benches, model_benches, hexacopter_f);
criterion_main!(benches);
