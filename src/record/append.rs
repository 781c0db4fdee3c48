//! The detector's report appended to a recording: the file is copied
//! record by record (schemas and channels keep their ids; messages,
//! metadata and attachments their bytes) into a new one with the
//! detector's topics added, each message in its place in time among the
//! copied ones (so a reader streaming in file order meets them in time),
//! written as `NAME.partial` and renamed over the original. Topics of an earlier detector run (`/detector/...`) and its
//! `detector` metadata are dropped, so appending again replaces them.
//!
//! | topic | schema | when |
//! | --- | --- | --- |
//! | `/detector/wheels` | `wildtwin.DetectorWheel`: a wheel's identity and readings, its alarms | the wheel's passing |
//! | `/detector/train` | `wildtwin.DetectorTrain`: axles, cars, speed, acceleration, alarm counts | the last wheel |
//! | `/detector/log` | `foxglove.Log`: one line per alarm (warning) and the summary (info) | as above |

use super::{Output, RecordError, Wire, field, nanos, schema, timestamp, write_options};
use detector::{N_PER_KIP, Report, WheelReading};
use foxglove::Encode;
use foxglove::messages as fg;
use prost_types::field_descriptor_proto::{Label, Type};
use std::collections::{BTreeMap, HashSet};
use std::io::BufWriter;
use std::path::Path;

const PREFIX: &str = "/detector/";

fn wheel_schema() -> Vec<u8> {
    let d = |n: &str, k: i32| field(n, k, Type::Double, Label::Optional);
    let u = |n: &str, k: i32| field(n, k, Type::Uint32, Label::Optional);
    schema(
        "DetectorWheel",
        vec![
            d("time_s", 1),
            u("car", 2),
            u("truck", 3),
            u("axle", 4),
            field("side", 5, Type::String, Label::Optional),
            d("speed_m_s", 6),
            d("average_n", 7),
            d("maximum_n", 8),
            d("dynamic_n", 9),
            d("dynamic_ratio", 10),
            d("peak_accel_m_s2", 11),
            u("cribs", 12),
            d("coverage", 13),
            field("alarms", 14, Type::String, Label::Repeated),
        ],
    )
}

fn train_schema() -> Vec<u8> {
    let d = |n: &str, k: i32| field(n, k, Type::Double, Label::Optional);
    schema(
        "DetectorTrain",
        vec![
            d("time_s", 1),
            field("axles", 2, Type::Uint32, Label::Optional),
            field("cars", 3, Type::Uint32, Label::Optional),
            d("speed_m_s", 4),
            d("acceleration_m_s2", 5),
            field("alarms", 6, Type::String, Label::Repeated),
        ],
    )
}

fn encode_wheel(wire: &mut Wire, w: &WheelReading) {
    wire.0.clear();
    wire.double(1, w.time_s);
    for (k, v) in [(2, w.car), (3, w.truck), (4, w.axle)] {
        wire.uint32(k, v as u32);
    }
    wire.bytes(5, w.side.name().as_bytes());
    for (k, v) in [
        (6, w.speed_m_s),
        (7, w.average_n),
        (8, w.maximum_n),
        (9, w.dynamic_n),
        (10, w.dynamic_ratio),
        (11, w.peak_accel_m_s2),
    ] {
        wire.double(k, v);
    }
    wire.uint32(12, w.cribs as u32);
    wire.double(13, w.coverage);
    for a in &w.alarms {
        wire.bytes(14, a.as_bytes());
    }
}

/// The log line of a wheel's alarms.
fn alarm_line(w: &WheelReading) -> String {
    format!(
        "alarm {}: car {} truck {} axle {} {}: maximum {:.1} kN ({:.1} kips), average {:.1} kN, ratio {:.2}",
        w.alarms.join(", "),
        w.car,
        w.truck,
        w.axle,
        w.side.name(),
        w.maximum_n / 1e3,
        w.maximum_n / N_PER_KIP,
        w.average_n / 1e3,
        w.dynamic_ratio
    )
}

/// Rewrite the recording at `path` with the report's topics, copying it
/// as it is read (never holding it whole).
pub fn detector_topics(path: &Path, report: &Report) -> Result<(), RecordError> {
    let output = Output::check(path)?;
    let mcap = |source| RecordError::Mcap {
        path: path.display().to_string(),
        source,
    };
    let source = std::fs::File::open(path).map_err(|e| mcap(e.into()))?;
    output.fill(|file| {
        let mut writer = write_options().create(BufWriter::new(file)).map_err(mcap)?;
        copy(
            std::io::BufReader::with_capacity(1 << 20, source),
            &mut writer,
            report,
        )
        .map_err(mcap)?;
        writer.finish().map_err(mcap)?;
        Ok(())
    })
}

/// The report's topics.
#[derive(Clone, Copy)]
enum Topic {
    Wheels,
    Train,
    Log,
}

