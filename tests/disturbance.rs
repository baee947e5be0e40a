//! Estimate feedback that survives model mismatch: disturbance states, the IMU, offset-free
//! control, and the failure of the paper's filter kept visible.

mod common;

use common::experiment;
use muav_validate::experiment::{DisturbanceSelection, Experiment, Feedback};
use muav_validate::model::integrate::Rk4;
use muav_validate::model::{Model, ModelData};
use muav_validate::run::{build_flight, run_experiment, FromFile, RunOutcome};
use muav_validate::sim::closed_loop::{fly, LoopError, LoopOptions, LoopPlant};
use muav_validate::vehicle::state::{Group, StateLayout};

/// The analytic model as a plant with a constant generalized-force disturbance (component
/// form): the disturbance the filters model, exactly.
struct DisturbedModel {
    model: Model,
    data: ModelData<f64>,
    rk: Rk4,
    x: Vec<f64>,
    disturbance: Vec<f64>,
    acceleration: Option<[f64; 3]>,
}

impl LoopPlant for DisturbedModel {
    fn state(&mut self) -> Vec<f64> {
        self.x.clone()
    }
    fn base_acceleration(&self) -> Option<[f64; 3]> {
        self.acceleration
    }
    fn gravity(&self) -> f64 {
        self.model.gravity()
    }
    fn step(&mut self, u: &[f64]) -> Result<(), LoopError> {
        let v = self.model.layout().linear_velocity();
        let before: Vec<f64> = self.x[v.clone()].to_vec();
        self.rk
            .step_disturbed(
                &self.model,
                &mut self.data,
                &mut self.x,
                u,
                &self.disturbance,
                1e-3,
            )
            .map_err(LoopError::Model)?;
        self.acceleration = Some(std::array::from_fn(|k| {
            (self.x[v.start + k] - before[k]) / 1e-3
        }));
        Ok(())
    }
    fn dt(&self) -> f64 {
        1e-3
    }
}

fn disturbance_aware(mut exp: Experiment) -> Experiment {
    exp.estimator.as_mut().unwrap().disturbance.selection =
        DisturbanceSelection::Listed(vec![2, 4, 5, 6, 7]);
    exp
}

