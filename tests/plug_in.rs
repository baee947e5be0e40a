//! A user's own components fly through `run_experiment_with` exactly like the built-in ones:
//! a controller written outside the crate against the public API (criteria, metrics and a
//! recording that decodes), and a sensor of the user's (a biased position sensor, whose bias
//! the estimator cannot know and which shows in the estimation error).

mod common;

use common::experiment;
use muav_validate::control::linearize::{discretize, linearize};
use muav_validate::control::riccati::solve_dare;
use muav_validate::control::trim::{static_trim, InputLimits};
use muav_validate::control::{ControlInput, ControlStatus, Controller, ControllerError};
use muav_validate::experiment::{Experiment, Feedback};
use muav_validate::model::Model;
use muav_validate::run::{file_sensors, run_experiment_with, Components, RunError, RunOptions};
use muav_validate::sensor::{Channel, MeasurementContext, PlantSample, Sensor};
use muav_validate::vehicle::state::StateLayout;
use nalgebra::{DMatrix, DVector};

/// Plain discrete LQR at the first reference, as a user would write it from the public
/// pieces: trim, exact linearization, ZOH, DARE; u = F* − K (x − x*), thrusts clipped.
struct UserLqr {
    k: DMatrix<f64>,
    f_star: Vec<f64>,
    limits: InputLimits,
    layout: StateLayout,
    period: f64,
    error: DVector<f64>,
}

fn component(e: impl std::error::Error + Send + Sync + 'static) -> RunError {
    RunError::Component {
        component: "user LQR".into(),
        source: Box::new(e),
    }
}

impl UserLqr {
    fn design(exp: &Experiment, model: &Model) -> Result<Self, RunError> {
        let layout = model.layout();
        let limits = InputLimits::from_vehicle(&exp.model_vehicle);
        let pose = &exp.reference.waypoints[0].pose;
        let trim = static_trim(model, &limits, pose.position, pose.yaw, &pose.joints)
            .map_err(component)?;
        let lin = linearize(model, &trim.state, &trim.inputs).map_err(component)?;
        let period = exp.controller.control_dt;
        let d = discretize(&lin.a, &lin.b, period).map_err(component)?;
        // The experiment's state and input weights, without the integral ones.
        let w = &exp.controller.weights;
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(&w.state));
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(&w.input));
        let sol = solve_dare(&d.a, &d.b, &q, &r).map_err(component)?;
        Ok(Self {
            k: sol.k,
            f_star: trim.inputs,
            limits,
            layout,
            period,
            error: DVector::zeros(layout.nx()),
        })
    }
}

