//! Pure-matrix solvers for the algebraic Riccati equations of LQR design.
//!
//! * CARE: Newton iteration for the matrix sign function of the Hamiltonian with
//!   determinant scaling, then Newton (defect-correction) refinement steps whose
//!   Lyapunov equations are solved by a complex-Schur Bartels–Stewart method.
//! * DARE: structure-preserving doubling algorithm (SDA), then Newton (Hewer)
//!   refinement steps whose Stein equations are solved the same way.
//!
//! Before iterating, both solvers validate the data and run PBH rank tests for
//! stabilizability of `(A, B)` and detectability of `(A, Q^{1/2})`.

//!
//! One concept per file: `care`, `dare`, the checks both run first (`checks`) and the
//! Schur machinery they share (`schur`); the small dense helpers stay here.

mod care;
mod checks;
mod dare;
mod schur;
#[cfg(test)]
mod tests;

pub use care::{care_relative_residual, solve_care};
pub use dare::{dare_relative_residual, solve_dare};
pub use schur::{eigenvalues, spectral_radius};

use checks::{decomposition_failed, Domain};
use schur::complex_schur;

#[allow(unused_imports)]
use nalgebra::{Cholesky, Complex, DMatrix, Dyn, Schur, SymmetricEigen, SVD};

type CMat = DMatrix<Complex<f64>>;

const EPS: f64 = f64::EPSILON;

const SIGN_MAX_ITER: usize = 100;

const SDA_MAX_ITER: usize = 100;

/// At most this many Newton refinement steps after the sign function / SDA.
const MAX_REFINE: usize = 3;

/// Refinement stops once the relative residual is below `REFINE_FLOOR·n·eps`:
/// each term of the residual carries rounding errors of order `n·eps`, so below
/// that level a Newton step cannot improve it.
const REFINE_FLOOR: f64 = 10.0;

/// A final relative residual above this is reported as non-convergence: the
/// result would not be a solution in any useful sense (`sqrt(eps)`-ish accuracy).
const ACCEPT_RESIDUAL: f64 = 1e-8;

/// Relative rank tolerance of the PBH test, `sqrt(eps)`. The eigenvalue `λ` is only
/// known to within `|δλ| ≈ κ(λ)·eps·‖A‖` (about `sqrt(eps)·‖A‖` for a defective
/// 2×2 Jordan block), and at a truly uncontrollable mode
/// `σ_min([A − λ̂I, B]) ≤ |δλ|`, so the tolerance must exceed that level. For a
/// controllable mode `σ_min` is the distance to uncontrollability at that mode;
/// if it is below `sqrt(eps)·‖[A − λI, B]‖`, the Riccati solution grows like
/// `1/dist²` ≳ `1/eps` and is numerically meaningless anyway.
const PBH_RTOL: f64 = 1.490_116_119_384_765_6e-8;

/// Relative tolerance for accepting `Q`, `R` as symmetric: matrices built as
/// `CᵀC` or by formulas carry rounding asymmetry of order `n·eps`; 1e-10 admits
/// that, but rejects genuinely non-symmetric data.
const SYM_RTOL: f64 = 1e-10;

/// Errors reported by the Riccati solvers.
#[derive(Debug, thiserror::Error)]
pub enum RiccatiError {
    /// `n = 0` or `m = 0`.
    #[error("empty problem: {matrix} has a zero dimension (need n >= 1 states and m >= 1 inputs)")]
    Empty {
        /// Which matrix.
        matrix: &'static str,
    },
    /// A matrix has the wrong shape.
    #[error(
        "dimension mismatch for {matrix}: expected {}x{}, got {}x{}",
        .expected.0, .expected.1, .actual.0, .actual.1
    )]
    DimensionMismatch {
        /// Which matrix.
        matrix: &'static str,
        /// The shape it must have (rows, columns).
        expected: (usize, usize),
        /// Its shape (rows, columns).
        actual: (usize, usize),
    },
    /// A NaN or infinite entry.
    #[error("non-finite entry in {matrix} at (row {row}, col {col})")]
    NonFinite {
        /// Which matrix.
        matrix: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// `Q` or `R` is not symmetric.
    #[error("{matrix} is not symmetric (max |M[i,j] - M[j,i]| = {max_asymmetry:e})")]
    NotSymmetric {
        /// Which matrix.
        matrix: &'static str,
        /// Largest |M_ij − M_ji|.
        max_asymmetry: f64,
    },
    /// `Q` has a negative eigenvalue.
    #[error("{matrix} is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveSemidefinite {
        /// Which matrix.
        matrix: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// `R` is not (numerically) positive definite.
    #[error("{matrix} is not positive definite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveDefinite {
        /// Which matrix.
        matrix: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// PBH test: `rank [A − λI, B] < n` for an eigenvalue that is not strictly stable.
    #[error("(A, B) is not stabilizable: PBH rank test fails at eigenvalue {re} + {im}i")]
    NotStabilizable {
        /// Real part of the eigenvalue.
        re: f64,
        /// Imaginary part of the eigenvalue.
        im: f64,
    },
    /// PBH test: `rank [A − λI; Q^{1/2}] < n` for an eigenvalue that is not strictly stable.
    #[error("(A, Q^(1/2)) is not detectable: PBH rank test fails at eigenvalue {re} + {im}i")]
    NotDetectable {
        /// Real part of the eigenvalue.
        re: f64,
        /// Imaginary part of the eigenvalue.
        im: f64,
    },
    /// The iteration did not reach its tolerance.
    #[error(
        "{algorithm} did not converge after {iterations} iterations (last relative residual {residual:e})"
    )]
    NotConverged {
        /// Which algorithm.
        algorithm: &'static str,
        /// Iterations run.
        iterations: usize,
        /// The last relative residual.
        residual: f64,
    },
    /// A singular matrix, overflow, or failed decomposition inside the algorithm.
    #[error("{algorithm} broke down at iteration {iteration}: {reason}")]
    Breakdown {
        /// Which algorithm.
        algorithm: &'static str,
        /// The iteration it failed at.
        iteration: usize,
        /// What failed.
        reason: &'static str,
    },
}

