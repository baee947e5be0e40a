//! One engine step of the paper vehicle (base + 2 links, one substep) at a generic state.
//! Target (issue 2): at most 10 µs per step.

use criterion::{criterion_group, criterion_main, Criterion};
use muav_validate::plant::{EnginePlant, PlantConfig};
use muav_validate::vehicle::load_urdf;
use std::hint::black_box;
use std::path::Path;

fn plant_step(c: &mut Criterion) {
    let v = load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap();
    let mut plant = EnginePlant::new(&v, PlantConfig::default()).unwrap();
    let x0 = [
        0.0, 0.0, 1.0, 0.05, -0.03, 0.2, 0.3, 0.9, 0.1, 0.0, 0.0, 0.2, -0.1, 0.3, 0.5, -0.4,
    ];
    plant.set_state(&x0).unwrap();
    let inputs = [11.7, 11.6, 11.6, 11.7, 0.1, -0.05];
    c.bench_function("plant_step (base + 2 links, 1 substep)", |b| {
        b.iter(|| plant.step(black_box(&inputs)).unwrap())
    });
    c.bench_function("plant_step + state readout", |b| {
        b.iter(|| {
            plant.step(black_box(&inputs)).unwrap();
            black_box(plant.state())
        })
    });
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
