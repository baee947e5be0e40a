//! Default experiments generated for a vehicle: what the main command flies when the shipped
//! experiments do not fit the vehicle passed with `--urdf` (another joint count).
//!
//! Three experiments, written as experiment TOML (so they go through the same validation as a
//! user's file, and a user can print and edit them):
//! - `generated_hover_hold`: from a 0.5 m, 10° yaw offset to a hover at 2 m (truth feedback);
//! - `generated_arm_step`: hovering, every joint steps to a pose a quarter of its range away
//!   (at most 30°) and back (truth feedback);
//! - `generated_waypoint_leg`: a 1.2 m leg with a climb, fed by the paper's UKF from the
//!   paper's sensors (estimate feedback, estimation criteria).
//!
//! Joint poses stay a tenth of each joint's range inside its limits (continuous joints: home
//! 0, steps of 30°).
//!
//! The arm step's gains are scheduled along its strokes, not only at its ends: a gain designed
//! at one end need not hold the arm at the other (a yaw shoulder 4 cm off the base centre,
//! flown with the gains of its ends, has a frozen-pose loop of spectral radius 10.6 on the
//! return stroke: its joint torques ring between their limits and the rotors saturate). Each
//! stroke carries [`STROKE_WAYPOINTS`] waypoints to start with, doubled until the schedule
//! holds at every pose along the path ([`crate::control::schedule`]); a vehicle for which no
//! schedule holds is refused with the check's figures rather than flown.
//!
//! The criteria's bounds are not written for any one arm: they are set before the set flies,
//! from each experiment's own linear design ([`crate::analysis::prediction::generated_set`]: the
//! linear loop's response along the reference for the truth-fed two, the LQG noise floor for
//! the leg, times a stated margin). So this module writes the set twice: once without bounds
//! ([`designed_set`], whose controllers the prediction needs), then with them ([`parse_set`]).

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
        // A quarter of the range, at most 30° for a revolute joint.
        let size = match joint.kind {
            crate::vehicle::JointKind::Revolute => (0.25 * (hi - lo)).min(30f64.to_radians()),
            crate::vehicle::JointKind::Prismatic => 0.25 * (hi - lo),
        };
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

/// `joints_deg = [..]` (the revolute joints, in degrees) and, for an arm with sliders,
/// `joints_m = [..]` (the prismatic joints, in metres), from one value per joint (SI).
fn joint_fields(vehicle: &Vehicle, v: &[f64]) -> String {
    let prismatic = |j: usize| vehicle.joints[j].kind == crate::vehicle::JointKind::Prismatic;
    let list = |slides: bool| -> String {
        let parts: Vec<String> = (0..v.len())
            .filter(|&j| prismatic(j) == slides)
            .map(|j| {
                if slides {
                    format!("{:.4}", v[j])
                } else {
                    format!("{:.3}", v[j].to_degrees())
                }
            })
            .collect();
        format!("[{}]", parts.join(", "))
    };
    if vehicle.has_prismatic_joint() {
        format!("joints_deg = {}\njoints_m = {}", list(false), list(true))
    } else {
        format!("joints_deg = {}", list(false))
    }
}

fn header(s: &mut String, name: &str, description: &str, vehicle: &Vehicle) {
    let urdf = toml::Value::String(vehicle.source.display().to_string());
    let _ = writeln!(s, "name = \"{name}\"\ndescription = \"{description}\"\n");
    let _ = writeln!(s, "[vehicle]\nurdf = {urdf}\n");
}

fn waypoint(s: &mut String, vehicle: &Vehicle, time: f64, position: [f64; 3], joints: &[f64]) {
    let _ = writeln!(
        s,
        "[[reference.waypoint]]\ntime = {time:.1}\nposition = [{:.3}, {:.3}, {:.3}]\nyaw_deg = 0.0\n{}\n",
        position[0],
        position[1],
        position[2],
        joint_fields(vehicle, joints)
    );
}

/// Criteria every generated experiment shares: the arm keeps 5 mm from the base and the
/// rotor disks, the vehicle stays 0.5 m above the ground.
const CLEARANCES: &str = "min_arm_clearance = 0.005\nmin_ground_clearance = 0.5\n";

/// s: every generated experiment is judged from 12 s (the hover hold 12 s after its offset
/// start, the arm step 4 s after the arm is back home, the leg 7 s after it arrives).
pub const FROM_TIME: f64 = 12.0;

