//! Linearization at an equilibrium, its zero-order-hold discretization, and controllability.
//!
//! ẋ ≈ A (x − x*) + B (F − F*), A = ∂f/∂x, B = ∂f/∂F at (x*, F*), exact by automatic
//! differentiation ([`crate::model::jacobian`]). A point that is not an equilibrium is refused:
//! a linearization there has a drift term the controller would not know about.

use crate::control::riccati::RiccatiError;
use crate::model::jacobian::Jacobians;
use crate::model::{Model, ModelError};
use nalgebra::DMatrix;
use serde::Serialize;

/// Continuous-time linearization.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// The equilibrium state x*.
    pub x_star: Vec<f64>,
    /// The equilibrium inputs F*.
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

/// Why a linearization or discretization failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    /// The residual |f(x*, F*)|∞ exceeds the equilibrium tolerance.
    #[error("refusing to linearize at a point that is not an equilibrium: |f(x*, F*)| = {residual:.3e} on {channel} (tolerance {tolerance:.1e})")]
    NotAnEquilibrium {
        /// The residual |f(x*, F*)|∞ at the point.
        residual: f64,
        /// The derivative channel where it is largest.
        channel: String,
        /// The tolerance it exceeds.
        tolerance: f64,
    },
    /// The model could not be evaluated at the point.
    #[error("model evaluation failed: {0}")]
    Model(#[from] ModelError),
    /// The discretization step (s) is not positive and finite.
    #[error("the discretization step {0} s must be positive and finite")]
    BadStep(f64),
    /// The matrix exponential of A dt has non-finite entries (dt in s).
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

/// Controllability of (A, B): the dimension of the controllable subspace
/// span[B, AB, A²B, …], grown one orthonormalized Krylov block at a time (a staircase
/// reduction, numerically sound where the plain Kalman matrix [B AB … A^{n−1}B] is not), and
/// the uncontrollable modes: the eigenvalues of A restricted to its orthogonal complement.
#[derive(Clone, Debug, Serialize)]
pub struct Controllability {
    /// State dimension n.
    pub states: usize,
    /// Dimension of the controllable subspace.
    pub rank: usize,
    /// Uncontrollable eigenvalues as (re, im).
    pub uncontrollable_modes: Vec<(f64, f64)>,
}

/// Relative rank tolerance of the staircase: 1e-9 of ‖[A B]‖. A truly uncontrollable
/// direction leaves rounding (~1e-16 relative) in the projections; a controllable one
/// of a well-posed vehicle model leaves ≳ 1e-6.
const RANK_RTOL: f64 = 1e-9;

impl Controllability {
    /// Controllability of (A, B); errors when B's rows do not match A or the SVD of the
    /// complement fails.
    pub fn of(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Self, RiccatiError> {
        let n = a.nrows();
        if a.ncols() != n || b.nrows() != n {
            return Err(RiccatiError::DimensionMismatch {
                matrix: "B",
                expected: (n, b.ncols()),
                actual: (b.nrows(), b.ncols()),
            });
        }
        let scale = a.amax().max(b.amax()).max(f64::MIN_POSITIVE);
        let tol = RANK_RTOL * scale * (n as f64).sqrt();
        let mut basis: Vec<nalgebra::DVector<f64>> = Vec::new();
        let mut block: Vec<nalgebra::DVector<f64>> =
            b.column_iter().map(|c| c.into_owned()).collect();
        while !block.is_empty() && basis.len() < n {
            let mut next = Vec::new();
            for mut v in block {
                // Two passes of Gram–Schmidt against the basis (re-orthogonalization).
                for _ in 0..2 {
                    for q in basis.iter().chain(next.iter()) {
                        let d = q.dot(&v);
                        v.axpy(-d, q, 1.0);
                    }
                }
                let norm = v.norm();
                if norm > tol {
                    next.push(v / norm);
                }
            }
            block = next.iter().map(|q| a * q).collect();
            basis.extend(next);
        }
        let rank = basis.len();
        let mut uncontrollable_modes = Vec::new();
        if rank < n {
            // Orthonormal complement from the SVD of the basis' projector.
            let mut p = DMatrix::<f64>::identity(n, n);
            for q in &basis {
                p -= q * q.transpose();
            }
            let svd = p.svd(true, false);
            let u = svd.u.ok_or(RiccatiError::Breakdown {
                algorithm: "controllability staircase",
                iteration: 0,
                reason: "SVD of the uncontrollable projector failed",
            })?;
            let mut idx: Vec<usize> = (0..n).collect();
            idx.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
            let comp = DMatrix::from_fn(n, n - rank, |r, c| u[(r, idx[c])]);
            let restricted = comp.transpose() * a * &comp;
            uncontrollable_modes = restricted
                .complex_eigenvalues()
                .iter()
                .map(|l| (l.re, l.im))
                .collect();
        }
        Ok(Self {
            states: n,
            rank,
            uncontrollable_modes,
        })
    }

    /// Whether the controllable subspace is the whole state space (rank = n).
    pub fn is_controllable(&self) -> bool {
        self.rank == self.states
    }
}
