//! The sampled closed loop, one loop for every configuration: the plant steps at its own
//! rate; sensors sample at theirs; the estimator predicts and corrects at its period; the
//! controller updates at the control period, fed the estimate or (true-state feedback) the
//! truth through [`TrueState`]; inputs are held in between (zero-order hold). The same loop
//! flies the engine plant and, as a shadow, the analytic model (RK4 at the engine step).
//!
//! Order within a sample at time t: read the plant; stop if it diverged; sample the sensors
//! due; predict the estimate to t with the inputs held since the last sample and correct it
//! with each measurement in sensor order; at a control update, feed the controller; record;
//! step the plant to the next sample.

use super::Feedback;
use crate::control::reference::{ReferenceJets, ReferenceSchedule};
use crate::control::{ControlInput, ControlStatus, Controller, ControllerError};
use crate::estimate::{Estimate, EstimateError, Estimator, Measurement, TrueState, UpdateInfo};
use crate::model::integrate::Rk4;
use crate::model::{Model, ModelData, ModelError};
use crate::plant::actuated::{ActuatedPlant, ActuatorSample};
use crate::plant::{EnginePlant, LimitContact, PlantError};
use crate::sensor::full_state::FullState;
use crate::sensor::{PlantSample, Sensor};
use crate::sim::trace::{Divergence, DivergenceReason, EstimationTrace, SensorTrace, Trace};
use crate::vehicle::state::StateLayout;
use nalgebra::{DMatrix, DVector};

/// A plant the loop can fly.
pub trait LoopPlant {
    /// The state x (paper order).
    fn state(&mut self) -> Vec<f64>;
    /// World-frame acceleration of the base origin over the last step (m/s²); none before
    /// the first step.
    fn base_acceleration(&self) -> Option<[f64; 3]>;
    /// Gravity along −Z (m/s²).
    fn gravity(&self) -> f64;
    /// Advances the plant one step with `inputs` held over it.
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError>;
    /// Plant step (s).
    fn dt(&self) -> f64;
    /// What the actuators delivered and the wind, for plants that model them.
    fn actuator_sample(&self) -> Option<ActuatorSample> {
        None
    }
    /// Every contact of a joint with its hard stop so far (plants that have stops).
    fn limit_contacts(&self) -> Vec<LimitContact> {
        Vec::new()
    }
}

impl LoopPlant for EnginePlant {
    fn state(&mut self) -> Vec<f64> {
        EnginePlant::state(self)
    }
    fn base_acceleration(&self) -> Option<[f64; 3]> {
        EnginePlant::base_acceleration(self)
    }
    fn gravity(&self) -> f64 {
        self.config().gravity
    }
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError> {
        EnginePlant::step(self, inputs).map_err(LoopError::Plant)
    }
    fn dt(&self) -> f64 {
        self.config().dt
    }
    fn limit_contacts(&self) -> Vec<LimitContact> {
        EnginePlant::limit_contacts(self)
    }
}

impl LoopPlant for ActuatedPlant<'_> {
    fn state(&mut self) -> Vec<f64> {
        self.plant.state()
    }
    fn base_acceleration(&self) -> Option<[f64; 3]> {
        self.plant.base_acceleration()
    }
    fn gravity(&self) -> f64 {
        self.plant.config().gravity
    }
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError> {
        ActuatedPlant::step(self, inputs).map_err(LoopError::Plant)
    }
    fn dt(&self) -> f64 {
        self.plant.config().dt
    }
    fn actuator_sample(&self) -> Option<ActuatorSample> {
        ActuatedPlant::actuator_sample(self)
    }
    fn limit_contacts(&self) -> Vec<LimitContact> {
        self.plant.limit_contacts()
    }
}

/// The analytic model as a plant, integrated by RK4 with the inputs held over each step.
pub struct ModelPlant {
    model: Model,
    data: ModelData<f64>,
    rk: Rk4,
    x: Vec<f64>,
    dt: f64,
    acceleration: Option<[f64; 3]>,
}

impl ModelPlant {
    /// The model as a plant starting at state `x0`, stepped every `dt` seconds.
    pub fn new(model: &Model, x0: &[f64], dt: f64) -> Self {
        Self {
            model: model.clone(),
            data: model.data(),
            rk: Rk4::new(x0.len()),
            x: x0.to_vec(),
            dt,
            acceleration: None,
        }
    }
}

