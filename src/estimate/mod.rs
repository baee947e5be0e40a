//! State estimation (paper section 4), and the plug-in trait every estimator implements.
//!
//! Filters are small types behind one trait, [`Estimator`]: the estimate goes in and comes
//! out. Every built-in filter predicts through the same discretized analytic model (RK4 over
//! the estimator period with the input held, paper eq. 33) and corrects with each sensor's
//! measurement model ([`crate::sensor::Sensor::predict`]); for the paper's sensors that is
//! the linear y = H x + v of eq. 34 (H selects X, Y, Z, ψ, q). A dropped measurement channel
//! (NaN) is left out of that update. Covariance updates for a linear H use the Joseph form
//! P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ, which equals the paper's eq. (46) P = P⁻ − K P_y Kᵀ
//! (the sigma points reproduce P⁻ exactly, so P_y = H P⁻ Hᵀ + R) but keeps P symmetric
//! positive semidefinite under rounding.
//!
//! True-state feedback is an estimator too: [`TrueState`] takes the word of a perfect
//! full-state sensor ([`crate::sensor::full_state::FullState`]).
//!
//! ```
//! use muav_validate::estimate::{Estimate, Estimator, Measurement, TrueState};
//! use muav_validate::sensor::{full_state::FullState, PlantSample, Sensor};
//! use muav_validate::vehicle::state::StateLayout;
//! use nalgebra::{DMatrix, DVector};
//!
//! let layout = StateLayout::new(4, 2);
//! let mut sensor = FullState::new(&layout, 0.01);
//! let truth: Vec<f64> = (0..16).map(|i| i as f64).collect();
//! let mut y = vec![0.0; 16];
//! sensor.sample(&PlantSample::at_rest(0.0, &truth, 9.81), &mut y);
//! let mut est = TrueState::new(0.01);
//! let start = Estimate { x: DVector::zeros(16), p: DMatrix::zeros(16, 16) };
//! let (e, _) = est
//!     .update(start, Measurement { index: 0, sensor: &mut sensor, y: &y, inputs: &[0.0; 6] }, 0.0)
//!     .unwrap();
//! assert_eq!(e.x.as_slice(), truth.as_slice());
//! ```

pub mod ekf;
pub mod gain;
pub mod joseph;
pub mod moments;
pub mod observability;
pub mod sigma;
pub mod srukf;
pub mod ukf;

use crate::math::batch::Batch;
use crate::model::integrate::Rk4;
use crate::model::{Forcing, Model, ModelData, ModelError, PointPayload};
use crate::sensor::Sensor;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A state estimate: mean and covariance. The first nx entries are the plant state in the
/// paper's order; an estimator may append states of its own (see [`Estimator::augmentation`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Mean: the plant state (paper order), then the estimator's own states.
    pub x: DVector<f64>,
    /// Covariance of the mean.
    pub p: DMatrix<f64>,
}

/// What one measurement update saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateInfo {
    /// Normalized innovation squared νᵀ P_y⁻¹ ν.
    pub nis: f64,
    /// Channels used (its chi-square degrees of freedom).
    pub channels: usize,
}

impl UpdateInfo {
    /// An update that used no channel.
    pub const NONE: UpdateInfo = UpdateInfo {
        nis: 0.0,
        channels: 0,
    };
}

/// One sensor's measurement handed to an estimator.
pub struct Measurement<'a> {
    /// The sensor's index among the run's sensors (the order they were given in).
    pub index: usize,
    /// The sensor, whose nominal model ([`Sensor::predict`]) the filter may use.
    pub sensor: &'a mut dyn Sensor,
    /// The measurement (NaN for lost channels).
    pub y: &'a [f64],
    /// The inputs held over the current period.
    pub inputs: &'a [f64],
}

/// The states an estimator keeps beyond the plant state, in the order they follow it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Augmentation {
    /// Estimated disturbance components (indices into [force (world, 3), torque (body, 3),
    /// joint torques (n)]), in state order.
    pub disturbance: Vec<usize>,
    /// Whether the mass of a point payload is a state (after the disturbance).
    pub payload: bool,
    /// Per sensor (by index), the number of its bias states, in state order after the
    /// disturbance and the payload.
    pub sensor_bias: Vec<(usize, usize)>,
    /// Names of the extra states, for reports.
    pub names: Vec<String>,
}

