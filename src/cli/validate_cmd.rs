//! The main job, `muav-validate --urdf PATH`: [`crate::validate::validate`] with a progress
//! bar, its report printed as text or JSON, and the exit code.

use super::{print_json, Failure};
use crate::validate::{validate_with_progress, ValidateError, ValidateOptions, ValidationReport};

pub(super) fn validate(opts: &ValidateOptions, json: bool) -> Result<(), Failure> {
    let bar = progress_bar();
    let mut tell = |p: crate::validate::Progress<'_>| {
        if let Some(b) = &bar {
            b.set_length(p.total);
            b.set_position(p.done);
            b.set_message(p.stage.to_string());
        }
    };
    let result = validate_with_progress(opts, &mut tell);
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let report = result.map_err(|e: ValidateError| Failure::BadInput(e.to_string()))?;
    if json {
        print_json(&report)?;
    } else {
        print!("{}", report_text(&report));
    }
    if report.passed {
        Ok(())
    } else {
        let failed: Vec<&str> = report
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.as_str())
            .collect();
        Err(Failure::Validation(format!(
            "failed: {}",
            failed.join(", ")
        )))
    }
}

fn progress_bar() -> Option<indicatif::ProgressBar> {
    std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let bar = indicatif::ProgressBar::new(1);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    })
}

/// The report as the main command prints it: the vehicle summary, one line per check, the
/// skipped experiments and the claims table.
fn report_text(report: &ValidationReport) -> String {
    use std::fmt::Write;
    let mut s = report.vehicle.to_text();
    s.push('\n');
    for c in &report.checks {
        let verdict = if c.passed { "PASS" } else { "FAIL" };
        let _ = writeln!(s, "[{verdict}] {:<31} {}", c.name, c.summary);
    }
    for k in &report.skipped {
        let _ = writeln!(s, "[SKIP] {:<31} {}", k.source, k.reason);
    }
    if report.generated_set {
        let _ = writeln!(
            s,
            "       {:<31} flown instead: the default set generated for this vehicle (generated_*)",
            ""
        );
    }
    if !report.claims.is_empty() {
        s.push_str(&claims_table(&report.claims));
    }
    let verdict = if report.passed {
        "all checks passed"
    } else {
        "SOME CHECKS FAILED"
    };
    let _ = writeln!(s, "\n{verdict}");
    s
}

/// The claims as a text table: one column per configuration, each row's cell under its own
/// configuration's column with "yes"/"NO" after the measured value ("-" where a claim has no
/// cell for it, as the integral-action claim, measured with true-state feedback only).
fn claims_table(rows: &[crate::analysis::claims::ClaimRow]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "\nthe paper's claims beside the measured values (paper case, LQR-I on the engine plant, {} seeds;", crate::analysis::claims::SEEDS);
    let _ = writeln!(
        s,
        "findings, not checks: they do not change the exit code):"
    );
    let mut columns: Vec<&str> = Vec::new();
    for c in rows.iter().flat_map(|r| &r.cells) {
        if !columns.contains(&c.configuration.as_str()) {
            columns.push(&c.configuration);
        }
    }
    let mut line = format!("  {:<36} {:<30}", "claim", "paper");
    for c in &columns {
        let _ = write!(line, " {c:<36}");
    }
    let _ = writeln!(s, "{}", line.trim_end());
    for r in rows {
        let mut line = format!("  {:<36} {:<30}", r.claim, r.paper);
        for c in &columns {
            let text = r
                .cells
                .iter()
                .find(|cell| cell.configuration == *c)
                .map_or_else(
                    || "-".to_string(),
                    |cell| {
                        format!(
                            "{} {}",
                            cell.measured,
                            if cell.holds { "yes" } else { "NO" }
                        )
                    },
                );
            let _ = write!(line, " {text:<36}");
        }
        let _ = writeln!(s, "{}", line.trim_end());
    }
    s
}

#[cfg(test)]
mod tests {
    use super::claims_table;
    use crate::analysis::claims::{Cell, ClaimRow};

    fn cell(configuration: &str, measured: &str, holds: bool) -> Cell {
        Cell {
            configuration: configuration.into(),
            measured: measured.into(),
            holds,
        }
    }

    /// A row with cells for some configurations only puts each cell under its own column
    /// (the integral-action claim is measured with true-state feedback alone).
    #[test]
    fn a_claims_cell_sits_under_its_own_configuration() {
        let rows = [
            ClaimRow {
                claim: "attitude control".into(),
                paper: "better than 2°".into(),
                cells: vec![
                    cell("paper's UKF", "max ≤ 2.8°", false),
                    cell("truth", "max ≤ 0.8°", true),
                ],
            },
            ClaimRow {
                claim: "integral action".into(),
                paper: "removes the error".into(),
                cells: vec![cell("truth", "final 3.5e-6 m", true)],
            },
        ];
        let text = claims_table(&rows);
        let lines: Vec<&str> = text.lines().skip(3).collect();
        // In characters: "°" and "≤" are two and three bytes.
        let column = |line: &str, what: &str| line[..line.find(what).expect(what)].chars().count();
        let truth = column(lines[0], "truth");
        assert_eq!(column(lines[1], "max ≤ 0.8° yes"), truth, "{text}");
        assert_eq!(column(lines[2], "final 3.5e-6 m yes"), truth, "{text}");
        assert_eq!(
            column(lines[2], "-"),
            column(lines[0], "paper's UKF"),
            "{text}"
        );
        assert!(lines.iter().all(|l| !l.ends_with(' ')));
    }
}
