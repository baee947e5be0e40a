//! The URDF loader: the paper vehicle loads with its Table 2 values, other arm lengths load,
//! and each kind of bad input is rejected with a message naming the file, the element and what
//! is wrong.

use muav_validate::vehicle::error::VehicleError;
use muav_validate::vehicle::{load_urdf, Spin};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn paper_vehicle_has_the_table_2_parameters() {
    let v = load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap();
    assert_eq!(v.n_joints(), 2);
    assert_eq!(v.base().inertial.mass, 4.34);
    let i = v.base().inertial.inertia;
    assert_eq!((i[(0, 0)], i[(1, 1)], i[(2, 2)]), (0.0820, 0.0845, 0.1377));
    assert!((v.total_mass() - 4.74).abs() < 1e-12);
    for (k, r) in v.rotors.iter().enumerate() {
        assert_eq!(r.index, k + 1);
        assert!((r.position.xy().norm() - 0.33).abs() < 1e-12);
        assert_eq!(r.yaw_moment_coefficient, 8.004e-4);
    }
    // Numbering and spins of the paper's Ω matrix (eq. 28): roll row [0 −l 0 l], pitch row
    // [−l 0 l 0], yaw row [−c c −c c].
    let l = 0.33;
    let c = 8.004e-4;
    let expected = [[0.0, -l, -c], [-l, 0.0, c], [0.0, l, -c], [l, 0.0, c]];
    for (r, e) in v.rotors.iter().zip(expected) {
        let m = r.moment_per_thrust();
        assert!(
            (m.x - e[0]).abs() < 1e-12 && (m.y - e[1]).abs() < 1e-12 && (m.z - e[2]).abs() < 1e-15,
            "{}: {m}",
            r.name
        );
    }
    assert_eq!(v.rotors[0].spin, Spin::Ccw);
    for b in &v.bodies[1..] {
        assert_eq!(b.inertial.mass, 0.2);
    }
}

#[test]
fn one_and_three_joint_arms_load() {
    assert_eq!(load_urdf(&data("arm_1dof.urdf")).unwrap().n_joints(), 1);
    let v = load_urdf(&data("arm_3dof.urdf")).unwrap();
    assert_eq!(v.n_joints(), 3);
    assert_eq!(v.joints[2].axis, nalgebra::Vector3::x());
}

/// Loads a bad fixture and checks that the message names the file and contains `needles`.
fn rejects(file: &str, needles: &[&str]) -> VehicleError {
    let path = data(file);
    let err = load_urdf(&path).expect_err(file);
    let msg = err.to_string();
    assert!(msg.contains(file), "message does not name the file: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message for {file} lacks '{n}': {msg}");
    }
    err
}

#[test]
fn missing_file_is_reported() {
    let err = rejects("does_not_exist.urdf", &["cannot read"]);
    assert!(matches!(err, VehicleError::Read { .. }));
}

#[test]
fn malformed_xml_is_reported_with_its_position() {
    let err = rejects("malformed_xml.urdf", &["malformed XML", "link"]);
    assert!(matches!(err, VehicleError::Xml { .. }));
}

#[test]
fn topology_errors_name_the_links() {
    rejects("two_roots.urdf", &["base_link", "link_1", "one base link"]);
    // Every link the child of a joint: the loop through the base is named.
    rejects(
        "no_base.urdf",
        &["form a loop", "joint_1", "joint_2", "loop"],
    );
    rejects(
        "joint_loop.urdf",
        &["form a loop", "joint_a", "joint_b", "tree"],
    );
    rejects(
        "fixed_joint.urdf",
        &["joint 'joint_2'", "Fixed", "prismatic"],
    );
}

