//! Attitude conventions, recorded once.
//!
//! - World frame: Z up, gravity along −Z.
//! - Attitude Φ = [φ θ ψ] are ZYX Euler angles: R_b = Rz(ψ) Ry(θ) Rx(φ), body → world.
//!   (Erratum, paper eq. 4: several printed entries carry θ where φ belongs; e.g. the correct
//!   (1,2) entry is −s_ψ c_φ + c_ψ s_θ s_φ and (1,3) is s_ψ s_φ + c_ψ s_θ c_φ. [`rotation_zyx`]
//!   builds the product of the three elementary rotations, so it cannot inherit them.)
//! - ω = T(Φ) Φ̇ is the angular velocity in the *world* frame, T = [a₁ a₂ a₃] with
//!   a₁ = Rz Ry e₁, a₂ = Rz e₂, a₃ = e₃. Body rates are ω_b = Q Φ̇ with Q = R_bᵀ T, the inverse of
//!   the matrix of paper eq. (2). (Erratum: eq. 2 calls [p q r] body rates while eq. 5 uses ω_b
//!   as a world-frame vector; here ω is world-frame and Q gives body rates.)

use crate::math::scalar::{c, cos, sin, sin_cos, Real};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// `matrix3!(|r, k| entry)`: the 3×3 matrix whose entry (r, k) is `entry`, written out nine
/// times with r and k constant (column-major storage filled directly). Neither nalgebra's
/// `from_fn` nor a function taking a closure: both were compiled out of line for a wide scalar
/// (the EKF's tangents, the UKF's lanes), and out of line a kernel is not compiled for AVX.
macro_rules! matrix3 {
    (|$r:ident, $k:ident| $entry:expr) => {
        Matrix3::from_data(nalgebra::ArrayStorage([
            [
                matrix3!(@ $r, $k, 0, 0, $entry),
                matrix3!(@ $r, $k, 1, 0, $entry),
                matrix3!(@ $r, $k, 2, 0, $entry),
            ],
            [
                matrix3!(@ $r, $k, 0, 1, $entry),
                matrix3!(@ $r, $k, 1, 1, $entry),
                matrix3!(@ $r, $k, 2, 1, $entry),
            ],
            [
                matrix3!(@ $r, $k, 0, 2, $entry),
                matrix3!(@ $r, $k, 1, 2, $entry),
                matrix3!(@ $r, $k, 2, 2, $entry),
            ],
        ]))
    };
    (@ $r:ident, $k:ident, $rv:literal, $kv:literal, $entry:expr) => {{
        let ($r, $k): (usize, usize) = ($rv, $kv);
        $entry
    }};
}

/// R_b = Rz(ψ) Ry(θ) Rx(φ).
pub fn rotation_zyx<T: Real>(phi: T, theta: T, psi: T) -> Matrix3<T> {
    rotation_zyx_from(sin_cos(phi), sin_cos(theta), sin_cos(psi))
}

