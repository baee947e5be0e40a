//! Soak (run by hand: `cargo test --release --test soak -- --ignored --nocapture`): a 600 s
//! flight of the paper case with UKF feedback through 20 waypoints and 20 gusts stays
//! bounded, its covariance stays symmetric positive definite, and the process's memory stays
//! flat: the flight keeps no per-sample rows ([`LoopOptions::keep_samples`] off) and an
//! observer judges every sample as it is flown, so peak RSS after 60 s and after 600 s agree
//! within 10 %.
//!
//! Beside it, a quick test that such an unkept flight hands its observer exactly the samples
//! a kept trace holds, and keeps the same running figures.

mod common;

use common::experiment;
use muav_validate::control::reference::{Interpolation, ReferencePose, Waypoint};
use muav_validate::experiment::{Experiment, Feedback};
use muav_validate::model::Model;
use muav_validate::plant::actuated::Disturbance;
use muav_validate::run::{fly_engine, FromFile};
use muav_validate::sim::closed_loop::{LoopOptions, LoopSample, SampleObserver};
use muav_validate::sim::trace::Trace;
use muav_validate::vehicle::state::StateLayout;

/// Peak resident set size of this process (kB), from the operating system.
fn peak_rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/self/status")
}

/// The paper case flown for `duration` s: a waypoint every 30 s (step references cycling
/// through four poses: steps of up to 1.2 m, 45° of yaw (inside LQR-I's yaw region of
/// attraction, 108°) and 40° at the joints), a 0.5 s gust of 3 N and 0.2 N·m
/// every 30 s (15 s after each waypoint).
fn soak(duration: f64) -> Experiment {
    let mut e = experiment("paper_case.toml");
    e.duration = duration;
    let poses = [
        ([0.0, 0.0, 2.0], 0.0, [0.0, 90.0]),
        ([1.0, -0.5, 2.5], 30.0, [20.0, 60.0]),
        ([0.0, 0.5, 1.8], -15.0, [-20.0, 100.0]),
        ([0.5, 0.5, 2.2], 15.0, [10.0, 45.0]),
    ];
    let segments = (duration / 30.0).ceil() as usize;
    e.reference.interpolation = Interpolation::Step;
    e.reference.waypoints = (0..segments)
        .map(|k| {
            let (p, yaw, q) = poses[k % poses.len()];
            Waypoint {
                time: 30.0 * k as f64,
                pose: ReferencePose {
                    position: p,
                    yaw: f64::to_radians(yaw),
                    joints: q.iter().map(|v: &f64| v.to_radians()).collect(),
                },
            }
        })
        .collect();
    e.disturbances = (0..segments)
        .map(|k| Disturbance {
            start: 30.0 * k as f64 + 15.0,
            duration: 0.5,
            force: if k % 2 == 0 {
                [3.0, 0.0, 0.0]
            } else {
                [0.0, -3.0, 0.0]
            },
            torque: [0.0, 0.0, 0.2],
        })
        .collect();
    e
}

/// Flies `e` with UKF feedback, handing every sample to `observer`; rows kept or not.
fn fly(e: &Experiment, keep_samples: bool, observer: &mut dyn SampleObserver) -> Trace {
    let model = Model::new(&e.model_vehicle, e.plant.gravity);
    let options = LoopOptions {
        consistency: true,
        keep_samples,
    };
    fly_engine(e, &model, &FromFile, Feedback::Estimate, options, observer).unwrap()
}

/// Worst |p − p*| over the last 5 s before each waypoint change (settled holds), judged
/// sample by sample.
#[derive(Default)]
struct SettledError {
    worst: f64,
    samples: usize,
}

