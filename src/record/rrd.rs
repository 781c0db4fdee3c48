//! Rerun export (cargo feature `rerun`): a recording rewritten as Rerun's
//! native `.rrd`, with a blueprint so that the views open arranged.
//!
//! - every scalar field of the `wildtwin.*` topics (the DAQ channels and the
//!   truth: contact force, wheel position, rail displacement) becomes a
//!   `Scalars` time series at `/daq/{rail}/{sensor}` and
//!   `/truth/{rail}/{quantity}/{wheel}` on the timeline `time`;
//! - the scene: each `foxglove.SceneUpdate` entity's boxes as `Boxes3D` at
//!   `/world/{frame}`, moved by the `foxglove.FrameTransforms` as
//!   `Transform3D`; the deflected rail (`foxglove.PointCloud`) as a
//!   `LineStrips3D` per frame; the `foxglove.Log` lines as `TextLog`;
//! - the blueprint: the 3-D view of the train over the site above each
//!   rail's load circuits and true contact forces.
//!
//! The recording is read in one streaming pass, a record at a time, and the
//! scalar series are sent in columns whenever [`FLUSH_VALUES`] values are
//! held: the export holds neither the file nor its series. Its memory still
//! grows with the recording, more slowly (peak 54 MB for the default job's
//! 12.7 MB recording, 574 MB for a 130-car train's 701 MB); what grows was
//! not found (the Rerun file sink keeps every chunk's metadata for the
//! `.rrd`'s footer).

use super::read::{Content, Contents, doubles};
use foxglove::messages as fg;
use prost::Message as _;
use rerun::blueprint::{Blueprint, Horizontal, Spatial3DView, TimeSeriesView, Vertical};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// The timeline everything is logged on.
const TIMELINE: &str = "time";

/// The scalar values held, over all series, before they are sent as
/// columns (16 bytes each: 32 MB).
const FLUSH_VALUES: usize = 1 << 21;

/// Errors of the export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{file}: not a readable MCAP file: {source}")]
    Mcap { file: String, source: mcap::McapError },
    #[error("{file}: {message}")]
    Rerun { file: String, message: String },
}

/// One scalar series.
#[derive(Default)]
struct Series {
    times: Vec<f64>,
    values: Vec<f64>,
}

/// What was exported.
#[derive(Debug, Default, PartialEq)]
pub struct Exported {
    pub series: usize,
    pub scalars: usize,
    pub scene_frames: usize,
}

fn seconds(nanos: u64) -> f64 {
    nanos as f64 * 1e-9
}

/// The entity of a scene frame.
fn frame_entity(frame: &str) -> String {
    if frame == "world" {
        "/world".into()
    } else {
        format!("/world/{frame}")
    }
}

/// The blueprint: the scene above each rail's circuits and true forces.
fn blueprint() -> Blueprint {
    let rail = |side: &str| {
        Horizontal::new([
            TimeSeriesView::new(format!("{side} rail: detector channels"))
                .with_origin(format!("/daq/{side}"))
                .into(),
            TimeSeriesView::new(format!("{side} rail: true contact force (N)"))
                .with_origin(format!("/truth/{side}/contact_force"))
                .into(),
        ])
    };
    Blueprint::new(
        Vertical::new([
            Spatial3DView::new("train over the site")
                .with_origin("/world")
                .into(),
            rail("left").into(),
            rail("right").into(),
        ])
        .with_row_shares([2.0, 1.0, 1.0]),
    )
}

/// Write the recording read from `mcap` (named `file` in errors) as an
/// `.rrd` at `out`.
pub fn export(mcap: impl Read, file: &str, out: &Path) -> Result<Exported, ExportError> {
    export_flushing(mcap, file, out, FLUSH_VALUES)
}

