//! An inertial measurement unit at the base origin: a 3-axis gyroscope (body rates) and a
//! 3-axis accelerometer (specific force in the body frame, gravity included), each with white
//! noise and a bias that drifts as a random walk.
//!
//! Plant side ([`Sensor::sample`]): ω_b = R_bᵀ T(Φ) Φ̇ from the true state and
//! f_b = R_bᵀ (a + g e_z) from the engine's own acceleration of the base origin over its last
//! step (no acceleration is known before the first step, so the first accelerometer sample
//! reads NaN, a lost sample). Noise in discrete time: σ = N √rate for a noise density N; the
//! bias takes one random-walk step σ_b √Δt after each sample.
//!
//! Estimator side ([`Sensor::predict`]): the same expressions with the model's acceleration
//! ξ̈(x, F, d) of the base origin, plus the estimated biases.
//!
//! How the accelerometer reads the estimated vertical force F_z ([`VerticalForce`]): as a
//! force on the vehicle it is felt, R_bᵀ F / m of it (the default, the model's own reading).
//! Read as a weight error (`Weight`), it is the weight of a mass Δm = −F_z / g the model
//! lacks. No accelerometer feels weight: a rigid vehicle reads its thrust over its true mass,
//! T e_z / (m + Δm), whatever its tilt. With f the model's reading above, and the rigid
//! relation m f = T e_z + R_bᵀ F, that is
//!
//! f_w = (m f − R_bᵀ F_z e_z) / (m + Δm),
//!
//! exact for a rigid vehicle, and within the arm's motion relative to the base otherwise. The
//! model's dynamics are not changed: only what the filter expects the accelerometer to read.
//! Why it matters: read as felt, a weight estimate F_z < 0 predicts a body-Y reading
//! F_z sin φ cos θ / m at a roll φ that the true accelerometer never shows, so the filter pins
//! its roll estimate (`experiments/unmodelled_payload.toml`).
//!
//! Defaults (the README gives them with their source): a commonly used simulator IMU,
//! gyroscope 1.87e-4 rad/s/√Hz and bias random walk 3.88e-5 rad/s²/√Hz, accelerometer
//! 1.86e-3 m/s²/√Hz and bias random walk 6e-3 m/s³/√Hz.

use super::{Channel, MeasurementContext, NoiseSource, PlantSample, Sensor};
use crate::math::avx::avx_dispatch;
use crate::math::batch::{Batch, LANES};
use crate::math::rotation::{euler_rate_matrix, rotation_zyx};
use crate::model::{Forcing, Model, ModelData, PointPayload};
use crate::vehicle::state::StateLayout;
use nalgebra::{Matrix3, Vector3};

/// An IMU's physical parameters (SI).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImuSpec {
    /// Hz
    pub rate: f64,
    /// rad/s/√Hz
    pub gyro_noise_density: f64,
    /// rad/s²/√Hz (rad/s per √s)
    pub gyro_bias_random_walk: f64,
    /// m/s²/√Hz
    pub accel_noise_density: f64,
    /// m/s³/√Hz (m/s² per √s)
    pub accel_bias_random_walk: f64,
    /// The true biases at t = 0: gyroscope (rad/s), accelerometer (m/s²).
    pub gyro_initial_bias: [f64; 3],
    /// m/s²: the accelerometer's true bias at t = 0.
    pub accel_initial_bias: [f64; 3],
    /// Probability that a channel's sample is lost.
    pub dropout: f64,
    /// Seed of the measurement noise, the dropouts and the bias random walks.
    pub seed: u64,
    /// How the filter's accelerometer model reads the estimated vertical force (see the
    /// module documentation). Not a property of the physical IMU: the plant never reads it.
    pub vertical_force: VerticalForce,
}

/// How the accelerometer's measurement model reads the estimated vertical force (world Z)
/// of the disturbance states (see the module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerticalForce {
    /// A force on the vehicle, felt as R_bᵀ F / m (the model's own reading).
    #[default]
    Felt,
    /// The weight of a mass error Δm = −F_z / g, which no accelerometer feels.
    Weight,
}

impl ImuSpec {
    /// The defaults at `rate` (see the module documentation).
    pub fn default_at(rate: f64, seed: u64) -> Self {
        Self {
            rate,
            gyro_noise_density: 1.87e-4,
            gyro_bias_random_walk: 3.88e-5,
            accel_noise_density: 1.86e-3,
            accel_bias_random_walk: 6e-3,
            gyro_initial_bias: [0.0; 3],
            accel_initial_bias: [0.0; 3],
            dropout: 0.0,
            seed,
            vertical_force: VerticalForce::Felt,
        }
    }