impl LoopPlant for ModelPlant {
    fn state(&mut self) -> Vec<f64> {
        self.x.clone()
    }
    fn base_acceleration(&self) -> Option<[f64; 3]> {
        self.acceleration
    }
    fn gravity(&self) -> f64 {
        self.model.gravity()
    }
    fn step(&mut self, inputs: &[f64]) -> Result<(), LoopError> {
        let v = self.model.layout().linear_velocity();
        let before = [self.x[v.start], self.x[v.start + 1], self.x[v.start + 2]];
        self.rk
            .step(&self.model, &mut self.data, &mut self.x, inputs, self.dt)
            .map_err(LoopError::Model)?;
        self.acceleration = Some(std::array::from_fn(|k| {
            (self.x[v.start + k] - before[k]) / self.dt
        }));
        Ok(())
    }
    fn dt(&self) -> f64 {
        self.dt
    }
}

/// Why a closed-loop run could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// The engine plant failed a step.
    #[error("engine plant: {0}")]
    Plant(PlantError),
    /// The model plant failed a step.
    #[error("model plant: {0}")]
    Model(ModelError),
    /// The controller failed.
    #[error("controller: {0}")]
    Controller(#[from] ControllerError),
    /// A period is not a whole number of the period it is counted in.
    #[error(
        "the {what} period {period} s is not a whole number of {base} periods of {base_period} s"
    )]
    Rates {
        /// What has the period ("control", "estimator", a sensor).
        what: String,
        /// s: its period.
        period: f64,
        /// What it is counted in ("engine step" or "estimator").
        base: &'static str,
        /// s: the period of `base`.
        base_period: f64,
    },
    /// The controller wrote the wrong number of inputs.
    #[error("controller '{controller}' wrote {got} inputs, the vehicle takes {expected}")]
    InputCount {
        /// The controller's name.
        controller: String,
        /// Inputs written.
        got: usize,
        /// Inputs the vehicle takes, n_r + n.
        expected: usize,
    },
}

/// A filter and the estimate it starts from.
pub struct EstimatorSetup {
    /// The filter.
    pub estimator: Box<dyn Estimator>,
    /// The estimate it starts from.
    pub initial: Estimate,
}

/// The components a run flies with. Build the default ones from an experiment with
/// [`crate::run::FromFile`], or supply your own.
pub struct Flight {
    /// The controller that computes the inputs.
    pub controller: Box<dyn Controller>,
    /// Every sensor on the vehicle (the estimator's, in the order it was built for).
    pub sensors: Vec<Box<dyn Sensor>>,
    /// The filter and its initial estimate, if one runs.
    pub estimator: Option<EstimatorSetup>,
    /// What the controller is fed: the filter's estimate, or the truth.
    pub feedback: Feedback,
    /// The setpoints the controller tracks over time.
    pub reference: ReferenceSchedule,
    /// Per sensor: engine steps between taking a measurement and handing it to the
    /// estimator (a plant-side effect; empty for none).
    pub sensor_latency: Vec<usize>,
}

/// What the loop records besides the trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopOptions {
    /// Record the estimator's consistency figures (NEES at every sample, the covariance's
    /// smallest eigenvalue and asymmetry every 100th); campaigns that do not report them skip
    /// them.
    pub consistency: bool,
    /// Keep every sample's rows in the trace. Off, a run of any length flies in constant
    /// memory: the trace then holds no rows, only where and why it diverged and the
    /// estimator's running figures (smallest eigenvalue, asymmetry, step time); a
    /// [`SampleObserver`] given to [`fly_observed`] sees every sample instead.
    pub keep_samples: bool,
}

impl Default for LoopOptions {
    /// Everything recorded and kept.
    fn default() -> Self {
        Self {
            consistency: true,
            keep_samples: true,
        }
    }
}

/// One sample of a run, as the loop records it (the rows of a [`Trace`] at one time).
#[derive(Clone, Copy, Debug)]
pub struct LoopSample<'a> {
    /// s
    pub time: f64,
    /// True plant state (paper order).
    pub truth: &'a [f64],
    /// The reference's setpoint x*(t) at this sample's time (the controller's is the one of
    /// its last update, held).
    pub setpoint: &'a [f64],
    /// Inputs commanded from this sample on.
    pub inputs: &'a [f64],
    /// The filter's estimate after this sample's updates, when one runs.
    pub estimate: Option<&'a Estimate>,
}

