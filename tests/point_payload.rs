//! A point payload ([`PointPayload`]) in the model, and its mass as a filter state. Guarded
//! here: a point mass on a link is the vehicle whose URDF has it merged into that link, a zero
//! mass is the bare model to the bit, the mass's exact derivative (dual numbers) is the one
//! the observability selection and the LQG prediction take; a filter with the mass as a
//! state weighs the payload of `experiments/estimated_payload.toml` and reads no payload
//! where there is none; a payload state at the base's CoM leaves the vertical-force
//! disturbance out of the selection (the two are one column); bad payload settings exit 2
//! naming the key.

mod common;

use muav_validate::estimate::observability::DisturbanceObservability;
use muav_validate::estimate::AugmentationConfig;
use muav_validate::experiment::DisturbanceSelection;
use muav_validate::experiment::Feedback;
use muav_validate::model::{Forcing, Model, ModelData, ModelError, PointPayload};
use muav_validate::run::{file_augmentation, file_sensors, run_experiment, RunError};
use muav_validate::vehicle::load_urdf;
use nalgebra::Vector3;
use num_dual::Dual64;
use rand::{rngs::StdRng, Rng, SeedableRng};
use std::path::Path;

const GRAVITY: f64 = 9.81;

fn model(file: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    Model::new(&load_urdf(&path).unwrap(), GRAVITY)
}

/// `urdf/muav_payload.urdf`'s payload: 0.5 kg at the tip of link_2 (z = −0.2 m in its frame).
const PAYLOAD_MASS: f64 = 0.5;
fn tip() -> PointPayload {
    PointPayload {
        body: 2,
        offset: Vector3::new(0.0, 0.0, -0.2),
    }
}

/// A random state away from the Euler singularity, inputs about hover, and a disturbance.
fn random_case(rng: &mut StdRng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let nq = 8;
    // Pitch (coordinate 4) within ±1.2 rad, everything else within ±2.
    let x: Vec<f64> = (0..2 * nq)
        .map(|i| match i {
            4 => rng.random_range(-1.2..1.2),
            _ => rng.random_range(-2.0..2.0),
        })
        .collect();
    let u = common::random_hover_inputs(rng);
    let d: Vec<f64> = (0..nq).map(|_| rng.random_range(-1.0..1.0)).collect();
    (x, u, d)
}

fn with_payload(
    m: &Model,
    point: &PointPayload,
    mass: f64,
    case: &(Vec<f64>, Vec<f64>, Vec<f64>),
) -> Vec<f64> {
    let (x, u, d) = case;
    let mut data = m.data::<f64>();
    let mut out = vec![0.0; 8];
    m.accelerations_forced(
        x,
        u,
        Forcing::disturbed(d).with_payload(point, mass),
        &mut data,
        &mut out,
    )
    .unwrap();
    out
}

fn merged(m: &Model, case: &(Vec<f64>, Vec<f64>, Vec<f64>)) -> Vec<f64> {
    let (x, u, d) = case;
    let mut data = m.data::<f64>();
    let mut out = vec![0.0; 8];
    m.accelerations_forced(x, u, Forcing::disturbed(d), &mut data, &mut out)
        .unwrap();
    out
}

/// The largest difference of two accelerations, relative to the larger of their magnitudes
/// (at least 1 m/s² or rad/s²).
fn relative_gap(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().chain(b).fold(1.0_f64, |s, v| s.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |g, (x, y)| g.max((x - y).abs()))
        / scale
}

/// The largest gap over 50 seeded cases between the bare model with `point` of `mass` and
/// the model of `urdf/muav_payload.urdf`.
fn worst_gap(point: &PointPayload, mass: f64) -> f64 {
    let (bare, heavy) = (model("urdf/muav.urdf"), model("urdf/muav_payload.urdf"));
    let mut rng = StdRng::seed_from_u64(21);
    (0..50)
        .map(|_| {
            let case = random_case(&mut rng);
            relative_gap(
                &with_payload(&bare, point, mass, &case),
                &merged(&heavy, &case),
            )
        })
        .fold(0.0, f64::max)
}

