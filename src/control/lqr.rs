//! LQR and LQR-I design at an equilibrium (paper eqs. 29–32), layered as in Drake: the pure
//! Riccati solvers ([`super::riccati`]), then a design "at this equilibrium" that linearizes,
//! checks controllability and returns the gain.
//!
//! LQR-I augments the state with z = ∫(y − y*) dt of the measured channels
//! y = [X, Y, Z, ψ, q₁ … q_n] and uses u = F* − K [x − x*; z].
//! - continuous design (CARE, eq. 32) on Ȧ = [[A, 0], [C, 0]], B̄ = [B; 0];
//! - discrete design (DARE) on the ZOH model at the control step,
//!   [[A_d, 0], [dt C, I]], [B_d; 0], matching z_{k+1} = z_k + dt (y_k − y*).

use crate::control::linearize::{
    discretize, linearize, Controllability, DiscreteLinearization, Linearization, LinearizeError,
};
use crate::control::riccati::{solve_care, solve_dare, RiccatiError};
use crate::control::trim::Trim;
use crate::model::Model;
use crate::vehicle::state::StateLayout;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Plain LQR or LQR with integral action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// u = F* − K (x − x*).
    Lqr,
    /// `u = F* − K [x − x*; z]`, with integral action on the outputs of `integrated_outputs`.
    LqrI,
}

/// Which Riccati equation designs the gain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesignDomain {
    /// CARE on the continuous linearization (the paper's eq. 32), applied at the samples.
    Continuous,
    /// DARE on the ZOH discretization at the control step.
    Discrete,
}

/// Diagonal weights of the LQR cost: `state` over x − x* (nx), `integral` over the
/// integrated outputs z of LQR-I (one per [`integrated_outputs`]; empty for plain LQR),
/// `input` over F − F* (nu).
#[derive(Clone, Debug, PartialEq)]
pub struct LqrWeights {
    /// Weights on x − x* (nx).
    pub state: Vec<f64>,
    /// Weights on the integrated outputs z (empty for plain LQR).
    pub integral: Vec<f64>,
    /// Weights on F − F* (nu).
    pub input: Vec<f64>,
}

impl LqrWeights {
    /// The diagonal of Q over the designed state ([x − x*; z] for LQR-I).
    pub fn q_diagonal(&self) -> Vec<f64> {
        self.state.iter().chain(&self.integral).copied().collect()
    }
}

/// Which group of weights is wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightGroup {
    /// The state weights.
    State,
    /// The integral weights.
    Integral,
    /// The input weights.
    Input,
}

impl std::fmt::Display for WeightGroup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            WeightGroup::State => "state",
            WeightGroup::Integral => "integral",
            WeightGroup::Input => "input",
        })
    }
}

/// Why a set of weights cannot be designed with.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// A group has the wrong number of weights.
    #[error("need {expected} {group} weights, got {got}")]
    Count {
        /// Which group.
        group: WeightGroup,
        /// The number it needs.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// A weight is not finite or is outside its bound.
    #[error("{group} weight {index} = {value} must be finite and {bound}")]
    Value {
        /// Which group.
        group: WeightGroup,
        /// The weight's index in its group.
        index: usize,
        /// Its value.
        value: f64,
        /// The bound it must meet ("≥ 0" or "> 0").
        bound: &'static str,
    },
}

impl WeightsError {
    /// Checks the weights' counts (`nx` states, `ny` integrated outputs, `nu` inputs) and
    /// values (Q ≥ 0, R > 0).
    pub fn check(w: &LqrWeights, nx: usize, ny: usize, nu: usize) -> Result<(), WeightsError> {
        let groups = [
            (WeightGroup::State, &w.state, nx, false),
            (WeightGroup::Integral, &w.integral, ny, false),
            (WeightGroup::Input, &w.input, nu, true),
        ];
        for (group, values, expected, positive) in groups {
            if values.len() != expected {
                return Err(WeightsError::Count {
                    group,
                    expected,
                    got: values.len(),
                });
            }
            let bad = |v: &f64| !(v.is_finite() && if positive { *v > 0.0 } else { *v >= 0.0 });
            if let Some(index) = values.iter().position(bad) {
                return Err(WeightsError::Value {
                    group,
                    index,
                    value: values[index],
                    bound: if positive { "> 0" } else { "≥ 0" },
                });
            }
        }
        Ok(())
    }
}

