//! Reading back what [`super::Recorder`] writes: the field names of a
//! protobuf schema from its `FileDescriptorSet`, and the `double` fields of
//! a message (the wire format: a varint key `number << 3 | 1`, then eight
//! little-endian bytes), from the detector crate's reader; and every
//! message with its channel, read with its bounded record reader.

pub use detector::reader::{doubles, field_names};

use mcap::records::Record;
use std::collections::BTreeMap;
use std::rc::Rc;

/// A channel as the messages read with [`messages`] carry it.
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

/// The messages of a recording up to its data end, each with its channel,
/// read with the bounded record reader (`detector::reader::records`); a
/// message on a channel not yet defined is an error.
pub fn messages(bytes: &[u8]) -> impl Iterator<Item = mcap::McapResult<TopicMessage>> + '_ {
    let mut schemas: BTreeMap<u16, (String, Vec<String>)> = BTreeMap::new();
    let mut channels: BTreeMap<u16, Rc<ChannelInfo>> = BTreeMap::new();
    let mut records = detector::reader::records(bytes);
    std::iter::from_fn(move || {
        loop {
            let record = match records.next()? {
                Ok(r) => r,
                Err(e) => return Some(Err(e)),
            };
            match record {
                Record::Schema { header, data } => {
                    schemas.insert(header.id, (header.name, field_names(&data)));
                }
                Record::Channel(c) => {
                    let (schema, fields) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    let info = ChannelInfo {
                        id: c.id,
                        topic: c.topic,
                        schema,
                        fields,
                    };
                    channels.insert(c.id, Rc::new(info));
                }
                Record::Message { header, data } => {
                    let Some(channel) = channels.get(&header.channel_id) else {
                        return Some(Err(mcap::McapError::UnknownChannel(
                            header.sequence,
                            header.channel_id,
                        )));
                    };
                    return Some(Ok(TopicMessage {
                        channel: Rc::clone(channel),
                        log_time: header.log_time,
                        data,
                    }));
                }
                Record::DataEnd(_) => return None,
                _ => {}
            }
        }
    })
}
