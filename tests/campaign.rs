//! Campaigns: results independent of threads and shards, the region's edges, monotone
//! success curves, and the command line (sweep, shards, merge, bad input).

use muav_validate::campaign::report::{merge_shards, ShardFile};
use muav_validate::campaign::roa::monotone_within_band;
use muav_validate::campaign::{
    build_report, run_campaign, shard_file, CampaignSpec, Outcome, Shard, TrialResult,
};
use muav_validate::experiment::{load_experiment, Experiment};
use std::path::{Path, PathBuf};

mod common;
use std::process::Command;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The paper case with `criteria` and `campaign` tables, shortened to `duration`, written
/// into `dir` (URDF path made absolute).
fn campaign_file(dir: &Path, name: &str, duration: f64, criteria: &str, campaign: &str) -> PathBuf {
    let text = std::fs::read_to_string(manifest().join("experiments/paper_case.toml")).unwrap();
    let urdf = manifest().join("urdf/muav.urdf");
    let body = text[..text.find("[criteria]").unwrap()]
        .replace(
            "\"../urdf/muav.urdf\"",
            &format!("{:?}", urdf.display().to_string()),
        )
        .replace("duration = 20.0 ", &format!("duration = {duration} "))
        .replace("name = \"paper_case\"", &format!("name = \"{name}\""));
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!("{body}\n[criteria]\n{criteria}\n\n[campaign]\n{campaign}\n"),
    )
    .unwrap();
    path
}

fn load(path: &Path) -> (Experiment, CampaignSpec) {
    let exp = load_experiment(path).unwrap();
    let spec = CampaignSpec::from_experiment(&exp).unwrap();
    (exp, spec)
}

/// Criteria for the small campaigns that test the machinery rather than the controller: over
/// the last second of 4 s, 0.5 m, 10° and 5° bound what LQR-I leaves of 0.3 m / 10° offsets
/// (it settles them in about 7 s) with room for the UKF's noise, so the tests compare
/// outcomes away from the criteria's edges (the CI fixture with these bounds converges on
/// all 24 trials).
const LOOSE: &str = "from_time = 3.0\nmax_position_error = 0.5\nmax_attitude_error_deg = 10.0\nmax_joint_error_deg = 5.0";

/// Truth and UKF feedback, two channel studies and the combined one, 4 s trials.
fn small_campaign(dir: &Path) -> PathBuf {
    campaign_file(
        dir,
        "small",
        4.0,
        LOOSE,
        "samples = 4\nseed = 11\nbins = 2\ncontrollers = [\"lqr_i\"]\nfeedbacks = [\"truth\", \"estimate\"]\n\
         [campaign.offset]\nposition = [0.3, 0.0, 0.0]\nattitude_deg = [10.0, 0.0, 0.0]\ncombined = true\n\
         [campaign.mismatch]\ninertia = 0.05\n[campaign.reference]\njoints_deg = [5.0, 5.0]",
    )
}

#[test]
fn campaign_results_do_not_depend_on_threads_or_shards() {
    let dir = common::tempdir().unwrap();
    let (exp, spec) = load(&small_campaign(dir.path()));
    assert_eq!(spec.trial_count(), 3 * 4 * 2);
    let one = run_campaign(&exp, &spec, None, Some(1), &|| {}).unwrap();
    let two = run_campaign(&exp, &spec, None, Some(2), &|| {}).unwrap();
    assert_eq!(one, two, "1 and 2 threads differ");
    // Three shards, each through its JSON file, merged.
    let files: Vec<(PathBuf, ShardFile)> = (1..=3)
        .map(|k| {
            let s = Shard { index: k, count: 3 };
            let trials = run_campaign(&exp, &spec, Some(s), Some(2), &|| {}).unwrap();
            let f = shard_file(&exp, &spec, "fp", s, trials);
            let text = serde_json::to_string(&f).unwrap();
            (
                PathBuf::from(format!("shard{k}")),
                serde_json::from_str(&text).unwrap(),
            )
        })
        .collect();
    let (_, _, total, merged) = merge_shards(&files).unwrap();
    assert_eq!(total, one.len());
    assert_eq!(merged, one, "3 shards merged differ from one run");
    let a = serde_json::to_string(&build_report(&exp, &spec, "fp", &one)).unwrap();
    let b = serde_json::to_string(&build_report(&exp, &spec, "fp", &merged)).unwrap();
    assert_eq!(a, b);
    // Common random numbers: both configurations fly the same samples.
    for pair in one.chunks(2) {
        assert_eq!(pair[0].plan.offset, pair[1].plan.offset);
        assert_eq!(pair[0].plan.mismatch, pair[1].plan.mismatch);
    }
    // A missing shard is named, not silently dropped.
    let err = merge_shards(&files[..2]).unwrap_err().to_string();
    assert!(err.contains("missing"), "{err}");
}

