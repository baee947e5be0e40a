//! muav-validate: a validation harness for manipulating UAVs (a quadcopter with a serial arm).
//!
//! The vehicle is described once in URDF ([`vehicle`]); it is simulated by an independent
//! ground-truth multibody engine ([`plant`]) and by the analytic Euler–Lagrange model
//! ([`model`]) that drives trim, control and estimation.

pub mod agreement;
mod avx;
pub mod batch;
pub mod campaign;
pub mod claims;
pub mod clearance;
pub mod cli;
pub mod compare;
pub mod control;
pub mod criteria;
pub mod error;
pub mod estimate;
pub mod experiment;
pub mod export;
pub mod hover;
pub mod integrate;
pub mod margins;
pub mod metrics;
pub mod model;
pub mod plant;
pub mod prediction;
pub mod reference;
pub mod rotation;
pub mod rrd;
pub mod run;
pub mod run_recording;
pub mod scalar;
pub mod sensor;
pub mod sim;
pub mod state;
pub mod summary;
pub mod tangent;
#[cfg(test)]
mod test_rng;
pub mod trig;
pub mod vehicle;
