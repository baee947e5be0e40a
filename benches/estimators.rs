//! Estimator hot paths (issue 5 targets): one predict + update for n = 16 with RK4
//! prediction for every filter (UKF ≤ 150 µs), and a whole 20 s paper case with UKF feedback
//! (≤ 0.5 s). Issue 14: the UKF step ≤ 50 µs, with disturbance states ≤ 80 µs, the EKF step
//! ≤ 50 µs, the paper case ≤ 200 ms; issue 11: the disturbance-aware step ≤ 150 µs, one IMU
//! update ≤ 20 µs, the 20 s `paper_case_imu` run ≤ 1 s; issue 38: the 20 s `circle_tracking`
//! run with the same filter within 1.2× of `paper_case_imu`'s.

use criterion::{criterion_group, criterion_main, Criterion};
use muav_validate::estimate::{build_estimator, Estimate, Measurement};
use muav_validate::experiment::{load_experiment, Feedback};
use muav_validate::model::Model;
use muav_validate::run::run_experiment;
use muav_validate::sensor::{pose::pose_channels, Sensor};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::path::Path;

fn estimators(c: &mut Criterion) {
    let exp =
        load_experiment(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/paper_case.toml"))
            .unwrap();
    let model = Model::new(&exp.model_vehicle, 9.81);
    let spec = exp.estimator.clone().unwrap();
    let x0 = DVector::from_vec(exp.initial_state.clone());
    let p0 = DMatrix::from_diagonal(&DVector::from_vec(spec.initial_variance.clone()));
    let y: Vec<f64> = pose_channels(&model.layout())
        .iter()
        .map(|&i| exp.initial_state[i] + 0.01)
        .collect();
    let mut sensors = muav_validate::run::file_sensors(&exp, &model).unwrap();
    let u = [11.0, 12.0, 11.5, 12.2, 0.1, 0.2];
    for (kind, sqrt) in muav_validate::run::compare::variants() {
        let mut cfg = spec.config.clone();
        cfg.kind = kind;
        cfg.sqrt = sqrt;
        let views: Vec<&dyn Sensor> = sensors.iter().map(|s| s.as_ref()).collect();
        let mut f = build_estimator(&model, &cfg, &views).unwrap();
        let name = format!("{} predict + update (n = 16, RK4)", f.name());
        c.bench_function(&name, |b| {
            b.iter(|| {
                let e = Estimate {
                    x: x0.clone(),
                    p: p0.clone(),
                };
                let e = f.predict(black_box(e), &u, 0.01).unwrap();
                let m = Measurement {
                    index: 0,
                    sensor: sensors[0].as_mut(),
                    y: black_box(&y),
                    inputs: &u,
                };
                f.update(e, m, 0.01).unwrap()
            })
        });
    }
    disturbance_and_imu(c);
    let mut group = c.benchmark_group("paper case");
    group.sample_size(10);
    group.bench_function(
        "20 s run, UKF feedback, engine 1 kHz, control and UKF 100 Hz",
        |b| b.iter(|| run_experiment(black_box(&exp), Feedback::Estimate, false).unwrap()),
    );
    group.finish();
}

/// The disturbance-aware UKF (every component: n = 16 + 6 + n_joints = 24) with the paper's
/// sensors; one IMU update of paper_case_imu's filter; the 20 s paper_case_imu run.
fn disturbance_and_imu(c: &mut Criterion) {
    use muav_validate::estimate::AugmentationConfig;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let exp = load_experiment(&root.join("experiments/paper_case.toml")).unwrap();
    let model = Model::new(&exp.model_vehicle, 9.81);
    let layout = model.layout();
    let spec = exp.estimator.clone().unwrap();
    let mut sensors = muav_validate::run::file_sensors(&exp, &model).unwrap();
    let mut cfg = spec.config.clone();
    cfg.augmentation = AugmentationConfig {
        disturbance: (0..layout.nq()).map(|c| (c, 1e-3)).collect(),
        payload: None,
        sensor_bias: Vec::new(),
    };
    let views: Vec<&dyn Sensor> = sensors.iter().map(|s| s.as_ref()).collect();
    let mut f = build_estimator(&model, &cfg, &views).unwrap();
    let n = layout.nx() + layout.nq();
    let mut x0 = exp.initial_state.clone();
    x0.resize(n, 0.0);
    let mut p0 = spec.initial_variance.clone();
    p0.resize(n, 0.04);
    let (x0, p0) = (
        DVector::from_vec(x0),
        DMatrix::from_diagonal(&DVector::from_vec(p0)),
    );
    let y: Vec<f64> = pose_channels(&layout)
        .iter()
        .map(|&i| exp.initial_state[i] + 0.01)
        .collect();
    let u = [11.0, 12.0, 11.5, 12.2, 0.1, 0.2];
    c.bench_function(
        "ukf-cholesky with disturbance states, predict + update (n = 24, RK4)",
        |b| {
            b.iter(|| {
                let e = Estimate {
                    x: x0.clone(),
                    p: p0.clone(),
                };
                let e = f.predict(black_box(e), &u, 0.01).unwrap();
                let m = Measurement {
                    index: 0,
                    sensor: sensors[0].as_mut(),
                    y: black_box(&y),
                    inputs: &u,
                };
                f.update(e, m, 0.01).unwrap()
            })
        },
    );
    // The IMU update of paper_case_imu's filter at its first estimate.
    let imu_exp = load_experiment(&root.join("experiments/paper_case_imu.toml")).unwrap();
    let mut sensors = muav_validate::run::file_sensors(&imu_exp, &model).unwrap();
    let setup = muav_validate::run::file_estimator(&imu_exp, &model, &mut sensors)
        .unwrap()
        .unwrap();
    let (mut f, initial) = (setup.estimator, setup.initial);
    let y_imu = [0.0, 0.0, 0.0, 0.0, 0.0, 9.81];
    c.bench_function(
        &format!("{} IMU update (n = {})", f.name(), initial.x.len()),
        |b| {
            b.iter(|| {
                let m = Measurement {
                    index: 1,
                    sensor: sensors[1].as_mut(),
                    y: black_box(&y_imu),
                    inputs: &u,
                };
                f.update(initial.clone(), m, 0.01).unwrap()
            })
        },
    );
    // One predict + IMU update of estimated_payload's filter (the payload mass a state),
    // at the converged mass.
    let payload_exp = load_experiment(&root.join("experiments/estimated_payload.toml")).unwrap();
    let mut payload_sensors = muav_validate::run::file_sensors(&payload_exp, &model).unwrap();
    let setup = muav_validate::run::file_estimator(&payload_exp, &model, &mut payload_sensors)
        .unwrap()
        .unwrap();
    let (mut payload_filter, mut loaded) = (setup.estimator, setup.initial);
    let mass = loaded.x.len() - 1;
    loaded.x[mass] = 0.5;
    loaded.p[(mass, mass)] = 1e-6;
    c.bench_function(
        &format!(
            "{} with a payload mass state, predict + IMU update (n = {})",
            payload_filter.name(),
            loaded.x.len()
        ),
        |b| {
            b.iter(|| {
                let e = payload_filter
                    .predict(black_box(loaded.clone()), &u, 0.005)
                    .unwrap();
                let m = Measurement {
                    index: 1,
                    sensor: payload_sensors[1].as_mut(),
                    y: black_box(&y_imu),
                    inputs: &u,
                };
                payload_filter.update(e, m, 0.005).unwrap()
            })
        },
    );
    let mut group = c.benchmark_group("paper case with the IMU");
    group.sample_size(10);
    group.bench_function(
        "20 s run, disturbance-aware UKF + IMU at 200 Hz, engine 1 kHz",
        |b| b.iter(|| run_experiment(black_box(&imu_exp), Feedback::Estimate, false).unwrap()),
    );
    // Issue 38: the 20 s circle with the same filter, within 1.2× of the hover above (the
    // trajectory's trim is tabulated once per run, then looked up at each control step).
    let circle = load_experiment(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/circle_tracking.toml"),
    )
    .unwrap();
    group.bench_function(
        "20 s circle_tracking, disturbance-aware UKF + IMU at 200 Hz, engine 1 kHz",
        |b| b.iter(|| run_experiment(black_box(&circle), Feedback::Estimate, false).unwrap()),
    );
    group.finish();
}

/// Issue 37: the UKF step (RK4 prediction and a pose update) for the Firefly hexacopter with
/// its 3-joint arm (n = 18, six rotors), with the paper case's filter settings.
fn hexacopter_ukf(c: &mut Criterion) {
    use muav_validate::sensor::pose::PoseSensor;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let exp = load_experiment(&root.join("experiments/paper_case.toml")).unwrap();
    let v = muav_validate::vehicle::load_urdf(&root.join("urdf/hexa_firefly.urdf")).unwrap();
    let model = Model::new(&v, 9.81);
    let l = model.layout();
    let mut x = vec![0.0; l.nx()];
    x[l.position().start + 2] = 2.0;
    let x0 = DVector::from_vec(x);
    let p0 = DMatrix::from_diagonal_element(l.nx(), l.nx(), 1e-4);
    let channels = pose_channels(&l);
    let y: Vec<f64> = channels.iter().map(|&i| x0[i] + 0.01).collect();
    let variance: Vec<f64> = channels
        .iter()
        .map(|&i| if l.is_angular(i) { 3e-5 } else { 1e-4 })
        .collect();
    let mut pose = PoseSensor::new(&l, 0.01, &variance, 0.0, 1);
    let hover = v.hover_thrust_per_rotor(9.81);
    let mut u = vec![hover; v.n_rotors()];
    u.extend([0.05, 0.02, 0.0]);
    // The paper case's filter settings, with Q* and R* sized for this vehicle.
    let mut cfg = exp.estimator.clone().unwrap().config;
    cfg.process_noise = muav_validate::estimate::paper_process_noise(l.nx());
    cfg.measurement_noise = vec![muav_validate::sensor::pose::paper_measurement_noise(&l)];
    let views: Vec<&dyn Sensor> = vec![&pose];
    let mut f = build_estimator(&model, &cfg, &views).unwrap();
    c.bench_function(
        &format!(
            "hexacopter {} predict + update (n = {}, RK4)",
            f.name(),
            l.nx()
        ),
        |b| {
            b.iter(|| {
                let e = Estimate {
                    x: x0.clone(),
                    p: p0.clone(),
                };
                let e = f.predict(black_box(e), &u, 0.01).unwrap();
                let m = Measurement {
                    index: 0,
                    sensor: &mut pose,
                    y: black_box(&y),
                    inputs: &u,
                };
                f.update(e, m, 0.01).unwrap()
            })
        },
    );
}

criterion_group!(benches, estimators, hexacopter_ukf);
criterion_main!(benches);