impl Augmentation {
    /// Number of extra states.
    pub fn len(&self) -> usize {
        self.disturbance.len()
            + usize::from(self.payload)
            + self.sensor_bias.iter().map(|(_, n)| n).sum::<usize>()
    }
    /// Whether there are no extra states.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The sigma-point set cannot be built from its parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SigmaSetError {
    /// The scaled symmetric set's spread n + λ is not positive.
    #[error("n + λ = {n_plus_lambda} must be positive (α = {alpha}, κ = {kappa})")]
    Spread {
        /// n + λ.
        n_plus_lambda: f64,
        /// α.
        alpha: f64,
        /// κ.
        kappa: f64,
    },
    /// The simplex set's central weight W₀ is outside 0 ≤ W₀ < 1 (holds W₀).
    #[error("simplex W0 = {0} must be in [0, 1)")]
    SimplexWeight(f64),
    /// A non-central sigma point's mean weight is negative; the square-root UKF needs them ≥ 0.
    #[error("the square-root UKF needs non-negative outer weights")]
    NegativeOuterWeights,
}

/// Why a filter could not be built or why a step failed (with the step's time).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    /// A matrix that must be positive definite is not (a factorization or downdate failed).
    #[error("t = {time:.4} s: {what} is not positive definite (pivot {pivot}): the covariance lost definiteness")]
    NotPositiveDefinite {
        /// s: the time of the step.
        time: f64,
        /// Which matrix.
        what: &'static str,
        /// The failing pivot.
        pivot: usize,
    },
    /// A matrix decomposition or triangular solve failed.
    #[error("t = {time:.4} s: the {what} decomposition failed")]
    Decomposition {
        /// s: the time of the step.
        time: f64,
        /// Which decomposition or solve.
        what: &'static str,
    },
    /// The process model could not be evaluated.
    #[error("t = {time:.4} s: process model: {source}")]
    Model {
        /// s: the time of the step.
        time: f64,
        /// The model's error.
        source: ModelError,
    },
    /// The estimate became non-finite.
    #[error("t = {time:.4} s: the estimate became non-finite")]
    NonFinite {
        /// s: the time of the step.
        time: f64,
    },
    /// The sigma-point set cannot be built from the configuration.
    #[error(transparent)]
    SigmaSet(#[from] SigmaSetError),
    /// A configuration or measurement has the wrong number of values.
    #[error("{what} needs {expected} values, got {got}")]
    Dimension {
        /// What has the wrong count.
        what: String,
        /// The number needed.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// The filter kind has no payload mass state.
    #[error("the {filter} has no payload state (the UKF kinds have)")]
    NoPayloadState {
        /// The filter's name.
        filter: &'static str,
    },
}

/// A state estimator (see the module documentation).
pub trait Estimator {
    /// Short name for reports ("ukf-cholesky", "ekf", …).
    fn name(&self) -> &str;
    /// The estimator's period (s): a whole number of engine steps dividing the control period;
    /// it predicts over one period at a time.
    fn period(&self) -> f64;
    /// The states it keeps beyond the plant state (none by default).
    fn augmentation(&self) -> Augmentation {
        Augmentation::default()
    }
    /// Whether it checks its own covariance (factorizes it every step and reports a loss of
    /// definiteness as an [`EstimateError`]). When false (the default, for estimators the
    /// crate did not write) the loop checks every estimate it hands back: finite, P square,
    /// symmetric and positive definite; a bad one stops the run as a fault naming the time,
    /// the estimator and the channel.
    fn checks_own_covariance(&self) -> bool {
        false
    }
    /// Propagates the estimate over one period with `inputs` held; `time` is the end of the
    /// period (for messages).
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError>;
    /// Corrects with one sensor's measurement (NaN entries are lost channels).
    fn update(
        &mut self,
        estimate: Estimate,
        measurement: Measurement,
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError>;
}

/// True-state feedback as an estimator: it takes the word of a perfect full-state sensor
/// ([`crate::sensor::full_state::FullState`]) and keeps no covariance.
#[derive(Clone, Debug)]
pub struct TrueState {
    period: f64,
}

impl TrueState {
    /// Fed every `period` seconds.
    pub fn new(period: f64) -> Self {
        Self { period }
    }
}

impl Estimator for TrueState {
    fn checks_own_covariance(&self) -> bool {
        true
    }
    fn name(&self) -> &str {
        "truth"
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn predict(
        &mut self,
        estimate: Estimate,
        _: &[f64],
        _: f64,
    ) -> Result<Estimate, EstimateError> {
        Ok(estimate)
    }
    fn update(
        &mut self,
        mut estimate: Estimate,
        measurement: Measurement,
        _: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        let n = estimate.x.len();
        if measurement.y.len() != n {
            return Err(EstimateError::Dimension {
                what: format!(
                    "the true-state feedback's measurement ({})",
                    measurement.sensor.name()
                ),
                expected: n,
                got: measurement.y.len(),
            });
        }
        estimate.x.copy_from_slice(measurement.y);
        Ok((estimate, UpdateInfo::NONE))
    }
}

/// Which filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Scaled symmetric UKF, 2n + 1 points (the paper's).
    Ukf,
    /// Spherical-simplex UKF, n + 2 points.
    UkfSimplex,
    /// Square-root UKF (Cholesky factor propagated by QR and rank-1 updates).
    SrUkf,
    /// Extended Kalman filter with exact Jacobians of the discretized model (AD).
    Ekf,
}

/// Matrix square root used for the sigma points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SqrtMethod {
    /// Lower Cholesky factor L, P = L Lᵀ (columns of L).
    Cholesky,
    /// U Σ^{1/2} from the SVD P = U Σ Uᵀ (the paper's).
    Svd,
}

/// Filter settings.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorConfig {
    /// Which filter.
    pub kind: EstimatorKind,
    /// Matrix square root the sigma points are built with.
    pub sqrt: SqrtMethod,
    /// Scaled unscented transform: λ = α²(n + κ) − n, β for the prior's kurtosis.
    pub alpha: f64,
    /// Scaled unscented transform's β: W₀ᶜ = W₀ᵐ + 1 − α² + β.
    pub beta: f64,
    /// Scaled unscented transform's κ.
    pub kappa: f64,
    /// Spherical simplex: weight of the central point, 0 ≤ W₀ < 1.
    pub simplex_w0: f64,
    /// Q* diagonal (per estimator step), nx values.
    pub process_noise: Vec<f64>,
    /// R* diagonal per sensor (in the run's sensor order), one value per channel.
    pub measurement_noise: Vec<Vec<f64>>,
    /// Estimator period (s).
    pub dt: f64,
    /// States kept beyond the plant state (none for the paper's filter).
    pub augmentation: AugmentationConfig,
}