/// Tolerance: the payload URDF merges the point into link_2 with its figures rounded, the
/// CoM to 7 digits (−0.1714286 for −0.171428571…, 1.7e-7 relative) and the transverse
/// inertia to 6 (2.10344e-3 for 2.1034415e-3, 7e-7 relative). Accelerations move with those
/// at the same relative order, so 1e-5 leaves an order of magnitude above them, and the two
/// planted defects (the payload at the link's CoM instead of its tip; 10 % too light) are
/// each more than a hundred times it.
const MERGE_TOLERANCE: f64 = 1e-5;

#[test]
fn a_point_payload_is_the_vehicle_with_it_merged_into_the_link() {
    let gap = worst_gap(&tip(), PAYLOAD_MASS);
    println!("worst relative gap {gap:.3e}");
    assert!(gap < MERGE_TOLERANCE, "worst relative gap {gap:.3e}");
    let at_com = PointPayload {
        offset: Vector3::new(0.0, 0.0, -0.1),
        ..tip()
    };
    for (what, gap) in [
        ("at the link's CoM", worst_gap(&at_com, PAYLOAD_MASS)),
        ("10 % too light", worst_gap(&tip(), 0.9 * PAYLOAD_MASS)),
    ] {
        println!("{what}: {gap:.3e}");
        assert!(
            gap > 100.0 * MERGE_TOLERANCE,
            "planted defect ({what}) not caught: {gap:.3e}"
        );
    }
}

#[test]
fn a_massless_payload_is_the_bare_model_to_the_bit() {
    let m = model("urdf/muav.urdf");
    let mut rng = StdRng::seed_from_u64(22);
    for _ in 0..20 {
        let case = random_case(&mut rng);
        let (x, u, d) = &case;
        let mut data = m.data::<f64>();
        let (mut bare, mut none) = (vec![0.0; 8], vec![0.0; 8]);
        m.accelerations_forced(x, u, Forcing::disturbed(d), &mut data, &mut bare)
            .unwrap();
        assert_eq!(with_payload(&m, &tip(), 0.0, &case), bare);
        m.accelerations(x, u, &mut data, &mut bare).unwrap();
        m.accelerations_forced(
            x,
            u,
            Forcing::NONE.with_payload(&tip(), 0.0),
            &mut data,
            &mut none,
        )
        .unwrap();
        assert_eq!(none, bare);
    }
}

/// ∂ξ̈/∂m from one evaluation with a dual mass, against central differences. Tolerance:
/// with h = 1e-4 kg the differences' truncation error is h² ξ̈‴/6 and their rounding
/// ε |ξ̈| / h, both below 1e-9 of the accelerations' scale here; 1e-6 of it leaves room.
#[test]
fn the_payload_mass_derivative_by_dual_numbers_matches_central_differences() {
    let m = model("urdf/muav.urdf");
    let mut rng = StdRng::seed_from_u64(23);
    let mut data = m.data::<Dual64>();
    for _ in 0..10 {
        let case = random_case(&mut rng);
        let lift = |v: &[f64]| v.iter().map(|&a| Dual64::from_re(a)).collect::<Vec<_>>();
        let (x, u, d) = (lift(&case.0), lift(&case.1), lift(&case.2));
        let mut out = vec![Dual64::from_re(0.0); 8];
        let mass = Dual64::from_re(PAYLOAD_MASS).derivative();
        m.accelerations_forced(
            &x,
            &u,
            Forcing::disturbed(&d).with_payload(&tip(), mass),
            &mut data,
            &mut out,
        )
        .unwrap();
        let h = 1e-4;
        let plus = with_payload(&m, &tip(), PAYLOAD_MASS + h, &case);
        let minus = with_payload(&m, &tip(), PAYLOAD_MASS - h, &case);
        let scale = plus.iter().fold(1.0_f64, |s, v| s.max(v.abs()));
        for (i, o) in out.iter().enumerate() {
            let fd = (plus[i] - minus[i]) / (2.0 * h);
            assert!(
                (o.eps - fd).abs() < 1e-6 * scale,
                "ξ̈[{i}]: dual {} against differences {fd}",
                o.eps
            );
            // The value part: num-dual's arithmetic, within rounding of the f64 evaluation.
            let value = with_payload(&m, &tip(), PAYLOAD_MASS, &case)[i];
            assert!(
                (o.re - value).abs() <= 1e-13 * scale,
                "ξ̈[{i}]: {} against {value}",
                o.re
            );
        }
    }
}

