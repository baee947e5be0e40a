//! Per-term agreement at single states, before any trajectory: the mass matrix and the
//! generalized accelerations of the model against the engine's.

use crate::model::Model;
use crate::plant::{EnginePlant, PlantConfig, PlantError};
use crate::vehicle::Vehicle;
use rand::{rngs::StdRng, Rng, SeedableRng};

/// A seeded random state of `vehicle` away from the Euler singularity (|θ| ≤ 1.2 rad),
/// positions within ±2 m of (5, 5, 5), roll and yaw within ±3 rad, each joint within its
/// limits less 0.01 rad (±3 rad for a continuous one: the engine's stops are not what is
/// checked here), rates within ±2.
pub fn random_state(rng: &mut StdRng, vehicle: &Vehicle) -> Vec<f64> {
    let l = vehicle.layout();
    let nq = l.nq();
    let joint_range = |i: usize| {
        let j = l.joints().position(|k| k == i)?;
        let lim = &vehicle.joints[j].limits;
        (lim.upper - lim.lower)
            .is_finite()
            .then_some((lim.lower + 0.01, lim.upper - 0.01))
    };
    (0..l.nx())
        .map(|i| {
            if l.position().contains(&i) {
                5.0 + rng.random_range(-2.0..2.0)
            } else if i == l.pitch() {
                rng.random_range(-1.2..1.2)
            } else if let Some((lo, hi)) = joint_range(i) {
                rng.random_range(lo..hi)
            } else if i < nq {
                rng.random_range(-3.0..3.0)
            } else {
                rng.random_range(-2.0..2.0)
            }
        })
        .collect()
}

/// Largest ‖B_model − Gᵀ M_engine G‖_F / ‖B_model‖_F over `count` seeded random states.
pub fn mass_matrix_discrepancy(
    vehicle: &Vehicle,
    model: &Model,
    count: usize,
    seed: u64,
) -> Result<f64, PlantError> {
    let mut plant = EnginePlant::new(vehicle, PlantConfig::default())?;
    let mut data = model.data::<f64>();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut worst = 0.0f64;
    for _ in 0..count {
        let x = random_state(&mut rng, vehicle);
        let b_model = model.mass_matrix(&x[model.layout().coordinates()], &mut data);
        let b_engine = plant.mass_matrix_in_paper_coordinates(&x)?;
        worst = worst.max((&b_model - &b_engine).norm() / b_model.norm());
    }
    Ok(worst)
}

/// Largest |ξ̈_model − ξ̈_engine|∞ / max(1, |ξ̈_model|∞) over `count` seeded random states and
/// inputs (thrusts 5–18 N, joint torques ±0.5 N·m).
///
/// The engine's acceleration is measured as its one-step velocity change (ξ̇(h) − ξ̇(0))/h,
/// which is the acceleration plus O(h) (first-order integrator), Richardson-extrapolated as
/// 2a(h) − a(2h) at h = 1e-6 s: the O(h²) remainder is ~|ξ̈|(λh)² ≈ 1e-10 for rates ≲ 10/s
/// and rounding ~3·1e-16|ξ̇|/h ≈ 1e-9, so a correct model stays below 1e-6.
pub fn acceleration_discrepancy(
    vehicle: &Vehicle,
    model: &Model,
    count: usize,
    seed: u64,
) -> Result<f64, PlantError> {
    let layout = model.layout();
    let (nq, nu) = (layout.nq(), layout.nu());
    let mut data = model.data::<f64>();
    let mut rng = StdRng::seed_from_u64(seed);
    let engine_accel = |x: &[f64], u: &[f64], h: f64| -> Result<Vec<f64>, PlantError> {
        let mut plant = EnginePlant::new(
            vehicle,
            PlantConfig {
                dt: h,
                substeps: 1,
                gravity: model.gravity(),
            },
        )?;
        plant.set_state(x)?;
        let x0 = plant.state();
        plant.step(u)?;
        let x1 = plant.state();
        Ok(layout.velocities().map(|i| (x1[i] - x0[i]) / h).collect())
    };
    let mut worst = 0.0f64;
    for _ in 0..count {
        let x = random_state(&mut rng, vehicle);
        let u: Vec<f64> = (0..nu)
            .map(|i| {
                if i < layout.joint_input(0) {
                    rng.random_range(5.0..18.0)
                } else {
                    rng.random_range(-0.5..0.5)
                }
            })
            .collect();
        let mut model_acc = vec![0.0; nq];
        if model
            .accelerations(&x, &u, &mut data, &mut model_acc)
            .is_err()
        {
            return Ok(f64::INFINITY);
        }
        let h = 1e-6;
        let a1 = engine_accel(&x, &u, h)?;
        let a2 = engine_accel(&x, &u, 2.0 * h)?;
        let scale = model_acc.iter().fold(1.0f64, |m, a| m.max(a.abs()));
        for i in 0..nq {
            worst = worst.max((2.0 * a1[i] - a2[i] - model_acc[i]).abs() / scale);
        }
    }
    Ok(worst)
}

/// Per-term bounds: B to 1e-9 relative (the bound; both sides are exact, rounding
/// is ~1e-16), accelerations to 1e-6 relative (see [`acceleration_discrepancy`]).
pub const MASS_MATRIX_TOLERANCE: f64 = 1e-9;
/// Relative tolerance on the per-term acceleration discrepancy.
pub const ACCELERATION_TOLERANCE: f64 = 1e-6;
