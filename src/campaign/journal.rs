//! The campaign journal: every finished trial appended as one line of JSON, written, flushed
//! and synced before the next is recorded, so that a killed `sweep` loses only the trials in
//! flight and `sweep --resume` runs only the ones missing.
//!
//! The first line is a [`JournalHeader`] (the experiment's fingerprint, the trial count and
//! the shard): a journal from another experiment file, another vehicle or another shard is
//! refused. A torn last line (the process killed while writing it) is ignored, cut off, and
//! that trial run again. Trials are pure functions of the file and their index and JSON
//! floats round-trip exactly, so a resumed campaign's files are identical to an uninterrupted
//! run's.

use super::report::Shard;
use super::trial::TrialResult;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Format tag of the first line.
pub const FORMAT: &str = "muav-validate campaign journal 1";

/// What a journal belongs to.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JournalHeader {
    /// Format tag: `FORMAT`.
    pub format: String,
    /// Name of the experiment.
    pub experiment: String,
    /// FNV-1a of the experiment file and the URDFs it names ([`super::report::fingerprint`]).
    pub fingerprint: String,
    /// Number of trials of the whole campaign.
    pub total_trials: usize,
    /// The shard the journal records (`None`: every trial).
    pub shard: Option<Shard>,
}

impl JournalHeader {
    /// The header of a journal of `experiment` with `fingerprint`, `total_trials` and `shard`, in
    /// the current format.
    pub fn new(
        experiment: &str,
        fingerprint: &str,
        total_trials: usize,
        shard: Option<Shard>,
    ) -> Self {
        Self {
            format: FORMAT.into(),
            experiment: experiment.into(),
            fingerprint: fingerprint.into(),
            total_trials,
            shard,
        }
    }
}

/// Why a journal cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// Reading, writing or syncing the journal at `path` failed: `reason`.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The journal file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The file at `path` does not start with a journal header of this format: `reason`.
    #[error("{}: not a campaign journal: {reason}", path.display())]
    NotAJournal {
        /// The journal file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The journal belongs to another experiment, fingerprint, trial count or shard.
    #[error("{}: this journal is of {theirs}, not of {ours} (the experiment file, its URDFs or the shard changed): delete it or run without --resume", path.display())]
    Foreign {
        /// The journal file.
        path: PathBuf,
        /// What the journal's header describes.
        theirs: String,
        /// What the running campaign's header describes.
        ours: String,
    },
    /// A line is not a trial of this campaign (and not a torn last line).
    #[error("{}: line {line}: {reason}", path.display())]
    Corrupt {
        /// The journal file.
        path: PathBuf,
        /// 1-based line number in the file.
        line: usize,
        /// What is wrong with the line.
        reason: String,
    },
}

/// An open journal, appended to by the campaign's worker threads.
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> JournalError + '_ {
    move |e| JournalError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn describe(h: &JournalHeader) -> String {
    let shard = h
        .shard
        .map(|s| format!(", shard {}/{}", s.index, s.count))
        .unwrap_or_default();
    format!(
        "'{}' (fingerprint {}, {} trials{shard})",
        h.experiment, h.fingerprint, h.total_trials
    )
}

impl Journal {
    /// Starts a new journal at `path` (replacing any), with its header line synced.
    pub fn create(path: &Path, header: &JournalHeader) -> Result<Self, JournalError> {
        let mut file = std::fs::File::create(path).map_err(io(path))?;
        let line = serde_json::to_string(header).map_err(|e| JournalError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        file.write_all(format!("{line}\n").as_bytes())
            .and_then(|_| file.sync_all())
            .map_err(io(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            file: Mutex::new(file),
        })
    }

    /// Opens the journal at `path` to go on with it: checks its header against `header`,
    /// reads every whole trial line, cuts off a torn last line, and returns the trials
    /// finished (by index). A missing file starts a new journal.
    pub fn resume(
        path: &Path,
        header: &JournalHeader,
    ) -> Result<(Self, BTreeMap<usize, TrialResult>), JournalError> {
        let text = match std::fs::read(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok((Self::create(path, header)?, BTreeMap::new()))
            }
            Err(e) => return Err(io(path)(e)),
        };
        let text = String::from_utf8_lossy(&text);
        let mut lines = text.split_inclusive('\n');
        let first = lines.next().unwrap_or_default();
        let theirs: JournalHeader =
            serde_json::from_str(first.trim_end()).map_err(|e| JournalError::NotAJournal {
                path: path.to_path_buf(),
                reason: format!("the first line is not a journal header: {e}"),
            })?;
        if theirs.format != FORMAT {
            return Err(JournalError::NotAJournal {
                path: path.to_path_buf(),
                reason: format!("format \"{}\", expected \"{FORMAT}\"", theirs.format),
            });
        }
        if &theirs != header {
            return Err(JournalError::Foreign {
                path: path.to_path_buf(),
                theirs: describe(&theirs),
                ours: describe(header),
            });
        }
        let mut done = BTreeMap::new();
        let mut good = first.len();
        let all: Vec<&str> = lines.collect();
        for (k, line) in all.iter().enumerate() {
            let last = k + 1 == all.len();
            let parsed = if line.ends_with('\n') {
                serde_json::from_str::<TrialResult>(line.trim_end()).ok()
            } else {
                None
            };
            match parsed {
                Some(t) if t.plan.index < header.total_trials => {
                    done.insert(t.plan.index, t);
                    good += line.len();
                }
                // Killed while writing: the trial runs again.
                None if last => break,
                _ => {
                    return Err(JournalError::Corrupt {
                        path: path.to_path_buf(),
                        line: k + 2,
                        reason: "not a trial of this campaign (only the last line may be torn)"
                            .into(),
                    })
                }
            }
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io(path))?;
        file.set_len(good as u64)
            .and_then(|_| file.sync_all())
            .map_err(io(path))?;
        let mut file = file;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::End(0)).map_err(io(path))?;
        Ok((
            Self {
                path: path.to_path_buf(),
                file: Mutex::new(file),
            },
            done,
        ))
    }

    /// Appends one finished trial: written, flushed and synced before it returns.
    pub fn append(&self, trial: &TrialResult) -> Result<(), JournalError> {
        let line = serde_json::to_string(trial).map_err(|e| JournalError::Io {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        let mut file = self.file.lock().unwrap_or_else(|p| p.into_inner());
        file.write_all(format!("{line}\n").as_bytes())
            .and_then(|_| file.sync_data())
            .map_err(io(&self.path))
    }

    /// The journal's file path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> JournalHeader {
        JournalHeader::new("demo", "00ff", 4, None)
    }

    #[test]
    fn a_missing_journal_starts_empty_and_a_foreign_or_corrupt_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("muav-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("demo.journal");
        let _ = std::fs::remove_file(&path);
        let (_, done) = Journal::resume(&path, &header()).unwrap();
        assert!(done.is_empty());
        let mut other = header();
        other.fingerprint = "beef".into();
        assert!(matches!(
            Journal::resume(&path, &other),
            Err(JournalError::Foreign { .. })
        ));
        // A bad line that is not the last one: not a kill mid-write, refused.
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("{text}{{\"not\": 1}}\n{{\"torn")).unwrap();
        assert!(matches!(
            Journal::resume(&path, &header()),
            Err(JournalError::Corrupt { line: 2, .. })
        ));
        std::fs::write(&path, "hello\n").unwrap();
        assert!(matches!(
            Journal::resume(&path, &header()),
            Err(JournalError::NotAJournal { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
