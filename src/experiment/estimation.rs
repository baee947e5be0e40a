//! The estimation sections of an experiment: `[estimator]` (the filter, the paper's sensors,
//! disturbance states) and `[imu]`.

use super::raw::{RawDisturbanceModel, RawEstimator, RawImu, RawPayload, RawSelection};
use super::{Ctx, ExperimentError};
use crate::estimate::{
    disturbance_component_name, paper_process_noise, AugmentationConfig, EstimatorConfig,
    EstimatorKind, SqrtMethod,
};
use crate::sensor::imu::{ImuSpec, VerticalForce};
use crate::sensor::pose::{paper_measurement_noise, pose_channels};
use crate::vehicle::state::StateLayout;

/// Which disturbance components the filter estimates.
#[derive(Clone, Debug, PartialEq)]
pub enum DisturbanceSelection {
    /// None: the paper's filter.
    None,
    /// Every component the sensors make observable (decided at the first reference; the rest
    /// are left out and reported).
    Observable,
    /// These components (indices of the component form); each must be observable.
    Listed(Vec<usize>),
}

/// The disturbance states of a filter.
#[derive(Clone, Debug, PartialEq)]
pub struct DisturbanceSpec {
    /// Which components the filter estimates.
    pub selection: DisturbanceSelection,
    /// Random-walk intensity per component (N/√s, N·m/√s), nq values.
    pub random_walk: Vec<f64>,
    /// Initial estimate per component (N, N·m).
    pub initial: Vec<f64>,
    /// Initial standard deviation per component.
    pub initial_std: Vec<f64>,
}

/// The estimator part of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorSpec {
    /// The filter; its augmentation is resolved when the run is built (it depends on the
    /// sensors' observability at the reference).
    pub config: EstimatorConfig,
    /// R of the simulated pose sensor (defaults to the filter's R*).
    pub sensor_noise: Vec<f64>,
    /// Period of the paper's sensors (s): a whole number of estimator periods.
    pub measurement_period: f64,
    /// Probability that a channel's sample is lost.
    pub dropout: f64,
    /// Seed of the sensor noise (the IMU's stream is mixed with it).
    pub seed: u64,
    /// x̂(0) − x(0).
    pub initial_error: Vec<f64>,
    /// diag P(0).
    pub initial_variance: Vec<f64>,
    /// s: estimation RMSE is taken from here to the end.
    pub rmse_from_time: f64,
    /// The filter's disturbance states.
    pub disturbance: DisturbanceSpec,
    /// A point payload whose mass is a filter state (`[estimator.payload]`).
    pub payload: Option<PayloadSpec>,
}

/// A payload mass state: the point, the mass's random walk, its initial estimate and prior.
#[derive(Clone, Debug, PartialEq)]
pub struct PayloadSpec {
    /// The payload's point and its mass's random walk.
    pub state: crate::estimate::PayloadState,
    /// kg.
    pub initial_mass: f64,
    /// kg.
    pub initial_std: f64,
}

/// The IMU of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuSetup {
    /// The simulated IMU: rate, noise, biases, dropouts and seed.
    pub spec: ImuSpec,
    /// Estimate the six biases as filter states.
    pub estimate_biases: bool,
    /// The filter's prior standard deviation of the biases: gyroscope (rad/s) ×3, then
    /// accelerometer (m/s²) ×3.
    pub bias_std: [f64; 6],
    /// The filter's R* of the IMU channels (default: the IMU's own noise).
    pub measurement_noise: Vec<f64>,
}

impl ImuSetup {
    /// The default IMU at `rate` ([`ImuSpec::default_at`]), biases estimated, the filter's
    /// bias prior and R* the defaults of `[imu]`.
    pub fn default_at(rate: f64) -> Self {
        let spec = ImuSpec::default_at(rate, DEFAULT_IMU_SEED);
        Self {
            measurement_noise: spec.noise_variance(),
            spec,
            estimate_biases: true,
            bias_std: DEFAULT_BIAS_STD,
        }
    }
}

/// The filter's prior on the IMU biases: a common simulator's turn-on biases, 0.0087 rad/s
/// (gyroscope) and 0.196 m/s² (accelerometer).
const DEFAULT_BIAS_STD: [f64; 6] = [0.0087, 0.0087, 0.0087, 0.196, 0.196, 0.196];
/// The IMU's own noise stream, mixed with the run's seed.
const DEFAULT_IMU_SEED: u64 = 2;

