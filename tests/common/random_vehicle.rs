//! Seeded random valid vehicles for property tests: the paper's quadcopter base (mass,
//! inertia, rotors and collision shapes of `urdf/muav.urdf`) carrying a serial arm of 1–4
//! revolute joints drawn from a seed.
//!
//! Each joint's axis is X, Y, Z or a tilted unit vector (a random direction with every
//! component at least 0.2 in size); the shoulder sits a few centimetres off the base's
//! centre below it, every later joint at the previous link's tip. Each link is a thin tube
//! (10 mm outer, 8 mm inner radius) of 0.08–0.25 m and 0.05–0.5 kg with its tube inertia, so
//! it is physical (no zero axial inertia). Limits are ±1.5–2.8 rad; each joint's effort is
//! three times the largest gravity torque of the links it carries (at least 1 N·m), as an arm
//! designer would size it.

use rand::{rngs::StdRng, Rng, SeedableRng};
use std::fmt::Write;

/// One drawn vehicle: its URDF text and what was drawn.
#[derive(Clone, Debug)]
pub struct RandomVehicle {
    pub seed: u64,
    pub urdf: String,
    pub n_joints: usize,
    /// Per joint: the axis (unit), the link's length (m) and mass (kg).
    pub axes: Vec<[f64; 3]>,
    pub lengths: Vec<f64>,
    pub masses: Vec<f64>,
}

const OUTER: f64 = 0.01;
const INNER: f64 = 0.008;

fn axis(rng: &mut StdRng) -> [f64; 3] {
    match rng.random_range(0..4) {
        0 => [1.0, 0.0, 0.0],
        1 => [0.0, 1.0, 0.0],
        2 => [0.0, 0.0, 1.0],
        _ => {
            let mut v = [0.0; 3];
            for c in v.iter_mut() {
                let s: f64 = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                *c = s * rng.random_range(0.2..1.0);
            }
            let n = v.iter().map(|c| c * c).sum::<f64>().sqrt();
            v.map(|c| c / n)
        }
    }
}

/// The base of `urdf/muav.urdf`: link, collision shapes and rotors.
const BASE: &str = r#"  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.34"/>
      <inertia ixx="0.0820" ixy="0" ixz="0" iyy="0.0845" iyz="0" izz="0.1377"/>
    </inertial>
    <collision name="hub"><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.16 0.16 0.06"/></geometry></collision>
    <collision name="rotor_1_disk"><origin xyz="0.33 0 0.03" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.01"/></geometry></collision>
    <collision name="rotor_2_disk"><origin xyz="0 -0.33 0.03" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.01"/></geometry></collision>
    <collision name="rotor_3_disk"><origin xyz="-0.33 0 0.03" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.01"/></geometry></collision>
    <collision name="rotor_4_disk"><origin xyz="0 0.33 0.03" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.01"/></geometry></collision>
  </link>
  <muav_rotor name="rotor_1" link="base_link" index="1" spin="ccw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12"><origin xyz="0.33 0 0.03" rpy="0 0 0"/></muav_rotor>
  <muav_rotor name="rotor_2" link="base_link" index="2" spin="cw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12"><origin xyz="0 -0.33 0.03" rpy="0 0 0"/></muav_rotor>
  <muav_rotor name="rotor_3" link="base_link" index="3" spin="ccw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12"><origin xyz="-0.33 0 0.03" rpy="0 0 0"/></muav_rotor>
  <muav_rotor name="rotor_4" link="base_link" index="4" spin="cw" yaw_moment_coefficient="8.004e-4" thrust_min="0" thrust_max="25" radius="0.12"><origin xyz="0 0.33 0.03" rpy="0 0 0"/></muav_rotor>
"#;

