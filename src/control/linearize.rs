//! Linearization at an equilibrium, its zero-order-hold discretization, and controllability.
//!
//! ẋ ≈ A (x − x*) + B (F − F*), A = ∂f/∂x, B = ∂f/∂F at (x*, F*), exact by automatic
//! differentiation ([`crate::model::jacobian`]). A point that is not an equilibrium is refused:
//! a linearization there has a drift term the controller would not know about.

use crate::control::riccati::{uncontrollable_eigenvalues, RiccatiError};
use crate::model::jacobian::Jacobians;
use crate::model::{Model, ModelError};
use nalgebra::DMatrix;
use serde::Serialize;

/// Continuous-time linearization.
#[derive(Clone, Debug)]
pub struct Linearization {
    pub x_star: Vec<f64>,
    pub f_star: Vec<f64>,
    /// ∂f/∂x (nx × nx).
    pub a: DMatrix<f64>,
    /// ∂f/∂F (nx × nu).
    pub b: DMatrix<f64>,
    /// |f(x*, F*)|∞ at the point.
    pub residual: f64,
}

/// Zero-order-hold discretization: x_{k+1} − x* = A_d (x_k − x*) + B_d (F_k − F*).
#[derive(Clone, Debug)]
pub struct DiscreteLinearization {
    /// e^{A dt}
    pub a: DMatrix<f64>,
    /// ∫₀^dt e^{A s} ds B
    pub b: DMatrix<f64>,
    /// s
    pub dt: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    #[error("refusing to linearize at a point that is not an equilibrium: |f(x*, F*)| = {residual:.3e} on {channel} (tolerance {tolerance:.1e})")]
    NotAnEquilibrium {
        residual: f64,
        channel: String,
        tolerance: f64,
    },
    #[error("model evaluation failed: {0}")]
    Model(#[from] ModelError),
    #[error("the discretization step {0} s must be positive and finite")]
    BadStep(f64),
    #[error("the matrix exponential of A dt is not finite (dt = {0} s)")]
    Exponential(f64),
}

/// Equilibrium tolerance on |f(x*, F*)|∞: trims reach ~1e-12 (rounding of an O(10 m/s²)
/// balance); 1e-8 accepts them and refuses any real imbalance.
pub const EQUILIBRIUM_TOLERANCE: f64 = 1e-8;

/// Linearizes `model` at (x*, F*), refusing a non-equilibrium.
pub fn linearize(
    model: &Model,
    x_star: &[f64],
    f_star: &[f64],
) -> Result<Linearization, LinearizeError> {
    let mut jac = Jacobians::new(model);
    jac.evaluate(model, x_star, f_star)?;
    let (channel, residual) =
        jac.f
            .iter()
            .enumerate()
            .map(|(i, v)| (i, v.abs()))
            .fold(
                (0, 0.0f64),
                |best, cur| if cur.1 > best.1 { cur } else { best },
            );
    if residual > EQUILIBRIUM_TOLERANCE || !residual.is_finite() {
        return Err(LinearizeError::NotAnEquilibrium {
            residual,
            channel: format!("d{}/dt", model.layout().channel_name(channel)),
            tolerance: EQUILIBRIUM_TOLERANCE,
        });
    }
    Ok(Linearization {
        x_star: x_star.to_vec(),
        f_star: f_star.to_vec(),
        a: jac.a.clone(),
        b: jac.b.clone(),
        residual,
    })
}

/// ZOH discretization by one matrix exponential: exp([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]].
pub fn discretize(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> Result<DiscreteLinearization, LinearizeError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(LinearizeError::BadStep(dt));
    }
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = aug.exp();
    if e.iter().any(|v| !v.is_finite()) {
        return Err(LinearizeError::Exponential(dt));
    }
    Ok(DiscreteLinearization {
        a: e.view((0, 0), (n, n)).into_owned(),
        b: e.view((0, n), (n, m)).into_owned(),
        dt,
    })
}

/// Controllability of (A, B) by the PBH test at every eigenvalue of A.
#[derive(Clone, Debug, Serialize)]
pub struct Controllability {
    pub states: usize,
    /// n minus the number of uncontrollable modes (counting each conjugate pair twice).
    pub rank: usize,
    /// Uncontrollable eigenvalues as (re, im).
    pub uncontrollable_modes: Vec<(f64, f64)>,
}

impl Controllability {
    pub fn of(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Self, RiccatiError> {
        let modes = uncontrollable_eigenvalues(a, b)?;
        let lost: usize = modes
            .iter()
            .map(|l| if l.im.abs() > 0.0 { 2 } else { 1 })
            .sum();
        Ok(Self {
            states: a.nrows(),
            rank: a.nrows().saturating_sub(lost),
            uncontrollable_modes: modes.iter().map(|l| (l.re, l.im)).collect(),
        })
    }

    pub fn is_controllable(&self) -> bool {
        self.uncontrollable_modes.is_empty()
    }
}
