//! Reading a detector's input from a wildtwin MCAP recording (the layout
//! of `wildtwin`'s `record` module), knowing only the file format:
//!
//! - the `channels` metadata record: per rail (`left`, `right`) a JSON
//!   list of the DAQ channels with `name`, `kind` (`circuit`,
//!   `accelerometer`, ...), `positions_m` (a circuit's two gauges, a
//!   sensor's position) and `scale_per_physical_unit` (the chain's output,
//!   volts or the signal itself, per unit of the physical signal); and
//!   `sample_rate_hz`;
//! - the `calibration` metadata record: per circuit (`rail/name`) a JSON
//!   object with `constant_n_per_strain`, `window_from_m` and
//!   `window_to_m`;
//! - the samples: `/daq/{rail}/block` messages (`DaqBlock`: start time,
//!   rate, channel names, samples channel-major), or failing those the
//!   per-sample `/daq/{rail}` messages (`time_s` and a double per channel,
//!   named by the schema).
//!
//! Ground truth topics are never read. The file is read from its start
//! (chunk CRCs checked), so a truncated or damaged recording gives what it
//! holds up to the damage, with an issue saying so.

use crate::input::{Accelerometer, Crib, Issue, Rail, Recording, Scale, SeriesBuilder};
use crate::samples::{Paged, PagedWriter, SampleSink, Scratch};
use prost::Message as _;
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::rc::Rc;

/// Why a recording cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {what}")]
pub struct ReadError {
    pub file: String,
    pub what: String,
}

/// The block message of `/daq/{rail}/block`: the one encoding of it, for
/// the simulator's recorder and this reader. The scalars have explicit
/// presence (proto3 `optional`), so a block starting at 0 s still carries
/// its start.
#[derive(Clone, PartialEq, prost::Message)]
pub struct DaqBlock {
    #[prost(double, optional, tag = "1")]
    pub start_time_s: Option<f64>,
    #[prost(double, optional, tag = "2")]
    pub sample_rate_hz: Option<f64>,
    #[prost(string, repeated, tag = "3")]
    pub channels: Vec<String>,
    #[prost(uint32, optional, tag = "4")]
    pub samples_per_channel: Option<u32>,
    /// Channel-major: each channel's samples in turn.
    #[prost(double, repeated, tag = "5")]
    pub samples: Vec<f64>,
}

/// A DAQ channel as the `channels` metadata lists it.
#[derive(serde::Deserialize)]
struct ChannelEntry {
    name: String,
    kind: String,
    positions_m: Vec<f64>,
    scale_per_physical_unit: f64,
}

/// A circuit's calibration as the `calibration` metadata gives it.
#[derive(serde::Deserialize)]
struct CalibrationEntry {
    constant_n_per_strain: f64,
    window_from_m: Option<f64>,
    window_to_m: Option<f64>,
}

/// One rail's DAQ samples as they are read: from its block messages, or
/// (while it has none) from its per-sample messages.
struct RailDaq<W> {
    blocks: BTreeMap<String, SeriesBuilder<W>>,
    samples: BTreeMap<String, SeriesBuilder<W>>,
    has_blocks: bool,
    /// Blocks that do not decode or disagree with the layout.
    malformed: usize,
}

impl<W> Default for RailDaq<W> {
    fn default() -> Self {
        Self {
            blocks: BTreeMap::new(),
            samples: BTreeMap::new(),
            has_blocks: false,
            malformed: 0,
        }
    }
}

/// Where a reader puts each channel's samples: a new sink a channel.
type NewSink<'a, W> = &'a dyn Fn() -> W;

/// What the data section holds for the detector, decoded as it is read.
struct Daq<'a, W> {
    metadata: HashMap<String, BTreeMap<String, String>>,
    /// The DAQ rate, once the `channels` metadata has given it.
    rate: Option<f64>,
    rails: BTreeMap<Rail, RailDaq<W>>,
    /// DAQ messages met before the rate was known: `(rail, block?, message)`.
    early: Vec<(Rail, bool, TopicMessage)>,
    new_sink: NewSink<'a, W>,
}

