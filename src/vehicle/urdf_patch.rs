//! Writes a vehicle's corrections back into the URDF text it was loaded from: every value in
//! which `corrected` differs from `original` as written (to seven significant digits) (masses, centres of mass, inertias, joint origins
//! and axes, rotor positions, spins and yaw-moment coefficients) replaces the attribute that
//! states it, in place, so that the rest of the user's file (comments, layout, visuals, other
//! tools' elements) is kept byte for byte. A missing `<origin>` or `<axis>` is inserted.
//! The result is read back and must load as `corrected`.

use super::error::VehicleError;
use super::{parse_urdf, rotation_from_rpy, Spin, Vehicle};
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// A value written with seven significant digits, then as short as it reads back.
fn number(v: f64) -> String {
    let rounded: f64 = format!("{v:.6e}").parse().unwrap_or(v);
    let rounded = if rounded == 0.0 { 0.0 } else { rounded };
    format!("{rounded}")
}

/// Whether two values differ as written (seven significant digits).
fn differs(a: f64, b: f64) -> bool {
    number(a) != number(b)
}

fn triple(v: &Vector3<f64>) -> String {
    format!("{} {} {}", number(v.x), number(v.y), number(v.z))
}

/// One edit of the text: replace `range` by `text`.
struct Edit {
    range: std::ops::Range<usize>,
    text: String,
}

/// The byte just after the start tag's name of `node` (where an attribute can be inserted).
fn after_name(node: &roxmltree::Node) -> usize {
    node.range().start + 1 + node.tag_name().name().len()
}

/// The byte after the end of `node`'s start tag (where a child can be inserted), or None for
/// an empty element `<a/>`.
fn after_start_tag(text: &str, node: &roxmltree::Node) -> Option<usize> {
    let mut quote = None;
    for (k, ch) in text[node.range().start..].char_indices() {
        match (quote, ch) {
            (Some(q), c) if c == q => quote = None,
            (None, '"') | (None, '\'') => quote = Some(ch),
            (None, '>') => {
                let at = node.range().start + k;
                return (text.as_bytes()[at - 1] != b'/').then_some(at + 1);
            }
            _ => {}
        }
    }
    None
}

/// Sets attribute `name` of `node` to `value` (replacing it, or inserting it).
fn set_attribute(edits: &mut Vec<Edit>, node: &roxmltree::Node, name: &str, value: String) {
    match node.attributes().find(|a| a.name() == name) {
        Some(a) => edits.push(Edit {
            range: a.range_value(),
            text: value,
        }),
        None => {
            let at = after_name(node);
            edits.push(Edit {
                range: at..at,
                text: format!(" {name}=\"{value}\""),
            });
        }
    }
}

fn child<'a, 'i>(node: &roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|c| c.has_tag_name(tag))
}

/// Sets `<origin xyz>` of `parent`, inserting the element if it is missing.
fn set_origin_xyz(
    edits: &mut Vec<Edit>,
    text: &str,
    parent: &roxmltree::Node,
    xyz: &Vector3<f64>,
    element: &str,
    path: &Path,
) -> Result<(), VehicleError> {
    set_child_xyz(edits, text, parent, "origin", xyz, element, path)
}

fn set_child_xyz(
    edits: &mut Vec<Edit>,
    text: &str,
    parent: &roxmltree::Node,
    tag: &str,
    xyz: &Vector3<f64>,
    element: &str,
    path: &Path,
) -> Result<(), VehicleError> {
    match child(parent, tag) {
        Some(o) => set_attribute(edits, &o, "xyz", triple(xyz)),
        None => {
            let at = after_start_tag(text, parent).ok_or_else(|| VehicleError::Invalid {
                path: path.to_path_buf(),
                element: element.into(),
                problem: format!("has no <{tag}> and no content to insert one into"),
            })?;
            edits.push(Edit {
                range: at..at,
                text: format!("<{tag} xyz=\"{}\"/>", triple(xyz)),
            });
        }
    }
    Ok(())
}

fn rpy_of(node: Option<roxmltree::Node>) -> [f64; 3] {
    let Some(rpy) = node.and_then(|o| o.attribute("rpy")) else {
        return [0.0; 3];
    };
    let v: Vec<f64> = rpy
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect();
    if v.len() == 3 {
        [v[0], v[1], v[2]]
    } else {
        [0.0; 3]
    }
}