/// The bounds of a generated experiment's criteria (SI and radians), set before it flies
/// from its linear design (see [`crate::analysis::prediction::generated_set`]): the largest tracking
/// errors from [`FROM_TIME`] for a truth-fed experiment, the control and estimation RMS for
/// an estimate-fed one.
#[derive(Clone, Debug, PartialEq)]
pub enum Bounds {
    /// A truth-fed experiment's bounds on its largest errors from `FROM_TIME`.
    Largest {
        /// m: `max_position_error`.
        position: f64,
        /// rad: `max_attitude_error`.
        attitude: f64,
        /// rad: `max_joint_error`.
        joint: f64,
    },
    /// An estimate-fed experiment's bounds on its control and estimation RMS.
    Rms {
        /// m: `max_position_rms`.
        position: f64,
        /// rad: `max_attitude_rms`.
        attitude: f64,
        /// rad: `max_joint_rms`.
        joint: f64,
        /// m: `max_position_rmse`.
        position_rmse: f64,
        /// rad: `max_attitude_rmse`.
        attitude_rmse: f64,
        /// rad: `max_joint_rmse`.
        joint_rmse: f64,
    },
}

/// The `[criteria]` table: the window's start, the bounds when they are known (the pass that
/// designs the controller, before the bounds are derived, writes none), the clearances.
fn criteria(s: &mut String, bounds: Option<&Bounds>) {
    let _ = writeln!(s, "[criteria]\nfrom_time = {FROM_TIME:.1}");
    match bounds {
        Some(Bounds::Largest {
            position,
            attitude,
            joint,
        }) => {
            let _ = writeln!(
                s,
                "max_position_error = {position:.3e}\nmax_attitude_error_deg = {:.3e}\nmax_joint_error_deg = {:.3e}",
                attitude.to_degrees(),
                joint.to_degrees()
            );
        }
        Some(Bounds::Rms {
            position,
            attitude,
            joint,
            position_rmse,
            attitude_rmse,
            joint_rmse,
        }) => {
            let _ = writeln!(
                s,
                "max_position_rms = {position:.3e}\nmax_attitude_rms_deg = {:.3e}\nmax_joint_rms_deg = {:.3e}\nmax_position_rmse = {position_rmse:.3e}\nmax_attitude_rmse_deg = {:.3e}\nmax_joint_rmse_deg = {:.3e}",
                attitude.to_degrees(),
                joint.to_degrees(),
                attitude_rmse.to_degrees(),
                joint_rmse.to_degrees()
            );
        }
        None => {}
    }
    s.push_str(CLEARANCES);
}

fn hover_hold(vehicle: &Vehicle, home: &[f64], bounds: Option<&Bounds>) -> String {
    let mut s = String::new();
    header(
        &mut s,
        "generated_hover_hold",
        "Generated for the vehicle: from a 0.5 m and 10° yaw offset to a hover at 2 m",
        vehicle,
    );
    let _ = writeln!(
        s,
        "[initial]\nposition = [0.3, -0.3, 1.7]\nattitude_deg = [2.0, -2.0, 10.0]\n{}\n",
        joint_fields(vehicle, home)
    );
    let _ = writeln!(
        s,
        "[reference]\nposition = [0.0, 0.0, 2.0]\nyaw_deg = 0.0\n{}\n",
        joint_fields(vehicle, home)
    );
    s.push_str(
        "[simulation]\nduration = 15.0\nfeedback = \"truth\"\n\n[controller]\nkind = \"lqr_i\"\n\n",
    );
    criteria(&mut s, bounds);
    s
}

/// Waypoints per stroke of the arm step to start with, and the most it is given.
pub const STROKE_WAYPOINTS: usize = 4;
const MAX_STROKE_WAYPOINTS: usize = 64;

fn arm_step(
    vehicle: &Vehicle,
    home: &[f64],
    step: &[f64],
    per_stroke: usize,
    bounds: Option<&Bounds>,
) -> String {
    let mut s = String::new();
    header(
        &mut s,
        "generated_arm_step",
        "Generated for the vehicle: hovering, every joint steps a quarter of its range (at most 30°) and back",
        vehicle,
    );
    let _ = writeln!(
        s,
        "[initial]\nposition = [0.0, 0.0, 2.0]\nattitude_deg = [0.0, 0.0, 0.0]\n{}\n",
        joint_fields(vehicle, home)
    );
    s.push_str("[reference]\ninterpolation = \"linear\"\n\n");
    let p = [0.0, 0.0, 2.0];
    let ends = [
        (0.0, home),
        (1.0, home),
        (3.0, step),
        (6.0, step),
        (8.0, home),
        (14.0, home),
    ];
    for (&(t0, a), &(t1, b)) in ends.iter().zip(&ends[1..]) {
        let n = if a == b { 1 } else { per_stroke };
        for k in 0..n {
            let f = k as f64 / n as f64;
            let q: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + f * (y - x)).collect();
            waypoint(&mut s, vehicle, t0 + f * (t1 - t0), p, &q);
        }
    }
    waypoint(&mut s, vehicle, 14.0, p, home);
    // A quarter of 1/(0.1 N·m)²: the joint loop well inside the 100 Hz sample rate for any
    // link inertia the loader accepts (the shipped arm_swing uses 1/(0.1 N·m)²).
    s.push_str("[simulation]\nduration = 14.0\nfeedback = \"truth\"\n\n[controller]\nkind = \"lqr_i\"\n\n[controller.r]\njoint_torque = 100.0\n\n");
    criteria(&mut s, bounds);
    s
}

