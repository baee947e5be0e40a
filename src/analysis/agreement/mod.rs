//! Model agreement: does the analytic model describe the engine plant? Trajectory discrepancy
//! is separated from integration error by flying the same open-loop inputs on the engine at a
//! ladder of step sizes: a correct model leaves a discrepancy that shrinks at the engine's
//! order (1) and extrapolates to ~0 as dt → 0; a wrong model leaves a floor.

pub mod defects;
pub mod per_term;
pub mod profiles;

use crate::model::integrate::Rk4;
use crate::model::{Model, ModelError};
use crate::plant::{EnginePlant, PlantConfig, PlantError};
use crate::vehicle::state::StateLayout;
use crate::vehicle::Vehicle;
use profiles::InputProfile;
use serde::Serialize;

/// Step sizes and sampling of the agreement check.
#[derive(Clone, Debug, PartialEq)]
pub struct LadderConfig {
    /// Engine steps (s), largest first, each half the previous.
    pub engine_steps: Vec<f64>,
    /// rapier substeps per engine step.
    pub substeps: usize,
    /// RK4 step of the model (s): small enough that its error is negligible (O(dt⁴)).
    pub model_step: f64,
    /// Comparison grid (s); a multiple of every step.
    pub sample_period: f64,
    /// Gravity along −Z (m/s²).
    pub gravity: f64,
    /// What the engine plant has beyond the model (none for the agreement check proper; a
    /// planted structural defect otherwise).
    pub plant_effects: crate::plant::actuated::PlantEffects,
}

impl Default for LadderConfig {
    fn default() -> Self {
        Self {
            engine_steps: vec![1e-3, 5e-4, 2.5e-4, 1.25e-4],
            substeps: 1,
            model_step: 1e-4,
            sample_period: 0.01,
            gravity: crate::vehicle::STANDARD_GRAVITY,
            plant_effects: Default::default(),
        }
    }
}

/// Why an engine or model run of an input profile failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AgreementError {
    /// The engine plant failed on `profile` at engine step `dt` (s).
    #[error("engine run '{profile}' at dt = {dt}: {source}")]
    Engine {
        /// Name of the input profile.
        profile: String,
        /// Engine step of the failed run (s).
        dt: f64,
        /// The plant's error.
        source: PlantError,
    },
    /// The model integration of `profile` failed with `source`.
    #[error("model run '{profile}': {source}")]
    Model {
        /// The profile's name.
        profile: String,
        /// The underlying error.
        source: ModelError,
    },
    /// The model run of `profile` became non-finite at `time` (s).
    #[error("model run '{profile}' became non-finite at t = {time:.4} s")]
    ModelDiverged {
        /// The profile's name.
        profile: String,
        /// s: when the model's state became non-finite.
        time: f64,
    },
}

