//! `muav-validate diagnose`: what is wrong in a model URDF, identified from the engine plant.

use super::{print_json, Failure};
use crate::analysis::diagnosis::{diagnose, Diagnosis, DiagnosisVerdict};
use crate::model::Model;
use crate::vehicle::{load_urdf, write_corrected_urdf, STANDARD_GRAVITY};
use std::fmt::Write;
use std::path::Path;

/// The command's options.
pub(super) struct DiagnoseOptions<'a> {
    pub urdf: &'a Path,
    pub model_urdf: &'a Path,
    pub json: bool,
    pub write_urdf: Option<&'a Path>,
    pub pose_noise: Option<u64>,
}

pub(super) fn diagnose_cmd(o: &DiagnoseOptions) -> Result<(), Failure> {
    let bad = |e: String| Failure::BadInput(e);
    let plant = load_urdf(o.urdf).map_err(|e| bad(e.to_string()))?;
    let model_vehicle = load_urdf(o.model_urdf).map_err(|e| bad(e.to_string()))?;
    if model_vehicle.n_joints() != plant.n_joints() {
        return Err(bad(format!(
            "{}: the model vehicle has {} arm joints, the engine vehicle {} has {}",
            o.model_urdf.display(),
            model_vehicle.n_joints(),
            o.urdf.display(),
            plant.n_joints()
        )));
    }
    if let Some(path) = o.write_urdf {
        super::check_writable_file(path)?;
    }
    let model = Model::new(&model_vehicle, STANDARD_GRAVITY);
    let d = diagnose(&plant, &model, &model_vehicle, o.pose_noise)
        .map_err(|e| bad(format!("{}: {e}", o.urdf.display())))?;
    if let Some(path) = o.write_urdf {
        let text = std::fs::read_to_string(o.model_urdf)
            .map_err(|e| bad(format!("{}: {e}", o.model_urdf.display())))?;
        let fixed = write_corrected_urdf(&text, o.model_urdf, &model_vehicle, &d.corrected)
            .map_err(|e| bad(e.to_string()))?;
        crate::output::export::write_atomically(path, |w| w.write_all(fixed.as_bytes()))
            .map_err(|e| bad(format!("{}: {e}", path.display())))?;
    }
    if o.json {
        print_json(&d)?;
    } else {
        print!("{}", report(&d, o));
    }
    match d.verdict {
        DiagnosisVerdict::NoFinding => Ok(()),
        DiagnosisVerdict::Explained => Err(Failure::Validation(format!(
            "the model is wrong: {}",
            findings(&d).join("; ")
        ))),
        DiagnosisVerdict::Unexplained => Err(Failure::Validation(format!(
            "the model is wrong and the findings do not explain all of it (residual {:.2e} after the corrections, {:.2e} for the full fit)",
            d.rms_corrected, d.rms_corrected_full_fit
        ))),
    }
}

/// Every finding as one line: equation-level, structural, parametric.
pub fn findings(d: &Diagnosis) -> Vec<String> {
    let mut out = Vec::new();
    let defective = d.equations.defective();
    if !defective.is_empty() {
        out.push(format!(
            "not a parameter error: the model's {} depart{} from the rigid-body equations of its parameters",
            defective.join(", "),
            if defective.len() == 1 { "s" } else { "" }
        ));
    }
    out.extend(d.structural.iter().map(|s| s.finding.clone()));
    out.extend(d.parameters.iter().map(|p| p.line()));
    out
}

/// The text report.
pub fn report(d: &Diagnosis, o: &DiagnoseOptions) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "diagnosis of the model {} against the engine plant {}",
        o.model_urdf.display(),
        o.urdf.display()
    );
    for f in &d.flights {
        let sweep: Vec<String> = f.joint_sweep.iter().map(|q| format!("{q:.2}")).collect();
        let _ = writeln!(
            s,
            "  flight {}: level {}, {} samples, joints swept [{}] rad, tilt up to {:.3} rad{}",
            f.profile,
            f.level,
            f.samples,
            sweep.join(", "),
            f.max_tilt,
            if f.refused.is_empty() {
                String::new()
            } else {
                format!(" ({})", f.refused.join("; "))
            }
        );
    }
    let _ = writeln!(
        s,
        "  {} samples; recorded states: {}",
        d.samples,
        d.noise.as_deref().unwrap_or("exact (the engine's)")
    );
    if let Some(note) = &d.design_note {
        let _ = writeln!(s, "  note: {note}");
    }
    let e = &d.equations;
    let terms: Vec<String> = e
        .terms
        .iter()
        .map(|t| format!("{} {:.1e}", t.term, t.relative))
        .collect();
    let _ = writeln!(
        s,
        "\nequations: the model's terms against the rigid-body terms of its parameters: {}",
        terms.join(", ")
    );
    let _ = writeln!(
        s,
        "  the model's own residual {:.3e}, its parameters' rigid-body residual {:.3e}",
        e.model_rms, e.rigid_body_rms
    );
    identifiability_text(&mut s, d);
    let _ = writeln!(
        s,
        "\nresidual (RMS, a fraction of the equations' scale): the model's parameters {:.3e}; the full fit of every identifiable parameter {:.3e}",
        d.rms_model, d.rms_full_fit
    );
    let tested: Vec<String> = d
        .hypotheses
        .iter()
        .map(|t| format!("{:?} {:.2e}", t.hypothesis, t.rms))
        .collect();
    let _ = writeln!(
        s,
        "structural hypotheses (full-fit residual with each): {}",
        tested.join(", ")
    );
    let lines = findings(d);
    let _ = writeln!(s, "\nfindings:");
    if lines.is_empty() {
        let _ = writeln!(s, "  none");
    }
    for l in &lines {
        let _ = writeln!(s, "  {l}");
    }
    let _ = writeln!(
        s,
        "after the corrections: residual {:.3e} (the full fit's on the corrected geometry {:.3e})",
        d.rms_corrected, d.rms_corrected_full_fit
    );
    let _ = writeln!(
        s,
        "\nverdict: {}",
        match d.verdict {
            DiagnosisVerdict::NoFinding => "no finding",
            DiagnosisVerdict::Explained => "findings explain the residual",
            DiagnosisVerdict::Unexplained => "a residual remains unexplained",
        }
    );
    s
}

fn identifiability_text(s: &mut String, d: &Diagnosis) {
    let i = &d.identifiability;
    let _ = writeln!(
        s,
        "\nidentifiability: {} base parameters of {} standard ones; condition number {:.3e}",
        i.rank, i.parameters, i.condition_number
    );
    for status in ["identifiable", "in combination", "not excited"] {
        let of: Vec<_> = i.standard.iter().filter(|p| p.status == status).collect();
        if of.is_empty() {
            continue;
        }
        let _ = writeln!(s, "  {status} ({}):", of.len());
        for p in of {
            match (p.estimate, p.sigma) {
                (Some(e), Some(sig)) => {
                    let _ = writeln!(
                        s,
                        "    {}: {e:.6e} ± {sig:.1e} {} (model {:.6e})",
                        p.name, p.unit, p.model
                    );
                }
                _ => {
                    let _ = writeln!(s, "    {} (model {:.6e} {})", p.name, p.model, p.unit);
                }
            }
        }
    }
    let _ = writeln!(s, "  base parameters:");
    for b in &i.base_parameters {
        let _ = writeln!(s, "    {b}");
    }
}
