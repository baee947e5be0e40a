//! Control: trim, linearization, the Riccati solvers, the built-in LQR / LQR-I, and the
//! plug-in trait every controller implements, [`Controller`].
//!
//! A controller is sampled: every [`Controller::period`] seconds the loop hands it the state
//! it is fed (the estimate, or the truth), the estimated disturbance when the estimator has
//! one, and the reference; it writes the inputs F = [T₁ … T_{n_r}, τ₁ … τ_n], which the loop holds
//! until the next update (zero-order hold).
//!
//! ```
//! use muav_validate::control::{ControlInput, ControlStatus, Controller, ControllerError};
//! use muav_validate::control::reference::ReferenceJets;
//!
//! /// Holds a fixed set of inputs (a user's controller implements the same three methods).
//! struct Hold(Vec<f64>);
//!
//! impl Controller for Hold {
//!     fn name(&self) -> &str { "hold" }
//!     fn period(&self) -> f64 { 0.01 }
//!     fn update(&mut self, _: &ControlInput, out: &mut [f64]) -> Result<ControlStatus, ControllerError> {
//!         out.copy_from_slice(&self.0);
//!         Ok(ControlStatus::default())
//!     }
//! }
//!
//! let mut c = Hold(vec![11.6; 6]);
//! let x = vec![0.0; 16];
//! let mut u = vec![0.0; 6];
//! let jets = ReferenceJets::zeros(2);
//! let input = ControlInput { time: 0.0, state: &x, disturbance: None, reference: &x, derivatives: &jets };
//! c.update(&input, &mut u).unwrap();
//! assert_eq!(u[0], 11.6);
//! ```

pub mod reference;

pub mod allocation;
pub mod controller;
pub mod feedforward;
pub mod linearize;
pub mod lqg;
pub mod lqr;
pub mod riccati;
pub mod robustness;
pub mod schedule;
pub mod trajectory;
pub mod trim;

use crate::control::lqr::DesignError;
use crate::control::reference::ReferenceJets;
use crate::control::trim::TrimError;

/// What a controller is given at one update.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// s
    pub time: f64,
    /// The state the controller is fed (the estimate or the truth), paper order.
    pub state: &'a [f64],
    /// The estimated disturbance [force (world, 3), torque (body, 3), joint torques (n)] (N,
    /// N·m), when the estimator estimates one.
    pub disturbance: Option<&'a [f64]>,
    /// The setpoint state x*(t) of the reference (see [`crate::control::reference`]).
    pub reference: &'a [f64],
    /// The reference's value and analytic derivatives at this time: the base position up to
    /// the fourth (jerk and snap included), yaw and the joints up to the second; zero beyond
    /// what the reference's kind has (a step has none, a linear segment only a velocity).
    pub derivatives: &'a ReferenceJets,
}

/// What a controller did at one update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlStatus {
    /// Some input was clipped to its limit.
    pub saturated: bool,
    /// The largest component (N or N·m, generalized force) of the estimated disturbance the
    /// inputs could not cancel; 0 for a controller that does not cancel disturbances.
    pub uncancelled: f64,
}

/// Why a controller could not be built or updated.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// No trim was found at the waypoint of time `time` (s).
    #[error("reference at t = {time} s: {source}")]
    Trim {
        /// s: the waypoint's time.
        time: f64,
        /// Why the trim failed.
        source: TrimError,
    },
    /// The gain could not be designed at the waypoint of time `time` (s).
    #[error("design at the reference of t = {time} s: {source}")]
    Design {
        /// s: the waypoint's time.
        time: f64,
        /// Why the design failed.
        source: DesignError,
    },
    /// The reference cannot be flown: no trim along it within the limits
    /// ([`feedforward::TrajectoryTrim`]).
    #[error("trajectory: {0}")]
    Trajectory(#[from] feedforward::FeedforwardError),
    /// A user controller's own failure.
    #[error("{controller} at t = {time} s: {source}")]
    Other {
        /// The controller's name.
        controller: String,
        /// s: when it failed.
        time: f64,
        /// Its error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// A sampled controller (see the module documentation).
pub trait Controller {
    /// Short name for reports.
    fn name(&self) -> &str;
    /// Control period (s): a whole number of engine steps (and of estimator periods).
    fn period(&self) -> f64;
    /// The inputs for this update into `out` (n_r + n values).
    fn update(
        &mut self,
        input: &ControlInput,
        out: &mut [f64],
    ) -> Result<ControlStatus, ControllerError>;
}
