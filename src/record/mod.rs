//! MCAP recordings of a train pass: the detector's channels, the ground
//! truth beside them, a 3-D scene, metadata and the input files.
//!
//! Every channel is protobuf with a `FileDescriptorSet` schema, which both
//! Foxglove and Rerun decode. Topics:
//!
//! | topic | schema | rate |
//! | --- | --- | --- |
//! | `/daq/{left,right}` | `wildtwin.{Left,Right}RailDaq`: `time_s` and one double per sensor | DAQ |
//! | `/daq/{left,right}/block` | `wildtwin.DaqBlock`: start time, rate, channel names, samples (channel-major), lossless | 10 per s |
//! | `/truth/{left,right}/contact_force` | `wildtwin.WheelValues`: `time_s` and one double per wheel `c{car}_t{truck}_a{axle}` (N), of the wheels kept ([`TruthRecord`]) | simulation, or every `every_steps` |
//! | `/truth/{left,right}/wheel_x` | the same, contact position along the track (m) | simulation |
//! | `/truth/{left,right}/rail_displacement` | the same, rail displacement under the wheel (m, up) | simulation |
//! | `/scene/transforms` | `foxglove.FrameTransforms`: a frame per car and per wheel | scene |
//! | `/scene/entities` | `foxglove.SceneUpdate`: track, sensors, car bodies and wheels as boxes | once |
//! | `/scene/{left,right}/rail` | `foxglove.PointCloud`: the rail near the site, deflection exaggerated | scene |
//! | `/log` | `foxglove.Log`: the run's start, end and each wheel's truth | events |
//!
//! Metadata records: `scenario` (inputs, software, seed), `calibration`
//! (one JSON object per circuit), `channels` (per rail, the DAQ channels'
//! kind, positions, unit and scale to the physical signal), `wheels` (per
//! wheel its identity, static load and truth extremes), `truth` (which
//! wheels the truth topics keep: `wheels` `near` between `from_m` and
//! `to_m`, or `all`; `every_steps`). Attachments: the
//! site and consist files.
//!
//! The file is written to `NAME.partial` and renamed when finished, so a
//! recording is either complete or absent; chunks are zstd-compressed in
//! one thread, with CRCs, message and chunk indexes and a summary, and the
//! bytes depend only on the inputs.

pub mod append;
pub mod memory;
pub mod output;
mod sink;
pub use sink::Sink;
pub mod read;
#[cfg(feature = "rerun")]
pub mod rrd;

use crate::instrument::calibration::CircuitCalibration;
use crate::instrument::{Chain, DaqSamples, Sensor};
use crate::sim::train::{Side, WheelId};
use crate::sim::truth::{TraceBlock, WheelExtremes, stretch_of};
use foxglove::Encode;
use foxglove::messages as fg;
pub use output::{Output, OutputError};
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// How much the rail's deflection is magnified in the scene.
pub const DEFLECTION_EXAGGERATION: f64 = 200.0;

/// DAQ samples per block message (0.1 s at 10 kHz).
const BLOCK_SAMPLES: usize = 1000;

/// Half the distance between the rails' centres (m): 1435 mm gauge and a
/// 136 RE head (the CP site's tie rail seats, 1.505 m apart).
const HALF_RAIL_CENTRES: f64 = 0.7525;

/// Errors of writing a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{path}: {source}")]
    Mcap { path: String, source: mcap::McapError },
}

/// A wheel as the recording names it.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedWheel {
    pub id: WheelId,
    pub radius: f64,
    pub tread: String,
}

/// One rail's sensors and wheels, in the order of its DAQ rows and trace.
#[derive(Clone, Debug)]
pub struct RailSetup {
    pub side: Side,
    pub sensors: Vec<Sensor>,
    pub wheels: Vec<RecordedWheel>,
}

/// A car of the scene: its length and the wheels (indices into each rail's
/// wheels) that carry it.
#[derive(Clone, Debug)]
pub struct SceneCar {
    pub length: f64,
    pub wheels: Vec<usize>,
}

/// An input file kept in the recording.
#[derive(Clone, Debug)]
pub struct InputFile {
    pub name: String,
    pub data: Vec<u8>,
}

/// How far beyond the site's sensors a wheel's truth is recorded by
/// default (m): past the detector's reach on either side of the
/// instrumented stretch, so that each wheel is seen before and after it.
pub const NEAR_SITE_M: f64 = 3.0;

