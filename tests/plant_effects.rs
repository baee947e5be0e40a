//! The plant-side effects against their closed forms, on the engine plant: rotor lag, delay,
//! ground effect, drag, Dryden turbulence, joint friction; and the agreement check catching
//! a plant that has them when the model does not.

mod common;

use common::manifest;
use muav_validate::analysis::agreement::{check_agreement, LadderConfig, Verdict};
use muav_validate::control::trim::{static_trim, InputLimits};
use muav_validate::model::Model;
use muav_validate::plant::actuated::{ActuatedPlant, PlantEffects, RotorDragSpec};
use muav_validate::plant::effects::{
    ground_effect_factor, rotor_speed, Dryden, DrydenSpec, RotorDynamics,
};
use muav_validate::plant::{EnginePlant, PlantConfig};
use muav_validate::vehicle::state::StateLayout;
use muav_validate::vehicle::{load_urdf, Vehicle};

fn vehicle() -> Vehicle {
    load_urdf(&manifest("urdf/muav.urdf")).unwrap()
}

/// The vehicle at rest, level, at height `z`, arm hanging, with its hover thrust.
fn hover(v: &Vehicle, z: f64, dt: f64, gravity: f64) -> (EnginePlant, Vec<f64>) {
    let model = Model::new(v, gravity);
    let trim = static_trim(
        &model,
        &InputLimits::from_vehicle(v),
        [0.0, 0.0, z],
        0.0,
        &[0.0, 0.0],
    )
    .unwrap();
    let mut plant = EnginePlant::new(
        v,
        PlantConfig {
            dt,
            substeps: 1,
            gravity,
        },
    )
    .unwrap();
    plant.set_state(&trim.state).unwrap();
    (plant, trim.inputs)
}

/// A thrust step through the rotors' lag: the engine's vertical acceleration reaches 63.2 % of
/// its final value at τ (spin-up), and the spin-down follows its own τ. Exact to the engine's
/// rounding: the lag is discretized exactly and the vertical acceleration of the hanging
/// vehicle is ΣT/m − g.
#[test]
fn rotor_lag_reaches_63_percent_at_its_time_constant() {
    let v = vehicle();
    let dt = 5e-4;
    let (mut engine, trim) = hover(&v, 2.0, dt, 9.81);
    let effects = PlantEffects {
        rotor_dynamics: Some(RotorDynamics {
            tau_up: 0.0125,
            tau_down: 0.025,
            rate_limit: None,
        }),
        ..Default::default()
    };
    let mut plant = ActuatedPlant::new(&mut engine, &v, &[], &effects, &trim);
    let mut step_up = trim.clone();
    step_up[..4].iter_mut().for_each(|t| *t += 1.0);
    let a_final = 4.0 / v.total_mass();
    let fraction = |plant: &mut ActuatedPlant, inputs: &[f64], steps: usize| {
        let mut f = 0.0;
        for _ in 0..steps {
            plant.step(inputs).unwrap();
            f = plant.plant.base_acceleration().unwrap()[2] / a_final;
        }
        f
    };
    let up = fraction(&mut plant, &step_up, 25);
    println!("spin-up: {up:.6} of the step at τ = 12.5 ms");
    assert!((up - (1.0 - (-1f64).exp())).abs() < 1e-6, "{up}");
    let settled = fraction(&mut plant, &step_up, 400);
    assert!((settled - 1.0).abs() < 1e-6);
    let down = fraction(&mut plant, &trim, 50);
    println!("spin-down: {down:.6} left at τ = 25 ms");
    assert!((down - (-1f64).exp()).abs() < 1e-6, "{down}");
}

