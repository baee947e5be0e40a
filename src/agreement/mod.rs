//! Model agreement: does the analytic model describe the engine plant? Trajectory discrepancy
//! is separated from integration error by flying the same open-loop inputs on the engine at a
//! ladder of step sizes: a correct model leaves a discrepancy that shrinks at the engine's
//! order (1) and extrapolates to ~0 as dt → 0; a wrong model leaves a floor.

pub mod defects;
pub mod per_term;
pub mod profiles;

use crate::model::{Model, ModelError};
use crate::plant::{EnginePlant, PlantConfig, PlantError};
use crate::state::StateLayout;
use crate::vehicle::Vehicle;
use profiles::InputProfile;
use serde::Serialize;

/// Step sizes and sampling of the agreement check.
#[derive(Clone, Debug, PartialEq)]
pub struct LadderConfig {
    /// Engine steps (s), largest first, each half the previous.
    pub engine_steps: Vec<f64>,
    pub substeps: usize,
    /// RK4 step of the model (s): small enough that its error is negligible (O(dt⁴)).
    pub model_step: f64,
    /// Comparison grid (s); a multiple of every step.
    pub sample_period: f64,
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

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AgreementError {
    #[error("engine run '{profile}' at dt = {dt}: {source}")]
    Engine {
        profile: String,
        dt: f64,
        source: PlantError,
    },
    #[error("model run '{profile}': {source}")]
    Model { profile: String, source: ModelError },
    #[error("model run '{profile}' became non-finite at t = {time:.4} s")]
    ModelDiverged { profile: String, time: f64 },
}

/// States sampled on the comparison grid.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    pub time: Vec<f64>,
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
    let nu = model.layout().nu();
    let mut u = vec![0.0; nu];
    let mut k: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; nx]);
    let mut stage = vec![0.0; nx];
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
            // Classical RK4 on ẋ = f(x, F(t, x)).
            for (i, (c, h)) in [(0.0, 0.0), (0.5, 0.5), (0.5, 0.5), (1.0, 1.0)]
                .into_iter()
                .enumerate()
            {
                if i == 0 {
                    stage.copy_from_slice(&x);
                } else {
                    for j in 0..nx {
                        stage[j] = x[j] + h * dt * k[i - 1][j];
                    }
                }
                profile.inputs_at(t + c * dt, &stage, &mut u);
                model
                    .derivative(&stage, &u, &mut data, &mut k[i])
                    .map_err(fail)?;
            }
            for j in 0..nx {
                x[j] += dt / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
            }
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
    Agree,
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
    pub channel: String,
    pub unit: String,
    /// max_t |x_engine − x_model| at each engine step.
    pub discrepancy: Vec<f64>,
    /// Fitted convergence order (slope of log D against log dt); None below the noise floor.
    pub order: Option<f64>,
    /// Discrepancy extrapolated to dt → 0 (intercept of D = D₀ + C dt).
    pub extrapolated: f64,
    pub tolerance: f64,
    /// Fitted order of the engine's own successive differences max_t |x(dt_k) − x(dt_k+1)|
    /// (None below the noise floor): about one for a trajectory the engine resolves.
    pub engine_self_order: Option<f64>,
    pub verdict: Verdict,
}

/// One profile.
#[derive(Clone, Debug, Serialize)]
pub struct ProfileAgreement {
    pub profile: String,
    /// Why the model run could not be completed (a diverging or singular model), if it failed.
    pub failure: Option<String>,
    /// Why the profile is inconclusive, if it is.
    pub inconclusive: Option<String>,
    pub engine_steps: Vec<f64>,
    pub channels: Vec<ChannelAgreement>,
    pub verdict: Verdict,
}

/// The whole check.
#[derive(Clone, Debug, Serialize)]
pub struct AgreementReport {
    pub verdict: Verdict,
    pub model_step: f64,
    pub profiles: Vec<ProfileAgreement>,
    /// "profile/channel" of every channel that does not agree.
    pub mismatched_channels: Vec<String>,
}

