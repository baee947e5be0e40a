//! What an experiment's recording shows (composed through [`crate::output::rrd::Recording`], the
//! only user of rerun): one `sim_time` timeline, and
//! - `world/engine/<body>`: the engine vehicle drawn from the URDF; `world/model/<body>` the
//!   analytic model's shadow run (green ghost); `world/estimate/<body>` the estimate (blue
//!   ghost); `world/reference/<body>` the setpoint pose (grey ghost);
//!   `world/trails/{base,end_effector}` the paths of the base and of the last link's CoM;
//! - per state group `<group>` = `position` (m), `attitude` (°), `joints` (°), `velocity`
//!   (m/s), `attitude_rate` (°/s), `joint_rates` (°/s), and per channel `<channel>` of the
//!   group (`X Y Z`, `phi theta psi`, `q1 … qn`, the rates with a `d` prefix):
//!   - `plots/<group>/<channel>/{truth,estimate,reference}`;
//!   - `plots/estimation_error/<group>/<channel>/{error,plus_3_sigma,minus_3_sigma}`:
//!     x̂ − x (angles wrapped) and ±3σ from the filter's covariance;
//!   - `plots/engine_vs_model/<group>/<channel>`: engine minus the model's shadow run;
//! - `plots/thrust/<rotor>/{value,lower,upper}` (N) and, when the plant models its actuators,
//!   `achieved` (the thrust the rotor delivered); `plots/joint_torque/<joint>/{value,lower,upper}`
//!   (N·m); `plots/wind/{x,y,z}` (m/s, when the plant has wind);
//! - `plots/nis`, `plots/clearance/{arm_to_base,ground}` (m);
//! - `events`: saturation on and off, dropped measurements, each criterion's verdict.
//!
//! Angles are plotted in degrees (the one place besides the `_deg` file fields where they
//! are); every series carries a short legend name and the units are in the view titles.
//!
//! The default layout (blueprint): the 3D world with the events below it on the left; on the
//! right a grid of position, attitude and joints, their estimation errors with ±3σ, the rotor
//! thrusts and joint torques with their limits, and tabs of the rates, engine − model, wind,
//! clearance and NIS. Views of data a run does not have (no filter, no shadow, no wind) are
//! left out.

use crate::control::controller::wrap_angle;
use crate::experiment::Experiment;
use crate::output::rrd::{Blueprint, Layout, RecordError, Recording, View, ViewKind};
use crate::run::RunOutcome;
use crate::vehicle::limits::InputLimits;
use crate::vehicle::state::{Group, StateLayout};
use crate::vehicle::world_poses;
use std::path::{Path, PathBuf};

/// How a state group is plotted: its entity name, title, unit and the factor from SI.
struct GroupPlot {
    group: Group,
    key: &'static str,
    title: &'static str,
    unit: &'static str,
    scale: f64,
}

/// The plot of `group`, or with `slides` of its prismatic joints' channels (m, m/s).
fn group_plot(group: Group, slides: bool) -> GroupPlot {
    if slides {
        let (key, title, unit) = match group {
            Group::JointRates => ("slide_rates", "prismatic joint rates", "m/s"),
            _ => ("slides", "prismatic joints", "m"),
        };
        return GroupPlot {
            group,
            key,
            title,
            unit,
            scale: 1.0,
        };
    }
    let (key, title) = match group {
        Group::Position => ("position", "position"),
        Group::Attitude => ("attitude", "attitude"),
        Group::Joints => ("joints", "joints"),
        Group::Velocity => ("velocity", "velocity"),
        Group::AttitudeRate => ("attitude_rate", "attitude rate"),
        Group::JointRates => ("joint_rates", "joint rates"),
    };
    let coordinate = matches!(group, Group::Position | Group::Attitude | Group::Joints);
    let (unit, scale) = match (group.is_angular(), coordinate) {
        (false, true) => ("m", 1.0),
        (false, false) => ("m/s", 1.0),
        (true, true) => ("°", 180.0 / std::f64::consts::PI),
        (true, false) => ("°/s", 180.0 / std::f64::consts::PI),
    };
    GroupPlot {
        group,
        key,
        title,
        unit,
        scale,
    }
}