/// The rail of a DAQ topic, and whether it is the rail's block topic.
fn daq_topic(topic: &str) -> Option<(Rail, bool)> {
    let rest = topic.strip_prefix("/daq/")?;
    match rest.strip_suffix("/block") {
        Some(rail) => Some((Rail::parse(rail)?, true)),
        None => Some((Rail::parse(rest)?, false)),
    }
}

/// The DAQ rate of the `channels` metadata, if it is a positive number.
fn sample_rate(channels: &BTreeMap<String, String>) -> Option<f64> {
    channels
        .get("sample_rate_hz")
        .and_then(|r| r.parse().ok())
        .filter(|r: &f64| r.is_finite() && *r > 0.0)
}

impl<'a, W: SampleSink> Daq<'a, W> {
    fn new(new_sink: NewSink<'a, W>) -> Self {
        Self {
            metadata: HashMap::new(),
            rate: None,
            rails: BTreeMap::new(),
            early: Vec::new(),
            new_sink,
        }
    }

    fn message(&mut self, rail: Rail, block: bool, m: TopicMessage) {
        match self.rate {
            Some(rate) => self.decode(rail, block, &m, rate),
            None => self.early.push((rail, block, m)),
        }
    }

    fn metadata(&mut self, m: mcap::records::Metadata) {
        if m.name == "channels" && self.rate.is_none() {
            self.rate = sample_rate(&m.metadata);
            if let Some(rate) = self.rate {
                for (rail, block, message) in std::mem::take(&mut self.early) {
                    self.decode(rail, block, &message, rate);
                }
            }
        }
        self.metadata.insert(m.name, m.metadata);
    }

    fn decode(&mut self, rail: Rail, block: bool, m: &TopicMessage, rate: f64) {
        let r = self.rails.entry(rail).or_default();
        let new_sink = self.new_sink;
        let builder =
            |name: &str| SeriesBuilder::into_sink(format!("{}/{name}", rail.name()), rate, new_sink());
        if block {
            if !r.has_blocks {
                // a rail with blocks needs none of its per-sample messages
                r.has_blocks = true;
                r.samples.clear();
            }
            let Ok(b) = DaqBlock::decode(&m.data[..]) else {
                r.malformed += 1;
                return;
            };
            let n = b.samples_per_channel.unwrap_or_default() as usize;
            let block_rate = b.sample_rate_hz.unwrap_or_default();
            if b.samples.len() != n * b.channels.len() || (block_rate - rate).abs() > 1e-9 * rate {
                r.malformed += 1;
                return;
            }
            for (i, name) in b.channels.iter().enumerate() {
                r.blocks
                    .entry(name.clone())
                    .or_insert_with(|| builder(name))
                    .push(b.start_time_s.unwrap_or_default(), &b.samples[i * n..(i + 1) * n]);
            }
            return;
        }
        if r.has_blocks {
            return;
        }
        let fields = doubles(&m.data);
        let Some(&(1, t)) = fields.first() else {
            return;
        };
        for &(number, v) in &fields[1..] {
            if let Some(name) = m.channel.fields.get(number as usize).filter(|n| !n.is_empty()) {
                r.samples
                    .entry(name.clone())
                    .or_insert_with(|| builder(name))
                    .push(t, &[v]);
            }
        }
    }

    /// Each channel's samples on `rail`: from the block messages, or
    /// failing those from the per-sample messages.
    fn rail_series(
        &mut self,
        rail: Rail,
        file: &str,
        issues: &mut Vec<Issue>,
    ) -> BTreeMap<String, SeriesBuilder<W>> {
        let Some(r) = self.rails.remove(&rail) else {
            return BTreeMap::new();
        };
        if r.malformed > 0 {
            issues.push(Issue {
                source: format!("{file}: /daq/{}/block", rail.name()),
                message: format!(
                    "{} blocks do not decode, or their sample count or rate disagrees with the layout: skipped",
                    r.malformed
                ),
            });
        }
        if r.has_blocks { r.blocks } else { r.samples }
    }
}