fn all_finite(t: &TrialResult) -> bool {
    let mut v = vec![
        t.simulated,
        t.final_position_error,
        t.final_attitude_error,
        t.final_joint_error,
        t.peak_position_error,
        t.peak_attitude_error,
        t.peak_joint_error,
        t.saturation_time,
        t.plan.offset_size,
    ];
    v.extend(&t.plan.offset);
    v.extend(t.diverged_time);
    v.extend(t.settling_time);
    v.iter().all(|x| x.is_finite())
}

#[test]
fn offsets_inside_the_region_all_converge() {
    // 0.3 m, 10° and 20° offsets are well inside what LQR-I recovers from with the true state
    // (it flies the paper's 1.2 m and 35° in 7 s): every trial must meet 5 cm / 1° / 1° over
    // the last second of 10 s.
    let dir = common::tempdir().unwrap();
    let path = campaign_file(
        dir.path(),
        "inside",
        10.0,
        "from_time = 9.0\nmax_position_error = 0.05\nmax_attitude_error_deg = 1.0\nmax_joint_error_deg = 1.0",
        "samples = 8\nseed = 3\nbins = 2\ncontrollers = [\"lqr_i\"]\nfeedbacks = [\"truth\"]\n\
         [campaign.offset]\nposition = [0.3, 0.3, 0.3]\nattitude_deg = [10.0, 10.0, 10.0]\njoints_deg = [20.0, 20.0]\ncombined = true",
    );
    let (exp, spec) = load(&path);
    let trials = run_campaign(&exp, &spec, None, None, &|| {}).unwrap();
    assert_eq!(trials.len(), 9 * 8);
    for t in &trials {
        assert_eq!(
            t.outcome,
            Outcome::Converged,
            "trial {}: {t:?}",
            t.plan.index
        );
        assert!(all_finite(t));
        assert!(t.settling_time.is_some());
    }
}

#[test]
fn offsets_far_outside_are_reported_diverged_without_nan() {
    // Rolled 70° and spinning at 1500°/s about the roll axis: no thrust limit can catch it
    // before it passes the 80° divergence bound.
    let dir = common::tempdir().unwrap();
    let path = campaign_file(
        dir.path(),
        "outside",
        4.0,
        LOOSE,
        "samples = 6\nseed = 5\nbins = 1\ncontrollers = [\"lqr\", \"lqr_i\"]\nfeedbacks = [\"truth\", \"estimate\"]\n\
         [campaign.offset]\nattitude_deg = [70.0, 0.0, 0.0]\nattitude_rate_deg = [1500.0, 0.0, 0.0]\ncombined = true",
    );
    let (exp, spec) = load(&path);
    let trials = run_campaign(&exp, &spec, None, None, &|| {}).unwrap();
    let combined: Vec<&TrialResult> = trials.iter().filter(|t| t.plan.study == 2).collect();
    let big: Vec<&&TrialResult> = combined
        .iter()
        .filter(|t| t.plan.offset_size > 0.9)
        .collect();
    assert!(!big.is_empty());
    for t in big {
        assert_eq!(
            t.outcome,
            Outcome::Diverged,
            "trial {}: {t:?}",
            t.plan.index
        );
        assert!(t.diverged_time.unwrap() < 4.0);
        assert!(t
            .diverged_channel
            .as_deref()
            .is_some_and(|c| c == "phi" || c == "theta" || c == "-"));
    }
    for t in &trials {
        assert!(
            all_finite(t),
            "trial {} has a non-finite number: {t:?}",
            t.plan.index
        );
    }
    let json = serde_json::to_string(&trials).unwrap();
    assert!(!json.contains("NaN") && !json.contains("inf"));
}