/// Which wheels' truth a recording keeps, and how often. By default the
/// wheels whose contact is near the site (within [`NEAR_SITE_M`] of its
/// sensors), at every simulation step: the wheels the detector is scored
/// on. A long train's other wheels would make the recording big.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthRecord {
    /// Only wheels whose contact lies within it (m); `None`: every wheel.
    pub zone: Option<[f64; 2]>,
    /// Every how many simulation steps (1: every step).
    pub every: usize,
}

impl TruthRecord {
    /// The wheels near `sensors`, every step (every wheel without sensors).
    pub fn near(sensors: &[Sensor]) -> Self {
        let zone = stretch_of(sensors.iter().flat_map(Sensor::positions))
            .map(|[a, b]| [a - NEAR_SITE_M, b + NEAR_SITE_M]);
        Self { zone, every: 1 }
    }

    /// Which wheels it keeps, as `--truth` names them: `near` or `all`.
    pub fn wheels(&self) -> &'static str {
        if self.zone.is_some() { "near" } else { "all" }
    }

    /// Whether a wheel's truth is kept while its contact is at `x`.
    pub fn keeps_wheel_at(&self, x: f64) -> bool {
        self.zone.is_none_or(|[a, b]| (a..=b).contains(&x))
    }

    /// As the `truth` metadata gives it.
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::from([
            ("wheels".to_string(), self.wheels().to_string()),
            ("every_steps".to_string(), self.every.to_string()),
        ]);
        if let Some([a, b]) = self.zone {
            m.insert("from_m".into(), a.to_string());
            m.insert("to_m".into(), b.to_string());
        }
        m
    }
}

/// Everything a recording holds besides the streams.
#[derive(Clone, Debug)]
pub struct Setup {
    pub scenario: BTreeMap<String, String>,
    pub chain: Chain,
    pub calibration: Vec<CircuitCalibration>,
    pub rails: Vec<RailSetup>,
    pub cars: Vec<SceneCar>,
    /// Tie centres near the site, for the scene (m).
    pub ties: Vec<f64>,
    /// Rail stations of the trace's shapes (m).
    pub stations: Vec<f64>,
    pub inputs: Vec<InputFile>,
    pub truth: TruthRecord,
}

/// The channel ids of one rail.
struct RailTopics {
    daq: u16,
    block: u16,
    contact: u16,
    wheel_x: u16,
    rail_u: u16,
    shape: u16,
    /// DAQ samples not yet written as a block: the index of the first, and
    /// the rows.
    pending: (u64, Vec<f64>),
}

/// An MCAP recording being written.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    output: Output,
    rails: Vec<RailTopics>,
    transforms: u16,
    log: u16,
    sequence: u32,
    /// The simulation steps written, for the truth's [`TruthRecord::every`].
    steps: usize,
    setup: Setup,
}

/// How recordings are written: zstd in one thread (deterministic bytes),
/// every CRC, indexes and a summary.
fn write_options() -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .profile("")
        .calculate_chunk_crcs(true)
        .calculate_data_section_crc(true)
        .calculate_summary_section_crc(true)
        .calculate_attachment_crcs(true)
}

/// Write `bytes` to `path` whole or not at all ([`Output`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    Output::check(path)?.write(bytes)
}

/// Nanoseconds of a time in seconds, as MCAP stamps messages.
fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

fn timestamp(t: f64) -> fg::Timestamp {
    let ns = nanos(t);
    fg::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// A field descriptor of `name`, number `number`.
fn field(name: &str, number: i32, kind: Type, label: Label) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(label as i32),
        r#type: Some(kind as i32),
        json_name: Some(name.to_string()),
        ..Default::default()
    }
}

