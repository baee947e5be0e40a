//! What the analytic model leaves out, as models the plant applies: rotor dynamics, transport
//! delay, rotor and body drag, wind and Dryden turbulence, ground effect. Pure physics here;
//! [`super::actuated`] applies them to the engine, which knows nothing of them either (the
//! joint friction is the engine's own, see [`super::EnginePlant::set_joint_friction`]).
//!
//! Sources and units:
//! - rotor dynamics: first-order lag per rotor, T' = (T_cmd − T)/τ, with separate spin-up and
//!   spin-down time constants (a PX4 Gazebo quadrotor: 0.0125 s up, 0.025 s down; published
//!   vehicles range 0.005–0.072 s), discretized exactly over each engine step, and an optional
//!   thrust rate limit (N/s);
//! - rotor drag: the in-plane force opposing a rotor's air-relative velocity, proportional to
//!   its speed ω (the common linear model H = −k ω v; RotorPy: k_d = 1.19e-4 in plane,
//!   k_z = 2.32e-4 axial, N per (m/s · rad/s)); ω from the thrust, T = k_T ω²;
//! - body parasitic drag: quadratic in the air-relative velocity per body axis,
//!   F_i = −c_i |v_i| v_i (RotorPy: 5e-3, 5e-3, 1e-2 N/(m/s)²);
//! - Dryden turbulence (MIL-F-8785C), its shaping filters driven by seeded white noise and
//!   discretized exactly; intensities σ (m/s) and scale lengths L (m) configurable, defaults
//!   the low-altitude form;
//! - ground effect (Cheeseman and Bennett 1955): T_ige / T = 1 / (1 − (R / 4z)²), z the rotor's
//!   height above the ground plane Z = 0, R its radius; below z = R/2 (where the formula is
//!   outside its validity and grows without bound) it is held at its value there, 4/3.

use nalgebra::{Matrix2, Vector2, Vector3};
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// First-order rotor lag with separate spin-up and spin-down time constants and a rate limit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RotorDynamics {
    /// s
    pub tau_up: f64,
    /// s: spin-down time constant (commanded thrust not above the achieved one).
    pub tau_down: f64,
    /// N/s, none for no limit.
    pub rate_limit: Option<f64>,
}

impl RotorDynamics {
    /// The achieved thrust after one step of `dt` from `achieved` towards `commanded`.
    pub fn step(&self, achieved: f64, commanded: f64, dt: f64) -> f64 {
        let tau = if commanded > achieved {
            self.tau_up
        } else {
            self.tau_down
        };
        let target = if tau > 0.0 {
            achieved + (commanded - achieved) * (1.0 - (-dt / tau).exp())
        } else {
            commanded
        };
        match self.rate_limit {
            Some(r) => achieved + (target - achieved).clamp(-r * dt, r * dt),
            None => target,
        }
    }
}

/// A fixed delay of whole steps: what goes in comes out `delay` pushes later (the first
/// `delay` outputs are the initial value).
#[derive(Clone, Debug)]
pub struct DelayLine {
    buffer: std::collections::VecDeque<Vec<f64>>,
    delay: usize,
}

impl DelayLine {
    /// A line of `delay` steps whose first `delay` outputs are `initial`.
    pub fn new(delay: usize, initial: &[f64]) -> Self {
        Self {
            buffer: std::iter::repeat_n(initial.to_vec(), delay).collect(),
            delay,
        }
    }

    /// Pushes `value` and writes the value of `delay` steps ago into `out`.
    pub fn push(&mut self, value: &[f64], out: &mut [f64]) {
        if self.delay == 0 {
            out.copy_from_slice(value);
            return;
        }
        let mut slot = self.buffer.pop_front().unwrap_or_else(|| value.to_vec());
        out.copy_from_slice(&slot);
        slot.copy_from_slice(value);
        self.buffer.push_back(slot);
    }
}

/// The rotor drag force (world frame) on a rotor of axis `axis` (unit, world) with
/// air-relative hub velocity `v_air`, spinning at ω: −k_in ω v_⊥ − k_axial ω v_∥.
pub fn rotor_drag(
    v_air: &Vector3<f64>,
    axis: &Vector3<f64>,
    omega: f64,
    k_in_plane: f64,
    k_axial: f64,
) -> Vector3<f64> {
    let v_axial = axis * axis.dot(v_air);
    let v_plane = v_air - v_axial;
    -(v_plane * k_in_plane + v_axial * k_axial) * omega
}