/// Sees every sample of a run as it is flown (for runs too long to keep, or to stream
/// them out); any `FnMut(&LoopSample)` is one.
pub trait SampleObserver {
    /// Called with each sample of the run, in time order.
    fn observe(&mut self, sample: &LoopSample<'_>);
}

impl<F: FnMut(&LoopSample<'_>)> SampleObserver for F {
    fn observe(&mut self, sample: &LoopSample<'_>) {
        self(sample)
    }
}

/// `period` as a whole number of `base_period`s.
fn whole_multiple(
    what: impl Into<String>,
    period: f64,
    base: &'static str,
    base_period: f64,
) -> Result<usize, LoopError> {
    let ratio = period / base_period;
    let n = ratio.round() as usize;
    if n == 0 || (ratio - n as f64).abs() > 1e-9 * n as f64 {
        return Err(LoopError::Rates {
            what: what.into(),
            period,
            base,
            base_period,
        });
    }
    Ok(n)
}

/// Bounds beyond which a run is declared diverged: tilt beyond 80° (near the Euler
/// singularity, and no hovering vehicle recovers from it), 1 km from the origin, or a
/// non-finite state.
fn divergence(layout: &StateLayout, t: f64, x: &[f64]) -> Option<Divergence> {
    let named = |i: usize, reason| {
        Some(Divergence {
            time: t,
            channel: Some(layout.channel_name(i)),
            value: Some(x[i]),
            reason,
        })
    };
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return named(i, DivergenceReason::NonFinite);
    }
    for i in layout.tilt() {
        if x[i].abs() > 80f64.to_radians() {
            return named(i, DivergenceReason::Tilt);
        }
    }
    for i in layout.position() {
        if x[i].abs() > 1e3 {
            return named(i, DivergenceReason::Distance);
        }
    }
    None
}

/// The disturbance estimate in component form from the extra states of an estimate.
fn disturbance_components(estimate: &Estimate, nx: usize, selected: &[usize], out: &mut [f64]) {
    out.fill(0.0);
    for (k, &c) in selected.iter().enumerate() {
        out[c] = estimate.x[nx + k];
    }
}

/// The unit of each extra state of `aug`: N for a disturbance force (the first three
/// components), N m for a base or joint torque, and for a sensor's bias its channel's unit
/// (bias k offsets channel k: [`Sensor::bias_random_walk`]).
fn augmented_units(
    layout: &StateLayout,
    aug: &crate::estimate::Augmentation,
    sensors: &[Box<dyn Sensor>],
) -> Vec<&'static str> {
    let force = layout.position();
    let disturbance = aug
        .disturbance
        .iter()
        .map(|c| if force.contains(c) { "N" } else { "N m" });
    let biases = aug.sensor_bias.iter().flat_map(|&(s, n)| {
        let channels = sensors.get(s).map_or(&[][..], |s| s.channels());
        (0..n).map(move |k| channels.get(k).map_or("", |c| c.unit))
    });
    let payload = aug.payload.then_some("kg");
    disturbance.chain(payload).chain(biases).collect()
}

/// The estimator's running state inside the loop.
struct Filter {
    estimator: Box<dyn Estimator>,
    estimate: Option<Estimate>,
    disturbance: Vec<usize>,
    trace: EstimationTrace,
    busy: std::time::Duration,
    steps: u32,
    /// Whether the loop checks each estimate the estimator hands back (see
    /// [`Estimator::checks_own_covariance`]), the layout naming its channels, and the
    /// factorization's scratch.
    check: bool,
    /// Keep the per-sample rows ([`LoopOptions::keep_samples`]).
    keep: bool,
    layout: StateLayout,
    scratch: (nalgebra::DMatrix<f64>, Vec<f64>),
}

/// Why a filter step stopped the run.
enum StepFailure {
    /// The estimator reported an error.
    Estimator(EstimateError),
    /// The estimator handed back an estimate the loop cannot use.
    Fault { channel: String, problem: String },
}

/// Flies `plant` (already at its initial state) with `flight` for `duration` seconds.
pub fn fly<P: LoopPlant + ?Sized>(
    plant: &mut P,
    flight: &mut Flight,
    layout: StateLayout,
    duration: f64,
    options: LoopOptions,
) -> Result<Trace, LoopError> {
    fly_observed(
        plant,
        flight,
        layout,
        duration,
        options,
        &mut |_: &LoopSample<'_>| {},
    )
}

/// [`fly`], handing every sample to `observer` as it is recorded.
pub fn fly_observed<P: LoopPlant + ?Sized>(
    plant: &mut P,
    flight: &mut Flight,
    layout: StateLayout,
    duration: f64,
    options: LoopOptions,
    observer: &mut dyn SampleObserver,
) -> Result<Trace, LoopError> {
    let mut trace = fly_samples(plant, flight, layout, duration, options, observer)?;
    trace.limit_contacts = plant.limit_contacts();
    Ok(trace)
}

