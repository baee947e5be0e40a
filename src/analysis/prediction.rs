//! What the linearized loop predicts for an experiment, to set beside what the engine
//! measures: the LQG noise floor ([`noise_floor`], method in [`crate::control::lqg`]).

use crate::control::linearize::{discretize, linearize};
use crate::control::lqg::{self, LinearLoop, LinearSensor, NoiseFloor};
use crate::control::lqr::ControllerKind;
use crate::estimate::{AugmentationConfig, FilterLayout};
use crate::experiment::generated::{self, Bounds};
use crate::experiment::Experiment;
use crate::model::Model;
use crate::run::{file_augmentation, file_sensors, RunError};
use crate::sensor::Sensor;
use crate::vehicle::state::Group;
use nalgebra::DMatrix;
use serde::Serialize;

/// One channel of the prediction (SI, radians).
#[derive(Clone, Debug, Serialize)]
pub struct ChannelFloor {
    /// Name of the state channel.
    pub channel: String,
    /// Unit of the channel: m, rad, m/s or rad/s.
    pub unit: String,
    /// Predicted steady-state RMS of the control error δx.
    pub control_rms: f64,
    /// Predicted steady-state RMS of the estimation error x̂ − x.
    pub estimation_rms: f64,
}

/// The LQG prediction of an experiment at its first reference.
#[derive(Clone, Debug, Serialize)]
pub struct NoiseFloorReport {
    /// One entry per plant state channel.
    pub channels: Vec<ChannelFloor>,
    /// s: the estimator period the loop is discretized at.
    pub estimator_period: f64,
    /// Ticks of the sensors' and the controller's common period.
    pub hyperperiod: usize,
    /// Spectral radius of the closed loop over one hyperperiod.
    pub spectral_radius: f64,
    /// The filter's extra states (disturbance components, biases).
    pub filter_states: Vec<String>,
    /// The sensors' names.
    pub sensors: Vec<String>,
    /// s: the correlation time given to the true biases the filter does not estimate, whose
    /// spread is then the random walk's mean over the criteria window (None: no such bias).
    pub unestimated_bias_time: Option<f64>,
}

/// s: a random-walk bias has no stationary state, so the prediction takes the true sensor
/// biases as first-order Gauss–Markov processes. A bias the filter estimates gets this
/// correlation time (a common simulator's IMU bias model): three orders of magnitude beyond
/// the loop's slowest mode (~2 s), so over a run the process is the random walk the plant
/// flies, and since the filter tracks it the floor does not depend on it.
///
/// A bias the filter does not estimate passes into the error whole, so its spread sets the
/// floor, and a run's bias only grows from zero as q² t. It gets the run's correlation time
/// τ = t₀ + t₁ ([`unestimated_bias_time`]): the stationary variance q² τ / 2 is then the
/// random walk's mean variance over the criteria window [t₀, t₁]. With τ = 1000 s instead,
/// the unmodelled payload's predicted floor was 1.65 cm per horizontal axis (1.4° of attitude
/// estimate with the payload in the model), against 1.04 cm and 0.3-0.7° measured over
/// 100-200 s of flight; with τ = 300 s for that window it is 1.15 cm.
const BIAS_CORRELATION_TIME: f64 = 1000.0;

/// s: the correlation time given to a true bias the filter does not estimate: the criteria
/// window's start plus its end (see `BIAS_CORRELATION_TIME`).
pub fn unestimated_bias_time(exp: &Experiment) -> f64 {
    exp.criteria.from_time + exp.duration
}

fn fail(exp: &Experiment, e: impl std::error::Error + Send + Sync + 'static) -> RunError {
    RunError::Component {
        component: format!("{}: noise-floor prediction", exp.source.display()),
        source: Box::new(e),
    }
}

/// Central differences of a sensor's measurement model with respect to every state of a
/// filter with `augmentation` at the point `z` (step 1e-6 relative).
fn jacobian(
    augmentation: &AugmentationConfig,
    model: &Model,
    sensor: &mut dyn Sensor,
    index: usize,
    z: &[f64],
    inputs: &[f64],
) -> DMatrix<f64> {
    let mut layout = FilterLayout::new(&model.layout(), augmentation).unprojected();
    let m = sensor.channels().len();
    let mut out = DMatrix::zeros(m, z.len());
    let (mut hp, mut hm) = (vec![0.0; m], vec![0.0; m]);
    let mut zz = z.to_vec();
    for c in 0..z.len() {
        let h = 1e-6 * z[c].abs().max(1.0);
        zz[c] = z[c] + h;
        layout.predict_measurement(&zz, sensor, index, inputs, &mut hp);
        zz[c] = z[c] - h;
        layout.predict_measurement(&zz, sensor, index, inputs, &mut hm);
        zz[c] = z[c];
        for r in 0..m {
            out[(r, c)] = (hp[r] - hm[r]) / (2.0 * h);
        }
    }
    out
}