fn whole(a: f64, b: f64) -> bool {
    let r = a / b;
    r >= 1.0 - 1e-9 && (r - r.round()).abs() <= 1e-6 * r
}

impl Ctx<'_> {
    /// A list of `len` finite values ≥ 0 (the default when absent).
    fn non_negative_list(
        &self,
        key: &str,
        v: &Option<Vec<f64>>,
        default: Vec<f64>,
        len: usize,
    ) -> Result<Vec<f64>, ExperimentError> {
        let v = v.clone().unwrap_or(default);
        if v.len() != len {
            return Err(self.invalid(key, format!("needs {len} values, got {}", v.len())));
        }
        for x in &v {
            if !(x.is_finite() && *x >= 0.0) {
                return Err(self.invalid(key, format!("{x} must be finite and ≥ 0")));
            }
        }
        Ok(v)
    }

    /// A finite value ≥ 0.
    fn non_negative(&self, key: &str, v: f64) -> Result<f64, ExperimentError> {
        if self.finite(key, v)? >= 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("{v} must not be negative")))
        }
    }
}

/// Validates `[estimator]`. Defaults: the paper's UKF (Cholesky square root), α = 1, β = 2,
/// κ = 0 (all weights non-negative, points at ±4σ for n = 16), the paper's Q* and R*, the
/// control rate (the IMU's rate when there is one), the paper's sensors at the estimator's
/// rate, no dropouts, seed 1, an initial error of (5, −5, 5) cm, (1, 1, −1)°, (1, −1)°, an
/// initial covariance of (0.1 m, 2°, 2°, 0.1 m/s, 5°/s)² (the error is ~0.5 σ), and no
/// disturbance states.
pub(super) fn estimator_spec(
    ctx: &Ctx,
    e: &RawEstimator,
    imu: Option<&RawImu>,
    vehicle: &crate::vehicle::Vehicle,
    control_dt: f64,
    engine_dt: f64,
    duration: f64,
) -> Result<EstimatorSpec, ExperimentError> {
    let layout = &vehicle.layout();
    let nx = layout.nx();
    let ny = pose_channels(layout).len();
    let default_rate = imu.map_or(1.0 / control_dt, |i| i.rate);
    let rate = ctx.positive("estimator.rate", e.rate.unwrap_or(default_rate))?;
    let dt = 1.0 / rate;
    if !whole(dt, engine_dt) || !whole(control_dt, dt) {
        return Err(ctx.invalid("estimator.rate", format!("the estimator period {dt} s must be a whole number of engine steps ({engine_dt} s) and divide the control period ({control_dt} s)")));
    }
    let measurement_rate = ctx.positive(
        "estimator.measurement_rate",
        e.measurement_rate.unwrap_or(rate),
    )?;
    let measurement_period = 1.0 / measurement_rate;
    if !whole(measurement_period, dt) {
        return Err(ctx.invalid(
            "estimator.measurement_rate",
            format!("the period {measurement_period} s of the paper's sensors must be a whole number of estimator periods ({dt} s)"),
        ));
    }
    let process_noise = ctx.non_negative_list(
        "estimator.process_noise",
        &e.process_noise,
        paper_process_noise(nx),
        nx,
    )?;
    let measurement_noise = ctx.non_negative_list(
        "estimator.measurement_noise",
        &e.measurement_noise,
        paper_measurement_noise(layout),
        ny,
    )?;
    if measurement_noise.iter().any(|v| *v <= 0.0) {
        return Err(ctx.invalid(
            "estimator.measurement_noise",
            "every variance must be positive",
        ));
    }
    let sensor_noise = ctx.non_negative_list(
        "estimator.sensor_noise",
        &e.sensor_noise,
        measurement_noise.clone(),
        ny,
    )?;
    let dropout = ctx.finite("estimator.dropout", e.dropout.unwrap_or(0.0))?;
    if !(0.0..1.0).contains(&dropout) {
        return Err(ctx.invalid("estimator.dropout", format!("{dropout} must be in [0, 1)")));
    }
    let (alpha, beta, kappa, simplex_w0) = sigma_parameters(ctx, e, nx)?;
    let (initial_error, initial_variance) = initial_estimate(ctx, e, layout)?;
    let rmse_from_time = ctx.finite("estimator.rmse_from_time", e.rmse_from_time.unwrap_or(2.0))?;
    if !(0.0..duration).contains(&rmse_from_time) {
        return Err(ctx.invalid(
            "estimator.rmse_from_time",
            format!("{rmse_from_time} s is outside the run"),
        ));
    }
    let kind = e.kind.unwrap_or(EstimatorKind::Ukf);
    let payload = e
        .payload
        .as_ref()
        .map(|p| payload_spec(ctx, p, vehicle, kind))
        .transpose()?;
    Ok(EstimatorSpec {
        config: EstimatorConfig {
            kind,
            sqrt: e.sqrt.unwrap_or(SqrtMethod::Cholesky),
            alpha,
            beta,
            kappa,
            simplex_w0,
            process_noise,
            measurement_noise: vec![measurement_noise],
            dt,
            augmentation: AugmentationConfig::default(),
        },
        sensor_noise,
        measurement_period,
        dropout,
        seed: e.seed.unwrap_or(1),
        initial_error,
        initial_variance,
        rmse_from_time,
        disturbance: disturbance_spec(ctx, e, layout)?,
        payload,
    })
}

