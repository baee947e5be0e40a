//! A property test over vehicles: for seeded random valid vehicles (the paper's base with an
//! arm of 1–4 revolute joints, axes among X, Y, Z and tilted, shoulder offsets of a few
//! centimetres, thin-tube links of 0.05–0.5 kg; `tests/common/random_vehicle.rs`):
//! - the correct model (built from the same URDF) is called Agree by the whole check the
//!   main command runs (per term and along the conditioned profiles; Inconclusive fails);
//! - the lightest link's mass +5 % and every joint's axis sign flipped, each in turn, are a
//!   Mismatch with D₀ ≥ 10 × (tolerance + the extrapolation's error) on some channel;
//! - every planted defect of `agreement::defects` is a Mismatch too, caught at ≥ 10× its
//!   tolerance by the check that sees it best: along the trajectories (× (tolerance + E)) or
//!   per term (B against the engine's mass matrix at 1e-9, ξ̈ at 1e-6). Both ratios are
//!   printed. The trajectories alone cannot hold 10× for every vehicle: eq. (14) without the
//!   transpose barely changes the motion of a single link turning about Y, whose Y-Y inertia
//!   the error leaves alone (1.5× on seeds 2 and 5), while it changes B's other entries far
//!   beyond the per-term tolerance. `tests/planted_defects.rs` holds each at ≥ 10× along the
//!   trajectories on the shipped vehicles.
//!
//! CI checks 20 vehicles (seeds 0–19, in four tests that run in parallel); more by hand:
//! `MUAV_RANDOM_VEHICLES=200 cargo test --release --test vehicle_property -- --ignored`.

mod common;

use common::random_vehicle::random_vehicle;
use muav_validate::analysis::agreement::defects::PlantedDefect;
use muav_validate::analysis::agreement::per_term::{
    acceleration_discrepancy, mass_matrix_discrepancy, ACCELERATION_TOLERANCE,
    MASS_MATRIX_TOLERANCE,
};
use muav_validate::analysis::agreement::{
    check_against, engine_runs, judge_model, AgreementReport, EngineRuns, LadderConfig, Verdict,
};
use muav_validate::model::Model;
use muav_validate::vehicle::{parse_urdf, Vehicle};

/// A defect must stand this far above what a correct model can leave: the 10×.
const DETECTION: f64 = 10.0;

/// What one vehicle gave.
struct Outcome {
    seed: u64,
    joints: usize,
    levels: Vec<usize>,
    /// Smallest detection ratio of the two structural defects, and of the planted ones.
    structural: f64,
    planted: f64,
}

fn judged(model: &Model, runs: &EngineRuns) -> AgreementReport {
    judge_model(model, runs, &LadderConfig::default())
}

/// The per-term check's discrepancy for `model` against the engine's `v`, in units of its
/// tolerance: the larger of B's (100 states) and ξ̈'s (30 states), as `agree` counts them.
fn per_term_ratio(v: &Vehicle, model: &Model) -> f64 {
    let b = mass_matrix_discrepancy(v, model, 100, 1).expect("the engine builds the vehicle");
    let a = acceleration_discrepancy(v, model, 30, 2).expect("the engine steps the vehicle");
    (b / MASS_MATRIX_TOLERANCE).max(a / ACCELERATION_TOLERANCE)
}

fn the_lightest_link_heavier(v: &Vehicle) -> (String, Model) {
    let k = (1..v.bodies.len())
        .min_by(|&a, &b| {
            v.bodies[a]
                .inertial
                .mass
                .total_cmp(&v.bodies[b].inertial.mass)
        })
        .expect("an arm has a link");
    let mut w = v.clone();
    w.bodies[k].inertial.mass *= 1.05;
    (
        format!("link {} mass +5 %", v.bodies[k].name),
        Model::new(&w, 9.81),
    )
}