/// The plotted state groups of `layout`, each with its channels: every group in its own unit
/// and, for an arm with sliders, their coordinates and rates as groups of their own (m, m/s),
/// so that no plot mixes degrees and metres.
fn plotted(layout: &StateLayout) -> Vec<(GroupPlot, Vec<usize>)> {
    let mut out = Vec::new();
    for g in Group::ALL {
        out.push((group_plot(g, false), layout.group_in_unit(g).collect()));
        let slides: Vec<usize> = layout
            .group(g)
            .filter(|&i| layout.is_angular(i) != g.is_angular())
            .collect();
        if !slides.is_empty() {
            out.push((group_plot(g, true), slides));
        }
    }
    out
}

/// A channel's legend name: the state layout's name with Greek letters for the angles.
fn display_name(layout: &StateLayout, i: usize) -> String {
    layout
        .channel_name(i)
        .replace("theta", "θ")
        .replace("phi", "φ")
        .replace("psi", "ψ")
}

/// Colour of the `k`-th channel of a group: X / φ / q1 red, Y / θ / q2 green, Z / ψ / q3
/// blue, then further hues for longer arms.
fn channel_color(k: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 8] = [
        [228, 60, 50],
        [60, 180, 75],
        [60, 130, 230],
        [170, 90, 220],
        [240, 150, 30],
        [30, 190, 190],
        [230, 90, 170],
        [150, 150, 60],
    ];
    PALETTE[k % PALETTE.len()]
}

fn lighter(c: [u8; 3]) -> [u8; 4] {
    let l = |v: u8| (u16::from(v) + (255 - u16::from(v)) * 11 / 20) as u8;
    [l(c[0]), l(c[1]), l(c[2]), 255]
}

fn opaque(c: [u8; 3]) -> [u8; 4] {
    [c[0], c[1], c[2], 255]
}

fn translucent(c: [u8; 3], alpha: u8) -> [u8; 4] {
    [c[0], c[1], c[2], alpha]
}

const LIMIT_COLOR: [u8; 4] = [150, 150, 150, 200];

/// The camera of the 3D view: looking at the middle of everything the run visits (base
/// path and setpoints), from ahead, to the right and above, far enough to see all of it.
fn eye(layout: &StateLayout, exp: &Experiment, outcome: &RunOutcome) -> ([f64; 3], [f64; 3]) {
    let tr = &outcome.engine;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in tr.truth.iter().chain(&tr.setpoint) {
        for (a, v) in x[layout.position()].iter().enumerate() {
            if v.is_finite() {
                lo[a] = lo[a].min(*v);
                hi[a] = hi[a].max(*v);
            }
        }
    }
    if lo.iter().any(|v| !v.is_finite()) {
        lo = [0.0; 3];
        hi = [0.0; 3];
    }
    let reach = exp
        .plant_vehicle
        .rotors
        .iter()
        .map(|r| r.position.norm() + r.radius)
        .fold(0.5, f64::max);
    let centre = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max) + 2.0 * reach;
    let direction = [1.0, -1.4, 0.8];
    let norm = direction.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
    let distance = 1.3 * extent + 0.5;
    let position = [0, 1, 2].map(|a| centre[a] + direction[a] / norm * distance);
    (position, centre)
}