/// The mass of a point payload as a filter state: the point (see [`PointPayload`]: the
/// mass enters the mass matrix, the Coriolis and gravity terms, so that the filter's model
/// carries what a grasped load does to the arm's inertia, which a generalized-force
/// disturbance cannot) and its mass's random walk.
///
/// A negative mass is no vehicle: B loses definiteness already at about −0.07 kg at the
/// paper's arm tip (the elbow's own inertia over the arm's length squared), where a sigma
/// point of a wide prior falls. So the filters project the mass onto m ≥ 0, the constraint
/// handling of Kandepu, Foss and Imsland ("Applying the unscented Kalman filter for nonlinear
/// state estimation", J. Process Control 18, 2008): every point is clipped to m ≥ 0 before
/// it propagates (the process model keeps the clipped value), and the measurement models
/// read a negative mass as zero. A NaN mass is not clipped (it fails as any NaN state does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadState {
    /// The payload: the body that carries it and its position there; its mass is the
    /// estimated state.
    pub point: PointPayload,
    /// kg/√s.
    pub random_walk: f64,
}

/// The extra states of a filter and their random walks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AugmentationConfig {
    /// Estimated disturbance components (indices into the component form [force (world, 3),
    /// torque (body, 3), joint torques (n)], see [`Model::add_disturbance`]) with each one's
    /// random-walk intensity (N/√s or N·m/√s).
    pub disturbance: Vec<(usize, f64)>,
    /// The mass of a point payload as a state, after the disturbance.
    pub payload: Option<PayloadState>,
    /// Per sensor index whose biases are estimated, each bias state's random-walk intensity
    /// (the channel's unit per √s).
    pub sensor_bias: Vec<(usize, Vec<f64>)>,
}

impl AugmentationConfig {
    /// Number of extra states.
    pub fn len(&self) -> usize {
        self.disturbance.len()
            + usize::from(self.payload.is_some())
            + self.sensor_bias.iter().map(|(_, b)| b.len()).sum::<usize>()
    }

