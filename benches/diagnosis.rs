//! The diagnosis of the paper's vehicle (issue 36's target: within 30 s on 2 cores): the
//! identification flights on the engine and the fit, hypotheses and search, for a model with
//! its second link 5 % heavy.

use criterion::{criterion_group, criterion_main, Criterion};
use muav_validate::analysis::diagnosis::{diagnose, diagnose_recorded, record};
use muav_validate::model::Model;
use muav_validate::vehicle::load_urdf;
use std::hint::black_box;

fn diagnosis(c: &mut Criterion) {
    let plant = load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf"))
        .unwrap();
    let mut wrong = plant.clone();
    wrong.bodies[2].inertial.mass *= 1.05;
    let model = Model::new(&wrong, 9.81);
    let mut group = c.benchmark_group("diagnosis");
    group.sample_size(10);
    group.bench_function("paper_vehicle_flights_and_fit", |b| {
        b.iter(|| black_box(diagnose(&plant, &model, &wrong, None).unwrap()))
    });
    group.bench_function("paper_vehicle_flights", |b| {
        b.iter(|| black_box(record(&plant, &wrong, 9.81).unwrap()))
    });
    let recorded = record(&plant, &wrong, 9.81).unwrap();
    group.bench_function("paper_vehicle_fit", |b| {
        b.iter(|| black_box(diagnose_recorded(&recorded, &model, &wrong).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, diagnosis);
criterion_main!(benches);
