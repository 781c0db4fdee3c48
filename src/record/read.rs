//! Reading back what [`super::Recorder`] writes: the field names of a
//! protobuf schema from its `FileDescriptorSet`, and the `double` fields of
//! a message (the wire format: a varint key `number << 3 | 1`, then eight
//! little-endian bytes), and every message with its channel and the
//! metadata ([`Contents`], over the bounded record reader): the detector
//! crate's reader serves the recorder's readers too.

pub use detector::reader::{ChannelInfo, Content, Contents, Ends, TopicMessage, doubles, field_names};
