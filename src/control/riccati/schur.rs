//! The shared Schur machinery: a complex Schur form (nalgebra's real Schur, triangularized),
//! eigenvalues and the spectral radius, and the Bartels–Stewart solvers of the Lyapunov
//! (A X + X Aᴴ = C) and Stein (X − A X Aᴴ = C) equations on it.

use super::*;

/// Complex Schur form `M = U T Uᴴ` (T upper triangular), from nalgebra's real
/// Schur form with each 2×2 block triangularized by a 2×2 unitary rotation
/// (O(n²), much cheaper than a complex QR iteration). nalgebra's QR iteration
/// has no exceptional shifts and can stall (e.g. on cyclic permutation
/// matrices), so on failure retry on `M − σI` with a few fixed real shifts σ ∝ ‖M‖.
pub(super) fn complex_schur(m: &DMatrix<f64>) -> Option<(CMat, CMat)> {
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
pub(super) fn triangularize_real_schur(u: &DMatrix<f64>, t: &DMatrix<f64>) -> Option<(CMat, CMat)> {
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

pub(super) fn to_complex(m: &DMatrix<f64>) -> CMat {
    m.map(|x| Complex::new(x, 0.0))
}

/// `X = Re(U Y Uᴴ)`, symmetrized.
pub(super) fn back_transform(u: &CMat, y: &CMat) -> DMatrix<f64> {
    let x = (u * y) * u.adjoint();
    let mut xr = x.map(|z| z.re);
    sym_in_place(&mut xr);
    xr
}

/// Solves the Lyapunov equation `AcᵀX + X Ac + C = 0` (Bartels–Stewart, complex Schur).
pub(super) fn solve_lyapunov(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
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
pub(super) fn solve_stein(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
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
