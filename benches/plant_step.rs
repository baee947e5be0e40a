//! One engine step of the paper vehicle (base + 2 links, one substep) at a generic state,
//! bare and with every plant-side effect on; a 20 s flight on the realistic actuators; the
//! margins of one configuration.
//! Targets: issue 2, at most 10 µs per bare step; issue 12, every effect on at most 1.5×
//! the bare step (5.97 µs then), `realistic_actuators` (20 s, truth feedback) at most
//! 0.3 s, `margins` on one configuration at most 60 s on 2 cores.

use criterion::{criterion_group, criterion_main, Criterion};
use muav_validate::experiment::{load_experiment, Feedback};
use muav_validate::plant::actuated::{ActuatedPlant, PlantEffects, RotorDragSpec};
use muav_validate::plant::effects::{DrydenSpec, RotorDynamics};
use muav_validate::plant::{EnginePlant, PlantConfig};
use muav_validate::run::run_experiment;
use muav_validate::vehicle::load_urdf;
use std::hint::black_box;
use std::path::Path;

fn root(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

const X0: [f64; 16] = [
    0.0, 0.0, 1.0, 0.05, -0.03, 0.2, 0.3, 0.9, 0.1, 0.0, 0.0, 0.2, -0.1, 0.3, 0.5, -0.4,
];
const INPUTS: [f64; 6] = [11.7, 11.6, 11.6, 11.7, 0.1, -0.05];

fn plant_step(c: &mut Criterion) {
    let v = load_urdf(&root("urdf/muav.urdf")).unwrap();
    let mut plant = EnginePlant::new(&v, PlantConfig::default()).unwrap();
    plant.set_state(&X0).unwrap();
    c.bench_function("plant_step (base + 2 links, 1 substep)", |b| {
        b.iter(|| plant.step(black_box(&INPUTS)).unwrap())
    });
    c.bench_function("plant_step + state readout", |b| {
        b.iter(|| {
            plant.step(black_box(&INPUTS)).unwrap();
            black_box(plant.state())
        })
    });
}

fn every_effect() -> PlantEffects {
    PlantEffects {
        rotor_dynamics: Some(RotorDynamics {
            tau_up: 0.0125,
            tau_down: 0.025,
            rate_limit: Some(400.0),
        }),
        actuator_delay_steps: 2,
        sensor_latency_steps: Vec::new(),
        rotor_drag: Some(RotorDragSpec {
            in_plane: 1.19e-4,
            axial: 2.32e-4,
            thrust_coefficient: 3.2e-5,
        }),
        body_drag: Some([5e-3, 5e-3, 1e-2]),
        wind: [3.0, 1.0, 0.0],
        turbulence: Some(DrydenSpec::low_altitude(1.0, 5.0, 3.0, 1)),
        ground_effect: true,
        joint_viscous_friction: vec![0.01; 2],
        joint_coulomb_friction: vec![0.02; 2],
        // A failure far beyond the benchmark's steps: its check still runs every step.
        rotor_failures: vec![muav_validate::plant::actuated::RotorFailure {
            rotor: 0,
            time: 1e6,
        }],
    }
}

fn plant_step_with_effects(c: &mut Criterion) {
    let v = load_urdf(&root("urdf/muav.urdf")).unwrap();
    let mut engine = EnginePlant::new(&v, PlantConfig::default()).unwrap();
    engine.set_state(&X0).unwrap();
    let effects = every_effect();
    let mut plant = ActuatedPlant::new(&mut engine, &v, &[], &effects, &INPUTS);
    c.bench_function("plant_step with every effect on", |b| {
        b.iter(|| plant.step(black_box(&INPUTS)).unwrap())
    });
}

fn flights(c: &mut Criterion) {
    let exp = load_experiment(&root("experiments/realistic_actuators.toml")).unwrap();
    let mut group = c.benchmark_group("realistic_actuators");
    group.sample_size(10);
    group.bench_function("20 s flight, truth feedback", |b| {
        b.iter(|| run_experiment(&exp, Feedback::Truth, false).unwrap())
    });
    group.finish();
    let paper = load_experiment(&root("experiments/paper_case.toml")).unwrap();
    let truth = muav_validate::analysis::margins::configure(&paper, Feedback::Truth, None).unwrap();
    let mut group = c.benchmark_group("margins");
    group.sample_size(10);
    group.bench_function("paper_case, truth feedback, every effect", |b| {
        b.iter(|| {
            muav_validate::analysis::margins::margins(
                &truth,
                &muav_validate::analysis::margins::Effect::ALL,
                None,
            )
            .unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, plant_step, plant_step_with_effects, flights);
criterion_main!(benches);