#[test]
fn trees_and_sliders_load_depth_first_with_their_parents_and_kinds() {
    use muav_validate::vehicle::JointKind;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    // base_link carries joint_1 (→ link_1 → joint_2 → link_2) and joint_3 (→ link_3).
    let v = load_urdf(&dir.join("branch.urdf")).unwrap();
    let names: Vec<&str> = v.joints.iter().map(|j| j.name.as_str()).collect();
    let parents: Vec<usize> = v.joints.iter().map(|j| j.parent).collect();
    assert_eq!(names, ["joint_1", "joint_2", "joint_3"]);
    assert_eq!(parents, [0, 1, 0]);
    assert!(!v.is_serial());
    let v = load_urdf(&dir.join("prismatic_joint.urdf")).unwrap();
    assert_eq!(v.joints[1].kind, JointKind::Prismatic);
    assert!(v.is_serial() && v.has_prismatic_joint());
    let layout = v.layout();
    assert_eq!(layout.channel_unit(layout.joint(1)), "m");
    assert_eq!(layout.channel_unit(layout.rate_of(layout.joint(1))), "m/s");
    assert_eq!(layout.channel_unit(layout.joint(0)), "rad");
    // A slider moves its child along the axis, without turning it.
    let poses = v.body_poses(&[0.0, 0.3]);
    let rest = v.body_poses(&[0.0, 0.0]);
    let moved = poses[2].translation.vector - rest[2].translation.vector;
    assert!((moved - v.joints[1].axis * 0.3).norm() < 1e-12, "{moved}");
    assert!(poses[2].rotation.angle_to(&rest[2].rotation) < 1e-12);
}

#[test]
fn physical_errors_name_the_link() {
    rejects("missing_inertial.urdf", &["link 'link_2'", "no <inertial>"]);
    rejects(
        "zero_mass.urdf",
        &["link 'link_1'", "mass must be positive"],
    );
    rejects(
        "negative_inertia.urdf",
        &["link 'link_1'", "not positive definite"],
    );
    rejects(
        "triangle_inequality.urdf",
        &["link 'base_link'", "triangle inequality"],
    );
    rejects("non_finite.urdf", &["link 'base_link'", "non-finite"]);
}

#[test]
fn rotor_errors_name_the_rotor() {
    rejects("three_rotors.urdf", &["at least four rotors", "found 3"]);
    rejects("bad_rotor_spin.urdf", &["rotor_2", "spin=\"sideways\""]);
}

/// The shipped hexacopters load with their rotor layouts: six rotors, the Firefly's under-
/// actuated (rank 4) and the tilted one fully actuated (rank 6).
#[test]
fn hexacopters_load_with_their_allocation() {
    use muav_validate::vehicle::allocation::Actuation;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let firefly = load_urdf(&root.join("urdf/hexa_firefly.urdf")).unwrap();
    assert_eq!((firefly.n_rotors(), firefly.n_joints()), (6, 3));
    let a = Actuation::of(&firefly, 9.81);
    assert_eq!((a.rank, a.class()), (4, "under-actuated"));
    assert!(a.hover.as_ref().unwrap().controllable());
    // The alternating hexacopter loses yaw with any one rotor stopped (the published result:
    // with positive thrusts the remaining five cannot make both yaw senses at hover).
    for (name, m) in &a.single_failure {
        let m = m.as_ref().expect("five rotors still hold the weight");
        assert!(
            !m.controllable() && m.controllable_without_yaw(),
            "{name}: {m:?}"
        );
    }
    let tilted = load_urdf(&root.join("urdf/hexa_tilted.urdf")).unwrap();
    let t = Actuation::of(&tilted, 9.81);
    assert_eq!((t.rank, t.class()), (6, "fully actuated"));
    // Tilted rotors make yaw from their tangential thrust: the tilted hexacopter keeps every
    // direction with any one rotor stopped (the fail-safe property of tilted hexarotors).
    for (name, m) in &t.single_failure {
        assert!(
            m.as_ref().is_some_and(|m| m.controllable()),
            "{name}: {m:?}"
        );
    }
    let axis = tilted.rotors[0].axis;
    assert!((axis.z - 30f64.to_radians().cos()).abs() < 1e-6, "{axis}");
}

#[test]
fn rotor_layouts_that_cannot_fly_are_refused() {
    rejects(
        "hexa_one_spin.urdf",
        &["not controllable", "every rotor spins the same way", "Mz"],
    );
    rejects("hexa_cannot_hover.urdf", &["cannot hover", "15.000 N"]);
    rejects(
        "rotor_axis_not_unit.urdf",
        &["rotor_3", "<axis xyz=\"0 0.5 2\">", "unit vector"],
    );
    rejects("rotor_index_gap.urdf", &["rotor_6", "index 6 is missing"]);
}