/// A transport delay of k steps shifts the response by exactly k steps.
#[test]
fn a_delay_of_k_steps_shifts_the_response_by_k_steps() {
    let v = vehicle();
    let first_climb = |delay: usize| -> usize {
        let (mut engine, trim) = hover(&v, 2.0, 1e-3, 9.81);
        let effects = PlantEffects {
            actuator_delay_steps: delay,
            ..Default::default()
        };
        let mut plant = ActuatedPlant::new(&mut engine, &v, &[], &effects, &trim);
        let mut up = trim.clone();
        up[..4].iter_mut().for_each(|t| *t += 2.0);
        for k in 0..200 {
            plant.step(if k < 10 { &trim } else { &up }).unwrap();
            if plant.plant.base_acceleration().unwrap()[2] > 1e-3 {
                return k;
            }
        }
        usize::MAX
    };
    let (a, b) = (first_climb(0), first_climb(7));
    println!("the climb starts at step {a} without delay, {b} with 7 steps");
    assert_eq!(b, a + 7);
}

/// Ground effect: hovering with the out-of-ground-effect trim at a rotor height z, the engine
/// accelerates upwards at 4 T (f − 1) / m with f = 1 / (1 − (R / 4z)²) (Cheeseman–Bennett).
#[test]
fn ground_effect_thrust_equals_the_formula() {
    let v = vehicle();
    for z in [0.15, 0.3, 0.6] {
        let (mut engine, trim) = hover(&v, z, 1e-3, 9.81);
        let effects = PlantEffects {
            ground_effect: true,
            ..Default::default()
        };
        let mut plant = ActuatedPlant::new(&mut engine, &v, &[], &effects, &trim);
        plant.step(&trim).unwrap();
        let a = plant.plant.base_acceleration().unwrap()[2];
        let rotor_z = z + v.rotors[0].position.z;
        let f = ground_effect_factor(rotor_z, v.rotors[0].radius);
        let expected = trim[..4].iter().sum::<f64>() * (f - 1.0) / v.total_mass();
        println!("base at {z} m: {a:.6e} m/s² vs {expected:.6e} (factor {f:.5})");
        assert!(
            (a - expected).abs() < 1e-6 * expected.abs().max(1e-6),
            "{a} vs {expected}"
        );
    }
}

/// A coasting vehicle decelerates as its drag ODE predicts. Body drag, in free space (no
/// gravity, no thrust, so that the pitch the drag's moment causes tilts no thrust): the system
/// CoM's velocity follows m v' = −c v|v|, v(t) = v₀ / (1 + c v₀ t / m); 2 s from 5 m/s, within
/// 0.5 % of the change (the arm's slight swing as the base slows). Rotor drag, linear in v at a
/// fixed rotor speed: v(t) = v₀ e^{−4 k ω t / m}, over the first 50 ms (before the pitch its
/// moment causes tilts the thrust), within 1 % of the change.
#[test]
fn drag_decelerates_a_coasting_vehicle_as_its_ode_predicts() {
    let v = vehicle();
    let m = v.total_mass();
    let layout = StateLayout::new(4, 2);
    let com_velocity_x = |plant: &mut EnginePlant| -> f64 {
        let links = plant.link_states();
        links.iter().map(|l| l.mass * l.velocity.x).sum::<f64>() / m
    };
    let run = |effects: PlantEffects, gravity: f64, thrust: f64, seconds: f64| -> f64 {
        let mut engine = EnginePlant::new(
            &v,
            PlantConfig {
                dt: 1e-3,
                substeps: 1,
                gravity,
            },
        )
        .unwrap();
        let mut x = vec![0.0; 16];
        x[2] = 2.0;
        x[layout.linear_velocity().start] = 5.0;
        engine.set_state(&x).unwrap();
        let inputs = [thrust, thrust, thrust, thrust, 0.0, 0.0];
        let mut plant = ActuatedPlant::new(&mut engine, &v, &[], &effects, &inputs);
        for _ in 0..(seconds / 1e-3).round() as usize {
            plant.step(&inputs).unwrap();
        }
        com_velocity_x(plant.plant)
    };
    let c = 0.05;
    let body = run(
        PlantEffects {
            body_drag: Some([c, c, c]),
            ..Default::default()
        },
        0.0,
        0.0,
        2.0,
    );
    let expected = 5.0 / (1.0 + c * 5.0 * 2.0 / m);
    println!("body drag: {body:.5} m/s vs {expected:.5}");
    assert!((body - expected).abs() < 5e-3 * (5.0 - expected));
    let drag = RotorDragSpec {
        in_plane: 1.19e-4,
        axial: 0.0,
        thrust_coefficient: 3.2e-5,
    };
    let thrust = m * 9.81 / 4.0;
    let omega = rotor_speed(thrust, drag.thrust_coefficient);
    let rotor = run(
        PlantEffects {
            rotor_drag: Some(drag.clone()),
            ..Default::default()
        },
        9.81,
        thrust,
        0.05,
    );
    let expected = 5.0 * (-4.0 * drag.in_plane * omega * 0.05 / m).exp();
    println!("rotor drag: {rotor:.6} m/s vs {expected:.6}");
    assert!((rotor - expected).abs() < 1e-2 * (5.0 - expected));
}