/// The default layout of a run's recording (see the module documentation).
fn blueprint(
    layout: &StateLayout,
    exp: &Experiment,
    outcome: &RunOutcome,
    has_wind: bool,
) -> Blueprint {
    const COORDINATES: &[Group] = &[Group::Position, Group::Attitude, Group::Joints];
    const RATES: &[Group] = &[Group::Velocity, Group::AttitudeRate, Group::JointRates];
    let title = |p: &GroupPlot, what: &str| format!("{}{what} [{}]", p.title, p.unit);
    let plots = plotted(layout);
    let of = |groups: &'static [Group]| {
        plots
            .iter()
            .map(|(p, _)| p)
            .filter(move |p| groups.contains(&p.group))
    };
    let mut grid: Vec<Layout> = Vec::new();
    for p in of(COORDINATES) {
        grid.push(View::time_series(title(p, ""), format!("/plots/{}", p.key)).into());
    }
    if outcome.engine.estimation.is_some() {
        for p in of(COORDINATES) {
            grid.push(
                View::time_series(
                    title(p, " estimation error ±3σ"),
                    format!("/plots/estimation_error/{}", p.key),
                )
                .into(),
            );
        }
    }
    grid.push(View::time_series("rotor thrust [N]", "/plots/thrust").into());
    if layout.n_joints > 0 {
        let unit = if layout.prismatic != 0 {
            "joint torque [N·m] and slider force [N]"
        } else {
            "joint torque [N·m]"
        };
        grid.push(View::time_series(unit, "/plots/joint_torque").into());
    }
    let mut more: Vec<Layout> = Vec::new();
    for p in of(RATES) {
        more.push(View::time_series(title(p, ""), format!("/plots/{}", p.key)).into());
    }
    if outcome.engine.estimation.is_some() {
        for p in of(RATES) {
            more.push(
                View::time_series(
                    title(p, " estimation error ±3σ"),
                    format!("/plots/estimation_error/{}", p.key),
                )
                .into(),
            );
        }
    }
    if outcome.shadow.is_some() {
        for p in of(&Group::ALL) {
            more.push(
                View::time_series(
                    format!("engine − model {} [{}]", p.title, p.unit),
                    format!("/plots/engine_vs_model/{}", p.key),
                )
                .into(),
            );
        }
    }
    grid.push(Layout::Tabs(more));
    let mut below_world: Vec<Layout> =
        vec![View::new(ViewKind::TextLog, "events", "/events").into()];
    if has_wind {
        below_world.push(View::time_series("wind [m/s]", "/plots/wind").into());
    }
    if !outcome.clearance.is_empty() {
        below_world.push(View::time_series("clearance [m]", "/plots/clearance").into());
    }
    if outcome.engine.estimation.is_some() {
        below_world.push(
            View::time_series("NIS [–]", "/plots/nis")
                .with_legend(None)
                .into(),
        );
    }
    let (position, target) = eye(layout, exp, outcome);
    let left = Layout::Vertical(
        vec![
            View::new(ViewKind::Spatial3D, "world", "/world")
                .with_eye(position, target)
                .into(),
            Layout::Tabs(below_world),
        ],
        vec![0.72, 0.28],
    );
    Blueprint {
        root: Layout::Horizontal(vec![left, Layout::Grid(3, grid)], vec![0.3, 0.7]),
        timeline: Some("sim_time".into()),
        collapse_side_panels: true,
    }
}