/// The vehicle of `seed`.
pub fn random_vehicle(seed: u64) -> RandomVehicle {
    let mut rng = StdRng::seed_from_u64(seed);
    let n = rng.random_range(1..=4usize);
    let axes: Vec<[f64; 3]> = (0..n).map(|_| axis(&mut rng)).collect();
    let lengths: Vec<f64> = (0..n).map(|_| rng.random_range(0.08..0.25)).collect();
    let masses: Vec<f64> = (0..n).map(|_| rng.random_range(0.05..0.5)).collect();
    let shoulder = [
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.08..-0.03),
    ];
    let limits: Vec<f64> = (0..n).map(|_| rng.random_range(1.5..2.8)).collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<!-- A random valid vehicle (seed {seed}) for property tests: tests/common/random_vehicle.rs. -->\n<robot name=\"random_{seed}\">"
    );
    s.push_str(BASE);
    for j in 0..n {
        let (l, m) = (lengths[j], masses[j]);
        let transverse = m * (3.0 * (OUTER * OUTER + INNER * INNER) + l * l) / 12.0;
        let axial = m * (OUTER * OUTER + INNER * INNER) / 2.0;
        // Largest gravity torque about this joint: every distal link stretched out level.
        let mut reach = 0.0;
        let mut torque = 0.0;
        for k in j..n {
            torque += masses[k] * 9.81 * (reach + 0.5 * lengths[k]);
            reach += lengths[k];
        }
        let effort = (3.0 * torque).max(1.0);
        let _ = writeln!(
            s,
            "  <link name=\"link_{k}\">\n    <inertial><origin xyz=\"0 0 {c:.6}\" rpy=\"0 0 0\"/><mass value=\"{m:.6}\"/>\n      <inertia ixx=\"{t:.6e}\" ixy=\"0\" ixz=\"0\" iyy=\"{t:.6e}\" iyz=\"0\" izz=\"{a:.6e}\"/></inertial>\n    <collision><origin xyz=\"0 0 {c:.6}\" rpy=\"0 0 0\"/><geometry><cylinder radius=\"{OUTER}\" length=\"{l:.6}\"/></geometry></collision>\n  </link>",
            k = j + 1,
            c = -0.5 * l,
            t = transverse,
            a = axial,
        );
        let origin = if j == 0 {
            shoulder
        } else {
            [0.0, 0.0, -lengths[j - 1]]
        };
        let parent = if j == 0 {
            "base_link".to_string()
        } else {
            format!("link_{j}")
        };
        let [ax, ay, az] = axes[j];
        let _ = writeln!(
            s,
            "  <joint name=\"joint_{k}\" type=\"revolute\">\n    <origin xyz=\"{:.6} {:.6} {:.6}\" rpy=\"0 0 0\"/><parent link=\"{parent}\"/><child link=\"link_{k}\"/>\n    <axis xyz=\"{ax:.6} {ay:.6} {az:.6}\"/><limit lower=\"{lo:.6}\" upper=\"{hi:.6}\" effort=\"{effort:.6}\" velocity=\"10.0\"/>\n  </joint>",
            origin[0],
            origin[1],
            origin[2],
            k = j + 1,
            lo = -limits[j],
            hi = limits[j],
        );
    }
    s.push_str("</robot>\n");
    RandomVehicle {
        seed,
        urdf: s,
        n_joints: n,
        axes,
        lengths,
        masses,
    }
}

/// One drawn multirotor with a tree arm: its URDF text and what was drawn.
#[derive(Clone, Debug)]
pub struct RandomTree {
    pub seed: u64,
    pub urdf: String,
    pub n_rotors: usize,
    /// Rotor tilt about its arm (rad; 0 for a planar layout).
    pub tilt: f64,
    /// Per joint: its parent body (0 the base) and whether it slides.
    pub parents: Vec<usize>,
    pub prismatic: Vec<bool>,
}