    /// The payload mass's index in the filter state, when it is a state.
    pub fn payload_index(&self, nx: usize) -> Option<usize> {
        self.payload.map(|_| nx + self.disturbance.len())
    }

    /// Whether there are no extra states.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Process noise of the extra states over one period `dt`: σ² dt each.
    pub fn process_noise(&self, dt: f64) -> Vec<f64> {
        self.disturbance
            .iter()
            .map(|(_, s)| s * s * dt)
            .chain(self.payload.iter().map(|p| p.random_walk.powi(2) * dt))
            .chain(
                self.sensor_bias
                    .iter()
                    .flat_map(|(_, b)| b.iter().map(move |s| s * s * dt)),
            )
            .collect()
    }

    /// The augmentation as reported (names of the extra states).
    pub fn describe(
        &self,
        layout: &crate::vehicle::state::StateLayout,
        sensors: &[&str],
    ) -> Augmentation {
        let mut names: Vec<String> = self
            .disturbance
            .iter()
            .map(|(c, _)| disturbance_component_name(layout, *c))
            .collect();
        if self.payload.is_some() {
            names.push("payload_mass".to_string());
        }
        for (s, b) in &self.sensor_bias {
            let sensor = sensors.get(*s).copied().unwrap_or("sensor");
            names.extend((0..b.len()).map(|k| format!("{sensor}_bias_{k}")));
        }
        Augmentation {
            disturbance: self.disturbance.iter().map(|(c, _)| *c).collect(),
            payload: self.payload.is_some(),
            sensor_bias: self
                .sensor_bias
                .iter()
                .map(|(s, b)| (*s, b.len()))
                .collect(),
            names,
        }
    }

    /// Offset of sensor `index`'s bias states in the augmented state, if they are estimated.
    pub fn bias_offset(&self, nx: usize, index: usize) -> Option<(usize, usize)> {
        let mut at = nx + self.disturbance.len() + usize::from(self.payload.is_some());
        for (s, b) in &self.sensor_bias {
            if *s == index {
                return Some((at, b.len()));
            }
            at += b.len();
        }
        None
    }
}

/// How a filter's state splits, [x (nx); d (estimated disturbance components); payload mass;
/// sensor biases],
/// and the measurement model of a sensor at such a state.
#[derive(Clone, Debug)]
pub struct FilterLayout {
    /// Plant state dimension.
    pub nx: usize,
    /// Filter state dimension.
    pub n: usize,
    /// The extra states beyond the plant state.
    pub augmentation: AugmentationConfig,
    /// The plant state's layout (the first nx filter states).
    layout: crate::vehicle::state::StateLayout,
    components: Vec<f64>,
    /// [`Self::predict_measurements`]'s components of every column (kept between calls).
    columns_components: Vec<f64>,
    zeros: Vec<f64>,
    /// Read a negative payload mass as zero (see [`PayloadState`]).
    project_payload: bool,
}

impl FilterLayout {
    /// The layout of a filter over `layout`'s plant state with `augmentation`'s extra states.
    pub fn new(
        layout: &crate::vehicle::state::StateLayout,
        augmentation: &AugmentationConfig,
    ) -> Self {
        Self {
            nx: layout.nx(),
            n: layout.nx() + augmentation.len(),
            augmentation: augmentation.clone(),
            layout: *layout,
            components: vec![0.0; layout.nq()],
            columns_components: Vec::new(),
            // Room for any sensor's biases that are not estimated (read as zero).
            zeros: vec![0.0; 64],
            project_payload: true,
        }
    }

    /// The same layout reading a payload mass as it is, negative too: for derivatives at
    /// m = 0 by central differences (the model is still a vehicle a step of 1e-6 kg below
    /// zero), which the projection would halve.
    pub fn unprojected(mut self) -> Self {
        self.project_payload = false;
        self
    }

    /// States whose sigma points propagate as pure offsets: the position (nothing in the
    /// dynamics depends on it) and the sensor biases (random walks the dynamics never see).
    pub fn passive(&self) -> Vec<usize> {
        let bias_start = self.nx
            + self.augmentation.disturbance.len()
            + usize::from(self.augmentation.payload.is_some());
        self.layout.position().chain(bias_start..self.n).collect()
    }

