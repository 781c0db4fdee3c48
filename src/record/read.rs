//! Reading back what [`super::Recorder`] writes: the field names of a
//! protobuf schema from its `FileDescriptorSet`, and the `double` fields of
//! a message (the wire format: a varint key `number << 3 | 1`, then eight
//! little-endian bytes).

use prost::Message as _;

/// Field names by number of the first message of a protobuf schema.
pub fn field_names(descriptor: &[u8]) -> Vec<String> {
    let Ok(set) = prost_types::FileDescriptorSet::decode(descriptor) else {
        return Vec::new();
    };
    let mut names = Vec::new();
    if let Some(message) = set.file.first().and_then(|f| f.message_type.first()) {
        for f in &message.field {
            let n = f.number() as usize;
            if names.len() <= n {
                names.resize(n + 1, String::new());
            }
            names[n] = f.name().to_string();
        }
    }
    names
}

/// The `double` fields of a protobuf message: `(number, value)`; the scan
/// stops at the first field of another wire type.
pub fn doubles(data: &[u8]) -> Vec<(u32, f64)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < data.len() {
        let (mut key, mut shift) = (0u64, 0);
        while i < data.len() {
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