fn the_axis_flipped(v: &Vehicle, j: usize) -> (String, Model) {
    let mut w = v.clone();
    w.joints[j].axis = -w.joints[j].axis;
    (
        format!("joint {} axis sign", v.joints[j].name),
        Model::new(&w, 9.81),
    )
}

fn check_vehicle(seed: u64) -> Outcome {
    let drawn = random_vehicle(seed);
    let path = common::manifest(&format!("tests/data/random_{seed}.urdf"));
    let v = parse_urdf(&drawn.urdf, &path)
        .unwrap_or_else(|e| panic!("seed {seed}: the loader refuses a valid vehicle: {e}"));
    let cfg = LadderConfig::default();
    let model = Model::new(&v, 9.81);
    let runs = engine_runs(&v, &model, &cfg).unwrap();
    let check = check_against(&v, &model, &runs, &cfg).unwrap();
    let t = &check.trajectories;
    for p in &t.profiles {
        if let Some(c) = &p.conditioning {
            for r in &c.refused {
                println!("seed {seed} {}: {r}", p.profile);
            }
        }
    }
    assert_eq!(
        check.verdict,
        Verdict::Agree,
        "seed {seed} ({} joints): the correct model is not called Agree: per term {:?}, \
         mismatched {:?}, inconclusive {:?}",
        drawn.n_joints,
        check.per_term.verdict,
        t.mismatched_channels,
        t.profiles
            .iter()
            .filter_map(|p| p.inconclusive.as_deref())
            .collect::<Vec<_>>()
    );
    let mut structural = f64::INFINITY;
    let mut defects = vec![the_lightest_link_heavier(&v)];
    defects.extend((0..v.joints.len()).map(|j| the_axis_flipped(&v, j)));
    for (what, model) in defects {
        let r = judged(&model, &runs);
        let ratio = r.largest_detection_ratio();
        assert_eq!(
            r.verdict,
            Verdict::Mismatch,
            "seed {seed}: {what} went unnoticed"
        );
        assert!(
            ratio >= DETECTION,
            "seed {seed}: {what} caught at only {ratio:.2}× (tolerance + E)"
        );
        structural = structural.min(ratio);
    }
    let mut planted = f64::INFINITY;
    let mut planted_best = f64::INFINITY;
    for d in PlantedDefect::ALL {
        let model = d.model(&v, 9.81);
        let r = judged(&model, &runs);
        assert_eq!(
            r.verdict,
            Verdict::Mismatch,
            "seed {seed}: {d:?} went unnoticed"
        );
        let (along, per_term) = (r.largest_detection_ratio(), per_term_ratio(&v, &model));
        assert!(
            along.max(per_term) >= DETECTION,
            "seed {seed}: {d:?} caught at only {along:.2}× along the trajectories and \
             {per_term:.2}× per term"
        );
        planted = planted.min(along);
        planted_best = planted_best.min(along.max(per_term));
    }
    let levels = t
        .profiles
        .iter()
        .map(|p| p.conditioning.as_ref().map_or(0, |c| c.level.level))
        .collect();
    let o = Outcome {
        seed,
        joints: drawn.n_joints,
        levels,
        structural,
        planted,
    };
    println!(
        "seed {}: {} joints, Agree (worst (D0 + E)/tol {:.2e}), profile levels {:?}, mass and \
         axis defects caught at ≥ {:.3e}×, planted defects at ≥ {:.3e}× (tolerance + E) along \
         the trajectories, ≥ {:.3e}× by the check that sees each best",
        o.seed,
        o.joints,
        t.largest_bound_ratio(),
        o.levels,
        o.structural,
        o.planted,
        planted_best
    );
    o
}

fn check_seeds(seeds: std::ops::Range<u64>) {
    for seed in seeds {
        check_vehicle(seed);
    }
}

#[test]
fn random_vehicles_0_to_4_agree_and_every_defect_is_caught() {
    check_seeds(0..5);
}

#[test]
fn random_vehicles_5_to_9_agree_and_every_defect_is_caught() {
    check_seeds(5..10);
}