/// Rotor speed (rad/s) from thrust T = k_T ω² (zero for no thrust).
pub fn rotor_speed(thrust: f64, thrust_coefficient: f64) -> f64 {
    (thrust.max(0.0) / thrust_coefficient).sqrt()
}

/// Body parasitic drag (body frame) at body-frame air-relative velocity `v`: −c ∘ |v| ∘ v.
pub fn body_drag(v: &Vector3<f64>, c: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(
        -c[0] * v.x.abs() * v.x,
        -c[1] * v.y.abs() * v.y,
        -c[2] * v.z.abs() * v.z,
    )
}

/// Cheeseman–Bennett thrust factor at rotor height `z` for radius `r`, held below z = r/2.
pub fn ground_effect_factor(z: f64, r: f64) -> f64 {
    let z = z.max(0.5 * r);
    1.0 / (1.0 - (r / (4.0 * z)).powi(2))
}

/// Dryden turbulence parameters for one run: intensities σ_u, σ_v, σ_w (m/s), scale lengths
/// L_u, L_v, L_w (m) and the airspeed V (m/s) that turns them into time (Taylor's frozen
/// field).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DrydenSpec {
    /// m/s: intensities σ_u, σ_v, σ_w.
    pub intensity: [f64; 3],
    /// m: scale lengths L_u, L_v, L_w.
    pub scale_length: [f64; 3],
    /// m/s: the airspeed V that turns the scale lengths into time.
    pub airspeed: f64,
    /// Seed of the white noise driving the shaping filters.
    pub seed: u64,
}

impl DrydenSpec {
    /// The low-altitude form (MIL-F-8785C, below 1000 ft) at height `h` (m) for the wind speed
    /// `w20` at 20 ft (m/s): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft),
    /// σ_w = 0.1 w20, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4.
    pub fn low_altitude(h: f64, w20: f64, airspeed: f64, seed: u64) -> Self {
        let h_ft = (h / 0.3048).max(10.0);
        let k = 0.177 + 0.000823 * h_ft;
        let l_w = h_ft * 0.3048;
        let l_uv = h_ft / k.powf(1.2) * 0.3048;
        let s_w = 0.1 * w20;
        let s_uv = s_w / k.powf(0.4);
        Self {
            intensity: [s_uv, s_uv, s_w],
            scale_length: [l_uv, l_uv, l_w],
            airspeed,
            seed,
        }
    }

    /// The analytic one-sided PSD of component `i` at angular frequency ω (rad/s), in
    /// (m/s)² per (rad/s): Φ_u = σ² (2L/πV) / (1 + (Lω/V)²) and, for v and w,
    /// Φ = σ² (L/πV) (1 + 3 (Lω/V)²) / (1 + (Lω/V)²)².
    pub fn psd(&self, i: usize, omega: f64) -> f64 {
        let (s, l, v) = (self.intensity[i], self.scale_length[i], self.airspeed);
        let x = (l * omega / v).powi(2);
        if i == 0 {
            s * s * 2.0 * l / (std::f64::consts::PI * v) / (1.0 + x)
        } else {
            s * s * l / (std::f64::consts::PI * v) * (1.0 + 3.0 * x) / (1.0 + x).powi(2)
        }
    }
}

/// One component's shaping filter, discretized exactly for white-noise input: a first-order
/// (u) or second-order (v, w) linear system whose stationary output has the Dryden PSD.
#[derive(Clone, Debug)]
struct ShapingFilter {
    /// x⁺ = a x + noise with covariance q (lower Cholesky factor l); output c · x; the
    /// stationary covariance's factor l_inf (to start in the stationary distribution).
    a: Matrix2<f64>,
    l: Matrix2<f64>,
    l_inf: Matrix2<f64>,
    c: Vector2<f64>,
    x: Vector2<f64>,
}

