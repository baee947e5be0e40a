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
    /// The recording for `path` could not be started: `reason`.
    #[error("{}: cannot create the recording: {reason}", path.display())]
    Create {
        /// The recording's file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The recording could not be flushed or moved to `path`: `reason`.
    #[error("{}: cannot finish the recording: {reason}", path.display())]
    Finish {
        /// The recording's file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The recording at `path` could not be decoded: `reason`.
    #[error("{}: cannot read the recording back: {reason}", path.display())]
    Read {
        /// The recording's file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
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

    /// Sends `blueprint` as the recording's default layout (made active when the file is
    /// opened).
    pub fn send_blueprint(&self, blueprint: &Blueprint) -> Result<(), RecordError> {
        blueprint::send(&self.stream, blueprint).map_err(|reason| RecordError::Create {
            path: self.destination.clone(),
            reason: format!("blueprint: {reason}"),
        })
    }

    /// Styles the time series at `entity` (static): its legend name, colour and line width
    /// (UI points).
    pub fn log_series_style(&self, entity: &str, name: &str, rgba: [u8; 4], width: f32) {
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::SeriesLines::new()
                .with_names([name.to_string()])
                .with_colors([color(&rgba)])
                .with_widths([width]),
        );
    }

    /// Declares `entity` a right-handed world with Z up (static), so that 3D views start
    /// upright.
    pub fn log_z_up(&self, entity: &str) {
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::ViewCoordinates::RIGHT_HAND_Z_UP(),
        );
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

    /// Logs a static Markdown document (e.g. a report with its tables) at `entity`.
    pub fn log_markdown_document(&self, entity: &str, markdown: &str) {
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::TextDocument::from_markdown(markdown.to_string()),
        );
    }

    /// Logs 2D polylines (axes, ticks, curves in a plot plane), static, `width` in scene
    /// units.
    pub fn log_line_strips_2d(
        &self,
        entity: &str,
        strips: &[Vec<[f64; 2]>],
        rgba: [u8; 4],
        width: f32,
    ) {
        let strips: Vec<Vec<[f32; 2]>> = strips
            .iter()
            .map(|s| s.iter().map(|p| [p[0] as f32, p[1] as f32]).collect())
            .collect();
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::LineStrips2D::new(strips)
                .with_colors([color(&rgba)])
                .with_radii([width / 2.0]),
        );
    }

    /// Logs text labels at 2D positions (static), always shown.
    pub fn log_labels_2d(
        &self,
        entity: &str,
        positions: &[[f64; 2]],
        labels: &[String],
        rgba: [u8; 4],
    ) {
        let pts: Vec<[f32; 2]> = positions
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32])
            .collect();
        let _ = self.stream.log_static(
            entity.to_string(),
            &rerun::Points2D::new(pts)
                .with_labels(labels.iter().cloned())
                .with_show_labels(true)
                .with_colors([color(&rgba)])
                .with_radii([0.0f32]),
        );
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

/// Where a time series view puts its legend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    /// Top left.
    LeftTop,
    /// Top right.
    RightTop,
    /// Bottom left.
    LeftBottom,
    /// Bottom right.
    RightBottom,
}

/// What a view of a blueprint draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewKind {
    /// Scalars against the timeline.
    TimeSeries,
    /// A 2D scene (y down).
    Spatial2D,
    /// A 3D scene.
    Spatial3D,
    /// Text events.
    TextLog,
    /// One text document.
    TextDocument,
}

/// One view of a blueprint: its kind, title, origin entity and options.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// What the view draws.
    pub kind: ViewKind,
    /// The view's title (units belong here, e.g. "position \[m\]").
    pub name: String,
    /// The entity the view is anchored at; it shows everything below it.
    pub origin: String,
    /// Time series: where the legend goes (`None`: no legend).
    pub legend: Option<Corner>,
    /// 3D: the camera's position and the point it looks at (world frame, Z up).
    pub eye: Option<([f64; 3], [f64; 3])>,
    /// 2D: the scene rectangle shown at first, [x_min, x_max, y_min, y_max].
    pub bounds: Option<[f64; 4]>,
}

impl View {
    /// A view of `kind` titled `name` at `origin`, with its legend at the top left and no eye or
    /// bounds.
    pub fn new(kind: ViewKind, name: impl Into<String>, origin: impl Into<String>) -> Self {
        Self {
            kind,
            name: name.into(),
            origin: origin.into(),
            legend: Some(Corner::LeftTop),
            eye: None,
            bounds: None,
        }
    }
    /// A time series view titled `name` at `origin`.
    pub fn time_series(name: impl Into<String>, origin: impl Into<String>) -> Self {
        Self::new(ViewKind::TimeSeries, name, origin)
    }
    /// The view with its legend at `legend` (`None`: no legend).
    pub fn with_legend(mut self, legend: Option<Corner>) -> Self {
        self.legend = legend;
        self
    }
    /// The view with its 3D camera at `position` (m, world frame) looking at `look_target`.
    pub fn with_eye(mut self, position: [f64; 3], look_target: [f64; 3]) -> Self {
        self.eye = Some((position, look_target));
        self
    }
    /// The view with the 2D scene rectangle `bounds` (x_min, x_max, y_min, y_max) shown at first.
    pub fn with_bounds(mut self, bounds: [f64; 4]) -> Self {
        self.bounds = Some(bounds);
        self
    }
}