/// The linear closed loop of `exp` with its own components (built from the file), at its
/// first reference, and what describes it.
pub struct LinearisedLoop {
    /// The linear closed loop, discretized at the estimator period.
    pub linear: LinearLoop,
    /// The continuous plant at the trim (nx × nx, nx × nu), for other discretizations.
    pub a_continuous: DMatrix<f64>,
    /// Continuous input matrix at the trim (nx × nu).
    pub b_continuous: DMatrix<f64>,
    /// s: the loop's tick (the estimator period).
    pub period: f64,
    /// The filter's extra states and the sensors' names.
    pub filter_states: Vec<String>,
    /// The sensors' names.
    pub sensors: Vec<String>,
    /// s: the correlation time given to the true biases the filter does not estimate (None
    /// when it estimates every bias or there is none; see `BIAS_CORRELATION_TIME`).
    pub unestimated_bias_time: Option<f64>,
}

/// The linear closed loop of `exp` (it needs an estimator: see the module documentation of
/// [`crate::control::lqg`]).
pub fn linear_loop(exp: &Experiment) -> Result<LinearisedLoop, RunError> {
    let Some(spec) = &exp.estimator else {
        return Err(RunError::NoEstimator);
    };
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let layout = model.layout();
    let nx = layout.nx();
    let mut sensors = file_sensors(exp, &model)?;
    let (augmentation, _) = file_augmentation(exp, &model, &mut sensors)?;
    let controller = exp.controller(&model)?;
    let (design, trim) = (&controller.designs()[0], &controller.trims()[0]);
    let h = spec.config.dt;
    let plant = DiscretePlant::at_trim(exp, &model, trim, &augmentation, h)?;
    let sel: Vec<usize> = augmentation.disturbance.iter().map(|(c, _)| *c).collect();
    let (f, g, q) = plant.filter_model(&sel, &augmentation, &spec.config.process_noise, h);
    let biases = TruthBiases::of(exp, &sensors, &augmentation, h);
    let (linear_sensors, names) = linear_sensors(
        exp,
        &model,
        &mut sensors,
        &augmentation,
        &biases.config,
        trim,
        h,
    );
    let gains = LoopGains::of(exp, &model, design, trim, &sel);
    let control_dt = exp.controller.control_dt;
    let linear = LinearLoop {
        a: plant.a,
        b: plant.b,
        f,
        g,
        q,
        sensors: linear_sensors,
        bias_walk: biases.walk,
        bias_decay: biases.decay,
        k_x: gains.k_x,
        k_z: gains.k_z,
        k_d: gains.k_d,
        integrated: gains.integrated,
        control_ticks: (control_dt / h).round().max(1.0) as usize,
        control_dt,
        disturbance_states: nx..nx + sel.len(),
    };
    let described = augmentation.describe(
        &layout,
        &names.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    Ok(LinearisedLoop {
        linear,
        a_continuous: plant.a_continuous,
        b_continuous: plant.b_continuous,
        period: h,
        filter_states: described.names,
        sensors: names,
        unestimated_bias_time: biases.unestimated.then(|| unestimated_bias_time(exp)),
    })
}

/// The plant linearized at the trim, with the disturbance input and a payload mass state's
/// column (∂f/∂m at m = 0) discretized together with it at the tick h.
struct DiscretePlant {
    a_continuous: DMatrix<f64>,
    b_continuous: DMatrix<f64>,
    /// Zero-order-hold discretization of [B, B_d, b_payload] at h.
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    b_disturbance: DMatrix<f64>,
    b_payload: Option<nalgebra::DVector<f64>>,
}

impl DiscretePlant {
    fn at_trim(
        exp: &Experiment,
        model: &Model,
        trim: &crate::control::trim::Trim,
        augmentation: &AugmentationConfig,
        h: f64,
    ) -> Result<Self, RunError> {
        let layout = model.layout();
        let (nx, nq, nu) = (layout.nx(), layout.nq(), layout.nu());
        let lin = linearize(model, &trim.state, &trim.inputs).map_err(|e| fail(exp, e))?;
        let mut bd = DMatrix::zeros(nq, nq);
        model
            .acceleration_disturbance_jacobian(&trim.state[..nq], &mut model.data(), &mut bd)
            .map_err(|e| fail(exp, e))?;
        let payload_column = match &augmentation.payload {
            Some(p) => Some(
                crate::estimate::observability::payload_mass_column(
                    model,
                    &trim.state,
                    &trim.inputs,
                    &p.point,
                )
                .map_err(|e| fail(exp, e))?,
            ),
            None => None,
        };
        let np = usize::from(payload_column.is_some());
        let mut b_all = DMatrix::zeros(nx, nu + nq + np);
        b_all.view_mut((0, 0), (nx, nu)).copy_from(&lin.b);
        b_all.view_mut((nq, nu), (nq, nq)).copy_from(&bd);
        if let Some(column) = &payload_column {
            for (r, v) in column.iter().enumerate() {
                b_all[(nq + r, nu + nq)] = *v;
            }
        }
        let d = discretize(&lin.a, &b_all, h).map_err(|e| fail(exp, e))?;
        Ok(Self {
            b: d.b.view((0, 0), (nx, nu)).into_owned(),
            b_disturbance: d.b.view((0, nu), (nx, nq)).into_owned(),
            b_payload: (np > 0).then(|| d.b.column(nu + nq).into_owned()),
            a: d.a,
            a_continuous: lin.a,
            b_continuous: lin.b,
        })
    }

    /// The filter's model: F (the plant, its selected disturbance columns and the payload
    /// column beside the augmented states, identity on them), G, and the process noise Q.
    fn filter_model(
        &self,
        sel: &[usize],
        augmentation: &AugmentationConfig,
        process_noise: &[f64],
        h: f64,
    ) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (nx, nu) = (self.a.nrows(), self.b.ncols());
        let na = nx + augmentation.len();
        let mut f = DMatrix::<f64>::identity(na, na);
        f.view_mut((0, 0), (nx, nx)).copy_from(&self.a);
        for (k, &c) in sel.iter().enumerate() {
            f.view_mut((0, nx + k), (nx, 1))
                .copy_from(&self.b_disturbance.column(c));
        }
        if let Some(column) = &self.b_payload {
            f.view_mut((0, nx + sel.len()), (nx, 1)).copy_from(column);
        }
        let mut g = DMatrix::zeros(na, nu);
        g.view_mut((0, 0), (nx, nu)).copy_from(&self.b);
        let mut q_diag = process_noise.to_vec();
        q_diag.extend(augmentation.process_noise(h));
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(q_diag));
        (f, g, q)
    }
}