#[test]
fn a_payload_on_a_body_the_model_lacks_is_an_error_not_a_panic() {
    let m = model("urdf/muav.urdf");
    let mut data: ModelData<f64> = m.data();
    let (x, u) = (vec![0.0; 16], vec![0.0; 6]);
    let mut out = vec![0.0; 8];
    let point = PointPayload { body: 3, ..tip() };
    assert_eq!(
        m.accelerations_forced(
            &x,
            &u,
            Forcing::NONE.with_payload(&point, 0.5),
            &mut data,
            &mut out
        ),
        Err(ModelError::PayloadBody { body: 3, bodies: 3 })
    );
}

/// The payload mass estimate's mean over 10–20 s of one run of `exp` with `seed`, and whether
/// the run met its criteria.
fn mass_estimate(exp: &muav_validate::experiment::Experiment, seed: u64) -> (f64, bool, String) {
    let mut e = exp.clone();
    e.estimator.as_mut().unwrap().seed = seed;
    let out = run_experiment(&e, Feedback::Estimate, false).unwrap();
    let tr = out.engine.estimation.as_ref().unwrap();
    let i = tr
        .augmented_names
        .iter()
        .position(|n| n == "payload_mass")
        .expect("a payload_mass state");
    assert_eq!(tr.augmented_units[i], "kg");
    let after: Vec<usize> = (0..out.engine.time.len())
        .filter(|&k| out.engine.time[k] >= 10.0)
        .collect();
    let mean = after.iter().map(|&k| tr.augmented[k][i]).sum::<f64>() / after.len() as f64;
    let failed: Vec<String> = out
        .criteria
        .iter()
        .filter(|c| !c.passed)
        .map(|c| format!("{c:?}"))
        .collect();
    (mean, out.passed, failed.join("; "))
}

/// The payload's plant with the mass a filter state (`experiments/estimated_payload.toml`),
/// three seeds: the mass estimate's mean over 10–20 s is within 10 % of the true 0.5 kg
/// (the bound for the payload's wrench) and the run meets the paper case's criteria.
/// The same filter on the model's own vehicle (no payload) reads less than 0.05 kg, a tenth
/// of the payload: the planted-defect side, a filter that reads anything as mass fails it.
#[test]
fn a_payload_mass_state_weighs_the_payload_and_reads_none_where_there_is_none() {
    let exp = common::experiment("estimated_payload.toml");
    let mut nominal = exp.clone();
    nominal.plant_vehicle = nominal.model_vehicle.clone();
    for seed in 1..=3 {
        let (mass, passed, failed) = mass_estimate(&exp, seed);
        println!("seed {seed}: payload {mass:.4} kg against 0.5 kg");
        assert!(
            (mass - PAYLOAD_MASS).abs() < 0.1 * PAYLOAD_MASS,
            "seed {seed}: {mass} kg"
        );
        assert!(passed, "seed {seed}: {failed}");
        let (none, _, _) = mass_estimate(&nominal, seed);
        println!("seed {seed}: no payload, {none:.4} kg");
        assert!(
            none.abs() < 0.1 * PAYLOAD_MASS,
            "seed {seed}: {none} kg on the bare vehicle"
        );
    }
}