    /// Discrete white-noise variance per channel: (N √rate)².
    pub fn noise_variance(&self) -> Vec<f64> {
        let g = self.gyro_noise_density.powi(2) * self.rate;
        let a = self.accel_noise_density.powi(2) * self.rate;
        vec![g, g, g, a, a, a]
    }

    /// Bias random-walk intensity per channel (unit per √s).
    pub fn bias_random_walk(&self) -> Vec<f64> {
        let (g, a) = (self.gyro_bias_random_walk, self.accel_bias_random_walk);
        vec![g, g, g, a, a, a]
    }
}

/// Gyroscope (rad/s) and accelerometer (m/s²) channels, body axes.
pub struct Imu {
    spec: ImuSpec,
    channels: Vec<Channel>,
    variance: Vec<f64>,
    random_walk: Vec<f64>,
    /// The plant-side biases now.
    bias: [f64; 6],
    noise: NoiseSource,
    model: Model,
    data: ModelData<f64>,
    xi_ddot: Vec<f64>,
    /// The measurement model's scratch in [`LANES`] lanes: model data, state, inputs,
    /// disturbance and ξ̈ (see [`Sensor::predict_many`]).
    lanes: (ModelData<Batch<LANES>>, [Vec<Batch<LANES>>; 4]),
    /// [`Sensor::predict_many`]'s scratch: each state's [`Tie`] to the first, the states
    /// evaluated, and each state's base motion (None where its batch failed).
    scratch: (Vec<Tie>, Vec<usize>, Vec<Option<BaseMotion>>),
    /// [`Imu::shift_accelerations`]' scratch: the disturbance components that differ, a unit
    /// disturbance, and the columns of ∂ξ̈/∂d.
    shift: (Vec<usize>, Vec<f64>, Vec<f64>),
    /// Whether the model's kinematics give R_b as [`rotation_zyx`] does (not with the planted
    /// printed-rotation defect), so that a batch's readings take R_b and ω from them.
    reuse_kinematics: bool,
}

/// What a reading needs at a state: the base origin's acceleration (world), R_b and the
/// world-frame angular velocity ω = T(Φ) Φ̇.
#[derive(Clone, Copy, Debug)]
struct BaseMotion {
    acceleration: [f64; 3],
    rotation: Matrix3<f64>,
    omega: Vector3<f64>,
}

impl Imu {
    /// An IMU on `model`'s vehicle (the model gives the estimator's measurement model).
    pub fn new(spec: ImuSpec, model: &Model) -> Self {
        let variance = spec.noise_variance();
        let channels = ["gyro_x", "gyro_y", "gyro_z"]
            .iter()
            .map(|n| Channel::new(*n, "rad/s"))
            .chain(
                ["accel_x", "accel_y", "accel_z"]
                    .iter()
                    .map(|n| Channel::new(*n, "m/s^2")),
            )
            .collect();
        let g = spec.gyro_initial_bias;
        let a = spec.accel_initial_bias;
        Self {
            noise: NoiseSource::new(&variance, spec.dropout, spec.seed),
            random_walk: spec.bias_random_walk(),
            bias: [g[0], g[1], g[2], a[0], a[1], a[2]],
            variance,
            channels,
            spec,
            model: model.clone(),
            data: model.data(),
            xi_ddot: vec![0.0; model.layout().nq()],
            lanes: (
                model.data(),
                [
                    model.layout().nx(),
                    model.layout().nu(),
                    model.layout().nq(),
                    model.layout().nq(),
                ]
                .map(|n| vec![Batch::splat(0.0); n]),
            ),
            scratch: (Vec::new(), Vec::new(), Vec::new()),
            shift: (Vec::new(), Vec::new(), Vec::new()),
            reuse_kinematics: !model.defects().printed_rotation,
        }
    }

    /// The IMU's physical parameters.
    pub fn spec(&self) -> &ImuSpec {
        &self.spec
    }

    /// The model's reading at `motion` with `context`'s disturbance and biases into `y`.
    fn model_reading(&self, motion: &BaseMotion, context: &MeasurementContext, y: &mut [f64]) {
        let gravity = self.model.gravity();
        reading(motion, gravity, y);
        if self.spec.vertical_force == VerticalForce::Weight {
            // The component form's force takes the position's indices (`Model::add_disturbance`).
            let z = self.model.layout().position_axes()[2];
            let f_z = context.disturbance.get(z).copied().unwrap_or(0.0);
            read_as_weight(motion, self.model.total_mass(), gravity, f_z, y);
        }
        for (v, b) in y.iter_mut().zip(context.bias) {
            *v += b;
        }
    }
}

