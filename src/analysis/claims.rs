//! The paper's claims beside what the harness measures, one column per configuration of the
//! paper case: the paper's UKF, the disturbance-aware UKF (paper's sensors), and the
//! disturbance-aware UKF with the IMU. The claims and the columns are data ([`CLAIMS`],
//! [`COLUMNS`]); each cell flies its configuration over ten seeds (one noise realization
//! each). They are findings, not checks: they do not change the main command's exit code.

use crate::control::lqr::ControllerKind;
use crate::experiment::{DisturbanceSelection, Experiment, Feedback};
use crate::run::{run_experiment, RunError, RunOutcome};
use crate::vehicle::state::{Group, StateLayout};
use serde::Serialize;

/// Seeds each cell is measured over.
pub const SEEDS: u64 = 10;

/// A configuration the claims are measured on.
pub struct Column {
    /// Column heading.
    pub name: &'static str,
    /// The experiment it starts from (by name, among those the main command loaded).
    pub experiment: &'static str,
    /// What it changes in that experiment.
    pub setup: fn(&mut Experiment),
}

fn unchanged(_: &mut Experiment) {}

/// The disturbance-aware UKF with the paper's sensors: the components that a mass, CoM or
/// yaw-coefficient error of this vehicle exerts at a hover (see
/// `experiments/campaigns/paper_case_mismatch.toml`).
pub fn disturbance_aware(exp: &mut Experiment) {
    let l = exp.model_vehicle.layout();
    let [_, _, z] = l.position_axes();
    if let Some(spec) = exp.estimator.as_mut() {
        spec.disturbance.selection =
            DisturbanceSelection::Listed(vec![z, l.pitch(), l.yaw(), l.joint(0), l.joint(1)]);
    }
}

/// The three configurations of the paper case the claims are measured on.
pub const COLUMNS: [Column; 3] = [
    Column {
        name: "paper's UKF",
        experiment: "paper_case",
        setup: unchanged,
    },
    Column {
        name: "disturbance-aware UKF",
        experiment: "paper_case",
        setup: disturbance_aware,
    },
    Column {
        name: "disturbance-aware UKF + IMU",
        experiment: "paper_case_imu",
        setup: unchanged,
    },
];

/// What a claim measures over the seeds.
#[derive(Clone, Copy, Debug)]
pub enum Quantity {
    /// Worst channel's estimation RMSE of the group, worst seed.
    EstimationRmse(Group),
    /// Control error maximum from the criteria window's start, worst seed.
    ControlMax(Group),
}

/// One claim of the paper: what it says and the bound it implies (SI, radians).
pub struct Claim {
    /// What is claimed about (e.g. "position estimation").
    pub claim: &'static str,
    /// The paper's wording of the claim (e.g. "centimetre-level").
    pub paper: &'static str,
    /// What is measured to test it.
    pub quantity: Quantity,
    /// m or rad: the claim holds on a seed whose measured value is below it.
    pub bound: f64,
}

/// The paper's claims on estimation and control accuracy of the paper case.
pub const CLAIMS: [Claim; 6] = [
    Claim {
        claim: "position estimation",
        paper: "centimetre-level",
        quantity: Quantity::EstimationRmse(Group::Position),
        bound: 0.02,
    },
    Claim {
        claim: "attitude estimation",
        paper: "sub-degree",
        quantity: Quantity::EstimationRmse(Group::Attitude),
        bound: 0.017_453_292_519_943_295,
    },
    Claim {
        claim: "joint estimation",
        paper: "sub-degree",
        quantity: Quantity::EstimationRmse(Group::Joints),
        bound: 0.017_453_292_519_943_295,
    },
    Claim {
        claim: "attitude control (from 15 s)",
        paper: "better than 2°",
        quantity: Quantity::ControlMax(Group::Attitude),
        bound: 0.034_906_585_039_886_59,
    },
    Claim {
        claim: "joint control (from 15 s)",
        paper: "better than 1°",
        quantity: Quantity::ControlMax(Group::Joints),
        bound: 0.017_453_292_519_943_295,
    },
    Claim {
        claim: "position control (from 15 s)",
        paper: "within a few centimetres",
        quantity: Quantity::ControlMax(Group::Position),
        bound: 0.05,
    },
];

