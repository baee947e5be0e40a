//! The diagnosis as a regression test: planted defects named and recovered, equation-level
//! defects reported as such, no finding on correct models, findings that survive the pose
//! sensor's noise with honest standard errors, and corrected URDFs that pass `agree`.

mod common;

use common::{manifest, tempdir};
use muav_validate::analysis::agreement::defects::PlantedDefect;
use muav_validate::analysis::diagnosis::parameters::Quantity;
use muav_validate::analysis::diagnosis::{
    diagnose_recorded, record, Diagnosis, DiagnosisVerdict, Recorded,
};
use muav_validate::model::Model;
use muav_validate::vehicle::{load_urdf, Spin, Vehicle};
use std::process::Command;

const G: f64 = 9.81;

fn vehicle(path: &str) -> Vehicle {
    load_urdf(&manifest(path)).unwrap()
}

fn diagnose_vehicle(plant: &Vehicle, model_vehicle: &Vehicle) -> Diagnosis {
    let rec = record(plant, model_vehicle, G).unwrap();
    diagnose_recorded(&rec, &Model::new(model_vehicle, G), model_vehicle).unwrap()
}

/// What a defect's diagnosis must say.
enum Expect {
    /// These parameters (owner, quantity), recovered to the plant's value.
    Parameters(Vec<(&'static str, Quantity)>),
    /// A structural finding whose text contains these.
    Structural(&'static [&'static str]),
}

/// The URDF-expressible defects: the agreement check's (link mass +10 %, every yaw
/// coefficient doubled) and the issue's. Each is a model vehicle made from the plant's.
fn defects(plant: &Vehicle) -> Vec<(&'static str, Vehicle, Expect)> {
    use Quantity::*;
    let edit = |f: &dyn Fn(&mut Vehicle)| {
        let mut v = plant.clone();
        f(&mut v);
        v
    };
    vec![
        (
            "link_1 mass +10 % (agreement's)",
            edit(&|v| v.bodies[1].inertial.mass *= 1.1),
            Expect::Parameters(vec![("link_1", Mass)]),
        ),
        (
            "yaw coefficients doubled (agreement's)",
            edit(&|v| {
                v.rotors
                    .iter_mut()
                    .for_each(|r| r.yaw_moment_coefficient *= 2.0)
            }),
            Expect::Parameters(vec![
                ("rotor_1", ReactionCoefficient),
                ("rotor_2", ReactionCoefficient),
                ("rotor_3", ReactionCoefficient),
                ("rotor_4", ReactionCoefficient),
            ]),
        ),
        (
            "link_2 mass +5 %",
            edit(&|v| v.bodies[2].inertial.mass *= 1.05),
            Expect::Parameters(vec![("link_2", Mass)]),
        ),
        (
            "link_1 CoM x +1 cm",
            edit(&|v| v.bodies[1].inertial.com.x += 0.01),
            Expect::Parameters(vec![("link_1", ComX)]),
        ),
        (
            "link_2 CoM z −1 cm",
            edit(&|v| v.bodies[2].inertial.com.z -= 0.01),
            Expect::Parameters(vec![("link_2", ComZ)]),
        ),
        (
            "base I_zz +10 %",
            edit(&|v| v.bodies[0].inertial.inertia[(2, 2)] *= 1.1),
            Expect::Parameters(vec![("base_link", Izz)]),
        ),
        (
            "rotor_2 yaw coefficient ×1.2",
            edit(&|v| v.rotors[1].yaw_moment_coefficient *= 1.2),
            Expect::Parameters(vec![("rotor_2", ReactionCoefficient)]),
        ),
        (
            "joint_2 axis flipped",
            edit(&|v| v.joints[1].axis = -v.joints[1].axis),
            Expect::Structural(&["joint 'joint_2': the axis is flipped"]),
        ),
        (
            "rotor_3 spin swapped",
            edit(&|v| v.rotors[2].spin = Spin::Cw),
            Expect::Structural(&["rotor 'rotor_3': spin is ccw, not cw"]),
        ),
        (
            "joint_1 origin x +1 cm",
            edit(&|v| v.joints[0].origin.translation.vector.x += 0.01),
            Expect::Structural(&["joint 'joint_1': the origin is off", "x -10.000 mm"]),
        ),
        (
            "rotor_1 position y +1 cm",
            edit(&|v| v.rotors[0].position.y += 0.01),
            Expect::Structural(&[
                "rotor 'rotor_1': the position is off",
                "y -10.000 mm",
                "z not observable",
            ]),
        ),
    ]
}

/// The plant's value of a parameter finding's quantity.
fn plant_value(plant: &Vehicle, owner: &str, q: Quantity) -> f64 {
    if let Some(b) = plant.bodies.iter().find(|b| b.name == owner) {
        let i = &b.inertial;
        return match q {
            Quantity::Mass => i.mass,
            Quantity::ComX => i.com.x,
            Quantity::ComY => i.com.y,
            Quantity::ComZ => i.com.z,
            Quantity::Ixx => i.inertia[(0, 0)],
            Quantity::Iyy => i.inertia[(1, 1)],
            Quantity::Izz => i.inertia[(2, 2)],
            Quantity::Ixy => i.inertia[(0, 1)],
            Quantity::Ixz => i.inertia[(0, 2)],
            Quantity::Iyz => i.inertia[(1, 2)],
            Quantity::ReactionCoefficient => f64::NAN,
        };
    }
    plant
        .rotors
        .iter()
        .find(|r| r.name == owner)
        .unwrap()
        .yaw_moment_coefficient
}

/// Every URDF-expressible defect is named; the parametric ones are recovered within 1 % of the
/// plant's value (of the defect's size where the value is zero), or 3σ where σ is larger; the
/// structural ones are named with the residual removed (below 1e-8 from ~1e-2); the corrected
/// vehicle carries the plant's parameters. The table is printed for the record.
#[test]
fn urdf_expressible_defects_are_named_and_recovered() {
    let plant = vehicle("urdf/muav.urdf");
    for (name, model_vehicle, expect) in defects(&plant) {
        let d = diagnose_vehicle(&plant, &model_vehicle);
        assert_eq!(
            d.verdict,
            DiagnosisVerdict::Explained,
            "{name}: {:?}",
            d.verdict
        );
        assert!(d.equations.defective().is_empty(), "{name}");
        match expect {
            Expect::Parameters(wanted) => {
                assert!(d.structural.is_empty(), "{name}: {:?}", d.structural);
                let got: Vec<(&str, Quantity)> = d
                    .parameters
                    .iter()
                    .map(|p| (p.owner.as_str(), p.quantity))
                    .collect();
                assert_eq!(got.len(), wanted.len(), "{name}: {got:?}");
                for w in &wanted {
                    assert!(got.contains(w), "{name}: {w:?} not in {got:?}");
                }
                for p in &d.parameters {
                    let truth = plant_value(&plant, &p.owner, p.quantity);
                    let size = if truth != 0.0 {
                        truth.abs()
                    } else {
                        (p.model - truth).abs()
                    };
                    let err = (p.identified - truth).abs();
                    assert!(
                        err <= (0.01 * size).max(3.0 * p.sigma),
                        "{name}: {} vs {truth}",
                        p.line()
                    );
                    println!(
                        "| {name} | {} | {:.6e} | {:.1e} |",
                        p.line(),
                        p.identified,
                        p.sigma
                    );
                }
            }
            Expect::Structural(texts) => {
                assert!(d.parameters.is_empty(), "{name}: {:?}", d.parameters);
                assert_eq!(d.structural.len(), 1, "{name}: {:?}", d.structural);
                let s = &d.structural[0];
                for text in texts {
                    assert!(s.finding.contains(text), "{name}: {}", s.finding);
                }
                assert!(
                    s.rms_after < 1e-8 && s.rms_before > 1e-3,
                    "{name}: {:e} → {:e}",
                    s.rms_before,
                    s.rms_after
                );
                println!(
                    "| {name} | {} | residual {:.2e} → {:.2e} |",
                    s.finding, s.rms_before, s.rms_after
                );
            }
        }
        assert!(d.rms_corrected < 1e-8, "{name}: {:e}", d.rms_corrected);
    }
}

/// The agreement check's equation-level defects, given through the library, are "not a
/// parameter error", each naming the term it breaks; and no parameter is blamed.
#[test]
fn equation_level_defects_are_not_parameter_errors() {
    let plant = vehicle("urdf/muav.urdf");
    let rec = record(&plant, &plant, G).unwrap();
    for (defect, must) in [
        (PlantedDefect::NoCoriolis, vec!["C ξ̇"]),
        (PlantedDefect::PrintedPotentialSign, vec!["g"]),
        (PlantedDefect::NoLinkRotationalInertia, vec!["B ξ̈", "C ξ̇"]),
        (PlantedDefect::InertiaWithoutTranspose, vec!["B ξ̈", "C ξ̇"]),
        (PlantedDefect::PrintedRotation, vec!["B ξ̈", "g", "u"]),
    ] {
        let model = defect.model(&plant, G);
        let d = diagnose_recorded(&rec, &model, &plant).unwrap();
        let named = d.equations.defective();
        for m in &must {
            assert!(named.contains(m), "{defect:?}: {named:?}");
        }
        if defect == PlantedDefect::NoCoriolis {
            assert_eq!(named, vec!["C ξ̇"]);
        }
        if defect == PlantedDefect::PrintedPotentialSign {
            assert_eq!(named, vec!["g"]);
        }
        assert!(
            d.parameters.is_empty() && d.structural.is_empty(),
            "{defect:?}"
        );
        assert_ne!(d.verdict, DiagnosisVerdict::NoFinding, "{defect:?}");
        assert!(
            d.equations.model_rms > 1e3 * d.equations.rigid_body_rms,
            "{defect:?}"
        );
        println!(
            "| {} | not a parameter error: {} |",
            defect.description(),
            named.join(", ")
        );
    }
}

/// A correct model yields no finding, for every vehicle shipped with the tests.
#[test]
fn no_finding_on_correct_models() {
    for path in [
        "urdf/muav.urdf",
        "tests/data/arm_1dof.urdf",
        "tests/data/arm_3dof.urdf",
        "tests/data/muav_wrist.urdf",
        "tests/data/muav_yaw_shoulder.urdf",
        "urdf/hexa_firefly.urdf",
        "urdf/hexa_tilted.urdf",
    ] {
        let v = vehicle(path);
        let d = diagnose_vehicle(&v, &v);
        assert_eq!(
            d.verdict,
            DiagnosisVerdict::NoFinding,
            "{path}: {:?} {:?} {:?}",
            d.parameters,
            d.structural,
            d.equations
        );
        assert!(d.rms_model < 1e-8, "{path}: {:e}", d.rms_model);
    }
}

/// The identifiability report of the paper's vehicle: fewer base parameters than standard
/// ones, and those not identifiable alone carry no number.
#[test]
fn unidentifiable_parameters_are_listed_without_a_number() {
    let v = vehicle("urdf/muav.urdf");
    let d = diagnose_vehicle(&v, &v);
    let i = &d.identifiability;
    assert!(i.rank < i.parameters, "{} of {}", i.rank, i.parameters);
    assert_eq!(i.base_parameters.len(), i.rank);
    let hidden: Vec<_> = i
        .standard
        .iter()
        .filter(|p| p.status != "identifiable")
        .collect();
    assert_eq!(
        hidden.len(),
        i.parameters
            - i.standard
                .iter()
                .filter(|p| p.status == "identifiable")
                .count()
    );
    assert!(!hidden.is_empty());
    assert!(hidden
        .iter()
        .all(|p| p.estimate.is_none() && p.sigma.is_none()));
    // The total mass is identifiable; link_1's mass alone is not (it moves only with the base).
    assert!(hidden.iter().any(|p| p.name == "link_1: m"));
    assert!(i.condition_number.is_finite() && i.condition_number > 1.0);
}

/// Over 20 noise seeds: how often rotor `rotor`'s ×1.2 coefficient (with link_2's +5 % mass
/// in the same model) is found on the right rotor, and how many of the estimates' errors lie
/// within 2σ (the mass's and, where found on the right rotor, the coefficient's).
fn noisy_seeds(rotor: usize) -> (usize, usize, usize) {
    let plant = vehicle("urdf/muav.urdf");
    let mut wrong = plant.clone();
    wrong.bodies[2].inertial.mass *= 1.05;
    wrong.rotors[rotor].yaw_moment_coefficient *= 1.2;
    let rec: Recorded = record(&plant, &wrong, G).unwrap();
    let model = Model::new(&wrong, G);
    let name = plant.rotors[rotor].name.clone();
    let (mut found, mut within, mut total) = (0, 0, 0);
    for seed in 1..=20 {
        let d = diagnose_recorded(&rec.clone().with_pose_noise(seed), &model, &wrong).unwrap();
        let find = |owner: &str, q: Quantity| {
            d.parameters
                .iter()
                .find(|p| p.owner == owner && p.quantity == q)
        };
        let mass = find("link_2", Quantity::Mass)
            .unwrap_or_else(|| panic!("seed {seed}: no mass finding: {:?}", d.parameters));
        let coefficient = find(&name, Quantity::ReactionCoefficient);
        found += coefficient.is_some() as usize;
        let truths = [
            (Some(mass), plant.bodies[2].inertial.mass),
            (coefficient, plant.rotors[rotor].yaw_moment_coefficient),
        ];
        for (p, truth) in truths {
            let Some(p) = p else { continue };
            total += 1;
            within += ((p.identified - truth).abs() <= 2.0 * p.sigma) as usize;
            if seed == 1 {
                println!("seed 1: {} (truth {truth})", p.line());
            }
        }
    }
    println!("{name}: found on the right rotor in {found} of 20 seeds; {within} of {total} estimates within 2σ");
    (found, within, total)
}

/// With the pose sensor's noise on the recorded states, the +5 % mass and a ×1.2 yaw
/// coefficient are found in every seed, and at least 90 % of the 40 estimates' errors lie
/// within 2σ: on rotor_1, and on rotor_2 (rotors 2 and 4 have alike mean thrusts, and only the
/// roll couple tells their coefficients apart; at half its amplitude they were not).
#[test]
fn noisy_findings_are_found_and_their_errors_are_covered() {
    for rotor in [0, 1] {
        let (found, within, total) = noisy_seeds(rotor);
        assert_eq!(found, 20, "rotor {rotor}");
        assert!(
            within as f64 >= 0.9 * total as f64,
            "rotor {rotor}: {within} of {total}"
        );
    }
}

/// `diagnose --write-urdf` writes a model URDF that `agree` accepts, for a parametric, a spin
/// and a geometric defect at once; the command exits 1 on the wrong model, 0 on the fixed one.
#[test]
fn the_written_urdf_passes_agree() {
    let dir = tempdir().unwrap();
    let text = std::fs::read_to_string(manifest("urdf/muav.urdf")).unwrap();
    let at = text.find("<link name=\"link_2\">").unwrap();
    let mass = at + text[at..].find("<mass value=\"0.2\"/>").unwrap();
    let mut wrong = text.clone();
    wrong.replace_range(
        mass..mass + "<mass value=\"0.2\"/>".len(),
        "<mass value=\"0.21\"/>",
    );
    let wrong = wrong.replacen("index=\"3\" spin=\"ccw\"", "index=\"3\" spin=\"cw\"", 1);
    assert_ne!(wrong, text);
    let (model, fixed) = (dir.path().join("wrong.urdf"), dir.path().join("fixed.urdf"));
    std::fs::write(&model, &wrong).unwrap();
    let bin = env!("CARGO_BIN_EXE_muav-validate");
    let out = Command::new(bin)
        .args(["diagnose", "--urdf"])
        .arg(manifest("urdf/muav.urdf"))
        .arg("--model-urdf")
        .arg(&model)
        .arg("--write-urdf")
        .arg(&fixed)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("link_2: mass 0.210000 → 0.200000 kg"),
        "{stdout}"
    );
    assert!(
        stdout.contains("rotor 'rotor_3': spin is ccw, not cw"),
        "{stdout}"
    );
    let agree = Command::new(bin)
        .args(["agree", "--urdf"])
        .arg(manifest("urdf/muav.urdf"))
        .arg("--model-urdf")
        .arg(&fixed)
        .output()
        .unwrap();
    assert_eq!(
        agree.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&agree.stdout)
    );
    let again = Command::new(bin)
        .args(["diagnose", "--json", "--urdf"])
        .arg(manifest("urdf/muav.urdf"))
        .arg("--model-urdf")
        .arg(&fixed)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(0));
    let json: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(json["verdict"], "no_finding");
}

