//! Fuzzed inputs: generated mutations of the shipped experiment, campaign and URDF files
//! (truncations, swapped types, huge and non-finite numbers, missing and duplicated lines and
//! elements, renamed keys, deep nesting). Every case either loads or is refused with an error
//! naming the file, and never panics; a URDF that loads describes a physical vehicle.
//!
//! CI runs 2,000 cases per kind; `cargo test --release --test fuzz_inputs -- --ignored`
//! runs 100,000 (the long run, by hand).

use muav_validate::campaign::CampaignSpec;
use muav_validate::experiment::parse_experiment;
use muav_validate::vehicle::{parse_urdf, Vehicle};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn manifest(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The valid files the mutations start from.
fn seeds(kind: Kind) -> &'static [String] {
    static TOML: OnceLock<Vec<String>> = OnceLock::new();
    static URDF: OnceLock<Vec<String>> = OnceLock::new();
    let read = |dirs: &[&str], ext: &str| -> Vec<String> {
        let mut out = Vec::new();
        for d in dirs {
            let mut files: Vec<PathBuf> = std::fs::read_dir(manifest(d))
                .unwrap()
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == ext))
                .collect();
            files.sort();
            out.extend(files.iter().map(|f| std::fs::read_to_string(f).unwrap()));
        }
        out
    };
    match kind {
        Kind::Experiment => {
            TOML.get_or_init(|| read(&["experiments", "experiments/campaigns"], "toml"))
        }
        Kind::Urdf => URDF.get_or_init(|| read(&["urdf", "tests/data"], "urdf")),
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Experiment,
    Urdf,
}

/// Values a number is replaced with: huge, tiny, non-finite, negative, zero, and other types.
const REPLACEMENTS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "-0.0",
    "3",
    "123456789012345678901234567890",
    "\"abc\"",
    "[1, 2]",
    "true",
    "{}",
    "1e400",
    "",
];

#[derive(Clone, Debug)]
enum Mutation {
    /// Cut the text at this fraction of its length.
    Truncate(f64),
    /// Replace the k-th number (mod their count) with a replacement.
    Number(usize, usize),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Rename the k-th key (TOML) or element (XML).
    Rename(usize),
    /// Wrap the document in this many levels of nesting.
    Nest(usize),
    /// Insert a byte at a fraction of the length.
    Garbage(f64, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0..1.0f64).prop_map(Mutation::Truncate),
        (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(k, r)| Mutation::Number(k, r)),
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        any::<usize>().prop_map(Mutation::Rename),
        (1..2000usize).prop_map(Mutation::Nest),
        (0.0..1.0f64, any::<u8>()).prop_map(|(f, b)| Mutation::Garbage(f, b)),
    ]
}

fn boundary(text: &str, fraction: f64) -> usize {
    let mut i = ((text.len() as f64) * fraction) as usize;
    while i < text.len() && !text.is_char_boundary(i) {
        i += 1;
    }
    i.min(text.len())
}

/// Byte ranges of the numeric literals.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'+' | b'-'))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn apply(kind: Kind, text: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let pick = |k: usize| k % lines.len().max(1);
    match m {
        Mutation::Truncate(f) => text[..boundary(text, *f)].to_string(),
        Mutation::Number(k, r) => {
            let nums = numbers(text);
            if nums.is_empty() {
                return text.to_string();
            }
            let (s, e) = nums[k % nums.len()];
            format!("{}{}{}", &text[..s], REPLACEMENTS[*r], &text[e..])
        }
        Mutation::DeleteLine(k) if !lines.is_empty() => {
            let mut l = lines.clone();
            l.remove(pick(*k));
            l.join("\n")
        }
        Mutation::DuplicateLine(k) if !lines.is_empty() => {
            let mut l = lines.clone();
            l.insert(pick(*k), lines[pick(*k)]);
            l.join("\n")
        }
        Mutation::SwapLines(a, b) if !lines.is_empty() => {
            let mut l = lines.clone();
            l.swap(pick(*a), pick(*b));
            l.join("\n")
        }
        Mutation::Rename(k) => {
            let marker = match kind {
                Kind::Experiment => " =",
                Kind::Urdf => "<",
            };
            let spots: Vec<usize> = text.match_indices(marker).map(|(i, _)| i).collect();
            if spots.is_empty() {
                return text.to_string();
            }
            let i = spots[k % spots.len()];
            match kind {
                Kind::Experiment => format!("{}_x{}", &text[..i], &text[i..]),
                Kind::Urdf => format!("{}<x_{}", &text[..i], &text[i + 1..]),
            }
        }
        Mutation::Nest(n) => match kind {
            Kind::Experiment => format!("deep = {}{}\n{text}", "[".repeat(*n), "]".repeat(*n)),
            Kind::Urdf => format!("{}{text}{}", "<n>".repeat(*n), "</n>".repeat(*n)),
        },
        Mutation::Garbage(f, byte) => {
            let i = boundary(text, *f);
            let c = char::from(*byte);
            format!("{}{c}{}", &text[..i], &text[i..])
        }
        _ => text.to_string(),
    }
}

/// A vehicle that loaded must be physical: positive finite masses, inertias positive definite
/// and satisfying the triangle inequality, positive thrust limits.
fn physical(v: &Vehicle) -> Result<(), String> {
    for b in &v.bodies {
        let m = b.inertial.mass;
        if !(m.is_finite() && m > 0.0) {
            return Err(format!("{}: mass {m}", b.name));
        }
        let i = b.inertial.inertia;
        if i.iter().any(|x| !x.is_finite()) {
            return Err(format!("{}: non-finite inertia", b.name));
        }
        let e = i.symmetric_eigenvalues();
        let (a, b2, c) = (e[0], e[1], e[2]);
        let tol = 1e-9 * (a.abs() + b2.abs() + c.abs());
        if e.iter().any(|x| *x <= 0.0) || a + b2 < c - tol || a + c < b2 - tol || b2 + c < a - tol {
            return Err(format!("{}: inertia eigenvalues {a}, {b2}, {c}", b.name));
        }
    }
    for r in &v.rotors {
        if !(r.thrust_max.is_finite() && r.thrust_max > 0.0) {
            return Err(format!("{}: thrust_max {}", r.name, r.thrust_max));
        }
    }
    Ok(())
}