avx_dispatch! {
    /// The model's accelerations for [`LANES`] states, compiled for AVX when the processor has
    /// it (the same results to the bit: IEEE arithmetic lane by lane, as in
    /// [`crate::model::integrate::Rk4::step_lanes`]).
    fn accelerations_lanes(
        model: &Model,
        x: &[Batch<LANES>],
        u: &[Batch<LANES>],
        dist: &[Batch<LANES>],
        data: &mut ModelData<Batch<LANES>>,
        acc: &mut [Batch<LANES>],
    ) -> Result<(), crate::model::ModelError> {
        model.accelerations_forced(x, u, Forcing::disturbed(dist), data, acc)
    }
}

avx_dispatch! {
    /// [`accelerations_lanes`] of the vehicle carrying a point payload, one mass per lane.
    fn payload_accelerations_lanes(
        model: &Model,
        x: &[Batch<LANES>],
        u: &[Batch<LANES>],
        dist: &[Batch<LANES>],
        payload: (&PointPayload, Batch<LANES>),
        data: &mut ModelData<Batch<LANES>>,
        acc: &mut [Batch<LANES>],
    ) -> Result<(), crate::model::ModelError> {
        let (point, mass) = payload;
        model.accelerations_forced(x, u, Forcing::disturbed(dist).with_payload(point, mass), data, acc)
    }
}

/// Lane l of every entry of `out` from `sources[l]`.
fn pack(out: &mut [Batch<LANES>], sources: [&[f64]; LANES]) {
    for (r, v) in out.iter_mut().enumerate() {
        *v = Batch(std::array::from_fn(|l| sources[l][r]));
    }
}

/// The base motion at state `x` with the base origin's `acceleration`: R_b and ω = T(Φ) Φ̇
/// from its Euler angles and their rates.
fn base_motion(x: &[f64], l: &StateLayout, acceleration: [f64; 3]) -> BaseMotion {
    let (phi, theta, psi) = (x[l.roll()], x[l.pitch()], x[l.yaw()]);
    let rates = Vector3::from_column_slice(&x[l.attitude_rate()]);
    BaseMotion {
        acceleration,
        rotation: rotation_zyx(phi, theta, psi),
        omega: euler_rate_matrix(theta, psi) * rates,
    }
}

/// Body rates R_bᵀ ω and specific force R_bᵀ (a + g e_z) into `y` (6 values).
fn reading(motion: &BaseMotion, gravity: f64, y: &mut [f64]) {
    let rt = motion.rotation.transpose();
    let omega_b = rt * motion.omega;
    let a = motion.acceleration;
    let f_b = rt * Vector3::new(a[0], a[1], a[2] + gravity);
    y[..3].copy_from_slice(omega_b.as_slice());
    y[3..6].copy_from_slice(f_b.as_slice());
}

/// `y`'s accelerometer part (a model reading, before the biases) re-read with the vertical
/// force `f_z` (world, N) as the weight of a mass error (see the module documentation):
/// f_w = (m f − R_bᵀ F_z e_z) / (m − F_z / g). NaN where that mass would not be positive.
fn read_as_weight(motion: &BaseMotion, mass: f64, gravity: f64, f_z: f64, y: &mut [f64]) {
    let corrected = mass - f_z / gravity;
    // R_bᵀ F_z e_z: F_z times R_b's third row.
    let felt = motion.rotation.row(2).transpose() * f_z;
    for (v, w) in y[3..6].iter_mut().zip(felt.iter()) {
        *v = if corrected > 0.0 {
            (mass * *v - w) / corrected
        } else {
            f64::NAN
        };
    }
}

/// How a state's accelerations relate to the first state's in [`Sensor::predict_many`]. The
/// filters' sigma points come with their centre first, and with a lower-triangular root whose
/// last columns are the disturbance, the position and the sensor's biases (see
/// `Ukf::passive_last_root`), many points differ from the centre only there.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Tie {
    /// Evaluated on its own.
    Own,
    /// The first's plant state, inputs and disturbance (only the biases differ): the first's
    /// accelerations, the same arithmetic on the same numbers (to the bit).
    Same,
    /// The first's inputs, configuration and velocities apart from the position, and possibly
    /// another disturbance: the first's accelerations plus (∂ξ̈/∂d) δd. ξ̈ depends on neither
    /// the position (uniform gravity) nor, beyond this affine term, on d, so this is the
    /// state's own acceleration in exact arithmetic and within rounding in floating point
    /// (the model's CoM arm (o + d) − o rounds with the position o).
    Shifted,
}