#[test]
fn success_rate_falls_with_yaw_offset_within_its_band() {
    // Reference campaign: LQR-I with the true state from yaw offsets up to 180°. Yaw's only
    // actuator is the rotors' drag torque, so small offsets settle and large ones saturate
    // the rotors; the curve must fall within its 95 % band.
    let dir = common::tempdir().unwrap();
    let path = campaign_file(
        dir.path(),
        "yaw_sweep",
        20.0,
        "from_time = 15.0\nmax_position_error = 0.10\nmax_attitude_error_deg = 3.0\nmax_joint_error_deg = 2.0",
        "samples = 20\nseed = 2017\nbins = 4\ncontrollers = [\"lqr_i\"]\nfeedbacks = [\"truth\"]\n\
         [campaign.offset]\nattitude_deg = [0.0, 0.0, 180.0]",
    );
    let (exp, spec) = load(&path);
    let trials = run_campaign(&exp, &spec, None, None, &|| {}).unwrap();
    let report = build_report(&exp, &spec, "fp", &trials);
    let curve = &report.curves[0];
    let rates: Vec<f64> = curve.bins.iter().map(|b| b.rate).collect();
    assert_eq!(
        rates[0], 1.0,
        "small yaw offsets must all converge: {rates:?}"
    );
    assert!(
        *rates.last().unwrap() < 1.0,
        "the sweep never leaves the region: {rates:?}"
    );
    assert!(monotone_within_band(curve), "{rates:?}");
    assert!(curve
        .largest_offset_95
        .is_some_and(|r| r > 0.0 && r < std::f64::consts::PI));
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_muav-validate"))
}

