//! Diagnosis: not only whether the model describes the engine plant, but what in it is wrong.
//!
//! 1. **Flights** ([`excitation`]): the engine plant is flown through identification profiles
//!    designed on the model's parameters, and (x, F, ξ̈) recorded at every sample, ξ̈ from the
//!    engine at the recorded state.
//! 2. **Equations** ([`equations`]): the model's own terms against the rigid-body terms of its
//!    parameters; a departure is "not a parameter error" and names the term.
//! 3. **Identifiability** ([`fit`]): the regressor of the model's geometry stacked over the
//!    samples; its rank (the number of base parameters), condition number, which standard
//!    parameters are identifiable alone (with estimate and standard error), which only in
//!    combination, which the flights do not excite.
//! 4. **Structure** ([`hypotheses`]): each geometric correction refitted with every
//!    identifiable parameter; one that lowers the full fit's residual tenfold is named.
//! 5. **Parameters** ([`search`]): the few URDF parameters whose correction explains the
//!    residual, each with the model's value, the identified one and its σ.
//!
//! The corrected vehicle ([`Diagnosis::corrected`]) carries every finding;
//! `vehicle::write_corrected_urdf` writes it into the model's URDF.

pub mod equations;
pub mod excitation;
pub mod fit;
pub mod hypotheses;
pub mod parameters;
pub mod search;

use crate::model::regressor::{Regressor, BODY_PARAMETERS};
use crate::model::Model;
use crate::sensor::pose::{paper_measurement_noise, pose_channels};
use crate::vehicle::state::StateLayout;
use crate::vehicle::{Spin, Vehicle};
use equations::EquationCheck;
use excitation::{Flight, Sample};
use hypotheses::{stack_for, Hypothesis, Tested};
use nalgebra::Vector3;
use parameters::{describe, physical_of, standard_name, Quantity};
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::Serialize;

/// The recorded identification data.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// The flights as flown.
    pub flights: Vec<Flight>,
    /// Every sample of every flight.
    pub samples: Vec<Sample>,
    /// What noise the recorded states carry, if any.
    pub noise: Option<String>,
    /// How the flights' design departed from the model, if it had to.
    pub design_note: Option<String>,
}

/// Flies the identification flights of `model_vehicle`'s design on `plant_vehicle`'s engine.
pub fn record(
    plant_vehicle: &Vehicle,
    model_vehicle: &Vehicle,
    gravity: f64,
) -> Result<Recorded, excitation::ExcitationError> {
    let design = Model::new(model_vehicle, gravity);
    let (flown, design_note) = match excitation::identification_flights(
        plant_vehicle,
        &design,
        model_vehicle,
    ) {
        Ok(f) => (f, None),
        // A model that cannot trim (a swapped spin leaves three rotors reacting one way)
        // still describes the vehicle's mass and geometry: the flights are designed on it
        // with its rotors' spins alternated around the base (by azimuth), which balances
        // the yaw; on the plant the feedback holds what the design got wrong.
        Err(excitation::ExcitationError::Profile { source, .. }) => {
            let mut free = model_vehicle.clone();
            let mut order: Vec<usize> = (0..free.rotors.len()).collect();
            let azimuth = |i: usize| free.rotors[i].position.y.atan2(free.rotors[i].position.x);
            order.sort_by(|&a, &b| azimuth(a).total_cmp(&azimuth(b)));
            for (k, &i) in order.iter().enumerate() {
                free.rotors[i].spin = if k % 2 == 0 { Spin::Ccw } else { Spin::Cw };
            }
            let flights = excitation::identification_flights(
                plant_vehicle,
                &Model::new(&free, gravity),
                &free,
            )?;
            let note = format!(
                    "the model cannot trim ({source}): the flights were designed on it with its rotors' spins alternated around the base"
                );
            (flights, Some(note))
        }
        Err(e) => return Err(e),
    };
    let mut flights = Vec::new();
    let mut samples = Vec::new();
    for (f, s) in flown {
        flights.push(f);
        samples.extend(s);
    }
    Ok(Recorded {
        flights,
        samples,
        noise: None,
        design_note,
    })
}

