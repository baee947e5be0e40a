//! Default experiments generated for a vehicle: what the main command flies when the shipped
//! experiments do not fit the vehicle passed with `--urdf` (another joint count).
//!
//! Three experiments, each with criteria a good LQR-I meets, written as experiment TOML (so
//! they go through the same validation as a user's file, and a user can print and edit them):
//! - `generated_hover_hold`: from a 0.5 m, 10° yaw offset to a hover at 2 m (truth feedback);
//! - `generated_arm_step`: hovering, every joint steps to a pose a quarter of its range away
//!   (at most 30°) and back (truth feedback);
//! - `generated_waypoint_leg`: a 1.2 m leg with a climb, fed by the paper's UKF from the
//!   paper's sensors (estimate feedback, estimation criteria).
//!
//! Joint poses stay a tenth of each joint's range inside its limits (continuous joints: home
//! 0, steps of 30°).

use super::{parse_experiment_for, Experiment, ExperimentError};
use crate::vehicle::Vehicle;
use std::fmt::Write;

/// A joint's home pose (0 clamped a tenth of the range inside the limits) and its step target.
fn joint_poses(vehicle: &Vehicle) -> (Vec<f64>, Vec<f64>) {
    let mut home = Vec::new();
    let mut step = Vec::new();
    for (j, joint) in vehicle.joints.iter().enumerate() {
        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
        if !(hi - lo).is_finite() {
            // A continuous joint: no limits to keep away from.
            home.push(0.0);
            step.push(if j % 2 == 0 { 1.0 } else { -1.0 } * 30f64.to_radians());
            continue;
        }
        let margin = 0.1 * (hi - lo);
        let h = 0.0f64.clamp(lo + margin, hi - margin);
        let size = (0.25 * (hi - lo)).min(30f64.to_radians());
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        // Step away from the nearer limit when the preferred direction has no room.
        let target = if h + sign * size > hi - margin || h + sign * size < lo + margin {
            h - sign * size
        } else {
            h + sign * size
        };
        home.push(h);
        step.push(target.clamp(lo + margin, hi - margin));
    }
    (home, step)
}

fn degrees(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{:.3}", x.to_degrees())).collect();
    format!("[{}]", parts.join(", "))
}

fn header(s: &mut String, name: &str, description: &str, vehicle: &Vehicle) {
    let urdf = toml::Value::String(vehicle.source.display().to_string());
    let _ = writeln!(s, "name = \"{name}\"\ndescription = \"{description}\"\n");
    let _ = writeln!(s, "[vehicle]\nurdf = {urdf}\n");
}

fn waypoint(s: &mut String, time: f64, position: [f64; 3], joints: &[f64]) {
    let _ = writeln!(
        s,
        "[[reference.waypoint]]\ntime = {time:.1}\nposition = [{:.3}, {:.3}, {:.3}]\nyaw_deg = 0.0\njoints_deg = {}\n",
        position[0],
        position[1],
        position[2],
        degrees(joints)
    );
}

/// Criteria every generated experiment shares: the arm keeps 5 mm from the base and the
/// rotor disks, the vehicle stays 0.5 m above the ground.
const CLEARANCES: &str = "min_arm_clearance = 0.005\nmin_ground_clearance = 0.5\n";

fn hover_hold(vehicle: &Vehicle, home: &[f64]) -> String {
    let mut s = String::new();
    header(
        &mut s,
        "generated_hover_hold",
        "Generated for the vehicle: from a 0.5 m and 10° yaw offset to a hover at 2 m",
        vehicle,
    );
    let _ = writeln!(
        s,
        "[initial]\nposition = [0.3, -0.3, 1.7]\nattitude_deg = [2.0, -2.0, 10.0]\njoints_deg = {}\n",
        degrees(home)
    );
    let _ = writeln!(
        s,
        "[reference]\nposition = [0.0, 0.0, 2.0]\nyaw_deg = 0.0\njoints_deg = {}\n",
        degrees(home)
    );
    s.push_str(
        "[simulation]\nduration = 15.0\nfeedback = \"truth\"\n\n[controller]\nkind = \"lqr_i\"\n\n",
    );
    // True-state LQR-I on a plant that is its model settles to round-off (measured 0.31 mm,
    // 0.033°, 2e-4° at 12 s on 1- and 3-joint arms, the integrators' tail); 5 mm and 0.2°
    // leave room for a slower vehicle and fail a loop that does not settle within 12 s.
    s.push_str("[criteria]\nfrom_time = 12.0\nmax_position_error = 0.005\nmax_attitude_error_deg = 0.2\nmax_joint_error_deg = 0.2\n");
    s.push_str(CLEARANCES);
    s
}

