//! Trim (and, later, linearization and controllers) on the analytic model.

pub mod trim;