/// Bad `[estimator.payload]` settings are refused before anything runs, exit 2 with the key
/// named: an unknown link, a negative or non-finite figure, a short offset, a missing prior,
/// and the EKF (which has no payload state).
#[test]
fn bad_payload_settings_exit_2_naming_the_key() {
    let cases = [
        (
            "link = \"link_2\"",
            "link = \"link_9\"",
            "estimator.payload.link",
        ),
        (
            "random_walk = 0.001",
            "random_walk = -0.001",
            "estimator.payload.random_walk",
        ),
        (
            "initial_std = 1.0",
            "initial_std = nan",
            "estimator.payload.initial_std",
        ),
        (
            "initial_mass = 0.0",
            "initial_mass = -0.5",
            "estimator.payload.initial_mass",
        ),
        (
            "offset = [0.0, 0.0, -0.2]",
            "offset = [0.0, -0.2]",
            "estimator.payload.offset",
        ),
        ("initial_std = 1.0 ", "# initial_std = 1.0 ", "initial_std"),
        ("kind = \"ukf\"", "kind = \"ekf\"", "estimator.payload"),
        ("link = \"link_2\"", "link = \"link_2\"\nmass = 0.5", "mass"),
    ];
    common::assert_edits_exit_2_naming_the_key("estimated_payload.toml", &cases);
}

/// The observability selection with a payload state (`run::file_augmentation`), on
/// `estimated_payload.toml` with its payload moved to `body` at `offset` and the disturbance
/// selection replaced.
fn augmentation_with_payload_at(
    body: usize,
    offset: Vector3<f64>,
    selection: DisturbanceSelection,
) -> Result<(AugmentationConfig, Option<DisturbanceObservability>), RunError> {
    let mut exp = common::experiment("estimated_payload.toml");
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let spec = exp.estimator.as_mut().unwrap();
    let payload = spec.payload.as_mut().unwrap();
    payload.state.point = PointPayload { body, offset };
    spec.disturbance.selection = selection;
    let mut sensors = file_sensors(&exp, &model).unwrap();
    file_augmentation(&exp, &model, &mut sensors)
}

/// A payload at the base's CoM weighs on the vehicle exactly as a vertical force on the base
/// does (its generalized force m g J_pᵀ e₃ is m g on the Z row alone), so its mass state and a
/// `force_z` disturbance state cannot be told apart: the selection leaves `force_z` out, and a
/// list that names it is refused. At the tip of link_2 the same mass also loads the joints, and
/// `force_z` is kept beside it (the side a selection that ignored the payload's column would
/// fall on at the base too).
#[test]
fn a_payload_state_at_the_base_com_leaves_the_vertical_force_out() {
    let force_z =
        muav_validate::run::preferred_disturbance_order(&model("urdf/muav.urdf").layout())[0];
    let (aug, observability) =
        augmentation_with_payload_at(0, Vector3::zeros(), DisturbanceSelection::Observable)
            .unwrap();
    let o = observability.unwrap();
    assert!(o.left_out_names.contains(&"force_z".to_string()), "{o:?}");
    assert!(!o.observable.contains(&force_z), "{o:?}");
    assert!(aug.payload.is_some());
    assert!(aug.disturbance.iter().all(|(c, _)| *c != force_z));

    let refused = augmentation_with_payload_at(
        0,
        Vector3::zeros(),
        DisturbanceSelection::Listed(vec![force_z]),
    );
    let message = match refused {
        Err(e) => e.to_string(),
        Ok(_) => panic!("force_z listed beside a payload state at the base's CoM was accepted"),
    };
    assert!(
        message.contains("force_z") && message.contains("estimator.disturbance"),
        "{message}"
    );

    let (aug, observability) =
        augmentation_with_payload_at(2, tip().offset, DisturbanceSelection::Listed(vec![force_z]))
            .unwrap();
    assert_eq!(observability.unwrap().observable, vec![force_z]);
    assert_eq!(aug.disturbance.len(), 1);
}