/// The report's messages, in time order: `(log time, topic, payload)`.
fn messages(report: &Report) -> Vec<(u64, Topic, Vec<u8>)> {
    let line = |t: f64, level: fg::log::Level, message: String| {
        let log = fg::Log {
            timestamp: Some(timestamp(t)),
            level: level as i32,
            message,
            name: "detector".into(),
            file: String::new(),
            line: 0,
        };
        let mut buf = Vec::new();
        log.encode(&mut buf).expect("a Vec grows to fit");
        buf
    };
    let mut out = Vec::new();
    let mut wire = Wire(Vec::new());
    let mut end = 0.0f64;
    for w in &report.wheels {
        let t = if w.time_s.is_finite() { w.time_s } else { 0.0 };
        end = end.max(t);
        encode_wheel(&mut wire, w);
        out.push((nanos(t), Topic::Wheels, wire.0.clone()));
        if !w.alarms.is_empty() {
            out.push((
                nanos(t),
                Topic::Log,
                line(t, fg::log::Level::Warning, alarm_line(w)),
            ));
        }
    }
    let counts = report.alarm_counts();
    wire.0.clear();
    wire.double(1, end);
    wire.uint32(2, report.train.axles as u32);
    wire.uint32(3, report.train.cars as u32);
    wire.double(4, report.train.speed_m_s);
    wire.double(5, report.train.acceleration_m_s2);
    for (level, n) in &counts {
        wire.bytes(6, format!("{level}: {n}").as_bytes());
    }
    out.push((nanos(end), Topic::Train, wire.0.clone()));
    let summary = format!(
        "detector: {} axles, {} cars, {:.1} km/h; alarms: {}",
        report.train.axles,
        report.train.cars,
        report.train.speed_m_s * 3.6,
        counts
            .iter()
            .map(|(l, n)| format!("{l} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    out.push((nanos(end), Topic::Log, line(end, fg::log::Level::Info, summary)));
    out.sort_by_key(|m| m.0);
    out
}

/// The report's channels, added once the copied file's own schemas and
/// channels are in (before its first message), so that ids never clash.
fn report_channels<W: std::io::Write + std::io::Seek>(
    writer: &mut mcap::Writer<W>,
) -> mcap::McapResult<[u16; 3]> {
    let none = BTreeMap::new();
    let ws = writer.add_schema("wildtwin.DetectorWheel", "protobuf", &wheel_schema())?;
    let ts = writer.add_schema("wildtwin.DetectorTrain", "protobuf", &train_schema())?;
    let log = fg::Log::get_schema().expect("foxglove types have schemas");
    let ls = writer.add_schema(&log.name, &log.encoding, &log.data)?;
    Ok([
        writer.add_channel(ws, "/detector/wheels", "protobuf", &none)?,
        writer.add_channel(ts, "/detector/train", "protobuf", &none)?,
        writer.add_channel(ls, "/detector/log", "protobuf", &none)?,
    ])
}

/// Copy the data section's schemas, channels, messages, metadata and
/// attachments, leaving out an earlier detector run's, with the report's
/// messages in their place in time and its `detector` metadata (levels
/// and issues) at the end.
fn copy<W: std::io::Write + std::io::Seek>(
    source: impl std::io::Read,
    writer: &mut mcap::Writer<W>,
    report: &Report,
) -> mcap::McapResult<()> {
    use mcap::records::Record;
    let mut skipped: HashSet<u16> = HashSet::new();
    let ours = messages(report);
    let mut next = 0;
    let mut channels: Option<[u16; 3]> = None;
    let mut sequence = 0u32;
    // the report's messages due by `until` (all with `None`)
    let mut flush =
        |writer: &mut mcap::Writer<W>, until: Option<u64>, next: &mut usize| -> mcap::McapResult<()> {
            let ids = match channels {
                Some(ids) => ids,
                None => *channels.insert(report_channels(writer)?),
            };
            while let Some((t, topic, data)) = ours.get(*next).filter(|m| until.is_none_or(|u| m.0 <= u)) {
                sequence += 1;
                let header = mcap::records::MessageHeader {
                    channel_id: ids[*topic as usize],
                    sequence,
                    log_time: *t,
                    publish_time: *t,
                };
                writer.write_to_known_channel(&header, data)?;
                *next += 1;
            }
            Ok(())
        };
    let mut ended = false;
    for record in detector::reader::records(source) {
        match record? {
            Record::Schema { header, data } => {
                writer.add_schema_with_id(header.id, &header.name, &header.encoding, &data)?;
            }
            Record::Channel(c) if c.topic.starts_with(PREFIX) => {
                skipped.insert(c.id);
            }
            Record::Channel(c) => {
                writer.add_channel_with_id(c.id, c.schema_id, &c.topic, &c.message_encoding, &c.metadata)?;
            }
            Record::Message { header, data } if !skipped.contains(&header.channel_id) => {
                flush(writer, Some(header.log_time), &mut next)?;
                writer.write_to_known_channel(&header, &data)?;
            }
            Record::Metadata(m) if m.name != "detector" => writer.write_metadata(&m)?,
            Record::Attachment { header, data, .. } => writer.attach(&mcap::Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: header.name,
                media_type: header.media_type,
                data,
            })?,
            Record::DataEnd(_) => {
                ended = true;
                break;
            }
            _ => {}
        }
    }
    if !ended {
        // a file cut at a record's end: do not make it look whole
        return Err(mcap::McapError::UnexpectedEof);
    }
    flush(writer, None, &mut next)?;
    writer.write_metadata(&mcap::records::Metadata {
        name: "detector".into(),
        metadata: BTreeMap::from([
            (
                "levels".to_string(),
                serde_json::to_string(&report.levels).unwrap_or_default(),
            ),
            (
                "issues".to_string(),
                serde_json::to_string(&report.issues).unwrap_or_default(),
            ),
        ]),
    })
}
