//! `muav-validate model`: B, C ξ̇, g and ξ̈ at one state, for comparison with other tools.

use super::{print_json, Failure};
use crate::model::Model;
use crate::vehicle::{load_urdf, STANDARD_GRAVITY};
use serde::Serialize;
use std::path::Path;

/// The documented JSON of `model --json`.
#[derive(Debug, Serialize)]
pub struct ModelTerms {
    /// Paper state order, SI units, radians.
    pub state: Vec<f64>,
    pub input: Vec<f64>,
    /// B(ξ), rows of the (n+6)² matrix.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// C(ξ, ξ̇) ξ̇
    #[serde(rename = "C_xi_dot")]
    pub c_xi_dot: Vec<f64>,
    /// g(ξ)
    pub g: Vec<f64>,
    /// u = R̄ N F
    pub u: Vec<f64>,
    /// ξ̈ = B⁻¹(u − C ξ̇ − g)
    pub xi_ddot: Vec<f64>,
}

/// Parses "a,b,c" into numbers, naming the option and the entry on error.
pub(super) fn parse_list(option: &str, raw: &str, expected: usize) -> Result<Vec<f64>, Failure> {
    let values: Vec<f64> = raw
        .split(',')
        .enumerate()
        .map(|(i, s)| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Failure::BadInput(format!(
                        "{option}: entry {} ('{}') is not a finite number",
                        i + 1,
                        s.trim()
                    ))
                })
        })
        .collect::<Result<_, _>>()?;
    if values.len() != expected {
        return Err(Failure::BadInput(format!(
            "{option}: {} values given, this vehicle needs {expected}",
            values.len()
        )));
    }
    Ok(values)
}

pub(super) fn model_terms(
    urdf: &Path,
    state: &str,
    input: Option<&str>,
    json: bool,
) -> Result<(), Failure> {
    let vehicle = load_urdf(urdf).map_err(|e| Failure::BadInput(e.to_string()))?;
    let model = Model::new(&vehicle, STANDARD_GRAVITY);
    let l = model.layout();
    let x = parse_list("--state", state, l.nx())?;
    let f = match input {
        Some(raw) => parse_list("--input", raw, l.nu())?,
        None => vec![0.0; l.nu()],
    };
    let nq = l.nq();
    let mut data = model.data::<f64>();
    let b = model.mass_matrix(&x[..nq], &mut data);
    let c_xi_dot = model.coriolis_vector(&x[..nq], &x[nq..], &mut data);
    let g = model.gravity_vector(&x[..nq], &mut data);
    let u = model.generalized_input(&x[..nq], &f, &mut data);
    let mut xi_ddot = vec![0.0; nq];
    model
        .accelerations(&x, &f, &mut data, &mut xi_ddot)
        .map_err(|e| Failure::BadInput(format!("--state: {e}")))?;
    let terms = ModelTerms {
        state: x,
        input: f,
        b: (0..nq)
            .map(|i| b.row(i).iter().copied().collect())
            .collect(),
        c_xi_dot,
        g,
        u,
        xi_ddot,
    };
    if json {
        print_json(&terms)
    } else {
        println!("B(ξ) =");
        for row in &terms.b {
            println!(
                "  {}",
                row.iter()
                    .map(|v| format!("{v:>12.5e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        let show = |name: &str, v: &[f64]| {
            println!(
                "{name:<8} = [{}]",
                v.iter()
                    .map(|x| format!("{x:.6e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        show("C ξ̇", &terms.c_xi_dot);
        show("g", &terms.g);
        show("u", &terms.u);
        show("ξ̈", &terms.xi_ddot);
        Ok(())
    }
}
