//! How much actuator dynamics the linearized closed loop tolerates: the linear predictions
//! `margins` sets beside the engine's.
//!
//! The engine plant can delay every command (transport delay) and pass the rotor thrusts
//! through a first-order lag; the model has neither. Here both are added to the linearized
//! plant exactly: the continuous plant at the trim, (A, B), is extended by the lag states
//! Ṫ = (u − T)/τ and discretized at the loop's tick h with the command held over each tick
//! (the controller's zero-order hold); a delay d = m h + δ (0 ≤ δ < h) makes the plant see
//! u_{k−m−1} for the first δ of tick k and u_{k−m} for the rest, so
//! x⁺ = Φ x + Γ₁ u_{k−m−1} + Γ₀ u_{k−m} with Γ₀ = ∫₀^{h−δ} e^{As} ds B and
//! Γ₁ = e^{A(h−δ)} ∫₀^δ e^{As} ds B, and the commands of the last m + 1 ticks become states.
//! The closed loop (state feedback, or the LQG loop of [`crate::control::lqg`]) is stable
//! iff the spectral radius of its monodromy is below one; the margin of an effect is the
//! smallest value at which it reaches one.
//!
//! Per input channel, the loop is broken at the plant input with the other channels closed:
//! L_i(z) = −U_i (zI − Φ_i)⁻¹ B_i, Φ_i the closed loop without channel i's feedback, B_i the
//! plant's column i and U_i the controller's command i. Its gain crossovers ω_c (|L_i| = 1),
//! the phase margin 180° + ∠L_i(ω_c) and the delay margin min (180° + ∠L_i)/ω_c follow
//! (single-rate loops only: a multi-rate loop is periodic, not LTI at one tick).

use crate::control::linearize::{discretize, LinearizeError};
use crate::control::lqg::{periodic_kalman_gains, ClosedLoop, LinearLoop, LqgError};
use crate::control::riccati::spectral_radius;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// Actuator dynamics the model does not have, as the engine plant applies them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuation {
    /// s: transport delay of every command (of `channel` only, when set).
    pub delay: f64,
    /// s: first-order lag of the rotor thrusts (0: none).
    pub rotor_time_constant: f64,
    /// Only this input has the delay and (if it is a rotor) the lag; `None`: every input.
    pub channel: Option<usize>,
}

impl Actuation {
    fn applies_to(&self, c: usize) -> bool {
        self.channel.is_none_or(|only| only == c)
    }
}

