//! The continuous ARE: Newton iteration for the matrix sign function of the Hamiltonian with
//! determinant scaling, then Newton (defect-correction) refinement whose Lyapunov equations
//! are solved by [`super::schur`].

use super::checks::{check_pbh, shapes_ok, validate};
use super::schur::solve_lyapunov;
use super::*;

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

pub(super) fn balance_factor(g: &DMatrix<f64>, q: &DMatrix<f64>) -> f64 {
    let (gn, qn) = (fro_norm(g), fro_norm(q));
    let s = (qn / gn).sqrt();
    if gn > 0.0 && qn > 0.0 && s.is_finite() && s > 0.0 {
        s
    } else {
        1.0
    }
}

/// Stabilizing CARE solution from the sign function of H = [[A, −G], [−Q, −Aᵀ]].
pub(super) fn care_sign(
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

/// CARE residual matrix and relative residual given the quadratic term `PGP`.
pub(super) fn care_eval_term(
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

pub(super) fn care_eval(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let pgp = (p * g) * p;
    care_eval_term(a, q, p, &pgp)
}
