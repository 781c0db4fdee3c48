//! Reading back what [`super::Recorder`] writes: the field names of a
//! protobuf schema from its `FileDescriptorSet`, and the `double` fields of
//! a message (the wire format: a varint key `number << 3 | 1`, then eight
//! little-endian bytes). The detector crate's reader does the same for the
//! DAQ topics; the truth topics use its functions.

pub use detector::reader::{doubles, field_names};