/// The Dryden turbulence's sample PSD (Welch: Hann window, 4096-sample segments overlapping
/// by half, 2²⁰ samples at 10 Hz) matches the analytic spectrum within 20 % over a decade of
/// frequency, [0.3, 3] × each component's corner V/L. Each compared value is the mean over five
/// adjacent bins (the estimate's own scatter is then ~3 %).
#[test]
fn dryden_turbulence_has_the_dryden_spectrum() {
    let spec = DrydenSpec {
        intensity: [1.0, 0.8, 0.5],
        scale_length: [20.0, 20.0, 5.0],
        airspeed: 4.0,
        seed: 3,
    };
    let dt = 0.1;
    let n = 1 << 20;
    let mut d = Dryden::new(&spec, dt);
    let samples: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let s = d.sample();
            [s.x, s.y, s.z]
        })
        .collect();
    let seg = 4096;
    let pi = std::f64::consts::PI;
    let window: Vec<f64> = (0..seg)
        .map(|i| 0.5 - 0.5 * (2.0 * pi * i as f64 / seg as f64).cos())
        .collect();
    let w2: f64 = window.iter().map(|w| w * w).sum();
    let domega = 2.0 * pi / (seg as f64 * dt);
    #[allow(clippy::needless_range_loop)] // c indexes the spec's arrays and the samples
    for c in 0..3 {
        let corner = spec.airspeed / spec.scale_length[c];
        let bins: Vec<usize> = (1..seg / 2)
            .filter(|&k| {
                let w = k as f64 * domega;
                w >= 0.3 * corner && w <= 3.0 * corner
            })
            .collect();
        let lo = bins[0].saturating_sub(2).max(1);
        let hi = bins[bins.len() - 1] + 2;
        // One-sided PSD in (m/s)² per (rad/s) at bins lo..=hi, averaged over the segments.
        let mut psd = vec![0.0; hi + 1];
        let mut count = 0.0;
        let mut start = 0;
        while start + seg <= n {
            for (k, p) in psd.iter_mut().enumerate().take(hi + 1).skip(lo) {
                let (mut re, mut im) = (0.0, 0.0);
                let w = 2.0 * pi * k as f64 / seg as f64;
                for (i, (s, wi)) in samples[start..start + seg].iter().zip(&window).enumerate() {
                    let x = s[c] * wi;
                    re += x * (w * i as f64).cos();
                    im -= x * (w * i as f64).sin();
                }
                *p += (re * re + im * im) * 2.0 * dt / w2 / (2.0 * pi);
            }
            count += 1.0;
            start += seg / 2;
        }
        let mut worst = 0.0f64;
        for &k in &bins {
            let (mut measured, mut analytic) = (0.0, 0.0);
            for (j, p) in psd.iter().enumerate().take(k + 3).skip(k - 2) {
                measured += p / count;
                analytic += spec.psd(c, j as f64 * domega);
            }
            worst = worst.max((measured / analytic - 1.0).abs());
        }
        println!(
            "component {c}: {} bins over [0.3, 3] × V/L, worst PSD error {worst:.3}",
            bins.len()
        );
        assert!(bins.len() >= 10 && worst < 0.2, "component {c}: {worst}");
    }
}