fn arm_step(vehicle: &Vehicle, home: &[f64], step: &[f64]) -> String {
    let mut s = String::new();
    header(
        &mut s,
        "generated_arm_step",
        "Generated for the vehicle: hovering, every joint steps a quarter of its range (at most 30°) and back",
        vehicle,
    );
    let _ = writeln!(
        s,
        "[initial]\nposition = [0.0, 0.0, 2.0]\nattitude_deg = [0.0, 0.0, 0.0]\njoints_deg = {}\n",
        degrees(home)
    );
    s.push_str("[reference]\ninterpolation = \"linear\"\n\n");
    let p = [0.0, 0.0, 2.0];
    for (t, q) in [
        (0.0, home),
        (1.0, home),
        (3.0, step),
        (6.0, step),
        (8.0, home),
        (14.0, home),
    ] {
        waypoint(&mut s, t, p, q);
    }
    // A quarter of 1/(0.1 N·m)²: the joint loop well inside the 100 Hz sample rate for any
    // link inertia the loader accepts (the shipped arm_swing uses 1/(0.1 N·m)²).
    s.push_str("[simulation]\nduration = 14.0\nfeedback = \"truth\"\n\n[controller]\nkind = \"lqr_i\"\n\n[controller.r]\njoint_torque = 100.0\n\n");
    // Six seconds after the arm is back home: measured 1.5e-4 m, 2.3e-3°, 2.9e-3° at worst
    // (3 joints); the bounds are the shipped arm_swing's (1 mm, 0.05°) loosened 2× for arms
    // the harness has not seen.
    s.push_str("[criteria]\nfrom_time = 12.0\nmax_position_error = 0.002\nmax_attitude_error_deg = 0.1\nmax_joint_error_deg = 0.1\n");
    s.push_str(CLEARANCES);
    s
}

fn waypoint_leg(vehicle: &Vehicle, home: &[f64]) -> String {
    let mut s = String::new();
    header(
        &mut s,
        "generated_waypoint_leg",
        "Generated for the vehicle: a 1.2 m leg with a 0.5 m climb, LQR-I fed by the paper's UKF",
        vehicle,
    );
    let _ = writeln!(
        s,
        "[initial]\nposition = [0.0, 0.0, 2.0]\nattitude_deg = [0.0, 0.0, 0.0]\njoints_deg = {}\n",
        degrees(home)
    );
    s.push_str("[reference]\ninterpolation = \"linear\"\n\n");
    for (t, p) in [
        (0.0, [0.0, 0.0, 2.0]),
        (1.0, [0.0, 0.0, 2.0]),
        (5.0, [1.0, 0.5, 2.5]),
        (16.0, [1.0, 0.5, 2.5]),
    ] {
        waypoint(&mut s, t, p, home);
    }
    s.push_str("[simulation]\nduration = 16.0\nfeedback = \"estimate\"\n\n[controller]\nkind = \"lqr_i\"\n\n");
    s.push_str("[estimator]\nkind = \"ukf\"\nrate = 100.0\nseed = 1\nrmse_from_time = 2.0\n\n");
    // The paper's sensors (3.2 cm position noise at 100 Hz, no rate sensor) leave an attitude
    // control error of 1.2–1.5° RMS on 1- to 3-joint arms (the paper case's own bound is 2°
    // on the maximum, from 15 s); 2° RMS flags a loop that is worse than that floor.
    // Position RMS 1.1–1.8 cm and estimation RMSE 7.5–8.3 mm, 0.24–0.26°, 0.05° measured:
    // the paper case's estimation bounds (2 cm, 1°, 1°) and a 2 cm position RMS hold them.
    s.push_str("[criteria]\nfrom_time = 12.0\nmax_position_rms = 0.02\nmax_attitude_rms_deg = 2.0\nmax_joint_rms_deg = 1.0\nmax_position_rmse = 0.02\nmax_attitude_rmse_deg = 1.0\nmax_joint_rmse_deg = 1.0\n");
    s.push_str(CLEARANCES);
    s
}

/// The TOML of each generated experiment, by name.
pub fn default_set_toml(vehicle: &Vehicle) -> Vec<(String, String)> {
    let (home, step) = joint_poses(vehicle);
    vec![
        ("generated_hover_hold".into(), hover_hold(vehicle, &home)),
        ("generated_arm_step".into(), arm_step(vehicle, &home, &step)),
        (
            "generated_waypoint_leg".into(),
            waypoint_leg(vehicle, &home),
        ),
    ]
}

/// The generated experiments, validated for `vehicle`. Their source is named
/// `<vehicle's directory>/generated/<name>.toml` (not a file on disk).
pub fn default_set(vehicle: &Vehicle) -> Result<Vec<Experiment>, ExperimentError> {
    let dir = vehicle
        .source
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join("generated");
    default_set_toml(vehicle)
        .into_iter()
        .map(|(name, text)| {
            parse_experiment_for(&text, &dir.join(format!("{name}.toml")), Some(vehicle))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;
    use std::path::Path;

    fn vehicle(file: &str) -> Vehicle {
        load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap()
    }

    #[test]
    fn the_generated_set_validates_for_one_two_and_three_joints() {
        for (file, n) in [
            ("tests/data/arm_1dof.urdf", 1),
            ("urdf/muav.urdf", 2),
            ("tests/data/arm_3dof.urdf", 3),
        ] {
            let v = vehicle(file);
            let set = default_set(&v).unwrap();
            assert_eq!(set.len(), 3);
            for e in &set {
                assert_eq!(e.model_vehicle.n_joints(), n, "{}", e.name);
                assert_eq!(e.plant_vehicle.source, v.source);
                assert!(e.name.starts_with("generated_"));
            }
        }
    }

    #[test]
    fn joint_poses_stay_a_tenth_of_the_range_inside_the_limits() {
        let v = vehicle("tests/data/arm_3dof.urdf");
        let (home, step) = joint_poses(&v);
        for (j, joint) in v.joints.iter().enumerate() {
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            let margin = 0.1 * (hi - lo) - 1e-12;
            for q in [home[j], step[j]] {
                assert!(q >= lo + margin && q <= hi - margin, "joint {j}: {q}");
            }
            assert!((step[j] - home[j]).abs() > 0.1, "joint {j} barely moves");
        }
    }
}
