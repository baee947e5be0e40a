//! The estimators in the loop: seeded sensors, every filter tracking the paper case, seeds
//! and determinism, dropouts, a long run, factorization failures, NIS consistency, and the
//! paper's estimation claims over ten seeds.

use muav_validate::estimate::{build_estimator, Estimate, EstimatorKind, SqrtMethod};
use muav_validate::experiment::{load_experiment, Experiment, Feedback};
use muav_validate::model::Model;
use muav_validate::run::metrics::chi_square_quantile;
use muav_validate::run::{run_experiment, RunOutcome};
use muav_validate::sensor::pose::{pose_channels, PoseSensor};
use muav_validate::sensor::{PlantSample, Sensor};
use muav_validate::vehicle::state::{Group, StateLayout};
use nalgebra::{DMatrix, DVector};
use std::path::Path;

fn paper() -> Experiment {
    load_experiment(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/paper_case.toml"))
        .unwrap()
}

fn with(kind: EstimatorKind, sqrt: SqrtMethod, seed: u64) -> Experiment {
    let mut e = paper();
    let s = e.estimator.as_mut().unwrap();
    s.config.kind = kind;
    s.config.sqrt = sqrt;
    s.seed = seed;
    e
}

fn worst_rmse(out: &RunOutcome, group: Group) -> f64 {
    let m = out.estimation.as_ref().unwrap();
    m.worst_rmse(&StateLayout::new(4, 2), group)
}

#[test]
fn sensor_noise_is_seeded_and_dropouts_read_nan() {
    let layout = StateLayout::new(4, 2);
    let x: Vec<f64> = (0..layout.nx()).map(|i| i as f64).collect();
    let truth = PlantSample::at_rest(0.0, &x, 9.81);
    let measured = pose_channels(&layout);
    let noise = [1e-3, 1e-3, 1e-3, 1e-3, 1e-4, 1e-4];
    let sensor = |dropout, seed| PoseSensor::new(&layout, 0.01, &noise, dropout, seed);
    let (mut a, mut b, mut c) = (sensor(0.0, 7), sensor(0.0, 7), sensor(0.0, 8));
    let (mut ya, mut yb, mut yc) = ([0.0; 6], [0.0; 6], [0.0; 6]);
    let mut sum = [0.0; 6];
    let n = 20_000;
    for _ in 0..n {
        a.sample(&truth, &mut ya);
        b.sample(&truth, &mut yb);
        c.sample(&truth, &mut yc);
        assert_eq!(ya, yb, "same seed, same noise");
        assert_ne!(ya, yc, "another seed, other noise");
        for (s, (y, &i)) in sum.iter_mut().zip(ya.iter().zip(&measured)) {
            *s += (y - x[i]).powi(2);
        }
    }
    // Sample variance within 5 % of R (20 000 samples: relative std of the estimate √(2/n) = 1 %).
    for (s, r) in sum.iter().zip(noise) {
        assert!(
            (s / n as f64 / r - 1.0).abs() < 0.05,
            "variance {} vs {r}",
            s / n as f64
        );
    }
    let mut d = sensor(0.3, 1);
    let mut lost = 0;
    for _ in 0..n {
        d.sample(&truth, &mut ya);
        lost += ya.iter().filter(|v| v.is_nan()).count();
    }
    let rate = lost as f64 / (6 * n) as f64;
    assert!((rate - 0.3).abs() < 0.01, "dropout rate {rate}");
}

/// Each filter, fed the true state's measurements (truth feedback), tracks the paper case.
/// Bounds: the paper's scheme reaches ~8 mm, 0.26° and 0.13° (see the comparison table); the
/// bounds leave ~30 % margin and still fail a filter that lags or diverges.
#[test]
fn every_estimator_tracks_the_paper_case() {
    for (kind, sqrt) in muav_validate::run::compare::variants() {
        let out = run_experiment(&with(kind, sqrt, 1), Feedback::Truth, false).unwrap();
        let (tr, m) = (
            out.engine.estimation.as_ref().unwrap(),
            out.estimation.as_ref().unwrap(),
        );
        println!("{}: RMSE pos {:.3e} m, att {:.3} deg, joints {:.3} deg, NEES {:.2}, NIS {:.3}, min eig P {:.2e}", m.estimator, worst_rmse(&out, Group::Position), worst_rmse(&out, Group::Attitude).to_degrees(), worst_rmse(&out, Group::Joints).to_degrees(), m.mean_nees, m.mean_nis, m.min_covariance_eigenvalue);
        assert!(m.failure.is_none(), "{:?}", m.failure);
        assert!(worst_rmse(&out, Group::Position) < 0.01);
        assert!(worst_rmse(&out, Group::Attitude) < 0.35f64.to_radians());
        assert!(worst_rmse(&out, Group::Joints) < 0.2f64.to_radians());
        assert!(m.min_covariance_eigenvalue > 0.0);
        assert!((4.0..8.0).contains(&m.mean_nis), "NIS {}", m.mean_nis);
        assert_eq!(tr.estimate.len(), out.engine.time.len());
    }
}

#[test]
fn same_seed_gives_identical_results_and_another_seed_other_noise() {
    let run = |seed| {
        run_experiment(
            &with(EstimatorKind::Ukf, SqrtMethod::Cholesky, seed),
            Feedback::Estimate,
            false,
        )
        .unwrap()
    };
    let (a, b, c) = (run(3), run(3), run(4));
    let (ta, tb) = (
        a.engine.estimation.as_ref().unwrap(),
        b.engine.estimation.as_ref().unwrap(),
    );
    let measured = |o: &RunOutcome| o.engine.measurements[0].values.clone();
    assert_eq!(ta.estimate, tb.estimate, "bit-identical estimates");
    assert_eq!(a.engine.truth, b.engine.truth, "bit-identical plant");
    assert_eq!(measured(&a), measured(&b));
    assert_ne!(
        measured(&a)[10],
        measured(&c)[10],
        "other seed, other noise"
    );
}

/// 30 % of every channel's samples lost: the dropped channels are skipped (fewer channels
/// per update), the estimate stays finite and within twice the no-dropout RMSE bound.
#[test]
fn dropouts_skip_channels_without_corrupting_the_estimate() {
    let mut exp = with(EstimatorKind::Ukf, SqrtMethod::Cholesky, 2);
    exp.estimator.as_mut().unwrap().dropout = 0.3;
    let out = run_experiment(&exp, Feedback::Estimate, false).unwrap();
    let (tr, m) = (
        out.engine.estimation.as_ref().unwrap(),
        out.estimation.as_ref().unwrap(),
    );
    assert!(out.diverged.is_none() && m.failure.is_none());
    let partial = tr.nis.iter().filter(|(_, c)| *c < 6).count();
    let none = tr.nis.iter().filter(|(_, c)| *c == 0).count();
    println!("dropout 30 %: {partial} partial updates, {none} with no channel; RMSE pos {:.3e} m, att {:.3} deg", worst_rmse(&out, Group::Position), worst_rmse(&out, Group::Attitude).to_degrees());
    assert!(partial > tr.nis.len() / 2);
    assert!(out.engine.measurements[0]
        .values
        .iter()
        .flatten()
        .any(|v| v.is_nan()));
    assert!(tr.estimate.iter().flatten().all(|v| v.is_finite()));
    assert!(worst_rmse(&out, Group::Position) < 0.02);
    assert!(worst_rmse(&out, Group::Attitude) < 0.7f64.to_radians());
}

/// 120 s with estimate feedback: P stays symmetric positive definite and the errors bounded.
#[test]
fn long_run_keeps_the_covariance_positive_definite() {
    let mut exp = with(EstimatorKind::Ukf, SqrtMethod::Cholesky, 5);
    exp.duration = 120.0;
    exp.criteria.from_time = 20.0;
    let out = run_experiment(&exp, Feedback::Estimate, false).unwrap();
    let m = out.estimation.as_ref().unwrap();
    println!(
        "120 s: min eig P {:.3e}, max asymmetry {:.3e}, control window pos {:.3e} m, att {:.3} deg",
        m.min_covariance_eigenvalue,
        m.max_covariance_asymmetry,
        out.metrics.max_position_error_in_window,
        out.metrics.max_attitude_error_in_window.to_degrees()
    );
    assert!(out.diverged.is_none() && m.failure.is_none());
    assert!(m.min_covariance_eigenvalue > 0.0);
    assert!(
        m.max_covariance_asymmetry == 0.0,
        "Joseph form is symmetrized every step"
    );
    assert_eq!(out.engine.time.len(), 12_001);
    assert!(out.metrics.max_position_error_in_window < 0.1);
    assert!(out.metrics.max_attitude_error_in_window < 5f64.to_radians());
}

/// A covariance that is not positive definite stops the filter with the time and the reason.
#[test]
fn a_lost_covariance_is_reported_with_its_time() {
    let exp = paper();
    let model = Model::new(&exp.model_vehicle, 9.81);
    for kind in [
        EstimatorKind::Ukf,
        EstimatorKind::UkfSimplex,
        EstimatorKind::SrUkf,
    ] {
        let mut cfg = exp.estimator.clone().unwrap().config;
        cfg.kind = kind;
        let sensors = muav_validate::run::file_sensors(&exp, &model).unwrap();
        let views: Vec<&dyn Sensor> = sensors.iter().map(|s| s.as_ref()).collect();
        let mut f = build_estimator(&model, &cfg, &views).unwrap();
        let mut p = DMatrix::<f64>::identity(16, 16) * 1e-4;
        p[(4, 4)] = -1e-4;
        let bad = Estimate {
            x: DVector::from_vec(exp.initial_state.clone()),
            p,
        };
        let err = f.predict(bad, &[11.6; 6], 1.234).unwrap_err().to_string();
        assert!(
            err.contains("t = 1.2340 s") && err.contains("not positive definite"),
            "{kind:?}: {err}"
        );
    }
}

/// Consistency: over ten seeds the mean NIS of the "consistent" tuning (the paper's Q* scaled
/// by 1e-3: the paper's is larger than the engine's actual process noise, which is only
/// model and integration error) lies inside the 95 % chi-square band of that many samples;
/// the paper's own Q* is reported beside it (slightly below the band: P⁻ too large). With
/// the consistent tuning the estimation bounds all hold on every seed (RMSE from
/// 2 s: position < 1 cm, attitude < 0.3°, joints < 0.1°), and so does its closed-loop joint
/// bound (< 0.2° from 15 s); its closed-loop position and attitude bounds do not.
#[test]
fn nis_is_inside_its_95_percent_band_for_the_consistent_tuning() {
    for (label, scale) in [("paper Q*", 1.0), ("consistent tuning, 1e-3 Q*", 1e-3)] {
        let (mut sum, mut count, mut dof) = (0.0, 0.0, 0.0);
        let mut nees = 0.0;
        let (mut pos, mut att, mut joints, mut cj) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for seed in 1..=10 {
            let mut exp = with(EstimatorKind::Ukf, SqrtMethod::Cholesky, seed);
            let spec = exp.estimator.as_mut().unwrap();
            spec.config
                .process_noise
                .iter_mut()
                .for_each(|q| *q *= scale);
            let out = run_experiment(&exp, Feedback::Estimate, false).unwrap();
            let (tr, m) = (
                out.engine.estimation.as_ref().unwrap(),
                out.estimation.as_ref().unwrap(),
            );
            for (k, (v, c)) in tr.nis.iter().enumerate() {
                if out.engine.time[k] >= 2.0 && *c > 0 {
                    sum += v;
                    count += 1.0;
                    dof += *c as f64;
                }
            }
            nees += m.mean_nees / 10.0;
            pos = pos.max(worst_rmse(&out, Group::Position));
            att = att.max(worst_rmse(&out, Group::Attitude));
            joints = joints.max(worst_rmse(&out, Group::Joints));
            cj = cj.max(out.metrics.max_joint_error_in_window);
        }
        let mean = sum / count;
        let band = (
            chi_square_quantile(dof, -1.959_964) / count,
            chi_square_quantile(dof, 1.959_964) / count,
        );
        println!("{label}: mean NIS {mean:.4} over {count} updates, 95 % band [{:.4}, {:.4}]; mean NEES {nees:.2} (dof 16)", band.0, band.1);
        println!(
            "{label}: worst RMSE over seeds pos {pos:.3e} m, att {:.3} deg, joints {:.3} deg; closed-loop joints {:.3} deg",
            att.to_degrees(),
            joints.to_degrees(),
            cj.to_degrees()
        );
        if scale < 1.0 {
            assert!(pos < 0.01, "position estimation {pos}");
            assert!(att < 0.3f64.to_radians(), "attitude {}", att.to_degrees());
            assert!(
                joints < 0.1f64.to_radians(),
                "joints {}",
                joints.to_degrees()
            );
            assert!(
                cj < 0.2f64.to_radians(),
                "closed-loop joints {}",
                cj.to_degrees()
            );
            assert!(
                mean >= band.0 && mean <= band.1,
                "NIS {mean} outside [{}, {}]",
                band.0,
                band.1
            );
        }
    }
}

/// The paper's claims for its scheme (UKF-fed LQR-I, its Q* and R*) over ten seeds:
/// centimetre-level position estimation and sub-degree attitude and joint estimation (RMSE
/// from 2 s), joints controlled better than 1° and position within a few centimetres from
/// 15 s. The tighter estimation bounds for position (1 cm) and attitude (0.3°) hold
/// too; its joint bound (0.1°) and its closed-loop bounds do not (see the closing note).
#[test]
fn paper_claims_hold_over_ten_seeds() {
    let (mut pos, mut att, mut joints) = (0.0f64, 0.0f64, 0.0f64);
    let (mut cpos, mut catt, mut cj) = (0.0f64, 0.0f64, 0.0f64);
    for seed in 1..=10 {
        let out = run_experiment(
            &with(EstimatorKind::Ukf, SqrtMethod::Cholesky, seed),
            Feedback::Estimate,
            false,
        )
        .unwrap();
        assert!(out.diverged.is_none());
        pos = pos.max(worst_rmse(&out, Group::Position));
        att = att.max(worst_rmse(&out, Group::Attitude));
        joints = joints.max(worst_rmse(&out, Group::Joints));
        cpos = cpos.max(out.metrics.max_position_error_in_window);
        catt = catt.max(out.metrics.max_attitude_error_in_window);
        cj = cj.max(out.metrics.max_joint_error_in_window);
    }
    println!("10 seeds, worst: estimation RMSE pos {pos:.3e} m, att {:.3} deg, joints {:.3} deg; control from 15 s: pos {cpos:.3e} m, att {:.3} deg, joints {:.3} deg", att.to_degrees(), joints.to_degrees(), catt.to_degrees(), cj.to_degrees());
    assert!(pos < 0.01, "position estimation {pos}");
    assert!(
        att < 0.3f64.to_radians(),
        "attitude estimation {}",
        att.to_degrees()
    );
    assert!(joints < 1f64.to_radians());
    assert!(cj < 1f64.to_radians());
    assert!(cpos < 0.05);
}
