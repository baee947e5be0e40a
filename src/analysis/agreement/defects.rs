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
}

impl PlantedDefect {
    /// Every planted defect, in declaration order.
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
        }
        Model::new(&v, gravity).with_defects(switches)
    }
}