    /// The payload of filter state `z` (its point and estimated mass, a negative one read as
    /// zero: see [`PayloadState`]), when it is a state.
    pub fn payload_of(&self, z: &[f64]) -> Option<(PointPayload, f64)> {
        let p = self.augmentation.payload?;
        let m = z[self.augmentation.payload_index(self.nx)?];
        Some((
            p.point,
            if self.project_payload {
                feasible_mass(m)
            } else {
                m
            },
        ))
    }

    /// The disturbance of filter state `z` in component form into `out`.
    pub fn disturbance_of(&self, z: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (k, (c, _)) in self.augmentation.disturbance.iter().enumerate() {
            out[*c] = z[self.nx + k];
        }
    }

    /// ŷᵢ = h(χᵢ, contextᵢ) of sensor `index` for every column χᵢ of `chi` (filter states),
    /// into the columns of `ys` (the sensor's channels × the columns), through
    /// [`Sensor::predict_many`]: each column as [`Self::predict_measurement`] gives it.
    pub fn predict_measurements(
        &mut self,
        chi: &DMatrix<f64>,
        sensor: &mut dyn Sensor,
        index: usize,
        inputs: &[f64],
        ys: &mut DMatrix<f64>,
    ) {
        let (rows, npts) = (chi.nrows(), chi.ncols());
        let z = |i: usize| &chi.as_slice()[i * rows..(i + 1) * rows];
        // Every column's disturbance components, one after the other, in a buffer kept
        // between calls.
        let nc = self.components.len();
        let mut flat = std::mem::take(&mut self.columns_components);
        flat.resize(npts * nc, 0.0);
        for (i, c) in flat.chunks_mut(nc.max(1)).enumerate().take(npts) {
            self.disturbance_of(z(i), c);
        }
        let components: Vec<&[f64]> = (0..npts).map(|i| &flat[i * nc..(i + 1) * nc]).collect();
        let bias_range = self.augmentation.bias_offset(self.nx, index);
        let zeros = &self.zeros[..sensor.bias_states().min(self.zeros.len())];
        let contexts: Vec<crate::sensor::MeasurementContext> = (0..npts)
            .map(|i| crate::sensor::MeasurementContext {
                inputs,
                disturbance: components[i],
                payload: self.payload_of(z(i)),
                bias: match bias_range {
                    Some((at, len)) => &z(i)[at..at + len],
                    None => zeros,
                },
            })
            .collect();
        let xs: Vec<&[f64]> = (0..npts).map(|i| &z(i)[..self.nx]).collect();
        let m = ys.nrows();
        let mut out: Vec<&mut [f64]> = ys.as_mut_slice().chunks_mut(m).collect();
        sensor.predict_many(&xs, &contexts, &mut out);
        drop(contexts);
        drop(components);
        self.columns_components = flat;
    }

    /// ŷ = h(x, context) of sensor `index` at filter state `z`, into `y`.
    pub fn predict_measurement(
        &mut self,
        z: &[f64],
        sensor: &mut dyn Sensor,
        index: usize,
        inputs: &[f64],
        y: &mut [f64],
    ) {
        let mut components = std::mem::take(&mut self.components);
        self.disturbance_of(z, &mut components);
        let bias: &[f64] = match self.augmentation.bias_offset(self.nx, index) {
            Some((at, len)) => &z[at..at + len],
            None => &self.zeros[..sensor.bias_states().min(self.zeros.len())],
        };
        let context = crate::sensor::MeasurementContext {
            inputs,
            disturbance: &components,
            payload: self.payload_of(z),
            bias,
        };
        sensor.predict(&z[..self.nx], &context, y);
        self.components = components;
    }
}

/// A payload mass projected onto m ≥ 0 (see [`PayloadState`]); NaN stays NaN.
fn feasible_mass(m: f64) -> f64 {
    if m < 0.0 {
        0.0
    } else {
        m
    }
}

/// The name of disturbance component `c`: force_x … torque_z, then joint_1 … joint_n.
pub fn disturbance_component_name(layout: &crate::vehicle::state::StateLayout, c: usize) -> String {
    const BASE: [&str; 6] = [
        "force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z",
    ];
    match BASE.get(c) {
        Some(name) => (*name).to_string(),
        None if c < layout.nq() => format!("joint_{}", c - layout.joint(0) + 1),
        None => format!("component_{c}"),
    }
}

