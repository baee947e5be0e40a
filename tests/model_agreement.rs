//! Per-term agreement between the analytic model and the engine, and the trajectory
//! agreement verdict for the correct model. Planted defects are in `planted_defects.rs`.

use muav_validate::analysis::agreement::per_term::{
    acceleration_discrepancy, mass_matrix_discrepancy, ACCELERATION_TOLERANCE,
    MASS_MATRIX_TOLERANCE,
};
use muav_validate::analysis::agreement::{engine_runs, judge_model, LadderConfig, Verdict};
use muav_validate::model::Model;
use muav_validate::vehicle::{load_urdf, Vehicle};
use std::path::Path;

fn load(file: &str) -> Vehicle {
    load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap()
}

/// B(ξ) equals the engine's Gᵀ M G at 120 random states of each vehicle (1e-9 relative).
#[test]
fn model_mass_matrix_equals_the_engines() {
    for file in [
        "urdf/muav.urdf",
        "tests/data/arm_1dof.urdf",
        "tests/data/arm_3dof.urdf",
    ] {
        let v = load(file);
        let worst = mass_matrix_discrepancy(&v, &Model::new(&v, 9.81), 120, 11).unwrap();
        println!("{file}: max relative |B_model − Gᵀ M G| = {worst:.3e}");
        assert!(worst < MASS_MATRIX_TOLERANCE, "{file}: {worst:.3e}");
    }
}

/// ξ̈ of the model equals the engine's (Richardson-extrapolated one-step change) at 50 random
/// states and inputs of the paper vehicle and 20 of the 3-joint arm.
#[test]
fn model_accelerations_equal_the_engines() {
    for (file, count) in [("urdf/muav.urdf", 50), ("tests/data/arm_3dof.urdf", 20)] {
        let v = load(file);
        let worst = acceleration_discrepancy(&v, &Model::new(&v, 9.81), count, 12).unwrap();
        println!("{file}: max relative acceleration difference {worst:.3e}");
        assert!(worst < ACCELERATION_TOLERANCE, "{file}: {worst:.3e}");
    }
}

/// The correct model agrees with the engine on every channel of the three standard profiles,
/// and every resolved channel converges at first order.
#[test]
fn correct_model_agrees_with_the_engine() {
    let v = load("urdf/muav.urdf");
    let model = Model::new(&v, 9.81);
    let cfg = LadderConfig::default();
    let runs = engine_runs(&v, &model, &cfg).unwrap();
    let report = judge_model(&model, &runs, &cfg);
    for p in &report.profiles {
        for c in &p.channels {
            if c.discrepancy[0] > c.tolerance {
                let order = c.order.unwrap();
                assert!(
                    (0.8..=1.25).contains(&order),
                    "{}/{} order {order}",
                    p.profile,
                    c.channel
                );
            }
        }
    }
    assert_eq!(
        report.verdict,
        Verdict::Agree,
        "mismatched: {:?}",
        report.mismatched_channels
    );
}

/// The profiles are generated for the vehicle at hand (joint count, masses, limits): the
/// correct model agrees with the engine for a 1-joint and a 3-joint arm too, with no
/// inconclusive profile (each profile's feedback keeps the motion resolved by the ladder).
#[test]
fn correct_model_agrees_for_one_and_three_joints() {
    for file in ["tests/data/arm_1dof.urdf", "tests/data/arm_3dof.urdf"] {
        let v = load(file);
        let model = Model::new(&v, 9.81);
        let cfg = LadderConfig::default();
        let runs = engine_runs(&v, &model, &cfg).unwrap();
        let report = judge_model(&model, &runs, &cfg);
        let worst = report.largest_bound_ratio();
        println!(
            "{file}: verdict {:?}, worst (D0 + E)/tol {worst:.3e}",
            report.verdict
        );
        for p in &report.profiles {
            assert!(
                p.inconclusive.is_none(),
                "{file} {}: {:?}",
                p.profile,
                p.inconclusive
            );
        }
        assert_eq!(
            report.verdict,
            Verdict::Agree,
            "{file}: mismatched {:?}",
            report.mismatched_channels
        );
    }
}
