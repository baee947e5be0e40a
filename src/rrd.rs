//! The rerun writer (`.rrd` files): the only module that touches rerun. Recordings are written to a
//! temporary file beside their destination and renamed only once complete and flushed, so a
//! crash never leaves a truncated `.rrd` under the final name.
//!
//! Entity layout: `world/<ghost>/<body>` carries each body's pose (Transform3D, logged whole
//! every frame) and its shapes (static, in the body frame); time series go under `plots/…`.
//! One timeline: `sim_time` (s).

use crate::vehicle::{Geometry, Vehicle};
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: cannot create the recording: {reason}", path.display())]
    Create { path: PathBuf, reason: String },
    #[error("{}: cannot finish the recording: {reason}", path.display())]
    Finish { path: PathBuf, reason: String },
    #[error("{}: cannot read the recording back: {reason}", path.display())]
    Read { path: PathBuf, reason: String },
}

/// An open recording with one `sim_time` timeline.
pub struct Recording {
    stream: rerun::RecordingStream,
    temporary: PathBuf,
    destination: PathBuf,
}

fn quat(iso: &Isometry3<f64>) -> rerun::Quaternion {
    let q = iso.rotation;
    rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

fn color(c: &[u8; 4]) -> rerun::Color {
    rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
}

fn translation(iso: &Isometry3<f64>) -> [f32; 3] {
    let t = iso.translation.vector;
    [t.x as f32, t.y as f32, t.z as f32]
}

impl Recording {
    /// Starts a recording that will be saved to `destination` by [`Self::finish`].
    pub fn create(destination: &Path, application: &'static str) -> Result<Self, RecordError> {
        let file_name = destination
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_else(|| "recording.rrd".into());
        let temporary =
            destination.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
        let stream = rerun::RecordingStreamBuilder::new(application)
            .save(&temporary)
            .map_err(|e| RecordError::Create {
                path: destination.to_path_buf(),
                reason: e.to_string(),
            })?;
        Ok(Self {
            stream,
            temporary,
            destination: destination.to_path_buf(),
        })
    }

    /// Sets the current `sim_time` (s).
    pub fn set_time(&self, seconds: f64) {
        self.stream.set_duration_secs("sim_time", seconds);
    }

    /// Logs the shapes of every body (static) under `root/<body>`, coloured by `rgba` (0..255)
    /// or by the URDF materials.
    pub fn log_vehicle_shapes(&self, root: &str, vehicle: &Vehicle, rgba: Option<[u8; 4]>) {
        for body in &vehicle.bodies {
            for (i, shape) in body.visuals.iter().enumerate() {
                let color = rgba.unwrap_or_else(|| {
                    shape
                        .rgba
                        .map(|c| c.map(|v| (v * 255.0).round() as u8))
                        .unwrap_or([200, 200, 200, 255])
                });
                let path = format!("{root}/{}/shape_{i}", body.name);
                let center = translation(&shape.origin);
                let q = quat(&shape.origin);
                let result = match &shape.geometry {
                    Geometry::Box { size } => self.stream.log_static(
                        path,
                        &rerun::Boxes3D::from_half_sizes([[
                            size.x as f32 / 2.0,
                            size.y as f32 / 2.0,
                            size.z as f32 / 2.0,
                        ]])
                        .with_centers([center])
                        .with_quaternions([q])
                        .with_colors([
                            rerun::Color::from_unmultiplied_rgba(
                                color[0], color[1], color[2], color[3],
                            ),
                        ]),
                    ),
                    Geometry::Cylinder { radius, length } => self.stream.log_static(
                        path,
                        &rerun::Cylinders3D::from_lengths_and_radii(
                            [*length as f32],
                            [*radius as f32],
                        )
                        .with_centers([center])
                        .with_quaternions([q])
                        .with_colors([
                            rerun::Color::from_unmultiplied_rgba(
                                color[0], color[1], color[2], color[3],
                            ),
                        ]),
                    ),
                    Geometry::Capsule { radius, length } => self.stream.log_static(
                        path,
                        &rerun::Capsules3D::from_lengths_and_radii(
                            [*length as f32],
                            [*radius as f32],
                        )
                        .with_translations([center])
                        .with_quaternions([q])
                        .with_colors([
                            rerun::Color::from_unmultiplied_rgba(
                                color[0], color[1], color[2], color[3],
                            ),
                        ]),
                    ),
                    Geometry::Sphere { radius } => self.stream.log_static(
                        path,
                        &rerun::Ellipsoids3D::from_centers_and_radii([center], [*radius as f32])
                            .with_colors([rerun::Color::from_unmultiplied_rgba(
                                color[0], color[1], color[2], color[3],
                            )]),
                    ),
                };
                // Logging into a file sink only fails on a programming error of the archetype.
                let _ = result;
            }
        }
        // Rotor disks (from the rotor extension) on the base.
        let base = &vehicle.bodies[0].name;
        for r in &vehicle.rotors {
            let color = rgba.unwrap_or(match r.spin {
                crate::vehicle::Spin::Ccw => [60, 160, 255, 160],
                crate::vehicle::Spin::Cw => [255, 90, 90, 160],
            });
            let axis = nalgebra::Unit::new_normalize(r.axis);
            let q = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &axis)
                .unwrap_or_else(nalgebra::UnitQuaternion::identity);
            let _ = self.stream.log_static(
                format!("{root}/{base}/{}", r.name),
                &rerun::Cylinders3D::from_lengths_and_radii([0.005f32], [r.radius as f32])
                    .with_centers([[
                        r.position.x as f32,
                        r.position.y as f32,
                        r.position.z as f32,
                    ]])
                    .with_quaternions([rerun::Quaternion::from_xyzw([
                        q.i as f32, q.j as f32, q.k as f32, q.w as f32,
                    ])])
                    .with_colors([rerun::Color::from_unmultiplied_rgba(
                        color[0], color[1], color[2], color[3],
                    )]),
            );
        }
    }

    /// Logs the world pose of every body of `vehicle` under `root/<body>` at the current time.
    pub fn log_vehicle_poses(&self, root: &str, vehicle: &Vehicle, poses: &[Isometry3<f64>]) {
        for (body, pose) in vehicle.bodies.iter().zip(poses) {
            let _ = self.stream.log(
                format!("{root}/{}", body.name),
                &rerun::Transform3D::from_translation_rotation(translation(pose), quat(pose)),
            );
        }
    }

    /// Sends the default layout of an experiment recording (a blueprint): the 3D world on the
    /// left; on the right, tabs of time series (state, estimation error, inputs, clearance and
    /// NIS, engine versus model) above the event log.
    pub fn send_default_blueprint(&self) -> Result<(), RecordError> {
        use rerun::blueprint::{
            Blueprint, BlueprintActivation, Horizontal, Spatial3DView, Tabs, TextLogView,
            TimeSeriesView, Vertical,
        };
        let plots = Tabs::new([
            TimeSeriesView::new("state")
                .with_origin("/plots/state")
                .into(),
            TimeSeriesView::new("estimation error ±3σ")
                .with_origin("/plots/estimation_error")
                .into(),
            TimeSeriesView::new("inputs and limits")
                .with_origin("/plots/inputs")
                .into(),
            TimeSeriesView::new("clearance")
                .with_origin("/plots/clearance")
                .into(),
            TimeSeriesView::new("NIS").with_origin("/plots/nis").into(),
            TimeSeriesView::new("engine − model")
                .with_origin("/plots/engine_vs_model")
                .into(),
        ]);
        let right = Vertical::new([
            plots.into(),
            TextLogView::new("events").with_origin("/events").into(),
        ]);
        let root = Horizontal::new([
            Spatial3DView::new("world").with_origin("/world").into(),
            right.into(),
        ]);
        Blueprint::new(root)
            .send(&self.stream, BlueprintActivation::default())
            .map_err(|e| RecordError::Create {
                path: self.destination.clone(),
                reason: format!("blueprint: {e}"),
            })
    }

    /// Logs a 3D polyline (e.g. a trail) at the current time, replacing the previous one.
    pub fn log_line_strip(&self, entity: &str, points: &[[f64; 3]], rgba: [u8; 4]) {
        let strip: Vec<[f32; 3]> = points
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
        let _ = self.stream.log(
            entity.to_string(),
            &rerun::LineStrips3D::new([strip]).with_colors([rerun::Color::from_unmultiplied_rgba(
                rgba[0], rgba[1], rgba[2], rgba[3],
            )]),
        );
    }

    /// Logs 2D points with one colour each (a scatter), static.
    pub fn log_points_2d(&self, entity: &str, points: &[[f64; 2]], rgba: &[[u8; 4]], radius: f32) {
        let pts: Vec<[f32; 2]> = points.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
        let colors: Vec<rerun::Color> = rgba.iter().map(color).collect();
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::Points2D::new(pts)
                .with_colors(colors)
                .with_radii([radius]),
        );
    }

    /// Logs 3D points with one colour each (a scatter), static.
    pub fn log_points_3d(&self, entity: &str, points: &[[f64; 3]], rgba: &[[u8; 4]], radius: f32) {
        let pts: Vec<[f32; 3]> = points
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
        let colors: Vec<rerun::Color> = rgba.iter().map(color).collect();
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::Points3D::new(pts)
                .with_colors(colors)
                .with_radii([radius]),
        );
    }

    /// Logs a 2D polyline (a curve in a plot plane), static.
    pub fn log_line_strip_2d(&self, entity: &str, points: &[[f64; 2]], rgba: [u8; 4]) {
        let strip: Vec<[f32; 2]> = points.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::LineStrips2D::new([strip]).with_colors([color(&rgba)]),
        );
    }

    /// Logs a static text document (e.g. a report) at `entity`.
    pub fn log_text_document(&self, entity: &str, text: &str) {
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::TextDocument::new(text.to_string()),
        );
    }

    /// A blueprint of one 2D view per origin in `views` (tabs) beside a 3D view of `world`.
    pub fn send_plot_blueprint(
        &self,
        world: &str,
        views: &[(String, String)],
    ) -> Result<(), RecordError> {
        use rerun::blueprint::{
            Blueprint, BlueprintActivation, Horizontal, Spatial2DView, Spatial3DView, Tabs,
        };
        let tabs = Tabs::new(
            views
                .iter()
                .map(|(name, origin)| {
                    Spatial2DView::new(name.clone())
                        .with_origin(origin.clone())
                        .into()
                })
                .collect::<Vec<_>>(),
        );
        let root = Horizontal::new([
            tabs.into(),
            Spatial3DView::new("initial positions")
                .with_origin(world.to_string())
                .into(),
        ]);
        Blueprint::new(root)
            .send(&self.stream, BlueprintActivation::default())
            .map_err(|e| RecordError::Create {
                path: self.destination.clone(),
                reason: format!("blueprint: {e}"),
            })
    }

    /// Logs one scalar sample of a time series at the current time.
    pub fn log_scalar(&self, entity: &str, value: f64) {
        let _ = self
            .stream
            .log(entity.to_string(), &rerun::Scalars::new([value]));
    }

    /// Logs a text event at the current time.
    pub fn log_event(&self, entity: &str, text: &str) {
        let _ = self
            .stream
            .log(entity.to_string(), &rerun::TextLog::new(text.to_string()));
    }

    /// Flushes and moves the recording to its destination.
    pub fn finish(self) -> Result<PathBuf, RecordError> {
        let Recording {
            stream,
            temporary,
            destination,
        } = self;
        let result = stream
            .flush_blocking()
            .map_err(|e| e.to_string())
            .and_then(|()| {
                drop(stream);
                std::fs::rename(&temporary, &destination).map_err(|e| e.to_string())
            });
        match result {
            Ok(()) => Ok(destination),
            Err(reason) => {
                // Nothing partial is left behind under either name.
                let _ = std::fs::remove_file(&temporary);
                Err(RecordError::Finish {
                    path: destination,
                    reason,
                })
            }
        }
    }

    /// Abandons the recording: the temporary file is removed and nothing is written.
    pub fn abandon(self) {
        let Recording {
            stream, temporary, ..
        } = self;
        drop(stream);
        let _ = std::fs::remove_file(&temporary);
    }
}