/// The largest record (or decompressed chunk) read (bytes). A damaged
/// chunk header can claim any size (its CRC covers the records, not the
/// header), and the `mcap` crate's readers would try to allocate it.
pub const RECORD_LIMIT: usize = 256 << 20;

/// The records of an MCAP file from its start, read from `source` as they
/// are needed (the file is never held whole), chunks unpacked and their
/// CRCs checked, no record larger than [`RECORD_LIMIT`]; the end magic is
/// not required, so a truncated file gives what precedes the cut, then an
/// error.
pub struct Records<R> {
    reader: mcap::sans_io::LinearReader,
    source: R,
}

pub fn records<R: Read>(source: R) -> Records<R> {
    use mcap::sans_io::{LinearReader, LinearReaderOptions};
    Records {
        reader: LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_end_magic(true)
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(RECORD_LIMIT),
        ),
        source,
    }
}

/// Read into `buf` what `source` has, up to its length: fewer bytes only at
/// the end of the source (0 there).
fn fill(source: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match source.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

impl<R: Read> Iterator for Records<R> {
    type Item = mcap::McapResult<mcap::records::Record<'static>>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::sans_io::LinearReadEvent;
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    match fill(&mut self.source, self.reader.insert(need)) {
                        Ok(n) => self.reader.notify_read(n),
                        Err(e) => return Some(Err(e.into())),
                    }
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::parse_record(opcode, data).map(|r| r.into_owned()));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

/// What the readers of a recording need of its ends besides its records:
/// whether it is empty, starts with the MCAP magic, ends with it.
#[derive(Clone, Copy, Debug)]
pub struct Ends {
    empty: bool,
    head_magic: bool,
    tail_magic: bool,
}

impl Ends {
    pub fn of_bytes(bytes: &[u8]) -> Self {
        Ends {
            empty: bytes.is_empty(),
            head_magic: bytes.starts_with(mcap::MAGIC),
            tail_magic: bytes.ends_with(mcap::MAGIC),
        }
    }

    /// The ends of a file (read from its start and its end; the file is
    /// left at its start).
    pub fn of_file(file: &mut std::fs::File) -> std::io::Result<Self> {
        use std::io::{Seek, SeekFrom};
        let len = file.seek(SeekFrom::End(0))?;
        let magic = mcap::MAGIC.len() as u64;
        let mut end = [0u8; 8];
        let tail_magic = len >= magic && {
            file.seek(SeekFrom::End(-(magic as i64)))?;
            fill(file, &mut end[..magic as usize])? == magic as usize && end[..magic as usize] == *mcap::MAGIC
        };
        file.seek(SeekFrom::Start(0))?;
        let mut head = [0u8; 8];
        let got = fill(file, &mut head[..magic as usize])?;
        file.seek(SeekFrom::Start(0))?;
        Ok(Ends {
            empty: len == 0,
            head_magic: got == magic as usize && head[..got] == *mcap::MAGIC,
            tail_magic,
        })
    }
}

/// A recording file opened for a streaming read: its ends checked by
/// [`check_mcap`], and a buffered reader at its start. `file` names it in
/// errors.
pub fn open(
    path: &std::path::Path,
    file: &str,
) -> Result<(Ends, std::io::BufReader<std::fs::File>), ReadError> {
    let bad = |e: std::io::Error| ReadError {
        file: file.into(),
        what: format!("cannot read the file: {e}"),
    };
    let mut f = std::fs::File::open(path).map_err(bad)?;
    let ends = Ends::of_file(&mut f).map_err(bad)?;
    check_mcap(&ends, file)?;
    Ok((ends, std::io::BufReader::with_capacity(1 << 20, f)))
}

/// A channel as the messages of [`Contents`] carry it.
#[derive(Debug)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    /// The schema's name (`wildtwin.LeftRailDaq`, `foxglove.Log`).
    pub schema: String,
    /// The schema's field names by number.
    pub fields: Vec<String>,
}

