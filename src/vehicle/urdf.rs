//! URDF → [`Vehicle`]: the only module that touches urdf-rs. The file is read once, checked as
//! XML (roxmltree, for positions and for the `<muav_rotor>` extension and the presence of
//! `<inertial>`, which urdf-rs silently defaults to zero), then parsed by urdf-rs and validated.

use super::{
    rotation_from_rpy, ArmJoint, Body, Geometry, Inertial, JointKind, JointLimits, Rotor, Shape,
    Spin, Vehicle,
};
use crate::vehicle::error::VehicleError;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Reads and validates a vehicle URDF file.
pub fn load_urdf(path: &Path) -> Result<Vehicle, VehicleError> {
    let text = std::fs::read_to_string(path).map_err(|e| VehicleError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_urdf(&text, path)
}

/// Deepest element nesting accepted (a URDF needs five or so).
const MAX_XML_DEPTH: usize = 64;

/// The nesting depth of the XML's elements once it exceeds `limit` (None while within it).
/// Counts start tags, end tags and self-closing tags; comments, declarations and processing
/// instructions do not nest.
fn nesting_beyond(text: &str, limit: usize) -> Option<usize> {
    let mut depth = 0usize;
    let mut rest = text;
    while let Some(open) = rest.find('<') {
        let tag = &rest[open + 1..];
        let close = tag.find('>').unwrap_or(tag.len());
        let body = &tag[..close];
        if body.starts_with('/') {
            depth = depth.saturating_sub(1);
        } else if !(body.starts_with('!') || body.starts_with('?') || body.ends_with('/')) {
            depth += 1;
            if depth > limit {
                return Some(depth);
            }
        }
        rest = &tag[close.min(tag.len())..];
    }
    None
}

/// Validates URDF text; `path` is used only in messages and as [`Vehicle::source`].
pub fn parse_urdf(text: &str, path: &Path) -> Result<Vehicle, VehicleError> {
    let doc = parse_document(text, path)?;
    let root = doc.root_element();
    // Which links carry an <inertial>: urdf-rs would give the others zero mass.
    let mut has_inertial = HashMap::new();
    for link in root.children().filter(|n| n.has_tag_name("link")) {
        let name = link.attribute("name").unwrap_or("").to_string();
        has_inertial.insert(name, link.children().any(|c| c.has_tag_name("inertial")));
    }
    let rotors = parse_rotors(&root, path)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| VehicleError::Urdf {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let (base_name, tree) = joint_tree(&robot, path)?;
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut bodies = vec![make_body(links[base_name], &has_inertial, path)?];
    let mut joints = Vec::new();
    for (joint, parent) in tree {
        joints.push(make_joint(joint, parent, path)?);
        bodies.push(make_body(
            links[joint.child.link.as_str()],
            &has_inertial,
            path,
        )?);
    }
    let vehicle = Vehicle {
        name: robot.name.clone(),
        source: path.to_path_buf(),
        bodies,
        joints,
        rotors: rotors_on_base(rotors, base_name, path)?,
    };
    check_layout(&vehicle, path)?;
    Ok(vehicle)
}

/// Refuses a rotor layout that cannot fly: one whose thrust and moments span fewer than the
/// four directions a multirotor commands, or whose thrust limits cannot hold its weight level
/// (at standard gravity, joints at zero or their nearest limit).
fn check_layout(vehicle: &Vehicle, path: &Path) -> Result<(), VehicleError> {
    use super::allocation::{hover_margins_of, rank, HOVER_ROWS, WRENCH_AXES};
    let a = vehicle.allocation_matrix();
    let hover = a.select_rows(&HOVER_ROWS);
    let r = rank(&hover);
    if r < 4 {
        // The direction no rotor combination reaches: the left null vector of the rows.
        let svd = hover.clone().svd(true, false);
        let u = svd.u.expect("SVD computed with U");
        let k = svd.singular_values.imin();
        let missing: Vec<String> = (0..4)
            .filter(|&i| u[(i, k)].abs() > 1e-6)
            .map(|i| format!("{:+.4} {}", u[(i, k)], WRENCH_AXES[HOVER_ROWS[i]]))
            .collect();
        let same_spin = vehicle
            .rotors
            .iter()
            .all(|x| x.spin == vehicle.rotors[0].spin);
        let hint = if same_spin {
            " (every rotor spins the same way)"
        } else {
            ""
        };
        return Err(invalid(
            path,
            "<muav_rotor>".into(),
            format!(
                "the layout is not controllable: its thrust and moments span {r} of the 4 directions a multirotor needs; every wrench the rotors make has {} = 0{hint}",
                missing.join(" ")
            ),
        ));
    }
    if !hover_margins_of(vehicle, super::STANDARD_GRAVITY).is_some_and(|h| h.can_hover()) {
        let w = vehicle.hover_wrench(&vehicle.reference_joint_angles(), super::STANDARD_GRAVITY);
        let most: f64 = vehicle.rotors.iter().map(|r| r.thrust_max.max(0.0)).sum();
        return Err(invalid(
            path,
            "<muav_rotor>".into(),
            format!(
                "the layout cannot hover: no thrusts within the rotors' limits hold the weight {:.3} N level (the rotors' thrust_max sum to {most:.3} N)",
                w[2]
            ),
        ));
    }
    Ok(())
}

fn invalid(path: &Path, element: String, problem: String) -> VehicleError {
    VehicleError::Invalid {
        path: path.to_path_buf(),
        element,
        problem,
    }
}

/// The XML document, its depth bounded first and its root checked to be `<robot>`.
fn parse_document<'t>(text: &'t str, path: &Path) -> Result<roxmltree::Document<'t>, VehicleError> {
    // The XML parser recurses per nesting level: bound the depth first, so that a hostile
    // file is refused instead of overflowing the stack (a URDF nests four or five deep).
    if let Some(depth) = nesting_beyond(text, MAX_XML_DEPTH) {
        return Err(VehicleError::Xml {
            path: path.to_path_buf(),
            reason: format!(
                "elements nested {depth} deep, more than the {MAX_XML_DEPTH} any URDF needs"
            ),
        });
    }
    let doc = roxmltree::Document::parse(text).map_err(|e| VehicleError::Xml {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(invalid(
            path,
            format!("<{}>", root.tag_name().name()),
            "the root element must be <robot>".into(),
        ));
    }
    Ok(doc)
}

/// The joints depth first, each with its parent body's index (0 the base).
type JointTree<'r> = Vec<(&'r urdf_rs::Joint, usize)>;