/// One cell: a configuration's measured value and whether the claim holds on every seed.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    /// Column name of the configuration.
    pub configuration: String,
    /// The worst value over the seeds and how many seeds hold, as text.
    pub measured: String,
    /// Whether the claim holds on every seed.
    pub holds: bool,
}

/// A claim and its cells.
#[derive(Clone, Debug, Serialize)]
pub struct ClaimRow {
    /// What is claimed about.
    pub claim: String,
    /// The paper's wording of the claim.
    pub paper: String,
    /// One cell per configuration measured.
    pub cells: Vec<Cell>,
}

fn value(layout: &StateLayout, out: &RunOutcome, q: Quantity) -> f64 {
    match q {
        Quantity::EstimationRmse(g) => out
            .estimation
            .as_ref()
            .map_or(f64::INFINITY, |m| m.worst_rmse(layout, g)),
        Quantity::ControlMax(g) => {
            if out.diverged.is_some() {
                return f64::INFINITY;
            }
            let m = &out.metrics;
            match g {
                Group::Position => m.max_position_error_in_window,
                Group::Attitude => m.max_attitude_error_in_window,
                _ => m.max_joint_error_in_window,
            }
        }
    }
}

fn describe(q: Quantity, worst: f64, holding: u64) -> String {
    let (scale, unit) = match q {
        Quantity::EstimationRmse(Group::Position) | Quantity::ControlMax(Group::Position) => {
            (100.0, " cm")
        }
        _ => (1f64.to_degrees(), "°"),
    };
    let what = match q {
        Quantity::EstimationRmse(_) => "RMSE",
        Quantity::ControlMax(_) => "max",
    };
    format!(
        "{what} ≤ {:.3}{unit}; {holding}/{SEEDS} seeds",
        worst * scale
    )
}