/// Static names, colours and widths of every series (the legend stays short: "X", "X est",
/// "X ref"; the limits share one name and colour).
fn log_styles(
    rec: &Recording,
    layout: &StateLayout,
    outcome: &RunOutcome,
    names: &[String],
    n_rotors: usize,
) {
    let estimation = outcome.engine.estimation.is_some();
    for (p, channels) in plotted(layout) {
        for (k, &i) in channels.iter().enumerate() {
            let name = layout.channel_name(i);
            let label = display_name(layout, i);
            let c = channel_color(k);
            let base = format!("plots/{}/{name}", p.key);
            rec.log_series_style(
                &format!("{base}/reference"),
                &format!("{label} ref"),
                translucent(c, 110),
                4.0,
            );
            rec.log_series_style(&format!("{base}/truth"), &label, opaque(c), 1.5);
            if estimation {
                rec.log_series_style(
                    &format!("{base}/estimate"),
                    &format!("{label} est"),
                    lighter(c),
                    1.0,
                );
                let err = format!("plots/estimation_error/{}/{name}", p.key);
                rec.log_series_style(&format!("{err}/error"), &label, opaque(c), 1.0);
                for side in ["plus_3_sigma", "minus_3_sigma"] {
                    rec.log_series_style(
                        &format!("{err}/{side}"),
                        &format!("{label} ±3σ"),
                        translucent(c, 150),
                        1.0,
                    );
                }
            }
            if outcome.shadow.is_some() {
                rec.log_series_style(
                    &format!("plots/engine_vs_model/{}/{name}", p.key),
                    &label,
                    opaque(c),
                    1.0,
                );
            }
        }
    }
    for (j, name) in names.iter().enumerate() {
        let (root, k) = match j.checked_sub(n_rotors) {
            None => ("plots/thrust", j),
            Some(k) => ("plots/joint_torque", k),
        };
        let c = channel_color(k);
        rec.log_series_style(&format!("{root}/{name}/value"), name, opaque(c), 1.5);
        for side in ["lower", "upper"] {
            rec.log_series_style(&format!("{root}/{name}/{side}"), "limits", LIMIT_COLOR, 1.0);
        }
        if root == "plots/thrust" && !outcome.engine.actuators.is_empty() {
            rec.log_series_style(
                &format!("{root}/{name}/achieved"),
                &format!("{name} achieved"),
                lighter(c),
                1.0,
            );
        }
    }
    if !outcome.engine.actuators.is_empty() {
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            rec.log_series_style(
                &format!("plots/wind/{axis}"),
                axis,
                opaque(channel_color(k)),
                1.5,
            );
        }
    }
    rec.log_series_style(
        "plots/clearance/arm_to_base",
        "arm to base",
        opaque(channel_color(3)),
        1.5,
    );
    rec.log_series_style(
        "plots/clearance/ground",
        "ground",
        opaque(channel_color(4)),
        1.5,
    );
    rec.log_series_style("plots/nis", "NIS", opaque(channel_color(2)), 1.0);
}

/// Writes the recording of one run to `path`, sampling every `every` recorded samples.
pub fn record_run(
    exp: &Experiment,
    outcome: &RunOutcome,
    path: &Path,
    every: usize,
) -> Result<PathBuf, RecordError> {
    let run = RunLog::new(exp, outcome);
    let rec = Recording::create(path, "muav-validate")?;
    run.log_setup(&rec)?;
    let every = every.max(1);
    let tr = &outcome.engine;
    let mut trails = Trails::default();
    let mut was_saturated = false;
    for k in (0..tr.time.len()).step_by(every) {
        rec.set_time(tr.time[k]);
        run.log_truth(&rec, k, every, &mut trails);
        run.log_inputs(&rec, k, &mut was_saturated);
        run.log_shadow(&rec, k);
        run.log_estimate(&rec, k);
    }
    run.log_verdicts(&rec);
    rec.finish()
}

/// What one run's recording is made from: the run, the plant vehicle's layout and input
/// limits, and the plotted state groups.
struct RunLog<'a> {
    exp: &'a Experiment,
    outcome: &'a RunOutcome,
    layout: StateLayout,
    limits: InputLimits,
    groups: Vec<(GroupPlot, Vec<usize>)>,
    has_wind: bool,
}

/// The base's and the end effector's trails: a point every 5 frames.
#[derive(Default)]
struct Trails {
    base: Vec<[f64; 3]>,
    tip: Vec<[f64; 3]>,
}

impl<'a> RunLog<'a> {
    fn new(exp: &'a Experiment, outcome: &'a RunOutcome) -> Self {
        let layout = exp.plant_vehicle.layout();
        let groups = plotted(&layout);
        Self {
            exp,
            outcome,
            layout,
            limits: InputLimits::from_vehicle(&exp.plant_vehicle),
            groups,
            has_wind: outcome
                .engine
                .actuators
                .iter()
                .any(|a| a.wind.iter().any(|w| *w != 0.0)),
        }
    }