#[test]
fn sweep_shards_and_merge_on_the_command_line_give_the_single_run_report() {
    let dir = common::tempdir().unwrap();
    let path = small_campaign(dir.path());
    let single = dir.path().join("single");
    let out = bin()
        .args(["sweep", "--quiet", "--threads", "2", "--experiment"])
        .arg(&path)
        .arg("--out")
        .arg(&single)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for ext in ["campaign.json", "trials.csv", "curves.csv", "campaign.rrd"] {
        let f = single.join(format!("small.{ext}"));
        assert!(
            std::fs::metadata(&f).map(|m| m.len() > 0).unwrap_or(false),
            "{f:?}"
        );
    }
    let shards = dir.path().join("shards");
    for k in 1..=3 {
        let out = bin()
            .args([
                "sweep",
                "--quiet",
                "--threads",
                "1",
                "--shard",
                &format!("{k}/3"),
                "--experiment",
            ])
            .arg(&path)
            .arg("--out")
            .arg(&shards)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let merged = dir.path().join("merged");
    let mut cmd = bin();
    cmd.args(["merge", "--experiment"])
        .arg(&path)
        .arg("--out")
        .arg(&merged);
    for k in 1..=3 {
        cmd.arg(shards.join(format!("small.shard-{k}-of-3.json")));
    }
    let out = cmd.output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = std::fs::read(single.join("small.campaign.json")).unwrap();
    let b = std::fs::read(merged.join("small.campaign.json")).unwrap();
    assert!(a == b, "merged results differ from the single run");
    assert_eq!(
        std::fs::read(single.join("small.trials.csv")).unwrap(),
        std::fs::read(merged.join("small.trials.csv")).unwrap()
    );
    // Merging two of three shards names what is missing and exits 2.
    let out = bin()
        .args(["merge", "--experiment"])
        .arg(&path)
        .arg("--out")
        .arg(&merged)
        .arg(shards.join("small.shard-1-of-3.json"))
        .arg(shards.join("small.shard-2-of-3.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
}

#[test]
fn bad_campaign_input_exits_2_and_names_the_key() {
    let dir = common::tempdir().unwrap();
    let cases = [
        ("samples = 4\nbogus = 1", "bogus"),
        ("samples = 0", "campaign.samples"),
        (
            "samples = 4\n[campaign.offset]\nattitude_deg = [85.0, 0.0, 0.0]",
            "campaign.offset.attitude_deg",
        ),
        (
            "samples = 4\n[campaign.offset]\njoints_deg = [0.0, 80.0]",
            "campaign.offset.joints_deg",
        ),
        (
            "samples = 4\n[campaign.mismatch]\nbase_mass = 1.5",
            "campaign.mismatch.base_mass",
        ),
        ("samples = 4\nsampling = \"halton\"", "halton"),
    ];
    for (i, (table, needle)) in cases.iter().enumerate() {
        let path = campaign_file(dir.path(), &format!("bad{i}"), 4.0, LOOSE, table);
        let out = bin()
            .args(["sweep", "--quiet", "--experiment"])
            .arg(&path)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{table}: {err}");
        assert!(err.contains(needle), "{table}: {err}");
        assert!(err.contains(&format!("bad{i}.toml")), "{err}");
    }
    // An experiment without [campaign], and a bad shard.
    let out = bin()
        .args(["sweep", "--experiment"])
        .arg(manifest().join("experiments/paper_case.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no [campaign] section"));
    let path = small_campaign(dir.path());
    let out = bin()
        .args(["sweep", "--shard", "4/3", "--experiment"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("1 ≤ K ≤ N"));
}

#[test]
fn a_campaign_without_offsets_is_one_nominal_study_from_the_reference_hover() {
    let dir = common::tempdir().unwrap();
    let path = campaign_file(
        dir.path(),
        "nominal",
        4.0,
        LOOSE,
        "samples = 3\nseed = 9\nbins = 1\ncontrollers = [\"lqr_i\"]\nfeedbacks = [\"truth\"]\n\
         [campaign.mismatch]\nbase_mass = 0.02\nyaw_coefficient = 0.1",
    );
    let (exp, spec) = load(&path);
    let trials = run_campaign(&exp, &spec, None, Some(1), &|| {}).unwrap();
    let report = build_report(&exp, &spec, "fp", &trials);
    assert_eq!(report.studies, vec!["nominal".to_string()]);
    for t in &trials {
        assert!(t.plan.offset.iter().all(|v| *v == 0.0) && t.plan.offset_size == 0.0);
        assert!(t.plan.mismatch.base_mass != 1.0 && t.plan.mismatch.link_mass == 1.0);
    }
    let c = &report.curves[0];
    assert_eq!(c.largest_offset_95, None);
    assert_eq!(c.pooled_trials, 3, "the nominal study pools every trial");
}

/// A campaign draws plant-side effects like mismatch factors: each trial flies its own rotor
/// time constant, and the outcomes split where `margins` puts the paper case's limit on
/// true-state feedback (98–99 ms: converged below 90 ms, failed above 110 ms). Every trial
/// starts 5–10 cm off the reference: a loop past its margin started exactly at its trim, with
/// its actuators at the trim too, has nothing to grow from within 20 s.
#[test]
fn a_campaign_over_rotor_lag_splits_at_the_margin() {
    let dir = common::tempdir().unwrap();
    let criteria = "from_time = 15.0\nmax_position_error = 0.05\nmax_attitude_error_deg = 2.0\n\
                    max_joint_error_deg = 1.0";
    let path = campaign_file(
        dir.path(),
        "lag",
        20.0,
        criteria,
        "samples = 6\nseed = 3\nbins = 1\ncontrollers = [\"lqr_i\"]\nfeedbacks = [\"truth\"]\n\
         [campaign.offset]\nposition = [0.1, 0.0, 0.0]\n\
         [campaign.effects]\nrotor_time_constant = [0.0, 0.3]",
    );
    let (exp, spec) = load(&path);
    let trials = run_campaign(&exp, &spec, None, Some(2), &|| {}).unwrap();
    let mut seen = (false, false);
    for t in &trials {
        let (effect, tau) = t.plan.effects[0];
        assert_eq!(
            effect,
            muav_validate::analysis::margins::Effect::RotorTimeConstant
        );
        assert!((0.0..=0.3).contains(&tau));
        if tau < 0.09 {
            assert_eq!(t.outcome, Outcome::Converged, "τ = {tau}");
            seen.0 = true;
        } else if tau > 0.11 {
            assert_ne!(t.outcome, Outcome::Converged, "τ = {tau}");
            seen.1 = true;
        }
    }
    assert!(seen.0 && seen.1, "both sides of the margin sampled");
    let csv = muav_validate::campaign::report::trials_csv(
        &muav_validate::vehicle::state::StateLayout::new(4, 2),
        &trials,
    );
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",rotor_time_constant [s]"));
    // An unknown effect is refused, naming it.
    let bad = campaign_file(
        dir.path(),
        "bad_effect",
        20.0,
        criteria,
        "samples = 2\n[campaign.effects]\nrotor_lag = [0.0, 0.1]",
    );
    let exp = load_experiment(&bad).unwrap();
    let err = CampaignSpec::from_experiment(&exp).unwrap_err().to_string();
    assert!(err.contains("campaign.effects.rotor_lag"), "{err}");
}

/// A campaign killed after k of its N trials (k seeded; the journal holds them plus a torn
/// line, as a SIGKILL mid-write leaves it) and resumed with `--resume` writes byte-identical
/// `campaign.json` and `trials.csv` (a shard: its shard file) to an uninterrupted run's, for
/// 1 and 2 threads and for a shard; the journal is gone afterwards.
#[test]
fn a_killed_campaign_resumed_gives_byte_identical_files() {
    use muav_validate::campaign::journal::{Journal, JournalHeader};
    use muav_validate::campaign::report::fingerprint;
    let file = manifest().join("tests/data/ci_campaign.toml");
    let exp = load_experiment(&file).unwrap();
    let spec = CampaignSpec::from_experiment(&exp).unwrap();
    let sweep = |dir: &Path, threads: &str, shard: Option<&str>, resume: bool| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_muav-validate"));
        cmd.args(["sweep", "--quiet", "--threads", threads, "--experiment"])
            .arg(&file)
            .arg("--out")
            .arg(dir);
        if let Some(s) = shard {
            cmd.args(["--shard", s]);
        }
        if resume {
            cmd.arg("--resume");
        }
        let out = cmd.output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let mut seed: u64 = 2017;
    for (threads, shard) in [("1", None), ("2", None), ("1", Some("2/3"))] {
        let full = common::tempdir().unwrap();
        sweep(full.path(), threads, shard, false);
        let (outputs, trials): (Vec<String>, Vec<TrialResult>) = match shard {
            None => {
                let text =
                    std::fs::read_to_string(full.path().join("ci_campaign.campaign.json")).unwrap();
                let r: muav_validate::campaign::CampaignResults =
                    serde_json::from_str(&text).unwrap();
                (
                    vec![
                        "ci_campaign.campaign.json".into(),
                        "ci_campaign.trials.csv".into(),
                    ],
                    r.trials,
                )
            }
            Some(_) => {
                let name = "ci_campaign.shard-2-of-3.json".to_string();
                let text = std::fs::read_to_string(full.path().join(&name)).unwrap();
                let f: ShardFile = serde_json::from_str(&text).unwrap();
                (vec![name], f.trials)
            }
        };
        // The killed run: k whole trials journaled, then a torn line.
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let k = (seed >> 33) as usize % trials.len();
        let killed = common::tempdir().unwrap();
        let parsed = shard.map(|s| muav_validate::campaign::Shard::parse(s).unwrap());
        let journal = killed.path().join(match parsed {
            Some(s) => format!("ci_campaign.shard-{}-of-{}.journal", s.index, s.count),
            None => "ci_campaign.journal".into(),
        });
        let header = JournalHeader::new(
            "ci_campaign",
            &fingerprint(&exp).unwrap(),
            spec.trial_count(),
            parsed,
        );
        let j = Journal::create(&journal, &header).unwrap();
        for t in trials.iter().rev().take(k) {
            j.append(t).unwrap();
        }
        drop(j);
        let torn = serde_json::to_string(&trials[0]).unwrap();
        let mut text = std::fs::read_to_string(&journal).unwrap();
        text.push_str(&torn[..torn.len() / 2]);
        std::fs::write(&journal, text).unwrap();
        let said = sweep(killed.path(), threads, shard, true);
        assert!(
            said.contains(&format!("{k} of {} trials already finished", trials.len())),
            "{said}"
        );
        for name in &outputs {
            let a = std::fs::read(full.path().join(name)).unwrap();
            let b = std::fs::read(killed.path().join(name)).unwrap();
            assert!(
                a == b,
                "{name} differs after resuming from {k} of {} trials",
                trials.len()
            );
        }
        assert!(!journal.exists(), "the journal outlived the final files");
        println!(
            "threads {threads}, shard {shard:?}: resumed from {k} of {} trials, identical",
            trials.len()
        );
    }
}

/// The journal's trials are taken, not run again: a journaled trial carrying a marker value
/// comes out with it (so the byte-identical resume above cannot be a rerun of everything).
#[test]
fn a_resumed_campaign_takes_the_journaled_trials() {
    use muav_validate::campaign::journal::{Journal, JournalHeader};
    use muav_validate::campaign::report::fingerprint;
    let file = manifest().join("tests/data/ci_campaign.toml");
    let exp = load_experiment(&file).unwrap();
    let spec = CampaignSpec::from_experiment(&exp).unwrap();
    let shard = muav_validate::campaign::Shard::parse("3/3").unwrap();
    let trials = run_campaign(&exp, &spec, Some(shard), None, &|| {}).unwrap();
    let dir = common::tempdir().unwrap();
    let header = JournalHeader::new(
        "ci_campaign",
        &fingerprint(&exp).unwrap(),
        spec.trial_count(),
        Some(shard),
    );
    let j = Journal::create(
        &dir.path().join("ci_campaign.shard-3-of-3.journal"),
        &header,
    )
    .unwrap();
    let mut marked = trials[1].clone();
    marked.final_position_error = 1234.5;
    j.append(&marked).unwrap();
    drop(j);
    let out = Command::new(env!("CARGO_BIN_EXE_muav-validate"))
        .args([
            "sweep",
            "--quiet",
            "--resume",
            "--shard",
            "3/3",
            "--experiment",
        ])
        .arg(&file)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.path().join("ci_campaign.shard-3-of-3.json")).unwrap();
    let f: ShardFile = serde_json::from_str(&text).unwrap();
    assert_eq!(f.trials.len(), trials.len());
    assert_eq!(f.trials[1].final_position_error, 1234.5);
    assert_eq!(f.trials[0], trials[0]);
}

/// A journal from a different experiment file or vehicle (another fingerprint) is refused
/// with exit 2, naming both.
#[test]
fn a_journal_of_another_experiment_is_refused() {
    use muav_validate::campaign::journal::{Journal, JournalHeader};
    let file = manifest().join("tests/data/ci_campaign.toml");
    let exp = load_experiment(&file).unwrap();
    let spec = CampaignSpec::from_experiment(&exp).unwrap();
    let dir = common::tempdir().unwrap();
    let header = JournalHeader::new("ci_campaign", "0123456789abcdef", spec.trial_count(), None);
    Journal::create(&dir.path().join("ci_campaign.journal"), &header).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_muav-validate"))
        .args(["sweep", "--quiet", "--resume", "--experiment"])
        .arg(&file)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("ci_campaign.journal") && err.contains("0123456789abcdef"),
        "{err}"
    );
    assert!(!dir.path().join("ci_campaign.campaign.json").exists());
}
