//! Bad numbers from user code (a controller's non-finite input, an estimator's bad
//! covariance, a sensor's changed channel count or infinite reading) stop the run as a fault
//! naming the time, the component and the channel, recorded in the outcome; a campaign counts such trials as `failed`, not as a crash.

mod common;

use common::experiment;
use muav_validate::campaign::{run_campaign_with, CampaignSpec, Outcome};
use muav_validate::control::{ControlInput, ControlStatus, Controller, ControllerError};
use muav_validate::estimate::{Estimate, EstimateError, Estimator, Measurement, UpdateInfo};
use muav_validate::experiment::{Experiment, Feedback};
use muav_validate::model::Model;
use muav_validate::run::{
    file_controller, file_estimator, file_sensors, run_experiment_with, Components, RunError,
    RunOptions,
};
use muav_validate::sensor::{Channel, MeasurementContext, PlantSample, Sensor};
use muav_validate::sim::closed_loop::EstimatorSetup;
use muav_validate::sim::trace::DivergenceReason;

/// The file's controller, until `after` s: then NaN on the second rotor.
struct NanAfter {
    inner: Box<dyn Controller>,
    after: f64,
}

impl Controller for NanAfter {
    fn name(&self) -> &str {
        "nan-after"
    }
    fn period(&self) -> f64 {
        self.inner.period()
    }
    fn update(
        &mut self,
        input: &ControlInput,
        out: &mut [f64],
    ) -> Result<ControlStatus, ControllerError> {
        let status = self.inner.update(input, out)?;
        if input.time >= self.after {
            out[1] = f64::NAN;
        }
        Ok(status)
    }
}

struct WithNan;
impl Components for WithNan {
    fn controller(&self, exp: &Experiment, model: &Model) -> Result<Box<dyn Controller>, RunError> {
        Ok(Box::new(NanAfter {
            inner: file_controller(exp, model)?,
            after: 1.0,
        }))
    }
}

#[test]
fn a_controller_returning_nan_stops_the_run_naming_time_component_and_channel() {
    let exp = experiment("hover_gust.toml");
    let out = run_experiment_with(&exp, &WithNan, RunOptions::new(Feedback::Truth)).unwrap();
    let d = out.diverged.expect("the run stops");
    assert!((d.time - 1.0).abs() < 1e-9, "t = {}", d.time);
    assert_eq!(d.channel.as_deref(), Some("rotor_2"));
    let DivergenceReason::Fault(message) = &d.reason else {
        panic!("{:?}", d.reason)
    };
    assert!(
        message.contains("nan-after") && message.contains("NaN"),
        "{message}"
    );
    assert!(!out.passed);
    assert!(out.engine.inputs.iter().flatten().all(|u| u.is_finite()));
}

/// Wraps the file's estimator and corrupts its covariance from `after` s on.
struct Corrupting {
    inner: Box<dyn Estimator>,
    after: f64,
    asymmetric: bool,
}

impl Corrupting {
    fn corrupt(&self, mut e: Estimate, time: f64) -> Estimate {
        if time >= self.after {
            if self.asymmetric {
                e.p[(0, 3)] += 1.0;
            } else {
                e.p[(4, 4)] = -1e-3;
            }
        }
        e
    }
}

impl Estimator for Corrupting {
    fn name(&self) -> &str {
        "corrupting"
    }
    fn period(&self) -> f64 {
        self.inner.period()
    }
    fn augmentation(&self) -> muav_validate::estimate::Augmentation {
        self.inner.augmentation()
    }
    fn predict(
        &mut self,
        e: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        let e = self.inner.predict(e, inputs, time)?;
        Ok(self.corrupt(e, time))
    }
    fn update(
        &mut self,
        e: Estimate,
        m: Measurement,
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        let (e, info) = self.inner.update(e, m, time)?;
        Ok((self.corrupt(e, time), info))
    }
}

struct WithCorrupting(bool);
impl Components for WithCorrupting {
    fn estimator(
        &self,
        exp: &Experiment,
        model: &Model,
        sensors: &mut [Box<dyn Sensor>],
    ) -> Result<Option<EstimatorSetup>, RunError> {
        Ok(
            file_estimator(exp, model, sensors)?.map(|s| EstimatorSetup {
                estimator: Box::new(Corrupting {
                    inner: s.estimator,
                    after: 0.5,
                    asymmetric: self.0,
                }),
                initial: s.initial,
            }),
        )
    }
}

