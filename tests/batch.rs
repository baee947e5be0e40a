//! Batched evaluation (four states in the lanes of one model evaluation) is bit-identical to
//! evaluating each state alone: the filters' sigma-point propagation, with and without
//! disturbance states, and the IMU's measurement model; a state that fails fails the same
//! way (the same error, every state before it propagated, NaN readings for it alone).

mod common;

use muav_validate::estimate::{AugmentationConfig, EstimateError, PayloadState, ProcessModel};
use muav_validate::model::{Model, PlantedDefects, PointPayload};
use muav_validate::sensor::imu::{Imu, ImuSpec, VerticalForce};
use muav_validate::sensor::{MeasurementContext, Sensor};
use nalgebra::DMatrix;

fn model() -> Model {
    let v = muav_validate::vehicle::load_urdf(&common::manifest("urdf/muav.urdf")).unwrap();
    Model::new(&v, 9.81)
}

/// `count` filter states of `rows` entries around a hover at 2 m with the arm at 90°, each
/// perturbed differently in every entry.
fn states(rows: usize, count: usize) -> DMatrix<f64> {
    let l = model().layout();
    DMatrix::from_fn(rows, count, |r, i| {
        let base = if r == l.position().end - 1 {
            2.0
        } else if r == l.joint(1) {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        base + 0.02 * (((r * 7 + i * 13) % 17) as f64 - 8.0)
    })
}

const INPUTS: [f64; 6] = [11.7, 11.6, 11.6, 11.7, 0.1, -0.05];

/// A payload at the tip of link_2 (as in `urdf/muav_payload.urdf`).
fn tip() -> PointPayload {
    PointPayload {
        body: 2,
        offset: nalgebra::Vector3::new(0.0, 0.0, -0.2),
    }
}

#[test]
fn batched_sigma_point_propagation_is_bit_identical_to_one_by_one() {
    let m = model();
    let (nx, nq) = (m.layout().nx(), m.layout().nq());
    let aware = AugmentationConfig {
        disturbance: (0..nq).map(|c| (c, 1e-3)).collect(),
        payload: None,
        sensor_bias: Vec::new(),
    };
    // With a payload mass state too (its row of `states` is a mass of −0.16 to 0.16 kg).
    let loaded = AugmentationConfig {
        payload: Some(PayloadState {
            point: tip(),
            random_walk: 1e-3,
        }),
        ..aware.clone()
    };
    for (augmentation, rows) in [
        (AugmentationConfig::default(), nx),
        (aware, nx + nq),
        (loaded, nx + nq + 1),
    ] {
        // 11 columns: two full batches and a short one, over a subset with a gap. A payload
        // mass of 0.14 to 0.46 kg (a negative one would be projected onto zero).
        let mut chi = states(rows, 12);
        if rows == nx + nq + 1 {
            chi.row_mut(rows - 1).add_scalar_mut(0.3);
        }
        let columns: Vec<usize> = (0..12).filter(|&i| i != 5).collect();
        let mut batched = chi.clone();
        let mut process = ProcessModel::augmented(&m, 0.01, &augmentation);
        process
            .propagate_columns(&mut batched, &columns, &INPUTS, 0.0)
            .unwrap();
        let mut alone = chi.clone();
        let mut z = vec![0.0; rows];
        for &i in &columns {
            z.copy_from_slice(alone.column(i).as_slice());
            process.propagate(&mut z, &INPUTS, 0.0).unwrap();
            alone.column_mut(i).copy_from_slice(&z);
        }
        assert_eq!(batched, alone, "rows {rows}");
        assert_eq!(
            batched.column(5),
            chi.column(5),
            "column 5 was not asked for"
        );
        assert_ne!(batched.column(0), chi.column(0), "column 0 moved");
    }
}

#[test]
fn a_failing_sigma_point_fails_the_batch_as_it_fails_alone() {
    let m = model();
    let nx = m.layout().nx();
    let mut chi = states(nx, 6);
    chi[(m.layout().pitch(), 4)] = f64::NAN;
    let every: Vec<usize> = (0..6).collect();
    let mut process = ProcessModel::new(&m, 0.01);
    let mut batched = chi.clone();
    let batch_error = process
        .propagate_columns(&mut batched, &every, &INPUTS, 1.5)
        .unwrap_err();
    let mut alone = chi.clone();
    let mut z = vec![0.0; nx];
    let mut alone_error: Option<EstimateError> = None;
    for i in 0..6 {
        z.copy_from_slice(alone.column(i).as_slice());
        if let Err(e) = process.propagate(&mut z, &INPUTS, 1.5) {
            alone_error = Some(e);
            break;
        }
        alone.column_mut(i).copy_from_slice(&z);
    }
    assert_eq!(
        batch_error.to_string(),
        alone_error.expect("the NaN point fails").to_string()
    );
    for i in 0..4 {
        assert_eq!(batched.column(i), alone.column(i), "column {i}");
    }
}

/// The IMU's readings of a batch are each state's reading alone, to the bit; also with the
/// model's planted printed-rotation defect, where a batch's readings cannot take R_b from the
/// model's kinematics (its R_b is not the reading's).
#[test]
fn the_imus_batched_measurement_model_is_bit_identical_to_one_by_one() {
    let printed = PlantedDefects {
        printed_rotation: true,
        ..Default::default()
    };
    for m in [model(), model().with_defects(printed)] {
        for mode in [VerticalForce::Felt, VerticalForce::Weight] {
            imu_batch_matches_alone(&m, mode, false);
        }
        // A payload state: one mass per state (0.3 kg and up).
        imu_batch_matches_alone(&m, VerticalForce::Felt, true);
    }
}

fn imu_batch_matches_alone(m: &Model, vertical_force: VerticalForce, payload: bool) {
    let (nx, nq) = (m.layout().nx(), m.layout().nq());
    let spec = ImuSpec {
        vertical_force,
        ..ImuSpec::default_at(200.0, 1)
    };
    let mut imu = Imu::new(spec, m);
    let mut x = states(nx, 7);
    x[(m.layout().pitch(), 2)] = f64::NAN;
    let disturbance: Vec<Vec<f64>> = (0..7)
        .map(|i| (0..nq).map(|c| 0.01 * (i + c) as f64).collect())
        .collect();
    let bias: Vec<[f64; 6]> = (0..7).map(|i| [1e-3 * i as f64; 6]).collect();
    let contexts: Vec<MeasurementContext> = (0..7)
        .map(|i| MeasurementContext {
            inputs: &INPUTS,
            disturbance: &disturbance[i],
            payload: payload.then(|| (tip(), 0.3 + 0.05 * i as f64)),
            bias: &bias[i],
        })
        .collect();
    let xs: Vec<&[f64]> = (0..7)
        .map(|i| &x.as_slice()[i * nx..(i + 1) * nx])
        .collect();
    let mut batched = vec![vec![0.0; 6]; 7];
    let mut out: Vec<&mut [f64]> = batched.iter_mut().map(|v| v.as_mut_slice()).collect();
    imu.predict_many(&xs, &contexts, &mut out);
    for i in 0..7 {
        let mut alone = [0.0; 6];
        imu.predict(xs[i], &contexts[i], &mut alone);
        // NaN != NaN: compare the bits.
        let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&batched[i]),
            bits(&alone),
            "state {i}, {:?}",
            m.defects()
        );
    }
    assert!(batched[2][3..].iter().all(|v| v.is_nan()), "the NaN state");
    assert!(batched[1].iter().chain(&batched[3]).all(|v| v.is_finite()));
}