/// `[estimator.payload]`: the link (by its URDF name) and the point in its frame (m), the
/// mass's initial estimate (kg, default 0: the model's vehicle), prior standard deviation
/// (kg) and random walk (kg/√s). No defaults for the prior and the walk: how much payload
/// to expect, and how fast it may change, is the experiment's to say.
fn payload_spec(
    ctx: &Ctx,
    p: &RawPayload,
    vehicle: &crate::vehicle::Vehicle,
    kind: EstimatorKind,
) -> Result<PayloadSpec, ExperimentError> {
    let key = |k: &str| format!("estimator.payload.{k}");
    if kind == EstimatorKind::Ekf {
        return Err(ctx.invalid(
            "estimator.payload",
            "the EKF has no payload state; use kind = \"ukf\", \"ukf_simplex\" or \"sr_ukf\"",
        ));
    }
    let body = vehicle
        .bodies
        .iter()
        .position(|b| b.name == p.link)
        .ok_or_else(|| {
            let names: Vec<&str> = vehicle.bodies.iter().map(|b| b.name.as_str()).collect();
            ctx.invalid(
                &key("link"),
                format!(
                    "no link \"{}\" in the model's vehicle (links: {})",
                    p.link,
                    names.join(", ")
                ),
            )
        })?;
    let offset = ctx.vec3(&key("offset"), &p.offset)?;
    let initial_mass = ctx.non_negative(&key("initial_mass"), p.initial_mass.unwrap_or(0.0))?;
    Ok(PayloadSpec {
        state: crate::estimate::PayloadState {
            point: crate::model::PointPayload {
                body,
                offset: nalgebra::Vector3::from(offset),
            },
            random_walk: ctx.non_negative(&key("random_walk"), p.random_walk)?,
        },
        initial_mass,
        initial_std: ctx.positive(&key("initial_std"), p.initial_std)?,
    })
}

/// α, β, κ of the scaled set and W₀ of the simplex.
fn sigma_parameters(
    ctx: &Ctx,
    e: &RawEstimator,
    nx: usize,
) -> Result<(f64, f64, f64, f64), ExperimentError> {
    let alpha = ctx.positive("estimator.alpha", e.alpha.unwrap_or(1.0))?;
    let beta = ctx.finite("estimator.beta", e.beta.unwrap_or(2.0))?;
    let kappa = ctx.finite("estimator.kappa", e.kappa.unwrap_or(0.0))?;
    let simplex_w0 = ctx.finite("estimator.simplex_w0", e.simplex_w0.unwrap_or(0.0))?;
    if !(0.0..1.0).contains(&simplex_w0) {
        return Err(ctx.invalid(
            "estimator.simplex_w0",
            format!("{simplex_w0} must be in [0, 1)"),
        ));
    }
    let nf = nx as f64;
    if alpha * alpha * (nf + kappa) <= 0.0 {
        return Err(ctx.invalid(
            "estimator.kappa",
            format!(
                "α²(n + κ) = {} must be positive",
                alpha * alpha * (nf + kappa)
            ),
        ));
    }
    Ok((alpha, beta, kappa, simplex_w0))
}

