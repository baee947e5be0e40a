//! The Coriolis matrix from the Christoffel symbols of B (paper eq. 26):
//! C_ij = Σ_k Γ_ijk ξ̇_k,  Γ_ijk = ½ (∂B_ij/∂ξ_k + ∂B_ik/∂ξ_j − ∂B_jk/∂ξ_i),
//! with ∂B/∂ξ_k exact from forward-mode automatic differentiation. With this choice Ḃ − 2C is
//! skew-symmetric. The fast path [`super::Model::coriolis_vector`] computes C ξ̇ directly;
//! tests require the two to agree.

use super::Model;
use nalgebra::DMatrix;
use num_dual::Dual64;

/// ∂B/∂ξ_k for every k, exact (one dual-number evaluation of B per coordinate).
pub fn mass_matrix_partials(model: &Model, xi: &[f64]) -> Vec<DMatrix<f64>> {
    let nq = model.layout().nq();
    let mut data = model.data::<Dual64>();
    (0..nq)
        .map(|k| {
            let seeded: Vec<Dual64> = xi
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if i == k {
                        Dual64::from_re(v).derivative()
                    } else {
                        Dual64::from_re(v)
                    }
                })
                .collect();
            model.mass_matrix(&seeded, &mut data).map(|b| b.eps)
        })
        .collect()
}

/// C(ξ, ξ̇) from the Christoffel symbols of B.
pub fn coriolis_matrix(model: &Model, xi: &[f64], xi_dot: &[f64]) -> DMatrix<f64> {
    let nq = model.layout().nq();
    let db = mass_matrix_partials(model, xi);
    DMatrix::from_fn(nq, nq, |i, j| {
        (0..nq)
            .map(|k| 0.5 * (db[k][(i, j)] + db[j][(i, k)] - db[i][(j, k)]) * xi_dot[k])
            .sum()
    })
}

/// Ḃ = Σ_k ∂B/∂ξ_k ξ̇_k.
pub fn mass_matrix_rate(model: &Model, xi: &[f64], xi_dot: &[f64]) -> DMatrix<f64> {
    let db = mass_matrix_partials(model, xi);
    db.iter()
        .zip(xi_dot)
        .fold(DMatrix::zeros(xi.len(), xi.len()), |acc, (m, &v)| {
            acc + m * v
        })
}