/// The topology: exactly one root link (the base) and a tree of joints below it, every link
/// on it, every link defined once and every joint's links defined. The joints come depth
/// first, each link's children in the file's order, so that every branch is consecutive;
/// each with the index of its parent body (0 the base).
fn joint_tree<'r>(
    robot: &'r urdf_rs::Robot,
    path: &Path,
) -> Result<(&'r str, JointTree<'r>), VehicleError> {
    let err = |element: String, problem: String| invalid(path, element, problem);
    let mut names = std::collections::HashSet::new();
    for link in &robot.links {
        if !names.insert(link.name.as_str()) {
            return Err(err(format!("link '{}'", link.name), "defined twice".into()));
        }
    }
    let mut children_of: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for joint in &robot.joints {
        for end in [&joint.parent.link, &joint.child.link] {
            if !names.contains(end.as_str()) {
                return Err(err(
                    format!("joint '{}'", joint.name),
                    format!("refers to link '{end}', which is not defined"),
                ));
            }
        }
        if parent_joint.insert(&joint.child.link, joint).is_some() {
            return Err(err(
                format!("link '{}'", joint.child.link),
                "is the child of more than one joint".into(),
            ));
        }
        children_of
            .entry(&joint.parent.link)
            .or_default()
            .push(joint);
    }
    if let Some(cycle) = joint_cycle(&parent_joint) {
        return Err(err(
            format!("joint '{}'", cycle[0]),
            format!(
                "the joints {} form a loop: an arm must be a tree",
                cycle.join(" → ")
            ),
        ));
    }
    let base_name = base_link(robot, &parent_joint, path)?;
    let mut tree = Vec::new();
    // Depth first, bodies numbered in visiting order: children are pushed in reverse so that
    // they pop in the file's order, and a parent is always numbered before its children.
    let mut body_of: HashMap<&str, usize> = HashMap::from([(base_name, 0)]);
    let mut stack: Vec<&urdf_rs::Joint> = children_of
        .get(base_name)
        .map(|k| k.iter().rev().copied().collect())
        .unwrap_or_default();
    while let Some(joint) = stack.pop() {
        let parent = body_of[joint.parent.link.as_str()];
        tree.push((joint, parent));
        body_of.insert(joint.child.link.as_str(), tree.len());
        if let Some(kids) = children_of.get(joint.child.link.as_str()) {
            stack.extend(kids.iter().rev().copied());
        }
    }
    if tree.len() > crate::vehicle::state::MAX_JOINTS {
        return Err(err(
            "<robot>".into(),
            format!(
                "{} arm joints, more than the {} a vehicle may have",
                tree.len(),
                crate::vehicle::state::MAX_JOINTS
            ),
        ));
    }
    if tree.len() + 1 != robot.links.len() {
        return Err(err(
            "<robot>".into(),
            "some links are not connected to the base".into(),
        ));
    }
    Ok((base_name, tree))
}

