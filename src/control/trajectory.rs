//! Smooth references with their derivatives, analytic: polynomial splines through waypoints
//! (minimum jerk or minimum snap) and parametric paths (circle, lemniscate, helix) with a
//! smooth start.
//!
//! Every reference answers, at a time t, its value and derivatives: the base position up to
//! the fourth derivative (snap), yaw and each joint up to the second, as a [`Jet`] per
//! coordinate. None is obtained by finite differences; the tests check each kind against
//! finite differences of its value.
//!
//! **Splines.** Through waypoints p₀ … p_N at times t₀ < … < t_N, each segment is a
//! polynomial of degree 2r − 1 in the segment's normalised time τ = (t − t_k)/T_k: degree 5
//! for minimum jerk (r = 3), 7 for minimum snap (r = 4). The minimiser of ∫ (dʳp/dtʳ)² through
//! the waypoints, at rest at both ends (derivatives 1 … r − 1 zero), is the piecewise
//! polynomial that is continuous with its first 2r − 2 derivatives at every interior
//! waypoint (the Euler–Lagrange equation makes d²ʳp/dt²ʳ = 0 on each segment; the natural
//! conditions at a free interior knot are the continuity of the derivatives r … 2r − 2). That
//! is 2N + (2r − 2)(N − 1) + 2(r − 1) = 2rN conditions for the 2rN coefficients: one linear
//! system per coordinate, solved once when the reference is built. Minimum jerk is C⁴ across
//! waypoints, minimum snap C⁶.
//!
//! **Parametric paths.** A curve f(θ) (circle R (cos θ, sin θ), lemniscate of Gerono
//! R (sin θ, sin θ cos θ), helix: the circle climbing h per turn) flown at the phase θ(t).
//! From rest, the phase rate ramps up over `ramp` seconds as θ̇ = ω σ(t / ramp), σ the septic
//! smoothstep 35x⁴ − 84x⁵ + 70x⁶ − 20x⁷, whose first three derivatives vanish at both ends:
//! θ and so the position are C⁴ in time, the snap continuous. After the ramp θ = θ₀ + ω (t −
//! ramp/2). The position's derivatives follow from f's by Faà di Bruno's formula.

/// A scalar's value and derivatives at one time: [x, ẋ, ẍ, x⃛, x⁗].
pub type Jet = [f64; 5];

/// How smooth a spline through waypoints is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SplineOrder {
    /// Minimises the integral of the squared jerk: quintic segments, C⁴ across waypoints.
    MinimumJerk,
    /// Minimises the integral of the squared snap: septic segments, C⁶ across waypoints.
    MinimumSnap,
}

impl SplineOrder {
    /// r: the derivative whose square is minimised.
    fn r(self) -> usize {
        match self {
            Self::MinimumJerk => 3,
            Self::MinimumSnap => 4,
        }
    }
}

/// Why a reference could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// Waypoint times must increase.
    #[error("waypoint {index} at t = {time} s is not after the one before it")]
    TimesNotIncreasing {
        /// Index of the offending waypoint.
        index: usize,
        /// s: its time.
        time: f64,
    },
    /// A spline needs at least two waypoints, each with the same number of values.
    #[error("{0}")]
    Shape(String),
    /// A parameter out of its range.
    #[error("{name} = {value}: {why}")]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
}

/// One coordinate's spline: per segment, the coefficients in τ (lowest power first).
#[derive(Clone, Debug, PartialEq)]
pub struct Spline {
    times: Vec<f64>,
    coefficients: Vec<Vec<f64>>,
}