/// Every sensor's bias as the truth carries it (estimated or not): its random walk and its
/// decay per tick.
struct TruthBiases {
    config: AugmentationConfig,
    walk: Vec<f64>,
    decay: Vec<f64>,
    /// Some bias is not estimated by the filter.
    unestimated: bool,
}

impl TruthBiases {
    fn of(
        exp: &Experiment,
        sensors: &[Box<dyn Sensor>],
        augmentation: &AugmentationConfig,
        h: f64,
    ) -> Self {
        let config = AugmentationConfig {
            disturbance: Vec::new(),
            payload: None,
            sensor_bias: sensors
                .iter()
                .enumerate()
                .filter(|(_, s)| s.bias_states() > 0)
                .map(|(i, s)| (i, s.bias_random_walk().to_vec()))
                .collect(),
        };
        let estimated = |i: &usize| augmentation.sensor_bias.iter().any(|(j, _)| j == i);
        let decay = config
            .sensor_bias
            .iter()
            .flat_map(|(i, walk)| {
                let tau = if estimated(i) {
                    BIAS_CORRELATION_TIME
                } else {
                    unestimated_bias_time(exp)
                };
                std::iter::repeat_n(1.0 - h / tau, walk.len())
            })
            .collect();
        Self {
            walk: config.process_noise(h),
            unestimated: config.sensor_bias.iter().any(|(i, _)| !estimated(i)),
            decay,
            config,
        }
    }
}

