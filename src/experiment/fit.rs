//! Whether an experiment's poses fit the vehicle it flies: every joint angle it asks for
//! (the initial state, each reference or waypoint) inside the model vehicle's joint limits,
//! and, for an experiment flown on a vehicle it was not written for, every reference pose
//! (and the poses a linear segment passes through) clear of the ground and the base as its own
//! clearance criteria require (zero when it sets none: the arm must not pass below the ground
//! or into the base).

use super::Criteria;
use crate::control::reference::{pose_state_into, ReferenceSchedule};
use crate::vehicle::clearance::ClearanceModel;
use crate::vehicle::Vehicle;

/// A pose that does not fit: the key it was written under and what is wrong.
pub(super) struct Misfit {
    pub key: String,
    pub problem: String,
}

/// The key of waypoint `k` of `reference` (a single pose is written without waypoints).
fn waypoint_key(waypoints_written: bool, k: usize) -> String {
    if waypoints_written {
        format!("reference.waypoint[{k}]")
    } else {
        "reference".to_string()
    }
}

/// Every joint angle of `initial` and of the reference inside `vehicle`'s limits.
pub(super) fn joint_limits(
    vehicle: &Vehicle,
    initial: &[f64],
    reference: &ReferenceSchedule,
    waypoints_written: bool,
) -> Result<(), Misfit> {
    let layout = vehicle.layout();
    let initial_joints: Vec<f64> = layout.joints().map(|i| initial[i]).collect();
    let poses = std::iter::once(("initial".to_string(), &initial_joints[..])).chain(
        reference
            .waypoints
            .iter()
            .enumerate()
            .map(|(k, w)| (waypoint_key(waypoints_written, k), &w.pose.joints[..])),
    );
    for (key, joints) in poses {
        for (joint, &q) in vehicle.joints.iter().zip(joints) {
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            if q < lo || q > hi {
                return Err(Misfit {
                    key: format!("{key}.joints_deg"),
                    problem: format!(
                        "joint '{}' at {:.2}° is outside its limits [{:.2}°, {:.2}°] ({lo} to {hi} rad in {})",
                        joint.name,
                        q.to_degrees(),
                        lo.to_degrees(),
                        hi.to_degrees(),
                        vehicle.source.display()
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Poses checked between two waypoints of a linear segment.
const SEGMENT_SAMPLES: usize = 8;

/// Every reference pose of `reference` (level, at rest; with linear interpolation also
/// [`SEGMENT_SAMPLES`] poses inside each segment) clear of the ground and of the base by the
/// experiment's clearance criteria (zero where it sets none).
pub(super) fn geometry(
    plant: &Vehicle,
    reference: &ReferenceSchedule,
    criteria: &Criteria,
    waypoints_written: bool,
) -> Result<(), Misfit> {
    let shapes = ClearanceModel::new(plant);
    if !shapes.has_arm_and_base_shapes() {
        return Ok(());
    }
    let layout = plant.layout();
    let ground = criteria.min_ground_clearance.unwrap_or(0.0);
    let arm = criteria.min_arm_clearance.unwrap_or(0.0);
    let mut x = vec![0.0; layout.nx()];
    for (k, s, t) in reference.checkpoints(SEGMENT_SAMPLES) {
        pose_state_into(&layout, &reference.pose_at(t), &mut x);
        let c = shapes.at(&x);
        let at = if s == 0 {
            waypoint_key(waypoints_written, k)
        } else {
            format!(
                "{} (on the way to the next, t = {t:.2} s)",
                waypoint_key(true, k)
            )
        };
        if c.ground < ground {
            return Err(Misfit {
                    key: at,
                    problem: format!(
                        "the vehicle's lowest point would be {:.3} m {} the ground (min_ground_clearance {ground} m)",
                        c.ground.abs(),
                        if c.ground < 0.0 { "below" } else { "above" }
                    ),
                });
        }
        if c.arm_to_base < arm {
            return Err(Misfit {
                    key: at,
                    problem: format!(
                        "the arm would come {:.3} m from the base or a rotor disk (min_arm_clearance {arm} m)",
                        c.arm_to_base
                    ),
                });
        }
    }
    Ok(())
}