/// On a plant that is the model plus a constant wrench, the filter's disturbance states
/// recover every component of it: the machinery (model input path, augmented propagation
/// and update) is exact. The paper case's flight, 20 s, wide priors; within 2 % by 10 s
/// (the estimate's own noise: σ ≈ 0.02 N, 0.01 N·m).
#[test]
fn disturbance_states_recover_a_wrench_the_model_can_represent() {
    let mut exp = experiment("paper_case.toml");
    let spec = exp.estimator.as_mut().unwrap();
    spec.disturbance.selection = DisturbanceSelection::Observable;
    spec.disturbance.initial_std = vec![5.0, 5.0, 5.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    spec.disturbance.random_walk = vec![0.003, 0.003, 0.003, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4];
    let model = Model::new(&exp.model_vehicle, 9.81);
    let truth = vec![0.0, 0.0, -4.9, 0.0, 1.0, 0.0, 1.0, 1.0];
    let mut plant = DisturbedModel {
        data: model.data(),
        rk: Rk4::new(16),
        x: exp.initial_state.clone(),
        disturbance: truth.clone(),
        model: model.clone(),
        acceleration: None,
    };
    let mut flight = build_flight(&exp, &model, &FromFile, Feedback::Truth).unwrap();
    let trace = fly(
        &mut plant,
        &mut flight,
        model.layout(),
        exp.duration,
        LoopOptions {
            consistency: false,
            keep_samples: true,
        },
    )
    .unwrap();
    let est = trace.estimation.as_ref().unwrap();
    assert!(
        est.failure.is_none() && trace.diverged.is_none(),
        "{:?} {:?}",
        est.failure,
        trace.diverged
    );
    let k = trace.time.iter().position(|t| *t >= 10.0).unwrap();
    let names = &est.augmented_names;
    println!("{names:?} at 10 s: {:?}", est.augmented[k]);
    for (name, value) in names.iter().zip(&est.augmented[k]) {
        let c = [
            "force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z", "joint_1",
            "joint_2",
        ]
        .iter()
        .position(|n| n == name)
        .unwrap();
        assert!(
            (value - truth[c]).abs() < 0.02 * truth[c].abs().max(1.0),
            "{name}: {value} vs {}",
            truth[c]
        );
    }
}

fn heavier_base(exp: &mut Experiment, factor: f64) {
    exp.plant_vehicle.bodies[0].inertial.mass *= factor;
}

/// The failure stays visible: with the plant's base 3 % heavier than the model's, the
/// paper's filter (no disturbance state) explains the missing lift as tilt and the paper
/// case misses its criteria; the disturbance-aware UKF estimates the vertical force and
/// meets them.
#[test]
fn a_three_percent_heavier_base_defeats_the_papers_filter_not_the_disturbance_aware_one() {
    let mut paper = experiment("paper_case.toml");
    heavier_base(&mut paper, 1.03);
    let aware = disturbance_aware(paper.clone());
    let (a, b) = (
        run_experiment(&paper, Feedback::Estimate, false).unwrap(),
        run_experiment(&aware, Feedback::Estimate, false).unwrap(),
    );
    let fz = {
        let tr = b.engine.estimation.as_ref().unwrap();
        let k = tr
            .augmented_names
            .iter()
            .position(|n| n == "force_z")
            .unwrap();
        tr.augmented.last().unwrap()[k]
    };
    let excess = -0.03 * paper.model_vehicle.bodies[0].inertial.mass * 9.81;
    println!(
        "base +3 %: paper's filter attitude {:.2}° (passed {}); disturbance-aware {:.3}° (passed {}), force_z {fz:.3} N vs {excess:.3} N",
        a.metrics.max_attitude_error_in_window.to_degrees(),
        a.passed,
        b.metrics.max_attitude_error_in_window.to_degrees(),
        b.passed
    );
    assert!(!a.passed, "the paper's filter should miss the criteria");
    assert!(b.passed, "{:?}", b.criteria);
    assert!(
        (fz - excess).abs() < 0.1 * excess.abs(),
        "force_z {fz} vs {excess}"
    );
}

/// The unmodelled payload (0.5 kg at the end effector, plant only), six seeds: after 10 s
/// the estimated disturbance (its mean over 10–20 s) matches the payload's gravity wrench
/// at the reference within 10 % (4.9 N down; 0.98 N·m on the base's pitch and on each joint:
/// 0.5 kg · g at 0.2 m), and the run meets the experiment's criteria. The paper's filter
/// diverges on the same plant.
#[test]
fn an_unmodelled_payload_is_estimated_as_its_gravity_wrench() {
    let exp = experiment("unmodelled_payload.toml");
    let weight = 0.5 * 9.81;
    let truth = [
        ("force_z", -weight),
        ("torque_y", -0.2 * weight),
        ("joint_1", -0.2 * weight),
        ("joint_2", -0.2 * weight),
    ];
    for seed in 1..=6 {
        let mut e = exp.clone();
        e.estimator.as_mut().unwrap().seed = seed;
        let out = run_experiment(&e, Feedback::Estimate, false).unwrap();
        assert!(
            out.passed,
            "seed {seed}: {:?}",
            out.criteria
                .iter()
                .filter(|c| !c.passed)
                .collect::<Vec<_>>()
        );
        let tr = out.engine.estimation.as_ref().unwrap();
        let after: Vec<usize> = (0..out.engine.time.len())
            .filter(|&k| out.engine.time[k] >= 10.0)
            .collect();
        for (name, value) in truth {
            let i = tr.augmented_names.iter().position(|n| n == name).unwrap();
            let est = after.iter().map(|&k| tr.augmented[k][i]).sum::<f64>() / after.len() as f64;
            println!("seed {seed}: {name} {est:.3} vs {value:.3}");
            assert!(
                (est - value).abs() < 0.1 * value.abs(),
                "seed {seed}: {name} {est} vs {value}"
            );
        }
    }
    let mut paper = exp.clone();
    paper.imu = None;
    let spec = paper.estimator.as_mut().unwrap();
    spec.disturbance.selection = DisturbanceSelection::None;
    spec.config.process_noise = muav_validate::estimate::paper_process_noise(16);
    spec.config.dt = 0.01;
    paper.controller.offset_free = false;
    let out = run_experiment(&paper, Feedback::Estimate, false).unwrap();
    println!(
        "the paper's filter on the payload plant: {:?}",
        out.diverged
    );
    assert!(
        out.diverged.is_some(),
        "the paper's filter should lose the estimate"
    );
}

fn worst(out: &RunOutcome, g: Group) -> f64 {
    out.estimation
        .as_ref()
        .unwrap()
        .worst_rmse(&StateLayout::new(4, 2), g)
}

/// What the disturbance states cost when nothing is wrong (nominal paper case, 10 seeds,
/// RMS over seeds of the worst channel): position, attitude and joints estimation RMSE within
/// 10 % of the paper's filter, over the experiment's window (from 2 s) and from 5 s. The base
/// torques' narrow default prior is what keeps the attitude there: the paper's sensors see
/// them only through the position, and with a 0.02 N·m prior the filter spends the first
/// seconds explaining its estimation error as a torque (+24 % over the 2–20 s window).
#[test]
fn the_disturbance_states_cost_little_when_nothing_is_wrong() {
    let mut sums = [[0.0f64; 4]; 2];
    for seed in 1..=10 {
        for (i, aware) in [false, true].into_iter().enumerate() {
            let mut e = experiment("paper_case.toml");
            e.estimator.as_mut().unwrap().seed = seed;
            if aware {
                e = disturbance_aware(e);
            }
            let out = run_experiment(&e, Feedback::Estimate, false).unwrap();
            sums[i][0] += worst(&out, Group::Position).powi(2);
            sums[i][1] += worst(&out, Group::Attitude).powi(2);
            sums[i][2] += worst(&out, Group::Joints).powi(2);
            e.estimator.as_mut().unwrap().rmse_from_time = 5.0;
            let late = run_experiment(&e, Feedback::Estimate, false).unwrap();
            sums[i][3] += worst(&late, Group::Attitude).powi(2);
        }
    }
    let ratio = |k: usize| (sums[1][k] / sums[0][k]).sqrt();
    println!(
        "disturbance-aware / paper: position {:.3}, attitude {:.3} (from 5 s {:.3}), joints {:.3}",
        ratio(0),
        ratio(1),
        ratio(3),
        ratio(2)
    );
    for k in 0..4 {
        assert!(ratio(k) < 1.1, "cost {} on group {k}", ratio(k));
    }
}

/// A CI-sized mismatch campaign (the shipped campaign's draws, 8 samples, LQR-I): the
/// paper's UKF fails on most mismatched plants, the disturbance-aware UKF converges on
/// nearly all (at most one below its count on the nominal plants with the same noise), the
/// IMU on all, like true-state feedback.
#[test]
fn the_mismatch_campaign_in_small() {
    use muav_validate::campaign::{run_campaign, CampaignSpec, Outcome};
    let exp = muav_validate::experiment::load_experiment(&common::manifest(
        "experiments/campaigns/paper_case_mismatch.toml",
    ))
    .unwrap();
    let mut spec = CampaignSpec::from_experiment(&exp).unwrap();
    spec.samples = 8;
    spec.configurations
        .retain(|c| c.controller == muav_validate::control::lqr::ControllerKind::LqrI);
    let labels: Vec<String> = spec.configurations.iter().map(|c| c.label()).collect();
    let count = |spec: &CampaignSpec| -> Vec<usize> {
        let trials = run_campaign(&exp, spec, None, None, &|| {}).unwrap();
        (0..spec.configurations.len())
            .map(|c| {
                trials
                    .iter()
                    .filter(|t| t.plan.configuration == c && t.outcome == Outcome::Converged)
                    .count()
            })
            .collect()
    };
    let mismatched = count(&spec);
    let mut nominal_spec = spec.clone();
    nominal_spec.mismatch = Default::default();
    let nominal = count(&nominal_spec);
    for (l, (m, n)) in labels.iter().zip(mismatched.iter().zip(&nominal)) {
        println!("{l:<30} mismatched {m}/8, nominal {n}/8");
    }
    let of = |name: &str| labels.iter().position(|l| l == name).unwrap();
    let (truth, paper, aware, imu) = (
        of("lqr_i / truth"),
        of("lqr_i / ukf"),
        of("lqr_i / ukf+disturbance"),
        of("lqr_i / ukf+disturbance+imu"),
    );
    assert_eq!(mismatched[truth], 8);
    assert!(
        mismatched[paper] <= 2,
        "the paper's filter: {}",
        mismatched[paper]
    );
    assert!(mismatched[aware] >= 7 && mismatched[aware] + 1 >= nominal[aware]);
    assert_eq!(mismatched[imu], 8);
    assert_eq!(nominal[paper], 8);
}

/// The hexacopter's mismatch campaign (`hexa_mismatch.toml`: the quadcopter's factors,
/// samples and seeds, all 40) converges with LQR-I and the disturbance-aware UKF at least as
/// often as the quadcopter's: the quadcopter's rate is inside or below the hexacopter's 95 %
/// Wilson interval. The check can fail: with the paper's joint-rate process noise (1e-6,
/// which the hexacopter file scales to its lighter arm) the hexacopter's interval lies
/// wholly below the quadcopter's rate.
#[test]
fn the_hexacopter_converges_at_least_as_often_as_the_quadcopter() {
    use muav_validate::campaign::roa::{wilson_interval, Z95};
    use muav_validate::campaign::{run_campaign, CampaignSpec, Outcome};
    let converged = |exp: &muav_validate::experiment::Experiment| -> usize {
        let mut spec = CampaignSpec::from_experiment(exp).unwrap();
        spec.configurations
            .retain(|c| c.label() == "lqr_i / ukf+disturbance");
        assert_eq!(spec.configurations.len(), 1);
        let trials = run_campaign(exp, &spec, None, None, &|| {}).unwrap();
        assert_eq!(trials.len(), 40);
        trials
            .iter()
            .filter(|t| t.outcome == Outcome::Converged)
            .count()
    };
    let load = |name: &str| {
        muav_validate::experiment::load_experiment(&common::manifest(&format!(
            "experiments/campaigns/{name}"
        )))
        .unwrap()
    };
    let quad = converged(&load("paper_case_mismatch.toml"));
    let hexa_exp = load("hexa_mismatch.toml");
    let hexa = converged(&hexa_exp);
    let mut untuned = hexa_exp.clone();
    let filter = untuned.estimator.as_mut().unwrap();
    let nx = filter.config.process_noise.len();
    filter.config.process_noise = muav_validate::estimate::paper_process_noise(nx);
    assert_ne!(
        filter.config.process_noise,
        hexa_exp.estimator.as_ref().unwrap().config.process_noise
    );
    let paper_noise = converged(&untuned);
    let rate = quad as f64 / 40.0;
    let (_, hexa_upper) = wilson_interval(hexa, 40, Z95);
    let (_, untuned_upper) = wilson_interval(paper_noise, 40, Z95);
    println!(
        "converged of 40: quadcopter {quad}, hexacopter {hexa} (upper {hexa_upper:.3}), \
         with the paper's joint-rate noise {paper_noise} (upper {untuned_upper:.3})"
    );
    assert!(quad >= 36, "the quadcopter's own campaign: {quad} of 40");
    assert!(hexa_upper >= rate, "hexacopter {hexa} of 40 against {quad}");
    assert!(
        untuned_upper < rate,
        "the check cannot fail: {paper_noise} of 40 with the paper's noise"
    );
}

/// With the IMU (and the weights the LQG prediction chose), the closed loop from 15 s over
/// ten seeds meets the bounds the paper's sensors cannot: position < 1 cm RMS per axis,
/// attitude < 0.3°, joints < 0.2°; and "attitude better than 2°" (maximum) on every seed.
/// The paper's sensors' figures are printed beside them.
#[test]
fn with_the_imu_the_closed_loop_meets_the_rms_bounds() {
    let mut worst = [[0.0f64; 4]; 2];
    let mut below_two = [0; 2];
    for seed in 1..=10 {
        for (i, name) in ["paper_case_imu.toml", "paper_case.toml"]
            .iter()
            .enumerate()
        {
            let mut e = experiment(name);
            e.estimator.as_mut().unwrap().seed = seed;
            let out = run_experiment(&e, Feedback::Estimate, false).unwrap();
            let m = &out.metrics;
            let w = &mut worst[i];
            w[0] = w[0].max(m.rms_position_error_in_window);
            w[1] = w[1].max(m.rms_attitude_error_in_window);
            w[2] = w[2].max(m.rms_joint_error_in_window);
            w[3] = w[3].max(m.max_attitude_error_in_window);
            below_two[i] += usize::from(m.max_attitude_error_in_window < 2f64.to_radians());
        }
    }
    for (i, label) in ["IMU", "paper's sensors"].iter().enumerate() {
        println!(
            "{label}: worst of 10 seeds from 15 s: position RMS {:.2} cm, attitude RMS {:.3}°, joints RMS {:.3}°, attitude max {:.2}° (below 2° on {}/10)",
            worst[i][0] * 100.0,
            worst[i][1].to_degrees(),
            worst[i][2].to_degrees(),
            worst[i][3].to_degrees(),
            below_two[i]
        );
    }
    assert!(worst[0][0] < 0.01);
    assert!(worst[0][1] < 0.3f64.to_radians());
    assert!(worst[0][2] < 0.2f64.to_radians());
    assert_eq!(below_two[0], 10);
}

/// Bad disturbance and IMU settings are refused before anything runs, exit 2 with the key
/// named: negative, non-finite or misnamed values, and an IMU rate that is not a whole number
/// of engine steps.
#[test]
fn bad_disturbance_and_imu_settings_exit_2_naming_the_key() {
    let cases = [
        (
            "force_random_walk = 0.003",
            "force_random_walk = -0.1",
            "estimator.disturbance_model.force_random_walk",
        ),
        (
            "initial_std_torque = 0.02",
            "initial_std_torque = nan",
            "estimator.disturbance_model.initial_std_torque",
        ),
        (
            "estimate_biases = true",
            "estimate_biases = true\ngyro_noise_density = -1e-4",
            "imu.gyro_noise_density",
        ),
        (
            "estimate_biases = true",
            "estimate_biases = true\naccel_bias_random_walk = inf",
            "imu.accel_bias_random_walk",
        ),
        (
            "estimate_biases = true",
            "estimate_biases = true\ngyro_noise = 1e-4",
            "gyro_noise",
        ),
        (
            "estimate_biases = true",
            "estimate_biases = true\nvertical_force = \"wieght\"",
            "imu.vertical_force",
        ),
        (
            "rate = 200.0                      # Hz\n",
            "rate = 300.0                      # Hz\n",
            "imu.rate",
        ),
        (
            "disturbance = \"observable\"",
            "disturbance = \"some\"",
            "estimator.disturbance",
        ),
        (
            "disturbance = \"observable\"",
            "disturbance = [\"force_w\"]",
            "estimator.disturbance",
        ),
    ];
    common::assert_edits_exit_2_naming_the_key("paper_case_imu.toml", &cases);
}

/// The accelerometer's reading of a vertical force estimate read as a weight
/// (`[imu] vertical_force = "weight"`) is the reading of the vehicle that has that weight: a
/// model whose base is Δm heavier, at a roll of 10° and a pitch of 5°, arm bent. Read as a
/// felt force (the default) it is off by F_z sin φ cos θ / m on body Y, which is what pins the
/// payload's roll estimate; this is the planted defect the check must see.
#[test]
fn a_weight_estimate_is_read_as_the_heavier_vehicle_reads() {
    use muav_validate::sensor::imu::{Imu, ImuSpec, VerticalForce};
    use muav_validate::sensor::{MeasurementContext, Sensor};
    let v = muav_validate::vehicle::load_urdf(&common::manifest("urdf/muav.urdf")).unwrap();
    let light = Model::new(&v, 9.81);
    let extra = 0.5;
    let mut heavy_vehicle = v.clone();
    heavy_vehicle.bodies[0].inertial.mass += extra;
    let heavy = Model::new(&heavy_vehicle, 9.81);
    let l = light.layout();
    let mut x = vec![0.0; l.nx()];
    x[l.position().end - 1] = 2.0;
    x[l.roll()] = 10f64.to_radians();
    x[l.pitch()] = 5f64.to_radians();
    x[l.joint(0)] = 0.3;
    x[l.joint(1)] = std::f64::consts::FRAC_PI_2;
    let inputs = [13.0, 12.8, 12.9, 13.1, 0.0, 0.0];
    let read = |m: &Model, mode: VerticalForce, f_z: f64| {
        let mut spec = ImuSpec::default_at(200.0, 1);
        spec.vertical_force = mode;
        let mut imu = Imu::new(spec, m);
        let mut d = vec![0.0; l.nq()];
        d[2] = f_z;
        let mut y = [0.0; 6];
        let context = MeasurementContext {
            inputs: &inputs,
            disturbance: &d,
            payload: None,
            bias: &[0.0; 6],
        };
        imu.predict(&x, &context, &mut y);
        y
    };
    let truth = read(&heavy, VerticalForce::Felt, 0.0);
    let weight = read(&light, VerticalForce::Weight, -extra * 9.81);
    let felt = read(&light, VerticalForce::Felt, -extra * 9.81);
    let worst = |y: &[f64; 6]| (0..6).map(|k| (y[k] - truth[k]).abs()).fold(0.0, f64::max);
    // The felt reading's body-Y error, F_z sin φ cos θ / m: about 0.09 m/s² here.
    let predicted =
        extra * 9.81 * 10f64.to_radians().sin() * 5f64.to_radians().cos() / light.total_mass();
    // Measured 0.183 against 0.179: the rest is the arm's motion relative to the base.
    assert!(
        ((felt[4] - truth[4]).abs() - predicted).abs() < 0.1 * predicted,
        "felt: {felt:?} against {truth:?}, predicted body-Y error {predicted}"
    );
    // The weight reading is exact for a rigid vehicle. What is left is the arm's motion
    // relative to the base, which a force on the base and a heavier base drive differently:
    // measured 0.0045 m/s² (2.5 % of the felt error); the bound is 4 times that.
    assert!(
        worst(&weight) < 0.1 * predicted,
        "weight: {weight:?} against {truth:?} (felt error {predicted})"
    );
    assert!(
        weight[..3] == truth[..3],
        "the gyroscope does not see the force"
    );
}