/// The joints of a loop in the parent relation, if there is one (each link has at most one
/// parent joint here, so following parents from any link either ends at a root or loops).
fn joint_cycle(parent_joint: &HashMap<&str, &urdf_rs::Joint>) -> Option<Vec<String>> {
    let mut starts: Vec<&str> = parent_joint.keys().copied().collect();
    starts.sort_unstable();
    for start in starts {
        let mut seen: Vec<&str> = Vec::new();
        let mut link = start;
        while let Some(joint) = parent_joint.get(link) {
            if let Some(at) = seen.iter().position(|l| *l == link) {
                let mut names: Vec<String> = seen[at..]
                    .iter()
                    .map(|l| parent_joint[l].name.clone())
                    .collect();
                names.reverse();
                return Some(names);
            }
            seen.push(link);
            link = joint.parent.link.as_str();
        }
    }
    None
}

/// The one link that is no joint's child.
fn base_link<'r>(
    robot: &'r urdf_rs::Robot,
    parent_joint: &HashMap<&str, &urdf_rs::Joint>,
    path: &Path,
) -> Result<&'r str, VehicleError> {
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_joint.contains_key(n))
        .collect();
    match roots.as_slice() {
        [one] => Ok(*one),
        [] => Err(invalid(
            path,
            "<robot>".into(),
            "no base link: every link is the child of a joint (a cycle)".into(),
        )),
        many => Err(invalid(
            path,
            "<robot>".into(),
            format!(
                "expected one base link (a link that is no joint's child), found {}: {}",
                many.len(),
                many.join(", ")
            ),
        )),
    }
}

