//! Measurements y = H x + v of [X, Y, Z, ψ, q₁ … q_n] from the engine's true state, with seeded
//! Gaussian noise v ~ N(0, R) and seeded dropouts (a dropped channel reads NaN).

use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

pub struct Sensor {
    measured: Vec<usize>,
    std: Vec<f64>,
    dropout: f64,
    rng: StdRng,
}

impl Sensor {
    /// `noise` is the diagonal of R (variances), `dropout` the probability that a channel's
    /// sample is lost.
    pub fn new(measured: Vec<usize>, noise: &[f64], dropout: f64, seed: u64) -> Self {
        Self {
            measured,
            std: noise.iter().map(|v| v.max(0.0).sqrt()).collect(),
            dropout: dropout.clamp(0.0, 1.0),
            rng: StdRng::seed_from_u64(seed),
        }
    }

    /// One measurement of the true state `x` into `y`. The noise and dropout draws happen
    /// for every channel every sample, so a run's noise does not depend on the dropout rate.
    pub fn measure(&mut self, x: &[f64], y: &mut [f64]) {
        for ((yi, &i), s) in y.iter_mut().zip(&self.measured).zip(&self.std) {
            let n: f64 = Normal::new(0.0, 1.0)
                .map(|d| d.sample(&mut self.rng))
                .unwrap_or(0.0);
            let lost = self.rng.random::<f64>() < self.dropout;
            *yi = if lost { f64::NAN } else { x[i] + s * n };
        }
    }
}