/// States that differ from the first only in the IMU's biases (the sigma points along the
/// bias states) reuse the first's accelerations: still each one's reading to the bit, also
/// when the first state fails (NaN readings for all of them). States that also differ in
/// their disturbance or position (the points along those states) take the first's
/// accelerations plus the exact affine change (∂ξ̈/∂d) δd: each one's reading within rounding.
/// Both readings of the vertical force ([`VerticalForce`]): the weight's takes each state's
/// own force. With a payload mass state, every reading is to the bit.
#[test]
fn states_tied_to_the_first_read_as_predicted_alone() {
    let m = model();
    let (nx, nq) = (m.layout().nx(), m.layout().nq());
    let count = 8;
    let (felt, weight) = (VerticalForce::Felt, VerticalForce::Weight);
    // With a payload state (the same mass everywhere) the points along the disturbance and
    // the position are evaluated on their own: all to the bit.
    for (failing_first, vertical_force, payload) in [
        (false, felt, false),
        (true, felt, false),
        (false, weight, false),
        (true, weight, false),
        (false, felt, true),
        (true, felt, true),
    ] {
        let spec = ImuSpec {
            vertical_force,
            ..ImuSpec::default_at(200.0, 1)
        };
        let mut imu = Imu::new(spec, &m);
        let mut x = states(nx, count);
        // 1 and 3: biases only; 4: disturbance; 6: position and disturbance; 7: position.
        for i in [1, 3, 4, 6, 7] {
            for r in 0..nx {
                x[(r, i)] = x[(r, 0)];
            }
        }
        for (i, shift) in [(6, 0.3), (7, -2.0)] {
            for r in m.layout().position() {
                x[(r, i)] += shift * (1 + r) as f64;
            }
        }
        if failing_first {
            for i in [0, 1, 3, 4, 6, 7] {
                x[(m.layout().pitch(), i)] = f64::NAN;
            }
        }
        let base: Vec<f64> = (0..nq).map(|c| 0.01 * c as f64).collect();
        let other: Vec<f64> = base.iter().map(|v| v + 0.5).collect();
        let disturbance = [&base, &base, &base, &base, &other, &base, &other, &base];
        let bias: Vec<[f64; 6]> = (0..count).map(|i| [1e-3 * i as f64; 6]).collect();
        let contexts: Vec<MeasurementContext> = (0..count)
            .map(|i| MeasurementContext {
                inputs: &INPUTS,
                disturbance: disturbance[i],
                payload: payload.then(|| (tip(), 0.4)),
                bias: &bias[i],
            })
            .collect();
        let xs: Vec<&[f64]> = (0..count)
            .map(|i| &x.as_slice()[i * nx..(i + 1) * nx])
            .collect();
        let mut batched = vec![vec![0.0; 6]; count];
        let mut out: Vec<&mut [f64]> = batched.iter_mut().map(|v| v.as_mut_slice()).collect();
        imu.predict_many(&xs, &contexts, &mut out);
        let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        for i in 0..count {
            let mut alone = [0.0; 6];
            imu.predict(xs[i], &contexts[i], &mut alone);
            let context = format!(
                "state {i} (failing first {failing_first}, {vertical_force:?}, payload {payload})"
            );
            if failing_first || payload || ![4, 6, 7].contains(&i) {
                assert_eq!(bits(&batched[i]), bits(&alone), "{context}");
            } else {
                // Rounding: ξ̈ ~ 10 m/s² through the affine term and the CoM arm (o + d) − o
                // at |o| ≤ 6 m: a few ulps of 10, far below 1e-12.
                for (b, a) in batched[i].iter().zip(&alone) {
                    assert!((b - a).abs() <= 1e-12, "{context}: {b} against {a}");
                }
            }
        }
        if !failing_first {
            assert_ne!(bits(&batched[0]), bits(&batched[1]), "the biases count");
            // δd = 0.5 in every component moves the specific force by ~0.1 m/s² or more.
            let moved = (3..6).map(|c| (batched[4][c] - batched[0][c]).abs());
            assert!(moved.fold(0.0, f64::max) > 1e-2, "the disturbance counts");
        }
        assert_eq!(batched[3][3..].iter().all(|v| v.is_nan()), failing_first);
        assert_eq!(batched[6][3..].iter().all(|v| v.is_nan()), failing_first);
    }
}