/// Why the inconclusive profiles are, one clause per profile.
pub fn inconclusive_summary(check: &AgreementCheck) -> String {
    check
        .trajectories
        .profiles
        .iter()
        .filter_map(|p| {
            p.inconclusive
                .as_ref()
                .map(|why| format!("{}: {why}", p.profile))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// States sampled on the comparison grid.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    /// Sample times (s), from 0.
    pub time: Vec<f64>,
    /// State vector at each sample time.
    pub states: Vec<Vec<f64>>,
}

fn steps_per(period: f64, dt: f64) -> usize {
    ((period / dt).round() as usize).max(1)
}

/// Flies `profile` on the engine at step `dt`, inputs sampled at the start of each step and
/// held over it.
pub fn simulate_engine(
    vehicle: &Vehicle,
    profile: &InputProfile,
    dt: f64,
    cfg: &LadderConfig,
) -> Result<Trajectory, AgreementError> {
    let err = |source| AgreementError::Engine {
        profile: profile.name.clone(),
        dt,
        source,
    };
    let mut plant = EnginePlant::new(
        vehicle,
        PlantConfig {
            dt,
            substeps: cfg.substeps,
            gravity: cfg.gravity,
        },
    )
    .map_err(err)?;
    plant.set_state(&profile.initial_state).map_err(err)?;
    let per_sample = steps_per(cfg.sample_period, dt);
    let samples = (profile.duration / cfg.sample_period).round() as usize;
    let mut traj = Trajectory::default();
    let mut inputs = profile.trim_inputs.clone();
    use crate::sim::closed_loop::{LoopError, LoopPlant};
    let mut actuated;
    let stepper: &mut dyn LoopPlant = if cfg.plant_effects.is_none() {
        &mut plant
    } else {
        actuated = crate::plant::actuated::ActuatedPlant::new(
            &mut plant,
            vehicle,
            &[],
            &cfg.plant_effects,
            &profile.trim_inputs,
        );
        &mut actuated
    };
    let step_err = |e: LoopError| match e {
        LoopError::Plant(p) => err(p),
        other => err(PlantError::Build {
            joint: other.to_string(),
        }),
    };
    for s in 0..=samples {
        traj.time.push(s as f64 * cfg.sample_period);
        traj.states.push(stepper.state());
        if s == samples {
            break;
        }
        for k in 0..per_sample {
            let t = (s * per_sample + k) as f64 * dt;
            // The profile's feedback from the state at the step's start, held over it.
            let x = if k == 0 {
                traj.states[s].clone()
            } else {
                stepper.state()
            };
            profile.inputs_at(t, &x, &mut inputs);
            stepper.step(&inputs).map_err(step_err)?;
        }
    }
    Ok(traj)
}

/// Flies `profile` on the analytic model with RK4 at `cfg.model_step`, the inputs (and the
/// profile's feedback) evaluated at every stage's time and state: the continuous-time closed
/// loop the engine converges to.
pub fn simulate_model(
    model: &Model,
    profile: &InputProfile,
    cfg: &LadderConfig,
) -> Result<Trajectory, AgreementError> {
    let dt = cfg.model_step;
    let mut data = model.data::<f64>();
    let nx = model.layout().nx();
    let mut x = profile.initial_state.clone();
    let per_sample = steps_per(cfg.sample_period, dt);
    let samples = (profile.duration / cfg.sample_period).round() as usize;
    let mut rk4 = Rk4::new(nx);
    let mut feedback = |time: f64, state: &[f64], u: &mut [f64]| profile.inputs_at(time, state, u);
    let fail = |source| AgreementError::Model {
        profile: profile.name.clone(),
        source,
    };
    let mut traj = Trajectory::default();
    for s in 0..=samples {
        let time = s as f64 * cfg.sample_period;
        traj.time.push(time);
        traj.states.push(x.clone());
        if s == samples {
            break;
        }
        for step in 0..per_sample {
            let t = (s * per_sample + step) as f64 * dt;
            rk4.step_closed_loop(model, &mut data, &mut x, t, dt, &mut feedback)
                .map_err(fail)?;
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(AgreementError::ModelDiverged {
                profile: profile.name.clone(),
                time,
            });
        }
    }
    Ok(traj)
}

/// The agreement verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The model describes the engine within the tolerances.
    Agree,
    /// The model does not describe the engine: a discrepancy beyond tolerance, or a failed model
    /// run.
    Mismatch,
    /// The comparison cannot decide: the engine's own trajectories do not converge with its
    /// step (the motion is too sensitive to compare at these steps). Never a pass.
    Inconclusive,
}

impl Verdict {
    /// The verdict of several: a mismatch wins, then an inconclusive part.
    pub fn combine(verdicts: impl IntoIterator<Item = Verdict>) -> Verdict {
        let mut out = Verdict::Agree;
        for v in verdicts {
            match (out, v) {
                (_, Verdict::Mismatch) => return Verdict::Mismatch,
                (_, Verdict::Inconclusive) => out = Verdict::Inconclusive,
                _ => {}
            }
        }
        out
    }
}

/// One channel of one profile.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelAgreement {
    /// Name of the state channel.
    pub channel: String,
    /// Unit of the channel: m, rad, m/s or rad/s.
    pub unit: String,
    /// max_t |x_engine − x_model| at each engine step.
    pub discrepancy: Vec<f64>,
    /// Fitted convergence order of `discrepancy` (slope of log D against log dt), a
    /// diagnostic: about one where the model is right and the discrepancy is resolved; None
    /// below the noise floor.
    pub order: Option<f64>,
    /// D₀ = max_t |x*(t) − x_model(t)|: the discrepancy of the engine's converged
    /// trajectory x*, extrapolated to dt → 0 at every sample ([`EngineLimit`]).
    pub extrapolated: f64,
    /// E: the extrapolation's own error on this channel ([`EngineLimit::error`]).
    pub extrapolation_error: f64,
    /// Tolerance on the extrapolated discrepancy, in the channel's unit (`tolerance`).
    pub tolerance: f64,
    /// Fitted order of the engine's own successive differences max_t |x(dt_k) − x(dt_k+1)|
    /// (None below the noise floor): about one for a trajectory the engine resolves.
    pub engine_self_order: Option<f64>,
    /// The channel's verdict from D₀, E and the tolerance.
    pub verdict: Verdict,
}

