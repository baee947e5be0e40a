//! The LQG prediction of the noise floor holds on the engine: the measured RMS of the pose
//! channels' control and estimation errors agree with the prediction within 25 %.
//!
//! The prediction is the stochastic steady state of the linearized loop; a run adds the
//! deterministic transient from its initial state. So the control error measured here is
//! the run's minus that of its noise-free twin (same run, sensors' noise and bias drift off):
//! the noise-driven part. The estimation error is measured as is (its transient is the
//! filter's own, which the noise-free twin does not remove).

mod common;

use common::experiment;
use muav_validate::experiment::{Experiment, Feedback};
use muav_validate::run::metrics::tracking_error;
use muav_validate::run::run_experiment;

/// Measured over predicted RMS that counts as agreement: the 25 %. The comparisons
/// below average 60-150 s of flight per configuration, some hundreds of the loop's sub-second
/// correlation times, which leaves a sampling error of a few percent on an RMS: a defect that
/// moves a channel's RMS by a quarter shows (the old payload tuning, 1.5×, fails).
const AGREES: std::ops::RangeInclusive<f64> = 0.75..=1.25;

/// The same run without sensor noise and IMU bias drift.
fn noise_free(e: &Experiment) -> Experiment {
    let mut q = e.clone();
    if let Some(s) = q.estimator.as_mut() {
        s.sensor_noise.iter_mut().for_each(|v| *v = 0.0);
    }
    if let Some(i) = q.imu.as_mut() {
        i.spec.gyro_noise_density = 0.0;
        i.spec.accel_noise_density = 0.0;
        i.spec.gyro_bias_random_walk = 0.0;
        i.spec.accel_bias_random_walk = 0.0;
    }
    q
}

/// Measured (control, estimation) RMS per channel over `seeds`, from `from`.
fn measured(exp: &Experiment, seeds: u64, from: f64) -> (Vec<f64>, Vec<f64>) {
    let layout = exp.model_vehicle.layout();
    let nx = layout.nx();
    let (mut ctl, mut est, mut n) = (vec![0.0; nx], vec![0.0; nx], 0.0);
    for seed in 1..=seeds {
        let mut e = exp.clone();
        e.estimator.as_mut().unwrap().seed = seed;
        let out = run_experiment(&e, Feedback::Estimate, false).unwrap();
        let twin = run_experiment(&noise_free(&e), Feedback::Estimate, false).unwrap();
        let tr = out.engine.estimation.as_ref().unwrap();
        for k in (0..out.engine.time.len()).filter(|&k| out.engine.time[k] >= from) {
            n += 1.0;
            for i in 0..nx {
                let noise = tracking_error(&layout, &out.engine, k, i)
                    - tracking_error(&layout, &twin.engine, k, i);
                ctl[i] += noise * noise;
                est[i] += (tr.estimate[k][i] - out.engine.truth[k][i]).powi(2);
            }
        }
    }
    let rms = |v: Vec<f64>| v.into_iter().map(|s| (s / n).sqrt()).collect();
    (rms(ctl), rms(est))
}

fn compare(exp: &Experiment, seeds: u64, from: f64) {
    let p = muav_validate::analysis::prediction::noise_floor(exp).unwrap();
    let (ctl, est) = measured(exp, seeds, from);
    let layout = exp.model_vehicle.layout();
    let mut misses = Vec::new();
    for i in layout.coordinates() {
        let c = &p.channels[i];
        let (rc, re) = (ctl[i] / c.control_rms, est[i] / c.estimation_rms);
        println!(
            "{}: {:<6} control predicted {:.4e} measured {:.4e} ({rc:.3}); estimation predicted {:.4e} measured {:.4e} ({re:.3})",
            exp.name, c.channel, c.control_rms, ctl[i], c.estimation_rms, est[i]
        );
        for (what, r) in [("control", rc), ("estimation", re)] {
            if !AGREES.contains(&r) {
                misses.push(format!("{} {what} {r:.3}", c.channel));
            }
        }
    }
    assert!(misses.is_empty(), "{}: {misses:?}", exp.name);
}

/// The paper case with the paper's sensors: ten seeds, from 5 s.
#[test]
fn the_noise_floor_of_the_paper_case_is_predicted() {
    compare(&experiment("paper_case.toml"), 10, 5.0);
}

/// With the IMU the filter's slowest states (the gyroscope biases, learnt from the yaw
/// measurement) take longer than the 20 s run to settle, so the comparison flies 60 s and
/// measures from 40 s (four seeds). From 5 s of the 20 s run, yaw (1.7×) and Y (1.27×) still
/// carry the filter's convergence.
#[test]
fn the_noise_floor_with_the_imu_is_predicted() {
    let mut e = experiment("paper_case_imu.toml");
    e.duration = 60.0;
    e.criteria.from_time = 40.0;
    compare(&e, 4, 40.0);
}

