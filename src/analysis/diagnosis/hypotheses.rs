//! Structural hypotheses: defects that are not linear in the parameters, tested by refitting
//! with each candidate correction of the geometry. A flipped joint axis is a discrete
//! candidate; a joint origin or a rotor position off by some offset is a continuous one whose
//! offset is fitted jointly with every identifiable parameter (Gauss–Newton on the stacked
//! residual, the offset's columns by forward differences of the regressor over 10 µm).
//!
//! A spin sense is not among them: a rotor's signed reaction coefficient σ c is a parameter
//! (`parameters`), and a swapped spin shows as its sign.

use super::excitation::Sample;
use super::fit::{full_fit, least_squares, range_basis, stack_rows, Stack};
use crate::model::regressor::Regressor;
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, DVector, Vector3};
use serde::Serialize;

/// A candidate correction of the geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Hypothesis {
    /// Joint `joint`'s axis is the opposite of the model's.
    FlippedAxis {
        /// Index of the joint from the base.
        joint: usize,
    },
    /// Joint `joint`'s origin is off by a fitted offset (parent frame).
    JointOrigin {
        /// Index of the joint from the base.
        joint: usize,
    },
    /// Rotor `rotor`'s thrust point is off by a fitted offset (base frame).
    RotorPosition {
        /// Index of the rotor (0-based, in the vehicle's order).
        rotor: usize,
    },
}

impl Hypothesis {
    /// Every candidate for `vehicle`: each joint's axis and origin, each rotor's position.
    pub fn all(vehicle: &Vehicle) -> Vec<Hypothesis> {
        let mut h = Vec::new();
        for joint in 0..vehicle.n_joints() {
            h.push(Hypothesis::FlippedAxis { joint });
            h.push(Hypothesis::JointOrigin { joint });
        }
        for rotor in 0..vehicle.rotors.len() {
            h.push(Hypothesis::RotorPosition { rotor });
        }
        h
    }

    /// Whether the hypothesis carries a fitted offset.
    pub fn has_offset(self) -> bool {
        !matches!(self, Hypothesis::FlippedAxis { .. })
    }

    /// What the correction is, in words, for `vehicle` (with the fitted offset).
    pub fn describe(self, vehicle: &Vehicle, offset: Option<&[OffsetComponent; 3]>) -> String {
        let moved = || {
            let parts: Vec<String> = offset
                .into_iter()
                .flatten()
                .zip(["x", "y", "z"])
                .map(|(c, axis)| match c {
                    OffsetComponent::Fitted { value, sigma } => {
                        format!("{axis} {:+.3} mm (± {:.1e} mm)", 1e3 * value, 1e3 * sigma)
                    }
                    OffsetComponent::Unobservable => format!("{axis} not observable"),
                    OffsetComponent::AbsorbedByParameters => {
                        format!("{axis} equivalent to a parameter change (left to them)")
                    }
                })
                .collect();
            parts.join(", ")
        };
        match self {
            Hypothesis::FlippedAxis { joint } => {
                let j = &vehicle.joints[joint];
                // + 0.0 turns a negative zero into a zero.
                let a = |v: Vector3<f64>| format!("({}, {}, {})", v.x + 0.0, v.y + 0.0, v.z + 0.0);
                format!(
                    "joint '{}': the axis is flipped: the plant turns about {}, not {}",
                    j.name,
                    a(-j.axis),
                    a(j.axis)
                )
            }
            Hypothesis::JointOrigin { joint } => format!(
                "joint '{}': the origin is off: the plant's is the model's moved by {} (parent frame)",
                vehicle.joints[joint].name,
                moved()
            ),
            Hypothesis::RotorPosition { rotor } => format!(
                "rotor '{}': the position is off: the plant's is the model's moved by {} (base frame)",
                vehicle.rotors[rotor].name,
                moved()
            ),
        }
    }

    /// `vehicle` with the correction applied (`offset` for the continuous ones).
    pub fn apply(self, vehicle: &Vehicle, offset: &Vector3<f64>) -> Vehicle {
        let mut v = vehicle.clone();
        match self {
            Hypothesis::FlippedAxis { joint } => v.joints[joint].axis = -v.joints[joint].axis,
            Hypothesis::JointOrigin { joint } => {
                v.joints[joint].origin.translation.vector += offset
            }
            Hypothesis::RotorPosition { rotor } => v.rotors[rotor].position += offset,
        }
        v
    }
}

/// How a fitted offset's component came out.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum OffsetComponent {
    /// Fitted: the value (m) and its standard error.
    Fitted {
        /// m
        value: f64,
        /// m
        sigma: f64,
    },
    /// The flights cannot see it: a rotor moved along its thrust axis changes no moment.
    Unobservable,
    /// Equivalent to a change of parameters (a joint moved along its own axis moves the links
    /// beyond it as their centres of mass would): left to the parameter fit.
    AbsorbedByParameters,
}

impl OffsetComponent {
    /// The value, zero when not fitted.
    pub fn value(self) -> f64 {
        match self {
            OffsetComponent::Fitted { value, .. } => value,
            _ => 0.0,
        }
    }
}