/// Viscous joint friction: a free joint (zero gravity, the vehicle floating) decays at the rate
/// b (M⁻¹)_qq of the multibody's own damping; Coulomb friction stops it after v₀ / ((M⁻¹)_qq F).
#[test]
fn joint_friction_decays_a_free_swing_at_the_predicted_rate() {
    let v = vehicle();
    let layout = StateLayout::new(4, 2);
    let model = Model::new(&v, 0.0);
    let mut x = vec![0.0; 16];
    x[layout.joint(1)] = 0.5;
    let mass = model.mass_matrix(&x[..8], &mut model.data());
    let m_inv = mass.try_inverse().unwrap();
    let mobility = m_inv[(7, 7)];
    let v0 = 0.05;
    let run = |viscous: f64, coulomb: f64, seconds: f64| -> f64 {
        let mut engine = EnginePlant::new(
            &v,
            PlantConfig {
                dt: 1e-4,
                substeps: 1,
                gravity: 0.0,
            },
        )
        .unwrap();
        let mut x0 = x.clone();
        x0[layout.joint_rates().start + 1] = v0;
        engine.set_state(&x0).unwrap();
        let effects = PlantEffects {
            joint_viscous_friction: vec![0.0, viscous],
            joint_coulomb_friction: vec![0.0, coulomb],
            ..Default::default()
        };
        let zero = vec![0.0; 6];
        let mut plant = ActuatedPlant::new(&mut engine, &v, &[], &effects, &zero);
        for _ in 0..(seconds / 1e-4).round() as usize {
            plant.step(&zero).unwrap();
        }
        plant.plant.state()[layout.joint_rates().start + 1]
    };
    let b = 0.002;
    let rate = b * mobility;
    let t = 1.0 / rate;
    let measured = run(b, 0.0, t);
    println!(
        "viscous: q̇₂ after 1/λ = {t:.3} s: {measured:.5} vs {:.5}",
        v0 * (-1f64).exp()
    );
    assert!((measured - v0 * (-1f64).exp()).abs() < 0.02 * v0);
    let f = 0.002;
    let stop = v0 / (mobility * f);
    let half = run(0.0, f, 0.5 * stop);
    println!(
        "Coulomb: q̇₂ at half the stopping time {stop:.3} s: {half:.5} vs {:.5}",
        0.5 * v0
    );
    assert!((half - 0.5 * v0).abs() < 0.05 * v0);
    let after = run(0.0, f, 1.2 * stop);
    assert!(after.abs() < 0.02 * v0, "{after}");
}

/// The agreement check reports a mismatch when the engine has rotor lag or rotor drag and the
/// model does not (the model itself is right).
#[test]
fn agree_catches_a_plant_with_rotor_lag_or_drag() {
    let v = vehicle();
    let model = Model::new(&v, 9.81);
    for (label, effects) in [
        (
            "rotor lag",
            PlantEffects {
                rotor_dynamics: Some(RotorDynamics {
                    tau_up: 0.0125,
                    tau_down: 0.025,
                    rate_limit: None,
                }),
                ..Default::default()
            },
        ),
        (
            "rotor drag",
            PlantEffects {
                rotor_drag: Some(RotorDragSpec {
                    in_plane: 1.19e-4,
                    axial: 2.32e-4,
                    thrust_coefficient: 3.2e-5,
                }),
                ..Default::default()
            },
        ),
    ] {
        let cfg = LadderConfig {
            plant_effects: effects,
            ..Default::default()
        };
        let check = check_agreement(&v, &model, &cfg).unwrap();
        let worst = check.trajectories.largest_detection_ratio();
        println!(
            "{label}: {:?}, worst D0 at {worst:.1e}× (tolerance + E), mismatched {:?}",
            check.verdict,
            &check.trajectories.mismatched_channels
                [..check.trajectories.mismatched_channels.len().min(4)]
        );
        assert_eq!(check.verdict, Verdict::Mismatch, "{label}");
    }
}

