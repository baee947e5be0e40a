//! The main job as a library call, without the command line: `validate` returns the report,
//! splits bad input (an error, before anything flies) from checks that fail (a failed line,
//! the other checks still run), and writes the outputs it names.

mod common;

use common::{manifest, tempdir};
use muav_validate::analysis::agreement::Verdict;
use muav_validate::validate::{validate, validate_with_progress, ValidateError, ValidateOptions};

/// One vehicle, two experiments: the shipped gust hover, and the same flight with a position
/// bound of 1 nm from 15 s, which it cannot meet (its largest position error from 15 s is
/// 3.4e-4 m, against the shipped 1 mm bound).
#[test]
fn the_main_job_returns_its_report_and_a_failing_experiment_is_one_failed_line() {
    let dir = tempdir().unwrap();
    let strict = dir.path().join("strict_gust.toml");
    let text = std::fs::read_to_string(manifest("experiments/hover_gust.toml")).unwrap();
    let urdf = manifest("urdf/muav.urdf");
    let text = text
        .replace("name = \"hover_gust\"", "name = \"strict_gust\"")
        .replace(
            "\"../urdf/muav.urdf\"",
            &format!("{:?}", urdf.display().to_string()),
        )
        .replace("max_position_error = 0.001", "max_position_error = 1e-9");
    assert!(
        text.contains("1e-9") && text.contains("strict_gust"),
        "the fixture edit applied"
    );
    std::fs::write(&strict, text).unwrap();

    let mut opts = ValidateOptions::new(&urdf);
    opts.out = dir.path().join("recordings");
    opts.csv = Some(dir.path().join("csv"));
    opts.experiments = vec![manifest("experiments/hover_gust.toml"), strict];
    let mut stages = Vec::new();
    let report = validate_with_progress(&opts, &mut |p| {
        stages.push((p.done, p.total, p.stage.to_string()))
    })
    .expect("valid input is not an error, whatever the checks find");

    let names: Vec<&str> = report.checks.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "vehicle",
            "engine hover",
            "model agreement",
            "experiment hover_gust",
            "experiment strict_gust"
        ]
    );
    let passed: Vec<bool> = report.checks.iter().map(|c| c.passed).collect();
    assert_eq!(
        passed,
        [true, true, true, true, false],
        "{:#?}",
        report.checks
    );
    assert!(!report.passed);
    assert_eq!(report.agreement_verdict, Verdict::Agree);
    assert!(
        report.checks[4].summary.contains("max_position_error"),
        "the failed line names the criterion: {}",
        report.checks[4].summary
    );
    assert_eq!(report.experiments.len(), 2);
    assert!(report.skipped.is_empty() && !report.generated_set);
    assert!(
        report.claims.is_empty(),
        "paper_case was not flown: no claims"
    );
    for name in ["hover.rrd", "hover_gust.rrd", "strict_gust.rrd"] {
        assert!(opts.out.join(name).is_file(), "{name} written");
    }
    for name in ["hover_gust.csv", "strict_gust.csv"] {
        assert!(
            dir.path().join("csv").join(name).is_file(),
            "{name} written"
        );
    }
    assert_eq!(stages.first().map(|s| s.0), Some(0));
    assert_eq!(
        stages.last().map(|s| (s.0, s.1)),
        Some((4, 4)),
        "{stages:?}"
    );
}

/// Bad input is an error that names what is wrong, returned before anything flies (these
/// cases take milliseconds: no hover, no agreement).
#[test]
fn bad_input_is_an_error_before_anything_flies() {
    let dir = tempdir().unwrap();
    let mut opts = ValidateOptions::new(manifest("tests/data/zero_mass.urdf"));
    opts.out = dir.path().join("out");
    let err = validate(&opts).unwrap_err();
    assert!(matches!(err, ValidateError::Vehicle(_)), "{err}");
    assert!(err.to_string().contains("zero_mass.urdf"), "{err}");
    assert!(!opts.out.exists(), "nothing written for bad input");

    let mut opts = ValidateOptions::new(manifest("urdf/muav.urdf"));
    opts.out = dir.path().join("out");
    opts.record_rate = 0.0;
    let err = validate(&opts).unwrap_err();
    assert!(
        matches!(
            err,
            ValidateError::Option {
                option: "--record-rate",
                ..
            }
        ),
        "{err}"
    );

    // An experiment for another vehicle, given explicitly, is refused (not skipped).
    let mut opts = ValidateOptions::new(manifest("tests/data/arm_3dof.urdf"));
    opts.out = dir.path().join("out");
    opts.experiments = vec![manifest("experiments/paper_case.toml")];
    let err = validate(&opts).unwrap_err();
    assert!(matches!(err, ValidateError::Experiment(_)), "{err}");
    assert!(err.to_string().contains("paper_case.toml"), "{err}");

    // An output directory that cannot be made: a file stands where it should be.
    let blocker = dir.path().join("a_file");
    std::fs::write(&blocker, b"").unwrap();
    let mut opts = ValidateOptions::new(manifest("urdf/muav.urdf"));
    opts.out = blocker.join("recordings");
    opts.experiments = vec![manifest("experiments/hover_gust.toml")];
    let err = validate(&opts).unwrap_err();
    assert!(matches!(err, ValidateError::Output { .. }), "{err}");
}
