//! `wildtwin inspect RECORDING`: what a recording holds: its topics with
//! message counts, time spans and rates, the scenario, the calibration, and
//! every wheel's true contact force decoded from the truth topics (over
//! what the recording keeps of it: by default while it is near the site),
//! read in one streaming pass.

use anyhow::Result;
use std::collections::BTreeMap;
use std::path::PathBuf;
use wildtwin::evaluate;
use wildtwin::record::read::{Content, Contents};

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin inspect recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap
  wildtwin inspect recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap --json")]
pub struct InspectArgs {
    /// The MCAP recording.
    recording: PathBuf,
    /// Print a JSON object instead of tables.
    #[arg(long)]
    json: bool,
}

/// A topic's messages.
struct TopicFacts {
    topic: String,
    schema: String,
    count: u64,
    first: u64,
    last: u64,
}

/// A wheel's contact force over what the recording keeps of it.
struct WheelTruth {
    first: f64,
    peak: f64,
    peak_time: f64,
    min: f64,
}

impl WheelTruth {
    fn new(f: f64, t: f64) -> Self {
        WheelTruth {
            first: f,
            peak: f,
            peak_time: log_time_s(t),
            min: f,
        }
    }

    fn update(&mut self, f: f64, t: f64) {
        if f > self.peak {
            (self.peak, self.peak_time) = (f, log_time_s(t));
        }
        self.min = self.min.min(f);
    }
}

/// A message's time as its MCAP log time stamps it: on the nanosecond.
fn log_time_s(t: f64) -> f64 {
    (t.max(0.0) * 1e9).round() * 1e-9
}

/// The static load of `RAIL/WHEEL` as the `wheels` metadata gives it.
fn static_load(metadata: &BTreeMap<String, BTreeMap<String, String>>, wheel: &str) -> Option<f64> {
    let entry = metadata.get("wheels")?.get(wheel)?;
    serde_json::from_str::<serde_json::Value>(entry).ok()?["static_load_n"].as_f64()
}