/// The claims measured on `experiments` (the main command's loaded set); a column whose
/// experiment is not among them is left out.
pub fn measure(experiments: &[&Experiment]) -> Result<Vec<ClaimRow>, RunError> {
    let mut columns: Vec<(&'static str, Vec<RunOutcome>, StateLayout)> = Vec::new();
    for col in &COLUMNS {
        let Some(base) = experiments.iter().find(|e| e.name == col.experiment) else {
            continue;
        };
        if base.estimator.is_none() {
            continue;
        }
        let mut runs = Vec::new();
        for seed in 1..=SEEDS {
            let mut e = (*base).clone();
            (col.setup)(&mut e);
            if let Some(spec) = e.estimator.as_mut() {
                spec.seed = seed;
            }
            runs.push(run_experiment(&e, Feedback::Estimate, false)?);
        }
        columns.push((col.name, runs, base.model_vehicle.layout()));
    }
    // Without the paper case there is nothing to set beside the paper's claims.
    let claims = if columns.is_empty() {
        &[][..]
    } else {
        &CLAIMS[..]
    };
    let mut rows: Vec<ClaimRow> = claims
        .iter()
        .map(|claim| ClaimRow {
            claim: claim.claim.into(),
            paper: claim.paper.into(),
            cells: columns
                .iter()
                .map(|(name, runs, layout)| {
                    let values: Vec<f64> = runs
                        .iter()
                        .map(|o| value(layout, o, claim.quantity))
                        .collect();
                    let worst = values.iter().copied().fold(0.0f64, f64::max);
                    let holding = values.iter().filter(|v| **v < claim.bound).count() as u64;
                    Cell {
                        configuration: (*name).into(),
                        measured: describe(claim.quantity, worst, holding),
                        holds: holding == SEEDS,
                    }
                })
                .collect(),
        })
        .collect();
    if let Some(row) = integral_action(experiments)? {
        rows.push(row);
    }
    if let Some(row) = lateral_push(experiments)? {
        rows.push(row);
    }
    if let Some(row) = rotor_failure(experiments)? {
        rows.push(row);
    }
    Ok(rows)
}

/// "A hexacopter with a fault-tolerant spin layout survives losing a rotor" (beyond the
/// paper): `rotor_failure` (loaded only for a vehicle that stays controllable with the
/// rotor stopped) flown with true-state feedback; it holds when the run passes, i.e. the
/// position is within 0.5 m of the reference from 5 s after the failure.
fn rotor_failure(experiments: &[&Experiment]) -> Result<Option<ClaimRow>, RunError> {
    let Some(exp) = experiments.iter().find(|e| e.name == "rotor_failure") else {
        return Ok(None);
    };
    let Some(failure) = exp.plant_effects.rotor_failures.first() else {
        return Ok(None);
    };
    let out = run_experiment(exp, Feedback::Truth, false)?;
    let layout = exp.model_vehicle.layout();
    let after = out
        .engine
        .time
        .iter()
        .zip(out.engine.truth.iter().zip(&out.engine.setpoint))
        .filter(|(t, _)| **t >= failure.time)
        .map(|(_, (x, r))| {
            layout
                .position()
                .map(|i| (x[i] - r[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0f64, f64::max);
    Ok(Some(ClaimRow {
        claim: format!(
            "rotor failure: {} stops at {} s",
            exp.model_vehicle.rotors[failure.rotor].name, failure.time
        ),
        paper: "(beyond the paper) hover held within 0.5 m from 5 s after".into(),
        cells: vec![Cell {
            configuration: "true-state feedback".into(),
            measured: format!(
                "max |Δp| {after:.3} m after the failure; criteria {}",
                if out.passed { "met" } else { "not met" }
            ),
            holds: out.passed,
        }],
    }))
}

/// "A fully actuated vehicle holds a lateral force with its base level" (not a claim of the
/// paper, whose quadcopter cannot): `lateral_push` (only loaded for a vehicle whose allocation
/// has rank 6) flown with true-state feedback; it holds when the run passes and roll and pitch
/// stay within 0.5° over the whole flight.
fn lateral_push(experiments: &[&Experiment]) -> Result<Option<ClaimRow>, RunError> {
    let Some(exp) = experiments.iter().find(|e| e.name == "lateral_push") else {
        return Ok(None);
    };
    let out = run_experiment(exp, Feedback::Truth, false)?;
    let layout = exp.model_vehicle.layout();
    let tilt = out
        .engine
        .truth
        .iter()
        .flat_map(|x| layout.tilt().map(|i| x[i].abs()))
        .fold(0.0f64, f64::max)
        .to_degrees();
    Ok(Some(ClaimRow {
        claim: "full actuation: 1 m sideways, then a 3 N lateral push".into(),
        paper: "(beyond the paper) held with the base level within 0.5°".into(),
        cells: vec![Cell {
            configuration: "true-state feedback".into(),
            measured: format!(
                "max tilt {tilt:.3}° over the flight; criteria {}",
                if out.passed { "met" } else { "not met" }
            ),
            holds: out.passed && tilt < 0.5,
        }],
    }))
}

/// "Integral action removes the steady-state error": `payload_mismatch` (plant links 10 %
/// heavier) flown with plain LQR and with LQR-I, true-state feedback; it holds when LQR-I's
/// final position error is below a tenth of LQR's.
fn integral_action(experiments: &[&Experiment]) -> Result<Option<ClaimRow>, RunError> {
    let Some(exp) = experiments.iter().find(|e| e.name == "payload_mismatch") else {
        return Ok(None);
    };
    let mut plain = (*exp).clone();
    plain.controller.kind = ControllerKind::Lqr;
    plain.controller.weights.integral.clear();
    let layout = exp.model_vehicle.layout();
    let last = |o: &RunOutcome| {
        o.metrics
            .channels
            .iter()
            .take(layout.position().len())
            .map(|c| c.final_error.powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let lqr = run_experiment(&plain, Feedback::Truth, false)?;
    let lqr_i = run_experiment(exp, Feedback::Truth, false)?;
    let (e_lqr, e_lqri) = (last(&lqr), last(&lqr_i));
    Ok(Some(ClaimRow {
        claim: "integral action, plant links +10 %".into(),
        paper: "removes the steady-state error".into(),
        cells: vec![Cell {
            configuration: "true-state feedback".into(),
            measured: format!("final |Δp| LQR {e_lqr:.2e} m, LQR-I {e_lqri:.2e} m"),
            holds: e_lqri < 0.1 * e_lqr,
        }],
    }))
}
