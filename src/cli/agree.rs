//! `muav-validate agree`: the model-agreement check as a table, JSON and a recording.

use super::{print_json, Failure};
use crate::analysis::agreement::{check_agreement, AgreementCheck, LadderConfig, Verdict};
use crate::model::Model;
use crate::output::rrd::Recording;
use crate::vehicle::world_poses;
use crate::vehicle::{load_urdf, Vehicle, STANDARD_GRAVITY};
use std::fmt::Write;
use std::path::Path;

pub(super) fn agree(
    urdf: &Path,
    model_urdf: Option<&Path>,
    json: bool,
    save: Option<&Path>,
) -> Result<(), Failure> {
    let vehicle = load_urdf(urdf).map_err(|e| Failure::BadInput(e.to_string()))?;
    if let Some(path) = save {
        super::check_writable_file(path)?;
    }
    let model_vehicle = match model_urdf {
        Some(path) => {
            let v = load_urdf(path).map_err(|e| Failure::BadInput(e.to_string()))?;
            if v.n_joints() != vehicle.n_joints() {
                return Err(Failure::BadInput(format!(
                    "{}: the model vehicle has {} arm joints, the engine vehicle {} has {}",
                    path.display(),
                    v.n_joints(),
                    urdf.display(),
                    vehicle.n_joints()
                )));
            }
            v
        }
        None => vehicle.clone(),
    };
    let model = Model::new(&model_vehicle, STANDARD_GRAVITY);
    let check = check_agreement(&vehicle, &model, &LadderConfig::default())
        .map_err(|e| Failure::BadInput(format!("{}: {e}", urdf.display())))?;
    if let Some(path) = save {
        save_recording(&vehicle, &check, path)?;
    }
    if json {
        print_json(&check)?;
    } else {
        print!("{}", table(&check));
    }
    match check.verdict {
        Verdict::Agree => Ok(()),
        Verdict::Mismatch => Err(Failure::Validation(format!(
            "the model does not agree with the engine: {}",
            mismatch_summary(&check)
        ))),
        Verdict::Inconclusive => Err(Failure::Validation(format!(
            "the agreement is inconclusive: {}",
            crate::analysis::agreement::inconclusive_summary(&check)
        ))),
    }
}

fn mismatch_summary(check: &AgreementCheck) -> String {
    let mut parts = Vec::new();
    if check.per_term.verdict == Verdict::Mismatch {
        parts.push("per-term check".to_string());
    }
    let channels = &check.trajectories.mismatched_channels;
    if !channels.is_empty() {
        let shown: Vec<_> = channels.iter().take(8).cloned().collect();
        parts.push(format!(
            "channels {}{}",
            shown.join(", "),
            if channels.len() > 8 {
                format!(" and {} more", channels.len() - 8)
            } else {
                String::new()
            }
        ));
    }
    parts.join("; ")
}

/// The text report: per-term figures, then one table per profile.
pub fn table(check: &AgreementCheck) -> String {
    let mut s = String::new();
    let p = &check.per_term;
    let _ = writeln!(s, "per-term agreement ({:?}):", p.verdict);
    let _ = writeln!(
        s,
        "  mass matrix   max |B_model − Gᵀ M_engine G| / |B| = {:.3e} over {} states (tolerance {:.0e})",
        p.mass_matrix_max_relative, p.mass_matrix_states, p.mass_matrix_tolerance
    );
    let _ = writeln!(
        s,
        "  acceleration  max |ξ̈_model − ξ̈_engine| / max(1, |ξ̈|) = {:.3e} over {} states (tolerance {:.0e})",
        p.acceleration_max_relative, p.acceleration_states, p.acceleration_tolerance
    );
    let t = &check.trajectories;
    let _ = writeln!(s, "trajectory agreement: model RK4 at {:.1e} s against the engine at each step; D = max_t |x_engine − x_model|", t.model_step);
    for prof in &t.profiles {
        let _ = writeln!(s, "\nprofile {} ({:?})", prof.profile, prof.verdict);
        if let Some(f) = &prof.failure {
            let _ = writeln!(s, "  model run failed: {f}");
        }
        if let Some(why) = &prof.inconclusive {
            let _ = writeln!(s, "  inconclusive: {why}");
        }
        let mut header = format!("  {:<7} {:<6}", "channel", "unit");
        for dt in &prof.engine_steps {
            let _ = write!(header, " {:>11}", format!("D({dt:.3e})"));
        }
        let _ = write!(
            header,
            " {:>6} {:>11} {:>10} {:>8}  verdict",
            "order", "D(dt→0)", "± E", "tol"
        );
        let _ = writeln!(s, "{header}");
        for c in &prof.channels {
            let mut row = format!("  {:<7} {:<6}", c.channel, c.unit);
            for d in &c.discrepancy {
                let _ = write!(row, " {d:>11.3e}");
            }
            let order = c
                .order
                .map(|o| format!("{o:.2}"))
                .unwrap_or_else(|| "-".into());
            let _ = write!(
                row,
                " {order:>6} {:>11.3e} {:>10.2e} {:>8.0e}  {:?}",
                c.extrapolated, c.extrapolation_error, c.tolerance, c.verdict
            );
            let _ = writeln!(s, "{row}");
        }
    }
    let _ = writeln!(
        s,
        "\nverdict: {}",
        match check.verdict {
            Verdict::Agree => "agree",
            Verdict::Mismatch => "mismatch",
            Verdict::Inconclusive => "inconclusive",
        }
    );
    s
}

/// Both trajectories of each profile (engine at the finest step, model) as ghosts under
/// `<profile>/world/{engine,model}`, their channels under `<profile>/plots/<channel>/…` and
/// the discrepancy under `<profile>/discrepancy/<channel>`, on one `sim_time` timeline.
fn save_recording(vehicle: &Vehicle, check: &AgreementCheck, path: &Path) -> Result<(), Failure> {
    let rec = Recording::create(path, "muav-validate-agree")
        .map_err(|e| Failure::BadInput(e.to_string()))?;
    let layout = vehicle.layout();
    for (profile, engine, model) in &check.runs {
        let root = &profile.name;
        rec.log_vehicle_shapes(&format!("{root}/world/engine"), vehicle, None);
        rec.log_vehicle_shapes(
            &format!("{root}/world/model"),
            vehicle,
            Some([80, 220, 120, 110]),
        );
        for (k, (t, xe)) in engine.time.iter().zip(&engine.states).enumerate() {
            let Some(xm) = model.states.get(k) else { break };
            rec.set_time(*t);
            rec.log_vehicle_poses(
                &format!("{root}/world/engine"),
                vehicle,
                &world_poses(vehicle, xe),
            );
            rec.log_vehicle_poses(
                &format!("{root}/world/model"),
                vehicle,
                &world_poses(vehicle, xm),
            );
            for i in 0..layout.nx() {
                let name = layout.channel_name(i);
                rec.log_scalar(&format!("{root}/plots/{name}/engine"), xe[i]);
                rec.log_scalar(&format!("{root}/plots/{name}/model"), xm[i]);
                rec.log_scalar(&format!("{root}/discrepancy/{name}"), xe[i] - xm[i]);
            }
        }
    }
    rec.finish().map_err(|e| Failure::BadInput(e.to_string()))?;
    Ok(())
}