/// The outputs LQR-I integrates (indices into x): X, Y, Z, ψ, q₁ … q_n, the coordinates a
/// hover can be asked to hold (roll and pitch are set by the trim). They coincide with the
/// paper's measured channels (eq. 34), which live with the sensors ([`crate::sensor::pose`]).
pub fn integrated_outputs(layout: &StateLayout) -> Vec<usize> {
    let mut idx: Vec<usize> = layout.position().collect();
    idx.push(layout.yaw());
    idx.extend(layout.joints());
    idx
}

/// The systems the gain is designed on: for LQR-I the state [x − x*; z] with
/// Ā = [[A, 0], [C, 0]], B̄ = [B; 0] (continuous) and Ā_d = [[A_d, 0], [dt C, I]],
/// B̄_d = [B_d; 0] (ZOH at the control step); for plain LQR just (A, B) and (A_d, B_d).
#[derive(Clone, Debug)]
pub struct AugmentedSystems {
    /// Continuous state matrix Ā.
    pub a_c: DMatrix<f64>,
    /// Continuous input matrix B̄.
    pub b_c: DMatrix<f64>,
    /// Discrete (ZOH) state matrix Ā_d.
    pub a_d: DMatrix<f64>,
    /// Discrete (ZOH) input matrix B̄_d.
    pub b_d: DMatrix<f64>,
}

impl AugmentedSystems {
    /// Assembles the systems from the linearizations; `measured` are the integrated outputs
    /// (used for LQR-I only).
    pub fn new(
        continuous: &Linearization,
        discrete: &DiscreteLinearization,
        measured: &[usize],
        kind: ControllerKind,
    ) -> Self {
        let (nx, nu) = (continuous.a.nrows(), continuous.b.ncols());
        let ny = measured.len();
        let na = if kind == ControllerKind::LqrI {
            nx + ny
        } else {
            nx
        };
        let (mut a_c, mut b_c) = (DMatrix::zeros(na, na), DMatrix::zeros(na, nu));
        let (mut a_d, mut b_d) = (DMatrix::zeros(na, na), DMatrix::zeros(na, nu));
        a_c.view_mut((0, 0), (nx, nx)).copy_from(&continuous.a);
        b_c.view_mut((0, 0), (nx, nu)).copy_from(&continuous.b);
        a_d.view_mut((0, 0), (nx, nx)).copy_from(&discrete.a);
        b_d.view_mut((0, 0), (nx, nu)).copy_from(&discrete.b);
        if kind == ControllerKind::LqrI {
            for (row, &i) in measured.iter().enumerate() {
                a_c[(nx + row, i)] = 1.0;
                a_d[(nx + row, i)] = discrete.dt;
                a_d[(nx + row, nx + row)] = 1.0;
            }
        }
        Self { a_c, b_c, a_d, b_d }
    }
}

/// The gain and everything that justifies it.
#[derive(Clone, Debug)]
pub struct LqrDesign {
    /// LQR or LQR-I.
    pub kind: ControllerKind,
    /// Which Riccati equation gave the gain.
    pub domain: DesignDomain,
    /// The continuous linearization at the trim.
    pub continuous: Linearization,
    /// Its ZOH discretization at the control step.
    pub discrete: DiscreteLinearization,
    /// The outputs (indices into x) integrated by LQR-I ([`integrated_outputs`]).
    pub measured: Vec<usize>,
    /// nu × (nx [+ ny]): u = F* − K [x − x*; z].
    pub k: DMatrix<f64>,
    /// Eigenvalues (re, im) of the continuous closed loop Ā − B̄K (continuous designs only).
    pub closed_loop_continuous: Vec<(f64, f64)>,
    /// Eigenvalues (re, im) of the sampled closed loop Ā_d − B̄_d K (every design).
    pub closed_loop_discrete: Vec<(f64, f64)>,
    /// Controllability of the linearization (A, B).
    pub controllability_plain: Controllability,
    /// Controllability of the designed system (Ā, B̄); the same as the plain one for LQR.
    pub controllability_augmented: Controllability,
    /// Relative residual of the Riccati equation that gave K.
    pub riccati_residual: f64,
}