impl Controller for UserLqr {
    fn name(&self) -> &str {
        "user-lqr"
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn update(
        &mut self,
        input: &ControlInput,
        out: &mut [f64],
    ) -> Result<ControlStatus, ControllerError> {
        for i in 0..self.layout.nx() {
            self.error[i] = input.state[i] - input.reference[i];
        }
        let u = &self.k * &self.error;
        let mut saturated = false;
        for (j, o) in out.iter_mut().enumerate() {
            let v = self.f_star[j] - u[j];
            *o = v.clamp(self.limits.lower[j], self.limits.upper[j]);
            saturated |= *o != v;
        }
        Ok(ControlStatus {
            saturated,
            ..Default::default()
        })
    }
}

struct WithUserLqr;

impl Components for WithUserLqr {
    fn controller(&self, exp: &Experiment, model: &Model) -> Result<Box<dyn Controller>, RunError> {
        Ok(Box::new(UserLqr::design(exp, model)?))
    }
}

#[test]
fn a_user_controller_flies_the_paper_case_with_criteria_metrics_and_a_recording() {
    let exp = experiment("paper_case.toml");
    let out = run_experiment_with(
        &exp,
        &WithUserLqr,
        RunOptions {
            shadow: true,
            ..RunOptions::new(Feedback::Truth)
        },
    )
    .unwrap();
    let m = &out.metrics;
    println!(
        "user LQR, truth feedback: window position {:.3e} m, attitude {:.3e} deg, joints {:.3e} deg",
        m.max_position_error_in_window,
        m.max_attitude_error_in_window.to_degrees(),
        m.max_joint_error_in_window.to_degrees()
    );
    assert!(out.diverged.is_none());
    assert_eq!(
        out.criteria.len(),
        9,
        "every criterion of the file is judged, and the joint-limit time"
    );
    assert!(out.passed, "{:?}", out.criteria);
    // The shadow run flew the same user controller on the model: both end at the reference.
    let shadow = out.shadow.as_ref().unwrap();
    assert_eq!(shadow.time.len(), out.engine.time.len());
    assert!(out
        .engine_vs_model
        .iter()
        .all(|d| d.max_difference.is_finite()));
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("user.rrd");
    let written = muav_validate::output::run_recording::record_run(&exp, &out, &path, 5).unwrap();
    let contents = muav_validate::output::rrd::read_recording(&written).unwrap();
    for entity in [
        "/world/engine/base_link",
        "/plots/position/X/truth",
        "/events",
    ] {
        assert!(contents.entity_paths.contains(entity), "{entity} missing");
    }
    assert!(
        !contents.blueprint_paths.is_empty(),
        "the recording has its blueprint"
    );
}

/// The paper's sensor with a constant offset on X that its nominal model does not have.
struct BiasedPose {
    inner: Box<dyn Sensor>,
    bias: f64,
}

impl Sensor for BiasedPose {
    fn name(&self) -> &str {
        "biased-pose"
    }
    fn channels(&self) -> &[Channel] {
        self.inner.channels()
    }
    fn period(&self) -> f64 {
        self.inner.period()
    }
    fn noise_variance(&self) -> &[f64] {
        self.inner.noise_variance()
    }
    fn sample(&mut self, truth: &PlantSample, y: &mut [f64]) {
        self.inner.sample(truth, y);
        y[0] += self.bias;
    }
    fn predict(&mut self, x: &[f64], context: &MeasurementContext, y: &mut [f64]) {
        self.inner.predict(x, context, y);
    }
    fn selection(&self) -> Option<&[usize]> {
        self.inner.selection()
    }
}

struct WithBiasedSensor(f64);

impl Components for WithBiasedSensor {
    fn sensors(&self, exp: &Experiment, model: &Model) -> Result<Vec<Box<dyn Sensor>>, RunError> {
        let mut sensors = file_sensors(exp, model)?;
        let inner = sensors.remove(0);
        Ok(vec![Box::new(BiasedPose {
            inner,
            bias: self.0,
        })])
    }
}

/// The estimate follows the biased sensor: over the last 15 s its X error averages the bias
/// (2 cm) while Y, measured without bias, averages about zero. Bounds: the mean of ~1500
/// filtered samples of 3.2 cm noise, strongly correlated by the filter's ~1 Hz bandwidth,
/// scatters by a few millimetres.
#[test]
fn a_user_sensor_bias_shows_in_the_estimation_error() {
    let exp = experiment("paper_case.toml");
    let bias = 0.02;
    let out = run_experiment_with(
        &exp,
        &WithBiasedSensor(bias),
        RunOptions::new(Feedback::Truth),
    )
    .unwrap();
    let tr = out.engine.estimation.as_ref().unwrap();
    assert_eq!(out.engine.measurements[0].sensor, "biased-pose");
    let layout = exp.model_vehicle.layout();
    let mean_error = |i: usize| {
        let window: Vec<usize> = (0..out.engine.time.len())
            .filter(|&k| out.engine.time[k] >= 5.0)
            .collect();
        window
            .iter()
            .map(|&k| tr.estimate[k][i] - out.engine.truth[k][i])
            .sum::<f64>()
            / window.len() as f64
    };
    let [x, y] = [0, 1].map(|k| mean_error(layout.position().start + k));
    println!("mean estimation error from 5 s: X {x:.4} m (bias {bias} m), Y {y:.4} m");
    assert!((x - bias).abs() < 0.005, "X error {x}");
    assert!(y.abs() < 0.005, "Y error {y}");
}
