//! Small dense quadratic programmes with equality constraints and box limits,
//!
//! minimise ½ xᵀ diag(h) x + fᵀ x  subject to  E x = e,  lower ≤ x ≤ upper,
//!
//! solved by `clarabel` (an interior-point solver in pure Rust). This is the one place the
//! harness calls it: rotor allocation under thrust limits (trim with more rotors than the
//! wrench needs, the attainable-wrench checks of a rotor layout, and the controller's
//! prioritised saturation when the warm-started [`crate::math::active_set`] solver, which
//! answers there first, does not settle) is a programme of this form with at most a few tens
//! of variables.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::DMatrix;

/// One programme; every slice has the number of variables as its length except `eq_rhs`
/// (one entry per row of `eq_matrix`). Infinite bounds are left out.
#[derive(Clone, Copy, Debug)]
pub struct BoxQp<'a> {
    /// The diagonal of the (positive semi-definite) Hessian.
    pub hessian_diagonal: &'a [f64],
    /// The linear term f.
    pub linear: &'a [f64],
    /// E: one row per equality constraint (it may have no rows).
    pub eq_matrix: &'a DMatrix<f64>,
    /// e.
    pub eq_rhs: &'a [f64],
    /// Lower bound of each variable (may be −∞).
    pub lower: &'a [f64],
    /// Upper bound of each variable (may be +∞).
    pub upper: &'a [f64],
}

/// Why a programme has no solution.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum QpError {
    /// No point satisfies the equalities inside the box.
    #[error("no point satisfies the constraints within the limits")]
    Infeasible,
    /// The dimensions do not match (a programming error reported, not a panic).
    #[error("programme dimensions do not match: {0}")]
    Dimension(String),
    /// The solver stopped without a solution.
    #[error("the quadratic programme solver stopped: {0}")]
    Solver(String),
}

/// The minimiser of `qp`.
///
/// ```
/// use muav_validate::math::qp::{solve, BoxQp};
/// use nalgebra::DMatrix;
/// // Least ½|x|² with x₀ + x₁ = 2, x₀ ≤ 0.5: x = (0.5, 1.5).
/// let e = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
/// let x = solve(&BoxQp {
///     hessian_diagonal: &[1.0, 1.0],
///     linear: &[0.0, 0.0],
///     eq_matrix: &e,
///     eq_rhs: &[2.0],
///     lower: &[f64::NEG_INFINITY; 2],
///     upper: &[0.5, f64::INFINITY],
/// })
/// .unwrap();
/// assert!((x[0] - 0.5).abs() < 1e-7 && (x[1] - 1.5).abs() < 1e-7);
/// ```
pub fn solve(qp: &BoxQp) -> Result<Vec<f64>, QpError> {
    let n = qp.linear.len();
    let dims = [qp.hessian_diagonal.len(), qp.lower.len(), qp.upper.len()];
    if dims.iter().any(|&d| d != n) || qp.eq_matrix.ncols() != n {
        return Err(QpError::Dimension(format!(
            "{n} variables, Hessian {}, bounds {} and {}, E with {} columns",
            dims[0],
            dims[1],
            dims[2],
            qp.eq_matrix.ncols()
        )));
    }
    if qp.eq_matrix.nrows() != qp.eq_rhs.len() {
        return Err(QpError::Dimension(format!(
            "E has {} rows, e {} entries",
            qp.eq_matrix.nrows(),
            qp.eq_rhs.len()
        )));
    }
    if qp.lower.iter().zip(qp.upper).any(|(l, u)| l > u) {
        return Err(QpError::Infeasible);
    }
    // Clarabel's form: A x + s = b with s in the cones: the equalities in the zero cone, then
    // x_i ≤ u_i and −x_i ≤ −l_i in the nonnegative cone.
    let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
    let mut b = Vec::new();
    for r in 0..qp.eq_matrix.nrows() {
        for c in 0..n {
            let v = qp.eq_matrix[(r, c)];
            if v != 0.0 {
                triplets.push((b.len(), c, v));
            }
        }
        b.push(qp.eq_rhs[r]);
    }
    let n_eq = b.len();
    for c in 0..n {
        if qp.upper[c].is_finite() {
            triplets.push((b.len(), c, 1.0));
            b.push(qp.upper[c]);
        }
        if qp.lower[c].is_finite() {
            triplets.push((b.len(), c, -1.0));
            b.push(-qp.lower[c]);
        }
    }
    let (rows, (cols, vals)): (Vec<usize>, (Vec<usize>, Vec<f64>)) =
        triplets.into_iter().map(|(r, c, v)| (r, (c, v))).unzip();
    let a = CscMatrix::new_from_triplets(b.len(), n, rows, cols, vals);
    let diagonal: Vec<usize> = (0..n).collect();
    let p = CscMatrix::new_from_triplets(
        n,
        n,
        diagonal.clone(),
        diagonal,
        qp.hessian_diagonal.to_vec(),
    );
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if n_eq > 0 {
        cones.push(ZeroConeT(n_eq));
    }
    if b.len() > n_eq {
        cones.push(NonnegativeConeT(b.len() - n_eq));
    }
    let settings = DefaultSettings {
        verbose: false,
        // Tighter than the defaults (1e-8): trims are checked to 1e-9 relative afterwards.
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, qp.linear, &a, &b, &cones, settings)
        .map_err(|e| QpError::Solver(e.to_string()))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(QpError::Infeasible)
        }
        other => Err(QpError::Solver(format!("{other:?}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn qp<'a>(
        h: &'a [f64],
        f: &'a [f64],
        e: &'a DMatrix<f64>,
        rhs: &'a [f64],
        lo: &'a [f64],
        hi: &'a [f64],
    ) -> BoxQp<'a> {
        BoxQp {
            hessian_diagonal: h,
            linear: f,
            eq_matrix: e,
            eq_rhs: rhs,
            lower: lo,
            upper: hi,
        }
    }

    #[test]
    fn a_linear_programme_reaches_its_vertex() {
        // max x₀ + x₁ in the unit box with x₀ − x₁ = 0.5: (1, 0.5).
        let e = DMatrix::from_row_slice(1, 2, &[1.0, -1.0]);
        let x = solve(&qp(
            &[0.0, 0.0],
            &[-1.0, -1.0],
            &e,
            &[0.5],
            &[0.0, 0.0],
            &[1.0, 1.0],
        ))
        .unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-8 && (x[1] - 0.5).abs() < 1e-8,
            "{x:?}"
        );
    }

    #[test]
    fn infeasible_and_malformed_programmes_are_errors() {
        let e = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let infeasible = qp(&[1.0; 2], &[0.0; 2], &e, &[3.0], &[0.0; 2], &[1.0; 2]);
        assert_eq!(solve(&infeasible), Err(QpError::Infeasible));
        let short = qp(&[1.0], &[0.0; 2], &e, &[3.0], &[0.0; 2], &[1.0; 2]);
        assert!(matches!(solve(&short), Err(QpError::Dimension(_))));
        let crossed = qp(&[1.0; 2], &[0.0; 2], &e, &[1.0], &[1.0; 2], &[0.0; 2]);
        assert_eq!(solve(&crossed), Err(QpError::Infeasible));
    }
}