/// State `i`'s [`Tie`] to state 0.
fn tie(xs: &[&[f64]], contexts: &[MeasurementContext], layout: &StateLayout, i: usize) -> Tie {
    let bits = |a: &[f64], b: &[f64]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    };
    let (x, x0, p) = (xs[i], xs[0], layout.position());
    let (c, c0) = (&contexts[i], &contexts[0]);
    let tied = i > 0
        && x.len() == x0.len()
        && bits(&x[..p.start], &x0[..p.start])
        && bits(&x[p.end..], &x0[p.end..])
        && bits(c.inputs, c0.inputs)
        && c.disturbance.len() == c0.disturbance.len()
        && c.payload.map(|(_, m)| m.to_bits()) == c0.payload.map(|(_, m)| m.to_bits());
    if !tied {
        Tie::Own
    } else if bits(&x[p.clone()], &x0[p]) && bits(c.disturbance, c0.disturbance) {
        Tie::Same
    } else if c.payload.is_some() {
        // The disturbance Jacobian of the shift is the bare model's: with a payload the
        // state is evaluated on its own.
        Tie::Own
    } else {
        Tie::Shifted
    }
}

impl Imu {
    /// The base motion of every [`Tie::Shifted`] state from the first's (`first`): its R_b and
    /// ω (the same attitude and rates), its acceleration plus (∂ξ̈/∂d) δd, with ∂ξ̈/∂d at the
    /// first's configuration for the components that differ. If that fails they stay None
    /// (predicted one by one).
    fn shift_accelerations(
        &mut self,
        xs: &[&[f64]],
        contexts: &[MeasurementContext],
        layout: &StateLayout,
        ties: &[Tie],
        first: BaseMotion,
        acc_of: &mut [Option<BaseMotion>],
    ) {
        let (nq, position) = (layout.nq(), layout.position());
        let d0 = contexts[0].disturbance;
        let shifted = || (0..xs.len()).filter(|&i| ties[i] == Tie::Shifted);
        let (mut columns, mut unit, mut jacobian) = std::mem::take(&mut self.shift);
        columns.clear();
        columns.extend((0..d0.len()).filter(|&c| {
            shifted().any(|i| contexts[i].disturbance[c].to_bits() != d0[c].to_bits())
        }));
        unit.resize(nq, 0.0);
        jacobian.resize(nq * columns.len(), 0.0);
        let ok = columns.is_empty()
            || self
                .model
                .acceleration_disturbance_columns(
                    &xs[0][..nq],
                    &mut self.data,
                    &columns,
                    &mut unit,
                    &mut jacobian,
                )
                .is_ok();
        if ok {
            for i in shifted() {
                let mut acceleration = first.acceleration;
                for (&c, column) in columns.iter().zip(jacobian.chunks_exact(nq)) {
                    let delta = contexts[i].disturbance[c] - d0[c];
                    for (a, j) in acceleration.iter_mut().zip(&column[position.clone()]) {
                        *a += j * delta;
                    }
                }
                acc_of[i] = Some(BaseMotion {
                    acceleration,
                    ..first
                });
            }
        }
        self.shift = (columns, unit, jacobian);
    }
}