impl ChannelAgreement {
    /// D₀ / (tolerance + E): how far beyond what a correct model can leave the discrepancy
    /// lies (a defect must be caught at ≥ 10); infinite where the model run failed.
    pub fn detection_ratio(&self) -> f64 {
        if self.extrapolated.is_infinite() {
            f64::INFINITY
        } else {
            self.extrapolated / (self.tolerance + self.extrapolation_error)
        }
    }

    /// (D₀ + E) / tolerance: the discrepancy's upper bound against the tolerance (below one
    /// for a channel that agrees).
    pub fn bound_ratio(&self) -> f64 {
        (self.extrapolated + self.extrapolation_error) / self.tolerance
    }
}

/// One profile.
#[derive(Clone, Debug, Serialize)]
pub struct ProfileAgreement {
    /// Name of the input profile.
    pub profile: String,
    /// Why the model run could not be completed (a diverging or singular model), if it failed.
    pub failure: Option<String>,
    /// Why the profile is inconclusive, if it is.
    pub inconclusive: Option<String>,
    /// Engine steps the profile was flown at (s).
    pub engine_steps: Vec<f64>,
    /// How the profile was conditioned for this vehicle ([`profiles::Conditioning`]).
    pub conditioning: Option<profiles::Conditioning>,
    /// Per state channel, the comparison.
    pub channels: Vec<ChannelAgreement>,
    /// The profile's verdict: the channels' combined.
    pub verdict: Verdict,
}

/// The whole check.
#[derive(Clone, Debug, Serialize)]
pub struct AgreementReport {
    /// Combined verdict of every profile.
    pub verdict: Verdict,
    /// RK4 step of the model runs (s).
    pub model_step: f64,
    /// Per profile, the comparison.
    pub profiles: Vec<ProfileAgreement>,
    /// "profile/channel" of every channel that does not agree.
    pub mismatched_channels: Vec<String>,
}

/// Tolerances on the extrapolated discrepancy over a 5 s open-loop profile, per unit class.
///
/// Error sources left in D₀ for a correct model: the model's RK4 error (O(dt⁴), < 1e-10 at
/// 1e-4 s), rounding (< 1e-10, amplified at most 6.4-fold by the extrapolation's weights),
/// and the extrapolation's truncation, which is not left to the tolerance: it is estimated
/// ([`EngineLimit::error`]) and judged beside it. The tolerances sit far below what a 5 %
/// parameter error produces (≥ 1e-3 in position over 5 s on the paper's vehicle).
pub fn tolerance(layout: &StateLayout, channel: usize) -> f64 {
    match (channel < layout.nq(), layout.is_angular(channel)) {
        (true, false) => 2e-5,  // m
        (true, true) => 2e-5,   // rad
        (false, false) => 1e-4, // m/s
        (false, true) => 1e-4,  // rad/s
    }
}

/// Below this discrepancy a channel is not excited by the profile and no order is fitted.
const NOISE_FLOOR: f64 = 1e-9;