impl Spline {
    /// The spline of `order` through `values` at `times`, at rest at both ends.
    pub fn new(times: &[f64], values: &[f64], order: SplineOrder) -> Result<Self, TrajectoryError> {
        if times.len() < 2 || times.len() != values.len() {
            return Err(TrajectoryError::Shape(format!(
                "a spline needs two or more waypoints with one value each ({} times, {} values)",
                times.len(),
                values.len()
            )));
        }
        for (k, w) in times.windows(2).enumerate() {
            if w[1] <= w[0] || !w[0].is_finite() || !w[1].is_finite() {
                return Err(TrajectoryError::TimesNotIncreasing {
                    index: k + 1,
                    time: w[1],
                });
            }
        }
        let r = order.r();
        let degree = 2 * r - 1;
        let per = degree + 1;
        let n = times.len() - 1;
        let size = per * n;
        let mut m = nalgebra::DMatrix::<f64>::zeros(size, size);
        let mut b = nalgebra::DVector::<f64>::zeros(size);
        let mut row = 0;
        // d^d/dt^d of τ^i at τ: i!/(i−d)! τ^(i−d) / T^d.
        let basis = |i: usize, d: usize, tau: f64, span: f64| -> f64 {
            if d > i {
                return 0.0;
            }
            let falling: f64 = ((i - d + 1)..=i).map(|k| k as f64).product();
            falling * tau.powi((i - d) as i32) / span.powi(d as i32)
        };
        for k in 0..n {
            let span = times[k + 1] - times[k];
            // The segment passes through its two waypoints.
            for (tau, value) in [(0.0, values[k]), (1.0, values[k + 1])] {
                for i in 0..per {
                    m[(row, k * per + i)] = basis(i, 0, tau, 1.0);
                }
                b[row] = value;
                row += 1;
            }
            // Continuity of derivatives 1 … 2r − 2 with the next segment.
            if k + 1 < n {
                let next = times[k + 2] - times[k + 1];
                for d in 1..=(2 * r - 2) {
                    for i in 0..per {
                        m[(row, k * per + i)] = basis(i, d, 1.0, span);
                        m[(row, (k + 1) * per + i)] = -basis(i, d, 0.0, next);
                    }
                    row += 1;
                }
            }
        }
        // At rest at both ends: derivatives 1 … r − 1 zero.
        let (first, last) = (times[1] - times[0], times[n] - times[n - 1]);
        for d in 1..r {
            for i in 0..per {
                m[(row, i)] = basis(i, d, 0.0, first);
                m[(row + 1, (n - 1) * per + i)] = basis(i, d, 1.0, last);
            }
            row += 2;
        }
        debug_assert_eq!(row, size);
        let x = m.lu().solve(&b).ok_or_else(|| {
            TrajectoryError::Shape("the spline's conditions are singular".to_string())
        })?;
        Ok(Self {
            times: times.to_vec(),
            coefficients: (0..n)
                .map(|k| x.as_slice()[k * per..(k + 1) * per].to_vec())
                .collect(),
        })
    }

    /// The value and its first four derivatives at `t` (held at the end values outside the
    /// waypoints' span, at rest).
    pub fn jet(&self, t: f64) -> Jet {
        let n = self.coefficients.len();
        let (first, last) = (self.times[0], self.times[n]);
        if t <= first || t >= last {
            let (k, tau) = if t <= first { (0, 0.0) } else { (n - 1, 1.0) };
            return [polynomial(&self.coefficients[k], tau), 0.0, 0.0, 0.0, 0.0];
        }
        let k = self
            .times
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(n - 1);
        let span = self.times[k + 1] - self.times[k];
        let tau = (t - self.times[k]) / span;
        let c = &self.coefficients[k];
        std::array::from_fn(|d| derivative(c, d, tau) / span.powi(d as i32))
    }
}

/// Σ c_i τ^i by Horner.
fn polynomial(c: &[f64], tau: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, ci| acc * tau + ci)
}

/// d^d/dτ^d Σ c_i τ^i.
fn derivative(c: &[f64], d: usize, tau: f64) -> f64 {
    let mut acc = 0.0;
    for i in (d..c.len()).rev() {
        let falling: f64 = ((i - d + 1)..=i).map(|k| k as f64).product();
        acc = acc * tau + falling * c[i];
    }
    acc
}

