//! The scalar type the analytic model is generic over: `f64`, or a num-dual number, so that
//! exact derivatives come from automatic differentiation. Parameters stay `f64`.

use nalgebra::{ComplexField, RealField};
use num_dual::DualNum;

/// A real scalar usable both by nalgebra and by num-dual (`f64`, `Dual64`, …).
pub trait Scalar: RealField + DualNum<Primitive = f64> + Copy {}
impl<T> Scalar for T where T: RealField + DualNum<Primitive = f64> + Copy {}

/// What the analytic model's evaluation needs of its scalar: field arithmetic, sin/cos and a
/// square root, constants from `f64`, and a positivity test for its factorizations. Every
/// [`Scalar`] is one (the same operations, but `f64`'s sin and cos, see below); so is a
/// `crate::math::batch::Batch` of f64 lanes, which evaluates several states in one pass.
pub trait Real:
    nalgebra::Scalar
    + Copy
    + num_traits::Zero
    + num_traits::One
    + nalgebra::ClosedAddAssign
    + nalgebra::ClosedSubAssign
    + nalgebra::ClosedMulAssign
    + nalgebra::ClosedDivAssign
    + std::ops::Neg<Output = Self>
{
    /// `x` as this scalar.
    fn constant(x: f64) -> Self;
    /// Sine of the value (rad).
    fn sine(self) -> Self;
    /// Cosine of the value (rad).
    fn cosine(self) -> Self;
    /// (sin, cos).
    fn sine_cosine(self) -> (Self, Self);
    /// Square root of the value.
    fn square_root(self) -> Self;
    /// The value as f64, for messages (the real part; a batch's first lane).
    fn real_part(self) -> f64;
    /// Whether the value is a positive number (every lane of a batch; NaN is not).
    fn is_positive_number(self) -> bool;
}

/// `f64` takes its sin and cos from `crate::math::trig`, the kernel a `crate::math::batch::Batch`'s
/// lanes share (so a lane is the f64 evaluation to the bit); the dual numbers keep
/// num-dual's rules (libm's values, within 2 ULP of the kernel's).
impl<T: Scalar> Real for T {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        T::from(x)
    }
    #[inline(always)]
    fn sine(self) -> Self {
        match as_f64(&self) {
            Some(x) => T::from(crate::math::trig::sin_cos(x).0),
            None => ComplexField::sin(self),
        }
    }
    #[inline(always)]
    fn cosine(self) -> Self {
        match as_f64(&self) {
            Some(x) => T::from(crate::math::trig::sin_cos(x).1),
            None => ComplexField::cos(self),
        }
    }
    #[inline(always)]
    fn sine_cosine(self) -> (Self, Self) {
        match as_f64(&self) {
            Some(x) => {
                let (s, c) = crate::math::trig::sin_cos(x);
                (T::from(s), T::from(c))
            }
            None => ComplexField::sin_cos(self),
        }
    }
    #[inline(always)]
    fn square_root(self) -> Self {
        ComplexField::sqrt(self)
    }
    #[inline(always)]
    fn real_part(self) -> f64 {
        self.re()
    }
    #[inline(always)]
    fn is_positive_number(self) -> bool {
        !(self.re().is_nan() || self.re() <= 0.0)
    }
}

/// `x` itself when the scalar is `f64` (resolved at compile time: every other instance is
/// `None` with no test left in it).
#[inline(always)]
fn as_f64<T: Scalar>(x: &T) -> Option<f64> {
    (x as &dyn std::any::Any).downcast_ref::<f64>().copied()
}

/// `f64` constant as a scalar.
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    T::constant(x)
}

/// sin (disambiguates nalgebra's and num-dual's methods of the same name).
#[inline(always)]
pub fn sin<T: Real>(x: T) -> T {
    x.sine()
}

/// (sin, cos) in one call.
#[inline]
pub fn sin_cos<T: Real>(x: T) -> (T, T) {
    x.sine_cosine()
}

/// cos.
#[inline(always)]
pub fn cos<T: Real>(x: T) -> T {
    x.cosine()
}

/// The real (non-derivative) part of a scalar.
#[inline(always)]
pub fn re<T: Scalar>(x: T) -> f64 {
    x.re()
}
