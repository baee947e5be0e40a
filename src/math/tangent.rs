//! Forward-mode derivatives along `L` directions in one evaluation ([`Tangent`]): the value
//! once, and beside it `L` directional derivatives, so that the EKF's Jacobian of the RK4
//! step takes one pass of the model per `L` columns instead of one per column.
//!
//! Each operation is num-dual's `Dual64` rule, operation for operation (the product rule
//! `ε·b + ε'·a`, the quotient `a·b⁻¹` with `((ε·b − ε'·a)·b⁻¹)·b⁻¹`, the chain rule `ε·f'`
//! with num-dual's f' for sin, cos and sqrt). So each direction's derivative is the one a
//! `Dual64` seeded on that direction gives, to the bit, and the value is its real part;
//! the tests below and the EKF's tests check it.
//!
//! Why not num-dual alone: its `Dual64` carries one direction, so the EKF's Φ would take one
//! model pass per differentiated column (ten for the paper's vehicle) where `Tangent<10>`
//! takes one. The EKF step (`benches/estimators.rs`, docs/performance.md) is 27.9 µs with it,
//! against 81.3 µs for the code before that round of work (which also changed other parts of
//! the step, so the figure bounds this type's share rather than isolating it).

use crate::math::scalar::Real;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value and its derivatives along `L` directions.
///
/// (Crate-private, so not run as a doctest: the unit tests below check the same.)
///
/// ```ignore
/// use muav_validate::math::tangent::Tangent;
/// // x·y at (x, y) = (3, 2), differentiated along x and along y.
/// let x = Tangent { re: 3.0, eps: [1.0, 0.0] };
/// let y = Tangent { re: 2.0, eps: [0.0, 1.0] };
/// let p = x * y;
/// assert_eq!((p.re, p.eps), (6.0, [2.0, 3.0]));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tangent<const L: usize> {
    pub re: f64,
    pub eps: [f64; L],
}

impl<const L: usize> Tangent<L> {
    /// A constant (every derivative zero).
    #[inline(always)]
    pub fn from_re(re: f64) -> Self {
        Self { re, eps: [0.0; L] }
    }

    /// The chain rule with derivative `f1`: (f0, ε·f1).
    #[inline(always)]
    fn chain(self, f0: f64, f1: f64) -> Self {
        Self {
            re: f0,
            eps: self.eps.map(|e| e * f1),
        }
    }
}

impl<const L: usize> Add for Tangent<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            re: self.re + o.re,
            eps: std::array::from_fn(|i| self.eps[i] + o.eps[i]),
        }
    }
}

impl<const L: usize> Sub for Tangent<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            re: self.re - o.re,
            eps: std::array::from_fn(|i| self.eps[i] - o.eps[i]),
        }
    }
}

impl<const L: usize> Mul for Tangent<L> {
    type Output = Self;
    // The product rule adds.
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self {
            re: self.re * o.re,
            eps: std::array::from_fn(|i| self.eps[i] * o.re + o.eps[i] * self.re),
        }
    }
}

impl<const L: usize> Div for Tangent<L> {
    type Output = Self;
    // The quotient rule multiplies and subtracts.
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        Self {
            re: self.re * inv,
            eps: std::array::from_fn(|i| (self.eps[i] * o.re - o.eps[i] * self.re) * inv * inv),
        }
    }
}

impl<const L: usize> Neg for Tangent<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            re: -self.re,
            eps: self.eps.map(|e| -e),
        }
    }
}

macro_rules! assign_op {
    ($assign:ident, $method:ident, $op:tt) => {
        impl<const L: usize> $assign for Tangent<L> {
            #[inline(always)]
            fn $method(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
assign_op!(AddAssign, add_assign, +);
assign_op!(SubAssign, sub_assign, -);
assign_op!(MulAssign, mul_assign, *);
assign_op!(DivAssign, div_assign, /);

impl<const L: usize> num_traits::Zero for Tangent<L> {
    #[inline(always)]
    fn zero() -> Self {
        Self::from_re(0.0)
    }
    fn is_zero(&self) -> bool {
        self.re == 0.0 && self.eps.iter().all(|e| *e == 0.0)
    }
}

impl<const L: usize> num_traits::One for Tangent<L> {
    #[inline(always)]
    fn one() -> Self {
        Self::from_re(1.0)
    }
}

impl<const L: usize> Real for Tangent<L> {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        Self::from_re(x)
    }
    #[inline(always)]
    fn sine(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c)
    }
    #[inline(always)]
    fn cosine(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s)
    }
    #[inline(always)]
    fn sine_cosine(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn square_root(self) -> Self {
        let rec = 1.0 / self.re;
        let f0 = self.re.sqrt();
        self.chain(f0, f0 * rec * 0.5)
    }
    fn real_part(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn is_positive_number(self) -> bool {
        !(self.re.is_nan() || self.re <= 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn dual(t: Tangent<3>, k: usize) -> Dual64 {
        Dual64::new(t.re, t.eps[k])
    }

    fn same(t: Tangent<3>, k: usize, d: Dual64) {
        assert_eq!(t.re.to_bits(), d.re.to_bits(), "value, direction {k}");
        assert_eq!(t.eps[k].to_bits(), d.eps.to_bits(), "direction {k}");
    }

    /// Every operation, every direction: the bits of `Dual64` seeded on that direction
    /// (mixed signs and magnitudes, so that a reordered rule shows as a rounding difference).
    #[test]
    fn each_direction_is_dual64_to_the_bit() {
        let a = Tangent {
            re: 0.7311,
            eps: [1.3, -0.2, 3.3e-7],
        };
        let b = Tangent {
            re: -2.917,
            eps: [0.1, 7.9, -1.1],
        };
        let p = Tangent {
            re: 5.5,
            eps: [0.3, -0.4, 2.0],
        };
        for k in 0..3 {
            let (da, db, dp) = (dual(a, k), dual(b, k), dual(p, k));
            same(a + b, k, da + db);
            same(a - b, k, da - db);
            same(a * b, k, da * db);
            same(a / b, k, da / db);
            same(-a, k, -da);
            same(a.sine(), k, nalgebra::ComplexField::sin(da));
            same(a.cosine(), k, nalgebra::ComplexField::cos(da));
            let ((s, c), (ds, dc)) = (b.sine_cosine(), nalgebra::ComplexField::sin_cos(db));
            same(s, k, ds);
            same(c, k, dc);
            same(p.square_root(), k, nalgebra::ComplexField::sqrt(dp));
            let mut acc = a;
            acc *= b;
            acc /= p;
            acc += a;
            acc -= b;
            let mut dacc = da;
            dacc *= db;
            dacc /= dp;
            dacc += da;
            dacc -= db;
            same(acc, k, dacc);
        }
        assert!(p.is_positive_number() && !b.is_positive_number());
        assert!(!Tangent::<1>::from_re(f64::NAN).is_positive_number());
    }
}