/// What a recording file holds, read back with rerun's own decoder.
#[derive(Clone, Debug, Default)]
pub struct RecordingContents {
    /// Entity paths with data in the recording (not the blueprint), e.g. "/plots/nis".
    pub entity_paths: std::collections::BTreeSet<String>,
    /// Entity paths of the blueprint (the default layout), when one was sent.
    pub blueprint_paths: std::collections::BTreeSet<String>,
    /// Messages decoded.
    pub messages: usize,
}

/// Decodes the recording at `path` completely (every message must decode).
pub fn read_recording(path: &Path) -> Result<RecordingContents, RecordError> {
    use rerun::external::re_log_encoding::rrd::Decoder;
    use rerun::log::{Chunk, LogMsg};
    let bad = |reason: String| RecordError::Read {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
    let mut out = RecordingContents::default();
    for msg in Decoder::<LogMsg>::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.map_err(|e| bad(e.to_string()))?;
        out.messages += 1;
        if let LogMsg::ArrowMsg(store, arrow) = &msg {
            let chunk = Chunk::from_arrow_msg(arrow).map_err(|e| bad(e.to_string()))?;
            let entity = chunk.entity_path().to_string();
            if store.is_blueprint() {
                out.blueprint_paths.insert(entity);
            } else {
                out.entity_paths.insert(entity);
            }
        }
    }
    Ok(out)
}
