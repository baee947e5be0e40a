//! Soak (run by hand: `cargo test --release --test soak -- --ignored --nocapture`): a 600 s
//! flight of the paper case with UKF feedback through 20 waypoints and 20 gusts stays
//! bounded, its covariance stays symmetric positive definite, and the process's memory grows
//! by the flight's own trace and nothing else.
//!
//! The trace keeps every sample (about 1 kB at 100 Hz), so peak RSS is not flat across a 10×
//! longer flight by design; what is tested is that its growth from a 60 s to a 600 s flight is
//! the growth of the trace's heap (within 30 % plus 8 MB of allocator slack): a leak per step
//! would show on top of it.

mod common;

use common::experiment;
use muav_validate::experiment::{Experiment, Feedback};
use muav_validate::plant::actuated::Disturbance;
use muav_validate::reference::{Interpolation, ReferencePose, Waypoint};
use muav_validate::run::{run_experiment_with, FromFile, RunOptions, RunOutcome};
use muav_validate::sim::trace::Trace;
use muav_validate::state::StateLayout;

/// Peak resident set size of this process (kB), from the operating system.
fn peak_rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/self/status")
}

/// Heap bytes of a trace's per-sample rows (each row a Vec: its values plus ~16 B of
/// allocator header; the outer arrays, 24 B per row, at up to twice their length).
fn trace_bytes(t: &Trace) -> usize {
    let rows = |v: &Vec<Vec<f64>>| -> usize {
        v.iter().map(|r| r.len() * 8 + 16).sum::<usize>() + 48 * v.len()
    };
    let mut n = rows(&t.truth) + rows(&t.setpoint) + rows(&t.inputs) + 16 * t.time.len() * 3;
    for m in &t.measurements {
        n += rows(&m.values) + 16 * m.time.len();
    }
    if let Some(e) = &t.estimation {
        n += rows(&e.estimate)
            + rows(&e.variance)
            + rows(&e.augmented)
            + rows(&e.augmented_variance);
        n += 32 * e.nis.len() + 16 * e.nees.len();
    }
    n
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

fn fly(e: &Experiment) -> RunOutcome {
    run_experiment_with(
        e,
        &FromFile,
        RunOptions {
            consistency: true,
            ..RunOptions::new(Feedback::Estimate)
        },
    )
    .unwrap()
}

/// Worst |p − p*| over the last 5 s before each waypoint change (settled holds).
fn worst_settled_position_error(out: &RunOutcome, layout: StateLayout) -> f64 {
    let t = &out.engine;
    let mut worst = 0.0f64;
    for (k, time) in t.time.iter().enumerate() {
        let phase = time % 30.0;
        if !(25.0..=29.99).contains(&phase) {
            continue;
        }
        let e = layout
            .position()
            .map(|i| (t.truth[k][i] - t.setpoint[k][i]).powi(2))
            .sum::<f64>()
            .sqrt();
        worst = worst.max(e);
    }
    worst
}

#[test]
#[ignore = "the 600 s soak, by hand (about a minute)"]
fn a_600_s_flight_stays_bounded_definite_and_grows_memory_only_by_its_trace() {
    let layout = StateLayout::new(2);
    let short = fly(&soak(60.0));
    let rss_60 = peak_rss_kb();
    let bytes_60 = trace_bytes(&short.engine);
    drop(short);
    let started = std::time::Instant::now();
    let long = fly(&soak(600.0));
    let wall = started.elapsed().as_secs_f64();
    let rss_600 = peak_rss_kb();
    let bytes_600 = trace_bytes(&long.engine);
    assert!(long.diverged.is_none(), "{:?}", long.diverged);
    let est = long.engine.estimation.as_ref().unwrap();
    let settled = worst_settled_position_error(&long, layout);
    let grown_kb = rss_600.saturating_sub(rss_60) as f64;
    let trace_kb = (bytes_600.saturating_sub(bytes_60)) as f64 / 1024.0;
    println!(
        "600 s soak ({wall:.1} s wall): worst settled position error {settled:.4} m; covariance min eigenvalue {:.3e}, max asymmetry {:.3e}; peak RSS {rss_60} kB after 60 s, {rss_600} kB after 600 s (+{grown_kb:.0} kB), trace heap +{trace_kb:.0} kB",
        est.min_eigenvalue, est.max_asymmetry
    );
    assert!(settled < 0.1, "not settled at the waypoints: {settled} m");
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
    assert!(
        grown_kb <= 1.3 * trace_kb + 8192.0,
        "memory grew by {grown_kb:.0} kB, the trace by {trace_kb:.0} kB: something else grows"
    );
}
