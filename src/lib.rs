//! muav-validate: a validation harness for manipulating UAVs (a quadcopter with a serial arm).
//!
//! The vehicle is described once in URDF ([`vehicle`]); it is simulated by an independent
//! ground-truth multibody engine ([`plant`]) and by the analytic Euler–Lagrange model
//! ([`model`]) that drives trim, control and estimation.
//!
//! The modules are declared bottom layer first; a module imports only from those above it in
//! this list (`tests/layers.rs` checks it).

#![warn(missing_docs)]

// numerics: scalars, rotations, SIMD kernels
pub mod math;
// the vehicle description, its state layout, limits and clearance
pub mod vehicle;
// the analytic Euler–Lagrange model and its integrator
pub mod model;
// the engine plant (rapier) and its plant-side effects
pub mod plant;
// sensors (plant and sensor are one layer: neither imports the other)
pub mod sensor;
// references, trim, linearization, LQR and the controllers
pub mod control;
// the filters
pub mod estimate;
// the closed loop on the engine
pub mod sim;
// experiment files and what they describe
pub mod experiment;
// a run of an experiment: components, metrics, criteria
pub mod run;
// recordings, CSV, summaries
pub mod output;
// sampled campaigns, shards and their reports
pub mod campaign;
// agreement, hover, predictions, margins, claims
pub mod analysis;
// the main job as a library call
pub mod validate;
// the command line: arguments, text reports, exit codes
pub mod cli;

#[cfg(test)]
mod test_rng;