/// Why a gain could not be designed.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// The trim could not be linearized or discretized.
    #[error(transparent)]
    Linearize(#[from] LinearizeError),
    /// The linearized or the integral-augmented system is not controllable.
    #[error("the {system} system is not controllable (rank {rank} of {states}): uncontrollable mode(s) at {modes}")]
    Uncontrollable {
        /// Which system ("linearized" or "integral-augmented").
        system: &'static str,
        /// Dimension of its controllable subspace.
        rank: usize,
        /// Its state dimension.
        states: usize,
        /// Its uncontrollable eigenvalues, formatted.
        modes: String,
    },
    /// The weights do not fit the vehicle or are out of bounds.
    #[error("weights: {0}")]
    Weights(#[from] WeightsError),
    /// The Riccati solver failed.
    #[error("Riccati solver: {0}")]
    Riccati(#[from] RiccatiError),
}

fn eigenvalues(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    m.complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect()
}

fn format_modes(c: &Controllability) -> String {
    c.uncontrollable_modes
        .iter()
        .map(|(re, im)| format!("{re:.4e}{im:+.4e}i"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Designs the gain at the trim for the given control step (s).
pub fn design_lqr(
    model: &Model,
    trim: &Trim,
    weights: &LqrWeights,
    kind: ControllerKind,
    domain: DesignDomain,
    control_dt: f64,
) -> Result<LqrDesign, DesignError> {
    let layout = model.layout();
    let (nx, nu) = (layout.nx(), layout.nu());
    let measured = integrated_outputs(&layout);
    let ny = measured.len();
    let n_integral = if kind == ControllerKind::LqrI { ny } else { 0 };
    WeightsError::check(weights, nx, n_integral, nu)?;
    let continuous = linearize(model, &trim.state, &trim.inputs)?;
    let discrete = discretize(&continuous.a, &continuous.b, control_dt)?;
    let controllability_plain = Controllability::of(&continuous.a, &continuous.b)?;
    if !controllability_plain.is_controllable() {
        return Err(DesignError::Uncontrollable {
            system: "linearized",
            rank: controllability_plain.rank,
            states: controllability_plain.states,
            modes: format_modes(&controllability_plain),
        });
    }
    let aug = AugmentedSystems::new(&continuous, &discrete, &measured, kind);
    let (a_c, b_c, a_d, b_d) = (&aug.a_c, &aug.b_c, &aug.a_d, &aug.b_d);
    let controllability_augmented = Controllability::of(a_c, b_c)?;
    if !controllability_augmented.is_controllable() {
        return Err(DesignError::Uncontrollable {
            system: "integral-augmented",
            rank: controllability_augmented.rank,
            states: controllability_augmented.states,
            modes: format_modes(&controllability_augmented),
        });
    }
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(weights.q_diagonal()));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&weights.input));
    let (k, riccati_residual, closed_loop_continuous) = match domain {
        DesignDomain::Continuous => {
            let sol = solve_care(a_c, b_c, &q, &r)?;
            let cl = eigenvalues(&(a_c - b_c * &sol.k));
            (sol.k, sol.relative_residual, cl)
        }
        DesignDomain::Discrete => {
            let sol = solve_dare(a_d, b_d, &q, &r)?;
            (sol.k, sol.relative_residual, Vec::new())
        }
    };
    let closed_loop_discrete = eigenvalues(&(a_d - b_d * &k));
    Ok(LqrDesign {
        kind,
        domain,
        continuous,
        discrete,
        measured,
        k,
        closed_loop_continuous,
        closed_loop_discrete,
        controllability_plain,
        controllability_augmented,
        riccati_residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights() -> LqrWeights {
        LqrWeights {
            state: vec![1.0; 16],
            integral: vec![1.0; 6],
            input: vec![1.0; 6],
        }
    }

    #[test]
    fn weights_are_checked_per_group_with_typed_errors() {
        assert_eq!(WeightsError::check(&weights(), 16, 6, 6), Ok(()));
        // Plain LQR: integral weights must be absent.
        assert_eq!(
            WeightsError::check(&weights(), 16, 0, 6),
            Err(WeightsError::Count {
                group: WeightGroup::Integral,
                expected: 0,
                got: 6
            })
        );
        let mut w = weights();
        w.state[3] = -1.0;
        let err = WeightsError::check(&w, 16, 6, 6).unwrap_err();
        assert_eq!(
            err.to_string(),
            "state weight 3 = -1 must be finite and ≥ 0"
        );
        let mut w = weights();
        w.input[5] = 0.0;
        assert!(matches!(
            WeightsError::check(&w, 16, 6, 6),
            Err(WeightsError::Value {
                group: WeightGroup::Input,
                index: 5,
                ..
            })
        ));
        assert_eq!(weights().q_diagonal().len(), 22);
    }
}