/// Each sensor linearized at the trim: for the filter's state (H) and for the truth's state
/// and biases (C_x, C_b), with its noise and its period in ticks; and the sensors' names.
fn linear_sensors(
    exp: &Experiment,
    model: &Model,
    sensors: &mut [Box<dyn Sensor>],
    augmentation: &AugmentationConfig,
    truth_biases: &AugmentationConfig,
    trim: &crate::control::trim::Trim,
    h: f64,
) -> (Vec<LinearSensor>, Vec<String>) {
    let nx = model.layout().nx();
    let nb = truth_biases.len();
    let mut r_star = exp
        .estimator
        .as_ref()
        .map_or_else(Vec::new, |s| s.config.measurement_noise.clone());
    if let Some(imu) = &exp.imu {
        r_star.push(imu.measurement_noise.clone());
    }
    let mut z_filter = trim.state.clone();
    z_filter.resize(nx + augmentation.len(), 0.0);
    let mut z_truth = trim.state.clone();
    z_truth.resize(nx + nb, 0.0);
    let mut linear = Vec::new();
    let mut names = Vec::new();
    for (i, s) in sensors.iter_mut().enumerate() {
        let hm = jacobian(augmentation, model, s.as_mut(), i, &z_filter, &trim.inputs);
        let ct = jacobian(truth_biases, model, s.as_mut(), i, &z_truth, &trim.inputs);
        let ticks = (s.period() / h).round().max(1.0) as usize;
        linear.push(LinearSensor {
            h: hm,
            c_x: ct.view((0, 0), (ct.nrows(), nx)).into_owned(),
            c_b: ct.view((0, nx), (ct.nrows(), nb)).into_owned(),
            r_star: r_star.get(i).cloned().unwrap_or_default(),
            noise: s.noise_variance().to_vec(),
            ticks,
        });
        names.push(s.name().to_string());
    }
    (linear, names)
}

/// The controller's gains split by what they multiply: the state, the integrators (LQR-I)
/// and, with offset-free control, the estimated disturbance it cancels.
struct LoopGains {
    k_x: DMatrix<f64>,
    k_z: DMatrix<f64>,
    k_d: DMatrix<f64>,
    integrated: Vec<usize>,
}

impl LoopGains {
    fn of(
        exp: &Experiment,
        model: &Model,
        design: &crate::control::lqr::LqrDesign,
        trim: &crate::control::trim::Trim,
        sel: &[usize],
    ) -> Self {
        let layout = model.layout();
        let (nx, nq, nu) = (layout.nx(), layout.nq(), layout.nu());
        let k = &design.k;
        let nz = if design.kind == ControllerKind::LqrI {
            design.measured.len()
        } else {
            0
        };
        let k_d = if exp.controller.offset_free {
            let (correction, _) =
                crate::control::controller::cancellation_maps(model, &trim.state[..nq]);
            DMatrix::from_fn(nu, sel.len(), |r, c| -correction[(r, sel[c])])
        } else {
            DMatrix::zeros(nu, sel.len())
        };
        Self {
            k_x: k.view((0, 0), (nu, nx)).into_owned(),
            k_z: k.view((0, nx), (nu, nz)).into_owned(),
            k_d,
            integrated: if nz > 0 {
                design.measured.clone()
            } else {
                Vec::new()
            },
        }
    }
}

/// The LQG noise floor of `exp` with its own components (built from the file).
pub fn noise_floor(exp: &Experiment) -> Result<NoiseFloorReport, RunError> {
    let l = linear_loop(exp)?;
    let layout = exp.model_vehicle.layout();
    let nx = layout.nx();
    let NoiseFloor {
        control_rms,
        estimation_rms,
        hyperperiod,
        spectral_radius,
    } = lqg::noise_floor(&l.linear).map_err(|e| fail(exp, e))?;
    Ok(NoiseFloorReport {
        channels: (0..nx)
            .map(|i| ChannelFloor {
                channel: layout.channel_name(i),
                unit: layout.channel_unit(i).to_string(),
                control_rms: control_rms[i],
                estimation_rms: estimation_rms[i],
            })
            .collect(),
        estimator_period: l.period,
        hyperperiod,
        spectral_radius,
        filter_states: l.filter_states,
        sensors: l.sensors,
        unestimated_bias_time: l.unestimated_bias_time,
    })
}

/// How far above its linear prediction a generated experiment's figure may fly and still
/// pass (see [`generated_bounds`]). Measured over predicted on the five vehicles the tests
/// and CI fly (the paper's arm, 1 and 3 joints, the wrist, the yaw shoulder; 60 figures):
/// 0.45–1.74, and 2.39 for the 3-joint arm step's attitude, whose three 30° strokes at once
/// reach past the linear range (the linear prediction leaves out the arm's reaction growing
/// with the stroke's square). 3 keeps that case 25 % inside and fails a loop whose input
/// weights are 30× off (1.5–3× over the bounds; `tests/generated_bounds.rs`).
pub const GENERATED_MARGIN: f64 = 3.0;

