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
use crate::state::StateLayout;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Plain LQR or LQR with integral action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    Lqr,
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

/// Diagonal weights: `q` over [x − x*; z] (nx, plus ny for LQR-I), `r` over F − F* (nu).
#[derive(Clone, Debug, PartialEq)]
pub struct LqrWeights {
    pub q: Vec<f64>,
    pub r: Vec<f64>,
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
    pub a_c: DMatrix<f64>,
    pub b_c: DMatrix<f64>,
    pub a_d: DMatrix<f64>,
    pub b_d: DMatrix<f64>,
}

impl AugmentedSystems {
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
    pub kind: ControllerKind,
    pub domain: DesignDomain,
    pub continuous: Linearization,
    pub discrete: DiscreteLinearization,
    /// The outputs (indices into x) integrated by LQR-I ([`integrated_outputs`]).
    pub measured: Vec<usize>,
    /// nu × (nx [+ ny]): u = F* − K [x − x*; z].
    pub k: DMatrix<f64>,
    /// Eigenvalues (re, im) of the continuous closed loop Ā − B̄K (continuous designs only).
    pub closed_loop_continuous: Vec<(f64, f64)>,
    /// Eigenvalues (re, im) of the sampled closed loop Ā_d − B̄_d K (every design).
    pub closed_loop_discrete: Vec<(f64, f64)>,
    pub controllability_plain: Controllability,
    pub controllability_augmented: Controllability,
    /// Relative residual of the Riccati equation that gave K.
    pub riccati_residual: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    #[error(transparent)]
    Linearize(#[from] LinearizeError),
    #[error("the {system} system is not controllable (rank {rank} of {states}): uncontrollable mode(s) at {modes}")]
    Uncontrollable {
        system: &'static str,
        rank: usize,
        states: usize,
        modes: String,
    },
    #[error("weights: {0}")]
    Weights(String),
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
    let na = if kind == ControllerKind::LqrI {
        nx + ny
    } else {
        nx
    };
    if weights.q.len() != na || weights.r.len() != nu {
        return Err(DesignError::Weights(format!(
            "need {na} state weights and {nu} input weights, got {} and {}",
            weights.q.len(),
            weights.r.len()
        )));
    }
    if let Some(i) = weights.q.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(DesignError::Weights(format!(
            "state weight {i} = {} must be finite and ≥ 0",
            weights.q[i]
        )));
    }
    if let Some(i) = weights.r.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(DesignError::Weights(format!(
            "input weight {i} = {} must be finite and > 0",
            weights.r[i]
        )));
    }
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
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&weights.q));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&weights.r));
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