    /// The blueprint, the series' styles and the vehicles' shapes: engine, reference, and
    /// the model's shadow and the estimate where the run has them.
    fn log_setup(&self, rec: &Recording) -> Result<(), RecordError> {
        let (exp, outcome) = (self.exp, self.outcome);
        rec.send_blueprint(&blueprint(&self.layout, exp, outcome, self.has_wind))?;
        let n_rotors = exp.plant_vehicle.rotors.len();
        log_styles(rec, &self.layout, outcome, &self.limits.names, n_rotors);
        rec.log_z_up("world");
        rec.log_vehicle_shapes("world/engine", &exp.plant_vehicle, None);
        rec.log_vehicle_shapes(
            "world/reference",
            &exp.model_vehicle,
            Some([160, 160, 160, 70]),
        );
        if outcome.shadow.is_some() {
            rec.log_vehicle_shapes("world/model", &exp.model_vehicle, Some([80, 220, 120, 90]));
        }
        if outcome.engine.estimation.is_some() {
            rec.log_vehicle_shapes(
                "world/estimate",
                &exp.model_vehicle,
                Some([70, 130, 255, 90]),
            );
        }
        Ok(())
    }

    /// Sample `k`'s true and reference poses, the trails, and every state channel's truth
    /// and reference.
    fn log_truth(&self, rec: &Recording, k: usize, every: usize, trails: &mut Trails) {
        let (exp, tr, layout) = (self.exp, &self.outcome.engine, &self.layout);
        let vehicle = &exp.plant_vehicle;
        let x = &tr.truth[k];
        let poses = world_poses(vehicle, x);
        rec.log_vehicle_poses("world/engine", vehicle, &poses);
        rec.log_vehicle_poses(
            "world/reference",
            &exp.model_vehicle,
            &world_poses(&exp.model_vehicle, &tr.setpoint[k]),
        );
        // Trails: a point every 5 frames, the strip re-logged every 25 (its size grows with
        // the square of the run's length otherwise).
        let frame = k / every;
        if frame.is_multiple_of(5) {
            if let [px, py, pz] = x[layout.position()] {
                trails.base.push([px, py, pz]);
            }
            if let (Some(pose), Some(body)) = (poses.last(), vehicle.bodies.last()) {
                let c = pose.transform_point(&body.inertial.com.into());
                trails.tip.push([c.x, c.y, c.z]);
            }
        }
        if frame.is_multiple_of(25) || k + every >= tr.time.len() {
            rec.log_line_strip("world/trails/base", &trails.base, [255, 200, 60, 255]);
            rec.log_line_strip(
                "world/trails/end_effector",
                &trails.tip,
                [240, 90, 200, 255],
            );
        }
        for (p, channels) in &self.groups {
            for &i in channels {
                let base = format!("plots/{}/{}", p.key, layout.channel_name(i));
                rec.log_scalar(&format!("{base}/truth"), p.scale * x[i]);
                rec.log_scalar(&format!("{base}/reference"), p.scale * tr.setpoint[k][i]);
            }
        }
    }

    /// Sample `k`'s commanded inputs with their limits, what the actuators delivered, the
    /// wind, the clearances, and an event when the saturation switches.
    fn log_inputs(&self, rec: &Recording, k: usize, was_saturated: &mut bool) {
        let (tr, limits) = (&self.outcome.engine, &self.limits);
        let n_rotors = self.exp.plant_vehicle.rotors.len();
        for (j, u) in tr.inputs[k].iter().enumerate() {
            let name = &limits.names[j];
            let root = if j < n_rotors {
                "plots/thrust"
            } else {
                "plots/joint_torque"
            };
            rec.log_scalar(&format!("{root}/{name}/value"), *u);
            rec.log_scalar(&format!("{root}/{name}/lower"), limits.lower[j]);
            rec.log_scalar(&format!("{root}/{name}/upper"), limits.upper[j]);
        }
        if let Some(a) = tr.actuators.get(k) {
            for (name, &thrust) in limits.names.iter().zip(&a.thrust) {
                rec.log_scalar(&format!("plots/thrust/{name}/achieved"), thrust);
            }
            if self.has_wind {
                for (axis, w) in ["x", "y", "z"].iter().zip(a.wind) {
                    rec.log_scalar(&format!("plots/wind/{axis}"), w);
                }
            }
        }
        if let Some(c) = self.outcome.clearance.get(k) {
            rec.log_scalar("plots/clearance/arm_to_base", c.arm_to_base);
            rec.log_scalar("plots/clearance/ground", c.ground);
        }
        if tr.saturated[k] != *was_saturated {
            let event = if tr.saturated[k] {
                "input saturation on"
            } else {
                "input saturation off"
            };
            rec.log_event("events", event);
            *was_saturated = tr.saturated[k];
        }
    }

