//! What an experiment's recording shows (composed through [`crate::rrd::Recording`], the
//! only user of rerun): one `sim_time` timeline, and
//! - `world/engine/<body>`: the engine vehicle drawn from the URDF; `world/model/<body>` the
//!   analytic model's shadow run (green ghost); `world/estimate/<body>` the estimate (blue
//!   ghost); `world/reference/<body>` the setpoint pose (grey ghost);
//!   `world/trails/{base,end_effector}` the paths of the base and of the last link's CoM;
//! - `plots/state/<channel>/{truth,estimate,reference}` for every state channel (SI, rad);
//! - `plots/estimation_error/<channel>/{error,plus_3_sigma,minus_3_sigma}` from the filter's
//!   covariance; `plots/nis`;
//! - `plots/inputs/<input>/{value,lower,upper}` (and `achieved`, the thrust the rotors
//!   delivered, when the plant models its actuators); `plots/wind/{x,y,z}` (m/s);
//!   `plots/engine_vs_model/<channel>`;
//! - `plots/clearance/{arm_to_base,ground}` (m);
//! - `events`: saturation on and off, dropped measurements, each criterion's verdict.

use crate::experiment::Experiment;
use crate::rrd::{RecordError, Recording};
use crate::run::RunOutcome;
use crate::state::StateLayout;
use crate::vehicle::world_poses;
use std::path::{Path, PathBuf};