/// [`rotation_zyx`] from the (sin, cos) pairs of φ, θ, ψ.
#[inline(always)]
pub fn rotation_zyx_from<T: Real>(
    (sf, cf): (T, T),
    (st, ct): (T, T),
    (sp, cp): (T, T),
) -> Matrix3<T> {
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// R_b exactly as printed in paper eq. (4), typos included: θ where φ belongs in entries
/// (1,2), (1,3), (2,2), (2,3). Only for the planted-defect regression tests.
#[inline(always)]
pub fn rotation_zyx_as_printed<T: Real>(phi: T, theta: T, psi: T) -> Matrix3<T> {
    let (sf, cf) = (sin(phi), cos(phi));
    let (st, ct) = (sin(theta), cos(theta));
    let (sp, cp) = (sin(psi), cos(psi));
    Matrix3::new(
        cp * ct,
        -sp * ct + cp * st * sf,
        sp * st + cp * st * cf,
        sp * ct,
        cp * ct + sp * st * sf,
        -cp * st + sp * st * cf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// Columns of T(Φ): the world-frame axes about which φ̇, θ̇, ψ̇ rotate.
/// a₁ = (c_ψ c_θ, s_ψ c_θ, −s_θ), a₂ = (−s_ψ, c_ψ, 0), a₃ = (0, 0, 1).
pub fn euler_rate_axes<T: Real>(theta: T, psi: T) -> [Vector3<T>; 3] {
    euler_rate_axes_from(sin_cos(theta), sin_cos(psi))
}

/// [`euler_rate_axes`] from the (sin, cos) pairs of θ and ψ.
#[inline(always)]
pub fn euler_rate_axes_from<T: Real>((st, ct): (T, T), (sp, cp): (T, T)) -> [Vector3<T>; 3] {
    let zero = T::zero();
    [
        Vector3::new(cp * ct, sp * ct, -st),
        Vector3::new(-sp, cp, zero),
        Vector3::new(zero, zero, T::one()),
    ]
}

/// T(Φ) with ω_world = T Φ̇.
pub fn euler_rate_matrix<T: Real>(theta: T, psi: T) -> Matrix3<T> {
    let [a1, a2, a3] = euler_rate_axes(theta, psi);
    Matrix3::from_columns(&[a1, a2, a3])
}

/// ZYX Euler angles of a rotation matrix (φ, θ, ψ), θ in [−π/2, π/2], φ and ψ in (−π, π].
pub fn euler_zyx_from_matrix(r: &Matrix3<f64>) -> [f64; 3] {
    let theta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let phi = r[(2, 1)].atan2(r[(2, 2)]);
    let psi = r[(1, 0)].atan2(r[(0, 0)]);
    [phi, theta, psi]
}

/// Wraps `angle` by multiples of 2π to the value nearest `reference` (yaw continuity).
pub fn unwrap_near(angle: f64, reference: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    angle - two_pi * ((angle - reference) / two_pi).round()
}

/// Rodrigues' formula from K = \[a\]ₓ, K², and (sin q, cos q): 1 + sin q K + (1 − cos q) K².
#[inline(always)]
pub fn axis_angle_from<T: Real>(
    k: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    (s, co): (T, T),
) -> Matrix3<T> {
    let v = T::one() - co;
    matrix3!(|r, col| {
        let i = if r == col { T::one() } else { T::zero() };
        i + s * c::<T>(k[(r, col)]) + v * c::<T>(k2[(r, col)])
    })
}

/// a b for 3×3 matrices, written out (the model's kinematics call nalgebra's generic product
/// out of line; measured, inlining it changed the instruction count by under 1 %).
#[inline(always)]
pub fn mul3<T: Real>(a: &Matrix3<T>, b: &Matrix3<T>) -> Matrix3<T> {
    matrix3!(|r, k| a[(r, 0)] * b[(0, k)] + a[(r, 1)] * b[(1, k)] + a[(r, 2)] * b[(2, k)])
}

/// a b with a constant (f64) b.
#[inline(always)]
pub fn mul3_const<T: Real>(a: &Matrix3<T>, b: &Matrix3<f64>) -> Matrix3<T> {
    matrix3!(|r, k| {
        a[(r, 0)] * c::<T>(b[(0, k)])
            + a[(r, 1)] * c::<T>(b[(1, k)])
            + a[(r, 2)] * c::<T>(b[(2, k)])
    })
}

/// R I Rᵀ (a body inertia I, constant, expressed in the world frame by R).
#[inline(always)]
pub fn congruence3<T: Real>(r: &Matrix3<T>, i: &Matrix3<f64>) -> Matrix3<T> {
    let ri = mul3_const(r, i);
    matrix3!(|a, b| ri[(a, 0)] * r[(b, 0)] + ri[(a, 1)] * r[(b, 1)] + ri[(a, 2)] * r[(b, 2)])
}

/// f64 matrix as a generic-scalar matrix.
#[inline(always)]
pub fn lift3<T: Real>(m: &Matrix3<f64>) -> Matrix3<T> {
    matrix3!(|r, k| c::<T>(m[(r, k)]))
}

/// f64 vector as a generic-scalar vector.
#[inline(always)]
pub fn lift<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    Vector3::new(c(v.x), c(v.y), c(v.z))
}

/// m v, written out: for f64 (and lane by lane for a batch) the bits of nalgebra's product,
/// which sums a₀x₀, then a₁x₁, then a₂x₂ (its multiplications by α = 1 are exact).
#[inline(always)]
pub fn mat_vec<T: Real>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        m[(0, 0)] * v.x + m[(0, 1)] * v.y + m[(0, 2)] * v.z,
        m[(1, 0)] * v.x + m[(1, 1)] * v.y + m[(1, 2)] * v.z,
        m[(2, 0)] * v.x + m[(2, 1)] * v.y + m[(2, 2)] * v.z,
    )
}

/// a × b, nalgebra's formula (so the same bits), always inlined.
#[inline(always)]
pub fn cross<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// Helper for tests and callers: R_b from nalgebra's own Euler convention (same ZYX order).
pub fn rotation_zyx_nalgebra(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(phi, theta, psi).matrix()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zyx_matches_the_product_of_elementary_rotations() {
        let (phi, theta, psi) = (0.3, -0.7, 2.1);
        let r = rotation_zyx(phi, theta, psi);
        let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), psi)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), theta)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), phi);
        assert!((r - expected.matrix()).norm() < 1e-15);
        assert!((r - rotation_zyx_nalgebra(phi, theta, psi)).norm() < 1e-15);
    }

    #[test]
    fn euler_extraction_round_trips() {
        let angles = [0.3, -0.7, 2.1];
        let r = rotation_zyx(angles[0], angles[1], angles[2]);
        let back = euler_zyx_from_matrix(&r);
        for (a, b) in angles.iter().zip(back) {
            assert!((a - b).abs() < 1e-14);
        }
    }

    #[test]
    fn euler_rate_matrix_gives_world_angular_velocity() {
        // ω× = Ṙ Rᵀ, with Ṙ from a central difference along Φ̇.
        let phi = [0.2, 0.4, -1.0];
        let rate = [0.7, -0.3, 1.1];
        let h = 1e-6;
        let at = |s: f64| {
            rotation_zyx(
                phi[0] + s * rate[0],
                phi[1] + s * rate[1],
                phi[2] + s * rate[2],
            )
        };
        let rdot = (at(h) - at(-h)) / (2.0 * h);
        let w = rdot * at(0.0).transpose();
        let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        let t = euler_rate_matrix(phi[1], phi[2]);
        let predicted = t * Vector3::from(rate);
        // Central-difference truncation error is O(h²) ≈ 1e-12; rounding ≈ 1e-16/h = 1e-10.
        assert!((omega - predicted).norm() < 1e-8, "{omega} vs {predicted}");
    }

    #[test]
    fn unwrap_keeps_yaw_continuous() {
        let a = unwrap_near(-3.1, 3.1);
        assert!((a - (-3.1 + std::f64::consts::TAU)).abs() < 1e-15);
        assert_eq!(unwrap_near(0.5, 0.4), 0.5);
    }
}