/// m and rad: the smallest bound set on a position or an angle. Below it the criteria would
/// judge the second-order coupling the linear design leaves out: the 1-joint arm's joint in
/// the hover hold, which the linear loop does not couple to the base's offset at all
/// (predicted 7.7e-10 rad), flies 2.8e-7 rad. The smallest bound the linear prediction sets
/// otherwise is 3 µrad (the paper's arm step, attitude), so the floor loosens nothing else.
pub const GENERATED_FLOOR: f64 = 1e-6;

/// The generated experiments' bounds, each from its own linear design before it flies
/// ([`crate::experiment::generated`]): a truth-fed experiment's largest errors from the
/// criteria window's start are the linear response's ([`Experiment::linear_response`]), an
/// estimate-fed one's RMS figures the LQG noise floor's with the linear response's own RMS
/// added in quadrature, each times [`GENERATED_MARGIN`] and at least [`GENERATED_FLOOR`].
pub fn generated_bounds(exp: &Experiment) -> Result<Bounds, RunError> {
    let layout = exp.model_vehicle.layout();
    let response = exp.linear_response()?;
    let from = exp.criteria.from_time;
    if exp.estimator.is_none() {
        let f = response.figures(&layout, from);
        let bound = |v: f64| (GENERATED_MARGIN * v).max(GENERATED_FLOOR);
        return Ok(Bounds::Largest {
            position: bound(f.max_position),
            attitude: bound(f.max_attitude),
            joint: bound(f.max_joint),
        });
    }
    let floor = noise_floor(exp)?;
    let window: Vec<&Vec<f64>> = response
        .time
        .iter()
        .zip(&response.error)
        .filter(|(t, _)| **t >= from - 1e-12)
        .map(|(_, e)| e)
        .collect();
    let n = window.len().max(1) as f64;
    let worst = |g: Group, of: &dyn Fn(&ChannelFloor) -> f64, transient: bool| {
        let predicted = layout
            .group_in_unit(g)
            .map(|i| {
                let t = if transient {
                    window.iter().map(|e| e[i] * e[i]).sum::<f64>() / n
                } else {
                    0.0
                };
                (of(&floor.channels[i]).powi(2) + t).sqrt()
            })
            .fold(0.0f64, f64::max);
        (GENERATED_MARGIN * predicted).max(GENERATED_FLOOR)
    };
    let control = |c: &ChannelFloor| c.control_rms;
    let estimation = |c: &ChannelFloor| c.estimation_rms;
    Ok(Bounds::Rms {
        position: worst(Group::Position, &control, true),
        attitude: worst(Group::Attitude, &control, true),
        joint: worst(Group::Joints, &control, true),
        position_rmse: worst(Group::Position, &estimation, false),
        attitude_rmse: worst(Group::Attitude, &estimation, false),
        joint_rmse: worst(Group::Joints, &estimation, false),
    })
}

/// The default experiments generated for `vehicle`, designed ([`generated::designed_set`])
/// and then bounded from their own linear designs ([`generated_bounds`]).
pub fn generated_set(vehicle: &crate::vehicle::Vehicle) -> Result<Vec<Experiment>, GeneratedError> {
    let designed = generated::designed_set(vehicle)?;
    let mut bounds = Vec::new();
    for e in &designed.experiments {
        bounds.push(
            generated_bounds(e).map_err(|source| GeneratedError::Prediction {
                experiment: e.name.clone(),
                source,
            })?,
        );
    }
    let bounds: [Bounds; 3] = bounds
        .try_into()
        .map_err(|_| GeneratedError::Count(designed.experiments.len()))?;
    Ok(generated::parse_set(
        vehicle,
        designed.per_stroke,
        Some(&bounds),
    )?)
}

/// Why the generated set could not be made.
#[derive(Debug, thiserror::Error)]
pub enum GeneratedError {
    /// The generated experiments could not be designed or parsed.
    #[error(transparent)]
    Experiment(#[from] crate::experiment::ExperimentError),
    /// The linear prediction of `experiment` (its name) failed with `source`.
    #[error("{experiment}: the linear prediction its bounds are set from: {source}")]
    Prediction {
        /// Name of the generated experiment.
        experiment: String,
        /// The prediction's error.
        source: RunError,
    },
    /// The designed set had this many experiments instead of three.
    #[error("{0} generated experiments where 3 have bounds")]
    Count(usize),
}
