//! Open-loop input profiles that excite the model terms the agreement check must see: thrust
//! perturbations (translation, roll, pitch, yaw), arm torque chirps through large angles
//! (coupling, Coriolis, link inertia), and a yaw manoeuvre with the arm bent (yaw moment,
//! rotated link inertia). Each starts at rest at a static trim and lasts 5 s.

use crate::control::trim::{static_trim, InputLimits, TrimError};
use crate::model::Model;
use crate::vehicle::Vehicle;
use std::f64::consts::TAU;

/// What is added to the trim inputs over time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Excitation {
    /// δT_i = 0.08 N · sin(2π f_i t + i), f = 0.7, 1.1, 1.3, 1.7 Hz.
    ThrustPerturbation,
    /// δτ_1 = 0.15 N·m · sin(chirp 0.3 → 1.5 Hz), δτ_2 = 0.03 N·m · sin(chirp 0.5 → 2 Hz),
    /// with a rotor pitch pair cancelling δτ_1's reaction on the base.
    ArmChirp,
    /// δT = 3 N · sin(2π 0.3 t) · [1, −1, 1, −1] (pure yaw moment) plus a 0.03 N roll pair.
    YawManoeuvre,
}

/// One open-loop experiment for the agreement check.
#[derive(Clone, Debug)]
pub struct InputProfile {
    pub name: String,
    pub excitation: Excitation,
    /// Initial state (at rest, at the trim pose).
    pub initial_state: Vec<f64>,
    /// Trim inputs F* of the initial pose.
    pub trim_inputs: Vec<f64>,
    /// s
    pub duration: f64,
    /// Distance of rotors 1 and 3 from the base origin along X (m), for the pitch pair.
    pub rotor_arm: f64,
}

fn chirp(t: f64, f0: f64, f1: f64, duration: f64) -> f64 {
    (TAU * (f0 * t + (f1 - f0) * t * t / (2.0 * duration))).sin()
}

impl InputProfile {
    /// F(t) into `out`.
    pub fn inputs_at(&self, t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.trim_inputs);
        match self.excitation {
            Excitation::ThrustPerturbation => {
                for (i, f) in [0.7, 1.1, 1.3, 1.7].iter().enumerate() {
                    out[i] += 0.08 * (TAU * f * t + i as f64).sin();
                }
            }
            Excitation::ArmChirp => {
                let amplitudes = [0.15, 0.03];
                let bands = [(0.3, 1.5), (0.5, 2.0)];
                for j in 0..out.len() - 4 {
                    let (f0, f1) = bands[j % 2];
                    out[4 + j] += amplitudes[j % 2] * chirp(t, f0, f1, self.duration);
                }
                // Rotor pitch pair cancelling the shoulder's reaction torque on the base
                // (pitch row of Ω: [−l, 0, l, 0]), so the base does not tumble.
                if out.len() > 4 {
                    let d = amplitudes[0] * chirp(t, bands[0].0, bands[0].1, self.duration)
                        / (2.0 * self.rotor_arm);
                    out[0] -= d;
                    out[2] += d;
                }
            }
            Excitation::YawManoeuvre => {
                let d = 3.0 * (TAU * 0.3 * t).sin();
                let roll = 0.03 * (TAU * 0.9 * t).sin();
                out[0] += d;
                out[1] -= d + roll;
                out[2] += d;
                out[3] -= d - roll;
            }
        }
    }
}

/// The three standard profiles for `vehicle`.
pub fn standard_profiles(vehicle: &Vehicle, model: &Model) -> Result<Vec<InputProfile>, TrimError> {
    let n = vehicle.n_joints();
    let limits = InputLimits::from_vehicle(vehicle);
    let pose = |values: &[f64]| -> Vec<f64> { (0..n).map(|j| values[j % values.len()]).collect() };
    let make = |name: &str,
                excitation,
                p: [f64; 3],
                psi: f64,
                q: Vec<f64>|
     -> Result<InputProfile, TrimError> {
        let trim = static_trim(model, &limits, p, psi, &q)?;
        Ok(InputProfile {
            name: name.into(),
            excitation,
            initial_state: trim.state,
            trim_inputs: trim.inputs,
            duration: 5.0,
            rotor_arm: vehicle.rotors[0].position.x.abs().max(1e-3),
        })
    };
    Ok(vec![
        make(
            "thrust_perturbation",
            Excitation::ThrustPerturbation,
            [0.0, 0.0, 2.0],
            0.3,
            pose(&[0.4, 0.6]),
        )?,
        make(
            "arm_chirp",
            Excitation::ArmChirp,
            [0.0, 0.0, 2.0],
            0.0,
            pose(&[0.0, 0.0]),
        )?,
        make(
            "yaw_manoeuvre",
            Excitation::YawManoeuvre,
            [0.0, 0.0, 2.0],
            -0.2,
            pose(&[0.3, std::f64::consts::FRAC_PI_2]),
        )?,
    ])
}