/// x̂(0) − x(0) and diag P(0) of the plant state.
fn initial_estimate(
    ctx: &Ctx,
    e: &RawEstimator,
    layout: &StateLayout,
) -> Result<(Vec<f64>, Vec<f64>), ExperimentError> {
    use crate::vehicle::state::Group;
    let deg = 1f64.to_radians();
    let n = layout.n_joints;
    let mut initial_error = vec![0.0; layout.nx()];
    let pos = ctx.vec3(
        "estimator.initial_position_error",
        e.initial_position_error
            .as_deref()
            .unwrap_or(&[0.05, -0.05, 0.05]),
    )?;
    let att = ctx.vec3(
        "estimator.initial_attitude_error_deg",
        e.initial_attitude_error_deg
            .as_deref()
            .unwrap_or(&[1.0, 1.0, -1.0]),
    )?;
    for (i, v) in layout.position().zip(pos) {
        initial_error[i] = v;
    }
    for (i, v) in layout.attitude().zip(att) {
        initial_error[i] = v * deg;
    }
    // Defaults: ±1° alternating on the revolute joints, ±5 mm on the prismatic ones.
    let slides = layout.prismatic.count_ones() as usize;
    let alternate = |k: usize, size: f64| -> Vec<f64> {
        (0..k)
            .map(|j| if j % 2 == 0 { size } else { -size })
            .collect()
    };
    let default_joint_error = alternate(n - slides, 1.0);
    let default_slide_error = alternate(slides, 0.005);
    let je = ctx.joint_values(
        (
            "estimator.initial_joint_error_deg",
            e.initial_joint_error_deg
                .as_deref()
                .unwrap_or(&default_joint_error),
        ),
        (
            "estimator.initial_joint_error_m",
            e.initial_joint_error_m
                .as_deref()
                .or((slides > 0).then_some(&default_slide_error[..])),
        ),
        None,
        layout.prismatic,
        n,
        deg,
    )?;
    for (i, v) in layout.joints().zip(je) {
        initial_error[i] = v;
    }
    let sp = ctx.positive(
        "estimator.initial_std_position",
        e.initial_std_position.unwrap_or(0.1),
    )?;
    let sa = ctx.positive(
        "estimator.initial_std_attitude_deg",
        e.initial_std_attitude_deg.unwrap_or(2.0),
    )? * deg;
    let sj = ctx.positive(
        "estimator.initial_std_joints_deg",
        e.initial_std_joints_deg.unwrap_or(2.0),
    )? * deg;
    // A slider's: 1 cm by default.
    let sj_m = ctx.positive(
        "estimator.initial_std_joints_m",
        e.initial_std_joints_m.unwrap_or(0.01),
    )?;
    let sv = ctx.positive(
        "estimator.initial_std_velocity",
        e.initial_std_velocity.unwrap_or(0.1),
    )?;
    let sr = ctx.positive(
        "estimator.initial_std_rates_deg",
        e.initial_std_rates_deg.unwrap_or(5.0),
    )? * deg;
    let initial_variance = (0..layout.nx())
        .map(|i| {
            let s = match layout.group_of(i) {
                Group::Position => sp,
                Group::Attitude => sa,
                Group::Joints if !layout.is_angular(i) => sj_m,
                Group::Joints => sj,
                Group::Velocity => sv,
                // A slider's rate: 5 cm/s, the linear counterpart of the 5°/s default.
                Group::JointRates if !layout.is_angular(i) => 0.05,
                Group::AttitudeRate | Group::JointRates => sr,
            };
            s * s
        })
        .collect();
    Ok((initial_error, initial_variance))
}