/// A `FileDescriptorSet` holding the one message `wildtwin.NAME`.
fn schema(message: &str, fields: Vec<FieldDescriptorProto>) -> Vec<u8> {
    let file = FileDescriptorProto {
        name: Some(format!("wildtwin/{message}.proto")),
        package: Some("wildtwin".into()),
        message_type: vec![DescriptorProto {
            name: Some(message.to_string()),
            field: fields,
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// A message of `time_s` (field 1) and one double per name (fields 2...).
fn scalars_schema(message: &str, names: &[String]) -> Vec<u8> {
    let mut fields = vec![field("time_s", 1, Type::Double, Label::Optional)];
    fields.extend(
        names
            .iter()
            .enumerate()
            .map(|(i, n)| field(n, i as i32 + 2, Type::Double, Label::Optional)),
    );
    schema(message, fields)
}

fn block_schema() -> Vec<u8> {
    schema(
        "DaqBlock",
        vec![
            field("start_time_s", 1, Type::Double, Label::Optional),
            field("sample_rate_hz", 2, Type::Double, Label::Optional),
            field("channels", 3, Type::String, Label::Repeated),
            field("samples_per_channel", 4, Type::Uint32, Label::Optional),
            field("samples", 5, Type::Double, Label::Repeated),
        ],
    )
}

/// Protobuf wire encoding of the fields our schemas use.
struct Wire(Vec<u8>);

impl Wire {
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }

    fn double(&mut self, number: u32, v: f64) {
        self.varint(u64::from(number) << 3 | 1);
        self.0.extend_from_slice(&v.to_le_bytes());
    }

    fn uint32(&mut self, number: u32, v: u32) {
        self.varint(u64::from(number) << 3);
        self.varint(u64::from(v));
    }

    fn bytes(&mut self, number: u32, b: &[u8]) {
        self.varint(u64::from(number) << 3 | 2);
        self.varint(b.len() as u64);
        self.0.extend_from_slice(b);
    }

    /// `time_s` and the values as fields 2...
    fn scalars(&mut self, t: f64, values: &[f64]) {
        self.0.clear();
        self.double(1, t);
        for (i, &v) in values.iter().enumerate() {
            self.double(i as u32 + 2, v);
        }
    }
}

/// A circuit's calibration as the recording (and `wildtwin calibrate
/// --json`) gives it.
pub fn calibration_json(c: &CircuitCalibration) -> serde_json::Value {
    serde_json::json!({
        "rail": c.side.name(),
        "crib": c.name,
        "crib_centre_m": c.crib_centre,
        "constant_n_per_strain": c.constant,
        "linearity_error": c.linearity_error,
        "window_m": c.window,
        "window_from_m": c.window_from,
        "window_to_m": c.window_to,
        "zero_strain": c.zero,
    })
}

/// The field name of a wheel on its rail's truth topics.
pub fn wheel_field(id: &WheelId) -> String {
    format!("c{}_t{}_a{}", id.car, id.truck, id.axle)
}

/// The scene frame of a wheel.
fn wheel_frame(id: &WheelId) -> String {
    format!("wheel_{}_{}", wheel_field(id), id.side.name())
}

fn rail_y(side: Side) -> f64 {
    match side {
        Side::Left => HALF_RAIL_CENTRES,
        Side::Right => -HALF_RAIL_CENTRES,
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<fg::Color> {
    Some(fg::Color { r, g, b, a })
}

fn unrotated() -> Option<fg::Quaternion> {
    Some(fg::Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    })
}

fn pose_at(x: f64, y: f64, z: f64) -> Option<fg::Pose> {
    Some(fg::Pose {
        position: Some(fg::Vector3 { x, y, z }),
        orientation: unrotated(),
    })
}

fn cube(x: f64, y: f64, z: f64, size: [f64; 3], c: Option<fg::Color>) -> fg::CubePrimitive {
    fg::CubePrimitive {
        pose: pose_at(x, y, z),
        size: Some(fg::Vector3 {
            x: size[0],
            y: size[1],
            z: size[2],
        }),
        color: c,
    }
}

fn entity(id: &str, frame: &str, cubes: Vec<fg::CubePrimitive>) -> fg::SceneEntity {
    fg::SceneEntity {
        timestamp: Some(timestamp(0.0)),
        frame_id: frame.to_string(),
        id: id.to_string(),
        frame_locked: true,
        cubes,
        ..Default::default()
    }
}

impl Recorder {
    /// Start a recording at `path` (written as `path.partial` until
    /// finished): schemas, channels, metadata, attachments and the scene.
    pub fn create(path: &Path, setup: Setup) -> Result<Self, RecordError> {
        let output = Output::check(path)?;
        let file = output.create()?;
        let writer = write_options().create(BufWriter::new(file));
        let mut r = Self {
            writer: match writer {
                Ok(w) => w,
                Err(source) => {
                    output.abandon();
                    return Err(RecordError::Mcap {
                        path: path.display().to_string(),
                        source,
                    });
                }
            },
            output,
            rails: Vec::new(),
            transforms: 0,
            log: 0,
            sequence: 0,
            steps: 0,
            setup,
        };
        if let Err(e) = r.start() {
            r.abandon();
            return Err(e);
        }
        Ok(r)
    }

    fn mcap_error(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.output.path().display().to_string(),
            source,
        }
    }

    fn channel(
        &mut self,
        schema: u16,
        topic: &str,
        meta: BTreeMap<String, String>,
    ) -> Result<u16, RecordError> {
        self.writer
            .add_channel(schema, topic, "protobuf", &meta)
            .map_err(|e| self.mcap_error(e))
    }

    fn foxglove_schema<T: Encode>(&mut self) -> Result<u16, RecordError> {
        let s = T::get_schema().expect("foxglove types have schemas");
        self.writer
            .add_schema(&s.name, &s.encoding, &s.data)
            .map_err(|e| self.mcap_error(e))
    }

    fn start(&mut self) -> Result<(), RecordError> {
        let block_schema = self
            .writer
            .add_schema("wildtwin.DaqBlock", "protobuf", &block_schema())
            .map_err(|e| self.mcap_error(e))?;
        let rails = self.setup.rails.clone();
        let wheel_names: Vec<String> = rails
            .first()
            .map(|r| r.wheels.iter().map(|w| wheel_field(&w.id)).collect())
            .unwrap_or_default();
        let wheel_schema = self
            .writer
            .add_schema(
                "wildtwin.WheelValues",
                "protobuf",
                &scalars_schema("WheelValues", &wheel_names),
            )
            .map_err(|e| self.mcap_error(e))?;
        let cloud_schema = self.foxglove_schema::<fg::PointCloud>()?;
        for rail in &rails {
            let side = rail.side.name();
            let message = format!(
                "{}RailDaq",
                if rail.side == Side::Left { "Left" } else { "Right" }
            );
            let names: Vec<String> = rail.sensors.iter().map(|s| s.name.clone()).collect();
            let daq_schema = self
                .writer
                .add_schema(
                    &format!("wildtwin.{message}"),
                    "protobuf",
                    &scalars_schema(&message, &names),
                )
                .map_err(|e| self.mcap_error(e))?;
            let rate = BTreeMap::from([("sample_rate_hz".into(), self.setup.chain.sample_rate.to_string())]);
            let units = BTreeMap::from([("unit".to_string(), "N".to_string())]);
            let topics = RailTopics {
                daq: self.channel(daq_schema, &format!("/daq/{side}"), rate.clone())?,
                block: self.channel(block_schema, &format!("/daq/{side}/block"), rate)?,
                contact: self.channel(wheel_schema, &format!("/truth/{side}/contact_force"), units)?,
                wheel_x: self.channel(
                    wheel_schema,
                    &format!("/truth/{side}/wheel_x"),
                    BTreeMap::from([("unit".into(), "m".into())]),
                )?,
                rail_u: self.channel(
                    wheel_schema,
                    &format!("/truth/{side}/rail_displacement"),
                    BTreeMap::from([("unit".into(), "m".into())]),
                )?,
                shape: self.channel(
                    cloud_schema,
                    &format!("/scene/{side}/rail"),
                    BTreeMap::from([("exaggeration".into(), DEFLECTION_EXAGGERATION.to_string())]),
                )?,
                pending: (0, Vec::new()),
            };
            self.rails.push(topics);
        }
        let tf_schema = self.foxglove_schema::<fg::FrameTransforms>()?;
        self.transforms = self.channel(tf_schema, "/scene/transforms", BTreeMap::new())?;
        let scene_schema = self.foxglove_schema::<fg::SceneUpdate>()?;
        let scene = self.channel(scene_schema, "/scene/entities", BTreeMap::new())?;
        let log_schema = self.foxglove_schema::<fg::Log>()?;
        self.log = self.channel(log_schema, "/log", BTreeMap::new())?;
        self.write_metadata()?;
        for input in self.setup.inputs.clone() {
            self.writer
                .attach(&mcap::Attachment {
                    log_time: 0,
                    create_time: 0,
                    name: input.name.clone(),
                    media_type: "application/toml".into(),
                    data: std::borrow::Cow::Owned(input.data),
                })
                .map_err(|e| self.mcap_error(e))?;
        }
        let update = self.scene_entities();
        self.encode_foxglove(scene, 0.0, &update)?;
        let start = format!(
            "{}: recording starts",
            self.setup.scenario.get("scenario").cloned().unwrap_or_default()
        );
        self.log_line(0.0, fg::log::Level::Info, &start)
    }

    fn write_metadata(&mut self) -> Result<(), RecordError> {
        let scenario = mcap::records::Metadata {
            name: "scenario".into(),
            metadata: self.setup.scenario.clone(),
        };
        let calibration = mcap::records::Metadata {
            name: "calibration".into(),
            metadata: self
                .setup
                .calibration
                .iter()
                .map(|c| {
                    let value = calibration_json(c);
                    (format!("{}/{}", c.side.name(), c.name), value.to_string())
                })
                .collect(),
        };
        let chain = &self.setup.chain;
        let channels = mcap::records::Metadata {
            name: "channels".into(),
            metadata: self
                .setup
                .rails
                .iter()
                .map(|r| {
                    let list: Vec<serde_json::Value> = r
                        .sensors
                        .iter()
                        .map(|s| {
                            let stages = chain.stages(s.kind());
                            let mut v = serde_json::json!({
                                "name": s.name,
                                "kind": s.kind().name(),
                                "positions_m": s.positions(),
                                "physical_unit": s.kind().unit(),
                                "unit": if stages.in_volts() { "V" } else { s.kind().unit() },
                                "scale_per_physical_unit": stages.scale(),
                                "offset_physical": stages.offset,
                            });
                            if let crate::instrument::Measurand::BendingStrain { height, .. } = s.measurand {
                                v["height_m"] = height.into();
                            }
                            v
                        })
                        .collect();
                    (
                        r.side.name().to_string(),
                        serde_json::Value::from(list).to_string(),
                    )
                })
                .chain([
                    ("sample_rate_hz".to_string(), chain.sample_rate.to_string()),
                    (
                        "anti_alias".to_string(),
                        chain.anti_alias.map_or("off".into(), |f| {
                            format!("butterworth order {} cutoff {} Hz", f.order, f.cutoff)
                        }),
                    ),
                ])
                .collect(),
        };
        let truth = mcap::records::Metadata {
            name: "truth".into(),
            metadata: self.setup.truth.metadata(),
        };
        for m in [scenario, calibration, channels, truth] {
            self.writer.write_metadata(&m).map_err(|e| self.mcap_error(e))?;
        }
        Ok(())
    }

    /// The static scene: the track near the site, its sensors, and each car
    /// body and wheel as a box on its own frame.
    fn scene_entities(&self) -> fg::SceneUpdate {
        let ties = &self.setup.ties;
        let (a, z) = (ties[0], ties[ties.len() - 1]);
        let mut track = vec![];
        for side in Side::BOTH {
            track.push(cube(
                (a + z) / 2.0,
                rail_y(side),
                -0.09,
                [z - a, 0.07, 0.18],
                color(0.55, 0.55, 0.6, 1.0),
            ));
        }
        for &x in ties {
            track.push(cube(x, 0.0, -0.29, [0.25, 2.6, 0.2], color(0.7, 0.68, 0.62, 1.0)));
        }
        let mut sensors = vec![];
        for rail in &self.setup.rails {
            for s in &rail.sensors {
                for x in s.positions() {
                    let c = match s.kind() {
                        crate::instrument::SensorKind::Circuit => color(0.1, 0.8, 0.2, 1.0),
                        crate::instrument::SensorKind::Accelerometer => color(0.9, 0.5, 0.1, 1.0),
                        crate::instrument::SensorKind::FootGauge => color(0.2, 0.4, 0.9, 1.0),
                    };
                    sensors.push(cube(x, rail_y(rail.side) * 1.06, -0.09, [0.03, 0.03, 0.06], c));
                }
            }
        }
        let mut entities = vec![
            entity("track", "world", track),
            entity("sensors", "world", sensors),
        ];
        for (i, car) in self.setup.cars.iter().enumerate() {
            let body = cube(
                0.0,
                0.0,
                1.9,
                [car.length - 1.0, 3.1, 2.6],
                color(0.35, 0.2, 0.15, 0.6),
            );
            entities.push(entity(
                &format!("car{}", i + 1),
                &format!("car{}", i + 1),
                vec![body],
            ));
        }
        for rail in &self.setup.rails {
            for w in &rail.wheels {
                let d = 2.0 * w.radius;
                let c = if w.tread == "perfect" {
                    color(0.2, 0.2, 0.2, 1.0)
                } else {
                    color(0.85, 0.1, 0.1, 1.0)
                };
                let frame = wheel_frame(&w.id);
                entities.push(entity(&frame, &frame, vec![cube(0.0, 0.0, 0.0, [d, 0.14, d], c)]));
            }
        }
        fg::SceneUpdate {
            deletions: vec![],
            entities,
        }
    }

    fn encode_foxglove<T: Encode>(&mut self, channel: u16, t: f64, message: &T) -> Result<(), RecordError> {
        let mut buf = Vec::with_capacity(message.encoded_len().unwrap_or(256));
        message.encode(&mut buf).expect("a Vec grows to fit");
        self.raw(channel, t, &buf)
    }

    fn raw(&mut self, channel: u16, t: f64, data: &[u8]) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: nanos(t),
            publish_time: nanos(t),
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| self.mcap_error(e))
    }

    fn log_line(&mut self, t: f64, level: fg::log::Level, message: &str) -> Result<(), RecordError> {
        let log = fg::Log {
            timestamp: Some(timestamp(t)),
            level: level as i32,
            message: message.to_string(),
            name: "wildtwin".into(),
            file: String::new(),
            line: 0,
        };
        self.encode_foxglove(self.log, t, &log)
    }

    /// Write one stretch of the run: per rail (in the order of the setup)
    /// its DAQ samples (at `rate`) and truth, and a scene frame at each of
    /// the trace's shapes.
    pub fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        let mut wire = Wire(Vec::new());
        let mut next_shape = 0;
        let steps = rails.first().map_or(0, |(_, t)| t.times.len());
        let mut next_sample = vec![0usize; rails.len()];
        for k in 0..steps {
            let t = rails[0].1.times[k];
            let truth = self.steps.is_multiple_of(self.setup.truth.every.max(1));
            self.steps += 1;
            for (r, (daq, trace)) in rails.iter().enumerate() {
                self.write_daq(r, daq, &mut next_sample[r], t + 1e-12, rate, &mut wire)?;
                if truth {
                    self.write_truth(r, trace, k, &mut wire)?;
                }
            }
            let shapes = &rails[0].1.shapes;
            if shapes.get(next_shape).is_some_and(|(ts, _)| *ts == t) {
                self.scene_frame(rails, k, next_shape, t)?;
                next_shape += 1;
            }
        }
        for (r, (daq, _)) in rails.iter().enumerate() {
            self.write_daq(r, daq, &mut next_sample[r], f64::INFINITY, rate, &mut wire)?;
        }
        Ok(())
    }

    /// Write rail `r`'s truth at step `k` of `trace`: the contact force,
    /// position and rail displacement of the wheels the [`TruthRecord`]
    /// keeps (each wheel its own field; no message when it keeps none).
    fn write_truth(
        &mut self,
        r: usize,
        trace: &TraceBlock,
        k: usize,
        wire: &mut Wire,
    ) -> Result<(), RecordError> {
        let (n, t, record) = (trace.wheels, trace.times[k], self.setup.truth);
        let x = &trace.x[k * n..(k + 1) * n];
        let kept = |w: &usize| record.keeps_wheel_at(x[*w]);
        if !(0..n).any(|w| kept(&w)) {
            return Ok(());
        }
        for (channel, values) in [
            (self.rails[r].contact, &trace.contact),
            (self.rails[r].wheel_x, &trace.x),
            (self.rails[r].rail_u, &trace.rail_u),
        ] {
            wire.0.clear();
            wire.double(1, t);
            for w in (0..n).filter(kept) {
                wire.double(w as u32 + 2, values[k * n + w]);
            }
            self.raw(channel, t, &wire.0)?;
        }
        Ok(())
    }

    /// Write rail `r`'s DAQ samples from `next` up to time `until`, each as
    /// a message and into the pending block.
    fn write_daq(
        &mut self,
        r: usize,
        daq: &DaqSamples,
        next: &mut usize,
        until: f64,
        rate: f64,
        wire: &mut Wire,
    ) -> Result<(), RecordError> {
        while *next < daq.len() {
            let index = daq.first + *next as u64;
            let ts = index as f64 / rate;
            if ts > until {
                break;
            }
            let row = daq.row(*next);
            wire.scalars(ts, row);
            self.raw(self.rails[r].daq, ts, &wire.0)?;
            self.push_block_row(r, index, row, rate)?;
            *next += 1;
        }
        Ok(())
    }

    /// The frames of the cars and wheels at step `k`, and each rail's
    /// shape `shape` of its trace.
    fn scene_frame(
        &mut self,
        rails: &[(DaqSamples, TraceBlock)],
        k: usize,
        shape: usize,
        t: f64,
    ) -> Result<(), RecordError> {
        let mut transforms = Vec::new();
        let transform = |child: String, x: f64, y: f64, z: f64| fg::FrameTransform {
            timestamp: Some(timestamp(t)),
            parent_frame_id: "world".into(),
            child_frame_id: child,
            translation: Some(fg::Vector3 { x, y, z }),
            rotation: unrotated(),
        };
        for (r, (_, trace)) in rails.iter().enumerate() {
            let n = trace.wheels;
            let side = self.setup.rails[r].side;
            for (w, wheel) in self.setup.rails[r].wheels.iter().enumerate() {
                let x = trace.x[k * n + w];
                let z = wheel.radius + trace.wheel_u[k * n + w] * DEFLECTION_EXAGGERATION;
                transforms.push(transform(wheel_frame(&wheel.id), x, rail_y(side), z));
            }
        }
        let (_, first) = &rails[0];
        let n = first.wheels;
        for (i, car) in self.setup.cars.iter().enumerate() {
            let count = car.wheels.len().max(1) as f64;
            let x = car.wheels.iter().map(|&w| first.x[k * n + w]).sum::<f64>() / count;
            let r = car
                .wheels
                .first()
                .map_or(0.45, |&w| self.setup.rails[0].wheels[w].radius);
            transforms.push(transform(format!("car{}", i + 1), x, 0.0, r));
        }
        self.encode_foxglove(self.transforms, t, &fg::FrameTransforms { transforms })?;
        for (r, (_, trace)) in rails.iter().enumerate() {
            let Some((_, shape)) = trace.shapes.get(shape) else {
                continue;
            };
            let y = rail_y(self.setup.rails[r].side) as f32;
            let mut data = Vec::with_capacity(16 * shape.len());
            for (x, u) in self.setup.stations.iter().zip(shape) {
                for v in [
                    *x as f32,
                    y,
                    (u * DEFLECTION_EXAGGERATION) as f32,
                    (u * 1e3) as f32,
                ] {
                    data.extend_from_slice(&v.to_le_bytes());
                }
            }
            let field = |name: &str, offset: u32| fg::PackedElementField {
                name: name.into(),
                offset,
                r#type: fg::packed_element_field::NumericType::Float32 as i32,
            };
            let cloud = fg::PointCloud {
                timestamp: Some(timestamp(t)),
                frame_id: "world".into(),
                pose: pose_at(0.0, 0.0, 0.0),
                point_stride: 16,
                fields: vec![
                    field("x", 0),
                    field("y", 4),
                    field("z", 8),
                    field("deflection_mm", 12),
                ],
                data: data.into(),
            };
            self.encode_foxglove(self.rails[r].shape, t, &cloud)?;
        }
        Ok(())
    }

    /// Add a DAQ row to rail `r`'s pending block, writing the block when
    /// full.
    fn push_block_row(&mut self, r: usize, index: u64, row: &[f64], rate: f64) -> Result<(), RecordError> {
        let pending = &mut self.rails[r].pending;
        if pending.1.is_empty() {
            pending.0 = index;
        }
        pending.1.extend_from_slice(row);
        if pending.1.len() / row.len().max(1) >= BLOCK_SAMPLES {
            self.flush_block(r, rate)?;
        }
        Ok(())
    }

    fn flush_block(&mut self, r: usize, rate: f64) -> Result<(), RecordError> {
        let (first, rows) = std::mem::take(&mut self.rails[r].pending);
        let channels = self.setup.rails[r].sensors.len();
        if rows.is_empty() || channels == 0 {
            return Ok(());
        }
        let n = rows.len() / channels;
        let start = first as f64 / rate;
        let channel_major = (0..channels).flat_map(|c| (0..n).map(move |k| (c, k)));
        let block = detector::DaqBlock {
            start_time_s: Some(start),
            sample_rate_hz: Some(rate),
            channels: self.setup.rails[r]
                .sensors
                .iter()
                .map(|s| s.name.clone())
                .collect(),
            samples_per_channel: Some(n as u32),
            samples: channel_major.map(|(c, k)| rows[k * channels + c]).collect(),
        };
        self.raw(self.rails[r].block, start, &block.encode_to_vec())
    }

    /// Finish the recording: the last blocks, the wheels' truth summary (as
    /// metadata and log lines), the summary section; then rename it into
    /// place. `end` is the simulated time reached; `interrupted` marks a
    /// run stopped early.
    pub fn finish(
        mut self,
        extremes: &[Vec<WheelExtremes>],
        end: f64,
        rate: f64,
        interrupted: bool,
    ) -> Result<PathBuf, RecordError> {
        if let Err(e) = self.close(extremes, end, rate, interrupted) {
            self.abandon();
            return Err(e);
        }
        let Recorder { writer, output, .. } = self;
        drop(writer);
        output.commit()?;
        Ok(output.path().to_path_buf())
    }

    fn close(
        &mut self,
        extremes: &[Vec<WheelExtremes>],
        end: f64,
        rate: f64,
        interrupted: bool,
    ) -> Result<(), RecordError> {
        for r in 0..self.rails.len() {
            self.flush_block(r, rate)?;
        }
        let mut wheels = BTreeMap::new();
        let mut lines = Vec::new();
        for (rail, ext) in self.setup.rails.iter().zip(extremes) {
            for (w, e) in rail.wheels.iter().zip(ext) {
                let key = format!("{}/{}", rail.side.name(), wheel_field(&w.id));
                let value = serde_json::json!({
                    "car": w.id.car, "truck": w.id.truck, "axle": w.id.axle, "side": rail.side.name(),
                    "wheel_radius_m": w.radius, "tread": w.tread,
                    "static_load_n": e.static_load, "peak_contact_n": e.peak, "peak_time_s": e.peak_time,
                    "peak_x_m": e.peak_x, "min_contact_n": e.min,
                    "site_peak_contact_n": e.site_peak, "site_peak_time_s": e.site_peak_time,
                    "site_peak_x_m": e.site_peak_x,
                });
                wheels.insert(key.clone(), value.to_string());
                lines.push(format!(
                    "{key}: static {:.1} kN, peak {:.1} kN at {:.3} m (on the site {:.1} kN), min {:.1} kN ({})",
                    e.static_load / 1e3,
                    e.peak / 1e3,
                    e.peak_x,
                    e.site_peak / 1e3,
                    e.min / 1e3,
                    w.tread
                ));
            }
        }
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "wheels".into(),
                metadata: wheels,
            })
            .map_err(|e| self.mcap_error(e))?;
        for l in lines {
            self.log_line(end, fg::log::Level::Info, &l)?;
        }
        let status = if interrupted {
            (
                fg::log::Level::Warning,
                format!("interrupted at {end:.4} s: the recording holds what was simulated"),
            )
        } else {
            (fg::log::Level::Info, format!("recording complete at {end:.4} s"))
        };
        self.log_line(end, status.0, &status.1)?;
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "run".into(),
                metadata: BTreeMap::from([
                    ("simulated_s".to_string(), end.to_string()),
                    ("interrupted".to_string(), interrupted.to_string()),
                ]),
            })
            .map_err(|e| self.mcap_error(e))?;
        self.writer.finish().map_err(|e| self.mcap_error(e))?;
        Ok(())
    }

    /// Drop the partial file (an error, or the run failed).
    pub fn abandon(self) {
        let Recorder { writer, output, .. } = self;
        drop(writer);
        output.abandon();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_messages_read_back_by_their_schema() {
        let names = vec!["A1".to_string(), "acc1".to_string()];
        let fields = read::field_names(&scalars_schema("LeftRailDaq", &names));
        assert_eq!(fields[1..], ["time_s", "A1", "acc1"]);
        let mut wire = Wire(Vec::new());
        wire.scalars(0.25, &[-1.5e-4, 3.0]);
        assert_eq!(read::doubles(&wire.0), vec![(1, 0.25), (2, -1.5e-4), (3, 3.0)]);
    }

    #[test]
    fn varints_take_seven_bits_a_byte() {
        let mut wire = Wire(Vec::new());
        wire.varint(300);
        assert_eq!(wire.0, [0xac, 0x02]);
    }

    #[test]
    fn a_block_at_zero_carries_its_start() {
        let block = detector::DaqBlock {
            start_time_s: Some(0.0),
            sample_rate_hz: Some(1e4),
            channels: vec!["A1".into()],
            samples_per_channel: Some(1000),
            samples: vec![0.5; 1000],
        };
        let bytes = block.encode_to_vec();
        // field 1, 64-bit: the tag and eight zero bytes, as proto3 without
        // presence would have left out
        assert_eq!(bytes[..9], [1 << 3 | 1, 0, 0, 0, 0, 0, 0, 0, 0]);
        // field 4, varint 1000
        let at = 9 + 9 + 4;
        assert_eq!(bytes[at..at + 3], [4 << 3, 0xe8, 0x07]);
    }
}