/// Tolerances on the extrapolated discrepancy over a 5 s open-loop profile, per unit class.
///
/// Error sources left in D₀ for a correct model: the model's RK4 error (O(dt⁴), < 1e-10 at
/// 1e-4 s), rounding (< 1e-10), and what the quadratic extrapolation misses of D(dt): the
/// third-order term and the kinks of a maximum over time, measured at ≲ 1e-4 of the coarsest
/// discrepancy (≤ 2e-5 on every channel of the standard profiles). The tolerances sit above
/// that and far below what a 10 % parameter error produces (≥ 1e-3 in position over 5 s).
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

/// Intercept D₀ of the least-squares fit D = D₀ + C₁ dt + C₂ dt² (a line for two steps).
/// The quadratic term absorbs the curvature of a first-order sequence, so a correct model
/// extrapolates to ~0 while a wrong one keeps its floor D₀.
fn extrapolate(dts: &[f64], d: &[f64]) -> f64 {
    let terms = if dts.len() >= 3 { 3 } else { 2 };
    // Scale dt to O(1) for conditioning.
    let scale = dts.iter().copied().fold(0.0, f64::max);
    let a = nalgebra::DMatrix::from_fn(dts.len(), terms, |r, c| (dts[r] / scale).powi(c as i32));
    let b = nalgebra::DVector::from_column_slice(d);
    match a.clone().svd(true, true).solve(&b, 1e-12) {
        Ok(coef) => coef[0],
        Err(_) => f64::NAN,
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

/// Judges one profile: engine trajectories (one per step of `dts`) against the model's.
/// A channel that does not agree while the engine's own ladder does not converge is
/// inconclusive, not a mismatch: the comparison cannot tell model error from the engine's
/// unresolved motion.
pub fn judge(
    profile: &str,
    layout: &StateLayout,
    dts: &[f64],
    engine: &[Trajectory],
    model: &Trajectory,
) -> ProfileAgreement {
    let nx = layout.nx();
    let mut channels = Vec::with_capacity(nx);
    for i in 0..nx {
        let discrepancy: Vec<f64> = engine.iter().map(|e| max_difference(e, model, i)).collect();
        let tol = tolerance(layout, i);
        let excited = discrepancy.iter().all(|d| *d > NOISE_FLOOR);
        let order = excited.then(|| fitted_order(dts, &discrepancy));
        let extrapolated = if excited {
            extrapolate(dts, &discrepancy)
        } else {
            discrepancy.iter().copied().fold(0.0, f64::max)
        };
        // Agreement: the discrepancy converges at the engine's first order and extrapolates
        // below the tolerance. Order bounds 0.8–1.25 admit the curvature of a first-order
        // sequence and reject a floor (order → 0) or a faster-than-possible decay.
        // The order is only meaningful where the discrepancy is resolved, i.e. larger than
        // the tolerance at the coarsest step; below that the engine already matches within
        // tolerance and only D₀ is judged.
        let resolved = discrepancy.first().is_some_and(|d| *d > tol);
        let order_ok = !resolved || order.is_some_and(|p| (0.8..=1.25).contains(&p));
        let finite = discrepancy.iter().all(|d| d.is_finite());
        let engine_self_order = self_order(dts, engine, i);
        let verdict = if finite && order_ok && extrapolated.abs() < tol {
            Verdict::Agree
        } else if engine_self_order.is_some_and(|p| p < SELF_ORDER_MIN) {
            Verdict::Inconclusive
        } else {
            Verdict::Mismatch
        };
        channels.push(ChannelAgreement {
            channel: layout.channel_name(i),
            unit: layout.channel_unit(i).to_string(),
            discrepancy,
            order,
            extrapolated,
            tolerance: tol,
            engine_self_order,
            verdict,
        });
    }
    // The engine's own ladder not converging on any channel means the profile's motion is not
    // resolved at these steps: none of its disagreements can be blamed on the model.
    if channels
        .iter()
        .any(|c| c.engine_self_order.is_some_and(|p| p < SELF_ORDER_MIN))
    {
        for c in channels.iter_mut() {
            if c.verdict == Verdict::Mismatch {
                c.verdict = Verdict::Inconclusive;
            }
        }
    }
    let verdict = Verdict::combine(channels.iter().map(|c| c.verdict));
    let inconclusive = (verdict == Verdict::Inconclusive).then(|| {
        let worst = channels
            .iter()
            .filter(|c| c.engine_self_order.is_some_and(|p| p < SELF_ORDER_MIN))
            .map(|c| {
                format!(
                    "{} (order {:.2})",
                    c.channel,
                    c.engine_self_order.unwrap_or(0.0)
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        format!(
            "the engine's own trajectories do not converge with its step on {worst}: the \
             profile's motion is too sensitive to compare at these steps"
        )
    });
    ProfileAgreement {
        profile: profile.to_string(),
        failure: None,
        inconclusive,
        engine_steps: dts.to_vec(),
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

/// Judges `model` against precomputed engine runs.
pub fn judge_model(
    model: &Model,
    profiles: &[InputProfile],
    ladder: &[Vec<Trajectory>],
    cfg: &LadderConfig,
) -> Result<AgreementReport, AgreementError> {
    let layout = model.layout();
    let mut results = Vec::new();
    for (p, engine) in profiles.iter().zip(ladder) {
        match simulate_model(model, p, cfg) {
            Ok(m) => results.push(judge(&p.name, &layout, &cfg.engine_steps, engine, &m)),
            // A model that cannot even be integrated along the engine's inputs (it diverges
            // or reaches a singular mass matrix) does not describe the engine.
            Err(e) => results.push(failed_profile(
                &p.name,
                &layout,
                &cfg.engine_steps,
                e.to_string(),
            )),
        }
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
    Ok(AgreementReport {
        verdict: Verdict::combine(results.iter().map(|p| p.verdict)),
        model_step: cfg.model_step,
        profiles: results,
        mismatched_channels,
    })
}

/// Per-term results.
#[derive(Clone, Debug, Serialize)]
pub struct PerTermAgreement {
    /// max ‖B_model − Gᵀ M G‖ / ‖B‖ over the sampled states
    pub mass_matrix_max_relative: f64,
    pub mass_matrix_tolerance: f64,
    pub mass_matrix_states: usize,
    /// max |ξ̈_model − ξ̈_engine|∞ / max(1, |ξ̈|∞) over the sampled states and inputs
    pub acceleration_max_relative: f64,
    pub acceleration_tolerance: f64,
    pub acceleration_states: usize,
    pub verdict: Verdict,
}

/// Everything `muav-validate agree` reports, plus the runs for recording.
#[derive(Clone, Debug, Serialize)]
pub struct AgreementCheck {
    /// "agree" only if the per-term checks and every trajectory channel agree.
    pub verdict: Verdict,
    pub per_term: PerTermAgreement,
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
    let reference = Model::new(vehicle, cfg.gravity);
    let profiles = profiles::standard_profiles(vehicle, &reference)?;
    let ladder = engine_ladder(vehicle, &profiles, cfg)?;
    let trajectories = judge_model(model, &profiles, &ladder, cfg)?;
    let mut runs = Vec::new();
    for (p, engine) in profiles.into_iter().zip(ladder) {
        let model_run = simulate_model(model, &p, cfg).unwrap_or_default();
        let finest = engine.into_iter().last().unwrap_or_default();
        runs.push((p, finest, model_run));
    }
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
    #[error(transparent)]
    Plant(#[from] PlantError),
    #[error(transparent)]
    Trim(#[from] crate::control::trim::TrimError),
    #[error(transparent)]
    Profile(#[from] profiles::ProfileError),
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
        StateLayout::new(1)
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