/// `estimator.disturbance` and `[estimator.disturbance_model]`. Defaults: none; random walks
/// 0.003 N/√s (force) and 1e-5 N·m/√s (base and joint torques), slow: what they stand for
/// (a mass, thrust or CoM the model has wrong) does not change in flight; initial estimate
/// zero with standard deviations 3 N (a 6 % mass error), 0.001 N·m on the base's torques and
/// 0.02 N·m on the joints' (a 10 % link-mass error at the paper's reference). Tuned on the
/// paper case: faster walks or wider priors buy no robustness in the mismatch campaign and
/// cost estimation accuracy. The base's torques above all: the paper's sensors see them only
/// through the position (four integrations), so a wide prior lets the filter explain its
/// first seconds of estimation error as a torque. On the nominal paper case (10 seeds) the
/// attitude estimation RMSE is 24 % above the paper's filter's with 0.02 N·m, 19 % with
/// 0.005, 11 % with 0.002 and 7 % with 0.001, while the mismatch campaign keeps 38 of 40 at
/// each of them (with near-zero priors it falls to 11 of 40).
fn disturbance_spec(
    ctx: &Ctx,
    e: &RawEstimator,
    layout: &StateLayout,
) -> Result<DisturbanceSpec, ExperimentError> {
    let nq = layout.nq();
    let n = layout.n_joints;
    let selection = match &e.disturbance {
        None => DisturbanceSelection::None,
        Some(RawSelection::Mode(m)) if m == "none" => DisturbanceSelection::None,
        Some(RawSelection::Mode(m)) if m == "observable" => DisturbanceSelection::Observable,
        Some(RawSelection::Mode(m)) => {
            return Err(ctx.invalid(
                "estimator.disturbance",
                format!("\"{m}\": give \"none\", \"observable\" or a list of components"),
            ))
        }
        Some(RawSelection::List(names)) => {
            let mut picked = Vec::new();
            for name in names {
                let c = (0..nq)
                    .find(|&c| disturbance_component_name(layout, c) == *name)
                    .ok_or_else(|| {
                        let all: Vec<String> = (0..nq)
                            .map(|c| disturbance_component_name(layout, c))
                            .collect();
                        ctx.invalid(
                            "estimator.disturbance",
                            format!(
                                "unknown component \"{name}\" (components: {})",
                                all.join(", ")
                            ),
                        )
                    })?;
                if picked.contains(&c) {
                    return Err(ctx.invalid(
                        "estimator.disturbance",
                        format!("\"{name}\" is listed twice"),
                    ));
                }
                picked.push(c);
            }
            picked.sort_unstable();
            DisturbanceSelection::Listed(picked)
        }
    };
    let default = RawDisturbanceModel::default();
    let m = e.disturbance_model.as_ref().unwrap_or(&default);
    if e.disturbance_model.is_some() && selection == DisturbanceSelection::None {
        return Err(ctx.invalid(
            "estimator.disturbance_model",
            "only used with estimator.disturbance = \"observable\" or a list",
        ));
    }
    let key = |k: &str| format!("estimator.disturbance_model.{k}");
    let rw = |k: &str, v: Option<f64>, d: f64| ctx.non_negative(&key(k), v.unwrap_or(d));
    let std = |k: &str, v: Option<f64>, d: f64| ctx.positive(&key(k), v.unwrap_or(d));
    let (rf, rt, rj) = (
        rw("force_random_walk", m.force_random_walk, 0.003)?,
        rw("torque_random_walk", m.torque_random_walk, 1e-5)?,
        rw("joint_random_walk", m.joint_random_walk, 1e-5)?,
    );
    let (sf, st, sj) = (
        std("initial_std_force", m.initial_std_force, 3.0)?,
        std("initial_std_torque", m.initial_std_torque, 0.001)?,
        std("initial_std_joints", m.initial_std_joints, 0.02)?,
    );
    let mut initial = Vec::with_capacity(nq);
    initial.extend(ctx.vec3(
        &key("initial_force"),
        m.initial_force.as_deref().unwrap_or(&[0.0; 3]),
    )?);
    initial.extend(ctx.vec3(
        &key("initial_torque"),
        m.initial_torque.as_deref().unwrap_or(&[0.0; 3]),
    )?);
    initial.extend(ctx.joints(
        &key("initial_joints"),
        m.initial_joints.as_deref().unwrap_or(&vec![0.0; n]),
        n,
        1.0,
    )?);
    let per = |f: f64, t: f64, j: f64| -> Vec<f64> {
        (0..nq)
            .map(|c| match c {
                0..=2 => f,
                3..=5 => t,
                _ => j,
            })
            .collect()
    };
    Ok(DisturbanceSpec {
        selection,
        random_walk: per(rf, rt, rj),
        initial,
        initial_std: per(sf, st, sj),
    })
}