/// The rotors (four or more), each fixed to the base link.
fn rotors_on_base(
    rotors: Vec<(Rotor, String)>,
    base_name: &str,
    path: &Path,
) -> Result<Vec<Rotor>, VehicleError> {
    for rotor in &rotors {
        if rotor.1 != base_name {
            return Err(invalid(
                path,
                format!("<muav_rotor name=\"{}\">", rotor.0.name),
                format!(
                    "link=\"{}\": rotors must be fixed to the base link '{base_name}'",
                    rotor.1
                ),
            ));
        }
    }
    if rotors.len() < 4 {
        return Err(invalid(
            path,
            "<muav_rotor>".into(),
            format!(
                "at least four rotors are needed (thrust and three moments), found {}",
                rotors.len()
            ),
        ));
    }
    Ok(rotors.into_iter().map(|(r, _)| r).collect())
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_rotation_matrix(&rotation_from_rpy(*p.rpy));
    Isometry3::from_parts(Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]), rot)
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn make_body(
    link: &urdf_rs::Link,
    has_inertial: &HashMap<String, bool>,
    path: &Path,
) -> Result<Body, VehicleError> {
    let err = |problem: String| VehicleError::Invalid {
        path: path.to_path_buf(),
        element: format!("link '{}'", link.name),
        problem,
    };
    if !has_inertial.get(&link.name).copied().unwrap_or(false) {
        return Err(err(
            "has no <inertial>: a moving link needs its mass and inertia (urdf-rs would silently use zero)".into(),
        ));
    }
    let i = &link.inertial;
    let t = &i.inertia;
    let raw = [i.mass.value, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if !finite(&raw) || !finite(&*i.origin.xyz) || !finite(&*i.origin.rpy) {
        return Err(err("<inertial> has a non-finite number".into()));
    }
    if i.mass.value <= 0.0 {
        return Err(err(format!(
            "<mass value=\"{}\">: mass must be positive",
            i.mass.value
        )));
    }
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let eig = tensor.symmetric_eigen().eigenvalues;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if eig.min() <= 0.0 {
        return Err(err(format!(
            "<inertia> is not positive definite (principal moments {a:.6e}, {b:.6e}, {c:.6e} kg·m²)"
        )));
    }
    // Triangle inequality of the principal moments, with a relative slack of 1e-9 for the
    // rounding of printed values (a thin rod sits exactly on the bound).
    let slack = 1e-9 * (a + b + c);
    if a + b < c - slack || b + c < a - slack || a + c < b - slack {
        return Err(err(format!(
            "<inertia> breaks the triangle inequality (principal moments {a:.6e}, {b:.6e}, {c:.6e} kg·m²): no rigid body has it"
        )));
    }
    let origin = pose(&i.origin);
    let r = origin.rotation.to_rotation_matrix();
    let inertial = Inertial {
        mass: i.mass.value,
        com: origin.translation.vector,
        inertia: r.matrix() * tensor * r.matrix().transpose(),
    };
    let shape = |name: &Option<String>,
                 origin: &urdf_rs::Pose,
                 geometry: &urdf_rs::Geometry,
                 rgba: Option<[f32; 4]>|
     -> Result<Shape, VehicleError> {
        let what = name.clone().unwrap_or_else(|| "(unnamed)".into());
        let geometry = match geometry {
            urdf_rs::Geometry::Box { size } => Geometry::Box {
                size: Vector3::new(size[0], size[1], size[2]),
            },
            urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: *radius },
            urdf_rs::Geometry::Mesh { filename, .. } => {
                return Err(err(format!(
                    "geometry '{what}': mesh '{filename}' is not supported (use box, cylinder, capsule or sphere)"
                )))
            }
        };
        let dims: Vec<f64> = match &geometry {
            Geometry::Box { size } => size.iter().copied().collect(),
            Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => {
                vec![*radius, *length]
            }
            Geometry::Sphere { radius } => vec![*radius],
        };
        if !finite(&dims) || dims.iter().any(|d| *d < 0.0) {
            return Err(err(format!(
                "geometry '{what}' has a negative or non-finite size"
            )));
        }
        Ok(Shape {
            name: name.clone(),
            origin: pose(origin),
            geometry,
            rgba,
        })
    };
    let mut visuals = Vec::new();
    for v in &link.visual {
        let rgba = v.material.as_ref().and_then(|m| m.color.as_ref()).map(|c| {
            [
                c.rgba[0] as f32,
                c.rgba[1] as f32,
                c.rgba[2] as f32,
                c.rgba[3] as f32,
            ]
        });
        visuals.push(shape(&v.name, &v.origin, &v.geometry, rgba)?);
    }
    let mut collisions = Vec::new();
    for c in &link.collision {
        collisions.push(shape(&c.name, &c.origin, &c.geometry, None)?);
    }
    Ok(Body {
        name: link.name.clone(),
        inertial,
        visuals,
        collisions,
    })
}