fn find<'a, 'i>(
    root: &roxmltree::Node<'a, 'i>,
    tag: &str,
    name: &str,
) -> Option<roxmltree::Node<'a, 'i>> {
    root.children()
        .find(|n| n.has_tag_name(tag) && n.attribute("name") == Some(name))
}

/// The edits of the links' inertial parameters.
fn body_edits(
    edits: &mut Vec<Edit>,
    text: &str,
    root: &roxmltree::Node,
    original: &Vehicle,
    corrected: &Vehicle,
    path: &Path,
) -> Result<(), VehicleError> {
    for (o, c) in original.bodies.iter().zip(&corrected.bodies) {
        let (oi, ci) = (&o.inertial, &c.inertial);
        let inertia_differs =
            (0..3).any(|i| (0..3).any(|j| differs(oi.inertia[(i, j)], ci.inertia[(i, j)])));
        if !differs(oi.mass, ci.mass) && triple(&oi.com) == triple(&ci.com) && !inertia_differs {
            continue;
        }
        let element = format!("link '{}'", o.name);
        let missing = |what: &str| VehicleError::Invalid {
            path: path.to_path_buf(),
            element: element.clone(),
            problem: format!("has no {what} to correct"),
        };
        let link = find(root, "link", &o.name).ok_or_else(|| missing("element"))?;
        let inertial = child(&link, "inertial").ok_or_else(|| missing("<inertial>"))?;
        if differs(oi.mass, ci.mass) {
            let mass = child(&inertial, "mass").ok_or_else(|| missing("<mass>"))?;
            set_attribute(edits, &mass, "value", number(c.inertial.mass));
        }
        if triple(&oi.com) != triple(&ci.com) {
            set_origin_xyz(edits, text, &inertial, &c.inertial.com, &element, path)?;
        }
        if inertia_differs {
            // The file states the inertia in the <inertial><origin rpy> frame.
            let r = rotation_from_rpy(rpy_of(child(&inertial, "origin")));
            let file: Matrix3<f64> = r.matrix().transpose() * c.inertial.inertia * r.matrix();
            let node = child(&inertial, "inertia").ok_or_else(|| missing("<inertia>"))?;
            for (name, (i, j)) in [
                ("ixx", (0, 0)),
                ("ixy", (0, 1)),
                ("ixz", (0, 2)),
                ("iyy", (1, 1)),
                ("iyz", (1, 2)),
                ("izz", (2, 2)),
            ] {
                set_attribute(edits, &node, name, number(file[(i, j)]));
            }
        }
    }
    Ok(())
}

/// The edits of the joints' origins and axes and of the rotors.
fn joint_and_rotor_edits(
    edits: &mut Vec<Edit>,
    text: &str,
    root: &roxmltree::Node,
    original: &Vehicle,
    corrected: &Vehicle,
    path: &Path,
) -> Result<(), VehicleError> {
    let missing = |element: String| VehicleError::Invalid {
        path: path.to_path_buf(),
        element,
        problem: "is not in the file".into(),
    };
    for (o, c) in original.joints.iter().zip(&corrected.joints) {
        let element = format!("joint '{}'", o.name);
        let node = find(root, "joint", &o.name).ok_or_else(|| missing(element.clone()))?;
        if triple(&o.origin.translation.vector) != triple(&c.origin.translation.vector) {
            set_origin_xyz(
                edits,
                text,
                &node,
                &c.origin.translation.vector,
                &element,
                path,
            )?;
        }
        if triple(&o.axis) != triple(&c.axis) {
            set_child_xyz(edits, text, &node, "axis", &c.axis, &element, path)?;
        }
    }
    for (o, c) in original.rotors.iter().zip(&corrected.rotors) {
        let element = format!("<muav_rotor name=\"{}\">", o.name);
        let node = find(root, "muav_rotor", &o.name).ok_or_else(|| missing(element.clone()))?;
        if o.spin != c.spin {
            let spin = if c.spin == Spin::Ccw { "ccw" } else { "cw" };
            set_attribute(edits, &node, "spin", spin.into());
        }
        if differs(o.yaw_moment_coefficient, c.yaw_moment_coefficient) {
            set_attribute(
                edits,
                &node,
                "yaw_moment_coefficient",
                number(c.yaw_moment_coefficient),
            );
        }
        if triple(&o.position) != triple(&c.position) {
            set_origin_xyz(edits, text, &node, &c.position, &element, path)?;
        }
    }
    Ok(())
}