/// `[plant]` mistakes exit 2 and name the key: a negative time constant, a delay that is not a
/// whole number of engine steps, a turbulence scale of zero, an unknown key.
#[test]
fn bad_plant_input_exits_2_naming_the_key() {
    let dir = common::tempdir().unwrap();
    let urdf = common::manifest("urdf/muav.urdf");
    let head = format!(
        "[vehicle]\nurdf = {:?}\n[initial]\nposition = [0.0, 0.0, 1.0]\nattitude_deg = [0.0, 0.0, 0.0]\n\
         joints_deg = [0.0, 90.0]\n         [reference]\nposition = [0.0, 0.0, 1.0]\n[simulation]\nduration = 1.0\n\
         engine_dt = 0.001\nfeedback = \"truth\"\n",
        urdf.display().to_string()
    );
    let cases = [
        (
            "[plant]\nrotor_time_constant_up = -0.01\n",
            "plant.rotor_time_constant_up",
        ),
        ("[plant]\nactuator_delay = 0.0015\n", "plant.actuator_delay"),
        (
            "[plant.turbulence]\nintensity = [1.0, 1.0, 1.0]\nscale_length = [0.0, 10.0, 5.0]\n",
            "plant.turbulence.scale_length",
        ),
        ("[plant]\nrotor_lag = 0.01\n", "rotor_lag"),
    ];
    for (i, (plant, key)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad_{i}.toml"));
        std::fs::write(&path, format!("{head}{plant}")).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_muav-validate"))
            .args(["run", "--experiment"])
            .arg(&path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{plant}: {stderr}");
        assert!(
            stderr.contains(key),
            "{plant}: {stderr} does not name {key}"
        );
        assert!(
            stderr.contains(&format!("bad_{i}.toml")),
            "{stderr} does not name the file"
        );
    }
}

/// A sensor latency of k engine steps makes the sensor read the state of k steps ago: with
/// true-state feedback (the flight itself unchanged) and the same noise, the latent pose
/// sensor's samples differ from the prompt one's by exactly the truth's change over the
/// latency (here one 10 ms control period, the trace's sample period).
#[test]
fn a_sensor_latency_of_k_steps_reads_the_state_of_k_steps_ago() {
    use muav_validate::experiment::Feedback;
    use muav_validate::run::run_experiment;
    let exp = common::experiment("paper_case.toml");
    let mut late = exp.clone();
    late.plant_effects.sensor_latency_steps = vec![("pose".to_string(), 10)];
    let a = run_experiment(&exp, Feedback::Truth, false).unwrap().engine;
    let b = run_experiment(&late, Feedback::Truth, false)
        .unwrap()
        .engine;
    assert_eq!(
        a.truth, b.truth,
        "truth feedback: the flight does not change"
    );
    assert!((a.sample_period - 0.01).abs() < 1e-12);
    let (pa, pb) = (&a.measurements[0], &b.measurements[0]);
    assert_eq!(pa.sensor, "pose");
    // The pose sensor measures X, Y, Z, ψ and the joints.
    let layout = muav_validate::vehicle::state::StateLayout::new(4, 2);
    let rows: Vec<usize> = [0, 1, 2, layout.yaw()]
        .into_iter()
        .chain(layout.joints())
        .collect();
    let mut worst = 0.0f64;
    let mut checked = 0;
    for (i, t) in pa.time.iter().enumerate() {
        let k = (t / a.sample_period).round() as usize;
        if k == 0 || k >= a.truth.len() {
            continue;
        }
        for (c, &row) in rows.iter().enumerate() {
            let expected = a.truth[k - 1][row] - a.truth[k][row];
            worst = worst.max((pb.values[i][c] - pa.values[i][c] - expected).abs());
        }
        checked += 1;
    }
    println!("{checked} samples, worst deviation {worst:e}");
    // Only rounding: the samples are the same noise on states 10 steps apart.
    assert!(checked > 1000 && worst < 1e-12, "{worst}");
}
