//! Is the model's defect in its equations rather than its parameters? At every recorded
//! sample the model's own terms (B ξ̈, C ξ̇, g, u, `model::terms`) are compared with the
//! rigid-body terms of the same parameters (the model rebuilt from its vehicle with no
//! planted defect, whose equations the regressor's cross-check ties to the Newton–Euler
//! equations). Both are exact evaluations: a correct model's terms agree to rounding, so a
//! term that departs by more than [`TERM_TOLERANCE`] of the equations' scale is a defect of the
//! equations, which no parameter can remove.

use super::excitation::Sample;
use crate::model::terms::{EquationTerms, TERM_NAMES};
use crate::model::Model;
use serde::Serialize;

/// Relative departure of a term beyond which it is called defective: rounding leaves ~1e-15;
/// the mildest planted equation defect departs by ~1e-4.
pub const TERM_TOLERANCE: f64 = 1e-9;

/// One term's departure from the rigid-body equations of the model's parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TermDeparture {
    /// B ξ̈, C ξ̇, g or u.
    pub term: String,
    /// RMS over the samples and coordinates of the weighted difference, as a fraction of the
    /// equations' scale.
    pub relative: f64,
    /// Whether it exceeds [`TERM_TOLERANCE`].
    pub defective: bool,
}

/// The equation check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EquationCheck {
    /// Per term.
    pub terms: Vec<TermDeparture>,
    /// The model's own residual against the engine (RMS of B ξ̈ + C ξ̇ + g − u, weighted).
    pub model_rms: f64,
    /// The rigid-body residual of the model's parameters against the engine.
    pub rigid_body_rms: f64,
}

impl EquationCheck {
    /// The defective terms' names.
    pub fn defective(&self) -> Vec<&str> {
        self.terms
            .iter()
            .filter(|t| t.defective)
            .map(|t| t.term.as_str())
            .collect()
    }
}

/// Compares `model` with `reference` (its parameters' rigid-body equations) over `samples`,
/// coordinate `i` weighted by `1 / scales[i]`.
pub fn check_equations(
    model: &Model,
    reference: &Model,
    samples: &[Sample],
    scales: &[f64],
) -> EquationCheck {
    let nq = model.layout().nq();
    let (mut dm, mut dr) = (model.data::<f64>(), reference.data::<f64>());
    let (mut tm, mut tr) = (EquationTerms::new(nq), EquationTerms::new(nq));
    let mut sums = [0.0f64; 4];
    let (mut model_ss, mut reference_ss) = (0.0, 0.0);
    for s in samples {
        model.equation_terms(&s.state, &s.inputs, &s.accelerations, &mut dm, &mut tm);
        reference.equation_terms(&s.state, &s.inputs, &s.accelerations, &mut dr, &mut tr);
        for i in 0..nq {
            let w = 1.0 / scales[i];
            for (k, (a, b)) in tm.all().iter().zip(tr.all()).enumerate() {
                sums[k] += ((a[i] - b[i]) * w).powi(2);
            }
            model_ss += (tm.residual(i) * w).powi(2);
            reference_ss += (tr.residual(i) * w).powi(2);
        }
    }
    let n = (samples.len() * nq).max(1) as f64;
    let terms = TERM_NAMES
        .iter()
        .zip(sums)
        .map(|(name, s)| {
            let relative = (s / n).sqrt();
            TermDeparture {
                term: name.to_string(),
                relative,
                defective: relative > TERM_TOLERANCE,
            }
        })
        .collect();
    EquationCheck {
        terms,
        model_rms: (model_ss / n).sqrt(),
        rigid_body_rms: (reference_ss / n).sqrt(),
    }
}