/// `text` (the URDF `original` was loaded from, at `path`) with every value in which
/// `corrected` differs written in. Fails if the result does not load (it always should), or
/// a corrected element is not in the file.
pub fn write_corrected_urdf(
    text: &str,
    path: &Path,
    original: &Vehicle,
    corrected: &Vehicle,
) -> Result<String, VehicleError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| VehicleError::Xml {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let root = doc.root_element();
    let mut edits = Vec::new();
    body_edits(&mut edits, text, &root, original, corrected, path)?;
    joint_and_rotor_edits(&mut edits, text, &root, original, corrected, path)?;
    edits.sort_by_key(|e| std::cmp::Reverse(e.range.start));
    let mut out = text.to_string();
    for e in edits {
        out.replace_range(e.range, &e.text);
    }
    parse_urdf(&out, path)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: &str = include_str!("../../urdf/muav.urdf");

    /// Every kind of correction round-trips through the text to seven digits, and nothing
    /// else in the file changes.
    #[test]
    fn corrections_read_back_and_the_rest_is_kept() {
        let path = Path::new("muav.urdf");
        let original = parse_urdf(PAPER, path).unwrap();
        let mut c = original.clone();
        c.bodies[2].inertial.mass = 0.21;
        c.bodies[1].inertial.com.x = 0.01;
        c.bodies[0].inertial.inertia[(2, 2)] = 0.15147;
        c.rotors[1].yaw_moment_coefficient = 9.6048e-4;
        // Every spin reversed (one reversed alone leaves a quadcopter without yaw control,
        // which the loader refuses).
        for r in &mut c.rotors {
            r.spin = match r.spin {
                Spin::Ccw => Spin::Cw,
                Spin::Cw => Spin::Ccw,
            };
        }
        c.rotors[0].position.y = -0.01;
        c.joints[1].axis = -c.joints[1].axis;
        c.joints[0].origin.translation.vector.x = 0.01;
        let text = write_corrected_urdf(PAPER, path, &original, &c).unwrap();
        let back = parse_urdf(&text, path).unwrap();
        assert_eq!(back.bodies[2].inertial.mass, 0.21);
        assert_eq!(back.bodies[1].inertial.com.x, 0.01);
        assert_eq!(back.bodies[0].inertial.inertia[(2, 2)], 0.15147);
        assert_eq!(back.rotors[1].yaw_moment_coefficient, 9.6048e-4);
        assert_eq!(back.rotors[2].spin, Spin::Cw);
        assert_eq!(back.rotors[1].spin, Spin::Ccw);
        assert_eq!(back.rotors[0].position.y, -0.01);
        assert_eq!(back.joints[1].axis, c.joints[1].axis);
        assert_eq!(back.joints[0].origin.translation.vector.x, 0.01);
        assert_eq!(
            back.bodies[1].inertial.inertia,
            original.bodies[1].inertial.inertia
        );
        // Outside the edited values the file is the same: the comments are kept.
        assert!(text.contains("This file is the single source of the vehicle's physics"));
        assert_eq!(PAPER.lines().count(), text.lines().count());
        // No change, no edit.
        assert_eq!(
            write_corrected_urdf(PAPER, path, &original, &original).unwrap(),
            PAPER
        );
    }

    /// A missing <axis> is inserted.
    #[test]
    fn a_missing_element_is_inserted() {
        let path = Path::new("muav.urdf");
        let text = PAPER.replace("<axis xyz=\"0 1 0\"/>\n    <limit lower=\"-2.6\" upper=\"2.6\" effort=\"5.0\" velocity=\"10.0\"/>\n  </joint>\n\n  <joint name=\"joint_2\"", "<limit lower=\"-2.6\" upper=\"2.6\" effort=\"5.0\" velocity=\"10.0\"/>\n  </joint>\n\n  <joint name=\"joint_2\"");
        let original = parse_urdf(&text, path).unwrap();
        assert_eq!(original.joints[0].axis, Vector3::x());
        let mut c = original.clone();
        c.joints[0].axis = Vector3::y();
        let out = write_corrected_urdf(&text, path, &original, &c).unwrap();
        assert_eq!(parse_urdf(&out, path).unwrap().joints[0].axis, Vector3::y());
    }
}
