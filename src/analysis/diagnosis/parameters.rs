//! The parameters as a URDF states them, p: per body its mass, centre of mass and inertia
//! about the centre of mass (link axes), per rotor its signed reaction coefficient κ = σ c
//! (the sign is the spin sense: −c for ccw, +c for cw). The dynamics are linear in the
//! standard parameters π(p) (`model::regressor`), and p ↦ π is smooth and invertible for
//! m > 0: findings are stated in p, the units a user wrote.

use crate::model::regressor::{standard_parameters, BODY_PARAMETERS, INERTIA_ENTRIES};
use crate::vehicle::{Spin, Vehicle};
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::Serialize;

/// What a parameter is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// kg
    Mass,
    /// m, along the link's X
    ComX,
    /// m, along Y
    ComY,
    /// m, along Z
    ComZ,
    /// kg·m², about the centre of mass, link axes
    Ixx,
    /// kg·m²
    Iyy,
    /// kg·m²
    Izz,
    /// kg·m²
    Ixy,
    /// kg·m²
    Ixz,
    /// kg·m²
    Iyz,
    /// m: the rotor's signed reaction coefficient σ c
    ReactionCoefficient,
}

const BODY_QUANTITIES: [Quantity; BODY_PARAMETERS] = [
    Quantity::Mass,
    Quantity::ComX,
    Quantity::ComY,
    Quantity::ComZ,
    Quantity::Ixx,
    Quantity::Iyy,
    Quantity::Izz,
    Quantity::Ixy,
    Quantity::Ixz,
    Quantity::Iyz,
];

impl Quantity {
    /// The name a report uses.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Mass => "mass",
            Quantity::ComX => "CoM x",
            Quantity::ComY => "CoM y",
            Quantity::ComZ => "CoM z",
            Quantity::Ixx => "I_xx",
            Quantity::Iyy => "I_yy",
            Quantity::Izz => "I_zz",
            Quantity::Ixy => "I_xy",
            Quantity::Ixz => "I_xz",
            Quantity::Iyz => "I_yz",
            Quantity::ReactionCoefficient => "yaw-moment coefficient",
        }
    }

    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Mass => "kg",
            Quantity::ComX | Quantity::ComY | Quantity::ComZ => "m",
            Quantity::ReactionCoefficient => "m",
            _ => "kg·m²",
        }
    }
}

/// Which parameter index `i` of p is: the owner (a body's or a rotor's name) and quantity.
pub fn describe(vehicle: &Vehicle, i: usize) -> (String, Quantity) {
    let nb = vehicle.bodies.len();
    if i < BODY_PARAMETERS * nb {
        (
            vehicle.bodies[i / BODY_PARAMETERS].name.clone(),
            BODY_QUANTITIES[i % BODY_PARAMETERS],
        )
    } else {
        (
            vehicle.rotors[i - BODY_PARAMETERS * nb].name.clone(),
            Quantity::ReactionCoefficient,
        )
    }
}

/// The name of standard parameter `i` of π (see `model::regressor`) and its unit.
pub fn standard_name(vehicle: &Vehicle, i: usize) -> (String, &'static str) {
    let nb = vehicle.bodies.len();
    if i >= BODY_PARAMETERS * nb {
        let r = &vehicle.rotors[i - BODY_PARAMETERS * nb];
        return (format!("{}: σ c", r.name), "m");
    }
    let body = &vehicle.bodies[i / BODY_PARAMETERS].name;
    let (what, unit) = match i % BODY_PARAMETERS {
        0 => ("m".to_string(), "kg"),
        k @ 1..=3 => (format!("m c_{}", ["x", "y", "z"][k - 1]), "kg·m"),
        k => {
            let (r, c) = INERTIA_ENTRIES[k - 4];
            let axes = ["x", "y", "z"];
            (
                format!("I_{}{} about the frame origin", axes[r], axes[c]),
                "kg·m²",
            )
        }
    };
    (format!("{body}: {what}"), unit)
}

/// p of `vehicle`.
pub fn physical_of(vehicle: &Vehicle) -> Vec<f64> {
    let mut p = Vec::with_capacity(BODY_PARAMETERS * vehicle.bodies.len() + vehicle.rotors.len());
    for b in &vehicle.bodies {
        let i = &b.inertial;
        p.push(i.mass);
        p.extend(i.com.iter());
        p.extend(INERTIA_ENTRIES.iter().map(|&(r, c)| i.inertia[(r, c)]));
    }
    p.extend(
        vehicle
            .rotors
            .iter()
            .map(|r| r.spin.reaction_sign() * r.yaw_moment_coefficient),
    );
    p
}

/// Body `k`'s mass, centre of mass and inertia about it, from p.
fn body_of(p: &[f64], k: usize) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let s = &p[k * BODY_PARAMETERS..(k + 1) * BODY_PARAMETERS];
    let mut inertia = Matrix3::zeros();
    for (e, &(r, c)) in INERTIA_ENTRIES.iter().enumerate() {
        inertia[(r, c)] = s[4 + e];
        inertia[(c, r)] = s[4 + e];
    }
    (s[0], Vector3::new(s[1], s[2], s[3]), inertia)
}

