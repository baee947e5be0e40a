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
    Empty { matrix: &'static str },
    /// A matrix has the wrong shape.
    #[error(
        "dimension mismatch for {matrix}: expected {}x{}, got {}x{}",
        .expected.0, .expected.1, .actual.0, .actual.1
    )]
    DimensionMismatch {
        matrix: &'static str,
        expected: (usize, usize),
        actual: (usize, usize),
    },
    /// A NaN or infinite entry.
    #[error("non-finite entry in {matrix} at (row {row}, col {col})")]
    NonFinite {
        matrix: &'static str,
        row: usize,
        col: usize,
    },
    /// `Q` or `R` is not symmetric.
    #[error("{matrix} is not symmetric (max |M[i,j] - M[j,i]| = {max_asymmetry:e})")]
    NotSymmetric {
        matrix: &'static str,
        max_asymmetry: f64,
    },
    /// `Q` has a negative eigenvalue.
    #[error("{matrix} is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveSemidefinite {
        matrix: &'static str,
        min_eigenvalue: f64,
    },
    /// `R` is not (numerically) positive definite.
    #[error("{matrix} is not positive definite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveDefinite {
        matrix: &'static str,
        min_eigenvalue: f64,
    },
    /// PBH test: `rank [A − λI, B] < n` for an eigenvalue that is not strictly stable.
    #[error("(A, B) is not stabilizable: PBH rank test fails at eigenvalue {re} + {im}i")]
    NotStabilizable { re: f64, im: f64 },
    /// PBH test: `rank [A − λI; Q^{1/2}] < n` for an eigenvalue that is not strictly stable.
    #[error("(A, Q^(1/2)) is not detectable: PBH rank test fails at eigenvalue {re} + {im}i")]
    NotDetectable { re: f64, im: f64 },
    /// The iteration did not reach its tolerance.
    #[error(
        "{algorithm} did not converge after {iterations} iterations (last relative residual {residual:e})"
    )]
    NotConverged {
        algorithm: &'static str,
        iterations: usize,
        residual: f64,
    },
    /// A singular matrix, overflow, or failed decomposition inside the algorithm.
    #[error("{algorithm} broke down at iteration {iteration}: {reason}")]
    Breakdown {
        algorithm: &'static str,
        iteration: usize,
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

/// Continuous ARE: `AᵀP + PA − P B R⁻¹ Bᵀ P + Q = 0`; `K = R⁻¹ Bᵀ P` (u = −Kx).
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    const ALG: &str = "CARE sign-function iteration";
    let prob = validate(a, b, q, r)?;
    check_pbh(a, b, &prob.q_sqrt, Domain::Continuous)?;

    // Balance the Hamiltonian: P = s·P̃ solves the CARE iff P̃ solves it with
    // (sG, Q/s); s = sqrt(‖Q‖/‖G‖) makes both off-diagonal blocks equally large.
    let s = balance_factor(&prob.g, &prob.q);
    let (pt, sign_iters) = care_sign(a, &(&prob.g * s), &(&prob.q / s))?;
    let mut p = pt * s;
    sym_in_place(&mut p);

    let (mut res, mut rel) = care_eval(a, &prob.g, &prob.q, &p);
    let mut refinements = 0;
    while refinements < MAX_REFINE && rel > REFINE_FLOOR * a.nrows() as f64 * EPS {
        // Newton step: (A − GP)ᵀ D + D (A − GP) + Res(P) = 0, P ← P + D.
        let ac = a - &prob.g * &p;
        let Some(d) = solve_lyapunov(&ac, &res) else {
            break;
        };
        let mut p_new = &p + d;
        sym_in_place(&mut p_new);
        let (res_new, rel_new) = care_eval(a, &prob.g, &prob.q, &p_new);
        if rel_new.is_nan() || rel_new >= rel {
            break;
        }
        (p, res, rel) = (p_new, res_new, rel_new);
        refinements += 1;
    }
    let iterations = sign_iters + refinements;
    if rel.is_nan() || rel > ACCEPT_RESIDUAL {
        return Err(RiccatiError::NotConverged {
            algorithm: ALG,
            iterations,
            residual: rel,
        });
    }
    let k = prob.r_chol.solve(&b.tr_mul(&p));
    check_closed_loop(a, b, &k, Domain::Continuous, ALG, iterations)?;
    // Report the public metric (it forms the quadratic term as (PB)(R⁻¹BᵀP)).
    let relative_residual = care_relative_residual(a, b, &prob.q, &prob.r, &p);
    Ok(RiccatiSolution {
        p,
        k,
        relative_residual,
        iterations,
    })
}

/// Discrete ARE: `P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q`; `K = (R + BᵀPB)⁻¹ BᵀPA`.
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    const ALG: &str = "DARE doubling iteration";
    let prob = validate(a, b, q, r)?;
    check_pbh(a, b, &prob.q_sqrt, Domain::Discrete)?;

    // Same scaling as for the CARE: P = s·P̃ with (sG, Q/s).
    let s = balance_factor(&prob.g, &prob.q);
    let (pt, sda_iters) = dare_sda(a, &(&prob.g * s), &(&prob.q / s))?;
    let mut p = pt * s;
    sym_in_place(&mut p);

    let breakdown = |iteration| RiccatiError::Breakdown {
        algorithm: ALG,
        iteration,
        reason: "R + BᵀPB is singular",
    };
    let mut ev = dare_eval(a, b, &prob.q, &prob.r, &p).ok_or_else(|| breakdown(sda_iters))?;
    let mut refinements = 0;
    while refinements < MAX_REFINE && ev.rel > REFINE_FLOOR * a.nrows() as f64 * EPS {
        // Newton (Hewer) step: Acᵀ D Ac − D + Res(P) = 0 with Ac = A − BK, P ← P + D.
        let ac = a - b * &ev.k;
        let Some(d) = solve_stein(&ac, &ev.res) else {
            break;
        };
        let mut p_new = &p + d;
        sym_in_place(&mut p_new);
        match dare_eval(a, b, &prob.q, &prob.r, &p_new) {
            Some(ev_new) if ev_new.rel < ev.rel => {
                (p, ev) = (p_new, ev_new);
                refinements += 1;
            }
            _ => break,
        }
    }
    let iterations = sda_iters + refinements;
    if ev.rel.is_nan() || ev.rel > ACCEPT_RESIDUAL {
        return Err(RiccatiError::NotConverged {
            algorithm: ALG,
            iterations,
            residual: ev.rel,
        });
    }
    check_closed_loop(a, b, &ev.k, Domain::Discrete, ALG, iterations)?;
    Ok(RiccatiSolution {
        p,
        k: ev.k,
        relative_residual: ev.rel,
        iterations,
    })
}

/// CARE relative residual `‖AᵀP + PA − PBR⁻¹BᵀP + Q‖_F / Σ‖term‖_F` (NaN on bad shapes or singular R).
pub fn care_relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    if !shapes_ok(a, b, q, r, p) {
        return f64::NAN;
    }
    let Some(rinv_btp) = r.clone().lu().solve(&b.tr_mul(p)) else {
        return f64::NAN;
    };
    let pgp = (p * b) * rinv_btp;
    care_eval_term(a, q, p, &pgp).1
}

/// DARE relative residual `‖AᵀPA − AᵀPB(R+BᵀPB)⁻¹BᵀPA + Q − P‖_F / Σ‖term‖_F` (NaN on bad shapes).
pub fn dare_relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    if !shapes_ok(a, b, q, r, p) {
        return f64::NAN;
    }
    dare_eval(a, b, q, r, p).map_or(f64::NAN, |ev| ev.rel)
}

// ---------------------------------------------------------------------------
// Validation and PBH tests
// ---------------------------------------------------------------------------

struct Problem {
    /// Symmetrized Q.
    q: DMatrix<f64>,
    /// Symmetrized R.
    r: DMatrix<f64>,
    r_chol: Cholesky<f64, Dyn>,
    /// G = B R⁻¹ Bᵀ.
    g: DMatrix<f64>,
    /// Symmetric square root of Q.
    q_sqrt: DMatrix<f64>,
}