/// A message and its channel.
pub struct TopicMessage {
    pub channel: Rc<ChannelInfo>,
    pub log_time: u64,
    pub data: std::borrow::Cow<'static, [u8]>,
}

/// What [`Contents`] yields.
pub enum Content {
    Message(TopicMessage),
    Metadata(mcap::records::Metadata),
    /// An attachment, by its name.
    Attachment(String),
}

/// The messages (each with its channel), metadata and attachments of a recording's
/// data section, read with [`records`]. It stops at the data end
/// ([`Contents::ended`] says whether it got there) or after the first
/// error; a message on a channel not yet defined is an error.
pub struct Contents<R> {
    records: Records<R>,
    schemas: HashMap<u16, (String, Vec<String>)>,
    channels: HashMap<u16, Rc<ChannelInfo>>,
    ended: bool,
    failed: bool,
}

impl<R: Read> Contents<R> {
    pub fn new(source: R) -> Self {
        Contents {
            records: records(source),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            ended: false,
            failed: false,
        }
    }

    /// Whether the data-end record was reached.
    pub fn ended(&self) -> bool {
        self.ended
    }
}

impl<R: Read> Iterator for Contents<R> {
    type Item = mcap::McapResult<Content>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::records::Record;
        while !(self.ended || self.failed) {
            let record = match self.records.next()? {
                Ok(r) => r,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            };
            match record {
                Record::Schema { header, data } => {
                    self.schemas.insert(header.id, (header.name, field_names(&data)));
                }
                Record::Channel(c) => {
                    let (schema, fields) = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    let info = ChannelInfo {
                        id: c.id,
                        topic: c.topic,
                        schema,
                        fields,
                    };
                    self.channels.insert(c.id, Rc::new(info));
                }
                Record::Message { header, data } => {
                    let Some(channel) = self.channels.get(&header.channel_id) else {
                        self.failed = true;
                        return Some(Err(mcap::McapError::UnknownChannel(
                            header.sequence,
                            header.channel_id,
                        )));
                    };
                    return Some(Ok(Content::Message(TopicMessage {
                        channel: Rc::clone(channel),
                        log_time: header.log_time,
                        data,
                    })));
                }
                Record::Metadata(m) => return Some(Ok(Content::Metadata(m))),
                Record::Attachment { header, .. } => return Some(Ok(Content::Attachment(header.name))),
                Record::DataEnd(_) => self.ended = true,
                _ => {}
            }
        }
        None
    }
}

/// Refuse what is not an MCAP recording at all, naming it: an empty file,
/// or one without the MCAP magic at its start. A damaged or truncated
/// recording passes: its readers recover what precedes the damage.
pub fn check_mcap(ends: &Ends, file: &str) -> Result<(), ReadError> {
    let what = if ends.empty {
        "is empty (0 bytes): not an MCAP recording"
    } else if !ends.head_magic {
        "is not an MCAP file: it does not start with the MCAP magic"
    } else {
        return Ok(());
    };
    Err(ReadError {
        file: file.into(),
        what: what.into(),
    })
}

/// The metadata and the DAQ topics' samples up to the data end (or the
/// first damage), read from `source` in one pass.
fn scan<'a, W: SampleSink>(
    source: impl Read,
    ends: &Ends,
    issues: &mut Vec<Issue>,
    file: &str,
    new_sink: NewSink<'a, W>,
) -> Result<Daq<'a, W>, ReadError> {
    check_mcap(ends, file)?;
    let mut out = Daq::new(new_sink);
    let mut messages = 0usize;
    let mut stopped = None;
    let mut contents = Contents::new(source);
    for content in contents.by_ref() {
        match content {
            Ok(Content::Message(m)) => {
                messages += 1;
                if let Some((rail, block)) = daq_topic(&m.channel.topic) {
                    out.message(rail, block, m);
                }
            }
            Ok(Content::Metadata(m)) => out.metadata(m),
            Ok(Content::Attachment(_)) => {}
            Err(e) => {
                if messages == 0 && out.metadata.is_empty() {
                    return Err(ReadError {
                        file: file.into(),
                        what: format!("not a readable MCAP file: {e}"),
                    });
                }
                stopped = Some(e);
                break;
            }
        }
    }
    if let Some(message) = loss(ends, messages, stopped.as_ref(), contents.ended()) {
        issues.push(Issue {
            source: file.into(),
            message,
        });
    }
    Ok(out)
}