/// Bad input exits 2 naming the file: a model with another arm.
#[test]
fn a_model_with_another_arm_is_bad_input() {
    let out = Command::new(env!("CARGO_BIN_EXE_muav-validate"))
        .args(["diagnose", "--urdf"])
        .arg(manifest("urdf/muav.urdf"))
        .arg("--model-urdf")
        .arg(manifest("tests/data/arm_1dof.urdf"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("arm_1dof.urdf"));
}

/// On the hexacopter: a model with rotor_2's yaw coefficient 20 % high and link_1 10 % heavy
/// gets both named and recovered to the plant's values, with the other five rotors' left
/// alone.
#[test]
fn the_hexacopters_parameter_errors_are_named_and_recovered() {
    let plant = vehicle("urdf/hexa_firefly.urdf");
    let mut model_vehicle = plant.clone();
    model_vehicle.rotors[1].yaw_moment_coefficient *= 1.2;
    model_vehicle.bodies[1].inertial.mass *= 1.1;
    let d = diagnose_vehicle(&plant, &model_vehicle);
    assert_eq!(d.verdict, DiagnosisVerdict::Explained, "{:?}", d.parameters);
    let got: Vec<(&str, Quantity)> = d
        .parameters
        .iter()
        .map(|p| (p.owner.as_str(), p.quantity))
        .collect();
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(
        got.contains(&("rotor_2", Quantity::ReactionCoefficient)),
        "{got:?}"
    );
    assert!(got.contains(&("link_1", Quantity::Mass)), "{got:?}");
    for p in &d.parameters {
        let truth = plant_value(&plant, &p.owner, p.quantity);
        assert!(
            (p.identified - truth).abs() <= 0.01 * truth.abs(),
            "{}",
            p.line()
        );
    }
}
