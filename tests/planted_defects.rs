//! Model-mismatch regression tests: each planted defect must turn the agreement verdict to
//! "mismatch", with an extrapolated discrepancy at least 10× its tolerance plus the
//! extrapolation's own error on some channel. They prove that the agreement checks can fail.

use muav_validate::analysis::agreement::defects::PlantedDefect;
use muav_validate::analysis::agreement::per_term::{
    acceleration_discrepancy, mass_matrix_discrepancy, ACCELERATION_TOLERANCE,
    MASS_MATRIX_TOLERANCE,
};
use muav_validate::analysis::agreement::{
    engine_runs, judge_model, AgreementReport, EngineRuns, LadderConfig, Verdict,
};
use muav_validate::model::Model;
use muav_validate::vehicle::{load_urdf, Vehicle};
use std::path::Path;
use std::sync::OnceLock;

fn vehicle() -> &'static Vehicle {
    static V: OnceLock<Vehicle> = OnceLock::new();
    V.get_or_init(|| {
        load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap()
    })
}

/// The engine runs are the same for every defect: computed once.
fn runs() -> &'static EngineRuns {
    static L: OnceLock<EngineRuns> = OnceLock::new();
    L.get_or_init(|| {
        let v = vehicle();
        engine_runs(v, &Model::new(v, 9.81), &LadderConfig::default()).unwrap()
    })
}

fn report(defect: PlantedDefect) -> AgreementReport {
    judge_model(
        &defect.model(vehicle(), 9.81),
        runs(),
        &LadderConfig::default(),
    )
}

/// Largest D₀ / (tolerance + E) over every channel (infinite when the model run failed).
fn detection_ratio(r: &AgreementReport) -> f64 {
    r.largest_detection_ratio()
}

fn caught(defect: PlantedDefect) {
    let r = report(defect);
    let ratio = detection_ratio(&r);
    println!(
        "{:?}: verdict {:?}, {} channels mismatched, max D0/(tol + E) = {ratio:.3e}",
        defect,
        r.verdict,
        r.mismatched_channels.len()
    );
    assert_eq!(r.verdict, Verdict::Mismatch, "{defect:?} went unnoticed");
    assert!(
        ratio >= 10.0,
        "{defect:?}: extrapolated discrepancy only {ratio:.2}× the tolerance plus its error"
    );
}

#[test]
fn printed_rotation_matrix_is_caught() {
    caught(PlantedDefect::PrintedRotation);
}

#[test]
fn inertia_without_transpose_is_caught() {
    caught(PlantedDefect::InertiaWithoutTranspose);
}

#[test]
fn missing_link_rotational_inertia_is_caught() {
    caught(PlantedDefect::NoLinkRotationalInertia);
}

#[test]
fn missing_coriolis_term_is_caught() {
    caught(PlantedDefect::NoCoriolis);
}

#[test]
fn printed_potential_sign_is_caught() {
    caught(PlantedDefect::PrintedPotentialSign);
}

#[test]
fn doubled_yaw_coefficient_is_caught() {
    caught(PlantedDefect::YawCoefficientDoubled);
}

#[test]
fn link_mass_ten_percent_off_is_caught() {
    caught(PlantedDefect::LinkMassTenPercentOff);
}

/// The per-term checks fail too: a wrong inertia changes B, a missing Coriolis term changes ξ̈.
#[test]
fn per_term_checks_catch_inertia_and_coriolis_defects() {
    let v = vehicle();
    for d in [
        PlantedDefect::NoLinkRotationalInertia,
        PlantedDefect::InertiaWithoutTranspose,
        PlantedDefect::LinkMassTenPercentOff,
        PlantedDefect::PrintedRotation,
    ] {
        let e = mass_matrix_discrepancy(v, &d.model(v, 9.81), 20, 11).unwrap();
        println!("{d:?}: mass-matrix discrepancy {e:.3e}");
        assert!(
            e > 10.0 * MASS_MATRIX_TOLERANCE,
            "{d:?}: B discrepancy {e:.3e}"
        );
    }
    for d in [
        PlantedDefect::NoCoriolis,
        PlantedDefect::PrintedPotentialSign,
        PlantedDefect::YawCoefficientDoubled,
    ] {
        let e = acceleration_discrepancy(v, &d.model(v, 9.81), 10, 12).unwrap();
        println!("{d:?}: acceleration discrepancy {e:.3e}");
        assert!(
            e > 10.0 * ACCELERATION_TOLERANCE,
            "{d:?}: acceleration discrepancy {e:.3e}"
        );
    }
}