/// The unmodelled payload's joint loop flies at its noise floor. The floor is the LQG
/// prediction with the payload put into the model as well, the best the loop could do if the
/// model knew it; the measurement is the joints' noise-driven control RMS on the payload
/// plant the model does not know (six seeds, from 5 s), within 25 % of it. The paper case's
/// joint weights on the same plant (joints 400, joint rates 1, joint integrals 100, with the
/// joint rates' process noise at 1e-2) fly q2 at 1.5 times their floor, the arm's unmodelled
/// inertia taking the rest: on them the check fails (four seeds).
#[test]
fn the_unmodelled_payload_joint_loop_flies_at_its_noise_floor() {
    let tuned = experiment("unmodelled_payload.toml");
    let layout = tuned.model_vehicle.layout();
    let ratios = |e: &Experiment, seeds: u64| -> Vec<f64> {
        let mut known = e.clone();
        known.model_vehicle = known.plant_vehicle.clone();
        let floor = muav_validate::analysis::prediction::noise_floor(&known).unwrap();
        let (ctl, _) = measured(e, seeds, 5.0);
        layout
            .joints()
            .map(|i| {
                let c = &floor.channels[i];
                println!(
                    "{}: {} floor {:.3}° measured {:.3}°",
                    e.name,
                    c.channel,
                    c.control_rms.to_degrees(),
                    ctl[i].to_degrees()
                );
                ctl[i] / c.control_rms
            })
            .collect()
    };
    let mut gentle = tuned.clone();
    let w = &mut gentle.controller.weights;
    let ny = w.integral.len();
    for i in layout.joints() {
        w.state[i] = 400.0;
        w.state[layout.rate_of(i)] = 1.0;
        gentle.estimator.as_mut().unwrap().config.process_noise[layout.rate_of(i)] = 1e-2;
    }
    w.integral[ny - layout.joints().len()..].fill(100.0);
    let at_floor = ratios(&tuned, 6);
    assert!(
        at_floor.iter().all(|r| AGREES.contains(r)),
        "measured / floor per joint: {at_floor:?}"
    );
    let above = ratios(&gentle, 4);
    let q2 = *above.last().unwrap();
    assert!(q2 > *AGREES.end(), "measured / floor per joint: {above:?}");
}

/// A true bias that the filter does not estimate enters the error whole, and a run's random
/// walk grows from zero, so the prediction takes its mean spread over the criteria window
/// (correlation time t₀ + t₁). The unmodelled payload does not estimate its IMU's biases: its
/// predicted position floor grows with the window. Measured on the engine over 100-200 s
/// (seed 1) X flew at 1.04 cm RMS, against 1.15 cm predicted for that window here and 1.65 cm
/// with the 1000 s correlation time of an estimated bias. `paper_case_imu` estimates its
/// biases, so its floor does not depend on the window.
#[test]
fn biases_the_filter_does_not_estimate_are_predicted_over_the_window() {
    let floor = |e: &Experiment| {
        let p = muav_validate::analysis::prediction::noise_floor(e).unwrap();
        (p.channels[0].control_rms, p.unestimated_bias_time)
    };
    let later = |e: &Experiment| {
        let mut e = e.clone();
        e.duration = 200.0;
        e.criteria.from_time = 100.0;
        e
    };
    let payload = experiment("unmodelled_payload.toml");
    let (window, tau) = floor(&payload);
    assert_eq!(tau, Some(35.0));
    let (long, tau_long) = floor(&later(&payload));
    assert_eq!(tau_long, Some(300.0));
    println!("payload X floor: 15-20 s {window:.4e} m, 100-200 s {long:.4e} m");
    // Without its bias the floor is 0.56 cm per axis; the bias adds, in quadrature, 0.62 cm
    // over 15-20 s and 1.00 cm over 100-200 s (0.84 and 1.15 cm in all). A prediction that ignored the
    // window (a fixed correlation time) would give the same floor for both.
    assert!(long > 1.25 * window, "{window} {long}");
    assert!(
        (0.0077..=0.0128).contains(&long),
        "{long}: 1.04 cm measured, ±25 %"
    );
    let imu = experiment("paper_case_imu.toml");
    let (x, tau) = floor(&imu);
    assert_eq!(tau, None);
    let (x_long, _) = floor(&later(&imu));
    assert!((x_long / x - 1.0).abs() < 1e-9, "{x} {x_long}");
}