/// The paper's Q* (section 5): 1e-5 on the three linear velocities, 1e-6 on the attitude and
/// joint rates, 0 elsewhere.
pub fn paper_process_noise(nx: usize) -> Vec<f64> {
    let l = crate::vehicle::state::StateLayout::from_nq(nx / 2);
    (0..nx)
        .map(|i| match i {
            i if i < l.nq() => 0.0,
            i if i < l.linear_velocity().end => 1e-5,
            _ => 1e-6,
        })
        .collect()
}

/// The discretized process model: RK4 over one estimator period with the input held, on the
/// filter's state [x; d; m; b]: the plant state x moves under the disturbance d and with the
/// payload mass m (both held), the disturbance, the mass and the sensor biases b are random
/// walks (their mean stays).
#[derive(Clone, Debug)]
pub struct ProcessModel {
    /// The analytic model it integrates.
    pub model: Model,
    data: ModelData<f64>,
    rk: Rk4,
    /// s: the estimator period.
    pub dt: f64,
    /// Estimated disturbance components, in state order after x.
    disturbance: Vec<usize>,
    /// The point payload and its mass's index in the filter state, when it is a state.
    payload: Option<(PointPayload, usize)>,
    /// Scratch: the disturbance in component form.
    components: Vec<f64>,
    /// The same in [`LANES`] lanes, for [`Self::propagate_columns`].
    lanes: Lanes,
}

pub use crate::math::batch::LANES;
pub use gain::kalman_gain;
pub use joseph::joseph_covariance;

/// Scratch of the batched propagation: model data, integrator, state, inputs and
/// disturbance, each in [`LANES`] lanes.
#[derive(Clone, Debug)]
struct Lanes {
    data: ModelData<Batch<LANES>>,
    rk: Rk4<Batch<LANES>>,
    x: Vec<Batch<LANES>>,
    inputs: Vec<Batch<LANES>>,
    components: Vec<Batch<LANES>>,
}

impl ProcessModel {
    /// The process model of a filter without extra states.
    pub fn new(model: &Model, dt: f64) -> Self {
        Self::augmented(model, dt, &AugmentationConfig::default())
    }

    /// The process model of a filter with `augmentation`.
    pub fn augmented(model: &Model, dt: f64, augmentation: &AugmentationConfig) -> Self {
        Self {
            model: model.clone(),
            data: model.data(),
            rk: Rk4::new(model.layout().nx()),
            dt,
            disturbance: augmentation.disturbance.iter().map(|(c, _)| *c).collect(),
            payload: augmentation.payload.map(|p| {
                (
                    p.point,
                    model.layout().nx() + augmentation.disturbance.len(),
                )
            }),
            components: vec![0.0; model.layout().nq()],
            lanes: Lanes {
                data: model.data(),
                rk: Rk4::new(model.layout().nx()),
                x: vec![Batch::splat(0.0); model.layout().nx()],
                inputs: vec![Batch::splat(0.0); model.layout().nu()],
                components: vec![Batch::splat(0.0); model.layout().nq()],
            },
        }
    }

    /// The disturbance of the filter state `z` in component form (zeros where not estimated).
    pub fn disturbance_of(&self, z: &[f64], out: &mut [f64]) {
        let nx = self.model.layout().nx();
        out.fill(0.0);
        for (k, &c) in self.disturbance.iter().enumerate() {
            out[c] = z[nx + k];
        }
    }

    /// z ← F(z, u) in place (z = [x; d; b], or just x for the paper's filter).
    pub fn propagate(
        &mut self,
        z: &mut [f64],
        inputs: &[f64],
        time: f64,
    ) -> Result<(), EstimateError> {
        let nx = self.model.layout().nx();
        let result = if let Some((point, at)) = self.payload {
            // Projected onto m ≥ 0 (see [`PayloadState`]), and kept so.
            z[at] = feasible_mass(z[at]);
            let mass = z[at];
            let mut components = std::mem::take(&mut self.components);
            self.disturbance_of(z, &mut components);
            let forcing = Forcing {
                disturbance: (!self.disturbance.is_empty()).then_some(&components[..]),
                payload: Some((&point, mass)),
            };
            let r = self.rk.step_forced(
                &self.model,
                &mut self.data,
                &mut z[..nx],
                inputs,
                forcing,
                self.dt,
            );
            self.components = components;
            r
        } else if self.disturbance.is_empty() {
            self.rk
                .step(&self.model, &mut self.data, &mut z[..nx], inputs, self.dt)
        } else {
            let mut components = std::mem::take(&mut self.components);
            self.disturbance_of(z, &mut components);
            let r = self.rk.step_disturbed(
                &self.model,
                &mut self.data,
                &mut z[..nx],
                inputs,
                &components,
                self.dt,
            );
            self.components = components;
            r
        };
        result.map_err(|source| EstimateError::Model { time, source })
    }