/// The profiles generated for a 3-joint arm still catch every planted defect (the trajectory
/// verdict, not only the per-term checks): a Mismatch at ≥ 10× the tolerance on some channel.
#[test]
fn every_planted_defect_is_caught_on_a_three_joint_arm() {
    let v =
        load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm_3dof.urdf")).unwrap();
    let cfg = LadderConfig::default();
    let runs = engine_runs(&v, &Model::new(&v, 9.81), &cfg).unwrap();
    for defect in PlantedDefect::ALL {
        let r = judge_model(&defect.model(&v, 9.81), &runs, &cfg);
        let ratio = detection_ratio(&r);
        println!(
            "arm_3dof {defect:?}: verdict {:?}, max D0/(tol + E) = {ratio:.3e}",
            r.verdict
        );
        assert_eq!(
            r.verdict,
            Verdict::Mismatch,
            "{defect:?} went unnoticed on 3 joints"
        );
        assert!(
            ratio >= 10.0,
            "{defect:?}: only {ratio:.2}× the tolerance on 3 joints"
        );
    }
}

/// The rotor-layout defects on the multirotors: a flipped tilt (on the tilted hexacopter, the
/// only one with a tilt to flip), exchanged spins and a misplaced rotor each move the model's
/// accelerations at least 10× the per-term tolerance, while the vehicle's own model agrees.
#[test]
fn rotor_layout_defects_are_caught_on_the_hexacopters() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (file, defects) in [
        (
            "urdf/hexa_firefly.urdf",
            &[PlantedDefect::SpinSwapped, PlantedDefect::RotorMisplaced][..],
        ),
        ("urdf/hexa_tilted.urdf", &PlantedDefect::ROTOR_LAYOUT[..]),
    ] {
        let v = load_urdf(&root.join(file)).unwrap();
        let own = acceleration_discrepancy(&v, &Model::new(&v, 9.81), 10, 12).unwrap();
        assert!(own < ACCELERATION_TOLERANCE, "{file}: own model {own:.3e}");
        for &d in defects {
            let e = acceleration_discrepancy(&v, &d.model(&v, 9.81), 10, 12).unwrap();
            println!("{file} {d:?}: acceleration discrepancy {e:.3e} (own model {own:.1e})");
            assert!(
                e > 10.0 * ACCELERATION_TOLERANCE,
                "{file} {d:?}: acceleration discrepancy {e:.3e}"
            );
        }
    }
}

/// The arm's tree and joint kinds: a slider's axis flipped and the second arm hung from the
/// first arm's link are each caught at ≥ 10× the tolerance, and each shipped vehicle's own
/// model stays inside it.
#[test]
fn defects_of_the_arm_tree_are_caught() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (file, defect) in [
        ("urdf/muav_slider.urdf", PlantedDefect::PrismaticAxisFlipped),
        (
            "urdf/octo_coaxial_dual_arm.urdf",
            PlantedDefect::BranchOnWrongParent,
        ),
    ] {
        let v = load_urdf(&root.join(file)).unwrap();
        let own = acceleration_discrepancy(&v, &Model::new(&v, 9.81), 10, 12).unwrap();
        assert!(own < ACCELERATION_TOLERANCE, "{file}: own model {own:.3e}");
        let e = acceleration_discrepancy(&v, &defect.model(&v, 9.81), 10, 12).unwrap();
        println!("{file} {defect:?}: acceleration discrepancy {e:.3e} (own model {own:.1e})");
        assert!(
            e > 10.0 * ACCELERATION_TOLERANCE,
            "{file} {defect:?}: acceleration discrepancy {e:.3e}"
        );
    }
}