/// The loop of [`fly_observed`], sample by sample (the order in the module documentation).
fn fly_samples<P: LoopPlant + ?Sized>(
    plant: &mut P,
    flight: &mut Flight,
    layout: StateLayout,
    duration: f64,
    options: LoopOptions,
    observer: &mut dyn SampleObserver,
) -> Result<Trace, LoopError> {
    let rates = LoopRates::new(plant.dt(), flight, duration)?;
    let mut trace = empty_trace(flight, rates.tick);
    let mut filter = start_filter(flight, layout, options);
    let mut truth_feed = (flight.feedback == Feedback::Truth)
        .then(|| TruthFeed::new(&layout, flight.controller.period()));
    if flight.feedback == Feedback::Estimate && filter.is_none() {
        return Err(LoopError::Controller(ControllerError::Other {
            controller: flight.controller.name().to_string(),
            time: 0.0,
            source: "estimate feedback needs an estimator".into(),
        }));
    }
    let mut bank = SensorBank::new(flight, &rates);
    let mut held = HeldCommand::new(&layout);
    // The reference at each sample's own time (between control updates the controller's
    // setpoint is held; the tracking error is against the reference now).
    let mut setpoint_now = vec![0.0; layout.nx()];
    let gravity = plant.gravity();
    for k in 0..=rates.ticks {
        let t = k as f64 * rates.tick;
        let x = plant.state();
        if let Some(d) = divergence(&layout, t, &x) {
            trace.diverged = Some(d);
            break;
        }
        let sample = PlantSample {
            time: t,
            state: &x,
            base_acceleration: plant.base_acceleration(),
            gravity,
        };
        let keep = options.keep_samples;
        if let Some(fault) = bank.sample(&mut flight.sensors, &sample, k, &mut trace, keep) {
            trace.diverged = Some(fault);
            return Ok(finish(trace, filter));
        }
        if let Some(f) = filter.as_mut() {
            let step = filter_step(f, flight, &mut bank.y, &bank.sampled, &held.inputs, k, t);
            if let Err(failure) = step {
                trace.diverged = Some(filter_failure(f, failure, t));
                break;
            }
            let e = f
                .estimate
                .as_ref()
                .expect("a filter step that succeeded left an estimate");
            let full = k == rates.ticks || k % 100 == 0;
            record_estimate(&mut f.trace, e, &x, layout.nx(), options, full);
        }
        if k % rates.per_control == 0 {
            let fed = match truth_feed.as_mut() {
                Some(feed) => Fed::Truth(feed),
                None => Fed::Filter(filter.as_ref()),
            };
            if let Some(fault) = held.update(flight, &layout, fed, &sample, t)? {
                trace.diverged = Some(fault);
                return Ok(finish(trace, filter));
            }
        }
        flight
            .reference
            .setpoint_into(&layout, t, &mut setpoint_now);
        observer.observe(&LoopSample {
            time: t,
            truth: &x,
            setpoint: &setpoint_now,
            inputs: &held.inputs,
            estimate: filter.as_ref().and_then(|f| f.estimate.as_ref()),
        });
        if options.keep_samples {
            keep_sample(
                &mut trace,
                x,
                &setpoint_now,
                &held,
                plant.actuator_sample(),
                t,
            );
        }
        if k == rates.ticks {
            break;
        }
        if let Some(fault) = step_plant(plant, &held.inputs, rates.per_tick, t, &mut bank) {
            trace.diverged = Some(fault);
            return Ok(finish(trace, filter));
        }
    }
    Ok(finish(trace, filter))
}

/// How often each part of the loop runs: the estimator's tick in engine steps, the control
/// period and each sensor's in ticks, and the number of ticks flown.
struct LoopRates {
    tick: f64,
    per_tick: usize,
    per_control: usize,
    per_sample: Vec<usize>,
    ticks: usize,
}

impl LoopRates {
    fn new(plant_dt: f64, flight: &Flight, duration: f64) -> Result<Self, LoopError> {
        let control_dt = flight.controller.period();
        let tick = flight
            .estimator
            .as_ref()
            .map_or(control_dt, |e| e.estimator.period());
        let per_tick = whole_multiple("estimator", tick, "engine step", plant_dt)?;
        let per_control = whole_multiple("control", control_dt, "estimator", tick)?;
        let mut per_sample = Vec::with_capacity(flight.sensors.len());
        for s in &flight.sensors {
            per_sample.push(whole_multiple(
                format!("sensor '{}'", s.name()),
                s.period(),
                "estimator",
                tick,
            )?);
        }
        Ok(Self {
            tick,
            per_tick,
            per_control,
            per_sample,
            ticks: (duration / tick).round() as usize,
        })
    }
}