    /// Propagates the columns `columns` of `chi` (each a filter state z) in place, as
    /// [`Self::propagate`] does one by one, [`LANES`] at a time: every column's result is
    /// bit-identical to propagating it alone (the batch does each lane's operations in the
    /// same order). A batch that fails is propagated again column by column, so that the
    /// error names the same point and carries the same figures as the one-by-one loop.
    pub fn propagate_columns(
        &mut self,
        chi: &mut DMatrix<f64>,
        columns: &[usize],
        inputs: &[f64],
        time: f64,
    ) -> Result<(), EstimateError> {
        let nx = self.model.layout().nx();
        for (u, v) in self.lanes.inputs.iter_mut().zip(inputs) {
            *u = Batch::splat(*v);
        }
        if let Some((_, at)) = self.payload {
            // Projected onto m ≥ 0 as in `propagate`, before the points are packed.
            for &i in columns {
                chi[(at, i)] = feasible_mass(chi[(at, i)]);
            }
        }
        for chunk in columns.chunks(LANES) {
            // A short last batch repeats its last column in the spare lanes (a state that
            // is known to evaluate, discarded afterwards).
            let column = |l: usize| chunk[l.min(chunk.len() - 1)];
            let lanes = &mut self.lanes;
            for (r, x) in lanes.x.iter_mut().enumerate() {
                *x = Batch(std::array::from_fn(|l| chi[(r, column(l))]));
            }
            let disturbance = if self.disturbance.is_empty() {
                None
            } else {
                lanes.components.fill(Batch::splat(0.0));
                for (k, &c) in self.disturbance.iter().enumerate() {
                    lanes.components[c] = Batch(std::array::from_fn(|l| chi[(nx + k, column(l))]));
                }
                Some(lanes.components.as_slice())
            };
            let payload = self
                .payload
                .as_ref()
                .map(|(point, at)| (point, Batch(std::array::from_fn(|l| chi[(*at, column(l))]))));
            let result = lanes.rk.step_lanes(
                &self.model,
                &mut lanes.data,
                &mut lanes.x,
                &lanes.inputs,
                Forcing {
                    disturbance,
                    payload,
                },
                self.dt,
            );
            if result.is_ok() {
                for (l, &i) in chunk.iter().enumerate() {
                    for (r, x) in lanes.x.iter().enumerate() {
                        chi[(r, i)] = x.0[l];
                    }
                }
                continue;
            }
            let mut z = vec![0.0; chi.nrows()];
            for &i in chunk {
                z.copy_from_slice(chi.column(i).as_slice());
                self.propagate(&mut z, inputs, time)?;
                chi.column_mut(i).copy_from_slice(&z);
            }
        }
        Ok(())
    }
}

/// The available rows of a measurement through a selection: (measurement row, state index)
/// for every channel that is not NaN.
pub fn available_rows(selection: &[usize], y: &[f64]) -> Vec<(usize, usize)> {
    selection
        .iter()
        .enumerate()
        .filter(|(r, _)| y[*r].is_finite())
        .map(|(r, &i)| (r, i))
        .collect()
}

/// Checks a measurement's length against its sensor and the filter's R*.
pub fn check_measurement(
    measurement: &Measurement,
    r_star: &[Vec<f64>],
) -> Result<(), EstimateError> {
    let sensor = &measurement.sensor;
    let channels = sensor.channels().len();
    let Some(r) = r_star.get(measurement.index) else {
        return Err(EstimateError::Dimension {
            what: "the filter's measurement noise R* (one list per sensor)".into(),
            expected: measurement.index + 1,
            got: r_star.len(),
        });
    };
    for (what, got) in [
        (
            format!("sensor '{}' measurement", sensor.name()),
            measurement.y.len(),
        ),
        (format!("R* of sensor '{}'", sensor.name()), r.len()),
    ] {
        if got != channels {
            return Err(EstimateError::Dimension {
                what,
                expected: channels,
                got,
            });
        }
    }
    Ok(())
}

