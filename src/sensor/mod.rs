//! Sensors: what the vehicle measures of itself, and the model of it that estimators use.
//!
//! A [`Sensor`] has two faces. On the plant side, [`Sensor::sample`] turns the engine's true
//! motion into a measurement, with the sensor's own noise and dropouts (a lost channel reads
//! NaN). On the estimator side, [`Sensor::predict`] is the nominal measurement model
//! ŷ = h(x, context) the filters compare it with. A sensor whose physics differs from its
//! nominal model (a bias, a misalignment) is a plant-side effect the estimator does not know.
//!
//! Built in: [`pose::PoseSensor`] (the paper's X, Y, Z, ψ and joint angles), [`imu::Imu`]
//! (gyroscope and accelerometer) and [`full_state::FullState`] (the exact state, for
//! true-state feedback).
//!
//! ```
//! use muav_validate::sensor::{Channel, MeasurementContext, PlantSample, Sensor};
//!
//! /// Altitude only, with a constant 2 cm offset the estimator does not know about.
//! struct BiasedAltimeter {
//!     channels: Vec<Channel>,
//!     variance: Vec<f64>,
//! }
//!
//! impl Sensor for BiasedAltimeter {
//!     fn name(&self) -> &str { "altimeter" }
//!     fn channels(&self) -> &[Channel] { &self.channels }
//!     fn period(&self) -> f64 { 0.01 }
//!     fn noise_variance(&self) -> &[f64] { &self.variance }
//!     fn sample(&mut self, truth: &PlantSample, y: &mut [f64]) {
//!         y[0] = truth.state[2] + 0.02;
//!     }
//!     fn predict(&mut self, x: &[f64], _: &MeasurementContext, y: &mut [f64]) {
//!         y[0] = x[2];
//!     }
//!     fn selection(&self) -> Option<&[usize]> { Some(&[2]) }
//! }
//!
//! let mut s = BiasedAltimeter { channels: vec![Channel::new("Z", "m")], variance: vec![1e-4] };
//! let x = vec![0.0; 16];
//! let mut y = [0.0];
//! s.sample(&PlantSample::at_rest(0.0, &x, 9.81), &mut y);
//! assert_eq!(y[0], 0.02);
//! ```

pub mod full_state;
pub mod imu;
pub mod pose;

use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// One measured channel: its name and SI unit.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Channel {
    /// Channel name.
    pub name: String,
    /// SI unit symbol.
    pub unit: &'static str,
}

impl Channel {
    /// A channel named `name` in `unit`.
    pub fn new(name: impl Into<String>, unit: &'static str) -> Self {
        Self {
            name: name.into(),
            unit,
        }
    }
}

/// The plant's true motion at a sample: what a physical sensor responds to.
#[derive(Clone, Copy, Debug)]
pub struct PlantSample<'a> {
    /// s
    pub time: f64,
    /// True state x, paper order (SI, radians).
    pub state: &'a [f64],
    /// World-frame acceleration of the base origin over the last engine step (m/s²); none
    /// before the first step.
    pub base_acceleration: Option<[f64; 3]>,
    /// Gravity along −Z (m/s²).
    pub gravity: f64,
}

impl<'a> PlantSample<'a> {
    /// A sample of a plant at rest or coasting (zero acceleration), for tests and examples.
    pub fn at_rest(time: f64, state: &'a [f64], gravity: f64) -> Self {
        Self {
            time,
            state,
            base_acceleration: Some([0.0; 3]),
            gravity,
        }
    }
}

/// What the measurement model sees besides the state.
#[derive(Clone, Copy, Debug)]
pub struct MeasurementContext<'a> {
    /// The inputs F held over the current period.
    pub inputs: &'a [f64],
    /// Estimated disturbance in component form [force (world, 3), torque (body, 3), joint
    /// torques (n)]: zeros when the estimator has none.
    pub disturbance: &'a [f64],
    /// A point payload and its estimated mass (kg), when the filter has a payload state.
    pub payload: Option<(crate::model::PointPayload, f64)>,
    /// The sensor's own states (e.g. IMU biases) as estimated, zeros when not estimated
    /// (length [`Sensor::bias_states`]).
    pub bias: &'a [f64],
}

/// A sensor on the vehicle (see the module documentation).
pub trait Sensor: Send {
    /// Short name for reports ("pose", "imu", …).
    fn name(&self) -> &str;
    /// The measured channels, in the order of every measurement vector.
    fn channels(&self) -> &[Channel];
    /// Sample period (s): a whole number of engine steps and of estimator periods.
    fn period(&self) -> f64;
    /// Noise variance per channel of the physical sensor (what [`Self::sample`] injects).
    fn noise_variance(&self) -> &[f64];
    /// Samples the true plant into `y`; a lost channel reads NaN.
    fn sample(&mut self, truth: &PlantSample, y: &mut [f64]);
    /// The nominal measurement model ŷ = h(x, context), noise-free, into `y`.
    fn predict(&mut self, x: &[f64], context: &MeasurementContext, y: &mut [f64]);
    /// [`Self::predict`] for several states at once: `xs[i]` with `contexts[i]` into `ys[i]`
    /// (the filters hand over every sigma point, the centre first). The default predicts them
    /// one by one; an override may share work between the states, and must give each
    /// state's prediction as [`Self::predict`] does, to the bit or, where it uses an exact
    /// identity (the IMU's states that differ from the first only in the position and the
    /// disturbance), within rounding.
    fn predict_many(
        &mut self,
        xs: &[&[f64]],
        contexts: &[MeasurementContext],
        ys: &mut [&mut [f64]],
    ) {
        for ((x, context), y) in xs.iter().zip(contexts).zip(ys.iter_mut()) {
            self.predict(x, context, y);
        }
    }
    /// When h is a selection of state entries (ŷ_r = x\[i_r\]): those indices, so that the
    /// filters can update in closed form.
    fn selection(&self) -> Option<&[usize]> {
        None
    }
    /// Number of the sensor's own slowly varying states (biases) an estimator may estimate.
    fn bias_states(&self) -> usize {
        0
    }
    /// Random-walk intensity of each bias state, in the channel's unit per √s.
    fn bias_random_walk(&self) -> &[f64] {
        &[]
    }
}

/// Seeded white noise and dropouts for a sensor's channels. Each sample draws, channel by
/// channel, one standard normal and one uniform (lost when below the dropout probability),
/// so the noise of a run does not depend on its dropout rate.
#[derive(Clone, Debug)]
pub struct NoiseSource {
    std: Vec<f64>,
    dropout: f64,
    rng: StdRng,
}

impl NoiseSource {
    /// `variance` per channel; `dropout` the probability that a channel's sample is lost.
    pub fn new(variance: &[f64], dropout: f64, seed: u64) -> Self {
        Self {
            std: variance.iter().map(|v| v.max(0.0).sqrt()).collect(),
            dropout: dropout.clamp(0.0, 1.0),
            rng: StdRng::seed_from_u64(seed),
        }
    }

    /// Adds the noise to the exact values in `y` (in place) and drops channels.
    pub fn corrupt(&mut self, y: &mut [f64]) {
        for (yi, s) in y.iter_mut().zip(&self.std) {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            let lost = self.rng.random::<f64>() < self.dropout;
            *yi = if lost { f64::NAN } else { *yi + s * n };
        }
    }

    /// One standard normal draw (for a sensor's own random walks).
    pub fn standard_normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }
}