#[test]
fn random_vehicles_10_to_14_agree_and_every_defect_is_caught() {
    check_seeds(10..15);
}

#[test]
fn random_vehicles_15_to_19_agree_and_every_defect_is_caught() {
    check_seeds(15..20);
}

/// The same over `MUAV_RANDOM_VEHICLES` seeds (default 200) from 20 on, with a tally.
#[test]
#[ignore]
fn many_random_vehicles() {
    let count: u64 = std::env::var("MUAV_RANDOM_VEHICLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    let outcomes: Vec<Outcome> = (20..20 + count).map(check_vehicle).collect();
    for n in 1..=4 {
        let of_n: Vec<&Outcome> = outcomes.iter().filter(|o| o.joints == n).collect();
        let redesigned = of_n
            .iter()
            .filter(|o| o.levels.iter().any(|l| *l > 0))
            .count();
        println!(
            "{n} joints: {} vehicles, all Agree; {redesigned} with a profile redesigned; \
             structural defects at ≥ {:.3e}×, planted at ≥ {:.3e}×",
            of_n.len(),
            of_n.iter()
                .map(|o| o.structural)
                .fold(f64::INFINITY, f64::min),
            of_n.iter().map(|o| o.planted).fold(f64::INFINITY, f64::min)
        );
    }
}

/// Random multirotors with arm trees (`common::random_vehicle::random_tree`: 4–8 rotors,
/// planar or tilted, 1–4 joints hung from random earlier bodies, some prismatic): the correct
/// model is called Agree by the whole check, per term and along the trajectories, and a link
/// mass 5 % off is a Mismatch at ≥ 10× (tolerance + E).
#[test]
fn random_multirotors_with_arm_trees_agree() {
    use common::random_vehicle::random_tree;
    let cfg = LadderConfig::default();
    let (mut branched, mut sliding) = (0, 0);
    for seed in 0..8 {
        let drawn = random_tree(seed);
        let path = common::manifest(&format!("tests/data/random_tree_{seed}.urdf"));
        let v = parse_urdf(&drawn.urdf, &path)
            .unwrap_or_else(|e| panic!("seed {seed}: the loader refuses a valid vehicle: {e}"));
        branched += usize::from(!v.is_serial());
        sliding += usize::from(v.has_prismatic_joint());
        let model = Model::new(&v, 9.81);
        let runs = engine_runs(&v, &model, &cfg).unwrap();
        let check = check_against(&v, &model, &runs, &cfg).unwrap();
        assert_eq!(
            check.verdict,
            Verdict::Agree,
            "seed {seed} ({} rotors, tilt {:.1}°, parents {:?}, prismatic {:?}): per term {:?}, \
             mismatched {:?}",
            drawn.n_rotors,
            drawn.tilt.to_degrees(),
            drawn.parents,
            drawn.prismatic,
            check.per_term.verdict,
            check.trajectories.mismatched_channels,
        );
        let (what, heavier) = the_lightest_link_heavier(&v);
        let r = judged(&heavier, &runs);
        let ratio = r.largest_detection_ratio();
        println!(
            "tree seed {seed}: {} rotors, tilt {:.1}°, parents {:?}, prismatic {:?}: Agree \
             (worst (D0 + E)/tol {:.2e}); {what} caught at {ratio:.3e}×",
            drawn.n_rotors,
            drawn.tilt.to_degrees(),
            drawn.parents,
            drawn.prismatic,
            check.trajectories.largest_bound_ratio(),
        );
        assert_eq!(
            r.verdict,
            Verdict::Mismatch,
            "seed {seed}: {what} went unnoticed"
        );
        assert!(
            ratio >= DETECTION,
            "seed {seed}: {what} caught at only {ratio:.2}×"
        );
    }
    // The seeds cover what the test is for.
    assert!(
        branched >= 2 && sliding >= 2,
        "{branched} branched, {sliding} with a slider"
    );
}
