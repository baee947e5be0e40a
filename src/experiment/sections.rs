//! One function per section of an experiment file: raw TOML values in, validated SI values
//! out, every error naming its key. [`super::parse_experiment_for`] strings them together.

use super::raw::{
    PathKind, RawController, RawCriteria, RawDisturbance, RawExperiment, RawInitial, RawPath,
    RawReference, RawSimulation,
};
use super::{default_weights as dw, ControllerSpec, Criteria, Ctx, ExperimentError};
use crate::control::lqr::{integrated_outputs, ControllerKind, DesignDomain, LqrWeights};
use crate::control::reference::{Interpolation, ReferencePose, ReferenceSchedule, Waypoint};
use crate::control::trajectory::{Curve, ParametricPath, TrajectoryError};
use crate::plant::actuated::Disturbance;
use crate::plant::PlantConfig;
use crate::vehicle::state::StateLayout;
use crate::vehicle::{load_urdf, Vehicle, STANDARD_GRAVITY};
use std::path::{Path, PathBuf};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Whether two paths name the same file (compared canonically; unequal when either cannot be
/// resolved).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The model vehicle and the plant vehicle. Without `given`, the ones the `[vehicle]` section
/// names. With `given` (the vehicle of `--urdf`), that vehicle for both, unless the section
/// names the same file (then exactly as written, `plant_urdf` included); an experiment
/// written for another joint count, or whose plant is a variant of another vehicle, does not
/// fit it.
pub(super) fn vehicles(
    ctx: &Ctx,
    raw: &RawExperiment,
    given: Option<&Vehicle>,
) -> Result<(Vehicle, Vehicle, bool), ExperimentError> {
    let dir = ctx.path.parent().unwrap_or(Path::new("."));
    let resolve = |p: &str| -> PathBuf {
        if Path::new(p).is_absolute() {
            PathBuf::from(p)
        } else {
            dir.join(p)
        }
    };
    let vehicle_err = |source| ExperimentError::Vehicle {
        path: ctx.path.to_path_buf(),
        source,
    };
    let does_not_fit = |v: &Vehicle, reason: String| ExperimentError::DoesNotFit {
        path: ctx.path.to_path_buf(),
        vehicle: format!("{} ({})", v.name, v.source.display()),
        reason,
        needs_capability: false,
    };
    let written = resolve(&raw.vehicle.urdf);
    let model_vehicle = match given {
        Some(v) if !same_file(&written, &v.source) => {
            if let Some(p) = &raw.vehicle.plant_urdf {
                return Err(does_not_fit(
                    v,
                    format!(
                        "its plant (vehicle.plant_urdf = \"{p}\") is a variant of \"{}\", not of this vehicle",
                        raw.vehicle.urdf
                    ),
                ));
            }
            // What the experiment needs of the vehicle's actuation comes first: a vehicle
            // without it is skipped for a capability, not for its geometry, and so does not
            // call for the set generated for the geometry.
            if raw.vehicle.full_actuation == Some(true) {
                let rank = crate::vehicle::allocation::rank(&v.allocation_matrix());
                if rank < 6 {
                    return Err(ExperimentError::DoesNotFit {
                        path: ctx.path.to_path_buf(),
                        vehicle: format!("{} ({})", v.name, v.source.display()),
                        reason: format!(
                            "written for a fully actuated vehicle (vehicle.full_actuation: allocation rank 6), this one's allocation has rank {rank}"
                        ),
                        needs_capability: true,
                    });
                }
            }
            // A rotor failure written for a vehicle that survives it flies only on another
            // that does (inspect's single-failure verdict), as the written vehicle would.
            for f in raw
                .plant
                .iter()
                .flat_map(|p| p.rotor_failure.iter().flatten())
            {
                let actuation =
                    crate::vehicle::allocation::Actuation::of(v, crate::vehicle::STANDARD_GRAVITY);
                let verdict = actuation
                    .single_failure
                    .iter()
                    .find(|(name, _)| *name == f.rotor)
                    .map(|(_, m)| m.as_ref().is_some_and(|m| m.controllable()));
                if verdict != Some(true) {
                    return Err(ExperimentError::DoesNotFit {
                        path: ctx.path.to_path_buf(),
                        vehicle: format!("{} ({})", v.name, v.source.display()),
                        reason: format!(
                            "written for a vehicle that stays controllable with {} stopped, which this one {}",
                            f.rotor,
                            if verdict.is_none() { "does not have" } else { "does not (see inspect)" }
                        ),
                        needs_capability: true,
                    });
                }
            }
            let written_slides = raw.initial.joints_m.as_ref().map_or(0, Vec::len);
            let slides = v.layout().prismatic.count_ones() as usize;
            if written_slides != slides
                && raw.initial.joints_deg.len() + written_slides == v.n_joints()
            {
                return Err(does_not_fit(
                    v,
                    format!(
                        "written for an arm with {written_slides} prismatic joints (initial.joints_m), the vehicle's has {slides}"
                    ),
                ));
            }
            let written_joints = raw.initial.joints_deg.len() + written_slides;
            if written_joints != v.n_joints() {
                return Err(does_not_fit(
                    v,
                    format!(
                        "written for {written_joints} arm joints (initial.joints_deg), the vehicle has {}",
                        v.n_joints()
                    ),
                ));
            }
            return Ok((v.clone(), v.clone(), true));
        }
        Some(v) => v.clone(),
        None => load_urdf(&written).map_err(vehicle_err)?,
    };
    let plant_vehicle = match &raw.vehicle.plant_urdf {
        Some(p) => {
            let v = load_urdf(&resolve(p)).map_err(vehicle_err)?;
            if v.n_joints() != model_vehicle.n_joints() {
                return Err(ctx.invalid(
                    "vehicle.plant_urdf",
                    format!(
                        "has {} arm joints, the model vehicle {}",
                        v.n_joints(),
                        model_vehicle.n_joints()
                    ),
                ));
            }
            v
        }
        None => model_vehicle.clone(),
    };
    Ok((model_vehicle, plant_vehicle, false))
}

/// `[initial]`: the initial state x(0) (SI, rad), rates zero unless given.
pub(super) fn initial_state(
    ctx: &Ctx,
    i: &RawInitial,
    layout: &StateLayout,
) -> Result<Vec<f64>, ExperimentError> {
    let n = layout.n_joints;
    let slides = layout.prismatic.count_ones() as usize;
    let mut x0 = vec![0.0; layout.nx()];
    let zeros = vec![0.0; n];
    let parts: [(std::ops::Range<usize>, Vec<f64>); 6] = [
        (
            layout.position(),
            ctx.vec3("initial.position", &i.position)?.to_vec(),
        ),
        (
            layout.attitude(),
            ctx.vec3("initial.attitude_deg", &i.attitude_deg)?
                .map(|v| v * DEG)
                .to_vec(),
        ),
        (
            layout.joints(),
            ctx.joint_values(
                ("initial.joints_deg", &i.joints_deg),
                ("initial.joints_m", i.joints_m.as_deref()),
                None,
                layout.prismatic,
                n,
                DEG,
            )?,
        ),
        (
            layout.linear_velocity(),
            ctx.vec3(
                "initial.velocity",
                i.velocity.as_deref().unwrap_or(&[0.0; 3]),
            )?
            .to_vec(),
        ),
        (
            layout.attitude_rate(),
            ctx.vec3(
                "initial.attitude_rate_deg",
                i.attitude_rate_deg.as_deref().unwrap_or(&[0.0; 3]),
            )?
            .map(|v| v * DEG)
            .to_vec(),
        ),
        (
            layout.joint_rates(),
            match (&i.joint_rates_deg, &i.joint_rates_m) {
                (None, None) => zeros,
                (deg, m) => ctx.joint_values(
                    (
                        "initial.joint_rates_deg",
                        deg.as_deref().unwrap_or(&vec![0.0; n - slides]),
                    ),
                    ("initial.joint_rates_m", m.as_deref()),
                    Some(0.0),
                    layout.prismatic,
                    n,
                    DEG,
                )?,
            },
        ),
    ];
    for (range, values) in parts {
        x0[range].copy_from_slice(&values);
    }
    if layout.tilt().iter().any(|i| x0[*i].abs() >= 80.0 * DEG) {
        return Err(ctx.invalid("initial.attitude_deg", "roll and pitch must be within ±80°"));
    }
    Ok(x0)
}

/// `[simulation]` validated.
pub(super) struct Simulation {
    /// s
    pub duration: f64,
    pub plant: PlantConfig,
    /// s
    pub control_dt: f64,
}

/// `[simulation]`: run length, engine step and substeps, control rate (a whole number of
/// engine steps), gravity.
pub(super) fn simulation(ctx: &Ctx, s: &RawSimulation) -> Result<Simulation, ExperimentError> {
    let duration = ctx.positive("simulation.duration", s.duration)?;
    if duration > 3600.0 {
        return Err(ctx.invalid(
            "simulation.duration",
            format!("{duration} s is longer than an hour"),
        ));
    }
    let engine_dt = ctx.positive("simulation.engine_dt", s.engine_dt.unwrap_or(1e-3))?;
    if engine_dt > 0.01 {
        return Err(ctx.invalid(
            "simulation.engine_dt",
            format!("{engine_dt} s: the engine step must be at most 0.01 s"),
        ));
    }
    let substeps = s.substeps.unwrap_or(1);
    if !(1..=100).contains(&substeps) {
        return Err(ctx.invalid(
            "simulation.substeps",
            format!("{substeps} must be between 1 and 100"),
        ));
    }
    let control_rate = ctx.positive("simulation.control_rate", s.control_rate.unwrap_or(100.0))?;
    let control_dt = 1.0 / control_rate;
    let ratio = control_dt / engine_dt;
    if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio {
        return Err(ctx.invalid(
            "simulation.control_rate",
            format!("the control period {control_dt} s must be a whole number of engine steps of {engine_dt} s"),
        ));
    }
    let gravity = ctx.positive("simulation.gravity", s.gravity.unwrap_or(STANDARD_GRAVITY))?;
    Ok(Simulation {
        duration,
        plant: PlantConfig {
            dt: engine_dt,
            substeps,
            gravity,
        },
        control_dt,
    })
}

/// `[reference]`: one pose, or waypoints at increasing times within the run.
pub(super) fn reference(
    ctx: &Ctx,
    r: &RawReference,
    layout: &StateLayout,
    duration: f64,
) -> Result<ReferenceSchedule, ExperimentError> {
    let n = layout.n_joints;
    let slides = layout.prismatic.count_ones() as usize;
    let pose = |key: &str,
                p: &[f64],
                yaw: f64,
                joints: &[f64],
                joints_m: (Option<&[f64]>, Option<f64>)|
     -> Result<ReferencePose, ExperimentError> {
        Ok(ReferencePose {
            position: ctx.vec3(&format!("{key}.position"), p)?,
            yaw: ctx.finite(&format!("{key}.yaw_deg"), yaw)? * DEG,
            joints: ctx.joint_values(
                (&format!("{key}.joints_deg"), joints),
                (&format!("{key}.joints_m"), joints_m.0),
                joints_m.1,
                layout.prismatic,
                n,
                DEG,
            )?,
        })
    };
    let path = r.path.as_ref().map(|p| path(ctx, p)).transpose()?;
    if let Some(path) = &path {
        if r.position.is_some() || r.waypoint.is_some() || r.interpolation.is_some() {
            return Err(ctx.invalid(
                "reference.path",
                "a path gives the base's position: leave out reference.position, \
                 [[reference.waypoint]] and reference.interpolation (yaw_deg and joints_deg hold)",
            ));
        }
        let start = path.position_jets(0.0).map(|j| j[0]);
        let pose = pose(
            "reference",
            &start,
            r.yaw_deg.unwrap_or(0.0),
            r.joints_deg.as_deref().unwrap_or(&vec![0.0; n - slides]),
            (r.joints_m.as_deref(), Some(0.0)),
        )?;
        let mut schedule = ReferenceSchedule::constant(pose);
        schedule.path = Some(path.clone());
        return Ok(schedule);
    }
    let waypoints = match (&r.position, &r.waypoint) {
        (Some(p), None) => vec![Waypoint {
            time: 0.0,
            pose: pose(
                "reference",
                p,
                r.yaw_deg.unwrap_or(0.0),
                r.joints_deg.as_deref().unwrap_or(&vec![0.0; n - slides]),
                (r.joints_m.as_deref(), Some(0.0)),
            )?,
        }],
        (None, Some(list)) if !list.is_empty() => {
            let mut out: Vec<Waypoint> = Vec::new();
            for (k, w) in list.iter().enumerate() {
                let key = format!("reference.waypoint[{k}]");
                let time = ctx.finite(&format!("{key}.time"), w.time)?;
                if k == 0 && time != 0.0 {
                    return Err(ctx.invalid(
                        &format!("{key}.time"),
                        "the first waypoint must be at time 0",
                    ));
                }
                if let Some(prev) = out.last().map(|p| p.time) {
                    if time <= prev {
                        return Err(ctx.invalid(
                            &format!("{key}.time"),
                            format!("{time} s must be later than the previous waypoint ({prev} s)"),
                        ));
                    }
                }
                if time > duration {
                    return Err(ctx.invalid(
                        &format!("{key}.time"),
                        format!("{time} s is after the end of the run ({duration} s)"),
                    ));
                }
                out.push(Waypoint {
                    time,
                    pose: pose(
                        &key,
                        &w.position,
                        w.yaw_deg,
                        &w.joints_deg,
                        (w.joints_m.as_deref(), None),
                    )?,
                });
            }
            out
        }
        (Some(_), Some(_)) => {
            return Err(ctx.invalid(
                "reference",
                "give either position/yaw_deg/joints_deg or [[reference.waypoint]], not both",
            ))
        }
        _ => {
            return Err(ctx.invalid(
                "reference",
                "give position/yaw_deg/joints_deg or at least one [[reference.waypoint]]",
            ))
        }
    };
    if r.waypoint.is_none() && r.interpolation.is_some() {
        return Err(ctx.invalid(
            "reference.interpolation",
            "only meaningful with [[reference.waypoint]]",
        ));
    }
    let interpolation = r.interpolation.unwrap_or(Interpolation::Step);
    if interpolation.spline_order().is_some() && waypoints.len() < 2 {
        return Err(ctx.invalid(
            "reference.interpolation",
            "a spline needs two or more [[reference.waypoint]]",
        ));
    }
    ReferenceSchedule::new(waypoints, interpolation)
        .map_err(|e| ctx.invalid("reference.waypoint", e.to_string()))
}

/// `[reference.path]`: the parametric path, its parameters checked.
fn path(ctx: &Ctx, p: &RawPath) -> Result<ParametricPath, ExperimentError> {
    let curve = match (p.kind, p.rise) {
        (PathKind::Helix, Some(rise)) => Curve::Helix {
            rise: ctx.finite("reference.path.rise", rise)?,
        },
        (PathKind::Helix, None) => {
            return Err(ctx.invalid("reference.path.rise", "a helix needs its rise per turn (m)"))
        }
        (_, Some(_)) => {
            return Err(ctx.invalid(
                "reference.path.rise",
                "only a helix rises (kind = \"helix\")",
            ))
        }
        (PathKind::Circle, None) => Curve::Circle,
        (PathKind::Lemniscate, None) => Curve::Lemniscate,
    };
    let path = ParametricPath {
        curve,
        center: ctx.vec3("reference.path.center", &p.center)?,
        radius: p.radius,
        period: p.period,
        phase: ctx.finite("reference.path.phase_deg", p.phase_deg.unwrap_or(0.0))? * DEG,
        ramp: p.ramp.unwrap_or(0.0),
    };
    path.validate().map_err(|e| match e {
        TrajectoryError::Parameter { name, .. } => {
            ctx.invalid(&format!("reference.path.{name}"), e.to_string())
        }
        other => ctx.invalid("reference.path", other.to_string()),
    })?;
    Ok(path)
}

/// `[controller]`: kind, design domain and the diagonal weights per group (defaults from
/// [`super::default_weights`]); integral weights only for LQR-I.
pub(super) fn controller(
    ctx: &Ctx,
    c: &RawController,
    layout: &StateLayout,
    control_dt: f64,
) -> Result<ControllerSpec, ExperimentError> {
    let n = layout.n_joints;
    let kind = c.kind.unwrap_or(ControllerKind::LqrI);
    let domain = c.design.unwrap_or(DesignDomain::Discrete);
    let qw = c.q.clone().unwrap_or_default();
    let rw = c.r.clone().unwrap_or_default();
    let state_groups = [
        ("position", qw.position.as_ref(), dw::POSITION, 3),
        ("attitude", qw.attitude.as_ref(), dw::ATTITUDE, 3),
        ("joints", qw.joints.as_ref(), dw::JOINTS, n),
        ("velocity", qw.velocity.as_ref(), dw::VELOCITY, 3),
        (
            "attitude_rate",
            qw.attitude_rate.as_ref(),
            dw::ATTITUDE_RATE,
            3,
        ),
        ("joint_rates", qw.joint_rates.as_ref(), dw::JOINT_RATES, n),
    ];
    let mut state = Vec::with_capacity(layout.nx());
    for (key, w, default, len) in state_groups {
        state.extend(ctx.weight(&format!("controller.q.{key}"), w, default, len, false)?);
    }
    let integral_groups = [
        (
            "integral_position",
            qw.integral_position.as_ref(),
            dw::INTEGRAL_POSITION,
            3,
        ),
        (
            "integral_yaw",
            qw.integral_yaw.as_ref(),
            dw::INTEGRAL_YAW,
            1,
        ),
        (
            "integral_joints",
            qw.integral_joints.as_ref(),
            dw::INTEGRAL_JOINTS,
            n,
        ),
    ];
    let mut integral = Vec::new();
    match kind {
        ControllerKind::LqrI => {
            for (key, w, default, len) in integral_groups {
                integral.extend(ctx.weight(
                    &format!("controller.q.{key}"),
                    w,
                    default,
                    len,
                    false,
                )?);
            }
            debug_assert_eq!(integral.len(), integrated_outputs(layout).len());
        }
        ControllerKind::Lqr => {
            if integral_groups.iter().any(|(_, w, _, _)| w.is_some()) {
                return Err(ctx.invalid(
                    "controller.q",
                    "integral weights are only used by kind = \"lqr_i\"",
                ));
            }
        }
    }
    let mut input = ctx.weight(
        "controller.r.thrust",
        rw.thrust.as_ref(),
        dw::THRUST,
        layout.n_rotors,
        true,
    )?;
    input.extend(ctx.weight(
        "controller.r.joint_torque",
        rw.joint_torque.as_ref(),
        dw::JOINT_TORQUE,
        n,
        true,
    )?);
    Ok(ControllerSpec {
        kind,
        domain,
        weights: LqrWeights {
            state,
            integral,
            input,
        },
        control_dt,
        offset_free: c.offset_free.unwrap_or(false),
        rotor_failure_known: c.rotor_failure_known.unwrap_or(false),
        rotor_failure_detection_delay: match c.rotor_failure_detection_delay {
            None => 0.0,
            Some(d) => {
                let key = "controller.rotor_failure_detection_delay";
                let d = ctx.finite(key, d)?;
                if d < 0.0 {
                    return Err(ctx.invalid(key, format!("{d} s must not be negative")));
                }
                if c.rotor_failure_known != Some(true) {
                    return Err(ctx.invalid(key, "needs rotor_failure_known = true"));
                }
                d
            }
        },
    })
}

/// `[criteria]`: every bound positive (clearances may be any finite number), angles in
/// degrees in the file.
pub(super) fn criteria(
    ctx: &Ctx,
    cr: &RawCriteria,
    duration: f64,
) -> Result<Criteria, ExperimentError> {
    let opt_pos = |key: &str, v: Option<f64>, scale: f64| -> Result<Option<f64>, ExperimentError> {
        v.map(|v| ctx.positive(key, v).map(|v| v * scale))
            .transpose()
    };
    let opt_finite = |key: &str, v: Option<f64>| v.map(|v| ctx.finite(key, v)).transpose();
    let from_time = ctx.finite("criteria.from_time", cr.from_time.unwrap_or(0.0))?;
    if !(0.0..=duration).contains(&from_time) {
        return Err(ctx.invalid(
            "criteria.from_time",
            format!("{from_time} s is outside the run (0 to {duration} s)"),
        ));
    }
    Ok(Criteria {
        from_time,
        max_position_error: opt_pos("criteria.max_position_error", cr.max_position_error, 1.0)?,
        max_attitude_error: opt_pos(
            "criteria.max_attitude_error_deg",
            cr.max_attitude_error_deg,
            DEG,
        )?,
        max_joint_error: opt_pos("criteria.max_joint_error_deg", cr.max_joint_error_deg, DEG)?,
        max_position_rms: opt_pos("criteria.max_position_rms", cr.max_position_rms, 1.0)?,
        max_attitude_rms: opt_pos(
            "criteria.max_attitude_rms_deg",
            cr.max_attitude_rms_deg,
            DEG,
        )?,
        max_joint_rms: opt_pos("criteria.max_joint_rms_deg", cr.max_joint_rms_deg, DEG)?,
        max_saturation_time: opt_pos("criteria.max_saturation_time", cr.max_saturation_time, 1.0)?,
        max_position_rmse: opt_pos("criteria.max_position_rmse", cr.max_position_rmse, 1.0)?,
        max_attitude_rmse: opt_pos(
            "criteria.max_attitude_rmse_deg",
            cr.max_attitude_rmse_deg,
            DEG,
        )?,
        max_joint_rmse: opt_pos("criteria.max_joint_rmse_deg", cr.max_joint_rmse_deg, DEG)?,
        min_arm_clearance: opt_finite("criteria.min_arm_clearance", cr.min_arm_clearance)?,
        min_ground_clearance: opt_finite("criteria.min_ground_clearance", cr.min_ground_clearance)?,
        max_joint_limit_time: match cr.max_joint_limit_time {
            None => 0.0,
            Some(v) if v.is_finite() && v >= 0.0 => v,
            Some(v) => {
                return Err(ctx.invalid(
                    "criteria.max_joint_limit_time",
                    format!("{v} must be a finite number of seconds ≥ 0"),
                ))
            }
        },
    })
}

/// `[[disturbance]]`: force and torque pulses on the engine base, starting within the run.
pub(super) fn disturbances(
    ctx: &Ctx,
    raw: &[RawDisturbance],
    duration: f64,
) -> Result<Vec<Disturbance>, ExperimentError> {
    let mut out = Vec::with_capacity(raw.len());
    for (k, d) in raw.iter().enumerate() {
        let key = format!("disturbance[{k}]");
        let start = ctx.finite(&format!("{key}.start"), d.start)?;
        let dur = ctx.positive(&format!("{key}.duration"), d.duration)?;
        if start < 0.0 || start >= duration {
            return Err(ctx.invalid(
                &format!("{key}.start"),
                format!("{start} s is outside the run (0 to {duration} s)"),
            ));
        }
        out.push(Disturbance {
            start,
            duration: dur,
            force: ctx.vec3(
                &format!("{key}.force"),
                d.force.as_deref().unwrap_or(&[0.0; 3]),
            )?,
            torque: ctx.vec3(
                &format!("{key}.torque"),
                d.torque.as_deref().unwrap_or(&[0.0; 3]),
            )?,
        });
    }
    Ok(out)
}
