//! The mass-matrix solve B x = b by its block structure, in a fixed-size form for the common
//! joint counts (the rotational block NR = 3 + n known at compile time: local arrays, loops
//! the compiler unrolls, no bounds checks) beside the generic one for any n.
//!
//! B = [m 1₃, A; Aᵀ, D] (m the total mass, A the translation–rotation block): the Schur
//! complement S = D − AᵀA/m is factored S = L Lᵀ (Cholesky–Banachiewicz), then
//! x₂ = S⁻¹ (b₂ − Aᵀ b₁/m) and x₁ = (b₁ − A x₂)/m. Both forms do the same floating-point
//! operations in the same order, so their results agree to the bit (a test checks it).

use crate::math::scalar::Real;
use nalgebra::DMatrix;

/// Solves B x = b in place by the block structure for a rotational block of size `NR`
/// (B is `3 + NR` square, its translation block m 1₃ with `inv_m` = 1/m). `b` holds one or
/// more right-hand sides, one after the other (3 + NR values each): B is factored once and
/// each is solved with the same operations as alone. Returns the failing pivot (in B's rows)
/// when S is not positive definite.
// Indexed loops: they read as the factorization's formulas and keep its operation order.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn solve_fixed<T: Real, const NR: usize>(
    bm: &DMatrix<T>,
    inv_m: T,
    b: &mut [T],
) -> Result<(), usize> {
    const R0: usize = 3;
    debug_assert_eq!(bm.nrows(), R0 + NR);
    // B's entry (r, c) at r + n c of its column-major buffer, cut once to its n² entries.
    let n = R0 + NR;
    let buffer = &bm.as_slice()[..n * n];
    let entry = |r: usize, c: usize| buffer[r + n * c];
    let zero = T::zero();
    // A (3 × NR) and the upper triangle of D, copied out once.
    let mut a = [[zero; NR]; R0];
    for (k, row) in a.iter_mut().enumerate() {
        for (i, v) in row.iter_mut().enumerate() {
            *v = entry(k, R0 + i);
        }
    }
    // L(i, k) at l[i][k]; first the Schur complement's lower triangle.
    let mut l = [[zero; NR]; NR];
    for i in 0..NR {
        for j in i..NR {
            let mut s = entry(R0 + i, R0 + j);
            for row in &a {
                s -= row[i] * row[j] * inv_m;
            }
            l[j][i] = s;
        }
    }
    for i in 0..NR {
        for j in 0..i {
            let mut acc = l[i][j];
            for k in 0..j {
                acc -= l[i][k] * l[j][k];
            }
            l[i][j] = acc / l[j][j];
        }
        let mut diag = l[i][i];
        for k in 0..i {
            diag -= l[i][k] * l[i][k];
        }
        if !diag.is_positive_number() {
            return Err(R0 + i);
        }
        l[i][i] = diag.square_root();
    }
    debug_assert_eq!(b.len() % n, 0);
    // One right-hand side (f's case) without the loop over them.
    if b.len() == n {
        substitute(&a, &l, inv_m, b);
    } else {
        for rhs in b.chunks_exact_mut(n) {
            substitute(&a, &l, inv_m, rhs);
        }
    }
    Ok(())
}

/// One right-hand side `rhs` (3 + NR values) of [`solve_fixed`] against A and the Schur
/// complement's factor L: x₂ = S⁻¹ (b₂ − Aᵀ b₁/m), then x₁ = (b₁ − A x₂)/m, in place.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn substitute<T: Real, const NR: usize>(
    a: &[[T; NR]; 3],
    l: &[[T; NR]; NR],
    inv_m: T,
    rhs: &mut [T],
) {
    const R0: usize = 3;
    let zero = T::zero();
    let rhs = &mut rhs[..R0 + NR];
    let (b1, b2) = rhs.split_at_mut(R0);
    let mut x = [zero; NR];
    for (i, v) in x.iter_mut().enumerate() {
        *v = b2[i];
        for (row, bk) in a.iter().zip(b1.iter()) {
            *v -= row[i] * *bk * inv_m;
        }
    }
    for i in 0..NR {
        let mut acc = x[i];
        for k in 0..i {
            acc -= l[i][k] * x[k];
        }
        x[i] = acc / l[i][i];
    }
    for i in (0..NR).rev() {
        let xi = x[i] / l[i][i];
        x[i] = xi;
        for k in 0..i {
            x[k] -= l[i][k] * xi;
        }
    }
    b2.copy_from_slice(&x);
    for (row, v) in a.iter().zip(b1.iter_mut()) {
        let mut s = *v;
        for (aki, x2) in row.iter().zip(x.iter()) {
            s -= *aki * *x2;
        }
        *v = s * inv_m;
    }
}