impl ShapingFilter {
    /// The filter of component `i` over steps of `dt`.
    fn new(spec: &DrydenSpec, i: usize, dt: f64) -> Self {
        let (s, l, v) = (spec.intensity[i], spec.scale_length[i], spec.airspeed);
        let tau = l / v;
        let e = (-dt / tau).exp();
        if i == 0 {
            // u: H(s) ∝ 1 / (1 + τ s), an Ornstein–Uhlenbeck process; its one-sided PSD is
            // σ² (2τ/π) / (1 + ω²τ²), Dryden's Φ_u with τ = L/V, for stationary variance σ².
            // Exact discretization: x⁺ = e^{−dt/τ} x + σ √(1 − e^{−2dt/τ}) w.
            Self {
                a: Matrix2::new(e, 0.0, 0.0, 0.0),
                l: Matrix2::new(s * (1.0 - e * e).sqrt(), 0.0, 0.0, 0.0),
                l_inf: Matrix2::new(s, 0.0, 0.0, 0.0),
                c: Vector2::new(1.0, 0.0),
                x: Vector2::zeros(),
            }
        } else {
            // v, w: H(s) ∝ (1 + √3 τ s)/(1 + τ s)². State [x1, x2] of the double pole,
            // ẋ1 = x2, ẋ2 = −x1/τ² − 2 x2/τ + b w, output y = (x1 + √3 τ x2)/τ²·(scale).
            // The exact discretization of this stable linear system: a = e^{A dt}, and the
            // noise covariance q = ∫ e^{A s} b bᵀ e^{Aᵀ s} ds, in closed form below; the scale
            // makes the stationary output variance σ².
            let a_c = Matrix2::new(0.0, 1.0, -1.0 / (tau * tau), -2.0 / tau);
            let a = exp2(&(a_c * dt));
            let q = noise_covariance(tau, dt);
            let q_inf = noise_covariance(tau, f64::INFINITY);
            let c_raw = Vector2::new(1.0, 3f64.sqrt() * tau);
            let var = c_raw.dot(&(q_inf * c_raw));
            let c = c_raw * (s / var.sqrt());
            let factor = |q: Matrix2<f64>| {
                q.cholesky()
                    .map(|ch| ch.l())
                    .unwrap_or_else(|| Matrix2::new(q[(0, 0)].max(0.0).sqrt(), 0.0, 0.0, 0.0))
            };
            Self {
                a,
                l: factor(q),
                l_inf: factor(q_inf),
                c,
                x: Vector2::zeros(),
            }
        }
    }

    /// Starts the filter in its stationary distribution.
    fn settle(&mut self, rng: &mut StdRng) {
        let w = Vector2::new(StandardNormal.sample(rng), StandardNormal.sample(rng));
        self.x = self.l_inf * w;
    }

    fn step(&mut self, rng: &mut StdRng) -> f64 {
        let w = Vector2::new(StandardNormal.sample(rng), StandardNormal.sample(rng));
        self.x = self.a * self.x + self.l * w;
        self.c.dot(&self.x)
    }
}