/// [`export`], sending the scalar series whenever `flush_values` values are
/// held (any number gives the same series in the file, in more or fewer
/// columns).
pub fn export_flushing(
    mcap: impl Read,
    file: &str,
    out: &Path,
    flush_values: usize,
) -> Result<Exported, ExportError> {
    let bad_mcap = |source| ExportError::Mcap {
        file: file.to_string(),
        source,
    };
    let bad_rerun = |e: &dyn std::fmt::Display| ExportError::Rerun {
        file: out.display().to_string(),
        message: e.to_string(),
    };
    let rec = rerun::RecordingStreamBuilder::new("wildtwin")
        .with_default_blueprint(blueprint())
        .save(out)
        .map_err(|e| bad_rerun(&e))?;
    let mut series: BTreeMap<String, Series> = BTreeMap::new();
    let mut held = 0;
    let mut done = Exported::default();
    for content in Contents::new(mcap) {
        let Content::Message(m) = content.map_err(bad_mcap)? else {
            continue;
        };
        let (topic, schema, fields, data) = (
            &m.channel.topic,
            &m.channel.schema[..],
            &m.channel.fields,
            &m.data,
        );
        let log_time = m.log_time;
        let t = seconds(log_time);
        rec.set_duration_secs(TIMELINE, t);
        match schema {
            "foxglove.SceneUpdate" => {
                let update = fg::SceneUpdate::decode(data.as_ref()).map_err(|e| bad_rerun(&e))?;
                for entity in update.entities {
                    let path = if entity.frame_id == "world" {
                        format!("/world/{}", entity.id)
                    } else {
                        frame_entity(&entity.frame_id)
                    };
                    rec.log_static(path, &boxes(&entity.cubes))
                        .map_err(|e| bad_rerun(&e))?;
                }
            }
            "foxglove.FrameTransforms" => {
                let transforms = fg::FrameTransforms::decode(data.as_ref()).map_err(|e| bad_rerun(&e))?;
                for tf in transforms.transforms {
                    let v = tf.translation.unwrap_or_default();
                    let transform =
                        rerun::Transform3D::from_translation([v.x as f32, v.y as f32, v.z as f32]);
                    rec.log(frame_entity(&tf.child_frame_id), &transform)
                        .map_err(|e| bad_rerun(&e))?;
                }
                done.scene_frames += 1;
            }
            "foxglove.PointCloud" => {
                let cloud = fg::PointCloud::decode(data.as_ref()).map_err(|e| bad_rerun(&e))?;
                let points: Vec<[f32; 3]> = cloud
                    .data
                    .chunks_exact(cloud.point_stride.max(12) as usize)
                    .map(|p| {
                        let f = |k: usize| {
                            f32::from_le_bytes(p[4 * k..4 * k + 4].try_into().expect("four bytes"))
                        };
                        [f(0), f(1), f(2)]
                    })
                    .collect();
                let side = topic.trim_start_matches("/scene/").trim_end_matches("/rail");
                rec.log(
                    format!("/world/rail/{side}"),
                    &rerun::LineStrips3D::new([points]).with_colors([rerun::Color::from_rgb(90, 90, 110)]),
                )
                .map_err(|e| bad_rerun(&e))?;
            }
            "foxglove.Log" => {
                let log = fg::Log::decode(data.as_ref()).map_err(|e| bad_rerun(&e))?;
                rec.log("/log", &rerun::TextLog::new(log.message))
                    .map_err(|e| bad_rerun(&e))?;
            }
            s if s.starts_with("wildtwin.") && s != "wildtwin.DaqBlock" => {
                for (number, value) in doubles(data) {
                    let Some(name) = fields
                        .get(number as usize)
                        .filter(|n| *n != "time_s" && !n.is_empty())
                    else {
                        continue;
                    };
                    let s = series.entry(format!("{topic}/{name}")).or_default();
                    s.times.push(t);
                    s.values.push(value);
                    held += 1;
                }
                if held >= flush_values {
                    send_series(&rec, &mut series, &mut done).map_err(|e| bad_rerun(&e))?;
                    held = 0;
                }
            }
            _ => {}
        }
    }
    send_series(&rec, &mut series, &mut done).map_err(|e| bad_rerun(&e))?;
    done.series = series.len();
    rec.flush_blocking().map_err(|e| bad_rerun(&e))?;
    Ok(done)
}

/// Send the values each series holds as columns, and free them (the
/// series stay, empty, to count them: a wheel's truth series fills only
/// while the wheel is near the site, so a drained series keeping its
/// capacity would hold memory that grows with the train).
fn send_series(
    rec: &rerun::RecordingStream,
    series: &mut BTreeMap<String, Series>,
    done: &mut Exported,
) -> Result<(), rerun::RecordingStreamError> {
    for (path, s) in series.iter_mut().filter(|(_, s)| !s.values.is_empty()) {
        let Series { times, values } = std::mem::take(s);
        done.scalars += values.len();
        let times = rerun::TimeColumn::new_duration_secs(TIMELINE, times);
        let columns = rerun::Scalars::new(values).columns_of_unit_batches()?;
        rec.send_columns(path.as_str(), [times], columns)?;
    }
    Ok(())
}

/// The cubes of a scene entity as Rerun boxes.
fn boxes(cubes: &[fg::CubePrimitive]) -> rerun::Boxes3D {
    let centre = |c: &fg::CubePrimitive| {
        let p = c.pose.and_then(|p| p.position).unwrap_or_default();
        [p.x as f32, p.y as f32, p.z as f32]
    };
    let half = |c: &fg::CubePrimitive| {
        let s = c.size.unwrap_or_default();
        [s.x as f32 / 2.0, s.y as f32 / 2.0, s.z as f32 / 2.0]
    };
    let colour = |c: &fg::CubePrimitive| {
        let k = c.color.unwrap_or(fg::Color {
            r: 0.5,
            g: 0.5,
            b: 0.5,
            a: 1.0,
        });
        let byte = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        rerun::Color::from_unmultiplied_rgba(byte(k.r), byte(k.g), byte(k.b), byte(k.a))
    };
    rerun::Boxes3D::from_centers_and_half_sizes(cubes.iter().map(centre), cubes.iter().map(half))
        .with_colors(cubes.iter().map(colour))
        .with_fill_mode(rerun::FillMode::Solid)
}