/// π(p) for `bodies` bodies (the rotors' entries are the same in both).
pub fn standard_of(p: &[f64], bodies: usize) -> Vec<f64> {
    let mut pi = p.to_vec();
    for k in 0..bodies {
        let (m, c, i) = body_of(p, k);
        pi[k * BODY_PARAMETERS..(k + 1) * BODY_PARAMETERS]
            .copy_from_slice(&standard_parameters(m, &c, &i));
    }
    pi
}

/// ∂π/∂p at p (block diagonal: one 10 × 10 block per body, one per rotor).
pub fn jacobian(p: &[f64], bodies: usize) -> DMatrix<f64> {
    let n = p.len();
    let mut g = DMatrix::identity(n, n);
    for k in 0..bodies {
        let (m, c, _) = body_of(p, k);
        let o = k * BODY_PARAMETERS;
        // π₀ = m; π_{1+a} = m c_a; π_{4+e} = I_c,e + m (|c|² δ − c cᵀ)_e.
        let shift = Matrix3::identity() * c.dot(&c) - c * c.transpose();
        for a in 0..3 {
            g[(o + 1 + a, o)] = c[a];
            g[(o + 1 + a, o + 1 + a)] = m;
        }
        for (e, &(r, cc)) in INERTIA_ENTRIES.iter().enumerate() {
            g[(o + 4 + e, o)] = shift[(r, cc)];
            for b in 0..3 {
                // ∂/∂c_b of |c|² δ_rc − c_r c_c.
                let delta = if r == cc { 2.0 * c[b] } else { 0.0 };
                let outer = if r == b { c[cc] } else { 0.0 } + if cc == b { c[r] } else { 0.0 };
                g[(o + 4 + e, o + 1 + b)] = m * (delta - outer);
            }
        }
    }
    g
}

/// Whether body `k` of p is physical: positive mass, a positive definite inertia that meets
/// the triangle inequality.
pub fn body_is_physical(p: &[f64], k: usize) -> bool {
    let (m, _, i) = body_of(p, k);
    let e = i.symmetric_eigenvalues();
    let (a, b, c) = (e[0], e[1], e[2]);
    m > 0.0 && e.iter().all(|v| *v > 0.0) && a + b >= c && a + c >= b && b + c >= a
}

/// `vehicle` with the parameters p.
pub fn apply(vehicle: &Vehicle, p: &[f64]) -> Vehicle {
    let mut v = vehicle.clone();
    let nb = v.bodies.len();
    for (k, b) in v.bodies.iter_mut().enumerate() {
        let (m, c, i) = body_of(p, k);
        b.inertial.mass = m;
        b.inertial.com = c;
        b.inertial.inertia = i;
    }
    for (r, rotor) in v.rotors.iter_mut().enumerate() {
        let kappa = p[BODY_PARAMETERS * nb + r];
        rotor.yaw_moment_coefficient = kappa.abs();
        if kappa != 0.0 {
            rotor.spin = if kappa > 0.0 { Spin::Cw } else { Spin::Ccw };
        }
    }
    v
}

/// The smallest change of parameter `i` a finding reports (a material error, beside its
/// significance): 0.5 % of the body's mass; 1 mm of centre of mass; 1 % of the body's largest
/// principal inertia for an inertia entry; 1 % of the rotor's coefficient.
pub fn floor(vehicle: &Vehicle, i: usize) -> f64 {
    let nb = vehicle.bodies.len();
    if i >= BODY_PARAMETERS * nb {
        return 0.01
            * vehicle.rotors[i - BODY_PARAMETERS * nb]
                .yaw_moment_coefficient
                .max(1e-6);
    }
    let b = &vehicle.bodies[i / BODY_PARAMETERS].inertial;
    match i % BODY_PARAMETERS {
        0 => 0.005 * b.mass,
        1..=3 => 1e-3,
        _ => 0.01 * b.inertia.symmetric_eigenvalues().max(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∂π/∂p against central differences (π is quadratic in c, so they are exact to rounding).
    #[test]
    fn the_jacobian_matches_central_differences() {
        let p = vec![
            0.7, 0.01, -0.02, -0.1, 3e-3, 4e-3, 2e-3, 1e-4, -2e-4, 3e-4, 8e-4, -8e-4,
        ];
        let g = jacobian(&p, 1);
        for j in 0..p.len() {
            let h = 1e-5;
            let (mut a, mut b) = (p.clone(), p.clone());
            a[j] += h;
            b[j] -= h;
            let (fa, fb) = (standard_of(&a, 1), standard_of(&b, 1));
            for i in 0..p.len() {
                let fd = (fa[i] - fb[i]) / (2.0 * h);
                assert!(
                    (fd - g[(i, j)]).abs() < 1e-9,
                    "({i}, {j}): {fd} vs {}",
                    g[(i, j)]
                );
            }
        }
    }
}
