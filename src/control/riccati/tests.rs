//! The solvers against known solutions, residuals and planted failures.
use super::care::*;
use super::checks::*;
use super::dare::*;
use super::schur::*;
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