/// Why a robustness figure could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    /// The trim could not be discretized.
    #[error(transparent)]
    Linearize(#[from] LinearizeError),
    /// The LQG loop is inconsistent or its filter has no steady state.
    #[error(transparent)]
    Lqg(#[from] LqgError),
    /// The eigenvalues of the closed loop could not be computed.
    #[error("the eigenvalues of the closed loop did not converge")]
    Eigenvalues,
    /// The closed loop is unstable with no actuator dynamics (holds its spectral radius).
    #[error("the linearized closed loop is unstable without any actuator dynamics (spectral radius {0:.6})")]
    NominalUnstable(f64),
    /// An actuation parameter is negative or not finite.
    #[error("{what} = {value} must be finite and ≥ 0")]
    Parameter {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The continuous plant ẋ = A x + B u at the trim; its first `rotors` inputs are rotor
/// thrusts.
#[derive(Clone, Debug)]
pub struct ContinuousPlant {
    /// Continuous state matrix A (nx × nx).
    pub a: DMatrix<f64>,
    /// Continuous input matrix B (nx × nu).
    pub b: DMatrix<f64>,
    /// How many leading inputs are rotor thrusts.
    pub rotors: usize,
}

impl ContinuousPlant {
    /// The plant with `act`, discretized at the tick `h` (see the module documentation):
    /// the state p = [x; T (the lagged thrusts); w₁ … w_L] with w_j = u_{k−j}, and
    /// p⁺ = A_p p + B_p u_k.
    pub fn discretize(
        &self,
        act: Actuation,
        h: f64,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), RobustnessError> {
        for (what, value) in [
            ("delay", act.delay),
            ("rotor time constant", act.rotor_time_constant),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(RobustnessError::Parameter { what, value });
            }
        }
        let (nx, nu) = (self.a.nrows(), self.b.ncols());
        // Continuous plant with the lag states of the lagged rotors.
        let lagged: Vec<usize> = if act.rotor_time_constant > 0.0 {
            (0..self.rotors).filter(|&c| act.applies_to(c)).collect()
        } else {
            Vec::new()
        };
        let nxa = nx + lagged.len();
        let mut a = DMatrix::zeros(nxa, nxa);
        let mut b = DMatrix::zeros(nxa, nu);
        a.view_mut((0, 0), (nx, nx)).copy_from(&self.a);
        b.view_mut((0, 0), (nx, nu)).copy_from(&self.b);
        for (j, &c) in lagged.iter().enumerate() {
            let rate = 1.0 / act.rotor_time_constant;
            a.view_mut((0, nx + j), (nx, 1))
                .copy_from(&self.b.column(c));
            b.column_mut(c).fill(0.0);
            a[(nx + j, nx + j)] = -rate;
            b[(nx + j, c)] = rate;
        }
        let full = discretize(&a, &b, h)?;
        if act.delay == 0.0 {
            return Ok((full.a, full.b));
        }
        // d = m h + δ.
        let ticks = act.delay / h;
        let mut m = (ticks + 1e-9).floor();
        let mut delta = act.delay - m * h;
        if delta < 1e-9 * h {
            delta = 0.0;
        }
        if delta > h * (1.0 - 1e-9) {
            (m, delta) = (m + 1.0, 0.0);
        }
        let m = m as usize;
        let history = m + usize::from(delta > 0.0);
        let (phi, gamma0, gamma1) = if delta > 0.0 {
            let late = discretize(&a, &b, h - delta)?;
            let early = discretize(&a, &b, delta)?;
            (full.a.clone(), late.b.clone(), &late.a * early.b)
        } else {
            (full.a.clone(), full.b.clone(), DMatrix::zeros(nxa, nu))
        };
        let np = nxa + history * nu;
        let (mut ap, mut bp) = (DMatrix::zeros(np, np), DMatrix::zeros(np, nu));
        ap.view_mut((0, 0), (nxa, nxa)).copy_from(&phi);
        let w = |j: usize| nxa + (j - 1) * nu; // offset of w_j = u_{k−j}
        for c in 0..nu {
            if !act.applies_to(c) {
                bp.view_mut((0, c), (nxa, 1)).copy_from(&full.b.column(c));
                continue;
            }
            // Γ₀ acts on u_{k−m}, Γ₁ on u_{k−m−1}.
            if m == 0 {
                bp.view_mut((0, c), (nxa, 1)).copy_from(&gamma0.column(c));
            } else {
                ap.view_mut((0, w(m) + c), (nxa, 1))
                    .copy_from(&gamma0.column(c));
            }
            if delta > 0.0 {
                ap.view_mut((0, w(m + 1) + c), (nxa, 1))
                    .copy_from(&gamma1.column(c));
            }
        }
        for c in 0..nu {
            if history > 0 {
                bp[(w(1) + c, c)] = 1.0;
            }
            for j in 1..history {
                ap[(w(j + 1) + c, w(j) + c)] = 1.0;
            }
        }
        Ok((ap, bp))
    }
}

/// A closed loop in the three pieces the margins need: the loop over one tick Φ (or the
/// hyperperiod's monodromy), the plant-input matrix B_s and the command map U, Φ = Φ_open +
/// B_s U on a single-rate loop.
struct LoopMatrices {
    monodromy: DMatrix<f64>,
    single_rate: Option<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)>,
}

/// The linear closed loop the margins are computed on.
#[derive(Clone, Debug)]
pub enum LinearFeedback {
    /// The controller fed the true state at its period `dt`: u = −K_x δx − K_z z,
    /// z⁺ = z + dt δx\[integrated\].
    State {
        /// The plant at the trim.
        plant: ContinuousPlant,
        /// The gain (nu × (nx + integrated rows)): K_x, then K_z.
        k: DMatrix<f64>,
        /// Rows of δx the integral states integrate (none for LQR).
        integrated: Vec<usize>,
        /// s: the controller's period.
        dt: f64,
    },
    /// The controller fed the filter's estimate: the LQG loop (its plant is replaced by the
    /// actuated one at the loop's tick `tick`), with the filter's gains cached.
    Estimate {
        /// The plant at the trim, which replaces the loop's own plant.
        plant: ContinuousPlant,
        /// The LQG loop.
        linear: Box<LinearLoop>,
        /// s: the loop's tick.
        tick: f64,
        /// The filter's periodic steady-state gains, one per phase of the hyperperiod.
        gains: Vec<DMatrix<f64>>,
    },
}

impl LinearFeedback {
    /// The LQG loop of `linear` (tick `tick`) on `plant`; the filter's gains are computed once.
    pub fn estimate(
        plant: ContinuousPlant,
        linear: LinearLoop,
        tick: f64,
    ) -> Result<Self, RobustnessError> {
        let gains = periodic_kalman_gains(&linear, crate::control::lqg::hyperperiod(&linear))?;
        Ok(Self::Estimate {
            plant,
            linear: Box::new(linear),
            tick,
            gains,
        })
    }

    fn plant(&self) -> &ContinuousPlant {
        match self {
            Self::State { plant, .. } | Self::Estimate { plant, .. } => plant,
        }
    }

    fn matrices(&self, act: Actuation) -> Result<LoopMatrices, RobustnessError> {
        match self {
            Self::State {
                plant,
                k,
                integrated,
                dt,
            } => {
                let (ap, bp) = plant.discretize(act, *dt)?;
                let (np, nu) = (ap.nrows(), bp.ncols());
                let nx = plant.a.nrows();
                let nz = integrated.len();
                let ns = np + nz;
                let mut open = DMatrix::zeros(ns, ns);
                open.view_mut((0, 0), (np, np)).copy_from(&ap);
                for (i, &row) in integrated.iter().enumerate() {
                    open[(np + i, row)] = *dt;
                    open[(np + i, np + i)] = 1.0;
                }
                let mut bs = DMatrix::zeros(ns, nu);
                bs.view_mut((0, 0), (np, nu)).copy_from(&bp);
                let mut u = DMatrix::zeros(nu, ns);
                u.view_mut((0, 0), (nu, nx))
                    .copy_from(&(-k.view((0, 0), (nu, nx))));
                u.view_mut((0, np), (nu, nz))
                    .copy_from(&(-k.view((0, nx), (nu, nz))));
                let phi = &open + &bs * &u;
                Ok(LoopMatrices {
                    monodromy: phi.clone(),
                    single_rate: Some((phi, bs, u)),
                })
            }
            Self::Estimate {
                plant,
                linear,
                tick,
                gains,
            } => {
                let (ap, bp) = plant.discretize(act, *tick)?;
                let np = ap.nrows();
                let mut l = (**linear).clone();
                for s in &mut l.sensors {
                    let mut c = DMatrix::zeros(s.c_x.nrows(), np);
                    c.view_mut((0, 0), (s.c_x.nrows(), s.c_x.ncols()))
                        .copy_from(&s.c_x);
                    s.c_x = c;
                }
                l.a = ap;
                l.b = bp;
                let cl = ClosedLoop::with_gains(&l, gains)?;
                Ok(LoopMatrices {
                    monodromy: cl.monodromy(),
                    single_rate: cl
                        .single_rate()
                        .map(|(p, b, u)| (p.clone(), b.clone(), u.clone())),
                })
            }
        }
    }

    /// The spectral radius of the closed loop with `act` (over one hyperperiod).
    pub fn spectral_radius(&self, act: Actuation) -> Result<f64, RobustnessError> {
        spectral_radius(&self.matrices(act)?.monodromy).ok_or(RobustnessError::Eigenvalues)
    }

    /// s: the smallest delay (on every input, or on `channel`) at which the loop loses
    /// stability, up to `max`; `None` if it is stable up to there.
    pub fn delay_margin(
        &self,
        channel: Option<usize>,
        max: f64,
    ) -> Result<Option<f64>, RobustnessError> {
        self.first_instability(max, |d| Actuation {
            delay: d,
            rotor_time_constant: 0.0,
            channel,
        })
    }

    /// s: the smallest rotor time constant (every rotor, or `channel`) at which the loop loses
    /// stability, up to `max`; `None` if stable up to there (or `channel` is not a rotor).
    pub fn lag_margin(
        &self,
        channel: Option<usize>,
        max: f64,
    ) -> Result<Option<f64>, RobustnessError> {
        if channel.is_some_and(|c| c >= self.plant().rotors) {
            return Ok(None);
        }
        self.first_instability(max, |t| Actuation {
            delay: 0.0,
            rotor_time_constant: t,
            channel,
        })
    }

    /// Scans the parameter geometrically (×1.1 from 0.1 ms, so a stable window narrower than
    /// 10 % could be stepped over) for the first value with spectral radius ≥ 1, then bisects
    /// to 0.1 %.
    fn first_instability(
        &self,
        max: f64,
        act: impl Fn(f64) -> Actuation,
    ) -> Result<Option<f64>, RobustnessError> {
        let nominal = self.spectral_radius(Actuation::default())?;
        if nominal >= 1.0 {
            return Err(RobustnessError::NominalUnstable(nominal));
        }
        let unstable =
            |v: f64| -> Result<bool, RobustnessError> { Ok(self.spectral_radius(act(v))? >= 1.0) };
        let (mut lo, mut v) = (0.0, 1e-4);
        loop {
            if v > max {
                return Ok(None);
            }
            if unstable(v)? {
                break;
            }
            lo = v;
            v *= 1.1;
        }
        let mut hi = v;
        while hi - lo > 1e-3 * hi {
            let mid = 0.5 * (lo + hi);
            if unstable(mid)? {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(Some(0.5 * (lo + hi)))
    }

    /// The loop transfer at each plant input, the other inputs' loops closed (single-rate
    /// loops; `None` for a multi-rate one). `tick` is the loop's period (s).
    pub fn channel_margins(&self) -> Result<Option<Vec<ChannelMargin>>, RobustnessError> {
        let m = self.matrices(Actuation::default())?;
        let Some((phi, bs, u)) = m.single_rate else {
            return Ok(None);
        };
        let tick = match self {
            Self::State { dt, .. } => *dt,
            Self::Estimate { tick, .. } => *tick,
        };
        Ok(Some(
            (0..bs.ncols())
                .map(|i| channel_margin(&phi, &bs, &u, i, tick))
                .collect(),
        ))
    }
}

/// One input channel's loop transfer at the plant input: its gain crossovers and margins.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelMargin {
    /// rad/s: the gain crossover with the smallest phase margin (`None`: |L| never crosses 1
    /// below the Nyquist frequency).
    pub crossover: Option<f64>,
    /// Degrees: 180° + ∠L at that crossover.
    pub phase_margin_deg: Option<f64>,
    /// s: min over the crossovers of (180° + ∠L)/ω_c, the delay on this channel alone the
    /// loop tolerates.
    pub delay_margin: Option<f64>,
    /// |L| at the lowest frequency of the grid (how much this channel's loop does).
    pub low_frequency_gain: f64,
}

/// L_i(e^{jωh}) = −U_i (zI − Φ_i)⁻¹ B_i.
fn loop_transfer(
    phi_i: &DMatrix<Complex<f64>>,
    b: &DMatrix<Complex<f64>>,
    u: &DMatrix<Complex<f64>>,
    omega: f64,
    tick: f64,
) -> Complex<f64> {
    let n = phi_i.nrows();
    let z = Complex::from_polar(1.0, omega * tick);
    let mut m = -phi_i.clone();
    for k in 0..n {
        m[(k, k)] += z;
    }
    match m.lu().solve(b) {
        Some(x) => -(u * x)[(0, 0)],
        None => Complex::new(f64::INFINITY, 0.0),
    }
}

fn channel_margin(
    phi: &DMatrix<f64>,
    bs: &DMatrix<f64>,
    u: &DMatrix<f64>,
    i: usize,
    tick: f64,
) -> ChannelMargin {
    let to_c = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
    let b_i = bs.columns(i, 1).into_owned();
    let u_i = u.rows(i, 1).into_owned();
    let phi_i = to_c(&(phi - &b_i * &u_i));
    let (bc, uc) = (to_c(&b_i), to_c(&u_i));
    let l = |w: f64| loop_transfer(&phi_i, &bc, &uc, w, tick);
    // Log grid from 0.01 rad/s to just below the Nyquist frequency.
    let (w0, w1) = (1e-2, 0.999 * std::f64::consts::PI / tick);
    let points = 600;
    let grid: Vec<f64> = (0..points)
        .map(|k| w0 * (w1 / w0).powf(k as f64 / (points - 1) as f64))
        .collect();
    let gains: Vec<f64> = grid.iter().map(|&w| l(w).norm().ln()).collect();
    let mut best: Option<(f64, f64, f64)> = None; // (ω_c, PM rad, delay margin)
    let mut delay_margin: Option<f64> = None;
    for k in 1..points {
        if gains[k - 1].signum() == gains[k].signum() || !gains[k].is_finite() {
            continue;
        }
        let (mut lo, mut hi) = (grid[k - 1].ln(), grid[k].ln());
        let up = gains[k - 1] < 0.0;
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if (l(mid.exp()).norm().ln() < 0.0) == up {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let wc = (0.5 * (lo + hi)).exp();
        let arg = l(wc).arg();
        let two_pi = 2.0 * std::f64::consts::PI;
        let lead = (std::f64::consts::PI + arg).rem_euclid(two_pi); // [0, 2π)
        let pm = if lead > std::f64::consts::PI {
            lead - two_pi
        } else {
            lead
        };
        let dm = lead / wc;
        delay_margin = Some(delay_margin.map_or(dm, |d: f64| d.min(dm)));
        if best.is_none_or(|(_, p, _)| pm < p) {
            best = Some((wc, pm, dm));
        }
    }
    ChannelMargin {
        crossover: best.map(|b| b.0),
        phase_margin_deg: best.map(|b| b.1.to_degrees()),
        delay_margin,
        low_frequency_gain: gains[0].exp(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A double integrator ẍ = u under a PD gain, at 100 Hz.
    fn double_integrator() -> LinearFeedback {
        LinearFeedback::State {
            plant: ContinuousPlant {
                a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
                b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
                rotors: 1,
            },
            k: DMatrix::from_row_slice(1, 2, &[4.0, 2.0]),
            integrated: Vec::new(),
            dt: 0.01,
        }
    }

    #[test]
    fn a_whole_tick_delay_is_the_shift_register() {
        let p = ContinuousPlant {
            a: DMatrix::from_element(1, 1, -1.0),
            b: DMatrix::from_element(1, 1, 1.0),
            rotors: 0,
        };
        let act = Actuation {
            delay: 0.02,
            ..Actuation::default()
        };
        let (ap, bp) = p.discretize(act, 0.01).unwrap();
        // p = [x; u_{k−1}; u_{k−2}]: x⁺ = e^{−h} x + (1 − e^{−h}) u_{k−2}.
        let e = (-0.01f64).exp();
        assert_eq!(ap.nrows(), 3);
        assert!((ap[(0, 0)] - e).abs() < 1e-15);
        assert!((ap[(0, 2)] - (1.0 - e)).abs() < 1e-15);
        assert_eq!(ap[(0, 1)], 0.0);
        assert_eq!(ap[(2, 1)], 1.0);
        assert_eq!(bp[(1, 0)], 1.0);
        assert_eq!(bp[(0, 0)], 0.0);
    }

    #[test]
    fn a_fractional_delay_splits_the_held_input() {
        let p = ContinuousPlant {
            a: DMatrix::from_element(1, 1, -1.0),
            b: DMatrix::from_element(1, 1, 1.0),
            rotors: 0,
        };
        let act = Actuation {
            delay: 0.004,
            ..Actuation::default()
        };
        let (ap, bp) = p.discretize(act, 0.01).unwrap();
        // Over the tick: u_{k−1} for 4 ms, then u_k for 6 ms.
        let g0 = 1.0 - (-0.006f64).exp();
        let g1 = (-0.006f64).exp() * (1.0 - (-0.004f64).exp());
        assert!((bp[(0, 0)] - g0).abs() < 1e-15);
        assert!((ap[(0, 1)] - g1).abs() < 1e-15);
        // The two add to one tick's ZOH input.
        assert!((g0 + g1 - (1.0 - (-0.01f64).exp())).abs() < 1e-15);
    }

    #[test]
    fn the_lag_is_the_first_order_state() {
        let p = ContinuousPlant {
            a: DMatrix::zeros(1, 1),
            b: DMatrix::from_element(1, 1, 1.0),
            rotors: 1,
        };
        let act = Actuation {
            rotor_time_constant: 0.05,
            ..Actuation::default()
        };
        let (ap, bp) = p.discretize(act, 0.01).unwrap();
        let e = (-0.2f64).exp();
        assert!((ap[(1, 1)] - e).abs() < 1e-14);
        assert!((bp[(1, 0)] - (1.0 - e)).abs() < 1e-14);
        // ẋ = T from rest under a unit step: x(h) = h − τ (1 − e^{−h/τ}).
        assert!((bp[(0, 0)] - (0.01 - 0.05 * (1.0 - e))).abs() < 1e-15);
    }

    /// The two algorithms agree: the delay on one channel that the eigenvalues find unstable
    /// is the one the loop transfer's phase margin predicts (PM/ω_c, continuous in the
    /// delay, against the exact fractional-delay discretization: within 2 %, the phase the
    /// sampled delay's interpolation adds).
    #[test]
    fn the_phase_margin_predicts_the_delay_margin() {
        let f = double_integrator();
        let m = f.channel_margins().unwrap().unwrap();
        let predicted = m[0].delay_margin.unwrap();
        let measured = f.delay_margin(None, 1.0).unwrap().unwrap();
        assert!(
            (predicted / measured - 1.0).abs() < 0.02,
            "PM/ω_c {predicted} s, eigenvalues {measured} s"
        );
        // ω_c of the continuous loop s² + 2s + 4 broken at the input: |4 + 2jω| = ω².
        let wc = m[0].crossover.unwrap();
        assert!(
            ((16.0 + 4.0 * wc * wc).sqrt() / (wc * wc) - 1.0).abs() < 0.05,
            "{wc}"
        );
    }

    #[test]
    fn a_slower_rotor_is_tolerated_up_to_its_margin_and_not_beyond() {
        let f = double_integrator();
        let tau = f.lag_margin(None, 10.0).unwrap().unwrap();
        let radius = |t: f64| {
            f.spectral_radius(Actuation {
                rotor_time_constant: t,
                ..Actuation::default()
            })
            .unwrap()
        };
        assert!(
            radius(0.99 * tau) < 1.0 && radius(1.01 * tau) > 1.0,
            "{tau}"
        );
        // PD on a double integrator with a lag: s³τ + s² + 2s + 4 is stable iff 2 > 4τ
        // (Routh), so τ < 0.5 s continuous; sampling costs a little.
        assert!(tau > 0.4 && tau < 0.5, "{tau}");
    }
}