/// A hypothesis refitted.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tested {
    /// The candidate.
    pub hypothesis: Hypothesis,
    /// The fitted offset per axis (continuous candidates).
    pub offset: Option<[OffsetComponent; 3]>,
    /// The residual RMS of the full parameter fit with the correction.
    pub rms: f64,
}

impl Tested {
    /// The offset as a vector (zero where not fitted).
    pub fn offset_vector(&self) -> Option<Vector3<f64>> {
        self.offset
            .map(|o| Vector3::new(o[0].value(), o[1].value(), o[2].value()))
    }
}

/// The weighted stack of `vehicle`'s regressor over `samples`.
pub fn stack_for(vehicle: &Vehicle, samples: &[Sample], scales: &[f64], gravity: f64) -> Stack {
    let (a, b) = stack_rows(&Regressor::new(vehicle, gravity), samples);
    Stack::weighted(a, b, scales)
}

/// Gauss–Newton iterations of a continuous hypothesis (the residual is nearly linear in a
/// centimetre's offset: three suffice to converge to rounding; four leave margin).
const ITERATIONS: usize = 4;
/// m: the forward-difference step of the offset's columns.
const OFFSET_STEP: f64 = 1e-5;

/// A column this much smaller than the largest offset column is unobservable (rounding over
/// the difference step leaves ~1e-11 of it).
const UNOBSERVABLE: f64 = 1e-7;
/// A column whose part outside the parameters' columns is this small a fraction of it is
/// absorbed by them (an exact equivalence leaves rounding, ~1e-10).
const ABSORBED: f64 = 1e-5;

/// The offset's columns at `offset`: forward differences of the residual at π.
fn offset_columns(
    stack: &dyn Fn(&Vector3<f64>) -> Stack,
    offset: &Vector3<f64>,
    pi: &[f64],
    r: &DVector<f64>,
) -> [DVector<f64>; 3] {
    std::array::from_fn(|c| {
        let mut o = *offset;
        o[c] += OFFSET_STEP;
        (stack(&o).residual(pi) - r) / OFFSET_STEP
    })
}

/// Which offset components can be fitted: not unobservable, not absorbed by the parameters.
fn classify(base: &Stack, cols: &[DVector<f64>; 3]) -> [Option<OffsetComponent>; 3] {
    let biggest = cols.iter().map(|c| c.norm()).fold(0.0f64, f64::max);
    let range = range_basis(&base.a);
    std::array::from_fn(|c| {
        let n = cols[c].norm();
        if n <= UNOBSERVABLE * biggest {
            return Some(OffsetComponent::Unobservable);
        }
        let outside = &cols[c] - &range * (range.transpose() * &cols[c]);
        (outside.norm() <= ABSORBED * n).then_some(OffsetComponent::AbsorbedByParameters)
    })
}

/// Refits `hypothesis` on `vehicle`, the parameters from `prior` (π).
pub fn test(
    hypothesis: Hypothesis,
    vehicle: &Vehicle,
    samples: &[Sample],
    scales: &[f64],
    gravity: f64,
    prior: &[f64],
) -> Tested {
    let stack =
        |o: &Vector3<f64>| stack_for(&hypothesis.apply(vehicle, o), samples, scales, gravity);
    if !hypothesis.has_offset() {
        return Tested {
            hypothesis,
            offset: None,
            rms: full_fit(&stack(&Vector3::zeros()), prior).rms,
        };
    }
    let np = prior.len();
    let mut offset = Vector3::zeros();
    let mut pi = full_fit(&stack(&offset), prior).estimate;
    let mut status: [Option<OffsetComponent>; 3] = [None; 3];
    let mut sigma = [0.0; 3];
    for iteration in 0..ITERATIONS {
        let base = stack(&offset);
        let r = base.residual(&pi);
        let cols = offset_columns(&stack, &offset, &pi, &r);
        if iteration == 0 {
            status = classify(&base, &cols);
        }
        let free: Vec<usize> = (0..3).filter(|&c| status[c].is_none()).collect();
        let mut j = DMatrix::zeros(r.len(), np + free.len());
        j.view_mut((0, 0), (r.len(), np)).copy_from(&base.a);
        for (k, &c) in free.iter().enumerate() {
            j.set_column(np + k, &cols[c]);
        }
        let (delta, cov) = least_squares(&j, &r, base.rows_per_sample);
        for (k, p) in pi.iter_mut().enumerate() {
            *p += delta[k];
        }
        for (k, &c) in free.iter().enumerate() {
            offset[c] += delta[np + k];
            sigma[c] = cov[(np + k, np + k)].max(0.0).sqrt();
        }
    }
    let components = std::array::from_fn(|c| {
        status[c].unwrap_or(OffsetComponent::Fitted {
            value: offset[c],
            sigma: sigma[c],
        })
    });
    Tested {
        hypothesis,
        offset: Some(components),
        rms: full_fit(&stack(&offset), prior).rms,
    }
}