fn make_joint(
    joint: &urdf_rs::Joint,
    parent: usize,
    path: &Path,
) -> Result<ArmJoint, VehicleError> {
    let err = |problem: String| VehicleError::Invalid {
        path: path.to_path_buf(),
        element: format!("joint '{}'", joint.name),
        problem,
    };
    let (kind, continuous) = match joint.joint_type {
        urdf_rs::JointType::Revolute => (JointKind::Revolute, false),
        urdf_rs::JointType::Continuous => (JointKind::Revolute, true),
        urdf_rs::JointType::Prismatic => (JointKind::Prismatic, false),
        ref other => {
            return Err(err(format!(
                "type {other:?} is not modelled: an arm joint must be revolute, continuous or prismatic"
            )))
        }
    };
    let axis = Vector3::new(joint.axis.xyz[0], joint.axis.xyz[1], joint.axis.xyz[2]);
    if !finite(axis.as_slice()) || !finite(&*joint.origin.xyz) || !finite(&*joint.origin.rpy) {
        return Err(err("<origin> or <axis> has a non-finite number".into()));
    }
    if axis.norm() < 1e-9 {
        return Err(err("<axis> is the zero vector".into()));
    }
    let l = &joint.limit;
    let (lower, upper) = if continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        if !finite(&[l.lower, l.upper]) || l.lower >= l.upper {
            return Err(err(format!(
                "<limit lower=\"{}\" upper=\"{}\">: a {} joint needs finite limits with lower < upper",
                l.lower, l.upper, if kind == JointKind::Prismatic { "prismatic" } else { "revolute" }
            )));
        }
        (l.lower, l.upper)
    };
    if !(l.effort.is_finite() && l.effort > 0.0) {
        return Err(err(format!(
            "<limit effort=\"{}\">: the joint torque limit must be positive and finite",
            l.effort
        )));
    }
    if !(l.velocity.is_finite() && l.velocity > 0.0) {
        return Err(err(format!(
            "<limit velocity=\"{}\">: the joint speed limit must be positive and finite",
            l.velocity
        )));
    }
    Ok(ArmJoint {
        name: joint.name.clone(),
        parent,
        kind,
        origin: pose(&joint.origin),
        axis: axis.normalize(),
        limits: JointLimits {
            lower,
            upper,
            effort: l.effort,
            velocity: l.velocity,
        },
    })
}