/// A trace with one measurement series per sensor and nothing recorded yet.
fn empty_trace(flight: &Flight, tick: f64) -> Trace {
    Trace {
        sample_period: tick,
        measurements: flight
            .sensors
            .iter()
            .map(|s| SensorTrace {
                sensor: s.name().to_string(),
                channels: s.channels().to_vec(),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    }
}

/// The flight's filter (taken out of it) with its trace started, if one runs.
fn start_filter(flight: &mut Flight, layout: StateLayout, options: LoopOptions) -> Option<Filter> {
    let EstimatorSetup { estimator, initial } = flight.estimator.take()?;
    let aug = estimator.augmentation();
    Some(Filter {
        trace: EstimationTrace {
            estimator: estimator.name().to_string(),
            min_eigenvalue: f64::INFINITY,
            augmented_names: aug.names.clone(),
            augmented_units: augmented_units(&layout, &aug, &flight.sensors),
            ..Default::default()
        },
        disturbance: aug.disturbance.clone(),
        check: !estimator.checks_own_covariance(),
        keep: options.keep_samples,
        estimator,
        estimate: Some(initial),
        busy: std::time::Duration::ZERO,
        steps: 0,
        layout,
        scratch: (nalgebra::DMatrix::zeros(0, 0), Vec::new()),
    })
}

/// The run's end when the filter fails: the estimator's error, or an estimate the loop
/// cannot use, named.
fn filter_failure(f: &mut Filter, failure: StepFailure, t: f64) -> Divergence {
    let (channel, reason) = match failure {
        StepFailure::Estimator(e) => (None, DivergenceReason::Estimator(e.to_string())),
        StepFailure::Fault { channel, problem } => {
            let message = format!(
                "estimator '{}' returned {problem} at {channel}",
                f.estimator.name()
            );
            (Some(channel), DivergenceReason::Fault(message))
        }
    };
    f.trace.failure = Some(reason.to_string());
    Divergence {
        time: t,
        channel,
        value: None,
        reason,
    }
}

/// A plant sample kept for a sensor's latency: time, state, base acceleration.
type LateSample = (f64, Vec<f64>, Option<[f64; 3]>);

/// The sensors' schedule and latest measurements, and (when some sensor has a latency) the
/// plant's recent samples, newest last.
struct SensorBank {
    per_sample: Vec<usize>,
    latency: Vec<usize>,
    max_latency: usize,
    history: std::collections::VecDeque<LateSample>,
    /// Each sensor's latest measurement, and whether it was taken at this tick.
    y: Vec<Vec<f64>>,
    sampled: Vec<bool>,
}

impl SensorBank {
    fn new(flight: &Flight, rates: &LoopRates) -> Self {
        let latency: Vec<usize> = (0..flight.sensors.len())
            .map(|s| flight.sensor_latency.get(s).copied().unwrap_or(0))
            .collect();
        let max_latency = latency.iter().copied().max().unwrap_or(0);
        Self {
            per_sample: rates.per_sample.clone(),
            latency,
            max_latency,
            history: std::collections::VecDeque::with_capacity(max_latency + 1),
            y: flight
                .sensors
                .iter()
                .map(|s| vec![0.0; s.channels().len()])
                .collect(),
            sampled: vec![false; flight.sensors.len()],
        }
    }

    /// Samples every sensor due at tick `k` (a late one from the kept samples); a sensor
    /// fault ends the run.
    fn sample(
        &mut self,
        sensors: &mut [Box<dyn Sensor>],
        sample: &PlantSample<'_>,
        k: usize,
        trace: &mut Trace,
        keep: bool,
    ) -> Option<Divergence> {
        let t = sample.time;
        if self.max_latency > 0 && self.history.is_empty() {
            self.history
                .push_back((t, sample.state.to_vec(), sample.base_acceleration));
        }
        for (s, sensor) in sensors.iter_mut().enumerate() {
            self.sampled[s] = k.is_multiple_of(self.per_sample[s]);
            if !self.sampled[s] {
                continue;
            }
            if self.latency[s] > 0 {
                let i = self.history.len().saturating_sub(1 + self.latency[s]);
                let (time, state, acceleration) = &self.history[i];
                let late = PlantSample {
                    time: *time,
                    state,
                    base_acceleration: *acceleration,
                    gravity: sample.gravity,
                };
                sensor.sample(&late, &mut self.y[s]);
            } else {
                sensor.sample(sample, &mut self.y[s]);
            }
            let channels = &trace.measurements[s].channels;
            if let Some(fault) = sensor_fault(sensor.as_ref(), channels, t, &self.y[s]) {
                return Some(fault);
            }
            if keep {
                trace.measurements[s].time.push(t);
                trace.measurements[s].values.push(self.y[s].clone());
            }
        }
        None
    }

    /// Keeps the plant's sample at `time` for the sensors' latency (only when one has).
    fn keep<P: LoopPlant + ?Sized>(&mut self, time: f64, plant: &mut P) {
        if self.max_latency > 0 {
            self.history
                .push_back((time, plant.state(), plant.base_acceleration()));
            if self.history.len() > self.max_latency + 1 {
                self.history.pop_front();
            }
        }
    }
}

/// Steps the plant through one tick with `inputs` held; an engine failure ends the run.
fn step_plant<P: LoopPlant + ?Sized>(
    plant: &mut P,
    inputs: &[f64],
    per_tick: usize,
    t: f64,
    bank: &mut SensorBank,
) -> Option<Divergence> {
    let plant_dt = plant.dt();
    for step in 0..per_tick {
        if let Err(e) = plant.step(inputs) {
            return Some(Divergence {
                time: t,
                channel: None,
                value: None,
                reason: DivergenceReason::Plant(e.to_string()),
            });
        }
        bank.keep(t + (step + 1) as f64 * plant_dt, plant);
    }
    None
}

/// True-state feedback: a perfect full-state sensor and an estimator that takes its word.
struct TruthFeed {
    feed: TrueState,
    sensor: FullState,
    estimate: Estimate,
    truth: Vec<f64>,
}

impl TruthFeed {
    fn new(layout: &StateLayout, control_dt: f64) -> Self {
        Self {
            feed: TrueState::new(control_dt),
            sensor: FullState::new(layout, control_dt),
            estimate: Estimate {
                x: DVector::zeros(layout.nx()),
                p: DMatrix::zeros(0, 0),
            },
            truth: vec![0.0; layout.nx()],
        }
    }

    /// The state the controller is fed at `t`: the truth, through the feed.
    fn state(
        &mut self,
        sample: &PlantSample<'_>,
        inputs: &[f64],
        t: f64,
    ) -> Result<&[f64], LoopError> {
        self.sensor.sample(sample, &mut self.truth);
        let taken = std::mem::replace(
            &mut self.estimate,
            Estimate {
                x: DVector::zeros(0),
                p: DMatrix::zeros(0, 0),
            },
        );
        let m = Measurement {
            index: 0,
            sensor: &mut self.sensor,
            y: &self.truth,
            inputs,
        };
        let (e, _) = self
            .feed
            .update(taken, m, t)
            .map_err(|e| ControllerError::Other {
                controller: "true-state feedback".into(),
                time: t,
                source: Box::new(e),
            })?;
        self.estimate = e;
        Ok(self.estimate.x.as_slice())
    }
}

/// What feeds the controller: the truth, or the filter's estimate.
enum Fed<'a> {
    Truth(&'a mut TruthFeed),
    Filter(Option<&'a Filter>),
}

/// The controller's command, held between control updates, with the reference and the
/// disturbance estimate it was computed from.
struct HeldCommand {
    inputs: Vec<f64>,
    reference: Vec<f64>,
    /// The reference's derivatives at the last update.
    jets: ReferenceJets,
    disturbance: Vec<f64>,
    status: ControlStatus,
}

impl HeldCommand {
    fn new(layout: &StateLayout) -> Self {
        Self {
            inputs: vec![0.0; layout.nu()],
            reference: vec![0.0; layout.nx()],
            jets: ReferenceJets::zeros(layout.n_joints),
            disturbance: vec![0.0; layout.nq()],
            status: ControlStatus::default(),
        }
    }

    /// A control update at `t`; non-finite inputs end the run.
    fn update(
        &mut self,
        flight: &mut Flight,
        layout: &StateLayout,
        fed: Fed<'_>,
        sample: &PlantSample<'_>,
        t: f64,
    ) -> Result<Option<Divergence>, LoopError> {
        let nx = layout.nx();
        flight
            .reference
            .setpoint_into(layout, t, &mut self.reference);
        flight.reference.jets_into(t, &mut self.jets);
        let (state, has_disturbance): (&[f64], bool) = match fed {
            Fed::Truth(feed) => (feed.state(sample, &self.inputs, t)?, false),
            Fed::Filter(Some(f)) => {
                let e = f.estimate.as_ref().expect("the filter has an estimate");
                disturbance_components(e, nx, &f.disturbance, &mut self.disturbance);
                (&e.x.as_slice()[..nx], !f.disturbance.is_empty())
            }
            Fed::Filter(None) => unreachable!("estimate feedback without a filter is refused"),
        };
        let input = ControlInput {
            time: t,
            state,
            disturbance: has_disturbance.then_some(self.disturbance.as_slice()),
            reference: &self.reference,
            derivatives: &self.jets,
        };
        self.status = flight.controller.update(&input, &mut self.inputs)?;
        check_inputs(flight.controller.as_ref(), &self.inputs, layout.nu())?;
        Ok(non_finite_input(
            flight.controller.as_ref(),
            t,
            &self.inputs,
            layout.n_rotors,
        ))
    }
}

/// Keeps one sample's rows in the trace.
fn keep_sample(
    trace: &mut Trace,
    x: Vec<f64>,
    setpoint: &[f64],
    held: &HeldCommand,
    actuators: Option<ActuatorSample>,
    t: f64,
) {
    trace.time.push(t);
    trace.truth.push(x);
    trace.setpoint.push(setpoint.to_vec());
    trace.inputs.push(held.inputs.clone());
    trace.saturated.push(held.status.saturated);
    trace.uncancelled.push(held.status.uncancelled);
    if let Some(a) = actuators {
        trace.actuators.push(a);
    }
}

fn check_inputs(controller: &dyn Controller, inputs: &[f64], nu: usize) -> Result<(), LoopError> {
    if inputs.len() != nu {
        return Err(LoopError::InputCount {
            controller: controller.name().to_string(),
            got: inputs.len(),
            expected: nu,
        });
    }
    Ok(())
}

/// Name of input `j` of F = [T₁ … T_{n_r}, τ₁ … τ_n].
fn input_name(j: usize, n_rotors: usize) -> String {
    match j.checked_sub(n_rotors) {
        None => format!("rotor_{}", j + 1),
        Some(k) => format!("joint_{}", k + 1),
    }
}

/// A controller's non-finite input as the fault that stops the run (None when every input
/// is a number).
fn non_finite_input(
    controller: &dyn Controller,
    time: f64,
    inputs: &[f64],
    n_rotors: usize,
) -> Option<Divergence> {
    let j = inputs.iter().position(|v| !v.is_finite())?;
    Some(Divergence {
        time,
        channel: Some(input_name(j, n_rotors)),
        value: Some(inputs[j]),
        reason: DivergenceReason::Fault(format!(
            "controller '{}' returned {} for input {}, not a finite number",
            controller.name(),
            inputs[j],
            input_name(j, n_rotors)
        )),
    })
}

/// A sensor's measurement the loop cannot use, as the fault that stops the run (None when
/// it is usable): its declared channels changed from the `recorded` ones the run started
/// with (the channel named is the first one that differs), or a value is infinite (NaN is
/// a lost channel and allowed).
fn sensor_fault(
    sensor: &dyn Sensor,
    recorded: &[crate::sensor::Channel],
    time: f64,
    y: &[f64],
) -> Option<Divergence> {
    let declared = sensor.channels();
    let fault = |channel: String, problem: String, value: Option<f64>| Divergence {
        time,
        channel: Some(channel.clone()),
        value,
        reason: DivergenceReason::Fault(format!(
            "sensor '{}' {problem} (channel {channel})",
            sensor.name()
        )),
    };
    if declared.len() != y.len() {
        let first = (0..declared.len().max(y.len()))
            .find(|&i| declared.get(i).map(|c| &c.name) != recorded.get(i).map(|c| &c.name))
            .unwrap_or(declared.len().min(y.len()));
        let channel = declared
            .get(first)
            .or_else(|| recorded.get(first))
            .map_or_else(|| format!("#{}", first + 1), |c| c.name.clone());
        return Some(fault(
            channel,
            format!(
                "now declares {} channels; its measurements have {}",
                declared.len(),
                y.len()
            ),
            None,
        ));
    }
    let i = y.iter().position(|v| v.is_infinite())?;
    Some(fault(
        declared[i].name.clone(),
        format!("returned {}, neither a number nor NaN (lost)", y[i]),
        Some(y[i]),
    ))
}

/// What is wrong with an estimate an estimator handed back: (channel, problem), or None.
/// Checked for estimators that do not check their own covariance: the mean finite, P square
/// of the mean's size and finite, symmetric (to 1e-9 of √(P_ii P_jj): round-off of a
/// symmetric update is 1e-16) and positive definite (the model's Cholesky factorization,
/// [`crate::model::cholesky_solve_in_place`], into `scratch`, no allocation once sized).
fn estimate_fault(
    e: &Estimate,
    layout: StateLayout,
    scratch: &mut (nalgebra::DMatrix<f64>, Vec<f64>),
) -> Option<(String, String)> {
    let n = e.x.len();
    let name = |i: usize| {
        if i < layout.nx() {
            layout.channel_name(i)
        } else {
            format!("augmented state {}", i - layout.nx())
        }
    };
    if e.p.nrows() != n || e.p.ncols() != n {
        return Some((
            "P".into(),
            format!(
                "a {}×{} covariance for {n} states",
                e.p.nrows(),
                e.p.ncols()
            ),
        ));
    }
    if let Some(i) = e.x.iter().position(|v| !v.is_finite()) {
        return Some((name(i), format!("a non-finite estimate ({})", e.x[i])));
    }
    for i in 0..n {
        for j in 0..=i {
            let (a, b) = (e.p[(i, j)], e.p[(j, i)]);
            if !(a.is_finite() && b.is_finite()) {
                return Some((
                    format!("P[{}, {}]", name(i), name(j)),
                    format!("a non-finite covariance ({a})"),
                ));
            }
            let scale = (e.p[(i, i)].abs() * e.p[(j, j)].abs()).sqrt();
            if (a - b).abs() > 1e-9 * scale {
                return Some((
                    format!("P[{}, {}]", name(i), name(j)),
                    format!("a covariance that is not symmetric ({a} against {b})"),
                ));
            }
        }
    }
    let (a, rhs) = scratch;
    if a.nrows() != n {
        *a = nalgebra::DMatrix::zeros(n, n);
        *rhs = vec![0.0; n];
    }
    a.copy_from(&e.p);
    rhs.fill(0.0);
    match crate::model::cholesky_solve_in_place(a, rhs) {
        Ok(()) => None,
        Err(k) => Some((
            name(k),
            format!("a covariance that is not positive definite (pivot {k})"),
        )),
    }
}

/// Predicts the filter to `t` (from the second sample on) and corrects it with every
/// measurement taken at this sample, in sensor order.
fn filter_step(
    f: &mut Filter,
    flight: &mut Flight,
    y: &mut [Vec<f64>],
    sampled: &[bool],
    inputs: &[f64],
    k: usize,
    t: f64,
) -> Result<(), StepFailure> {
    let Some(mut e) = f.estimate.take() else {
        unreachable!("the loop stops when the filter fails");
    };
    let started = std::time::Instant::now();
    let check = |f: &mut Filter, e: &Estimate| match f.check {
        false => Ok(()),
        true => match estimate_fault(e, f.layout, &mut f.scratch) {
            None => Ok(()),
            Some((channel, problem)) => Err(StepFailure::Fault { channel, problem }),
        },
    };
    if k > 0 {
        e = f
            .estimator
            .predict(e, inputs, t)
            .map_err(StepFailure::Estimator)?;
        check(f, &e)?;
    }
    let mut total = UpdateInfo::NONE;
    for (s, sensor) in flight.sensors.iter_mut().enumerate() {
        if !sampled[s] {
            continue;
        }
        let m = Measurement {
            index: s,
            sensor: sensor.as_mut(),
            y: &y[s],
            inputs,
        };
        let (next, info) = f
            .estimator
            .update(e, m, t)
            .map_err(StepFailure::Estimator)?;
        check(f, &next)?;
        e = next;
        total.nis += info.nis;
        total.channels += info.channels;
    }
    f.busy += started.elapsed();
    f.steps += 1;
    if f.keep {
        f.trace.nis.push((total.nis, total.channels));
    }
    f.estimate = Some(e);
    Ok(())
}

/// Records the estimate of one sample (and the consistency figures when asked; the
/// eigenvalue and asymmetry only when `full`; the rows only when kept).
fn record_estimate(
    tr: &mut EstimationTrace,
    e: &Estimate,
    x: &[f64],
    nx: usize,
    options: LoopOptions,
    full: bool,
) {
    let n = e.x.len();
    if options.consistency {
        // Definiteness is checked at every sample by the NEES Cholesky (a failure gives an
        // infinite NEES, and the filter itself fails at its next factorization); the smallest
        // eigenvalue and the asymmetry are sampled every 100th (an eigen-decomposition costs
        // as much as a fifth of a filter step).
        if full {
            let eig = e.p.clone().symmetric_eigen().eigenvalues.min();
            tr.min_eigenvalue = tr.min_eigenvalue.min(eig);
            tr.max_asymmetry = tr.max_asymmetry.max((&e.p - e.p.transpose()).amax());
        }
        if options.keep_samples {
            let err = DVector::from_fn(nx, |i, _| e.x[i] - x[i]);
            let pxx = e.p.view((0, 0), (nx, nx)).into_owned();
            let nees = pxx
                .cholesky()
                .map(|c| err.dot(&c.solve(&err)))
                .unwrap_or(f64::INFINITY);
            tr.nees.push(nees);
        }
    }
    if !options.keep_samples {
        return;
    }
    tr.estimate.push(e.x.iter().take(nx).copied().collect());
    tr.variance.push((0..nx).map(|i| e.p[(i, i)]).collect());
    tr.augmented.push(e.x.iter().skip(nx).copied().collect());
    tr.augmented_variance
        .push((nx..n).map(|i| e.p[(i, i)]).collect());
}

fn finish(mut trace: Trace, filter: Option<Filter>) -> Trace {
    if let Some(f) = filter {
        let mut tr = f.trace;
        tr.step_micros = if f.steps > 0 {
            f.busy.as_secs_f64() * 1e6 / f64::from(f.steps)
        } else {
            0.0
        };
        trace.estimation = Some(tr);
    }
    trace
}