    /// The model's shadow at sample `k`'s time (sampled at the control rate) and the
    /// engine-minus-model differences.
    fn log_shadow(&self, rec: &Recording, k: usize) {
        let Some(shadow) = &self.outcome.shadow else {
            return;
        };
        let (exp, tr, layout) = (self.exp, &self.outcome.engine, &self.layout);
        let (t, x) = (tr.time[k], &tr.truth[k]);
        let shadow_dt = exp.controller.control_dt;
        let ks = ((t / shadow_dt).round() as usize).min(shadow.truth.len().saturating_sub(1));
        let Some(xm) = shadow.truth.get(ks) else {
            return;
        };
        rec.log_vehicle_poses(
            "world/model",
            &exp.model_vehicle,
            &world_poses(&exp.model_vehicle, xm),
        );
        for (p, channels) in &self.groups {
            for &i in channels {
                rec.log_scalar(
                    &format!("plots/engine_vs_model/{}/{}", p.key, layout.channel_name(i)),
                    p.scale * (x[i] - xm[i]),
                );
            }
        }
    }

    /// Sample `k`'s estimate: its pose, each channel's estimate, error and ±3σ, the NIS, and
    /// an event when measurement channels were dropped.
    fn log_estimate(&self, rec: &Recording, k: usize) {
        let Some(est) = self.outcome.engine.estimation.as_ref() else {
            return;
        };
        let (exp, tr, layout) = (self.exp, &self.outcome.engine, &self.layout);
        let (t, x, xe) = (tr.time[k], &tr.truth[k], &est.estimate[k]);
        rec.log_vehicle_poses(
            "world/estimate",
            &exp.model_vehicle,
            &world_poses(&exp.model_vehicle, xe),
        );
        for (p, channels) in &self.groups {
            for &i in channels {
                let name = layout.channel_name(i);
                rec.log_scalar(&format!("plots/{}/{name}/estimate", p.key), p.scale * xe[i]);
                let error = if p.group == Group::Attitude {
                    wrap_angle(xe[i] - x[i])
                } else {
                    xe[i] - x[i]
                };
                let sigma = est.variance[k][i].max(0.0).sqrt();
                let base = format!("plots/estimation_error/{}/{name}", p.key);
                rec.log_scalar(&format!("{base}/error"), p.scale * error);
                rec.log_scalar(&format!("{base}/plus_3_sigma"), p.scale * 3.0 * sigma);
                rec.log_scalar(&format!("{base}/minus_3_sigma"), -p.scale * 3.0 * sigma);
            }
        }
        if let Some((nis, _)) = est.nis.get(k) {
            rec.log_scalar("plots/nis", *nis);
        }
        let dropped = tr
            .measurements
            .iter()
            .filter_map(|m| {
                let i = m.time.iter().position(|s| (s - t).abs() < 1e-12)?;
                Some(m.values[i].iter().filter(|v| v.is_nan()).count())
            })
            .sum::<usize>();
        if dropped > 0 {
            rec.log_event(
                "events",
                &format!("{dropped} measurement channel(s) dropped"),
            );
        }
    }

    /// At the run's last time: every criterion's verdict, and the divergence if any.
    fn log_verdicts(&self, rec: &Recording) {
        let outcome = self.outcome;
        if let Some(t) = outcome.engine.time.last() {
            rec.set_time(*t);
        }
        for c in &outcome.criteria {
            rec.log_event(
                "events",
                &format!(
                    "[{}] {} = {:.4e} {} (limit {:.4e})",
                    if c.passed { "PASS" } else { "FAIL" },
                    c.name,
                    c.value,
                    c.unit,
                    c.limit
                ),
            );
        }
        if let Some(d) = &outcome.diverged {
            rec.log_event(
                "events",
                &format!(
                    "DIVERGED at t = {:.3} s: {} ({})",
                    d.time,
                    d.channel.as_deref().unwrap_or("-"),
                    d.reason
                ),
            );
        }
    }
}