impl Recorded {
    /// The same data with the pose sensor's noise (the paper's R: 1e-3 m² and rad² on X, Y,
    /// Z and ψ, 1e-4 rad² on each joint angle) added to those channels of every recorded
    /// state, seeded. Roll, pitch, the rates, the accelerations and the inputs stay exact.
    pub fn with_pose_noise(mut self, seed: u64) -> Self {
        let Some(first) = self.samples.first() else {
            return self;
        };
        let layout = StateLayout::from_nq(first.accelerations.len());
        let channels = pose_channels(&layout);
        let variance = paper_measurement_noise(&layout);
        let mut rng = StdRng::seed_from_u64(seed);
        let normals: Vec<Normal<f64>> = variance
            .iter()
            .map(|v| Normal::new(0.0, v.sqrt()).unwrap_or(Normal::new(0.0, 0.0).expect("zero")))
            .collect();
        for s in &mut self.samples {
            for (&i, n) in channels.iter().zip(&normals) {
                s.state[i] += n.sample(&mut rng);
            }
        }
        self.noise = Some(format!(
            "the pose sensor's noise (seed {seed}) on X, Y, Z, ψ (σ {:.3} m, rad) and the joint angles (σ {:.3} rad); roll, pitch, rates, accelerations and inputs exact",
            variance[0].sqrt(),
            variance.last().copied().unwrap_or(0.0).sqrt()
        ));
        self
    }
}

/// One standard parameter's identifiability.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StandardEstimate {
    /// Body or rotor, and the parameter.
    pub name: String,
    /// Its SI unit.
    pub unit: String,
    /// The model's value.
    pub model: f64,
    /// The identified value and its standard error, when identifiable alone.
    pub estimate: Option<f64>,
    /// Standard error.
    pub sigma: Option<f64>,
    /// `identifiable`, `in combination` or `not excited`.
    pub status: String,
}

/// The identifiability report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identifiability {
    /// Standard parameters (ten per body, one per rotor).
    pub parameters: usize,
    /// The stacked regressor's rank: the number of base parameters.
    pub rank: usize,
    /// Of the column-scaled regressor, over the identifiable subspace.
    pub condition_number: f64,
    /// Per standard parameter.
    pub standard: Vec<StandardEstimate>,
    /// The base parameters, each as its lead parameter plus what it absorbs.
    pub base_parameters: Vec<String>,
}

/// A parameter found wrong.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterFinding {
    /// The body or rotor.
    pub owner: String,
    /// The parameter.
    pub quantity: Quantity,
    /// Its SI unit.
    pub unit: String,
    /// The model's value.
    pub model: f64,
    /// The identified value.
    pub identified: f64,
    /// Its standard error.
    pub sigma: f64,
    /// Parameters the data cannot tell from this one (refitted jointly, neither is
    /// significant): the finding is ambiguous between them.
    pub rivals: Vec<String>,
}

impl ParameterFinding {
    /// The finding as one line: "link_2: mass 0.2 → 0.21 kg (+5.00 % ± 2.3e-11 %)"; a centre
    /// of mass (and any parameter the model states as zero) by its difference instead.
    pub fn line(&self) -> String {
        let (label, unit) = (self.quantity.label(), &self.unit);
        let change = self.identified - self.model;
        let relative = !matches!(
            self.quantity,
            Quantity::ComX | Quantity::ComY | Quantity::ComZ
        ) && self.model != 0.0;
        let delta = if relative {
            let scale = 100.0 / self.model.abs();
            format!("{:+.2} % ± {:.2e} %", change * scale, self.sigma * scale)
        } else if unit == "m" {
            format!("{:+.3} mm ± {:.2e} mm", 1e3 * change, 1e3 * self.sigma)
        } else {
            format!("{change:+.4e} ± {:.2e} {unit}", self.sigma)
        };
        let mut s = format!(
            "{}: {label} {} → {} {unit} ({delta})",
            self.owner,
            Sig(self.model),
            Sig(self.identified)
        );
        if !self.rivals.is_empty() {
            s += &format!("; as well explained by {}", self.rivals.join(", "));
        }
        s
    }
}

/// A number with six significant digits, as a report prints it.
struct Sig(f64);

