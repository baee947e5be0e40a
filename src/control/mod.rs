//! Trim (and, later, linearization and controllers) on the analytic model.

pub mod controller;
pub mod linearize;
pub mod lqr;
pub mod riccati;
pub mod trim;
