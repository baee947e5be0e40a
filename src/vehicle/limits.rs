//! The inputs' bounds a vehicle declares: each rotor's thrust range and each joint's effort.

use super::Vehicle;

/// Bounds of every input, F = [T₁ … T_{n_r}, τ₁ … τ_n].
#[derive(Clone, Debug, PartialEq)]
pub struct InputLimits {
    /// Lower bound of each input (N for rotors, N·m for joints).
    pub lower: Vec<f64>,
    /// Upper bound of each input (N for rotors, N·m for joints).
    pub upper: Vec<f64>,
    /// Input names for messages ("rotor_1", "joint_2", …).
    pub names: Vec<String>,
}

impl InputLimits {
    /// Thrust limits from the rotors, torque limits ±effort from the joints.
    pub fn from_vehicle(vehicle: &Vehicle) -> Self {
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        let mut names = Vec::new();
        for r in &vehicle.rotors {
            lower.push(r.thrust_min);
            upper.push(r.thrust_max);
            names.push(r.name.clone());
        }
        for j in &vehicle.joints {
            lower.push(-j.limits.effort);
            upper.push(j.limits.effort);
            names.push(j.name.clone());
        }
        Self {
            lower,
            upper,
            names,
        }
    }
}