/// Validates `[imu]` (the defaults and their source are in [`ImuSpec::default_at`]; the
/// filter's bias prior defaults to a common simulator's turn-on biases, 0.0087 rad/s and
/// 0.196 m/s²).
pub(super) fn imu_setup(
    ctx: &Ctx,
    i: &RawImu,
    engine_dt: f64,
    estimator_dt: Option<f64>,
) -> Result<ImuSetup, ExperimentError> {
    let rate = ctx.positive("imu.rate", i.rate)?;
    let period = 1.0 / rate;
    if !whole(period, engine_dt) {
        return Err(ctx.invalid(
            "imu.rate",
            format!(
                "the IMU period {period} s must be a whole number of engine steps ({engine_dt} s)"
            ),
        ));
    }
    let Some(est_dt) = estimator_dt else {
        return Err(ctx.invalid("imu", "an IMU needs an [estimator] section to feed"));
    };
    if !whole(period, est_dt) {
        return Err(ctx.invalid(
            "imu.rate",
            format!("the IMU period {period} s must be a whole number of estimator periods ({est_dt} s); set estimator.rate"),
        ));
    }
    let d = ImuSpec::default_at(rate, i.seed.unwrap_or(DEFAULT_IMU_SEED));
    let positive =
        |k: &str, v: Option<f64>, def: f64| ctx.positive(&format!("imu.{k}"), v.unwrap_or(def));
    let non_negative =
        |k: &str, v: Option<f64>, def: f64| ctx.non_negative(&format!("imu.{k}"), v.unwrap_or(def));
    let dropout = ctx.finite("imu.dropout", i.dropout.unwrap_or(0.0))?;
    if !(0.0..1.0).contains(&dropout) {
        return Err(ctx.invalid("imu.dropout", format!("{dropout} must be in [0, 1)")));
    }
    let spec = ImuSpec {
        rate,
        gyro_noise_density: positive(
            "gyro_noise_density",
            i.gyro_noise_density,
            d.gyro_noise_density,
        )?,
        gyro_bias_random_walk: non_negative(
            "gyro_bias_random_walk",
            i.gyro_bias_random_walk,
            d.gyro_bias_random_walk,
        )?,
        accel_noise_density: positive(
            "accel_noise_density",
            i.accel_noise_density,
            d.accel_noise_density,
        )?,
        accel_bias_random_walk: non_negative(
            "accel_bias_random_walk",
            i.accel_bias_random_walk,
            d.accel_bias_random_walk,
        )?,
        gyro_initial_bias: ctx.vec3(
            "imu.gyro_initial_bias",
            i.gyro_initial_bias.as_deref().unwrap_or(&[0.0; 3]),
        )?,
        accel_initial_bias: ctx.vec3(
            "imu.accel_initial_bias",
            i.accel_initial_bias.as_deref().unwrap_or(&[0.0; 3]),
        )?,
        dropout,
        seed: d.seed,
        vertical_force: match i.vertical_force.as_deref() {
            None | Some("felt") => VerticalForce::Felt,
            Some("weight") => VerticalForce::Weight,
            Some(other) => {
                return Err(ctx.invalid(
                    "imu.vertical_force",
                    format!("\"{other}\" is not one of \"felt\", \"weight\""),
                ))
            }
        },
    };
    let g = positive("gyro_bias_std", i.gyro_bias_std, DEFAULT_BIAS_STD[0])?;
    let a = positive("accel_bias_std", i.accel_bias_std, DEFAULT_BIAS_STD[3])?;
    let measurement_noise = ctx.non_negative_list(
        "imu.measurement_noise",
        &i.measurement_noise,
        spec.noise_variance(),
        6,
    )?;
    if measurement_noise.iter().any(|v| *v <= 0.0) {
        return Err(ctx.invalid("imu.measurement_noise", "every variance must be positive"));
    }
    Ok(ImuSetup {
        spec,
        estimate_biases: i.estimate_biases.unwrap_or(true),
        bias_std: [g, g, g, a, a, a],
        measurement_noise,
    })
}