impl std::fmt::Display for Sig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
            let digits = if v == 0.0 {
                0
            } else {
                (5 - v.abs().log10().floor() as i32).max(0) as usize
            };
            write!(f, "{v:.digits$}")
        } else {
            write!(f, "{v:.5e}")
        }
    }
}

/// A structural finding: a geometric correction, or a rotor's spin sense.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StructuralFinding {
    /// What is wrong, in words.
    pub finding: String,
    /// The geometric hypothesis (none for a spin sense, which the parameter fit finds).
    pub hypothesis: Option<Tested>,
    /// The residual RMS before and after the correction.
    pub rms_before: f64,
    /// After.
    pub rms_after: f64,
}

/// The verdict of a diagnosis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DiagnosisVerdict {
    /// Nothing found: the model's residual is the full fit's.
    NoFinding,
    /// Findings that explain the residual (to twice the full fit's RMS, or the engine's
    /// resolution).
    Explained,
    /// A residual remains that the findings do not explain.
    Unexplained,
}

/// The diagnosis of a model against the engine plant.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    /// The flights.
    pub flights: Vec<Flight>,
    /// Samples used.
    pub samples: usize,
    /// What the recorded states' noise is.
    pub noise: Option<String>,
    /// How the flights' design departed from the model, if it had to.
    pub design_note: Option<String>,
    /// The equation check.
    pub equations: EquationCheck,
    /// Identifiability of the model's parameters from these flights.
    pub identifiability: Identifiability,
    /// The residual RMS of the model's parameters (rigid-body equations) and of the full fit,
    /// as fractions of the equations' scale.
    pub rms_model: f64,
    /// After the full fit of every identifiable parameter on the model's geometry.
    pub rms_full_fit: f64,
    /// Every structural hypothesis tested, with its residual.
    pub hypotheses: Vec<Tested>,
    /// Structural findings.
    pub structural: Vec<StructuralFinding>,
    /// Parameter findings.
    pub parameters: Vec<ParameterFinding>,
    /// The residual after every correction, and the full fit's on the corrected geometry.
    pub rms_corrected: f64,
    /// The full fit's on the corrected geometry.
    pub rms_corrected_full_fit: f64,
    /// The verdict.
    pub verdict: DiagnosisVerdict,
    /// The model's vehicle with every correction applied.
    #[serde(skip)]
    pub corrected: Vehicle,
}

/// A structural hypothesis is named when it lowers the full fit's residual RMS this many
/// times (a correct geometry cannot be improved on by any other, a wrong one is far above).
pub const STRUCTURAL_GAIN: f64 = 10.0;
/// The findings explain the residual when it is within this factor of the full fit's RMS.
pub const EXPLAINED_FACTOR: f64 = 2.0;

/// The residual RMS the engine's accelerations resolve (their Richardson extrapolation is good
/// to ~1e-9 relative, `agreement::per_term`): below it every residual is alike.
pub const ENGINE_RESOLUTION: f64 = 1e-9;

