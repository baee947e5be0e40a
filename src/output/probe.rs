//! Whether an output directory takes a file, checked before a run starts, so that a run of
//! minutes is not lost to an output it cannot write.

use std::path::Path;

/// Writes and removes an empty probe file in `dir`; the error is the operating system's.
pub fn probe_writable(dir: &Path) -> std::io::Result<()> {
    let probe = dir.join(format!(".muav-validate-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}
