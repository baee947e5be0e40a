//! CSV export of a run: one row per recorded sample with time, true state, estimate (with
//! the filter's extra states: disturbance, sensor biases), reference, inputs and
//! measurements, named with units in the header; and the atomic file writing every result
//! file goes through (a temporary file beside the destination, renamed when complete).

use crate::control::trim::InputLimits;
use crate::experiment::Experiment;
use crate::run::RunOutcome;
use std::io::Write;
use std::path::Path;

/// Writes the CSV of `outcome` to `path`.
pub fn write_csv(exp: &Experiment, outcome: &RunOutcome, path: &Path) -> std::io::Result<()> {
    let layout = exp.plant_vehicle.layout();
    let limits = InputLimits::from_vehicle(&exp.plant_vehicle);
    let est = outcome.engine.estimation.as_ref();
    // Measurements taken at every sample (sensors at the sample rate), one column each.
    let sensors: Vec<&crate::sim::trace::SensorTrace> = outcome
        .engine
        .measurements
        .iter()
        .filter(|m| m.time.len() == outcome.engine.time.len())
        .collect();
    write_atomically(path, |w| {
        let mut header = vec!["time [s]".to_string()];
        let col = |prefix: &str, i: usize| {
            format!(
                "{prefix}_{} [{}]",
                layout.channel_name(i),
                layout.channel_unit(i)
            )
        };
        header.extend((0..layout.nx()).map(|i| col("true", i)));
        if let Some(e) = est {
            header.extend((0..layout.nx()).map(|i| col("estimate", i)));
            header.extend((0..layout.nx()).map(|i| {
                format!(
                    "sigma_{} [{}]",
                    layout.channel_name(i),
                    layout.channel_unit(i)
                )
            }));
            // The filter's extra states (disturbance, sensor biases) and their σ.
            for prefix in ["estimate", "sigma"] {
                header.extend(
                    e.augmented_names
                        .iter()
                        .zip(&e.augmented_units)
                        .map(|(n, u)| format!("{prefix}_{n} [{u}]")),
                );
            }
        }
        header.extend((0..layout.nx()).map(|i| col("reference", i)));
        header.extend(limits.names.iter().enumerate().map(|(j, n)| {
            format!(
                "input_{n} [{}]",
                if j < layout.joint_input(0) {
                    "N"
                } else {
                    "N m"
                }
            )
        }));
        for m in &sensors {
            header.extend(
                m.channels
                    .iter()
                    .map(|c| format!("measured_{} [{}]", c.name, c.unit)),
            );
        }
        writeln!(w, "{}", header.join(","))?;
        let tr = &outcome.engine;
        for k in 0..tr.time.len() {
            let mut row: Vec<String> = vec![format!("{}", tr.time[k])];
            row.extend(tr.truth[k].iter().map(|v| format!("{v:e}")));
            if let Some(e) = est {
                row.extend(e.estimate[k].iter().map(|v| format!("{v:e}")));
                row.extend(
                    e.variance[k]
                        .iter()
                        .map(|v| format!("{:e}", v.max(0.0).sqrt())),
                );
                row.extend(e.augmented[k].iter().map(|v| format!("{v:e}")));
                row.extend(
                    e.augmented_variance[k]
                        .iter()
                        .map(|v| format!("{:e}", v.max(0.0).sqrt())),
                );
            }
            row.extend(tr.setpoint[k].iter().map(|v| format!("{v:e}")));
            row.extend(tr.inputs[k].iter().map(|v| format!("{v:e}")));
            for m in &sensors {
                row.extend(m.values[k].iter().map(|v| {
                    if v.is_nan() {
                        String::new()
                    } else {
                        format!("{v:e}")
                    }
                }));
            }
            writeln!(w, "{}", row.join(","))?;
        }
        Ok(())
    })
}

/// Writes `path` completely or not at all: `write` fills a buffered temporary file beside
/// it, which is flushed and renamed over `path` only if every write succeeded.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "output".into());
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut w)?;
        w.flush()
    })();
    match result.and_then(|()| std::fs::rename(&tmp, path)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}
