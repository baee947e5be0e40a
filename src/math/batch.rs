//! A batch of `L` f64 lanes as one scalar ([`Batch`]), so that the analytic model evaluates
//! `L` states in one pass: the filters' sigma points share the model and differ only in the
//! numbers, and independent lanes give the processor vector instructions and independent
//! dependency chains instead of one long one.
//!
//! Every operation is the f64 operation lane by lane (IEEE arithmetic, `f64::sqrt`, and the
//! scalar path's sin and cos, [`crate::math::trig`], on all lanes at once), so each lane's result
//! is bit-identical to evaluating that lane alone; `tests` below and the filters' tests
//! check it.

use crate::math::scalar::Real;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// Lanes the filters and the IMU's measurement model evaluate together (four: measured
/// fastest of 2, 4 and 8 for f(x, F) on SSE2, 492 ns per state against 833 ns alone).
pub const LANES: usize = 4;

/// `L` f64 lanes.
///
/// (Crate-private, so not run as a doctest: the unit tests below check the same.)
///
/// ```ignore
/// use muav_validate::math::batch::Batch;
/// use muav_validate::math::scalar::Real;
/// let x = Batch([0.5, 1.0]) * Batch::constant(2.0) + Batch([1.0, -1.0]);
/// assert_eq!(x.0, [2.0, 1.0]);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Batch<const L: usize>(pub [f64; L]);

impl<const L: usize> Batch<L> {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        Self([x; L])
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|i| f(self.0[i], other.0[i])))
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $assign:ident, $assign_method:ident, $op:tt) => {
        impl<const L: usize> $trait for Batch<L> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                self.zip(other, |a, b| a $op b)
            }
        }
        impl<const L: usize> $assign for Batch<L> {
            #[inline(always)]
            fn $assign_method(&mut self, other: Self) {
                *self = *self $op other;
            }
        }
    };
}

lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

impl<const L: usize> Neg for Batch<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const L: usize> num_traits::Zero for Batch<L> {
    #[inline(always)]
    fn zero() -> Self {
        Self::splat(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl<const L: usize> num_traits::One for Batch<L> {
    #[inline(always)]
    fn one() -> Self {
        Self::splat(1.0)
    }
}

impl<const L: usize> Real for Batch<L> {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        Self::splat(x)
    }
    #[inline(always)]
    fn sine(self) -> Self {
        self.sine_cosine().0
    }
    #[inline(always)]
    fn cosine(self) -> Self {
        self.sine_cosine().1
    }
    #[inline(always)]
    fn sine_cosine(self) -> (Self, Self) {
        let (s, c) = crate::math::trig::sin_cos_lanes(self.0);
        (Self(s), Self(c))
    }
    #[inline(always)]
    fn square_root(self) -> Self {
        self.map(f64::sqrt)
    }
    fn real_part(self) -> f64 {
        self.0[0]
    }
    #[inline(always)]
    fn is_positive_number(self) -> bool {
        self.0.iter().all(|v| *v > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane by lane, every operation is the f64 one to the bit (sin and cos: the f64
    /// scalar's, [`crate::math::trig::sin_cos`]).
    #[test]
    fn each_lane_is_the_f64_operation_to_the_bit() {
        let a = Batch([0.3, -1.7, 2.5e-8, 1e300]);
        let b = Batch([1.1, 0.9, -3.0, 7.0]);
        for (i, (x, y)) in a.0.iter().zip(&b.0).enumerate() {
            assert_eq!((a + b).0[i], x + y);
            assert_eq!((a - b).0[i], x - y);
            assert_eq!((a * b).0[i], x * y);
            assert_eq!((a / b).0[i], x / y);
            assert_eq!((-a).0[i], -x);
            let (s, c) = a.sine_cosine();
            let (ss, cc) = crate::math::scalar::sin_cos(*x);
            assert_eq!((s.0[i], c.0[i]), (ss, cc));
            assert_eq!((a.sine().0[i], a.cosine().0[i]), (ss, cc));
            assert_eq!(b.map(f64::abs).square_root().0[i], y.abs().sqrt());
        }
        assert!(b.map(f64::abs).is_positive_number());
        assert!(!b.is_positive_number());
        assert!(!Batch([1.0, f64::NAN]).is_positive_number());
    }
}