/// Parses the `<muav_rotor>` extension elements, sorted by index; returns each with its link.
fn parse_rotors(root: &roxmltree::Node, path: &Path) -> Result<Vec<(Rotor, String)>, VehicleError> {
    let mut rotors = Vec::new();
    for node in root.children().filter(|n| n.has_tag_name("muav_rotor")) {
        let label = format!(
            "<muav_rotor name=\"{}\"> (line {})",
            node.attribute("name").unwrap_or("?"),
            node.document().text_pos_at(node.range().start).row
        );
        let err = |problem: String| VehicleError::Invalid {
            path: path.to_path_buf(),
            element: label.clone(),
            problem,
        };
        let attr = |key: &str| -> Result<&str, VehicleError> {
            node.attribute(key)
                .ok_or_else(|| err(format!("missing attribute '{key}'")))
        };
        let number = |key: &str| -> Result<f64, VehicleError> {
            let raw = attr(key)?;
            let v: f64 = raw
                .trim()
                .parse()
                .map_err(|_| err(format!("{key}=\"{raw}\" is not a number")))?;
            if !v.is_finite() {
                return Err(err(format!("{key}=\"{raw}\" is not finite")));
            }
            Ok(v)
        };
        let name = attr("name")?.to_string();
        let link = attr("link").unwrap_or("").to_string();
        let index_raw = attr("index")?;
        let index: usize = index_raw
            .trim()
            .parse()
            .ok()
            .filter(|&i| i >= 1)
            .ok_or_else(|| {
                err(format!(
                    "index=\"{index_raw}\" must be a whole number from 1 (the rotor's column in the allocation matrix)"
                ))
            })?;
        let spin = match attr("spin")? {
            "ccw" => Spin::Ccw,
            "cw" => Spin::Cw,
            other => return Err(err(format!("spin=\"{other}\" must be \"ccw\" or \"cw\""))),
        };
        let c = number("yaw_moment_coefficient")?;
        let thrust_min = number("thrust_min")?;
        let thrust_max = number("thrust_max")?;
        let radius = number("radius")?;
        if c < 0.0 {
            return Err(err(format!(
                "yaw_moment_coefficient=\"{c}\" must not be negative"
            )));
        }
        // A negative minimum is a reversible rotor (it can pull as well as push).
        if thrust_max <= thrust_min || thrust_max <= 0.0 {
            return Err(err(format!(
                "thrust limits [{thrust_min}, {thrust_max}] N: need thrust_min < thrust_max and thrust_max > 0"
            )));
        }
        if radius <= 0.0 {
            return Err(err(format!("radius=\"{radius}\" must be positive")));
        }
        let origin = node
            .children()
            .find(|n| n.has_tag_name("origin"))
            .ok_or_else(|| err("missing <origin xyz rpy>".into()))?;
        let triple = |key: &str| -> Result<[f64; 3], VehicleError> {
            let raw = origin.attribute(key).unwrap_or("0 0 0");
            let v: Vec<f64> = raw
                .split_whitespace()
                .map(|s| s.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| err(format!("<origin {key}=\"{raw}\">: not three numbers")))?;
            match v.as_slice() {
                [a, b, c] if finite(&v) => Ok([*a, *b, *c]),
                _ => Err(err(format!(
                    "<origin {key}=\"{raw}\">: need three finite numbers"
                ))),
            }
        };
        let xyz = triple("xyz")?;
        let rpy = triple("rpy")?;
        let axis = thrust_axis(&node, rpy, &err)?;
        rotors.push((
            Rotor {
                name,
                index,
                position: Vector3::from(xyz),
                axis,
                spin,
                yaw_moment_coefficient: c,
                thrust_min,
                thrust_max,
                radius,
            },
            link,
        ));
    }
    rotors.sort_by_key(|(r, _)| r.index);
    for pair in rotors.windows(2) {
        if pair[0].0.index == pair[1].0.index {
            return Err(VehicleError::Invalid {
                path: path.to_path_buf(),
                element: format!("<muav_rotor index=\"{}\">", pair[0].0.index),
                problem: "two rotors share this index".into(),
            });
        }
    }
    if let Some((k, (r, _))) = rotors
        .iter()
        .enumerate()
        .find(|(k, (r, _))| r.index != k + 1)
    {
        return Err(VehicleError::Invalid {
            path: path.to_path_buf(),
            element: format!("<muav_rotor name=\"{}\">", r.name),
            problem: format!(
                "index=\"{}\": the rotors must be numbered 1..{} without a gap, and index {} is missing",
                r.index,
                rotors.len(),
                k + 1
            ),
        });
    }
    Ok(rotors)
}

/// The thrust axis of a rotor, in the base frame: its `<axis xyz>` if it has one (a unit
/// vector, as PX4's CA_ROTORn_AX/AY/AZ), else the +Z axis of its `<origin rpy>` frame.
fn thrust_axis(
    node: &roxmltree::Node,
    rpy: [f64; 3],
    err: &dyn Fn(String) -> VehicleError,
) -> Result<Vector3<f64>, VehicleError> {
    let Some(element) = node.children().find(|n| n.has_tag_name("axis")) else {
        return Ok(rotation_from_rpy(rpy) * Vector3::z());
    };
    let raw = element.attribute("xyz").unwrap_or("");
    let v: Vec<f64> = raw
        .split_whitespace()
        .map(|s| s.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| err(format!("<axis xyz=\"{raw}\">: not three numbers")))?;
    let [x, y, z] = v.as_slice() else {
        return Err(err(format!("<axis xyz=\"{raw}\">: need three numbers")));
    };
    let axis = Vector3::new(*x, *y, *z);
    if !finite(axis.as_slice()) {
        return Err(err(format!("<axis xyz=\"{raw}\">: not finite")));
    }
    // Printed to six or more digits a unit vector's norm is within 1e-6 of one; a looser
    // vector is a mistake (a thrust constant folded into the axis, or a typo), not rounding.
    if (axis.norm() - 1.0).abs() > 1e-6 {
        return Err(err(format!(
            "<axis xyz=\"{raw}\">: the thrust axis must be a unit vector (its norm is {:.6})",
            axis.norm()
        )));
    }
    if rpy.iter().any(|a| *a != 0.0) {
        return Err(err(
            "give the thrust axis by <origin rpy> or by <axis xyz>, not both".into(),
        ));
    }
    Ok(axis.normalize())
}