/// One case: loads or is refused naming the file; never panics. Ok(true) when refused.
fn check(kind: Kind, text: &str) -> Result<bool, TestCaseError> {
    let outcome = std::panic::catch_unwind(|| match kind {
        Kind::Experiment => {
            let path = manifest("experiments/fuzz_case.toml");
            match parse_experiment(text, &path) {
                Err(e) => {
                    let msg = e.to_string();
                    if !msg.contains("fuzz_case.toml") {
                        return Err(format!("the error does not name the file: {msg}"));
                    }
                    Ok(true)
                }
                Ok(exp) => {
                    if exp.initial_state.iter().any(|x| !x.is_finite()) || !exp.duration.is_finite()
                    {
                        return Err("loaded with a non-finite initial state or duration".into());
                    }
                    physical(&exp.model_vehicle)?;
                    physical(&exp.plant_vehicle)?;
                    if exp.campaign.is_some() {
                        if let Err(e) = CampaignSpec::from_experiment(&exp) {
                            if !e.to_string().contains("fuzz_case.toml") {
                                return Err(format!(
                                    "the campaign error does not name the file: {e}"
                                ));
                            }
                        }
                    }
                    Ok(false)
                }
            }
        }
        Kind::Urdf => match parse_urdf(text, Path::new("fuzz_case.urdf")) {
            Err(e) => {
                let msg = e.to_string();
                if !msg.contains("fuzz_case.urdf") {
                    return Err(format!("the error does not name the file: {msg}"));
                }
                Ok(true)
            }
            Ok(v) => physical(&v).map(|_| false),
        },
    });
    match outcome {
        Err(_) => Err(TestCaseError::fail("panicked")),
        Ok(Err(problem)) => Err(TestCaseError::fail(problem)),
        Ok(Ok(refused)) => Ok(refused),
    }
}

/// The command line on refused cases: each exits 2 with the file named on stderr.
fn command_line_refuses(kind: Kind, texts: &[String]) {
    let dir = std::env::temp_dir().join(format!("muav-fuzz-{}-{kind:?}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (k, text) in texts.iter().enumerate() {
        // In a directory of its own (not experiments/, which the main command reads), with
        // the experiment's relative paths made absolute.
        let (file, args, text) = match kind {
            Kind::Experiment => (
                dir.join(format!("fuzz_case_{k}.toml")),
                ["run", "--experiment"],
                text.replace("\"../", &format!("\"{}/", manifest("").display())),
            ),
            Kind::Urdf => (
                dir.join(format!("fuzz_case_{k}.urdf")),
                ["inspect", "--urdf"],
                text.clone(),
            ),
        };
        std::fs::write(&file, &text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_muav-validate"))
            .args(args)
            .arg(&file)
            .output()
            .unwrap();
        let _ = std::fs::remove_file(&file);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{kind:?} case {k}: {err}");
        assert!(
            err.contains(&format!("fuzz_case_{k}")),
            "{kind:?} case {k}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn run(kind: Kind, cases: u32) {
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        // Seeded: the same cases every run.
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2017),
        ..Config::default()
    });
    let n = seeds(kind).len();
    let strategy = (0..n, prop::collection::vec(mutation(), 1..4));
    let refused = std::sync::Mutex::new((0usize, Vec::<String>::new()));
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = runner.run(&strategy, |(file, mutations)| {
        let mut text = seeds(kind)[file].clone();
        for m in &mutations {
            text = apply(kind, &text, m);
        }
        if check(kind, &text)? {
            let mut r = refused.lock().unwrap();
            r.0 += 1;
            if r.1.len() < 20 {
                r.1.push(text);
            }
        }
        Ok(())
    });
    std::panic::set_hook(hook);
    result.unwrap();
    let (count, sample) = refused.into_inner().unwrap();
    println!("{kind:?}: {cases} cases from {n} files, {count} refused, 0 panics");
    command_line_refuses(kind, &sample);
}

#[test]
fn fuzzed_experiment_and_campaign_files_load_or_are_refused_naming_the_file() {
    run(Kind::Experiment, 2000);
}

#[test]
fn fuzzed_urdf_files_load_a_physical_vehicle_or_are_refused_naming_the_file() {
    run(Kind::Urdf, 2000);
}

#[test]
#[ignore = "the long run (100,000 cases per kind), by hand"]
fn fuzz_long_run() {
    run(Kind::Experiment, 100_000);
    run(Kind::Urdf, 100_000);
}

/// Found by this fuzzer: 2,000 nested elements overflowed the XML parser's stack (an abort,
/// not a panic). Deep nesting is now refused before parsing, however deep.
#[test]
fn deeply_nested_xml_is_refused_not_a_stack_overflow() {
    for depth in [65, 2_000, 200_000] {
        let text = format!("{}<robot/>{}", "<a>".repeat(depth), "</a>".repeat(depth));
        let err = parse_urdf(&text, Path::new("deep.urdf"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("deep.urdf") && err.contains("nested"), "{err}");
    }
    let shipped = std::fs::read_to_string(manifest("urdf/muav.urdf")).unwrap();
    assert!(parse_urdf(&shipped, Path::new("muav.urdf")).is_ok());
}