pub fn run(args: &InspectArgs) -> Result<()> {
    let name = args.recording.display().to_string();
    let input = |e: detector::ReadError| super::input_error(e.to_string());
    let (ends, source) = detector::reader::open(&args.recording, &name).map_err(input)?;
    let bytes = source.get_ref().metadata().map_or(0, |m| m.len());
    let bad = |why: String| super::input_error(format!("{name}: {why}"));
    let mut topics: BTreeMap<u16, TopicFacts> = BTreeMap::new();
    let mut metadata = BTreeMap::new();
    let mut attachments = Vec::new();
    let mut truth: BTreeMap<String, WheelTruth> = BTreeMap::new();
    let (mut messages, mut stopped) = (0usize, None);
    // one streaming pass: a damaged or truncated file (no summary) gives
    // what its data section holds up to the damage
    let mut contents = Contents::new(source);
    for content in contents.by_ref() {
        let m = match content {
            Ok(Content::Message(m)) => m,
            Ok(Content::Metadata(m)) => {
                metadata.insert(m.name, m.metadata);
                continue;
            }
            Ok(Content::Attachment(a)) => {
                attachments.push(a);
                continue;
            }
            Err(e) if messages == 0 => return Err(bad(format!("not a readable MCAP file: {e}"))),
            Err(e) => {
                stopped = Some(e);
                break;
            }
        };
        messages += 1;
        let (id, log_time, topic) = (m.channel.id, m.log_time, &m.channel.topic);
        let facts = topics.entry(id).or_insert_with(|| TopicFacts {
            topic: topic.clone(),
            schema: m.channel.schema.clone(),
            count: 0,
            first: log_time,
            last: log_time,
        });
        facts.count += 1;
        facts.first = facts.first.min(log_time);
        facts.last = facts.last.max(log_time);
        if let Some(t) = evaluate::TruthMessage::of(&m).filter(|t| t.force) {
            for (wheel, f) in t.values {
                let key = format!("{}/{wheel}", t.rail.name());
                truth
                    .entry(key)
                    .and_modify(|w| w.update(f, t.t))
                    .or_insert_with(|| WheelTruth::new(f, t.t));
            }
        }
    }
    let damage = detector::reader::loss(&ends, messages, stopped.as_ref(), contents.ended())
        .map(|loss| format!("{name}: {loss}"));
    for (key, w) in truth.iter_mut() {
        if let Some(load) = static_load(&metadata, key) {
            w.first = load;
        }
    }
    if let Some(d) = &damage {
        eprintln!("warning: {d}");
    }
    let span = |f: &TopicFacts| (f.last - f.first) as f64 * 1e-9;
    let rate = |f: &TopicFacts| {
        if f.count > 1 && f.last > f.first {
            (f.count - 1) as f64 / span(f)
        } else {
            0.0
        }
    };
    let start = topics.values().map(|f| f.first).min().unwrap_or(0);
    let end = topics.values().map(|f| f.last).max().unwrap_or(0);
    if args.json {
        let topic_list: Vec<serde_json::Value> = topics
            .values()
            .map(|f| {
                serde_json::json!({
                    "topic": f.topic, "schema": f.schema, "messages": f.count,
                    "start_s": f.first as f64 * 1e-9, "end_s": f.last as f64 * 1e-9, "rate_hz": rate(f),
                })
            })
            .collect();
        let wheels: Vec<serde_json::Value> = truth
            .iter()
            .map(|(k, w)| {
                serde_json::json!({
                    "wheel": k, "static_load_n": w.first, "peak_contact_n": w.peak,
                    "peak_time_s": w.peak_time, "min_contact_n": w.min,
                })
            })
            .collect();
        let out = serde_json::json!({
            "recording": name,
            "bytes": bytes,
            "messages": messages,
            "damage": damage,
            "start_s": start as f64 * 1e-9,
            "end_s": end as f64 * 1e-9,
            "topics": topic_list,
            "metadata": metadata,
            "attachments": attachments,
            "wheels": wheels,
        });
        say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    say!(
        "{name}: {} bytes, {} messages on {} topics, {:.4} s to {:.4} s",
        bytes,
        messages,
        topics.len(),
        start as f64 * 1e-9,
        end as f64 * 1e-9
    );
    for part in ["scenario", "run"] {
        for (k, v) in metadata.get(part).into_iter().flatten() {
            say!("  {k}: {}", tidy_number(v));
        }
    }
    say!("  attachments: {}", attachments.join(", "));
    say!(
        "{:<34} {:<28} {:>9} {:>10} {:>11}",
        "topic",
        "schema",
        "messages",
        "span_s",
        "rate_hz"
    );
    for f in topics.values() {
        say!(
            "{:<34} {:<28} {:>9} {:>10.4} {:>11.1}",
            f.topic,
            f.schema,
            f.count,
            span(f),
            rate(f)
        );
    }
    if let Some(c) = metadata.get("calibration") {
        say!("calibration: {}", super::plural(c.len(), "circuit"));
    }
    say!("true contact force per wheel (from the truth topics):");
    say!(
        "{:<20} {:>10} {:>10} {:>10} {:>10}",
        "wheel",
        "static_kN",
        "peak_kN",
        "peak_t_s",
        "min_kN"
    );
    for (k, w) in &truth {
        say!(
            "{:<20} {:>10.1} {:>10.1} {:>10.4} {:>10.1}",
            k,
            w.first / 1e3,
            w.peak / 1e3,
            w.peak_time,
            w.min / 1e3
        );
    }
    Ok(())
}

/// A metadata value for reading: a decimal number to 9 significant digits
/// (`24.5833333`, not `24.583333333333332`; the file keeps every digit),
/// anything else as it is.
fn tidy_number(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() && v.contains('.') && !v.contains(['e', 'E']) => {
            let magnitude = if x == 0.0 {
                0
            } else {
                x.abs().log10().floor() as i32
            };
            let digits = (8 - magnitude).clamp(0, 15) as usize;
            let s = format!("{x:.digits$}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        }
        _ => v.to_string(),
    }
}