/// What a reader of a recording lost, having read `messages` messages
/// with [`Contents`]: from the damage it stopped at (`stopped`), from a
/// file that ends before its data-end record, or (the data whole) from a
/// file cut after it; `None` when nothing was lost. Every reader (the
/// detector's, `inspect`, `evaluate`) reports a damaged file so.
pub fn loss(ends: &Ends, messages: usize, stopped: Option<&mcap::McapError>, ended: bool) -> Option<String> {
    if let Some(e) = stopped {
        return Some(format!(
            "damaged or truncated after {messages} messages ({e}): read what precedes"
        ));
    }
    if !ended {
        return Some(format!(
            "ends after {messages} messages without its data-end record: truncated; read what precedes"
        ));
    }
    (!ends.tail_magic)
        .then(|| "truncated after its data section: the summary is lost, the data are whole".into())
}

/// The field names by number of a protobuf schema's first message.
pub fn field_names(descriptor: &[u8]) -> Vec<String> {
    let Ok(set) = prost_types::FileDescriptorSet::decode(descriptor) else {
        return Vec::new();
    };
    let mut names = Vec::new();
    if let Some(message) = set.file.first().and_then(|f| f.message_type.first()) {
        for f in &message.field {
            let n = f.number().max(0) as usize;
            if names.len() <= n {
                names.resize(n + 1, String::new());
            }
            names[n] = f.name().to_string();
        }
    }
    names
}

/// The `double` fields `(number, value)` of a protobuf message, up to the
/// first field of another wire type.
pub fn doubles(data: &[u8]) -> Vec<(u32, f64)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < data.len() {
        let (mut key, mut shift) = (0u64, 0u32);
        while i < data.len() && shift < 64 {
            let b = data[i];
            i += 1;
            key |= u64::from(b & 0x7f) << shift;
            shift += 7;
            if b < 0x80 {
                break;
            }
        }
        if key & 7 != 1 || i + 8 > data.len() {
            break;
        }
        let value = f64::from_le_bytes(data[i..i + 8].try_into().expect("eight bytes"));
        out.push(((key >> 3) as u32, value));
        i += 8;
    }
    out
}

/// The detector's input from the bytes of a recording named `file`.
pub fn read_mcap(bytes: &[u8], file: &str) -> Result<Recording, ReadError> {
    read_from(bytes, &Ends::of_bytes(bytes), file, &Vec::new)
}

/// The detector's input from the recording at `path` (named `file`), read
/// in one streaming pass: what it holds is the DAQ samples, never the file.
pub fn read_mcap_file(path: &std::path::Path, file: &str) -> Result<Recording, ReadError> {
    let (ends, source) = open(path, file)?;
    read_from(source, &ends, file, &Vec::new)
}

/// [`read_mcap_file`] with the channels paged out to a scratch file as
/// they are read ([`crate::samples`]): it holds a few pages a channel,
/// whatever the recording's length, and the detector reads the same values
/// from it. After detecting, [`scratch_error`] says whether reading the
/// pages back failed.
pub fn read_mcap_file_paged(path: &std::path::Path, file: &str) -> Result<Recording<Paged>, ReadError> {
    let (ends, source) = open(path, file)?;
    let scratch = Scratch::create().map_err(|e| ReadError {
        file: file.into(),
        what: format!(
            "cannot make a scratch file for its channels in {}: {e}",
            std::env::temp_dir().display()
        ),
    })?;
    let recording = read_from(source, &ends, file, &|| PagedWriter::new(scratch.clone()))?;
    scratch_error(&recording, file)?;
    Ok(recording)
}