fn waypoint_leg(vehicle: &Vehicle, home: &[f64], bounds: Option<&Bounds>) -> String {
    let mut s = String::new();
    header(
        &mut s,
        "generated_waypoint_leg",
        "Generated for the vehicle: a 1.2 m leg with a 0.5 m climb, LQR-I fed by the paper's UKF",
        vehicle,
    );
    let _ = writeln!(
        s,
        "[initial]\nposition = [0.0, 0.0, 2.0]\nattitude_deg = [0.0, 0.0, 0.0]\n{}\n",
        joint_fields(vehicle, home)
    );
    s.push_str("[reference]\ninterpolation = \"linear\"\n\n");
    for (t, p) in [
        (0.0, [0.0, 0.0, 2.0]),
        (1.0, [0.0, 0.0, 2.0]),
        (5.0, [1.0, 0.5, 2.5]),
        (16.0, [1.0, 0.5, 2.5]),
    ] {
        waypoint(&mut s, vehicle, t, p, home);
    }
    s.push_str("[simulation]\nduration = 16.0\nfeedback = \"estimate\"\n\n[controller]\nkind = \"lqr_i\"\n\n");
    s.push_str("[estimator]\nkind = \"ukf\"\nrate = 100.0\nseed = 1\nrmse_from_time = 2.0\n\n");
    criteria(&mut s, bounds);
    s
}

/// The generated experiments' names, in the order their bounds are given.
pub const NAMES: [&str; 3] = [
    "generated_hover_hold",
    "generated_arm_step",
    "generated_waypoint_leg",
];

/// The TOML of each generated experiment, by name: the arm step with `per_stroke` waypoints
/// per stroke, the criteria with `bounds` (one per experiment, in [`NAMES`]' order) or, before
/// they are derived, none.
pub fn set_toml(
    vehicle: &Vehicle,
    per_stroke: usize,
    bounds: Option<&[Bounds; 3]>,
) -> Vec<(String, String)> {
    let (home, step) = joint_poses(vehicle);
    let b = |i: usize| bounds.map(|b| &b[i]);
    vec![
        (NAMES[0].into(), hover_hold(vehicle, &home, b(0))),
        (
            NAMES[1].into(),
            arm_step(vehicle, &home, &step, per_stroke, b(1)),
        ),
        (NAMES[2].into(), waypoint_leg(vehicle, &home, b(2))),
    ]
}

/// The generated set as designed for a vehicle: its experiments (criteria without bounds)
/// and the arm step's waypoints per stroke.
pub struct DesignedSet {
    /// The hover hold, the arm step and the waypoint leg, without bounds.
    pub experiments: Vec<Experiment>,
    /// Waypoints per stroke of the arm step.
    pub per_stroke: usize,
}

/// Parses the generated set's TOML for `vehicle`. Its sources are named
/// `<vehicle's directory>/generated/<name>.toml` (not files on disk).
pub fn parse_set(
    vehicle: &Vehicle,
    per_stroke: usize,
    bounds: Option<&[Bounds; 3]>,
) -> Result<Vec<Experiment>, ExperimentError> {
    let dir = vehicle
        .source
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join("generated");
    set_toml(vehicle, per_stroke, bounds)
        .iter()
        .map(|(name, text)| {
            parse_experiment_for(text, &dir.join(format!("{name}.toml")), Some(vehicle))
        })
        .collect()
}