/// Kalman update for a linear measurement with the available rows (r, state index):
/// K = P⁻ Hᵀ P_y⁻¹, P_y = H P⁻ Hᵀ + R, Joseph-form covariance. Returns the NIS.
pub fn linear_update(
    estimate: &mut Estimate,
    rows: &[(usize, usize)],
    y: &[f64],
    r_diag: &[f64],
    time: f64,
) -> Result<UpdateInfo, EstimateError> {
    let m = rows.len();
    if m == 0 {
        return Ok(UpdateInfo::NONE);
    }
    let n = estimate.x.len();
    let p = &estimate.p;
    // P Hᵀ: columns of P at the measured indices.
    let pht = DMatrix::from_fn(n, m, |i, c| p[(i, rows[c].1)]);
    let mut py = DMatrix::from_fn(m, m, |a, b| p[(rows[a].1, rows[b].1)]);
    for (c, &(r, _)) in rows.iter().enumerate() {
        py[(c, c)] += r_diag[r];
    }
    let nu = DVector::from_fn(m, |c, _| y[rows[c].0] - estimate.x[rows[c].1]);
    let (k, nis) = kalman_gain(py, &pht, &nu, time)?;
    estimate.x += &k * &nu;
    let prior = std::mem::replace(&mut estimate.p, DMatrix::zeros(0, 0));
    estimate.p = joseph_covariance(prior, &k, rows, r_diag);
    if estimate.x.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::NonFinite { time });
    }
    Ok(UpdateInfo { nis, channels: m })
}

/// (P + Pᵀ)/2, in place: entries (r, c) and (c, r) both become (P(r, c) + P(c, r)) · 0.5
/// (IEEE addition commutes, so this is the sum of P and its transpose, halved, to the bit).
pub fn symmetrize(mut p: DMatrix<f64>) -> DMatrix<f64> {
    let n = p.nrows();
    let s = p.as_mut_slice();
    for c in 0..n {
        for r in c..n {
            let v = (s[c * n + r] + s[r * n + c]) * 0.5;
            s[c * n + r] = v;
            s[r * n + c] = v;
        }
    }
    p
}

/// Builds the configured filter for the run's sensors.
pub fn build_estimator(
    model: &Model,
    config: &EstimatorConfig,
    sensors: &[&dyn Sensor],
) -> Result<Box<dyn Estimator>, EstimateError> {
    let layout = model.layout();
    if config.process_noise.len() != layout.nx() {
        return Err(EstimateError::Dimension {
            what: "the process noise Q*".into(),
            expected: layout.nx(),
            got: config.process_noise.len(),
        });
    }
    if config.measurement_noise.len() != sensors.len() {
        return Err(EstimateError::Dimension {
            what: "the measurement noise R* (one list per sensor)".into(),
            expected: sensors.len(),
            got: config.measurement_noise.len(),
        });
    }
    for (s, r) in sensors.iter().zip(&config.measurement_noise) {
        if r.len() != s.channels().len() {
            return Err(EstimateError::Dimension {
                what: format!("R* of sensor '{}'", s.name()),
                expected: s.channels().len(),
                got: r.len(),
            });
        }
    }
    let names: Vec<&str> = sensors.iter().map(|s| s.name()).collect();
    for (s, bias) in &config.augmentation.sensor_bias {
        let Some(sensor) = sensors.get(*s) else {
            return Err(EstimateError::Dimension {
                what: "the sensors whose biases are estimated (a sensor index)".into(),
                expected: sensors.len(),
                got: *s + 1,
            });
        };
        if bias.len() != sensor.bias_states() {
            return Err(EstimateError::Dimension {
                what: format!("bias random walks of sensor '{}'", sensor.name()),
                expected: sensor.bias_states(),
                got: bias.len(),
            });
        }
    }
    if config.kind == EstimatorKind::Ekf && config.augmentation.payload.is_some() {
        // Its Φ is differentiated along the plant state and the disturbance only.
        return Err(EstimateError::NoPayloadState { filter: "EKF" });
    }
    Ok(match config.kind {
        EstimatorKind::Ukf | EstimatorKind::UkfSimplex => {
            Box::new(ukf::Ukf::new(model, config, &names)?)
        }
        EstimatorKind::SrUkf => Box::new(srukf::SrUkf::new(model, config, &names)?),
        EstimatorKind::Ekf => Box::new(ekf::Ekf::new(model, config, &names)),
    })
}