/// Least-squares slope of ln D against ln dt.
fn fitted_order(dts: &[f64], d: &[f64]) -> f64 {
    let xs: Vec<f64> = dts.iter().map(|v| v.ln()).collect();
    let ys: Vec<f64> = d.iter().map(|v| v.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// The value at h = 0 of the polynomial through (h_k, y_k) (Neville's scheme): Richardson
/// extrapolation of a quantity whose error expands in powers of the step. Needs distinct h.
fn neville_at_zero(h: &[f64], y: &mut [f64]) -> f64 {
    let n = h.len();
    for m in 1..n {
        for k in 0..n - m {
            // P_{k..k+m}(0) from P_{k..k+m−1}(0) and P_{k+1..k+m}(0).
            y[k] = (h[k] * y[k + 1] - h[k + m] * y[k]) / (h[k] - h[k + m]);
        }
    }
    y[0]
}

/// The engine's trajectory converged to dt → 0, from its ladder: at every sample and channel
/// the polynomial through all the ladder's values, evaluated at dt = 0 (for four steps halving
/// from 1 ms, the cubic; the engine integrates to first order, so x(t; dt) = x(t) +
/// e₁(t) dt + e₂(t) dt² + …, each e_k smooth in t). Extrapolating every sample, rather than a maximum
/// over time, keeps the expansion valid: a maximum's argument jumps with dt, and the
/// discrepancy changes sign.
#[derive(Clone, Debug, Default)]
pub struct EngineLimit {
    /// The extrapolated state x*(t) at each sample.
    pub states: Vec<Vec<f64>>,
    /// Per channel: max_t |x*(t) − x*₋(t)|, where x*₋ is the polynomial of one degree less
    /// through the finest steps only. It is the standard estimate of the lower-order
    /// extrapolation's error, so it bounds the higher one's generously while the expansion
    /// converges; where the engine's motion is not resolved by the ladder (an ill-conditioned
    /// profile) it is large. Infinite with a single step.
    pub error: Vec<f64>,
    /// Per channel: max_t |x(t; dt₀) − x*(t)|, the engine's own discretization error at the
    /// coarsest step.
    pub coarsest_error: Vec<f64>,
}

impl EngineLimit {
    /// The limit of `engine` (one trajectory per step of `dts`, on a common grid).
    pub fn of(dts: &[f64], engine: &[Trajectory]) -> Self {
        let samples = engine.iter().map(|e| e.states.len()).min().unwrap_or(0);
        let nx = engine
            .first()
            .and_then(|e| e.states.first())
            .map_or(0, Vec::len);
        let n = dts.len().min(engine.len());
        let mut out = EngineLimit {
            states: Vec::with_capacity(samples),
            error: vec![if n < 2 { f64::INFINITY } else { 0.0 }; nx],
            coarsest_error: vec![0.0; nx],
        };
        let mut y = vec![0.0; n];
        for s in 0..samples {
            let mut x = vec![0.0; nx];
            for (i, xi) in x.iter_mut().enumerate() {
                for (k, yk) in y.iter_mut().enumerate() {
                    *yk = engine[k].states[s][i];
                }
                *xi = if n == 0 {
                    f64::NAN
                } else {
                    neville_at_zero(&dts[..n], &mut y)
                };
                if n >= 2 {
                    for (k, yk) in y.iter_mut().enumerate().skip(1) {
                        *yk = engine[k].states[s][i];
                    }
                    let lower = neville_at_zero(&dts[1..n], &mut y[1..]);
                    out.error[i] = out.error[i].max((*xi - lower).abs());
                }
                if n > 0 {
                    let coarse = (engine[0].states[s][i] - *xi).abs();
                    out.coarsest_error[i] = out.coarsest_error[i].max(coarse);
                }
                // A non-finite limit is no estimate at all.
                if !xi.is_finite() {
                    out.error[i] = f64::INFINITY;
                }
            }
            out.states.push(x);
        }
        out
    }
}

/// max_t |a − b| on channel `i`.
fn max_difference(a: &Trajectory, b: &Trajectory, i: usize) -> f64 {
    a.states
        .iter()
        .zip(&b.states)
        .map(|(x, y)| (x[i] - y[i]).abs())
        .fold(0.0, f64::max)
}

/// The engine's self-convergence order on channel `i`: the slope of the successive
/// differences of its ladder against the step (None when unresolved or fewer than three
/// steps).
fn self_order(dts: &[f64], engine: &[Trajectory], i: usize) -> Option<f64> {
    if engine.len() < 3 {
        return None;
    }
    let diffs: Vec<f64> = engine
        .windows(2)
        .map(|w| max_difference(&w[0], &w[1], i))
        .collect();
    diffs
        .iter()
        .all(|d| *d > NOISE_FLOOR && d.is_finite())
        .then(|| fitted_order(&dts[..diffs.len()], &diffs))
}

/// Self-convergence orders below this mean the engine's own trajectory is not resolved by
/// the ladder (a first-order engine gives 1; chaotic motion, where a step change of dt moves
/// the trajectory by O(1), gives ~0).
const SELF_ORDER_MIN: f64 = 0.6;

/// The verdict of one channel from D₀, its estimated error E and the tolerance: the true
/// discrepancy lies within D₀ ± E, so it is within the tolerance when D₀ + E is (Agree),
/// beyond it when D₀ − E is (Mismatch), and otherwise undecided (Inconclusive).
fn channel_verdict(d0: f64, error: f64, tolerance: f64) -> Verdict {
    if !(d0.is_finite()) {
        Verdict::Mismatch
    } else if d0 + error <= tolerance {
        Verdict::Agree
    } else if d0 - error > tolerance {
        Verdict::Mismatch
    } else {
        Verdict::Inconclusive
    }
}

/// Judges one profile: engine trajectories (one per step of `dts`) against the model's.
/// A channel is a mismatch only when its extrapolated discrepancy exceeds the tolerance by
/// more than the extrapolation's own error, and only while the engine's own ladder
/// converges; otherwise an undecided channel is inconclusive, with the reason.
pub fn judge(
    profile: &str,
    layout: &StateLayout,
    dts: &[f64],
    engine: &[Trajectory],
    model: &Trajectory,
) -> ProfileAgreement {
    let nx = layout.nx();
    let limit = EngineLimit::of(dts, engine);
    let mut channels = Vec::with_capacity(nx);
    for i in 0..nx {
        let discrepancy: Vec<f64> = engine.iter().map(|e| max_difference(e, model, i)).collect();
        let tol = tolerance(layout, i);
        let excited = discrepancy.iter().all(|d| *d > NOISE_FLOOR);
        let order = excited.then(|| fitted_order(dts, &discrepancy));
        let extrapolated = limit
            .states
            .iter()
            .zip(&model.states)
            .map(|(x, y)| (x[i] - y[i]).abs())
            .fold(
                0.0,
                |m: f64, d| if d.is_nan() { f64::NAN } else { m.max(d) },
            );
        let extrapolated = if discrepancy.iter().all(|d| d.is_finite()) {
            extrapolated
        } else {
            f64::INFINITY
        };
        let error = limit.error.get(i).copied().unwrap_or(f64::INFINITY);
        channels.push(ChannelAgreement {
            channel: layout.channel_name(i),
            unit: layout.channel_unit(i).to_string(),
            discrepancy,
            order,
            extrapolated,
            extrapolation_error: error,
            tolerance: tol,
            engine_self_order: self_order(dts, engine, i),
            verdict: channel_verdict(extrapolated, error, tol),
        });
    }
    // The engine's own ladder not converging on any channel means the profile's motion is not
    // resolved at these steps: none of its disagreements can be blamed on the model.
    let unresolved: Vec<String> = channels
        .iter()
        .filter(|c| c.engine_self_order.is_some_and(|p| p < SELF_ORDER_MIN))
        .map(|c| {
            format!(
                "{} (order {:.2})",
                c.channel,
                c.engine_self_order.unwrap_or(0.0)
            )
        })
        .collect();
    if !unresolved.is_empty() {
        for c in channels.iter_mut() {
            if c.verdict == Verdict::Mismatch {
                c.verdict = Verdict::Inconclusive;
            }
        }
    }
    let verdict = Verdict::combine(channels.iter().map(|c| c.verdict));
    let inconclusive = (verdict == Verdict::Inconclusive).then(|| {
        if !unresolved.is_empty() {
            return format!(
                "the engine's own trajectories do not converge with its step on {}: the \
                 profile's motion is too sensitive to compare at these steps",
                unresolved.join(", ")
            );
        }
        let undecided: Vec<String> = channels
            .iter()
            .filter(|c| c.verdict == Verdict::Inconclusive)
            .map(|c| {
                format!(
                    "{} (D₀ {:.2e} ± {:.2e} against {:.0e})",
                    c.channel, c.extrapolated, c.extrapolation_error, c.tolerance
                )
            })
            .collect();
        format!(
            "the extrapolation's own error is too large to tell the discrepancy from the \
             tolerance on {}",
            undecided.join(", ")
        )
    });
    ProfileAgreement {
        profile: profile.to_string(),
        failure: None,
        inconclusive,
        engine_steps: dts.to_vec(),
        conditioning: None,
        channels,
        verdict,
    }
}

/// A profile whose model run failed: every channel a mismatch with infinite discrepancy.
fn failed_profile(
    profile: &str,
    layout: &StateLayout,
    dts: &[f64],
    reason: String,
) -> ProfileAgreement {
    let channels = (0..layout.nx())
        .map(|i| ChannelAgreement {
            channel: layout.channel_name(i),
            unit: layout.channel_unit(i).to_string(),
            discrepancy: vec![f64::INFINITY; dts.len()],
            order: None,
            extrapolated: f64::INFINITY,
            extrapolation_error: f64::INFINITY,
            tolerance: tolerance(layout, i),
            engine_self_order: None,
            verdict: Verdict::Mismatch,
        })
        .collect();
    ProfileAgreement {
        profile: profile.to_string(),
        failure: Some(reason),
        inconclusive: None,
        engine_steps: dts.to_vec(),
        conditioning: None,
        channels,
        verdict: Verdict::Mismatch,
    }
}

/// Engine trajectories of every profile at every ladder step (reusable across models).
pub fn engine_ladder(
    vehicle: &Vehicle,
    profiles: &[InputProfile],
    cfg: &LadderConfig,
) -> Result<Vec<Vec<Trajectory>>, AgreementError> {
    profiles
        .iter()
        .map(|p| {
            cfg.engine_steps
                .iter()
                .map(|&dt| simulate_engine(vehicle, p, dt, cfg))
                .collect()
        })
        .collect()
}

/// The profiles a vehicle is judged on, each with its engine ladder and how it was
/// conditioned: computed once, reusable for every model of the vehicle.
#[derive(Clone, Debug)]
pub struct EngineRuns {
    /// The input profiles, as finally conditioned.
    pub profiles: Vec<InputProfile>,
    /// Per profile, one trajectory per engine step.
    pub ladders: Vec<Vec<Trajectory>>,
    /// Per profile, how it was conditioned.
    pub conditioning: Vec<profiles::Conditioning>,
}

/// Why the ladder of profile `p` cannot be compared: a run that leaves the bounds, or an
/// extrapolation error beyond [`profiles::bounds::ERROR_FRACTION`] of a tolerance.
fn conditioning_problem(
    vehicle: &Vehicle,
    layout: &StateLayout,
    p: &InputProfile,
    dts: &[f64],
    ladder: &[Trajectory],
) -> Option<String> {
    for (dt, run) in dts.iter().zip(ladder) {
        if let Some(why) = profiles::leaves_bounds(vehicle, layout, p, run) {
            return Some(format!("at dt = {dt:.3e} s: {why}"));
        }
    }
    let limit = EngineLimit::of(dts, ladder);
    let fraction = profiles::bounds::ERROR_FRACTION;
    let (worst, ratio) = (0..layout.nx())
        .map(|i| (i, limit.error[i] / tolerance(layout, i)))
        .fold(
            (0, 0.0),
            |a, b| if b.1 > a.1 || b.1.is_nan() { b } else { a },
        );
    (ratio.is_nan() || ratio > fraction).then(|| {
        format!(
            "the extrapolation's own error on {} is {:.2e} {}, {:.2}× the tolerance (bound {fraction}×)",
            layout.channel_name(worst),
            limit.error[worst],
            layout.channel_unit(worst),
            ratio
        )
    })
}

/// The standard profiles for `vehicle`, each flown on the engine at every ladder step before
/// it is used, and redesigned (a level up: smaller and better stabilised,
/// [`profiles::ProfileLevel`]) while its flight leaves a bound or its ladder's extrapolation
/// error is large against the tolerance (`conditioning_problem`), up to
/// [`profiles::MAX_LEVEL`]. The profiles are designed on `reference`, the model built from
/// the engine's vehicle (so a model under test does not shape what it is judged on).
pub fn engine_runs(
    vehicle: &Vehicle,
    reference: &Model,
    cfg: &LadderConfig,
) -> Result<EngineRuns, CheckError> {
    let layout = reference.layout();
    let mut runs = EngineRuns {
        profiles: Vec::new(),
        ladders: Vec::new(),
        conditioning: Vec::new(),
    };
    for which in 0..profiles::PROFILE_COUNT {
        let mut refused = Vec::new();
        let mut level = 0;
        loop {
            let at = profiles::ProfileLevel::new(level);
            let p = profiles::profile(vehicle, reference, which, at)?;
            let ladder: Result<Vec<Trajectory>, AgreementError> = cfg
                .engine_steps
                .iter()
                .map(|&dt| simulate_engine(vehicle, &p, dt, cfg))
                .collect();
            let problem = match &ladder {
                Ok(l) => conditioning_problem(vehicle, &layout, &p, &cfg.engine_steps, l),
                Err(e) => Some(e.to_string()),
            };
            let last = level >= profiles::MAX_LEVEL;
            match (problem, last) {
                (Some(why), false) => {
                    refused.push(format!("level {level}: {why}"));
                    level += 1;
                }
                (problem, _) => {
                    let conditioned = problem.is_none();
                    if let Some(why) = problem {
                        refused.push(format!("level {level}: {why}"));
                    }
                    runs.profiles.push(p);
                    runs.ladders.push(ladder?);
                    runs.conditioning.push(profiles::Conditioning {
                        level: at,
                        refused,
                        conditioned,
                    });
                    break;
                }
            }
        }
    }
    Ok(runs)
}

/// Judges `model` against precomputed engine runs, returning the model's trajectories too.
fn judge_runs(
    model: &Model,
    runs: &EngineRuns,
    cfg: &LadderConfig,
) -> (AgreementReport, Vec<Trajectory>) {
    let layout = model.layout();
    let mut results = Vec::new();
    let mut trajectories = Vec::new();
    for (k, (p, engine)) in runs.profiles.iter().zip(&runs.ladders).enumerate() {
        let mut judged = match simulate_model(model, p, cfg) {
            Ok(m) => {
                let j = judge(&p.name, &layout, &cfg.engine_steps, engine, &m);
                trajectories.push(m);
                j
            }
            // A model that cannot even be integrated along the engine's inputs (it diverges
            // or reaches a singular mass matrix) does not describe the engine.
            Err(e) => {
                trajectories.push(Trajectory::default());
                failed_profile(&p.name, &layout, &cfg.engine_steps, e.to_string())
            }
        };
        judged.conditioning = runs.conditioning.get(k).cloned();
        results.push(judged);
    }
    let mismatched_channels: Vec<String> = results
        .iter()
        .flat_map(|p| {
            p.channels
                .iter()
                .filter(|c| c.verdict == Verdict::Mismatch)
                .map(move |c| format!("{}/{}", p.profile, c.channel))
        })
        .collect();
    let report = AgreementReport {
        verdict: Verdict::combine(results.iter().map(|p| p.verdict)),
        model_step: cfg.model_step,
        profiles: results,
        mismatched_channels,
    };
    (report, trajectories)
}

impl AgreementReport {
    fn channels(&self) -> impl Iterator<Item = &ChannelAgreement> {
        self.profiles.iter().flat_map(|p| p.channels.iter())
    }

    /// The largest [`ChannelAgreement::detection_ratio`] over every channel.
    pub fn largest_detection_ratio(&self) -> f64 {
        self.channels()
            .map(ChannelAgreement::detection_ratio)
            .fold(0.0, f64::max)
    }

    /// The largest [`ChannelAgreement::bound_ratio`] over every channel.
    pub fn largest_bound_ratio(&self) -> f64 {
        self.channels()
            .map(ChannelAgreement::bound_ratio)
            .fold(0.0, f64::max)
    }
}

/// Judges `model` against precomputed engine runs ([`engine_runs`]).
pub fn judge_model(model: &Model, runs: &EngineRuns, cfg: &LadderConfig) -> AgreementReport {
    judge_runs(model, runs, cfg).0
}

/// Per-term results.
#[derive(Clone, Debug, Serialize)]
pub struct PerTermAgreement {
    /// max ‖B_model − Gᵀ M G‖ / ‖B‖ over the sampled states
    pub mass_matrix_max_relative: f64,
    /// Bound on `mass_matrix_max_relative`.
    pub mass_matrix_tolerance: f64,
    /// Number of sampled states for the mass-matrix check.
    pub mass_matrix_states: usize,
    /// max |ξ̈_model − ξ̈_engine|∞ / max(1, |ξ̈|∞) over the sampled states and inputs
    pub acceleration_max_relative: f64,
    /// Bound on `acceleration_max_relative`.
    pub acceleration_tolerance: f64,
    /// Number of sampled states for the acceleration check.
    pub acceleration_states: usize,
    /// Agree when both per-term discrepancies are below their tolerances.
    pub verdict: Verdict,
}

/// Everything `muav-validate agree` reports, plus the runs for recording.
#[derive(Clone, Debug, Serialize)]
pub struct AgreementCheck {
    /// "agree" only if the per-term checks and every trajectory channel agree.
    pub verdict: Verdict,
    /// The per-term checks (mass matrix and accelerations).
    pub per_term: PerTermAgreement,
    /// The dt-ladder trajectory check.
    pub trajectories: AgreementReport,
    /// For each profile: the engine run at the finest step and the model run.
    #[serde(skip)]
    pub runs: Vec<(InputProfile, Trajectory, Trajectory)>,
}

/// Runs the per-term checks and the dt-ladder trajectory check of `model` against the engine.
pub fn check_agreement(
    vehicle: &Vehicle,
    model: &Model,
    cfg: &LadderConfig,
) -> Result<AgreementCheck, CheckError> {
    let reference = Model::new(vehicle, cfg.gravity);
    let runs = engine_runs(vehicle, &reference, cfg)?;
    check_against(vehicle, model, &runs, cfg)
}

/// [`check_agreement`] against engine runs already flown for `vehicle` ([`engine_runs`]), so
/// that several models of one vehicle share them.
pub fn check_against(
    vehicle: &Vehicle,
    model: &Model,
    runs: &EngineRuns,
    cfg: &LadderConfig,
) -> Result<AgreementCheck, CheckError> {
    use per_term::*;
    let (mm_states, acc_states) = (100, 30);
    let mm = mass_matrix_discrepancy(vehicle, model, mm_states, 11)?;
    let acc = acceleration_discrepancy(vehicle, model, acc_states, 12)?;
    let per_term = PerTermAgreement {
        mass_matrix_max_relative: mm,
        mass_matrix_tolerance: MASS_MATRIX_TOLERANCE,
        mass_matrix_states: mm_states,
        acceleration_max_relative: acc,
        acceleration_tolerance: ACCELERATION_TOLERANCE,
        acceleration_states: acc_states,
        verdict: if mm < MASS_MATRIX_TOLERANCE && acc < ACCELERATION_TOLERANCE {
            Verdict::Agree
        } else {
            Verdict::Mismatch
        },
    };
    let (trajectories, model_runs) = judge_runs(model, runs, cfg);
    let runs = runs
        .profiles
        .iter()
        .zip(&runs.ladders)
        .zip(model_runs)
        .map(|((p, ladder), model_run)| {
            let finest = ladder.last().cloned().unwrap_or_default();
            (p.clone(), finest, model_run)
        })
        .collect();
    let verdict = Verdict::combine([per_term.verdict, trajectories.verdict]);
    Ok(AgreementCheck {
        verdict,
        per_term,
        trajectories,
        runs,
    })
}

/// Why the agreement check could not run.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The engine plant could not be built or run.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A trim could not be found.
    #[error(transparent)]
    Trim(#[from] crate::control::trim::TrimError),
    /// An input profile could not be designed.
    #[error(transparent)]
    Profile(#[from] profiles::ProfileError),
    /// An engine run of a profile failed.
    #[error(transparent)]
    Agreement(#[from] AgreementError),
}

#[cfg(test)]
mod tests {
    use super::*;

    const DTS: [f64; 3] = [4e-3, 2e-3, 1e-3];

    /// A synthetic trajectory: every channel follows `f(t)`, sampled at 101 points over 1 s.
    fn trajectory(nx: usize, f: impl Fn(f64) -> f64) -> Trajectory {
        let time: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let states = time.iter().map(|t| vec![f(*t); nx]).collect();
        Trajectory { time, states }
    }

    fn layout() -> StateLayout {
        StateLayout::new(4, 1)
    }

    /// An engine that converges at first order (error 0.5·dt·t) onto the model's motion.
    fn converging_engine(nx: usize, offset: f64) -> Vec<Trajectory> {
        DTS.iter()
            .map(|dt| trajectory(nx, |t| t.sin() + offset + 0.5 * dt * t))
            .collect()
    }

    #[test]
    fn a_model_the_engine_converges_to_agrees() {
        let l = layout();
        let model = trajectory(l.nx(), f64::sin);
        let p = judge(
            "synthetic",
            &l,
            &DTS,
            &converging_engine(l.nx(), 0.0),
            &model,
        );
        assert_eq!(p.verdict, Verdict::Agree, "{:?}", p.channels[0]);
        assert!(p.inconclusive.is_none());
        let order = p.channels[0].engine_self_order.unwrap();
        assert!((order - 1.0).abs() < 1e-6, "self order {order}");
    }

    #[test]
    fn a_floor_the_engine_converges_past_is_a_mismatch() {
        // The engine converges on sin t + 0.01, the model says sin t: a 0.01 floor, 100×
        // the 1e-4 tolerance of every channel kind.
        let l = layout();
        let model = trajectory(l.nx(), f64::sin);
        let p = judge(
            "synthetic",
            &l,
            &DTS,
            &converging_engine(l.nx(), 0.01),
            &model,
        );
        assert_eq!(p.verdict, Verdict::Mismatch);
        assert!(p.inconclusive.is_none());
    }

    #[test]
    fn an_engine_ladder_that_does_not_converge_is_inconclusive_with_the_reason() {
        // Each step's engine run lands somewhere else by O(1) (as chaotic motion does):
        // successive differences do not shrink with dt, so nothing can be blamed on the model.
        let l = layout();
        let model = trajectory(l.nx(), f64::sin);
        let engine: Vec<Trajectory> = [0.3, -0.4, 0.35]
            .iter()
            .map(|a| trajectory(l.nx(), |t| t.sin() + a * t))
            .collect();
        let p = judge("synthetic", &l, &DTS, &engine, &model);
        assert_eq!(p.verdict, Verdict::Inconclusive);
        assert!(p.channels.iter().all(|c| c.verdict != Verdict::Mismatch));
        let reason = p.inconclusive.expect("a reason");
        assert!(reason.contains("do not converge"), "{reason}");
        assert!(reason.contains(&l.channel_name(0)), "{reason}");
    }

    #[test]
    fn verdicts_combine_worst_first() {
        use Verdict::*;
        assert_eq!(Verdict::combine([Agree, Agree]), Agree);
        assert_eq!(Verdict::combine([Agree, Inconclusive]), Inconclusive);
        assert_eq!(Verdict::combine([Inconclusive, Mismatch, Agree]), Mismatch);
    }
}