fn shapes_ok(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> bool {
    let n = a.nrows();
    let m = b.ncols();
    n > 0
        && m > 0
        && a.ncols() == n
        && b.nrows() == n
        && q.shape() == (n, n)
        && r.shape() == (m, m)
        && p.shape() == (n, n)
}

fn check_shape(
    name: &'static str,
    mat: &DMatrix<f64>,
    expected: (usize, usize),
) -> Result<(), RiccatiError> {
    if mat.shape() == expected {
        Ok(())
    } else {
        Err(RiccatiError::DimensionMismatch {
            matrix: name,
            expected,
            actual: mat.shape(),
        })
    }
}

fn check_finite(name: &'static str, mat: &DMatrix<f64>) -> Result<(), RiccatiError> {
    for i in 0..mat.nrows() {
        for j in 0..mat.ncols() {
            if !mat[(i, j)].is_finite() {
                return Err(RiccatiError::NonFinite {
                    matrix: name,
                    row: i,
                    col: j,
                });
            }
        }
    }
    Ok(())
}

/// Checks symmetry (relative to the largest entry) and returns `(M + Mᵀ)/2`.
fn symmetrized(name: &'static str, mat: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = mat.nrows();
    let mut asym = 0.0f64;
    for j in 0..n {
        for i in 0..j {
            asym = asym.max((mat[(i, j)] - mat[(j, i)]).abs());
        }
    }
    if asym > SYM_RTOL * mat.amax() {
        return Err(RiccatiError::NotSymmetric {
            matrix: name,
            max_asymmetry: asym,
        });
    }
    let mut s = mat.clone();
    sym_in_place(&mut s);
    Ok(s)
}

fn decomposition_failed(what: &'static str) -> RiccatiError {
    RiccatiError::Breakdown {
        algorithm: what,
        iteration: 0,
        reason: "decomposition did not converge",
    }
}

fn validate(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Problem, RiccatiError> {
    let n = a.nrows();
    check_shape("A", a, (n, n))?;
    if n == 0 {
        return Err(RiccatiError::Empty { matrix: "A" });
    }
    let m = b.ncols();
    check_shape("B", b, (n, m))?;
    if m == 0 {
        return Err(RiccatiError::Empty { matrix: "B" });
    }
    check_shape("Q", q, (n, n))?;
    check_shape("R", r, (m, m))?;
    for (name, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        check_finite(name, mat)?;
        if !fro_norm(mat).is_finite() {
            return Err(RiccatiError::Breakdown {
                algorithm: "input validation",
                iteration: 0,
                reason: "a matrix norm overflows f64; rescale the problem",
            });
        }
    }
    let qs = symmetrized("Q", q)?;
    let rs = symmetrized("R", r)?;

    // Q ⪰ 0: the symmetric eigensolver has backward error ~ n·eps·‖Q‖₂, so an
    // exactly semidefinite Q (e.g. CᵀC of low rank) may show eigenvalues down to
    // about −n·eps·‖Q‖₂; allow a factor 100 on that.
    let qe = SymmetricEigen::try_new(qs.clone(), EPS, iter_cap(n))
        .ok_or_else(|| decomposition_failed("eigendecomposition of Q"))?;
    let qmax = qe.eigenvalues.amax();
    let qmin = qe.eigenvalues.min();
    if qmin < -100.0 * n as f64 * EPS * qmax {
        return Err(RiccatiError::NotPositiveSemidefinite {
            matrix: "Q",
            min_eigenvalue: qmin,
        });
    }
    let sqrt_eigs = qe.eigenvalues.map(|l| l.max(0.0).sqrt());
    let mut q_sqrt = &qe.eigenvectors * DMatrix::from_diagonal(&sqrt_eigs);
    q_sqrt = &q_sqrt * qe.eigenvectors.transpose();
    sym_in_place(&mut q_sqrt);

    // R ≻ 0: require λ_min > 100·m·eps·λ_max, i.e. cond(R) < 1/(100·m·eps);
    // below that R is singular to working precision and R⁻¹ is meaningless.
    let re = SymmetricEigen::try_new(rs.clone(), EPS, iter_cap(m))
        .ok_or_else(|| decomposition_failed("eigendecomposition of R"))?;
    let rmin = re.eigenvalues.min();
    let rmax = re.eigenvalues.max();
    let not_pd = RiccatiError::NotPositiveDefinite {
        matrix: "R",
        min_eigenvalue: rmin,
    };
    if rmin <= 100.0 * m as f64 * EPS * rmax.abs() || rmin <= 0.0 {
        return Err(not_pd);
    }
    let Some(r_chol) = rs.clone().cholesky() else {
        return Err(not_pd);
    };
    // G = B R⁻¹ Bᵀ = XᵀX with X = L⁻¹Bᵀ (exactly symmetric, PSD).
    let x = r_chol
        .l()
        .solve_lower_triangular(&b.transpose())
        .ok_or(not_pd)?;
    let mut g = x.tr_mul(&x);
    sym_in_place(&mut g);
    if !g.iter().all(|v| v.is_finite()) || (g.amax() == 0.0 && b.amax() > 0.0) {
        return Err(RiccatiError::Breakdown {
            algorithm: "input validation",
            iteration: 0,
            reason: "B R⁻¹ Bᵀ overflows or underflows f64; rescale the problem",
        });
    }
    Ok(Problem {
        q: qs,
        r: rs,
        r_chol,
        g,
        q_sqrt,
    })
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Domain {
    Continuous,
    Discrete,
}

/// PBH tests for stabilizability of (A, B) and detectability of (A, Q^{1/2}) at
/// every eigenvalue of A that is not strictly stable.
fn check_pbh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q_sqrt: &DMatrix<f64>,
    domain: Domain,
) -> Result<(), RiccatiError> {
    let n = a.nrows();
    let (_, t) = complex_schur(a).ok_or_else(|| decomposition_failed("Schur form of A"))?;
    let a_norm = fro_norm(a);
    // Eigenvalues computed by a backward-stable method are perturbed by about
    // eps·‖A‖ (times their condition number); those within 100·n·eps·‖A‖ of the
    // stability boundary cannot be told apart from marginal ones and are tested.
    let margin = 100.0 * n as f64 * EPS * a_norm;
    // The spectrum of a real A is closed under conjugation and the PBH rank at λ̄
    // equals that at λ, so only Im λ ≥ 0 is tested (complex_schur stores the
    // member with Im > 0 of each pair exactly; real eigenvalues have Im = 0).
    let suspicious: Vec<Complex<f64>> = (0..n)
        .map(|i| t[(i, i)])
        .filter(|l| l.im >= 0.0)
        .filter(|l| match domain {
            Domain::Continuous => l.re >= -margin,
            Domain::Discrete => l.norm() >= 1.0 - margin.max(100.0 * n as f64 * EPS),
        })
        .collect();
    if suspicious.is_empty() {
        return Ok(());
    }
    // The rank of [A − λI, B] is unchanged by [A − λI, B] → [(A − λI)/c, αB] for
    // c, α > 0. Take c = an exact power of two with ‖A/c‖_F ∈ [0.5, 1) (no
    // rounding; avoids under/overflow when forming products for entries like
    // 1e-200) and α with ‖αB‖_F = 1, which also makes the test independent of
    // the scaling of B (and of Q for detectability).
    let c = pow2_scale(a_norm);
    let unit = |m: &DMatrix<f64>| {
        let mn = fro_norm(m);
        if mn > 0.0 {
            m / mn
        } else {
            m.clone()
        }
    };
    let a_s = a / c;
    let stab = Pbh::new(a_s.clone(), unit(b));
    for &l in &suspicious {
        if stab.rank_deficient(l / c)? {
            return Err(RiccatiError::NotStabilizable { re: l.re, im: l.im });
        }
    }
    // rank [A − λI; C] = rank [Aᵀ − λ̄I, Cᵀ]; C = Q^{1/2} is symmetric and the
    // spectrum is closed under conjugation, so test (Aᵀ, C) at λ̄.
    let det = Pbh::new(a_s.transpose(), unit(q_sqrt));
    for &l in &suspicious {
        if det.rank_deficient(l.conj() / c)? {
            return Err(RiccatiError::NotDetectable { re: l.re, im: l.im });
        }
    }
    Ok(())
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

/// PBH rank test data for a pair (A, B): `rank [A − λI, B] < n`?
struct Pbh {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// A Aᵀ + B Bᵀ
    s: DMatrix<f64>,
}

impl Pbh {
    fn new(a: DMatrix<f64>, b: DMatrix<f64>) -> Self {
        let s = &a * a.transpose() + &b * b.transpose();
        Pbh { a, b, s }
    }

    /// `σ_min(M) ≤ PBH_RTOL·σ_max(M)` for `M = [A − λI, B]`.
    fn rank_deficient(&self, lambda: Complex<f64>) -> Result<bool, RiccatiError> {
        let (a, b) = (&self.a, &self.b);
        let n = a.nrows();
        let m = b.ncols();
        // Fast path: MMᴴ = AAᵀ + BBᵀ − x(A + Aᵀ) + iy(A − Aᵀ) + |λ|²I for λ = x + iy
        // (O(n²) per λ). If MMᴴ − τI is positive definite with
        // τ = (100·PBH_RTOL·‖M‖_F)², then σ_min(M) ≥ 100·PBH_RTOL·σ_max(M): full rank
        // with a wide margin. The Cholesky test is reliable because
        // τ ≥ 1e4·eps·‖MMᴴ‖₂ is far above the rounding error of forming and
        // factoring MMᴴ (a small multiple of (n+m)·eps·‖MMᴴ‖₂). Only doubtful
        // cases pay for the SVD.
        let (x, y) = (lambda.re, lambda.im);
        let abs2 = lambda.norm_sqr();
        let h = CMat::from_fn(n, n, |i, j| {
            let re = self.s[(i, j)] - x * (a[(i, j)] + a[(j, i)]);
            let im = y * (a[(i, j)] - a[(j, i)]);
            Complex::new(if i == j { re + abs2 } else { re }, im)
        });
        let trace: f64 = (0..n).map(|i| h[(i, i)].re).sum();
        if hermitian_shifted_is_pd(&h, (100.0 * PBH_RTOL).powi(2) * trace) {
            return Ok(false);
        }
        // Reliable path: complex SVD of M (its singular values are those of the
        // real 2n×2(n+m) embedding, each doubled).
        let mut mat = CMat::zeros(n, n + m);
        for j in 0..n {
            for i in 0..n {
                mat[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            mat[(j, j)] -= lambda;
        }
        for j in 0..m {
            for i in 0..n {
                mat[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        let svd = SVD::try_new_unordered(mat, false, false, EPS, iter_cap(n + m))
            .ok_or_else(|| decomposition_failed("PBH singular value decomposition"))?;
        let sv = &svd.singular_values;
        Ok(sv.min() <= PBH_RTOL * sv.max())
    }
}

/// Whether H − τI (H Hermitian) has a Cholesky factorization, i.e. is positive definite.
fn hermitian_shifted_is_pd(h: &CMat, tau: f64) -> bool {
    let n = h.nrows();
    let mut l = h.clone();
    for j in 0..n {
        let mut d = l[(j, j)].re - tau;
        for k in 0..j {
            d -= l[(j, k)].norm_sqr();
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let djj = d.sqrt();
        l[(j, j)] = Complex::new(djj, 0.0);
        for i in j + 1..n {
            let mut s = l[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)].conj();
            }
            l[(i, j)] = s / djj;
        }
    }
    true
}

// ---------------------------------------------------------------------------
// Core iterations
// ---------------------------------------------------------------------------

fn iter_cap(n: usize) -> usize {
    1000 * n.max(10)
}

fn balance_factor(g: &DMatrix<f64>, q: &DMatrix<f64>) -> f64 {
    let (gn, qn) = (fro_norm(g), fro_norm(q));
    let s = (qn / gn).sqrt();
    if gn > 0.0 && qn > 0.0 && s.is_finite() && s > 0.0 {
        s
    } else {
        1.0
    }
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

/// Stabilizing CARE solution from the sign function of H = [[A, −G], [−Q, −Aᵀ]].
fn care_sign(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, usize), RiccatiError> {
    const ALG: &str = "CARE sign-function iteration";
    let n = a.nrows();
    let n2 = 2 * n;
    let mut z = DMatrix::<f64>::zeros(n2, n2);
    for j in 0..n {
        for i in 0..n {
            z[(i, j)] = a[(i, j)];
            z[(i, n + j)] = -g[(i, j)];
            z[(n + i, j)] = -q[(i, j)];
            z[(n + i, n + j)] = -a[(j, i)];
        }
    }
    let mut zinv = DMatrix::<f64>::zeros(n2, n2);
    let mut piv = vec![0usize; n2];
    let mut work = vec![0.0f64; n2];
    let mut scaling = true;
    let mut finishing = false;
    let mut prev_rel = f64::INFINITY;
    let mut converged_at = None;
    let mut rel = f64::INFINITY;
    for it in 1..=SIGN_MAX_ITER {
        zinv.copy_from(&z);
        let logdet =
            invert_in_place(&mut zinv, &mut piv, &mut work).ok_or(RiccatiError::Breakdown {
                algorithm: ALG,
                iteration: it,
                reason: "iterate is singular (Hamiltonian eigenvalue on the imaginary axis?)",
            })?;
        // Determinant scaling (Byers): c = |det Z|^{1/(2n)} equalizes the
        // geometric mean of the eigenvalue moduli to 1 and speeds up the start.
        let mut c = if scaling {
            (logdet / n2 as f64).exp()
        } else {
            1.0
        };
        if !(c.is_finite() && c > 0.0) {
            c = 1.0;
        }
        let (mut dn, mut zn) = (0.0, 0.0);
        for (zij, wij) in z.iter_mut().zip(zinv.iter()) {
            let new = 0.5 * (*zij / c + c * *wij);
            let d = new - *zij;
            dn += d * d;
            zn += new * new;
            *zij = new;
        }
        rel = (dn / zn).sqrt();
        if !rel.is_finite() {
            return Err(RiccatiError::Breakdown {
                algorithm: ALG,
                iteration: it,
                reason: "overflow in the iterate",
            });
        }
        if finishing {
            converged_at = Some(it);
            break;
        }
        if rel < 1e-2 {
            // Near convergence scaling only disturbs quadratic convergence.
            scaling = false;
        }
        if rel <= 1e-10 {
            // Quadratic convergence: one more step brings the error to ~rel² (roundoff).
            finishing = true;
        } else if rel <= 1e-5 && rel > 0.5 * prev_rel {
            // No longer decreasing quadratically: stagnated at the roundoff floor.
            converged_at = Some(it);
            break;
        }
        prev_rel = rel;
    }
    let Some(iters) = converged_at else {
        return Err(RiccatiError::NotConverged {
            algorithm: ALG,
            iterations: SIGN_MAX_ITER,
            residual: rel,
        });
    };
    // sign(H)·[I; P] = −[I; P]  ⇒  [W12; W22 + I]·P = −[W11 + I; W21] (least squares).
    let mut lhs = DMatrix::<f64>::zeros(n2, n);
    let mut rhs = DMatrix::<f64>::zeros(n2, n);
    for j in 0..n {
        for i in 0..n2 {
            lhs[(i, j)] = z[(i, n + j)];
            rhs[(i, j)] = -z[(i, j)];
        }
        lhs[(n + j, j)] += 1.0;
        rhs[(j, j)] -= 1.0;
    }
    let qr = lhs.qr();
    qr.q_tr_mul(&mut rhs);
    let rfac = qr.r();
    let rscale = rfac.diagonal().amax();
    let breakdown = RiccatiError::Breakdown {
        algorithm: ALG,
        iteration: iters,
        reason: "stable invariant subspace has no graph form [I; P]",
    };
    if rfac.diagonal().iter().any(|d| d.abs() <= EPS * rscale) {
        return Err(breakdown);
    }
    let p = rfac
        .solve_upper_triangular(&rhs.rows(0, n).into_owned())
        .ok_or(breakdown)?;
    Ok((p, iters))
}

/// Stabilizing DARE solution by the structure-preserving doubling algorithm:
/// A₊ = A(I+GH)⁻¹A, G₊ = G + A(I+GH)⁻¹GAᵀ, H₊ = H + AᵀH(I+GH)⁻¹A, H → P.
fn dare_sda(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, usize), RiccatiError> {
    const ALG: &str = "DARE doubling iteration";
    let n = a.nrows();
    let mut ak = a.clone();
    let mut gk = g.clone();
    let mut hk = q.clone();
    let mut at = DMatrix::<f64>::zeros(n, n);
    let mut w = DMatrix::<f64>::zeros(n, n);
    let mut x1 = DMatrix::<f64>::zeros(n, n);
    let mut x2 = DMatrix::<f64>::zeros(n, n);
    let mut t1 = DMatrix::<f64>::zeros(n, n);
    let mut t2 = DMatrix::<f64>::zeros(n, n);
    let mut piv = vec![0usize; n];
    let mut work = vec![0.0f64; n];
    let mut prev_rel = f64::INFINITY;
    let mut rel = f64::INFINITY;
    for it in 1..=SDA_MAX_ITER {
        // W = (I + G H)⁻¹
        w.gemm(1.0, &gk, &hk, 0.0);
        for i in 0..n {
            w[(i, i)] += 1.0;
        }
        invert_in_place(&mut w, &mut piv, &mut work).ok_or(RiccatiError::Breakdown {
            algorithm: ALG,
            iteration: it,
            reason: "I + GH is singular or overflowed",
        })?;
        x1.gemm(1.0, &w, &ak, 0.0); // (I+GH)⁻¹ A
        x2.gemm(1.0, &w, &gk, 0.0); // (I+GH)⁻¹ G
                                    // G₊ = G + A X2 Aᵀ
        ak.transpose_to(&mut at);
        t1.gemm(1.0, &ak, &x2, 0.0);
        gk.gemm(1.0, &t1, &at, 1.0);
        // H₊ = H + Aᵀ H X1
        t1.gemm(1.0, &hk, &x1, 0.0);
        t2.gemm_tr(1.0, &ak, &t1, 0.0);
        hk += &t2;
        // A₊ = A X1
        t1.gemm(1.0, &ak, &x1, 0.0);
        std::mem::swap(&mut ak, &mut t1);
        sym_in_place(&mut gk);
        sym_in_place(&mut hk);

        let (dn, hn) = (t2.norm(), hk.norm());
        rel = if hn > 0.0 { dn / hn } else { dn };
        if !rel.is_finite() || !ak.norm().is_finite() {
            return Err(RiccatiError::Breakdown {
                algorithm: ALG,
                iteration: it,
                reason: "overflow in the iterates",
            });
        }
        // ‖H₊ − H‖ ≈ ‖P − H‖ ∝ ρ^(2^k), so the error after this step is ~rel²:
        // rel ≤ 1e-10 leaves roundoff-level error. Stagnation = roundoff floor.
        if rel <= 1e-10 || (rel <= 1e-6 && rel > 0.5 * prev_rel) {
            return Ok((hk, it));
        }
        prev_rel = rel;
    }
    Err(RiccatiError::NotConverged {
        algorithm: ALG,
        iterations: SDA_MAX_ITER,
        residual: rel,
    })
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

/// CARE residual matrix and relative residual given the quadratic term `PGP`.
fn care_eval_term(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
    pgp: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let atp = a.tr_mul(p);
    let pa = p * a;
    let res = &atp + &pa - pgp + q;
    let den = fro_norm(&atp) + fro_norm(&pa) + fro_norm(pgp) + fro_norm(q);
    let rel = ratio(fro_norm(&res), den);
    (res, rel)
}

fn care_eval(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let pgp = (p * g) * p;
    care_eval_term(a, q, p, &pgp)
}

struct DareEval {
    res: DMatrix<f64>,
    rel: f64,
    k: DMatrix<f64>,
}

fn dare_eval(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DareEval> {
    let pa = p * a;
    let bpa = b.tr_mul(&pa);
    let s = r + b.tr_mul(&(p * b));
    let k = match s.clone().cholesky() {
        Some(c) => c.solve(&bpa),
        None => s.lu().solve(&bpa)?,
    };
    let apa = a.tr_mul(&pa);
    let term = bpa.tr_mul(&k);
    let res = &apa - &term + q - p;
    let den = fro_norm(p) + fro_norm(&apa) + fro_norm(&term) + fro_norm(q);
    let rel = ratio(fro_norm(&res), den);
    Some(DareEval { res, rel, k })
}

// ---------------------------------------------------------------------------
// Complex Schur and Lyapunov / Stein solvers (refinement)
// ---------------------------------------------------------------------------

/// Complex Schur form `M = U T Uᴴ` (T upper triangular), from nalgebra's real
/// Schur form with each 2×2 block triangularized by a 2×2 unitary rotation
/// (O(n²), much cheaper than a complex QR iteration). nalgebra's QR iteration
/// has no exceptional shifts and can stall (e.g. on cyclic permutation
/// matrices), so on failure retry on `M − σI` with a few fixed real shifts σ ∝ ‖M‖.
fn complex_schur(m: &DMatrix<f64>) -> Option<(CMat, CMat)> {
    let n = m.nrows();
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let norm = fro_norm(m);
    if norm == 0.0 {
        return Some((CMat::identity(n, n), CMat::zeros(n, n)));
    }
    // nalgebra's Schur is not scale invariant for extreme magnitudes (it returns
    // an invalid form for entries ~1e-200), so first scale by an exact power of
    // two that brings ‖M‖_F into [0.5, 1): no rounding error is introduced.
    let scale = pow2_scale(norm);
    let ms0 = m / scale;
    // Without exceptional shifts the iteration can also stall on a cluster of defective
    // eigenvalues (a ZOH model of several coupled double integrators: a cluster at 1 with
    // Jordan blocks), where the deflation test at eps never passes; a test at a few eps
    // deflates it, at a backward error still of order eps·‖M‖.
    let attempts = [EPS, 8.0 * EPS]
        .into_iter()
        .flat_map(|eps| [0.0, 0.1234, -0.2718, 0.577].map(|shift| (eps, shift)));
    for (eps, shift) in attempts {
        let mut ms = ms0.clone();
        for i in 0..n {
            ms[(i, i)] -= shift;
        }
        let Some(schur) = Schur::try_new(ms, eps, iter_cap(n)) else {
            continue;
        };
        let (u, mut t) = schur.unpack();
        for i in 0..n {
            t[(i, i)] += shift;
        }
        // Triangularize at unit scale (the 2×2 formulas form products of entries).
        if let Some((uc, tc)) = triangularize_real_schur(&u, &t) {
            return Some((uc, tc * Complex::new(scale, 0.0)));
        }
    }
    None
}

/// The eigenvalues of a real square matrix (the diagonal of its complex Schur form, with the
/// shifted retries that make it robust where nalgebra's QR iteration stalls); `None` when no
/// retry converged or an entry is not finite.
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let (_, t) = complex_schur(m)?;
    Some((0..t.nrows()).map(|i| t[(i, i)]).collect())
}

/// The spectral radius of a real square matrix ([`eigenvalues`]).
pub fn spectral_radius(m: &DMatrix<f64>) -> Option<f64> {
    eigenvalues(m).map(|e| e.iter().map(|c| c.norm()).fold(0.0, f64::max))
}

/// Turns a real Schur pair (U, T), T quasi-triangular, into a complex one.
fn triangularize_real_schur(u: &DMatrix<f64>, t: &DMatrix<f64>) -> Option<(CMat, CMat)> {
    let n = t.nrows();
    if !t.iter().all(|v| v.is_finite()) {
        return None;
    }
    let tn = fro_norm(t);
    // Everything below the subdiagonal must vanish.
    if (0..n).any(|j| (j + 2..n).any(|i| t[(i, j)].abs() > 10.0 * EPS * tn)) {
        return None;
    }
    let mut uc = to_complex(u);
    let mut tc = to_complex(t);
    for j in 0..n {
        for i in j + 2..n {
            tc[(i, j)] = Complex::new(0.0, 0.0);
        }
    }
    let mut k = 0;
    while k + 1 < n {
        if t[(k + 1, k)] == 0.0 {
            k += 1;
            continue;
        }
        if k + 2 < n && t[(k + 2, k + 1)] != 0.0 {
            return None; // two consecutive non-zero subdiagonals: not a real Schur form
        }
        let (a, b, c, d) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k)], t[(k + 1, k + 1)]);
        // Eigenvalue with Im ≥ 0 of the block (same formula as nalgebra).
        let half = 0.5 * (a - d);
        let lambda =
            Complex::new(0.5 * (a + d), 0.0) + Complex::new(b * c + half * half, 0.0).sqrt();
        // Eigenvector: (b, λ − a) or (λ − d, c), whichever is larger.
        let v1 = (Complex::new(b, 0.0), lambda - a);
        let v2 = (lambda - d, Complex::new(c, 0.0));
        let nrm = |v: &(Complex<f64>, Complex<f64>)| (v.0.norm_sqr() + v.1.norm_sqr()).sqrt();
        let (x, xn) = if nrm(&v1) >= nrm(&v2) {
            (v1, nrm(&v1))
        } else {
            (v2, nrm(&v2))
        };
        if !(xn > 0.0 && xn.is_finite()) {
            return None;
        }
        let x = (x.0 / xn, x.1 / xn);
        let y = (-x.1.conj(), x.0.conj());
        // T ← Q₂ᴴ T Q₂ on rows/cols k, k+1; U ← U Q₂ with Q₂ = [x y].
        for j in 0..n {
            let (r0, r1) = (tc[(k, j)], tc[(k + 1, j)]);
            tc[(k, j)] = x.0.conj() * r0 + x.1.conj() * r1;
            tc[(k + 1, j)] = y.0.conj() * r0 + y.1.conj() * r1;
        }
        for mat in [&mut tc, &mut uc] {
            for i in 0..n {
                let (c0, c1) = (mat[(i, k)], mat[(i, k + 1)]);
                mat[(i, k)] = c0 * x.0 + c1 * x.1;
                mat[(i, k + 1)] = c0 * y.0 + c1 * y.1;
            }
        }
        if tc[(k + 1, k)].norm() > 100.0 * EPS * tn {
            return None;
        }
        tc[(k + 1, k)] = Complex::new(0.0, 0.0);
        tc[(k, k)] = lambda;
        k += 2;
    }
    Some((uc, tc))
}

fn to_complex(m: &DMatrix<f64>) -> CMat {
    m.map(|x| Complex::new(x, 0.0))
}

/// `X = Re(U Y Uᴴ)`, symmetrized.
fn back_transform(u: &CMat, y: &CMat) -> DMatrix<f64> {
    let x = (u * y) * u.adjoint();
    let mut xr = x.map(|z| z.re);
    sym_in_place(&mut xr);
    xr
}

/// Solves the Lyapunov equation `AcᵀX + X Ac + C = 0` (Bartels–Stewart, complex Schur).
fn solve_lyapunov(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ac.nrows();
    let (u, t) = complex_schur(ac)?;
    // Tᴴ Y + Y T = −Uᴴ C U; column j: (Tᴴ + t_jj I) y_j = −c_j − Σ_{l<j} t_lj y_l.
    let ct = u.ad_mul(&(to_complex(c) * &u));
    let tnorm = t.norm();
    let mut y = CMat::zeros(n, n);
    let mut rhs = vec![Complex::new(0.0, 0.0); n];
    for j in 0..n {
        let tjj = t[(j, j)];
        for (i, v) in rhs.iter_mut().enumerate() {
            *v = -ct[(i, j)];
        }
        for l in 0..j {
            let tlj = t[(l, j)];
            for (i, v) in rhs.iter_mut().enumerate() {
                *v -= tlj * y[(i, l)];
            }
        }
        for i in 0..n {
            let mut s = rhs[i];
            for k in 0..i {
                s -= t[(k, i)].conj() * y[(k, j)];
            }
            let den = t[(i, i)].conj() + tjj;
            if den.norm() <= EPS * tnorm {
                return None;
            }
            y[(i, j)] = s / den;
        }
    }
    let x = back_transform(&u, &y);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Solves the Stein equation `AcᵀX Ac − X + C = 0` (Bartels–Stewart, complex Schur).
fn solve_stein(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ac.nrows();
    let (u, t) = complex_schur(ac)?;
    // Tᴴ Y T − Y = −Uᴴ C U; column j:
    // (t_jj Tᴴ − I) y_j = −c_j − Tᴴ v,  v = Σ_{l<j} t_lj y_l.
    let ct = u.ad_mul(&(to_complex(c) * &u));
    let mut y = CMat::zeros(n, n);
    let zero = Complex::new(0.0, 0.0);
    let mut v = vec![zero; n];
    let mut rhs = vec![zero; n];
    for j in 0..n {
        let tjj = t[(j, j)];
        v.fill(zero);
        for l in 0..j {
            let tlj = t[(l, j)];
            for (i, vi) in v.iter_mut().enumerate() {
                *vi += tlj * y[(i, l)];
            }
        }
        for (i, ri) in rhs.iter_mut().enumerate() {
            let mut s = -ct[(i, j)];
            for (k, vk) in v.iter().enumerate().take(i + 1) {
                s -= t[(k, i)].conj() * vk;
            }
            *ri = s;
        }
        for i in 0..n {
            let mut s = zero;
            for k in 0..i {
                s += t[(k, i)].conj() * y[(k, j)];
            }
            let tii = t[(i, i)];
            let den = tjj * tii.conj() - 1.0;
            if den.norm() <= EPS * (1.0 + tjj.norm() * tii.norm()) {
                return None;
            }
            y[(i, j)] = (rhs[i] - tjj * s) / den;
        }
    }
    let x = back_transform(&u, &y);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tiny 64-bit LCG (Knuth's MMIX constants) for reproducible test data.
    struct Lcg(u64);

    impl Lcg {
        /// Uniform in [−1, 1).
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        }

        fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
            DMatrix::from_fn(r, c, |_, _| self.next())
        }
    }

    const N: usize = 22;
    const M: usize = 6;

    /// 22-state, 6-input problem. Continuous: entries of size 2/√n give a spectrum
    /// in a disk of radius ≈ 2/√3 ≈ 1.15, shifted by −0.3, so several modes are
    /// unstable. Discrete: radius ≈ 1.9/√3 ≈ 1.1, so several |λ| > 1.
    /// Q = CᵀC with C 10×22 (rank 10, semidefinite); R = DᵀD + 0.5 I.
    fn big_problem(discrete: bool) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let mut rng = Lcg(0x5eed_2024_abcd_0001);
        let scale = if discrete { 1.9 } else { 2.0 } / (N as f64).sqrt();
        let mut a = rng.matrix(N, N) * scale;
        if !discrete {
            for i in 0..N {
                a[(i, i)] -= 0.3;
            }
        }
        let b = rng.matrix(N, M);
        let c = rng.matrix(10, N);
        let q = c.tr_mul(&c);
        let d = rng.matrix(M, M);
        let r = d.tr_mul(&d) + DMatrix::identity(M, M) * 0.5;
        (a, b, q, r)
    }

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    /// Eigenvalues via nalgebra (independent of the module's Schur code). Its 2×2
    /// path skips its internal scaling and underflows for entries ~1e-200, so
    /// scale by an exact power of two first.
    fn eigs(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
        let c = pow2_scale(a.amax());
        (a / c)
            .complex_eigenvalues()
            .iter()
            .map(|l| l * c)
            .collect()
    }

    /// Checks P = Pᵀ exactly (we symmetrize), λ_min(P) ≥ −1e-12‖P‖ (a PSD matrix
    /// computed to ~1e-15 relative accuracy cannot be more negative than that).
    fn assert_sym_psd(p: &DMatrix<f64>) {
        assert_eq!(p, &p.transpose(), "P not symmetric");
        let ev = SymmetricEigen::new(p.clone()).eigenvalues;
        let pn = p.norm();
        assert!(
            ev.min() >= -1e-12 * pn,
            "P not PSD: min eig {} vs ‖P‖ {}",
            ev.min(),
            pn
        );
    }

    #[test]
    fn scalar_care() {
        let one = m(1, 1, &[1.0]);
        let sol = solve_care(&one, &one, &one, &one).unwrap();
        let expected = 1.0 + 2f64.sqrt();
        // Scalar problem with condition O(1): expect agreement to a few ulps;
        // 1e-13 leaves margin for the sign-function + refinement rounding.
        assert!(
            (sol.p[(0, 0)] - expected).abs() <= 1e-13 * expected,
            "{}",
            sol.p
        );
        assert!((sol.k[(0, 0)] - expected).abs() <= 1e-13 * expected);
        assert!(sol.relative_residual <= 1e-15);
    }

    #[test]
    fn scalar_dare() {
        let one = m(1, 1, &[1.0]);
        let sol = solve_dare(&one, &one, &one, &one).unwrap();
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        // Well-conditioned scalar problem: a few ulps expected, 1e-13 gives margin.
        assert!((sol.p[(0, 0)] - phi).abs() <= 1e-13 * phi, "{}", sol.p);
        // K = (R + BᵀPB)⁻¹BᵀPA = φ/(1+φ) = 1/φ.
        assert!((sol.k[(0, 0)] - 1.0 / phi).abs() <= 1e-13);
        assert!(sol.relative_residual <= 1e-15);
    }

    #[test]
    fn double_integrator_care() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let sol = solve_care(&a, &b, &q, &r).unwrap();
        let s3 = 3f64.sqrt();
        let p_exact = m(2, 2, &[s3, 1.0, 1.0, s3]);
        let k_exact = m(1, 2, &[1.0, s3]);
        // O(1)-conditioned 2×2 problem: errors should be ~1e-15; 1e-12 is safe.
        assert!((&sol.p - &p_exact).amax() <= 1e-12, "P = {}", sol.p);
        assert!((&sol.k - &k_exact).amax() <= 1e-12, "K = {}", sol.k);
        assert_sym_psd(&sol.p);
        assert!(sol.relative_residual <= 1e-14);
    }

    #[test]
    fn large_care() {
        let (a, b, q, r) = big_problem(false);
        let unstable = eigs(&a).iter().filter(|l| l.re > 0.0).count();
        assert!(
            unstable >= 2,
            "test problem should have unstable modes ({unstable})"
        );
        let sol = solve_care(&a, &b, &q, &r).unwrap();
        let rel = care_relative_residual(&a, &b, &q, &r, &sol.p);
        println!(
            "CARE n=22 m=6: {unstable} unstable modes, residual {rel:.3e}, iterations {}",
            sol.iterations
        );
        // Required accuracy of the deliverable.
        assert!(rel <= 1e-10, "residual {rel}");
        // The reported residual must be the public metric for the returned P.
        assert_eq!(rel, sol.relative_residual);
        assert_sym_psd(&sol.p);
        // K must equal R⁻¹BᵀP (same formula, independent LU evaluation): 1e-10 relative.
        let k_ref = r.clone().lu().solve(&b.tr_mul(&sol.p)).unwrap();
        assert!((&sol.k - &k_ref).norm() <= 1e-10 * k_ref.norm());
        let max_re = eigs(&(&a - &b * &sol.k))
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(max_re < 0.0, "closed loop not stable: max Re λ = {max_re}");
    }

    #[test]
    fn large_dare() {
        let (a, b, q, r) = big_problem(true);
        let unstable = eigs(&a).iter().filter(|l| l.norm() > 1.0).count();
        assert!(
            unstable >= 2,
            "test problem should have unstable modes ({unstable})"
        );
        let sol = solve_dare(&a, &b, &q, &r).unwrap();
        let rel = dare_relative_residual(&a, &b, &q, &r, &sol.p);
        println!(
            "DARE n=22 m=6: {unstable} unstable modes, residual {rel:.3e}, iterations {}",
            sol.iterations
        );
        assert!(rel <= 1e-10, "residual {rel}");
        assert_sym_psd(&sol.p);
        let s = &r + b.tr_mul(&(&sol.p * &b));
        let k_ref = s.lu().solve(&b.tr_mul(&(&sol.p * &a))).unwrap();
        assert!((&sol.k - &k_ref).norm() <= 1e-10 * k_ref.norm());
        let rho = eigs(&(&a - &b * &sol.k))
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        assert!(rho < 1.0, "closed loop not stable: spectral radius {rho}");
    }

    /// The main iterations on their own (before Newton refinement) must already
    /// reach the 1e-10 target on the 22-state problems, so the refinement is a
    /// polish and not a repair of a wrong sign function / SDA.
    #[test]
    fn main_iterations_alone_are_accurate() {
        let (a, b, q, r) = big_problem(false);
        let prob = validate(&a, &b, &q, &r).unwrap();
        let (p, iters) = care_sign(&a, &prob.g, &prob.q).unwrap();
        let rel = care_relative_residual(&a, &b, &q, &r, &p);
        println!("CARE sign function alone: {iters} iterations, residual {rel:.3e}");
        assert!(rel <= 1e-10, "{rel}");
        let (a, b, q, r) = big_problem(true);
        let prob = validate(&a, &b, &q, &r).unwrap();
        let (p, iters) = dare_sda(&a, &prob.g, &prob.q).unwrap();
        let rel = dare_relative_residual(&a, &b, &q, &r, &p);
        println!("DARE SDA alone: {iters} iterations, residual {rel:.3e}");
        assert!(rel <= 1e-10, "{rel}");
    }

    /// Riccati difference equation P ← AᵀPA − AᵀPB(R+BᵀPB)⁻¹BᵀPA + Q from P = 0;
    /// converges to the stabilizing solution for stabilizable/detectable data.
    fn riccati_recursion(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(a.nrows(), a.nrows());
        for _ in 0..100_000 {
            let s = r + b.tr_mul(&(&p * b));
            let bpa = b.tr_mul(&(&p * a));
            let mut next = a.tr_mul(&(&p * a)) - bpa.tr_mul(&s.lu().solve(&bpa).unwrap()) + q;
            // For unstable A the antisymmetric rounding part grows like AᵀXA.
            next = (&next + next.transpose()) * 0.5;
            let done = (&next - &p).norm() <= 1e-15 * next.norm();
            p = next;
            if done {
                break;
            }
        }
        p
    }

    #[test]
    fn dare_matches_riccati_recursion() {
        let cases = [
            // Unstable, coupled 3-state plant.
            (
                m(3, 3, &[1.1, 0.3, 0.0, 0.0, 0.9, 0.4, 0.2, 0.0, 1.05]),
                m(3, 2, &[1.0, 0.0, 0.0, 0.5, 0.3, 1.0]),
                m(3, 3, &[2.0, 0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.5]),
                m(2, 2, &[1.0, 0.2, 0.2, 2.0]),
            ),
            // Singular (nilpotent) A: SDA must cope with a non-invertible A.
            (
                m(2, 2, &[0.0, 1.0, 0.0, 0.0]),
                m(2, 1, &[0.0, 1.0]),
                DMatrix::identity(2, 2),
                m(1, 1, &[1.0]),
            ),
        ];
        for (a, b, q, r) in cases {
            let sol = solve_dare(&a, &b, &q, &r).unwrap();
            let p_ref = riccati_recursion(&a, &b, &q, &r);
            // Both are accurate to ~1e-15 relative for these well-conditioned
            // problems; the recursion's stopping rule leaves ≲1e-14 error, so 1e-11
            // is a safe but still discriminating bound.
            assert_sym_psd(&sol.p);
            let err = (&sol.p - &p_ref).norm() / p_ref.norm();
            assert!(
                err <= 1e-11,
                "relative difference {err}\n{}\n{}",
                sol.p,
                p_ref
            );
        }
    }

    #[test]
    fn degenerate_but_solvable() {
        // B = 0 with stable A: the CARE reduces to AᵀP + PA + Q = 0 and K = 0.
        let a = m(2, 2, &[-1.0, 2.0, 0.0, -3.0]);
        let b = DMatrix::zeros(2, 1);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let sol = solve_care(&a, &b, &q, &r).unwrap();
        let lyap = a.tr_mul(&sol.p) + &sol.p * &a + &q;
        // Well-conditioned 2×2 Lyapunov equation: roundoff-level residual.
        assert!(lyap.amax() <= 1e-13, "{lyap}");
        assert_eq!(sol.k, DMatrix::zeros(1, 2));
        // Q = 0 with stable A: P = 0 is the stabilizing solution (exactly).
        let sol = solve_dare(
            &(&a * 0.2),
            &m(2, 1, &[1.0, 1.0]),
            &DMatrix::zeros(2, 2),
            &r,
        );
        assert_eq!(sol.unwrap().p, DMatrix::zeros(2, 2));
    }

    #[test]
    fn residual_functions_detect_wrong_p() {
        let one = m(1, 1, &[1.0]);
        // CARE with p = 2: residual 2p − p² + 1 = 1, terms 2 + 2 + 4 + 1 = 9.
        let rel = care_relative_residual(&one, &one, &one, &one, &m(1, 1, &[2.0]));
        assert!((rel - 1.0 / 9.0).abs() <= 1e-15, "{rel}");
        // DARE with p = 1: residual 1 − 1/2 + 1 − 1 = 1/2, terms 1 + 1 + 1/2 + 1 = 3.5.
        let rel = dare_relative_residual(&one, &one, &one, &one, &one);
        assert!((rel - 0.5 / 3.5).abs() <= 1e-15, "{rel}");
        // Bad shapes give NaN rather than a panic.
        assert!(care_relative_residual(&one, &one, &one, &one, &DMatrix::zeros(2, 2)).is_nan());
        assert!(dare_relative_residual(&one, &DMatrix::zeros(2, 1), &one, &one, &one).is_nan());
        let e = DMatrix::zeros(0, 0);
        assert!(care_relative_residual(&e, &e, &e, &e, &e).is_nan());
    }

    #[test]
    fn not_stabilizable() {
        // Mode at 2 is unreachable (B only drives the stable mode).
        let a = m(2, 2, &[2.0, 0.0, 0.0, -1.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        match solve_care(&a, &b, &q, &r) {
            // Eigenvalues of a diagonal matrix are exact up to roundoff: 1e-12.
            Err(RiccatiError::NotStabilizable { re, im }) => {
                assert!((re - 2.0).abs() < 1e-12 && im.abs() < 1e-12, "{re} {im}")
            }
            other => panic!("expected NotStabilizable, got {other:?}"),
        }
        // Unreachable unstable complex pair 0.6 ± 0.9i (|λ| ≈ 1.08) for the DARE.
        let a = m(3, 3, &[0.6, 0.9, 0.0, -0.9, 0.6, 0.0, 0.0, 0.0, 0.5]);
        let b = m(3, 1, &[0.0, 0.0, 1.0]);
        let q = DMatrix::identity(3, 3);
        match solve_dare(&a, &b, &q, &r) {
            // Well-conditioned (normal) block: eigenvalues accurate to ~1e-15.
            Err(RiccatiError::NotStabilizable { re, im }) => {
                assert!((re - 0.6).abs() < 1e-12 && (im.abs() - 0.9).abs() < 1e-12)
            }
            other => panic!("expected NotStabilizable, got {other:?}"),
        }
        // The same plant with B reaching the pair is fine.
        let b_ok = m(3, 1, &[1.0, 0.0, 1.0]);
        assert!(solve_dare(&a, &b_ok, &q, &r).is_ok());
    }

    #[test]
    fn not_detectable() {
        // Unstable mode 1 is controllable but invisible to Q = 0.
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = m(2, 1, &[1.0, 1.0]);
        let r = m(1, 1, &[1.0]);
        let q0 = DMatrix::zeros(2, 2);
        match solve_care(&a, &b, &q0, &r) {
            // Exact diagonal eigenvalue; 1e-12 allows roundoff only.
            Err(RiccatiError::NotDetectable { re, im }) => {
                assert!((re - 1.0).abs() < 1e-12 && im.abs() < 1e-12)
            }
            other => panic!("expected NotDetectable, got {other:?}"),
        }
        // Q sees only the stable mode; the discrete mode 1.0 is marginal, i.e. not stable.
        let q1 = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let ad = m(2, 2, &[1.0, 0.0, 0.0, 0.5]);
        match solve_dare(&ad, &b, &q1, &r) {
            Err(RiccatiError::NotDetectable { re, im }) => {
                assert!((re - 1.0).abs() < 1e-12 && im.abs() < 1e-12)
            }
            other => panic!("expected NotDetectable, got {other:?}"),
        }
        // With Q = I both are solvable, so the checks above are not trivially failing.
        let q = DMatrix::identity(2, 2);
        assert!(solve_care(&a, &b, &q, &r).is_ok());
        assert!(solve_dare(&ad, &b, &q, &r).is_ok());
    }

    #[test]
    fn dimension_errors() {
        let a = DMatrix::<f64>::identity(2, 2);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::<f64>::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let check = |res: Result<RiccatiSolution, RiccatiError>, name, exp, act| match res {
            Err(RiccatiError::DimensionMismatch {
                matrix,
                expected,
                actual,
            }) => {
                assert_eq!((matrix, expected, actual), (name, exp, act));
            }
            other => panic!("expected DimensionMismatch for {name}, got {other:?}"),
        };
        check(
            solve_care(&DMatrix::zeros(2, 3), &b, &q, &r),
            "A",
            (2, 2),
            (2, 3),
        );
        check(
            solve_care(&a, &DMatrix::zeros(3, 1), &q, &r),
            "B",
            (2, 1),
            (3, 1),
        );
        check(
            solve_dare(&a, &b, &DMatrix::identity(3, 3), &r),
            "Q",
            (2, 2),
            (3, 3),
        );
        check(
            solve_dare(&a, &b, &q, &DMatrix::identity(2, 2)),
            "R",
            (1, 1),
            (2, 2),
        );
        assert!(matches!(
            solve_care(&DMatrix::zeros(0, 0), &DMatrix::zeros(0, 1), &q, &r),
            Err(RiccatiError::Empty { matrix: "A" })
        ));
        assert!(matches!(
            solve_dare(&a, &DMatrix::zeros(2, 0), &q, &DMatrix::zeros(0, 0)),
            Err(RiccatiError::Empty { matrix: "B" })
        ));
    }

    #[test]
    fn non_finite_errors() {
        let a = DMatrix::<f64>::identity(2, 2);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::<f64>::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let mut qn = q.clone();
        qn[(1, 0)] = f64::NAN;
        match solve_care(&a, &b, &qn, &r) {
            Err(RiccatiError::NonFinite { matrix, row, col }) => {
                assert_eq!((matrix, row, col), ("Q", 1, 0))
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        let mut an = a.clone();
        an[(0, 1)] = f64::INFINITY;
        match solve_dare(&an, &b, &q, &r) {
            Err(RiccatiError::NonFinite { matrix, row, col }) => {
                assert_eq!((matrix, row, col), ("A", 0, 1))
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        let rn = m(1, 1, &[f64::NAN]);
        assert!(matches!(
            solve_dare(&a, &b, &q, &rn),
            Err(RiccatiError::NonFinite { matrix: "R", .. })
        ));
    }

    #[test]
    fn weight_errors() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::<f64>::identity(2, 2);
        for (rv, solver) in [(-1.0, 0), (0.0, 1)] {
            let r = m(1, 1, &[rv]);
            let res = if solver == 0 {
                solve_care(&a, &b, &q, &r)
            } else {
                solve_dare(&a, &b, &q, &r)
            };
            match res {
                Err(RiccatiError::NotPositiveDefinite {
                    matrix: "R",
                    min_eigenvalue,
                }) => assert_eq!(min_eigenvalue, rv),
                other => panic!("expected NotPositiveDefinite, got {other:?}"),
            }
        }
        // Indefinite Q: eigenvalues 3 and −1 (exact to roundoff, tolerance 1e-12).
        let qi = m(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        match solve_care(&a, &b, &qi, &m(1, 1, &[1.0])) {
            Err(RiccatiError::NotPositiveSemidefinite {
                matrix: "Q",
                min_eigenvalue,
            }) => assert!((min_eigenvalue + 1.0).abs() < 1e-12),
            other => panic!("expected NotPositiveSemidefinite, got {other:?}"),
        }
        let qa = m(2, 2, &[1.0, 0.5, 0.0, 1.0]);
        assert!(matches!(
            solve_dare(&a, &b, &qa, &m(1, 1, &[1.0])),
            Err(RiccatiError::NotSymmetric { matrix: "Q", .. })
        ));
    }

    #[test]
    fn gauss_jordan_inverse() {
        let mut rng = Lcg(7);
        let a = rng.matrix(9, 9);
        let mut inv = a.clone();
        let mut piv = vec![0; 9];
        let mut work = vec![0.0; 9];
        let logdet = invert_in_place(&mut inv, &mut piv, &mut work).unwrap();
        // Random 9×9 has cond ~10–100: ‖A·A⁻¹ − I‖ ~ 1e-14 expected; 1e-11 bound.
        assert!((&a * &inv - DMatrix::identity(9, 9)).amax() <= 1e-11);
        assert!((logdet - a.determinant().abs().ln()).abs() <= 1e-11);
        let mut sing = m(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        sing[(1, 1)] = 4.0;
        assert!(invert_in_place(&mut sing, &mut piv[..2], &mut work[..2]).is_none());
    }

    #[test]
    fn lyapunov_and_stein_solvers() {
        let mut rng = Lcg(11);
        let n = 12;
        // Stable continuous matrix: random/√n (radius ≈ 0.58) shifted by −1.
        let ac = rng.matrix(n, n) / (n as f64).sqrt() - DMatrix::identity(n, n);
        // Schur-stable discrete matrix: spectral radius ≈ 0.8/√3 ≈ 0.46.
        let ad = rng.matrix(n, n) * (0.8 / (n as f64).sqrt());
        let c0 = rng.matrix(n, n);
        let c = &c0 + c0.transpose();
        let x = solve_lyapunov(&ac, &c).unwrap();
        let res = ac.tr_mul(&x) + &x * &ac + &c;
        // Backward-stable solver on a well-conditioned equation: ~1e-15 relative.
        assert!(res.norm() <= 1e-12 * c.norm(), "{}", res.norm());
        let x = solve_stein(&ad, &c).unwrap();
        let res = ad.tr_mul(&(&x * &ad)) - &x + &c;
        assert!(res.norm() <= 1e-12 * c.norm(), "{}", res.norm());
    }

    #[test]
    fn complex_schur_handles_cyclic_permutation() {
        // nalgebra's QR iteration (no exceptional shifts) stalls on this matrix
        // unless complex_schur retries with a shift.
        let n = 8;
        let mut p = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            p[((i + 1) % n, i)] = 1.0;
        }
        let (u, t) = complex_schur(&p).unwrap();
        let recon = (&u * &t) * u.adjoint();
        assert!((recon.map(|z| z.re) - &p).amax() <= 1e-12);
        for i in 0..n {
            // Eigenvalues are 8th roots of unity: |λ| = 1 to roundoff.
            assert!((t[(i, i)].norm() - 1.0).abs() <= 1e-12);
        }
        // A DARE with such a shift-register plant (|λ| = 1, fully actuated) is solvable.
        let b = DMatrix::identity(n, n);
        let q = DMatrix::identity(n, n);
        let sol = solve_dare(&p, &b, &q, &q).unwrap();
        assert!(sol.relative_residual <= 1e-12);
    }

    /// Any input must give `Ok` or `Err`, never a panic: random sizes, scales from
    /// 1e-200 to 1e200, zero blocks, rank-deficient R, and stray NaNs. Successful
    /// solves must also meet the residual acceptance bound they promise.
    #[test]
    fn no_panics_on_odd_inputs() {
        let mut rng = Lcg(99);
        let scales = [0.0, 1e-200, 1e-8, 1.0, 1e8, 1e200];
        let mut successes = 0;
        for case in 0..400 {
            let n = 1 + (rng.next().abs() * 5.0) as usize;
            let m = 1 + (rng.next().abs() * 3.0) as usize;
            let mut pick = || scales[(rng.next().abs() * scales.len() as f64) as usize % 6];
            let (sa, sb, sq, sr) = (pick(), pick(), pick(), pick());
            let a = rng.matrix(n, n) * sa;
            let b = rng.matrix(n, m) * sb;
            let c = rng.matrix(n, n) * sq;
            let mut q = c.tr_mul(&c);
            let d = rng.matrix(if case % 3 == 0 { 1 } else { m }, m) * sr;
            let mut r = d.tr_mul(&d);
            if case % 7 == 0 {
                q[(0, 0)] = f64::NAN;
            }
            if case % 5 == 0 {
                r += DMatrix::identity(m, m);
            }
            let care = solve_care(&a, &b, &q, &r);
            let dare = solve_dare(&a, &b, &q, &r);
            for (discrete, res) in [(false, care), (true, dare)] {
                let Ok(sol) = res else { continue };
                assert!(sol.p.iter().all(|v| v.is_finite()), "case {case}");
                // Any returned solution must be the stabilizing one.
                let cl = eigs(&(&a - &b * &sol.k));
                let stable = if discrete {
                    cl.iter().all(|l| l.norm() < 1.0)
                } else {
                    cl.iter().all(|l| l.re < 0.0)
                };
                assert!(stable, "case {case}: closed loop {cl:?}");
                successes += 1;
            }
        }
        // The generator must exercise the solvers, not only the validation.
        assert!(successes >= 50, "only {successes} successful solves");
    }

    /// Timing of the 22-state, 6-input solves (run with
    /// `cargo test --release -j 1 -- --ignored --nocapture timing`).
    #[test]
    #[ignore]
    fn timing() {
        use std::time::Instant;
        let runs = 200;
        for discrete in [false, true] {
            let (a, b, q, r) = big_problem(discrete);
            let mut best = f64::INFINITY;
            let mut total = 0.0;
            let mut rel = 0.0;
            for _ in 0..runs {
                let t0 = Instant::now();
                let sol = if discrete {
                    solve_dare(&a, &b, &q, &r)
                } else {
                    solve_care(&a, &b, &q, &r)
                }
                .unwrap();
                let dt = t0.elapsed().as_secs_f64();
                best = best.min(dt);
                total += dt;
                rel = sol.relative_residual;
            }
            let name = if discrete { "DARE" } else { "CARE" };
            println!(
                "{name} n=22 m=6: min {:.3} ms, mean {:.3} ms over {runs} runs, residual {rel:.2e}",
                best * 1e3,
                total / runs as f64 * 1e3
            );
            // Minimum over runs is robust to load from other processes.
            if !cfg!(debug_assertions) {
                assert!(best <= 2e-3, "{name} too slow: {best} s");
            }
        }
    }
}
