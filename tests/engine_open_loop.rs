//! An independent check of the engine side, for every shipped vehicle: from a moving state
//! (tilted, every joint turning or sliding), the hover trim's inputs with rotor 1 at +5 %
//! held constant for 0.5 s, open loop. The engine (rapier's semi-implicit Euler step) at
//! dt = 1, 0.5 and 0.25 ms against the model's RK4 at 0.05 ms (whose own error is ~1e-13):
//! per channel, D(dt) = max_t |x_engine − x_model| must fall at first order (each halving of
//! dt halves it, the ratio within 1.7–2.3, where D is above 1e-9 and so above round-off), and
//! its Richardson extrapolation D(dt → 0) = 2 D(dt/2) − D(dt) must be within the trajectory
//! check's tolerances (`agree`: 2e-5 in the coordinates, 1e-4 in the rates). A plant whose
//! rotor forces, joint inputs or tree differ from the model's leaves D(dt → 0) at the size
//! of the difference: the planted defects of `tests/planted_defects.rs` move ξ̈ by 1e-2 or
//! more, i.e. D(0.5 s) of order 1e-3, far above these tolerances.

mod common;

use common::manifest;
use muav_validate::control::trim::{static_trim, InputLimits};
use muav_validate::model::integrate::Rk4;
use muav_validate::model::Model;
use muav_validate::plant::{EnginePlant, PlantConfig};
use muav_validate::vehicle::{load_urdf, Vehicle};

const SHIPPED: [&str; 8] = [
    "urdf/muav.urdf",
    "urdf/muav_heavy_links.urdf",
    "urdf/muav_payload.urdf",
    "urdf/hexa_firefly.urdf",
    "urdf/hexa_tilted.urdf",
    "urdf/hexa_ppnnpn.urdf",
    "urdf/octo_coaxial_dual_arm.urdf",
    "urdf/muav_slider.urdf",
];

const DURATION: f64 = 0.5;
const MODEL_DT: f64 = 5e-5;
const ENGINE_DT: [f64; 3] = [1e-3, 5e-4, 2.5e-4];

/// The start state and the constant inputs of `v`.
fn start(v: &Vehicle, model: &Model) -> (Vec<f64>, Vec<f64>) {
    let l = v.layout();
    let q = v.reference_joint_angles();
    let trim = static_trim(
        model,
        &InputLimits::from_vehicle(v),
        [0.0, 0.0, 2.0],
        0.0,
        &q,
    )
    .expect("every shipped vehicle trims");
    let mut x = trim.state.clone();
    x[l.roll()] = 0.05;
    x[l.pitch()] = -0.04;
    for (i, r) in l.linear_velocity().zip([0.1, -0.05, 0.02]) {
        x[i] = r;
    }
    for (i, r) in l.attitude_rate().zip([0.1, -0.1, 0.05]) {
        x[i] = r;
    }
    for (j, i) in l.joint_rates().enumerate() {
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        // rad/s, or m/s for a slider.
        x[i] = sign * if l.is_angular(i) { 0.2 } else { 0.02 };
    }
    let mut u = trim.inputs;
    u[0] *= 1.05;
    (x, u)
}

/// The model's trajectory at the engine's sample times for step `dt`.
fn model_run(model: &Model, x0: &[f64], u: &[f64], dt: f64) -> Vec<Vec<f64>> {
    let mut x = x0.to_vec();
    let mut rk = Rk4::new(x.len());
    let mut d = model.data::<f64>();
    let per = (dt / MODEL_DT).round() as usize;
    let steps = (DURATION / dt).round() as usize;
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        for _ in 0..per {
            rk.step(model, &mut d, &mut x, u, MODEL_DT).unwrap();
        }
        out.push(x.clone());
    }
    out
}

fn engine_run(v: &Vehicle, x0: &[f64], u: &[f64], dt: f64) -> Vec<Vec<f64>> {
    let mut plant = EnginePlant::new(
        v,
        PlantConfig {
            dt,
            ..PlantConfig::default()
        },
    )
    .unwrap();
    plant.set_state(x0).unwrap();
    let steps = (DURATION / dt).round() as usize;
    (0..steps)
        .map(|_| {
            plant.step(u).unwrap();
            plant.state()
        })
        .collect()
}

#[test]
fn every_shipped_vehicle_s_engine_follows_its_model_open_loop_at_first_order() {
    for file in SHIPPED {
        let v = load_urdf(&manifest(file)).unwrap();
        let model = Model::new(&v, 9.81);
        let l = v.layout();
        let (x0, u) = start(&v, &model);
        let d: Vec<Vec<f64>> = ENGINE_DT
            .iter()
            .map(|&dt| {
                let (e, m) = (engine_run(&v, &x0, &u, dt), model_run(&model, &x0, &u, dt));
                (0..l.nx())
                    .map(|i| {
                        e.iter()
                            .zip(&m)
                            .map(|(a, b)| (a[i] - b[i]).abs())
                            .fold(0.0, f64::max)
                    })
                    .collect()
            })
            .collect();
        let mut worst = 0.0f64;
        for (i, ((&d1, &d2), &d3)) in d[0].iter().zip(&d[1]).zip(&d[2]).enumerate() {
            let tol = if i < l.nq() { 2e-5 } else { 1e-4 };
            for (a, b) in [(d1, d2), (d2, d3)] {
                if b > 1e-9 {
                    let ratio = a / b;
                    assert!(
                        (1.7..=2.3).contains(&ratio),
                        "{file} {}: D fell by {ratio:.3} per halving ({d1:.3e}, {d2:.3e}, {d3:.3e})",
                        l.channel_name(i)
                    );
                }
            }
            let extrapolated = (2.0 * d3 - d2).abs();
            assert!(
                extrapolated <= tol,
                "{file} {}: D(dt→0) = {extrapolated:.3e} > {tol:e}",
                l.channel_name(i)
            );
            worst = worst.max(extrapolated / tol);
        }
        let largest = d[0].iter().copied().fold(0.0, f64::max);
        println!("{file}: D(1 ms) up to {largest:.3e}, D(dt→0) at most {worst:.3e}× its tolerance");
    }
}