impl Sensor for Imu {
    fn name(&self) -> &str {
        "imu"
    }
    fn channels(&self) -> &[Channel] {
        &self.channels
    }
    fn period(&self) -> f64 {
        1.0 / self.spec.rate
    }
    fn noise_variance(&self) -> &[f64] {
        &self.variance
    }
    fn sample(&mut self, truth: &PlantSample, y: &mut [f64]) {
        let layout = StateLayout::from_nq(truth.state.len() / 2);
        let known = truth.base_acceleration.is_some();
        let a = truth.base_acceleration.unwrap_or([0.0; 3]);
        reading(&base_motion(truth.state, &layout, a), truth.gravity, y);
        for (v, b) in y.iter_mut().zip(&self.bias) {
            *v += b;
        }
        self.noise.corrupt(y);
        if !known {
            y[3..6].fill(f64::NAN);
        }
        let step = self.period().sqrt();
        for (b, s) in self.bias.iter_mut().zip(&self.random_walk) {
            *b += s * step * self.noise.standard_normal();
        }
    }
    fn predict(&mut self, x: &[f64], context: &MeasurementContext, y: &mut [f64]) {
        let layout = StateLayout::from_nq(x.len() / 2);
        let ok = match &context.payload {
            None => self.model.accelerations_forced(
                x,
                context.inputs,
                Forcing::disturbed(context.disturbance),
                &mut self.data,
                &mut self.xi_ddot,
            ),
            Some((point, mass)) => self.model.accelerations_forced(
                x,
                context.inputs,
                Forcing::disturbed(context.disturbance).with_payload(point, *mass),
                &mut self.data,
                &mut self.xi_ddot,
            ),
        }
        .is_ok();
        let a: [f64; 3] = if ok {
            // ξ̈ of the position coordinates: the acceleration of the base origin.
            self.xi_ddot[layout.position()]
                .try_into()
                .expect("three position coordinates")
        } else {
            [f64::NAN; 3]
        };
        self.model_reading(&base_motion(x, &layout, a), context, y);
    }
    /// The model's accelerations for [`LANES`] states at once (each lane bit-identical to
    /// [`Self::predict`]'s; a batch that fails is predicted one by one, which gives NaN
    /// readings for exactly the failing states). States tied to the first (`Tie`) take its
    /// accelerations instead of an evaluation of their own.
    fn predict_many(
        &mut self,
        xs: &[&[f64]],
        contexts: &[MeasurementContext],
        ys: &mut [&mut [f64]],
    ) {
        if xs.is_empty() {
            return;
        }
        let layout = StateLayout::from_nq(xs[0].len() / 2);
        let (mut ties, mut order, mut acc_of) = std::mem::take(&mut self.scratch);
        ties.clear();
        ties.extend((0..xs.len()).map(|i| tie(xs, contexts, &layout, i)));
        order.clear();
        order.extend((0..xs.len()).filter(|&i| ties[i] == Tie::Own));
        acc_of.clear();
        acc_of.resize(xs.len(), None);
        for chunk in order.chunks(LANES) {
            let lane = |l: usize| chunk[l.min(chunk.len() - 1)];
            let (data, [x, u, dist, acc]) = &mut self.lanes;
            pack(x, std::array::from_fn(|l| xs[lane(l)]));
            pack(u, std::array::from_fn(|l| contexts[lane(l)].inputs));
            pack(dist, std::array::from_fn(|l| contexts[lane(l)].disturbance));
            let payload = contexts[0].payload.map(|(point, _)| {
                let mass = Batch(std::array::from_fn(|l| {
                    contexts[lane(l)].payload.map_or(0.0, |(_, m)| m)
                }));
                (point, mass)
            });
            // A batch that fails is predicted one by one below (NaN readings for exactly
            // the failing states).
            let evaluated = match &payload {
                None => accelerations_lanes(&self.model, x, u, dist, data, acc),
                Some((point, mass)) => {
                    payload_accelerations_lanes(&self.model, x, u, dist, (point, *mass), data, acc)
                }
            };
            if evaluated.is_ok() {
                for (l, &i) in chunk.iter().enumerate() {
                    let acceleration =
                        std::array::from_fn(|k| acc[layout.position().start + k].0[l]);
                    // R_b and ω of the kinematics just evaluated: the same sin/cos and
                    // products of the same numbers as `base_motion`'s (lane by lane IEEE).
                    acc_of[i] = Some(if self.reuse_kinematics {
                        BaseMotion {
                            acceleration,
                            rotation: data.rot[0].map(|v| v.0[l]),
                            omega: data.omega[0].map(|v| v.0[l]),
                        }
                    } else {
                        base_motion(xs[i], &layout, acceleration)
                    });
                }
            }
        }
        if let (Some(first), true) = (acc_of[0], ties.contains(&Tie::Shifted)) {
            self.shift_accelerations(xs, contexts, &layout, &ties, first, &mut acc_of);
        }
        for i in 0..xs.len() {
            match acc_of[if ties[i] == Tie::Same { 0 } else { i }] {
                Some(motion) => self.model_reading(&motion, &contexts[i], ys[i]),
                None => self.predict(xs[i], &contexts[i], ys[i]),
            }
        }
        self.scratch = (ties, order, acc_of);
    }
    fn bias_states(&self) -> usize {
        6
    }
    fn bias_random_walk(&self) -> &[f64] {
        &self.random_walk
    }
}
