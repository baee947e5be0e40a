//! The paper's sensors (eq. 34): position X, Y, Z, yaw ψ and the joint angles q₁ … q_n,
//! y = H x + v with H a selection, seeded Gaussian noise v ~ N(0, R) and seeded dropouts.

use super::{Channel, MeasurementContext, NoiseSource, PlantSample, Sensor};
use crate::vehicle::state::StateLayout;

/// The measured channels of the paper's sensors (indices into x): X, Y, Z, ψ, q₁ … q_n.
pub fn pose_channels(layout: &StateLayout) -> Vec<usize> {
    let mut idx: Vec<usize> = layout.position().collect();
    idx.push(layout.yaw());
    idx.extend(layout.joints());
    idx
}

/// The paper's R*: 1e-3 for X, Y, Z, ψ (m², rad²) and 1e-4 for each joint (rad²).
pub fn paper_measurement_noise(layout: &StateLayout) -> Vec<f64> {
    pose_channels(layout)
        .iter()
        .map(|&i| match layout.group_of(i) {
            crate::vehicle::state::Group::Joints => 1e-4,
            _ => 1e-3,
        })
        .collect()
}

/// Position, yaw and joint angles, sampled every `period` seconds.
#[derive(Clone, Debug)]
pub struct PoseSensor {
    measured: Vec<usize>,
    channels: Vec<Channel>,
    variance: Vec<f64>,
    period: f64,
    noise: NoiseSource,
}

impl PoseSensor {
    /// `variance` per channel (the sensor's true noise), `dropout` the probability that a
    /// channel's sample is lost, `seed` its noise stream.
    pub fn new(
        layout: &StateLayout,
        period: f64,
        variance: &[f64],
        dropout: f64,
        seed: u64,
    ) -> Self {
        let measured = pose_channels(layout);
        let channels = measured
            .iter()
            .map(|&i| Channel::new(layout.channel_name(i), layout.channel_unit(i)))
            .collect();
        Self {
            measured,
            channels,
            variance: variance.to_vec(),
            period,
            noise: NoiseSource::new(variance, dropout, seed),
        }
    }
}

impl Sensor for PoseSensor {
    fn name(&self) -> &str {
        "pose"
    }
    fn channels(&self) -> &[Channel] {
        &self.channels
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn noise_variance(&self) -> &[f64] {
        &self.variance
    }
    fn sample(&mut self, truth: &PlantSample, y: &mut [f64]) {
        for (yi, &i) in y.iter_mut().zip(&self.measured) {
            *yi = truth.state[i];
        }
        self.noise.corrupt(y);
    }
    fn predict(&mut self, x: &[f64], _: &MeasurementContext, y: &mut [f64]) {
        for (yi, &i) in y.iter_mut().zip(&self.measured) {
            *yi = x[i];
        }
    }
    fn selection(&self) -> Option<&[usize]> {
        Some(&self.measured)
    }
}