/// The generated experiments designed for `vehicle`: the arm step's gain schedule made dense
/// enough to hold along its strokes (module documentation), or the check's figures when no
/// schedule does. Their criteria carry no bounds yet: the bounds follow from these designs
/// ([`crate::analysis::prediction::generated_set`]).
pub fn designed_set(vehicle: &Vehicle) -> Result<DesignedSet, ExperimentError> {
    let mut per_stroke = STROKE_WAYPOINTS;
    loop {
        let set = parse_set(vehicle, per_stroke, None)?;
        let mut worst = None;
        for e in &set {
            let check = e.check_schedule().map_err(|err| ExperimentError::Invalid {
                path: e.source.clone(),
                key: "controller".into(),
                problem: format!("the gain schedule along the reference: {err}"),
            })?;
            if !check.holds() {
                worst = Some((e, check));
                break;
            }
        }
        let Some((e, check)) = worst else {
            return Ok(DesignedSet {
                experiments: set,
                per_stroke,
            });
        };
        if per_stroke >= MAX_STROKE_WAYPOINTS || e.name != NAMES[1] {
            return Err(ExperimentError::Invalid {
                path: e.source.clone(),
                key: "controller".into(),
                problem: format!(
                    "the gains scheduled at {} waypoints do not hold the vehicle along its motion: the loop frozen at the pose of t = {:.2} s has spectral radius {:.3} (≥ 1)",
                    e.reference.waypoints.len(),
                    check.worst_time,
                    check.worst_radius
                ),
            });
        }
        per_stroke *= 2;
    }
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
            let set = designed_set(&v).unwrap().experiments;
            assert_eq!(set.len(), 3);
            for e in &set {
                assert_eq!(e.model_vehicle.n_joints(), n, "{}", e.name);
                assert_eq!(e.plant_vehicle.source, v.source);
                assert!(e.name.starts_with("generated_"));
            }
        }
    }

    /// The arm step of one vehicle with `per_stroke` waypoints per stroke, parsed.
    fn arm_step_with(v: &Vehicle, per_stroke: usize) -> Experiment {
        let (name, text) = set_toml(v, per_stroke, None).swap_remove(1);
        parse_experiment_for(&text, Path::new("generated.toml"), Some(v))
            .unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    /// The yaw shoulder's arm step flown with the gains of its strokes' ends does not hold
    /// (the loop frozen on the return stroke is unstable: the flight rang between the torque
    /// limits); the schedule the generator settles on holds at every pose checked.
    #[test]
    fn the_arm_steps_schedule_holds_along_its_strokes() {
        let v = vehicle("tests/data/muav_yaw_shoulder.urdf");
        let ends_only = arm_step_with(&v, 1).check_schedule().unwrap();
        assert!(!ends_only.holds(), "{ends_only:?}");
        assert!(
            ends_only.worst_time > 6.0 && ends_only.worst_time < 8.0,
            "{ends_only:?}"
        );
        let set = designed_set(&v).unwrap().experiments;
        let step = set.iter().find(|e| e.name == "generated_arm_step").unwrap();
        let check = step.check_schedule().unwrap();
        assert!(check.holds() && check.poses > ends_only.poses, "{check:?}");
        for file in [
            "tests/data/arm_1dof.urdf",
            "urdf/muav.urdf",
            "tests/data/arm_3dof.urdf",
            "tests/data/muav_wrist.urdf",
        ] {
            for e in designed_set(&vehicle(file)).unwrap().experiments {
                let c = e.check_schedule().unwrap();
                assert!(c.holds(), "{file} {}: {c:?}", e.name);
            }
        }
    }

    /// Planted: the same schedule with its gains detuned (the joint-torque rows tripled, a
    /// joint loop past what the 100 Hz sampling carries) fails the check.
    #[test]
    fn a_detuned_schedule_fails_the_check() {
        use crate::control::schedule::check_schedule;
        use crate::control::trim::InputLimits;
        let v = vehicle("urdf/muav.urdf");
        let e = arm_step_with(&v, STROKE_WAYPOINTS);
        let model = crate::model::Model::new(&e.model_vehicle, e.plant.gravity);
        let limits = InputLimits::from_vehicle(&e.model_vehicle);
        let controller = e.controller(&model).unwrap();
        let check = |designs: &[crate::control::lqr::LqrDesign]| {
            check_schedule(
                &model,
                &limits,
                &e.reference,
                designs,
                controller.kind(),
                controller.dt(),
            )
            .unwrap()
        };
        let mut designs = controller.designs().to_vec();
        let as_designed = check(&designs);
        assert!(as_designed.holds(), "{as_designed:?}");
        assert_eq!(as_designed, e.check_schedule().unwrap());
        let first_joint = model.layout().joint_input(0);
        for d in &mut designs {
            for r in first_joint..d.k.nrows() {
                d.k.row_mut(r).scale_mut(3.0);
            }
        }
        let detuned = check(&designs);
        assert!(!detuned.holds(), "{detuned:?}");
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