/// The first I/O error the scratch file of a [`read_mcap_file_paged`]
/// recording met (the pages it hit read as missing samples).
pub fn scratch_error(recording: &Recording<Paged>, file: &str) -> Result<(), ReadError> {
    let channels = recording.cribs.iter().map(|c| &c.series.values);
    let mut all = channels.chain(recording.accelerometers.iter().map(|a| &a.series.values));
    match all.next().map(Paged::check) {
        Some(Err(e)) => Err(ReadError {
            file: file.into(),
            what: format!("its channels' scratch file failed: {e}"),
        }),
        _ => Ok(()),
    }
}

fn read_from<W: SampleSink>(
    source: impl Read,
    ends: &Ends,
    file: &str,
    new_sink: NewSink<W>,
) -> Result<Recording<W::Storage>, ReadError> {
    let bad = |what: String| ReadError {
        file: file.into(),
        what,
    };
    let mut issues = Vec::new();
    let mut contents = scan(source, ends, &mut issues, file, new_sink)?;
    let channels = contents
        .metadata
        .get("channels")
        .cloned()
        .ok_or_else(|| bad("has no `channels` metadata record: no DAQ layout to read".into()))?;
    let calibration = contents.metadata.get("calibration").cloned().unwrap_or_default();
    let rate = sample_rate(&channels)
        .ok_or_else(|| bad("metadata `channels`: key `sample_rate_hz` must be a positive number".into()))?;
    let mut recording = Recording::default();
    for rail in Rail::BOTH {
        let Some(list) = channels.get(rail.name()) else {
            continue;
        };
        let entries: Vec<ChannelEntry> = serde_json::from_str(list)
            .map_err(|e| bad(format!("metadata `channels`: key `{}`: {e}", rail.name())))?;
        let mut series = contents.rail_series(rail, file, &mut issues);
        for e in entries {
            let src = format!("{}/{}", rail.name(), e.name);
            let scale = Scale::of(e.scale_per_physical_unit);
            let (s, mut found) = series
                .remove(&e.name)
                .unwrap_or_else(|| SeriesBuilder::into_sink(src.clone(), rate, new_sink()))
                .finish();
            issues.append(&mut found);
            match e.kind.as_str() {
                "circuit" => {
                    let Some(cal) = calibration.get(&src) else {
                        issues.push(Issue {
                            source: src,
                            message: "has no calibration record: not used".into(),
                        });
                        continue;
                    };
                    let cal: CalibrationEntry = serde_json::from_str(cal)
                        .map_err(|err| bad(format!("metadata `calibration`: key `{src}`: {err}")))?;
                    let [a, b] = e.positions_m[..] else {
                        return Err(bad(format!(
                            "metadata `channels`: circuit `{src}` needs two gauge positions in positions_m"
                        )));
                    };
                    recording.cribs.push(Crib {
                        name: e.name,
                        rail,
                        gauges_m: [a, b],
                        window_m: cal.window_from_m.zip(cal.window_to_m).map(|(f, t)| [f, t]),
                        constant_n_per_strain: cal.constant_n_per_strain,
                        scale,
                        series: s,
                    });
                }
                "accelerometer" => {
                    let [x] = e.positions_m[..] else {
                        return Err(bad(format!(
                            "metadata `channels`: accelerometer `{src}` needs one position in positions_m"
                        )));
                    };
                    recording.accelerometers.push(Accelerometer {
                        name: e.name,
                        rail,
                        x_m: x,
                        scale,
                        series: s,
                    });
                }
                _ => {}
            }
        }
    }
    recording.issues = issues;
    recording
        .validate()
        .map_err(|e| bad(format!("metadata `channels`: {e}")))?;
    Ok(recording)
}
