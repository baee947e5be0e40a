//! The discrete ARE: the structure-preserving doubling algorithm (SDA), then Newton (Hewer)
//! refinement whose Stein equations are solved by [`super::schur`].

use super::care::balance_factor;
use super::checks::{check_pbh, shapes_ok, validate};
use super::schur::solve_stein;
use super::*;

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

/// Stabilizing DARE solution by the structure-preserving doubling algorithm:
/// A₊ = A(I+GH)⁻¹A, G₊ = G + A(I+GH)⁻¹GAᵀ, H₊ = H + AᵀH(I+GH)⁻¹A, H → P.
pub(super) fn dare_sda(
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

pub(super) struct DareEval {
    pub(super) res: DMatrix<f64>,
    pub(super) rel: f64,
    pub(super) k: DMatrix<f64>,
}

pub(super) fn dare_eval(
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
