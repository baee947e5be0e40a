//! Numerical building blocks with no knowledge of vehicles: scalar types the model is generic
//! over, rotations, the seeded-stream mixer, the small quadratic programmes of rotor allocation, and the explicit-SIMD kernels with their plain
//! twins.

pub mod active_set;
pub(crate) mod avx;
pub(crate) mod batch;
pub mod qp;
pub mod rotation;
pub mod scalar;
pub mod seed;
pub(crate) mod tangent;
pub(crate) mod trig;
