//! The exact state, noise-free: what true-state feedback is fed through (a perfect sensor and
//! an estimator that takes its word, [`crate::estimate::TrueState`]).

use super::{Channel, MeasurementContext, PlantSample, Sensor};
use crate::vehicle::state::StateLayout;

/// Every state channel, exactly, every `period` seconds.
#[derive(Clone, Debug)]
pub struct FullState {
    channels: Vec<Channel>,
    all: Vec<usize>,
    zeros: Vec<f64>,
    period: f64,
}

impl FullState {
    /// Every one of `layout`'s state channels, sampled every `period` seconds.
    pub fn new(layout: &StateLayout, period: f64) -> Self {
        Self {
            channels: (0..layout.nx())
                .map(|i| Channel::new(layout.channel_name(i), layout.channel_unit(i)))
                .collect(),
            all: (0..layout.nx()).collect(),
            zeros: vec![0.0; layout.nx()],
            period,
        }
    }
}

impl Sensor for FullState {
    fn name(&self) -> &str {
        "full-state"
    }
    fn channels(&self) -> &[Channel] {
        &self.channels
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn noise_variance(&self) -> &[f64] {
        &self.zeros
    }
    fn sample(&mut self, truth: &PlantSample, y: &mut [f64]) {
        y.copy_from_slice(truth.state);
    }
    fn predict(&mut self, x: &[f64], _: &MeasurementContext, y: &mut [f64]) {
        y.copy_from_slice(&x[..y.len()]);
    }
    fn selection(&self) -> Option<&[usize]> {
        Some(&self.all)
    }
}