/// Stabilizing solution of a Riccati equation.
#[derive(Debug, Clone)]
pub struct RiccatiSolution {
    /// Symmetric positive semidefinite stabilizing solution.
    pub p: DMatrix<f64>,
    /// Optimal state-feedback gain, `u = −K x`.
    pub k: DMatrix<f64>,
    /// Relative residual as computed by [`care_relative_residual`] / [`dare_relative_residual`].
    pub relative_residual: f64,
    /// Sign-function (CARE) or doubling (DARE) iterations plus accepted Newton refinement steps.
    pub iterations: usize,
}

/// Frobenius norm without under/overflow (nalgebra's `norm()` squares entries
/// directly, so entries ~1e-200 give 0 and ~1e200 give ∞).
fn fro_norm(m: &DMatrix<f64>) -> f64 {
    let amax = m.amax();
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    amax * m.iter().map(|v| (v / amax).powi(2)).sum::<f64>().sqrt()
}

/// Power of two `c` with `x / c ∈ [0.5, 1)`, or 1 if `x` is zero or not finite.
fn pow2_scale(x: f64) -> f64 {
    if x > 0.0 && x.is_finite() {
        let c = 2f64.powi(x.log2().floor() as i32 + 1);
        if c.is_finite() && c > 0.0 {
            return c;
        }
    }
    1.0
}

fn iter_cap(n: usize) -> usize {
    1000 * n.max(10)
}

fn sym_in_place(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for j in 0..n {
        for i in 0..j {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

/// In-place inverse by Gauss–Jordan elimination with partial pivoting
/// (n³ flops, no allocation). Returns `ln |det a|`, or `None` if singular/overflow.
fn invert_in_place(a: &mut DMatrix<f64>, piv: &mut [usize], f: &mut [f64]) -> Option<f64> {
    let n = a.nrows();
    let d = a.as_mut_slice();
    let mut logdet = 0.0;
    for k in 0..n {
        let mut p = k;
        let mut best = 0.0f64;
        for (i, v) in d[k * n + k..(k + 1) * n].iter().enumerate() {
            if v.abs() > best {
                best = v.abs();
                p = k + i;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return None;
        }
        piv[k] = p;
        if p != k {
            for j in 0..n {
                d.swap(j * n + k, j * n + p);
            }
        }
        logdet += best.ln();
        let inv = 1.0 / d[k * n + k];
        d[k * n + k] = 1.0;
        for j in 0..n {
            d[j * n + k] *= inv;
        }
        // Multipliers of column k; then eliminate column k from every other row.
        f.copy_from_slice(&d[k * n..(k + 1) * n]);
        f[k] = 0.0;
        for (i, v) in d[k * n..(k + 1) * n].iter_mut().enumerate() {
            if i != k {
                *v = 0.0;
            }
        }
        for j in 0..n {
            let r = d[j * n + k];
            if r != 0.0 {
                for (x, fi) in d[j * n..(j + 1) * n].iter_mut().zip(f.iter()) {
                    *x -= fi * r;
                }
            }
        }
    }
    // Undo the row interchanges by swapping columns in reverse order.
    for k in (0..n).rev() {
        let p = piv[k];
        if p != k {
            for i in 0..n {
                d.swap(k * n + i, p * n + i);
            }
        }
    }
    (logdet.is_finite() && d.iter().all(|v| v.is_finite())).then_some(logdet)
}

/// Final safety net: the returned K must make the closed loop strictly stable
/// (the residual alone cannot distinguish the stabilizing solution from others).
fn check_closed_loop(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    domain: Domain,
    algorithm: &'static str,
    iteration: usize,
) -> Result<(), RiccatiError> {
    let ac = a - b * k;
    let (_, t) = complex_schur(&ac).ok_or_else(|| decomposition_failed("Schur form of A − BK"))?;
    let stable = (0..ac.nrows()).all(|i| match domain {
        Domain::Continuous => t[(i, i)].re < 0.0,
        Domain::Discrete => t[(i, i)].norm() < 1.0,
    });
    if stable {
        Ok(())
    } else {
        Err(RiccatiError::Breakdown {
            algorithm,
            iteration,
            reason:
                "computed solution is not stabilizing (problem too ill-conditioned or badly scaled)",
        })
    }
}

// ---------------------------------------------------------------------------
// Residuals
// ---------------------------------------------------------------------------

fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 {
        num / den
    } else if num == 0.0 {
        0.0
    } else {
        f64::NAN
    }
}
