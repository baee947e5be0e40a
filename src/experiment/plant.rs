//! The `[plant]` section: what the engine plant has beyond the model (every effect off unless
//! configured), validated into [`PlantEffects`].

use super::raw::{RawPlant, RawTurbulence};
use super::{Ctx, ExperimentError};
use crate::plant::actuated::{PlantEffects, RotorDragSpec};
use crate::plant::effects::{DrydenSpec, RotorDynamics};

/// N per (rad/s)²: T = k_T ω², for this vehicle's rotors hovering near 600 rad/s.
pub const DEFAULT_THRUST_COEFFICIENT: f64 = 3.2e-5;

/// `seconds` as a whole number of engine steps.
fn steps(ctx: &Ctx, key: &str, seconds: f64, engine_dt: f64) -> Result<usize, ExperimentError> {
    let s = ctx.finite(key, seconds)?;
    if s < 0.0 {
        return Err(ctx.invalid(key, format!("{s} s must not be negative")));
    }
    let n = s / engine_dt;
    if (n - n.round()).abs() > 1e-6 * n.max(1.0) {
        return Err(ctx.invalid(
            key,
            format!("{s} s is not a whole number of engine steps ({engine_dt} s)"),
        ));
    }
    Ok(n.round() as usize)
}

/// Validates `[plant]`; `height` is the first reference's height (the turbulence's default
/// scale lengths), `sensors` the names latencies may be given for.
pub(super) fn plant_effects(
    ctx: &Ctx,
    p: &RawPlant,
    engine_dt: f64,
    vehicle: &crate::vehicle::Vehicle,
    (height, duration): (f64, f64),
    sensors: &[&str],
) -> Result<PlantEffects, ExperimentError> {
    let n_joints = vehicle.n_joints();
    let nonneg = |key: &str, v: f64| -> Result<f64, ExperimentError> {
        let v = ctx.finite(key, v)?;
        if v < 0.0 {
            return Err(ctx.invalid(key, format!("{v} must not be negative")));
        }
        Ok(v)
    };
    let rotor_dynamics = match (p.rotor_time_constant_up, p.rotor_time_constant_down) {
        (None, None) => {
            if p.thrust_rate_limit.is_some() {
                return Err(ctx.invalid(
                    "plant.thrust_rate_limit",
                    "applies to the rotor dynamics: give plant.rotor_time_constant_up and _down",
                ));
            }
            None
        }
        (up, down) => Some(RotorDynamics {
            tau_up: nonneg("plant.rotor_time_constant_up", up.or(down).unwrap_or(0.0))?,
            tau_down: nonneg("plant.rotor_time_constant_down", down.or(up).unwrap_or(0.0))?,
            rate_limit: p
                .thrust_rate_limit
                .map(|r| ctx.positive("plant.thrust_rate_limit", r))
                .transpose()?,
        }),
    };
    let mut latency = Vec::new();
    for (name, seconds) in &p.sensor_latency {
        let key = format!("plant.sensor_latency.{name}");
        if !sensors.contains(&name.as_str()) {
            return Err(ctx.invalid(
                &key,
                format!(
                    "no sensor named \"{name}\" (sensors: {})",
                    sensors.join(", ")
                ),
            ));
        }
        latency.push((name.clone(), steps(ctx, &key, *seconds, engine_dt)?));
    }
    let rotor_drag = match (p.rotor_drag_in_plane, p.rotor_drag_axial) {
        (None, None) => None,
        (a, b) => Some(RotorDragSpec {
            in_plane: nonneg("plant.rotor_drag_in_plane", a.unwrap_or(0.0))?,
            axial: nonneg("plant.rotor_drag_axial", b.unwrap_or(0.0))?,
            thrust_coefficient: ctx.positive(
                "plant.rotor_thrust_coefficient",
                p.rotor_thrust_coefficient
                    .unwrap_or(DEFAULT_THRUST_COEFFICIENT),
            )?,
        }),
    };
    let body_drag = p
        .body_drag
        .as_ref()
        .map(|v| {
            let c = ctx.vec3("plant.body_drag", v)?;
            for x in c {
                nonneg("plant.body_drag", x)?;
            }
            Ok::<_, ExperimentError>(c)
        })
        .transpose()?;
    let wind = ctx.vec3("plant.wind", p.wind.as_deref().unwrap_or(&[0.0; 3]))?;
    let turbulence = p
        .turbulence
        .as_ref()
        .map(|t| turbulence(ctx, t, height, wind))
        .transpose()?;
    let friction =
        |key: &str, v: &Option<super::raw::Weight>| -> Result<Vec<f64>, ExperimentError> {
            match v {
                None => Ok(Vec::new()),
                Some(w) => ctx.weight(key, Some(w), &[0.0], n_joints, false),
            }
        };
    Ok(PlantEffects {
        rotor_dynamics,
        actuator_delay_steps: steps(
            ctx,
            "plant.actuator_delay",
            p.actuator_delay.unwrap_or(0.0),
            engine_dt,
        )?,
        sensor_latency_steps: latency,
        rotor_drag,
        body_drag,
        wind,
        turbulence,
        ground_effect: p.ground_effect.unwrap_or(false),
        joint_viscous_friction: friction(
            "plant.joint_viscous_friction",
            &p.joint_viscous_friction,
        )?,
        joint_coulomb_friction: friction(
            "plant.joint_coulomb_friction",
            &p.joint_coulomb_friction,
        )?,
        rotor_failures: rotor_failures(ctx, p, vehicle, duration)?,
    })
}