/// A seeded multirotor of any layout with an arm tree: 4–8 rotors evenly on a circle of
/// 0.2–0.35 m with alternating spins, planar or (from six rotors on) each tilted alternately ±(10–30°) about its
/// arm (then fully actuated from 6 rotors on), thrust limits 3× the equal share of the
/// weight; a base of 2.5–4 kg; an arm of 1–4 joints, each hung from a random earlier body
/// (so trees with branches off the base and off links), prismatic with probability 0.3
/// (±0.05–0.2 m along a drawn axis) and revolute otherwise, thin-tube links of 0.05–0.3 kg
/// (lighter than above: a tree's links may all reach out on one side, and the hover trim at
/// the profiles' poses must stay within the rotors' limits). A
/// branch off a link with a child already starts 3 cm to the side of the tip.
pub fn random_tree(seed: u64) -> RandomTree {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x7ee5);
    let n_rotors = rng.random_range(4..=8usize);
    let radius = rng.random_range(0.2..0.35);
    let tilt = if rng.random_bool(0.5) {
        rng.random_range(10f64..30.0).to_radians()
    } else {
        0.0
    };
    // Tilted rotors only from six on: four or five tilted rotors cannot in general hold the
    // base level when the arm moves the centre of mass (their lateral forces no longer
    // cancel), so a level trim does not exist; that is the vehicle, not the harness.
    let tilt = if n_rotors >= 6 { tilt } else { 0.0 };
    let base_mass = rng.random_range(2.5..4.0);
    let n = rng.random_range(1..=4usize);
    let parents: Vec<usize> = (0..n).map(|j| rng.random_range(0..=j)).collect();
    let prismatic: Vec<bool> = (0..n).map(|_| rng.random_bool(0.3)).collect();
    let axes: Vec<[f64; 3]> = (0..n).map(|_| axis(&mut rng)).collect();
    let lengths: Vec<f64> = (0..n).map(|_| rng.random_range(0.08..0.25)).collect();
    let masses: Vec<f64> = (0..n).map(|_| rng.random_range(0.05..0.3)).collect();
    let ranges: Vec<f64> = (0..n)
        .map(|j| {
            if prismatic[j] {
                rng.random_range(0.05..0.2)
            } else {
                rng.random_range(1.5..2.8)
            }
        })
        .collect();
    let shoulders: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            [
                rng.random_range(-0.08..0.08),
                rng.random_range(-0.08..0.08),
                rng.random_range(-0.08..-0.03),
            ]
        })
        .collect();
    let total: f64 = base_mass + masses.iter().sum::<f64>();
    let thrust_max = 3.0 * total * 9.81 / n_rotors as f64;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<!-- A random multirotor with an arm tree (seed {seed}): tests/common/random_vehicle.rs. -->\n<robot name=\"random_tree_{seed}\">"
    );
    let _ = writeln!(
        s,
        "  <link name=\"base_link\">\n    <inertial><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><mass value=\"{base_mass:.6}\"/>\n      <inertia ixx=\"{i:.6e}\" ixy=\"0\" ixz=\"0\" iyy=\"{i:.6e}\" iyz=\"0\" izz=\"{iz:.6e}\"/></inertial>\n    <collision name=\"hub\"><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><geometry><box size=\"0.14 0.14 0.05\"/></geometry></collision>\n  </link>",
        i = 0.25 * base_mass * radius * radius,
        iz = 0.45 * base_mass * radius * radius,
    );
    for r in 0..n_rotors {
        let angle = std::f64::consts::TAU * r as f64 / n_rotors as f64;
        let sign = if r % 2 == 0 { 1.0 } else { -1.0 };
        let spin = if r % 2 == 0 { "ccw" } else { "cw" };
        let _ = writeln!(
            s,
            "  <muav_rotor name=\"rotor_{k}\" link=\"base_link\" index=\"{k}\" spin=\"{spin}\" yaw_moment_coefficient=\"0.016\" thrust_min=\"0\" thrust_max=\"{thrust_max:.6}\" radius=\"0.08\"><origin xyz=\"{x:.6} {y:.6} 0.03\" rpy=\"{roll:.6} 0 {angle:.6}\"/></muav_rotor>",
            k = r + 1,
            x = radius * angle.cos(),
            y = radius * angle.sin(),
            roll = sign * tilt,
        );
    }
    // The mass each joint carries: its child and every body below it.
    let mut carried = masses.clone();
    for j in (0..n).rev() {
        if parents[j] > 0 {
            carried[parents[j] - 1] += carried[j];
        }
    }
    let reach: f64 = lengths.iter().sum::<f64>() + 0.1;
    let mut has_child = vec![false; n + 1];
    for j in 0..n {
        let (l, m) = (lengths[j], masses[j]);
        let transverse = m * (3.0 * (OUTER * OUTER + INNER * INNER) + l * l) / 12.0;
        let axial = m * (OUTER * OUTER + INNER * INNER) / 2.0;
        let _ = writeln!(
            s,
            "  <link name=\"link_{k}\">\n    <inertial><origin xyz=\"0 0 {c:.6}\" rpy=\"0 0 0\"/><mass value=\"{m:.6}\"/>\n      <inertia ixx=\"{t:.6e}\" ixy=\"0\" ixz=\"0\" iyy=\"{t:.6e}\" iyz=\"0\" izz=\"{a:.6e}\"/></inertial>\n    <collision><origin xyz=\"0 0 {c:.6}\" rpy=\"0 0 0\"/><geometry><cylinder radius=\"{OUTER}\" length=\"{l:.6}\"/></geometry></collision>\n  </link>",
            k = j + 1,
            c = -0.5 * l,
            t = transverse,
            a = axial,
        );
        let p = parents[j];
        let mut origin = if p == 0 {
            shoulders[j]
        } else {
            [0.0, 0.0, -lengths[p - 1]]
        };
        if p > 0 && has_child[p] {
            origin[1] += 0.03;
        }
        has_child[p] = true;
        let parent = if p == 0 {
            "base_link".to_string()
        } else {
            format!("link_{p}")
        };
        let (kind, effort) = if prismatic[j] {
            ("prismatic", (3.0 * carried[j] * 9.81).max(2.0))
        } else {
            ("revolute", (3.0 * carried[j] * 9.81 * reach).max(1.0))
        };
        let [ax, ay, az] = axes[j];
        let velocity = if prismatic[j] { 1.0 } else { 10.0 };
        let _ = writeln!(
            s,
            "  <joint name=\"joint_{k}\" type=\"{kind}\">\n    <origin xyz=\"{:.6} {:.6} {:.6}\" rpy=\"0 0 0\"/><parent link=\"{parent}\"/><child link=\"link_{k}\"/>\n    <axis xyz=\"{ax:.6} {ay:.6} {az:.6}\"/><limit lower=\"{lo:.6}\" upper=\"{hi:.6}\" effort=\"{effort:.6}\" velocity=\"{velocity}\"/>\n  </joint>",
            origin[0],
            origin[1],
            origin[2],
            k = j + 1,
            lo = -ranges[j],
            hi = ranges[j],
        );
    }
    s.push_str("</robot>\n");
    RandomTree {
        seed,
        urdf: s,
        n_rotors,
        tilt,
        parents,
        prismatic,
    }
}
