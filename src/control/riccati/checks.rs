//! What both solvers check before iterating: shapes, finite and symmetric data, and the
//! PBH rank tests for stabilizability of (A, B) and detectability of (A, Q^{1/2}).

use super::*;

pub(super) struct Problem {
    /// Symmetrized Q.
    pub(super) q: DMatrix<f64>,
    /// Symmetrized R.
    pub(super) r: DMatrix<f64>,
    pub(super) r_chol: Cholesky<f64, Dyn>,
    /// G = B R⁻¹ Bᵀ.
    pub(super) g: DMatrix<f64>,
    /// Symmetric square root of Q.
    pub(super) q_sqrt: DMatrix<f64>,
}

pub(super) fn shapes_ok(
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

pub(super) fn check_shape(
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

pub(super) fn check_finite(name: &'static str, mat: &DMatrix<f64>) -> Result<(), RiccatiError> {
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
pub(super) fn symmetrized(
    name: &'static str,
    mat: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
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

pub(super) fn decomposition_failed(what: &'static str) -> RiccatiError {
    RiccatiError::Breakdown {
        algorithm: what,
        iteration: 0,
        reason: "decomposition did not converge",
    }
}

pub(super) fn validate(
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
pub(super) enum Domain {
    Continuous,
    Discrete,
}

/// PBH tests for stabilizability of (A, B) and detectability of (A, Q^{1/2}) at
/// every eigenvalue of A that is not strictly stable.
pub(super) fn check_pbh(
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

/// PBH rank test data for a pair (A, B): `rank [A − λI, B] < n`?
pub(super) struct Pbh {
    pub(super) a: DMatrix<f64>,
    pub(super) b: DMatrix<f64>,
    /// A Aᵀ + B Bᵀ
    pub(super) s: DMatrix<f64>,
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
pub(super) fn hermitian_shifted_is_pd(h: &CMat, tau: f64) -> bool {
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
