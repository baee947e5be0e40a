//! The scalar type the analytic model is generic over: `f64`, or a num-dual number, so that
//! exact derivatives come from automatic differentiation. Parameters stay `f64`.

use nalgebra::{ComplexField, RealField};
use num_dual::DualNum;

/// A real scalar usable both by nalgebra and by num-dual (`f64`, `Dual64`, …).
pub trait Scalar: RealField + DualNum<Primitive = f64> + Copy {}
impl<T> Scalar for T where T: RealField + DualNum<Primitive = f64> + Copy {}

/// `f64` constant as a scalar.
#[inline(always)]
pub fn c<T: Scalar>(x: f64) -> T {
    T::from(x)
}

/// sin (disambiguates nalgebra's and num-dual's methods of the same name).
#[inline(always)]
pub fn sin<T: Scalar>(x: T) -> T {
    ComplexField::sin(x)
}

/// (sin, cos) in one call.
#[inline]
pub fn sin_cos<T: Scalar>(x: T) -> (T, T) {
    ComplexField::sin_cos(x)
}

/// cos.
#[inline(always)]
pub fn cos<T: Scalar>(x: T) -> T {
    ComplexField::cos(x)
}

/// The real (non-derivative) part of a scalar.
#[inline(always)]
pub fn re<T: Scalar>(x: T) -> f64 {
    x.re()
}