/// Why a diagnosis could not run.
#[derive(Debug, thiserror::Error)]
pub enum DiagnosisError {
    /// The flights failed.
    #[error(transparent)]
    Flights(#[from] excitation::ExcitationError),
    /// The model and its vehicle do not match the plant.
    #[error("the model vehicle has {model} arm joints, the plant {plant}")]
    Joints {
        /// The model's.
        model: usize,
        /// The plant's.
        plant: usize,
    },
    /// No flight stayed within its bounds.
    #[error("no identification flight stayed within its bounds at any level: {0}")]
    NoSamples(String),
}

/// Diagnoses `model` (which claims to describe `model_vehicle`) against `plant_vehicle`'s
/// engine: flies, then [`diagnose_recorded`].
pub fn diagnose(
    plant_vehicle: &Vehicle,
    model: &Model,
    model_vehicle: &Vehicle,
    pose_noise_seed: Option<u64>,
) -> Result<Diagnosis, DiagnosisError> {
    if plant_vehicle.n_joints() != model_vehicle.n_joints() {
        return Err(DiagnosisError::Joints {
            model: model_vehicle.n_joints(),
            plant: plant_vehicle.n_joints(),
        });
    }
    let mut recorded = record(plant_vehicle, model_vehicle, model.gravity())?;
    if let Some(seed) = pose_noise_seed {
        recorded = recorded.with_pose_noise(seed);
    }
    diagnose_recorded(&recorded, model, model_vehicle)
}

/// The diagnosis of `model` (of `model_vehicle`) from recorded flights.
pub fn diagnose_recorded(
    recorded: &Recorded,
    model: &Model,
    model_vehicle: &Vehicle,
) -> Result<Diagnosis, DiagnosisError> {
    let samples = &recorded.samples;
    if samples.is_empty() {
        let why: Vec<String> = recorded
            .flights
            .iter()
            .flat_map(|f| f.refused.clone())
            .collect();
        return Err(DiagnosisError::NoSamples(why.join("; ")));
    }
    let gravity = model.gravity();
    let nq = model.layout().nq();
    let pi_model = Regressor::parameters_of(model_vehicle);
    let (a, b) = fit::stack_rows(&Regressor::new(model_vehicle, gravity), samples);
    let scales = fit::coordinate_scales(&a, &b, &pi_model, nq);
    let stack = fit::Stack::weighted(a, b, &scales);
    let equations =
        equations::check_equations(model, &Model::new(model_vehicle, gravity), samples, &scales);
    let full = fit::full_fit(&stack, &pi_model);
    let identifiability = identifiability(&stack, &full, model_vehicle, &pi_model);
    let (hypotheses, structural, geometry) = structure(
        model_vehicle,
        samples,
        &scales,
        gravity,
        &pi_model,
        full.rms,
    );
    let corrected_stack = if structural.is_empty() {
        stack.clone()
    } else {
        stack_for(&geometry, samples, &scales, gravity)
    };
    let corrected_full = if structural.is_empty() {
        full.rms
    } else {
        fit::full_fit(&corrected_stack, &pi_model).rms
    };
    let found = search::search(&corrected_stack, &geometry, corrected_full);
    let (mut structural, parameters) = (structural, parameter_findings(&geometry, &found));
    structural.extend(spin_findings(&geometry, &found));
    let corrected = parameters::apply(&geometry, &found.estimate);
    let rms_corrected = found.rms_after;
    let nothing = structural.is_empty() && parameters.is_empty();
    let verdict = if rms_corrected > EXPLAINED_FACTOR * corrected_full + ENGINE_RESOLUTION {
        DiagnosisVerdict::Unexplained
    } else if nothing && equations.defective().is_empty() {
        DiagnosisVerdict::NoFinding
    } else {
        DiagnosisVerdict::Explained
    };
    Ok(Diagnosis {
        flights: recorded.flights.clone(),
        samples: samples.len(),
        noise: recorded.noise.clone(),
        design_note: recorded.design_note.clone(),
        equations,
        identifiability,
        rms_model: stack.rms(&pi_model),
        rms_full_fit: full.rms,
        hypotheses,
        structural,
        parameters,
        rms_corrected,
        rms_corrected_full_fit: corrected_full,
        verdict,
        corrected,
    })
}

/// The identifiability report from the full fit.
fn identifiability(
    stack: &fit::Stack,
    full: &fit::FullFit,
    vehicle: &Vehicle,
    pi_model: &[f64],
) -> Identifiability {
    let standard = (0..pi_model.len())
        .map(|i| {
            let (name, unit) = standard_name(vehicle, i);
            let alone = full.individually_identifiable[i];
            StandardEstimate {
                name,
                unit: unit.into(),
                model: pi_model[i],
                estimate: alone.then_some(full.estimate[i]),
                sigma: alone.then_some(full.covariance[(i, i)].max(0.0).sqrt()),
                status: if alone {
                    "identifiable"
                } else if full.excited[i] {
                    "in combination"
                } else {
                    "not excited"
                }
                .into(),
            }
        })
        .collect();
    let base_parameters = fit::base_parameters(stack, full.rank, &full.column_scale, &full.excited)
        .iter()
        .map(|p| {
            let mut s = standard_name(vehicle, p.lead).0;
            for (dep, coef) in &p.absorbs {
                s += &format!(
                    " {} {:.4e} × [{}]",
                    if *coef < 0.0 { "−" } else { "+" },
                    coef.abs(),
                    standard_name(vehicle, *dep).0
                );
            }
            s
        })
        .collect();
    Identifiability {
        parameters: pi_model.len(),
        rank: full.rank,
        condition_number: full.condition_number,
        standard,
        base_parameters,
    }
}

/// Tests every structural hypothesis (in parallel), names the best when it lowers the full
/// fit's residual [`STRUCTURAL_GAIN`] times; returns the tested, the findings and the
/// corrected geometry.
fn structure(
    vehicle: &Vehicle,
    samples: &[Sample],
    scales: &[f64],
    gravity: f64,
    prior: &[f64],
    rms_full: f64,
) -> (Vec<Tested>, Vec<StructuralFinding>, Vehicle) {
    use rayon::prelude::*;
    let tested: Vec<Tested> = Hypothesis::all(vehicle)
        .into_par_iter()
        .map(|h| hypotheses::test(h, vehicle, samples, scales, gravity, prior))
        .collect();
    let best = tested
        .iter()
        .filter(|t| t.rms.is_finite())
        .min_by(|a, b| a.rms.total_cmp(&b.rms));
    match best {
        Some(t) if t.rms * STRUCTURAL_GAIN < rms_full => {
            let offset = t.offset_vector();
            let geometry = t
                .hypothesis
                .apply(vehicle, &offset.unwrap_or_else(Vector3::zeros));
            let finding = StructuralFinding {
                finding: t.hypothesis.describe(vehicle, t.offset.as_ref()),
                hypothesis: Some(t.clone()),
                rms_before: rms_full,
                rms_after: t.rms,
            };
            (tested, vec![finding], geometry)
        }
        _ => (tested, Vec::new(), vehicle.clone()),
    }
}

/// The search's parameter findings, spin signs excluded (see [`spin_findings`]).
fn parameter_findings(vehicle: &Vehicle, found: &search::Search) -> Vec<ParameterFinding> {
    let p0 = physical_of(vehicle);
    found
        .chosen
        .iter()
        .enumerate()
        .filter_map(|(k, &i)| {
            let (owner, quantity) = describe(vehicle, i);
            let (model, identified) = (p0[i], found.estimate[i]);
            let flipped = quantity == Quantity::ReactionCoefficient && model * identified < 0.0;
            // A rotor's coefficient reads as its magnitude c; a sign change is its spin.
            let (model, identified) = if quantity == Quantity::ReactionCoefficient {
                (model.abs(), identified.abs())
            } else {
                (model, identified)
            };
            let material = (identified - model).abs() > parameters::floor(vehicle, i);
            (!flipped || material).then(|| ParameterFinding {
                owner,
                quantity,
                unit: quantity.unit().into(),
                model,
                identified,
                sigma: found.sigma[k],
                rivals: found.rivals[k]
                    .iter()
                    .map(|&r| {
                        let (o, q) = describe(vehicle, r);
                        format!("{o}: {}", q.label())
                    })
                    .collect(),
            })
        })
        .collect()
}

/// A rotor whose identified σ c has the opposite sign to the model's: its spin is swapped.
fn spin_findings(vehicle: &Vehicle, found: &search::Search) -> Vec<StructuralFinding> {
    let p0 = physical_of(vehicle);
    let nb = vehicle.bodies.len();
    found
        .chosen
        .iter()
        .enumerate()
        .filter(|(_, &i)| i >= BODY_PARAMETERS * nb && p0[i] * found.estimate[i] < 0.0)
        .map(|(k, &i)| {
            let rotor = &vehicle.rotors[i - BODY_PARAMETERS * nb];
            let plant = if rotor.spin == Spin::Ccw { "cw" } else { "ccw" };
            StructuralFinding {
                finding: format!(
                    "rotor '{}': spin is {plant}, not {} (identified σ c = {:+.4e} ± {:.1e} m, the model's {:+.4e} m)",
                    rotor.name,
                    if rotor.spin == Spin::Ccw { "ccw" } else { "cw" },
                    found.estimate[i],
                    found.sigma[k],
                    p0[i]
                ),
                hypothesis: None,
                rms_before: found.rms_before,
                rms_after: found.rms_after,
            }
        })
        .collect()
}
