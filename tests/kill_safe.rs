//! Kill-safe outputs: the main command and `sweep` are SIGKILLed at seeded random moments
//! (20 kills each). Afterwards every file under its final name is complete and valid:
//! recordings decode, JSON parses, CSVs have whole rows. A killed sweep resumed with
//! `--resume` gives the uninterrupted run's files byte for byte. Hidden files (the temporary
//! `.<name>.<pid>.tmp` renamed into place when complete, the writability probe) are not final
//! names and are ignored.

mod common;

use muav_validate::campaign::CampaignResults;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const KILLS: usize = 20;

fn manifest(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_muav-validate"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    c
}

/// A seeded stream of kill moments in [0, 1).
struct Moments(u64);
impl Moments {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Starts `cmd`, SIGKILLs it after `after` (unless it finished first); whether it was killed.
fn kill_after(mut cmd: Command, after: Duration) -> bool {
    let mut child = cmd.spawn().unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        if start.elapsed() >= after {
            child.kill().unwrap();
            child.wait().unwrap();
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Every file under a final name in `dir` (recursively) is complete: (checked, problems).
fn check_outputs(dir: &Path) -> (usize, Vec<String>) {
    let mut checked = 0;
    let mut problems = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            // Hidden files are not final names: the temporary files renamed into place when
            // complete, and the writability probe.
            if name.starts_with('.') {
                continue;
            }
            checked += 1;
            let problem = if name.ends_with(".rrd") {
                muav_validate::output::rrd::read_recording(&p)
                    .err()
                    .map(|e| e.to_string())
            } else if name.ends_with(".campaign.json") {
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                serde_json::from_str::<CampaignResults>(&text)
                    .err()
                    .map(|e| e.to_string())
            } else if name.ends_with(".json") {
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                serde_json::from_str::<serde_json::Value>(&text)
                    .err()
                    .map(|e| e.to_string())
            } else if name.ends_with(".csv") {
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                let fields = |l: &str| l.split(',').count();
                let mut lines = text.lines();
                let header = lines.next().map(fields).unwrap_or(0);
                if !text.ends_with('\n') || header == 0 {
                    Some("not ended by a newline".into())
                } else {
                    lines
                        .position(|l| fields(l) != header)
                        .map(|k| format!("row {} is not whole", k + 2))
                }
            } else if name.ends_with(".journal") {
                // Appended while running; --resume reads it (a torn last line is allowed).
                None
            } else {
                Some("an unexpected file".into())
            };
            if let Some(why) = problem {
                problems.push(format!("{}: {why}", p.display()));
            }
        }
    }
    (checked, problems)
}

fn timed(mut cmd: Command) -> Duration {
    let start = Instant::now();
    let status = cmd.status().unwrap();
    assert!(status.success() || status.code() == Some(1), "{status:?}");
    start.elapsed()
}

/// The shorter of two uninterrupted runs (the first writes the reference outputs): the kill
/// moments are fractions of it, and a reference slowed by a passing load would put most of
/// them after the runs that follow have finished.
fn fastest_of_two(reference: &Path, cmd: impl Fn(&Path) -> Command) -> Duration {
    let again = common::tempdir().unwrap();
    timed(cmd(reference)).min(timed(cmd(again.path())))
}

#[test]
fn a_killed_main_command_leaves_only_complete_files() {
    let main = |out: &Path| {
        let mut c = bin();
        c.args([
            "--urdf",
            "urdf/muav.urdf",
            "--experiment",
            "experiments/hover_gust.toml",
            "--experiment",
            "experiments/arm_swing.toml",
            "--out",
        ])
        .arg(out.join("rec"))
        .arg("--csv")
        .arg(out.join("csv"));
        c
    };
    let reference = common::tempdir().unwrap();
    let full = fastest_of_two(reference.path(), main);
    let mut moments = Moments(11);
    let (mut killed, mut files) = (0, 0);
    for _ in 0..KILLS {
        let dir = common::tempdir().unwrap();
        killed += usize::from(kill_after(main(dir.path()), full.mul_f64(moments.next())));
        let (n, problems) = check_outputs(dir.path());
        files += n;
        assert!(problems.is_empty(), "{problems:?}");
    }
    println!(
        "main command: {killed} of {KILLS} runs killed, {files} files under final names, all valid"
    );
    assert!(
        killed >= KILLS / 2,
        "only {killed} runs were killed before finishing"
    );
}

#[test]
fn a_killed_sweep_leaves_only_complete_files_and_resumes_to_identical_results() {
    let file = manifest("tests/data/ci_campaign.toml");
    let sweep = |out: &Path, resume: bool| {
        let mut c = bin();
        c.args(["sweep", "--quiet", "--threads", "2", "--experiment"])
            .arg(&file)
            .arg("--out")
            .arg(out);
        if resume {
            c.arg("--resume");
        }
        c
    };
    let reference = common::tempdir().unwrap();
    let full = fastest_of_two(reference.path(), |out| sweep(out, false));
    let outputs = ["ci_campaign.campaign.json", "ci_campaign.trials.csv"];
    let mut moments = Moments(7);
    let (mut killed, mut files) = (0, 0);
    for _ in 0..KILLS {
        let dir = common::tempdir().unwrap();
        killed += usize::from(kill_after(
            sweep(dir.path(), false),
            full.mul_f64(moments.next()),
        ));
        let (n, problems) = check_outputs(dir.path());
        files += n;
        assert!(problems.is_empty(), "{problems:?}");
        let status = sweep(dir.path(), true).status().unwrap();
        assert!(status.success(), "resume: {status:?}");
        for name in outputs {
            let a = std::fs::read(reference.path().join(name)).unwrap();
            let b = std::fs::read(dir.path().join(name)).unwrap();
            assert!(a == b, "{name} differs after a kill and --resume");
        }
    }
    println!("sweep: {killed} of {KILLS} runs killed, {files} files under final names, all valid, every resume identical");
    assert!(
        killed >= KILLS / 2,
        "only {killed} runs were killed before finishing"
    );
}