#[test]
fn an_estimator_returning_a_bad_covariance_stops_the_run_naming_it() {
    let exp = experiment("paper_case.toml");
    for (asymmetric, channel, what) in [
        (true, "P[phi, X]", "not symmetric"),
        (false, "theta", "not positive definite"),
    ] {
        let out = run_experiment_with(
            &exp,
            &WithCorrupting(asymmetric),
            RunOptions::new(Feedback::Estimate),
        )
        .unwrap();
        let d = out.diverged.expect("the run stops");
        assert!((d.time - 0.5).abs() < 1e-9, "t = {}", d.time);
        assert_eq!(d.channel.as_deref(), Some(channel));
        let DivergenceReason::Fault(message) = &d.reason else {
            panic!("{:?}", d.reason)
        };
        assert!(
            message.contains("corrupting") && message.contains(what),
            "{message}"
        );
    }
}

/// The file's first sensor until `after` s; then it either drops its last channel from its
/// declaration or reads +∞ on its third.
struct Misbehaving {
    inner: Box<dyn Sensor>,
    after: f64,
    started: bool,
    shrink: bool,
}

impl Sensor for Misbehaving {
    fn name(&self) -> &str {
        "misbehaving"
    }
    fn channels(&self) -> &[Channel] {
        let c = self.inner.channels();
        match self.started && self.shrink {
            true => &c[..c.len() - 1],
            false => c,
        }
    }
    fn period(&self) -> f64 {
        self.inner.period()
    }
    fn noise_variance(&self) -> &[f64] {
        self.inner.noise_variance()
    }
    fn sample(&mut self, truth: &PlantSample, y: &mut [f64]) {
        self.started = truth.time >= self.after;
        self.inner.sample(truth, y);
        if self.started && !self.shrink {
            y[2] = f64::INFINITY;
        }
    }
    fn predict(&mut self, x: &[f64], context: &MeasurementContext, y: &mut [f64]) {
        self.inner.predict(x, context, y)
    }
    fn selection(&self) -> Option<&[usize]> {
        self.inner.selection()
    }
}

struct WithMisbehaving(bool);
impl Components for WithMisbehaving {
    fn sensors(&self, exp: &Experiment, model: &Model) -> Result<Vec<Box<dyn Sensor>>, RunError> {
        let mut sensors = file_sensors(exp, model)?;
        let first = sensors.remove(0);
        sensors.insert(
            0,
            Box::new(Misbehaving {
                inner: first,
                after: 0.5,
                started: false,
                shrink: self.0,
            }),
        );
        Ok(sensors)
    }
}

#[test]
fn a_sensor_changing_its_channels_or_reading_infinity_stops_the_run_naming_it() {
    let exp = experiment("paper_case.toml");
    let names: Vec<String> = file_sensors(&exp, &Model::new(&exp.model_vehicle, exp.plant.gravity))
        .unwrap()[0]
        .channels()
        .iter()
        .map(|c| c.name.clone())
        .collect();
    for (shrink, channel, what) in [
        (true, names.last().unwrap(), "now declares"),
        (false, &names[2], "returned inf"),
    ] {
        let out = run_experiment_with(
            &exp,
            &WithMisbehaving(shrink),
            RunOptions::new(Feedback::Estimate),
        )
        .unwrap();
        let d = out.diverged.expect("the run stops");
        assert!((d.time - 0.5).abs() < 1e-9, "t = {}", d.time);
        assert_eq!(d.channel.as_deref(), Some(channel.as_str()));
        let DivergenceReason::Fault(message) = &d.reason else {
            panic!("{:?}", d.reason)
        };
        assert!(
            message.contains("misbehaving") && message.contains(what),
            "{message}"
        );
        assert!(!out.passed);
    }
}

/// In a campaign a faulty component's trials are `failed`, with the reason, and the campaign
/// completes.
#[test]
fn a_campaign_counts_a_faulty_components_trials_as_failed() {
    let exp = muav_validate::experiment::load_experiment(&common::manifest(
        "tests/data/ci_campaign.toml",
    ))
    .unwrap();
    let spec = CampaignSpec::from_experiment(&exp).unwrap();
    let trials = run_campaign_with(&exp, &spec, &WithNan, None, None, &|| {}).unwrap();
    assert_eq!(trials.len(), spec.trial_count());
    for t in &trials {
        assert_eq!(t.outcome, Outcome::Failed, "trial {}", t.plan.index);
        assert!(t
            .diverged_reason
            .as_deref()
            .unwrap_or("")
            .contains("nan-after"));
    }
}