/// A layout of views: containers nest views and other containers.
#[derive(Clone, Debug, PartialEq)]
pub enum Layout {
    /// A single view.
    View(View),
    /// Left to right, with the relative widths (empty: equal).
    Horizontal(Vec<Layout>, Vec<f32>),
    /// Top to bottom, with the relative heights (empty: equal).
    Vertical(Vec<Layout>, Vec<f32>),
    /// A grid of this many columns, filled row by row.
    Grid(u32, Vec<Layout>),
    /// Tabs, the first one shown.
    Tabs(Vec<Layout>),
}

impl From<View> for Layout {
    fn from(v: View) -> Self {
        Layout::View(v)
    }
}

/// A recording's default layout: the views, the timeline shown, and whether the viewer's side
/// panels (blueprint tree, selection) start collapsed to leave the room to the views.
#[derive(Clone, Debug, PartialEq)]
pub struct Blueprint {
    /// The outermost layout.
    pub root: Layout,
    /// The timeline the time panel starts on (`None`: the time panel is hidden, for
    /// recordings without time).
    pub timeline: Option<String>,
    /// Whether the viewer's side panels start collapsed.
    pub collapse_side_panels: bool,
}

/// Writes a blueprint with rerun's blueprint archetypes (the same entities the SDK's
/// `rerun::blueprint` builder writes, plus the view properties it does not expose: legend
/// corner, 3D eye, 2D bounds).
mod blueprint {
    use super::{Blueprint, Corner, Layout, View, ViewKind};
    use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg};
    use rerun::external::re_sdk_types::blueprint::archetypes as bp;
    use rerun::external::re_sdk_types::blueprint::components as bpc;
    use rerun::external::re_sdk_types::datatypes;
    use rerun::external::uuid::Uuid;

    type Stream = rerun::RecordingStream;

    fn path_of(layout: &Layout, id: Uuid) -> String {
        match layout {
            Layout::View(_) => format!("view/{id}"),
            _ => format!("container/{id}"),
        }
    }

    fn log_view(rec: &Stream, view: &View, id: Uuid) -> Result<(), String> {
        let e = |err: rerun::RecordingStreamError| err.to_string();
        let base = format!("view/{id}");
        let class = match view.kind {
            ViewKind::TimeSeries => "TimeSeries",
            ViewKind::Spatial2D => "2D",
            ViewKind::Spatial3D => "3D",
            ViewKind::TextLog => "TextLog",
            ViewKind::TextDocument => "TextDocument",
        };
        rec.log(
            format!("{base}/ViewContents"),
            &bp::ViewContents::new([bpc::QueryExpression("$origin/**".into())]),
        )
        .map_err(e)?;
        rec.log(
            base.clone(),
            &bp::ViewBlueprint::new(bpc::ViewClass(class.into()))
                .with_display_name(view.name.clone())
                .with_space_origin(view.origin.clone()),
        )
        .map_err(e)?;
        if view.kind == ViewKind::TimeSeries {
            let legend = match view.legend {
                None => bp::PlotLegend::new().with_visible(false),
                Some(c) => bp::PlotLegend::new()
                    .with_visible(true)
                    .with_corner(match c {
                        Corner::LeftTop => bpc::Corner2D::LeftTop,
                        Corner::RightTop => bpc::Corner2D::RightTop,
                        Corner::LeftBottom => bpc::Corner2D::LeftBottom,
                        Corner::RightBottom => bpc::Corner2D::RightBottom,
                    }),
            };
            rec.log(format!("{base}/PlotLegend"), &legend).map_err(e)?;
            // Every plot shows the same stretch of time: zooming one zooms them all.
            rec.log(
                format!("{base}/TimeAxis"),
                &bp::TimeAxis::new().with_link(bpc::LinkAxis::LinkToGlobal),
            )
            .map_err(e)?;
        }
        if let Some((position, target)) = view.eye {
            let p = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
            rec.log(
                format!("{base}/EyeControls3D"),
                &bp::EyeControls3D::new()
                    .with_kind(bpc::Eye3DKind::Orbital)
                    .with_position(p(position))
                    .with_look_target(p(target))
                    .with_eye_up([0.0f32, 0.0, 1.0]),
            )
            .map_err(e)?;
        }
        if let Some([x0, x1, y0, y1]) = view.bounds {
            rec.log(
                format!("{base}/VisualBounds2D"),
                &bp::VisualBounds2D::new(bpc::VisualBounds2D(datatypes::Range2D {
                    x_range: datatypes::Range1D([x0, x1]),
                    y_range: datatypes::Range1D([y0, y1]),
                })),
            )
            .map_err(e)?;
        }
        Ok(())
    }

    /// Logs `layout` (children first) and returns its blueprint path.
    fn log_layout(rec: &Stream, layout: &Layout) -> Result<String, String> {
        let id = Uuid::new_v4();
        let (kind, children, shares, columns) = match layout {
            Layout::View(view) => {
                log_view(rec, view, id)?;
                return Ok(path_of(layout, id));
            }
            Layout::Horizontal(c, s) => (bpc::ContainerKind::Horizontal, c, s.as_slice(), None),
            Layout::Vertical(c, s) => (bpc::ContainerKind::Vertical, c, s.as_slice(), None),
            Layout::Grid(n, c) => (bpc::ContainerKind::Grid, c, &[][..], Some(*n)),
            Layout::Tabs(c) => (bpc::ContainerKind::Tabs, c, &[][..], None),
        };
        let paths = children
            .iter()
            .map(|c| log_layout(rec, c))
            .collect::<Result<Vec<_>, _>>()?;
        let mut arch = bp::ContainerBlueprint::new(kind).with_contents(
            paths
                .iter()
                .map(|p| bpc::IncludedContent(p.as_str().into())),
        );
        if !shares.is_empty() {
            let shares = shares.iter().map(|s| bpc::ColumnShare((*s).into()));
            arch = match kind {
                bpc::ContainerKind::Vertical => {
                    arch.with_row_shares(shares.map(|s| bpc::RowShare(s.0)).collect::<Vec<_>>())
                }
                _ => arch.with_col_shares(shares.collect::<Vec<_>>()),
            };
        }
        if let Some(n) = columns {
            arch = arch.with_grid_columns(bpc::GridColumns(n.into()));
        }
        if let (bpc::ContainerKind::Tabs, Some(first)) = (kind, paths.first()) {
            arch = arch.with_active_tab(bpc::ActiveTab(first.as_str().into()));
        }
        let path = path_of(layout, id);
        rec.log(path.clone(), &arch).map_err(|e| e.to_string())?;
        Ok(path)
    }

    pub(super) fn send(stream: &Stream, blueprint: &Blueprint) -> Result<(), String> {
        let app = stream
            .store_info()
            .map(|info| info.application_id().clone())
            .ok_or("the recording has no store info")?;
        let (rec, storage) = rerun::RecordingStreamBuilder::new(app)
            .blueprint()
            .memory()
            .map_err(|e| e.to_string())?;
        // The viewer recognizes blueprint data by this timeline.
        rec.set_time_sequence("blueprint", 0);
        let root = log_layout(&rec, &blueprint.root)?;
        let root_id = root
            .strip_prefix("container/")
            .and_then(|id| Uuid::parse_str(id).ok())
            .ok_or("the root of a blueprint must be a container")?;
        rec.log(
            "viewport",
            &bp::ViewportBlueprint::new()
                .with_root_container(bpc::RootContainer(root_id.into()))
                .with_auto_layout(false)
                .with_auto_views(false),
        )
        .map_err(|e| e.to_string())?;
        let side = if blueprint.collapse_side_panels {
            bpc::PanelState::Collapsed
        } else {
            bpc::PanelState::Expanded
        };
        for panel in ["blueprint_panel", "selection_panel"] {
            rec.log(panel, &bp::PanelBlueprint::new().with_state(side))
                .map_err(|e| e.to_string())?;
        }
        let time_panel = match &blueprint.timeline {
            Some(t) => bp::TimePanelBlueprint::new()
                .with_state(bpc::PanelState::Collapsed)
                .with_timeline(bpc::TimelineName(t.as_str().into())),
            None => bp::TimePanelBlueprint::new().with_state(bpc::PanelState::Hidden),
        };
        rec.log("time_panel", &time_panel)
            .map_err(|e| e.to_string())?;
        let msgs: Vec<LogMsg> = storage.take();
        let blueprint_id = msgs
            .iter()
            .find_map(|m| match m {
                LogMsg::SetStoreInfo(info) => Some(info.info.store_id.clone()),
                _ => None,
            })
            .ok_or("the blueprint stream wrote no store info")?;
        stream.send_blueprint(
            msgs,
            BlueprintActivationCommand {
                blueprint_id,
                make_active: true,
                make_default: true,
            },
        );
        Ok(())
    }
}
