//! Planted defects: the mistakes a hand-derived MUAV model typically contains (several are
//! the paper's own typos). Each builds a wrong model from the correct vehicle; the agreement
//! check must call every one of them a mismatch.

use crate::model::{Model, PlantedDefects};
use crate::vehicle::Vehicle;
use serde::Serialize;

/// A planted model defect: one typical mistake of a hand-derived model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantedDefect {
    /// R_b as printed in eq. (4).
    PrintedRotation,
    /// Eq. (14) without the transpose: R_b R_l H R_l R_bᵀ.
    InertiaWithoutTranspose,
    /// Link rotational inertia left out.
    NoLinkRotationalInertia,
    /// Coriolis–centrifugal term left out.
    NoCoriolis,
    /// The potential with the printed sign of eqs. (23)–(25).
    PrintedPotentialSign,
    /// Yaw-moment coefficient c = d/b doubled.
    YawCoefficientDoubled,
    /// The first link's mass 10 % high.
    LinkMassTenPercentOff,
    /// Rotor 1's tilt flipped: its thrust axis mirrored about the base Z, (a_x, a_y, a_z) →
    /// (−a_x, −a_y, a_z) (a no-op on a rotor along the base Z).
    RotorTiltFlipped,
    /// Rotors 1 and 2 with their spin senses exchanged.
    SpinSwapped,
    /// Rotor 1 placed 2 cm further out along its arm.
    RotorMisplaced,
    /// The first prismatic joint's axis with its sign flipped (a no-op without a slider).
    PrismaticAxisFlipped,
    /// The second branch off the base attached to the first branch's first link instead, at
    /// the same offset from its new parent (a no-op on a serial arm).
    BranchOnWrongParent,
}

impl PlantedDefect {
    /// The defects of the rotor layout (the allocation matrix), checked on the multirotors.
    pub const ROTOR_LAYOUT: [PlantedDefect; 3] = [
        PlantedDefect::RotorTiltFlipped,
        PlantedDefect::SpinSwapped,
        PlantedDefect::RotorMisplaced,
    ];

    /// The defects of the arm's tree and joint kinds, checked on the slider and two-arm vehicles.
    pub const ARM_TREE: [PlantedDefect; 2] = [
        PlantedDefect::PrismaticAxisFlipped,
        PlantedDefect::BranchOnWrongParent,
    ];

    /// Every planted defect of the model's terms and parameters, in declaration order.
    pub const ALL: [PlantedDefect; 7] = [
        PlantedDefect::PrintedRotation,
        PlantedDefect::InertiaWithoutTranspose,
        PlantedDefect::NoLinkRotationalInertia,
        PlantedDefect::NoCoriolis,
        PlantedDefect::PrintedPotentialSign,
        PlantedDefect::YawCoefficientDoubled,
        PlantedDefect::LinkMassTenPercentOff,
    ];

    /// A short human-readable description of the defect.
    pub fn description(self) -> &'static str {
        match self {
            PlantedDefect::PrintedRotation => "R_b as printed in eq. (4)",
            PlantedDefect::InertiaWithoutTranspose => "eq. (14) without the transpose",
            PlantedDefect::NoLinkRotationalInertia => "link rotational inertia left out",
            PlantedDefect::NoCoriolis => "Coriolis term left out",
            PlantedDefect::PrintedPotentialSign => "potential with the printed sign",
            PlantedDefect::YawCoefficientDoubled => "yaw coefficient doubled",
            PlantedDefect::LinkMassTenPercentOff => "link mass 10 % off",
            PlantedDefect::RotorTiltFlipped => "rotor 1's tilt flipped",
            PlantedDefect::SpinSwapped => "spins of rotors 1 and 2 exchanged",
            PlantedDefect::RotorMisplaced => "rotor 1 2 cm out along its arm",
            PlantedDefect::PrismaticAxisFlipped => "prismatic axis sign flipped",
            PlantedDefect::BranchOnWrongParent => "second branch on the wrong parent",
        }
    }

    /// The defective model of `vehicle`.
    pub fn model(self, vehicle: &Vehicle, gravity: f64) -> Model {
        let mut v = vehicle.clone();
        let mut switches = PlantedDefects::default();
        match self {
            PlantedDefect::PrintedRotation => switches.printed_rotation = true,
            PlantedDefect::InertiaWithoutTranspose => switches.inertia_without_transpose = true,
            PlantedDefect::NoLinkRotationalInertia => switches.no_link_rotational_inertia = true,
            PlantedDefect::NoCoriolis => switches.no_coriolis = true,
            PlantedDefect::PrintedPotentialSign => switches.printed_potential_sign = true,
            PlantedDefect::YawCoefficientDoubled => {
                for r in &mut v.rotors {
                    r.yaw_moment_coefficient *= 2.0;
                }
            }
            PlantedDefect::LinkMassTenPercentOff => {
                if let Some(link) = v.bodies.get_mut(1) {
                    link.inertial.mass *= 1.1;
                }
            }
            PlantedDefect::RotorTiltFlipped => {
                let a = &mut v.rotors[0].axis;
                (a.x, a.y) = (-a.x, -a.y);
            }
            PlantedDefect::SpinSwapped => {
                let (s0, s1) = (v.rotors[0].spin, v.rotors[1].spin);
                (v.rotors[0].spin, v.rotors[1].spin) = (s1, s0);
            }
            PlantedDefect::RotorMisplaced => {
                let r = &mut v.rotors[0].position;
                let radial = nalgebra::Vector3::new(r.x, r.y, 0.0);
                if radial.norm() > 0.0 {
                    *r += radial.normalize() * 0.02;
                }
            }
            PlantedDefect::PrismaticAxisFlipped => {
                if let Some(j) = v
                    .joints
                    .iter_mut()
                    .find(|j| j.kind == crate::vehicle::JointKind::Prismatic)
                {
                    j.axis = -j.axis;
                }
            }
            PlantedDefect::BranchOnWrongParent => {
                // Depth first, the first branch's first link is body 1, before any later one.
                if let Some(j) = v.joints.iter_mut().skip(1).find(|j| j.parent == 0) {
                    j.parent = 1;
                }
            }
        }
        Model::new(&v, gravity).with_defects(switches)
    }
}