/// The curve a parametric path follows, as a function of its phase θ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Curve {
    /// R (cos θ, sin θ, 0).
    Circle,
    /// The lemniscate of Gerono, a figure-eight: R (sin θ, sin θ cos θ, 0).
    Lemniscate,
    /// R (cos θ, sin θ, 0) climbing `rise` metres per turn along Z.
    Helix {
        /// m per turn (2π of θ).
        rise: f64,
    },
}

/// A parametric path about a centre, flown from rest.
#[derive(Clone, Debug, PartialEq)]
pub struct ParametricPath {
    /// The curve.
    pub curve: Curve,
    /// m: the path's centre (world): the circle's centre, the figure-eight's crossing, the
    /// helix's start height.
    pub center: [f64; 3],
    /// m: the radius (the figure-eight's half-width).
    pub radius: f64,
    /// s: one lap (2π of θ) once at speed; negative flies the other way round.
    pub period: f64,
    /// rad: θ at t = 0.
    pub phase: f64,
    /// s: the smooth start's duration (0 for none: the path starts at full speed).
    pub ramp: f64,
}

impl ParametricPath {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        let check = |name, value: f64, ok: bool, why| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(TrajectoryError::Parameter { name, value, why })
            }
        };
        check(
            "radius",
            self.radius,
            self.radius > 0.0,
            "must be positive (m)",
        )?;
        check(
            "period",
            self.period,
            self.period != 0.0,
            "must be non-zero (s; negative flies the other way round)",
        )?;
        check(
            "ramp",
            self.ramp,
            self.ramp >= 0.0,
            "must be zero or positive (s)",
        )?;
        check("phase", self.phase, true, "must be finite")?;
        for c in self.center {
            check("center", c, true, "must be finite (m)")?;
        }
        if let Curve::Helix { rise } = self.curve {
            check("rise", rise, true, "must be finite (m per turn)")?;
        }
        Ok(())
    }

    /// θ and its first four time derivatives at `t`.
    pub fn phase_jet(&self, t: f64) -> Jet {
        let omega = std::f64::consts::TAU / self.period;
        let t = t.max(0.0);
        if self.ramp == 0.0 || t >= self.ramp {
            let lag = if self.ramp == 0.0 {
                0.0
            } else {
                self.ramp / 2.0
            };
            return [self.phase + omega * (t - lag), omega, 0.0, 0.0, 0.0];
        }
        let (x, tr) = (t / self.ramp, self.ramp);
        // σ(x) = 35x⁴ − 84x⁵ + 70x⁶ − 20x⁷ and its integral Σ(x) = 7x⁵ − 14x⁶ + 10x⁷ − 2.5x⁸.
        let integral = x.powi(5) * (7.0 + x * (-14.0 + x * (10.0 - 2.5 * x)));
        let sigma = x.powi(4) * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)));
        let d1 = x.powi(3) * (140.0 + x * (-420.0 + x * (420.0 - 140.0 * x)));
        let d2 = x * x * (420.0 + x * (-1680.0 + x * (2100.0 - 840.0 * x)));
        [
            self.phase + omega * tr * integral,
            omega * sigma,
            omega * d1 / tr,
            omega * d2 / (tr * tr),
            omega * x * (840.0 + x * (-5040.0 + x * (8400.0 - 4200.0 * x))) / (tr * tr * tr),
        ]
    }

    /// The curve's derivatives with respect to θ, orders 0 … 4, per axis.
    fn curve_derivatives(&self, theta: f64) -> [[f64; 5]; 3] {
        let r = self.radius;
        let (s, c) = theta.sin_cos();
        let circle = || {
            (
                [r * c, -r * s, -r * c, r * s, r * c],
                [r * s, r * c, -r * s, -r * c, r * s],
            )
        };
        match self.curve {
            Curve::Circle => {
                let (x, y) = circle();
                [x, y, [0.0; 5]]
            }
            Curve::Helix { rise } => {
                let (x, y) = circle();
                let z = [
                    rise * theta / std::f64::consts::TAU,
                    rise / std::f64::consts::TAU,
                    0.0,
                    0.0,
                    0.0,
                ];
                [x, y, z]
            }
            Curve::Lemniscate => {
                // x = R sin θ, y = (R/2) sin 2θ.
                let (s2, c2) = (2.0 * theta).sin_cos();
                let h = r / 2.0;
                [
                    [r * s, r * c, -r * s, -r * c, r * s],
                    [
                        h * s2,
                        2.0 * h * c2,
                        -4.0 * h * s2,
                        -8.0 * h * c2,
                        16.0 * h * s2,
                    ],
                    [0.0; 5],
                ]
            }
        }
    }

    /// The position's jet per axis at `t`: centre + f(θ(t)), by Faà di Bruno's formula.
    pub fn position_jets(&self, t: f64) -> [Jet; 3] {
        let th = self.phase_jet(t);
        let f = self.curve_derivatives(th[0]);
        let (t1, t2, t3, t4) = (th[1], th[2], th[3], th[4]);
        std::array::from_fn(|axis| {
            let g = f[axis];
            [
                self.center[axis] + g[0],
                g[1] * t1,
                g[2] * t1 * t1 + g[1] * t2,
                g[3] * t1.powi(3) + 3.0 * g[2] * t1 * t2 + g[1] * t3,
                g[4] * t1.powi(4)
                    + 6.0 * g[3] * t1 * t1 * t2
                    + g[2] * (3.0 * t2 * t2 + 4.0 * t1 * t3)
                    + g[1] * t4,
            ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of `f`'s component d − 1 against its component d, at `t`, with
    /// the step `h`; the error of a central difference is O(h²) times the next derivative.
    fn check_jet(name: &str, f: &dyn Fn(f64) -> Jet, t: f64, h: f64, tol: f64, orders: usize) {
        let (plus, minus) = (f(t + h), f(t - h));
        let here = f(t);
        for d in 1..=orders {
            let fd = (plus[d - 1] - minus[d - 1]) / (2.0 * h);
            let scale = 1.0 + here[d].abs();
            assert!(
                (fd - here[d]).abs() <= tol * scale,
                "{name} at t = {t}: derivative {d} is {} analytic, {fd} by differences",
                here[d]
            );
        }
    }

    #[test]
    fn spline_derivatives_agree_with_finite_differences_and_meet_the_waypoints() {
        let times = [0.0, 1.5, 2.5, 4.0, 6.0];
        let values = [0.0, 1.0, -0.5, 0.3, 2.0];
        for order in [SplineOrder::MinimumJerk, SplineOrder::MinimumSnap] {
            let s = Spline::new(&times, &values, order).unwrap();
            for (t, v) in times.iter().zip(&values) {
                assert!(
                    (s.jet(*t)[0] - v).abs() < 1e-9,
                    "{order:?} misses {v} at {t}"
                );
            }
            // At rest at both ends.
            for t in [times[0], times[4]] {
                assert!(
                    s.jet(t)[1..3].iter().all(|d| d.abs() < 1e-9),
                    "{order:?} at {t}"
                );
            }
            for k in 1..400 {
                let t = 6.0 * k as f64 / 400.0 + 1e-3;
                check_jet("spline", &|t| s.jet(t), t, 1e-5, 1e-5, 4);
            }
        }
    }

    /// Across an interior waypoint the minimum-jerk spline is continuous up to the fourth
    /// derivative, and the minimum-snap one too (its fifth and sixth are not reported).
    #[test]
    fn splines_are_smooth_across_waypoints() {
        let times = [0.0, 1.0, 3.0, 4.0];
        let values = [0.0, 2.0, 1.0, 3.0];
        for order in [SplineOrder::MinimumJerk, SplineOrder::MinimumSnap] {
            let s = Spline::new(&times, &values, order).unwrap();
            for &t in &times[1..3] {
                let (a, b) = (s.jet(t - 1e-9), s.jet(t + 1e-9));
                for d in 0..5 {
                    assert!(
                        (a[d] - b[d]).abs() < 1e-5 * (1.0 + a[d].abs()),
                        "{order:?} derivative {d} jumps at {t}: {} to {}",
                        a[d],
                        b[d]
                    );
                }
            }
        }
    }

    /// With one segment and rest at both ends, minimum jerk is the classic quintic
    /// 10τ³ − 15τ⁴ + 6τ⁵ (Flash and Hogan, 1985).
    #[test]
    fn one_minimum_jerk_segment_is_the_classic_quintic() {
        let s = Spline::new(&[0.0, 2.0], &[1.0, 3.0], SplineOrder::MinimumJerk).unwrap();
        for k in 0..=10 {
            let tau = k as f64 / 10.0;
            let want = 1.0 + 2.0 * tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
            assert!((s.jet(2.0 * tau)[0] - want).abs() < 1e-12);
        }
    }

    #[test]
    fn parametric_derivatives_agree_with_finite_differences_through_the_ramp() {
        for curve in [Curve::Circle, Curve::Lemniscate, Curve::Helix { rise: 0.5 }] {
            let path = ParametricPath {
                curve,
                center: [0.5, -0.2, 2.0],
                radius: 1.0,
                period: 10.0,
                phase: 0.3,
                ramp: 3.0,
            };
            path.validate().unwrap();
            for k in 1..300 {
                let t = 12.0 * k as f64 / 300.0 + 1e-3;
                for axis in 0..3 {
                    check_jet(
                        &format!("{curve:?} axis {axis}"),
                        &|t| path.position_jets(t)[axis],
                        t,
                        1e-5,
                        1e-5,
                        4,
                    );
                }
                check_jet("phase", &|t| path.phase_jet(t), t, 1e-5, 1e-5, 4);
            }
        }
    }

    /// The smooth start: at rest at t = 0, at the full phase rate from the ramp's end, the
    /// phase continuous with its derivatives there; the speed after the ramp is 2πR/period.
    #[test]
    fn the_ramp_starts_from_rest_and_joins_the_steady_lap() {
        let path = ParametricPath {
            curve: Curve::Circle,
            center: [0.0, 0.0, 2.0],
            radius: 1.0,
            period: 10.0,
            phase: 0.0,
            ramp: 2.0,
        };
        let start = path.position_jets(0.0);
        assert!(start.iter().all(|j| j[1..].iter().all(|d| d.abs() < 1e-12)));
        let (a, b) = (path.phase_jet(2.0 - 1e-9), path.phase_jet(2.0 + 1e-9));
        for d in 0..5 {
            assert!(
                (a[d] - b[d]).abs() < 1e-6,
                "phase derivative {d}: {} to {}",
                a[d],
                b[d]
            );
        }
        let v = path.position_jets(7.0);
        let speed = (v[0][1].powi(2) + v[1][1].powi(2)).sqrt();
        assert!((speed - std::f64::consts::TAU / 10.0).abs() < 1e-12);
        let accel = (v[0][2].powi(2) + v[1][2].powi(2)).sqrt();
        assert!((accel - speed * speed).abs() < 1e-12, "centripetal v²/R");
    }

    #[test]
    fn bad_parameters_and_waypoints_are_named() {
        let path = ParametricPath {
            curve: Curve::Circle,
            center: [0.0; 3],
            radius: -1.0,
            period: 10.0,
            phase: 0.0,
            ramp: 0.0,
        };
        assert!(matches!(
            path.validate(),
            Err(TrajectoryError::Parameter { name: "radius", .. })
        ));
        assert_eq!(
            Spline::new(&[0.0, 1.0, 1.0], &[0.0; 3], SplineOrder::MinimumJerk),
            Err(TrajectoryError::TimesNotIncreasing {
                index: 2,
                time: 1.0
            })
        );
        assert!(Spline::new(&[0.0], &[0.0], SplineOrder::MinimumSnap).is_err());
    }
}