/// `[[plant.rotor_failure]]`: each names a rotor of the vehicle, at most once, and a time
/// within the run.
fn rotor_failures(
    ctx: &Ctx,
    p: &RawPlant,
    vehicle: &crate::vehicle::Vehicle,
    duration: f64,
) -> Result<Vec<crate::plant::actuated::RotorFailure>, ExperimentError> {
    let mut out: Vec<crate::plant::actuated::RotorFailure> = Vec::new();
    for (k, f) in p.rotor_failure.iter().flatten().enumerate() {
        let key = format!("plant.rotor_failure[{k}]");
        let rotor = vehicle
            .rotors
            .iter()
            .position(|r| r.name == f.rotor)
            .ok_or_else(|| {
                let names: Vec<&str> = vehicle.rotors.iter().map(|r| r.name.as_str()).collect();
                ctx.invalid(
                    &format!("{key}.rotor"),
                    format!(
                        "\"{}\" is not a rotor of the vehicle ({})",
                        f.rotor,
                        names.join(", ")
                    ),
                )
            })?;
        if out.iter().any(|o| o.rotor == rotor) {
            return Err(ctx.invalid(
                &format!("{key}.rotor"),
                format!("\"{}\" already fails", f.rotor),
            ));
        }
        let time = ctx.finite(&format!("{key}.time"), f.time)?;
        if !(0.0..=duration).contains(&time) {
            return Err(ctx.invalid(
                &format!("{key}.time"),
                format!("{time} s is not within the run (0 to {duration} s)"),
            ));
        }
        out.push(crate::plant::actuated::RotorFailure { rotor, time });
    }
    Ok(out)
}

/// `[plant.turbulence]`: intensities and scale lengths given, or the low-altitude form at the
/// reference height for `wind_speed_20ft`; the airspeed defaults to the mean wind's (at least
/// 1 m/s: Taylor's hypothesis needs the air to move past the vehicle).
fn turbulence(
    ctx: &Ctx,
    t: &RawTurbulence,
    height: f64,
    wind: [f64; 3],
) -> Result<DrydenSpec, ExperimentError> {
    let mean = (wind[0] * wind[0] + wind[1] * wind[1] + wind[2] * wind[2]).sqrt();
    let airspeed = ctx.positive(
        "plant.turbulence.airspeed",
        t.airspeed.unwrap_or(mean.max(1.0)),
    )?;
    let seed = t.seed.unwrap_or(1);
    let base =
        match (t.wind_speed_20ft, &t.intensity) {
            (Some(w20), _) => {
                let w20 = ctx.positive("plant.turbulence.wind_speed_20ft", w20)?;
                DrydenSpec::low_altitude(height.max(0.1), w20, airspeed, seed)
            }
            (None, Some(_)) => DrydenSpec::low_altitude(height.max(0.1), 1.0, airspeed, seed),
            (None, None) => return Err(ctx.invalid(
                "plant.turbulence",
                "give intensity (σ_u, σ_v, σ_w in m/s) or wind_speed_20ft (the low-altitude form)",
            )),
        };
    let intensity = match &t.intensity {
        Some(v) => {
            let s = ctx.vec3("plant.turbulence.intensity", v)?;
            for x in s {
                if x < 0.0 {
                    return Err(ctx.invalid(
                        "plant.turbulence.intensity",
                        format!("{x} must not be negative"),
                    ));
                }
            }
            s
        }
        None => base.intensity,
    };
    let scale_length = match &t.scale_length {
        Some(v) => {
            let l = ctx.vec3("plant.turbulence.scale_length", v)?;
            for x in l {
                ctx.positive("plant.turbulence.scale_length", x)?;
            }
            l
        }
        None => base.scale_length,
    };
    Ok(DrydenSpec {
        intensity,
        scale_length,
        airspeed,
        seed,
    })
}