/// Writes the recording of one run to `path`, sampling every `every` recorded samples.
pub fn record_run(
    exp: &Experiment,
    outcome: &RunOutcome,
    path: &Path,
    every: usize,
) -> Result<PathBuf, RecordError> {
    let vehicle = &exp.plant_vehicle;
    let layout = StateLayout::new(vehicle.n_joints());
    let rec = Recording::create(path, "muav-validate")?;
    rec.send_default_blueprint()?;
    rec.log_vehicle_shapes("world/engine", vehicle, None);
    rec.log_vehicle_shapes(
        "world/reference",
        &exp.model_vehicle,
        Some([160, 160, 160, 70]),
    );
    if outcome.shadow.is_some() {
        rec.log_vehicle_shapes("world/model", &exp.model_vehicle, Some([80, 220, 120, 90]));
    }
    let estimation = outcome.engine.estimation.as_ref();
    if estimation.is_some() {
        rec.log_vehicle_shapes(
            "world/estimate",
            &exp.model_vehicle,
            Some([70, 130, 255, 90]),
        );
    }
    let tr = &outcome.engine;
    let limits = crate::control::trim::InputLimits::from_vehicle(vehicle);
    let every = every.max(1);
    let mut base_trail: Vec<[f64; 3]> = Vec::new();
    let mut tip_trail: Vec<[f64; 3]> = Vec::new();
    let mut was_saturated = false;
    let shadow_dt = exp.controller.control_dt;
    for k in (0..tr.time.len()).step_by(every) {
        let t = tr.time[k];
        rec.set_time(t);
        let x = &tr.truth[k];
        let poses = world_poses(vehicle, x);
        rec.log_vehicle_poses("world/engine", vehicle, &poses);
        rec.log_vehicle_poses(
            "world/reference",
            &exp.model_vehicle,
            &world_poses(&exp.model_vehicle, &tr.setpoint[k]),
        );
        // Trails: a point every 5 frames, the strip re-logged every 25 (its size grows with
        // the square of the run's length otherwise).
        let frame = k / every;
        if frame.is_multiple_of(5) {
            base_trail.push([x[0], x[1], x[2]]);
            if let (Some(pose), Some(body)) = (poses.last(), vehicle.bodies.last()) {
                let c = pose.transform_point(&body.inertial.com.into());
                tip_trail.push([c.x, c.y, c.z]);
            }
        }
        if frame.is_multiple_of(25) || k + every >= tr.time.len() {
            rec.log_line_strip("world/trails/base", &base_trail, [255, 200, 60, 255]);
            rec.log_line_strip("world/trails/end_effector", &tip_trail, [240, 90, 200, 255]);
        }
        for (i, (xi, si)) in x.iter().zip(&tr.setpoint[k]).enumerate() {
            let name = layout.channel_name(i);
            rec.log_scalar(&format!("plots/state/{name}/truth"), *xi);
            rec.log_scalar(&format!("plots/state/{name}/reference"), *si);
        }
        for (j, u) in tr.inputs[k].iter().enumerate() {
            let name = &limits.names[j];
            rec.log_scalar(&format!("plots/inputs/{name}/value"), *u);
            rec.log_scalar(&format!("plots/inputs/{name}/lower"), limits.lower[j]);
            rec.log_scalar(&format!("plots/inputs/{name}/upper"), limits.upper[j]);
        }
        if let Some(a) = tr.actuators.get(k) {
            for (j, thrust) in a.thrust.iter().enumerate() {
                rec.log_scalar(
                    &format!("plots/inputs/{}/achieved", limits.names[j]),
                    *thrust,
                );
            }
            for (axis, w) in ["x", "y", "z"].iter().zip(a.wind) {
                rec.log_scalar(&format!("plots/wind/{axis}"), w);
            }
        }
        if let Some(c) = outcome.clearance.get(k) {
            rec.log_scalar("plots/clearance/arm_to_base", c.arm_to_base);
            rec.log_scalar("plots/clearance/ground", c.ground);
        }
        if tr.saturated[k] != was_saturated {
            rec.log_event(
                "events",
                if tr.saturated[k] {
                    "input saturation on"
                } else {
                    "input saturation off"
                },
            );
            was_saturated = tr.saturated[k];
        }
        if let Some(shadow) = &outcome.shadow {
            // The shadow run is sampled at the control rate.
            let ks = ((t / shadow_dt).round() as usize).min(shadow.truth.len().saturating_sub(1));
            if let Some(xm) = shadow.truth.get(ks) {
                rec.log_vehicle_poses(
                    "world/model",
                    &exp.model_vehicle,
                    &world_poses(&exp.model_vehicle, xm),
                );
                for i in 0..layout.nx() {
                    rec.log_scalar(
                        &format!("plots/engine_vs_model/{}", layout.channel_name(i)),
                        x[i] - xm[i],
                    );
                }
            }
        }
        if let Some(est) = estimation {
            let xe = &est.estimate[k];
            rec.log_vehicle_poses(
                "world/estimate",
                &exp.model_vehicle,
                &world_poses(&exp.model_vehicle, xe),
            );
            for i in 0..layout.nx() {
                let name = layout.channel_name(i);
                let sigma = est.variance[k][i].max(0.0).sqrt();
                rec.log_scalar(&format!("plots/state/{name}/estimate"), xe[i]);
                rec.log_scalar(
                    &format!("plots/estimation_error/{name}/error"),
                    xe[i] - x[i],
                );
                rec.log_scalar(
                    &format!("plots/estimation_error/{name}/plus_3_sigma"),
                    3.0 * sigma,
                );
                rec.log_scalar(
                    &format!("plots/estimation_error/{name}/minus_3_sigma"),
                    -3.0 * sigma,
                );
            }
            if let Some((nis, _)) = est.nis.get(k) {
                rec.log_scalar("plots/nis", *nis);
            }
            let dropped = outcome
                .engine
                .measurements
                .iter()
                .filter_map(|m| {
                    let i = m.time.iter().position(|s| (s - t).abs() < 1e-12)?;
                    Some(m.values[i].iter().filter(|v| v.is_nan()).count())
                })
                .sum::<usize>();
            if dropped > 0 {
                rec.log_event(
                    "events",
                    &format!("{dropped} measurement channel(s) dropped"),
                );
            }
        }
    }
    if let Some(t) = tr.time.last() {
        rec.set_time(*t);
    }
    for c in &outcome.criteria {
        rec.log_event(
            "events",
            &format!(
                "[{}] {} = {:.4e} {} (limit {:.4e})",
                if c.passed { "PASS" } else { "FAIL" },
                c.name,
                c.value,
                c.unit,
                c.limit
            ),
        );
    }
    if let Some(d) = &outcome.diverged {
        rec.log_event(
            "events",
            &format!(
                "DIVERGED at t = {:.3} s: {} ({})",
                d.time,
                d.channel.as_deref().unwrap_or("-"),
                d.reason
            ),
        );
    }
    rec.finish()
}