/// e^M for a 2 × 2 matrix, by scaling and squaring with a Taylor series.
fn exp2(m: &Matrix2<f64>) -> Matrix2<f64> {
    let norm = m.abs().max();
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let s = m / 2f64.powi(squarings);
    let mut term = Matrix2::identity();
    let mut sum = Matrix2::identity();
    for k in 1..20 {
        term = term * s / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// ∫₀^dt e^{A s} b bᵀ e^{Aᵀ s} ds for A = [[0, 1], [−1/τ², −2/τ]], b = [0, 1] (a critically
/// damped double pole at −1/τ), in closed form: with r = s/τ, e^{A s} b = s e^{−r} [1, 1/s − 1/τ]
/// … integrated exactly (see the unit test against the numerical integral).
fn noise_covariance(tau: f64, dt: f64) -> Matrix2<f64> {
    // Integrands: x1(s) = s e^{-s/τ}, x2(s) = (1 − s/τ) e^{-s/τ}.
    // ∫ s² e^{-2s/τ}, ∫ s (1 − s/τ) e^{-2s/τ}, ∫ (1 − s/τ)² e^{-2s/τ} from 0 to dt.
    let k = 2.0 / tau;
    // I_n = ∫₀^T sⁿ e^{-k s} ds.
    let i = |n: i32| -> f64 {
        if dt.is_infinite() {
            return (1..=n).map(f64::from).product::<f64>() / k.powi(n + 1);
        }
        // Recurrence: I_n = n/k I_{n−1} − Tⁿ e^{−kT}/k, I_0 = (1 − e^{−kT})/k.
        let e = (-k * dt).exp();
        let mut v = (1.0 - e) / k;
        for m in 1..=n {
            v = f64::from(m) / k * v - dt.powi(m) * e / k;
        }
        v
    };
    let (i0, i1, i2) = (i(0), i(1), i(2));
    let q11 = i2;
    let q12 = i1 - i2 / tau;
    let q22 = i0 - 2.0 * i1 / tau + i2 / (tau * tau);
    Matrix2::new(q11, q12, q12, q22)
}

/// Dryden turbulence: three independent components (body-free: along the world X, Y, Z
/// axes), sampled every step.
#[derive(Clone, Debug)]
pub struct Dryden {
    filters: [ShapingFilter; 3],
    rng: StdRng,
}

impl Dryden {
    /// Turbulence sampled every `dt`, started in its stationary distribution.
    pub fn new(spec: &DrydenSpec, dt: f64) -> Self {
        let mut rng = StdRng::seed_from_u64(spec.seed);
        let mut filters: [ShapingFilter; 3] =
            std::array::from_fn(|i| ShapingFilter::new(spec, i, dt));
        for f in filters.iter_mut() {
            f.settle(&mut rng);
        }
        Self { filters, rng }
    }

    /// The next sample (m/s, world X, Y, Z).
    pub fn sample(&mut self) -> Vector3<f64> {
        let rng = &mut self.rng;
        let [u, v, w] = &mut self.filters;
        Vector3::new(u.step(rng), v.step(rng), w.step(rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lag_reaches_63_percent_at_its_time_constant_and_respects_the_rate_limit() {
        let r = RotorDynamics {
            tau_up: 0.0125,
            tau_down: 0.025,
            rate_limit: None,
        };
        let dt = 1e-4;
        let mut t = 0.0;
        for _ in 0..125 {
            t = r.step(t, 1.0, dt);
        }
        assert!((t - (1.0 - (-1f64).exp())).abs() < 1e-12, "{t}");
        let mut t = 1.0;
        for _ in 0..250 {
            t = r.step(t, 0.0, dt);
        }
        assert!((t - (-1f64).exp()).abs() < 1e-12, "{t}");
        let limited = RotorDynamics {
            rate_limit: Some(10.0),
            ..r
        };
        assert!((limited.step(0.0, 5.0, 0.01) - 0.1).abs() < 1e-15);
    }

    #[test]
    fn a_delay_line_returns_what_went_in_k_pushes_later() {
        let mut d = DelayLine::new(3, &[0.0]);
        let mut out = [0.0];
        let got: Vec<f64> = (1..=6)
            .map(|i| {
                d.push(&[i as f64], &mut out);
                out[0]
            })
            .collect();
        assert_eq!(got, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn ground_effect_follows_cheeseman_bennett_and_is_held_below_half_a_radius() {
        let r = 0.12;
        assert!((ground_effect_factor(0.3, r) - 1.0 / (1.0 - 0.01)).abs() < 1e-12);
        assert!((ground_effect_factor(0.01, r) - 4.0 / 3.0).abs() < 1e-12);
        assert!(ground_effect_factor(100.0, r) - 1.0 < 1e-6);
    }

    #[test]
    fn the_closed_form_noise_covariance_matches_the_integral() {
        let (tau, dt) = (0.7, 0.05);
        let a_c = Matrix2::new(0.0, 1.0, -1.0 / (tau * tau), -2.0 / tau);
        let n = 20_000;
        let h = dt / n as f64;
        let mut q = Matrix2::zeros();
        for k in 0..n {
            let s = (k as f64 + 0.5) * h;
            let e = exp2(&(a_c * s)) * Vector2::new(0.0, 1.0);
            q += e * e.transpose() * h;
        }
        let closed = noise_covariance(tau, dt);
        assert!(
            (q - closed).abs().max() < 1e-9 * closed.abs().max(),
            "{q} {closed}"
        );
    }
}