impl SampleObserver for SettledError {
    fn observe(&mut self, s: &LoopSample<'_>) {
        self.samples += 1;
        if !(25.0..=29.99).contains(&(s.time % 30.0)) {
            return;
        }
        let e = StateLayout::new(4, 2)
            .position()
            .map(|i| (s.truth[i] - s.setpoint[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        self.worst = self.worst.max(e);
    }
}

/// One observed sample: time, truth, setpoint, inputs and the estimate's plant part.
type Row = (f64, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

#[test]
fn an_unkept_flight_shows_its_observer_every_sample_a_kept_trace_holds() {
    let e = soak(3.0);
    let mut rows: Vec<Row> = Vec::new();
    let mut record = |s: &LoopSample<'_>| {
        let est = s.estimate.expect("a filter runs");
        rows.push((
            s.time,
            s.truth.to_vec(),
            s.setpoint.to_vec(),
            s.inputs.to_vec(),
            est.x.as_slice()[..s.truth.len()].to_vec(),
        ))
    };
    let unkept = fly(&e, false, &mut record);
    let kept = fly(&e, true, &mut |_: &LoopSample<'_>| {});
    assert!(unkept.time.is_empty() && unkept.truth.is_empty());
    assert!(unkept.measurements.iter().all(|m| m.values.is_empty()));
    let (ue, ke) = (
        unkept.estimation.as_ref().unwrap(),
        kept.estimation.as_ref().unwrap(),
    );
    assert!(ue.estimate.is_empty() && ue.nees.is_empty() && ue.nis.is_empty());
    assert_eq!(rows.len(), kept.time.len());
    assert!(rows.len() > 250, "{} samples", rows.len());
    for (k, (t, x, r, u, xh)) in rows.iter().enumerate() {
        assert_eq!(*t, kept.time[k]);
        assert_eq!(x, &kept.truth[k], "truth at sample {k}");
        assert_eq!(r, &kept.setpoint[k]);
        assert_eq!(u, &kept.inputs[k]);
        assert_eq!(xh, &ke.estimate[k], "estimate at sample {k}");
    }
    assert_eq!(ue.min_eigenvalue, ke.min_eigenvalue);
    assert_eq!(ue.max_asymmetry, ke.max_asymmetry);
    assert_eq!(unkept.diverged, kept.diverged);
}

#[test]
#[ignore = "the 600 s soak, by hand (about 15 s)"]
fn a_600_s_flight_stays_bounded_definite_and_in_flat_memory() {
    let mut short = SettledError::default();
    let t60 = fly(&soak(60.0), false, &mut short);
    assert!(t60.diverged.is_none(), "{:?}", t60.diverged);
    let rss_60 = peak_rss_kb();
    drop(t60);
    let started = std::time::Instant::now();
    let mut long = SettledError::default();
    let t600 = fly(&soak(600.0), false, &mut long);
    let wall = started.elapsed().as_secs_f64();
    let rss_600 = peak_rss_kb();
    assert!(t600.diverged.is_none(), "{:?}", t600.diverged);
    let est = t600.estimation.as_ref().unwrap();
    println!(
        "600 s soak ({wall:.1} s wall, {} samples): worst settled position error {:.4} m; covariance min eigenvalue {:.3e}, max asymmetry {:.3e}; peak RSS {rss_60} kB after 60 s, {rss_600} kB after 600 s ({:+.1} %)",
        long.samples,
        long.worst,
        est.min_eigenvalue,
        est.max_asymmetry,
        100.0 * (rss_600 as f64 / rss_60 as f64 - 1.0)
    );
    assert_eq!(long.samples, 60_001, "the observer saw every sample");
    assert!(
        long.worst < 0.1,
        "not settled at the waypoints: {} m",
        long.worst
    );
    assert!(
        est.min_eigenvalue > 0.0,
        "covariance lost definiteness: {}",
        est.min_eigenvalue
    );
    assert!(
        est.max_asymmetry < 1e-9,
        "covariance asymmetric: {}",
        est.max_asymmetry
    );
    // Flat: the 600 s flight may reach at most 10 % above the 60 s one's peak (the bound the
    // issue sets; a per-sample leak of even 16 B would add 1 MB over 60,000 samples, several
    // % of the ~15 MB a test process holds).
    assert!(
        rss_600 as f64 <= 1.1 * rss_60 as f64,
        "peak RSS grew from {rss_60} kB to {rss_600} kB"
    );
}
