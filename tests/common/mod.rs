//! Helpers shared by the integration tests (each test binary includes this module).
#![allow(dead_code)]

use muav_validate::experiment::{load_experiment, Experiment};
use std::path::{Path, PathBuf};

/// Inputs about hover for the paper's vehicle: four thrusts in [5, 15) N, then two joint
/// torques in [−0.5, 0.5) N·m, drawn in that order.
pub fn random_hover_inputs(rng: &mut impl rand::Rng) -> Vec<f64> {
    (0..6)
        .map(|i| {
            if i < 4 {
                rng.random_range(5.0..15.0)
            } else {
                rng.random_range(-0.5..0.5)
            }
        })
        .collect()
}

/// A path inside the crate.
pub fn manifest(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// An experiment of `experiments/` by file name.
pub fn experiment(name: &str) -> Experiment {
    load_experiment(&manifest("experiments").join(name)).unwrap()
}

/// FNV-1a over 64-bit words: a digest of exact floating-point results (bit patterns), so
/// that any change of any bit of any value changes it.
#[derive(Clone, Copy, Debug)]
pub struct Digest(pub u64);

impl Default for Digest {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    pub fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub fn f64(&mut self, v: f64) {
        self.word(v.to_bits());
    }
    pub fn slice(&mut self, v: &[f64]) {
        self.word(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }
    pub fn rows(&mut self, rows: &[Vec<f64>]) {
        self.word(rows.len() as u64);
        for r in rows {
            self.slice(r);
        }
    }
    pub fn text(&mut self, s: &str) {
        self.word(s.len() as u64);
        for b in s.bytes() {
            self.word(u64::from(b));
        }
    }
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// A temporary directory removed when dropped (a unique name under the system's temporary
/// directory: process id, a counter and the time).
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fresh temporary directory.
pub fn tempdir() -> std::io::Result<TempDir> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let path = std::env::temp_dir().join(format!(
        "muav-validate-test-{}-{}-{nanos}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&path)?;
    Ok(TempDir(path))
}

/// Each of `cases` (text found in `experiments/<file>`, what it becomes, the key the error
/// must name) edited into a copy of the experiment (its `../urdf/` paths made absolute) and
/// run: exit 2, with the key and the file named on stderr.
pub fn assert_edits_exit_2_naming_the_key(file: &str, cases: &[(&str, &str, &str)]) {
    let text = std::fs::read_to_string(manifest("experiments").join(file)).unwrap();
    let dir = tempdir().unwrap();
    for (from, to, key) in cases {
        assert!(text.contains(from), "{from}");
        let path = dir.path().join("bad.toml");
        let edited = text
            .replacen(from, to, 1)
            .replace("../urdf/", &format!("{}/", manifest("urdf").display()));
        std::fs::write(&path, edited).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_muav-validate"))
            .args(["run", "--experiment"])
            .arg(&path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains(key) && err.contains("bad.toml"), "{to}: {err}");
    }
}
pub mod random_vehicle;
