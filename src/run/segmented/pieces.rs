//! A group's piece on disk: what a shard of a segmented pass writes for
//! each group it runs, and the merge reads back to stitch the pass.
//!
//! A piece is `group-GGGG.piece` in the pieces folder: the magic
//! `WTPIECE1`, the scenario's identity (CRC-64/XZ of its canonical form,
//! [`crate::scenario::Scenario::identity`]), then one zstd frame with its
//! content checksum holding, little-endian, the group, its owned
//! observations, its window's freedoms and shifts, and per rail its core
//! wheels, each sensor's physical value per owned observation, the core
//! wheels' truth, static loads and work, and the scene's shapes. Every
//! value is the `f64` the group's run computed, so a merge stitches the
//! same numbers as a run in one process, and the recording is the same
//! bytes. A piece is written whole or not at all ([`Output`]), so a shard
//! killed mid-way leaves the pieces it finished, and run again it keeps
//! them.

use super::{GroupPiece, RailPiece};
use crate::record::Output;
use crate::sim::truth::TraceBlock;
use std::io::Read;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"WTPIECE1";

/// Why a piece cannot be written or read.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {what}")]
pub struct PieceError {
    pub file: String,
    pub what: String,
}

/// Where group `g`'s piece lives in `dir`.
pub fn path(dir: &Path, g: usize) -> PathBuf {
    dir.join(format!("group-{g:04}.piece"))
}

fn error(file: &Path, what: impl Into<String>) -> PieceError {
    PieceError {
        file: file.display().to_string(),
        what: what.into(),
    }
}

/// Little-endian writing of the piece's numbers.
struct Writer(Vec<u8>);

impl Writer {
    fn count(&mut self, n: usize) {
        self.0.extend_from_slice(&(n as u64).to_le_bytes());
    }

    fn values(&mut self, v: &[f64]) {
        self.count(v.len());
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
}

/// Reading them back, every length checked against what is left.
struct Reader<'a> {
    rest: &'a [u8],
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let (head, rest) = self.rest.split_at_checked(n)?;
        self.rest = rest;
        Some(head)
    }

    fn count(&mut self) -> Option<usize> {
        let b = self.take(8)?;
        usize::try_from(u64::from_le_bytes(b.try_into().ok()?)).ok()
    }

    fn values(&mut self) -> Option<Vec<f64>> {
        let n = self.count()?;
        let bytes = self.take(n.checked_mul(8)?)?;
        Some(
            bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("eight bytes")))
                .collect(),
        )
    }
}

fn encode(piece: &GroupPiece) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    for n in [
        piece.group,
        piece.owned.start,
        piece.owned.end,
        piece.dof_range.0,
        piece.dof_range.1,
        piece.shifts,
        piece.rails.len(),
    ] {
        w.count(n);
    }
    for rail in &piece.rails {
        w.count(rail.wheels.start);
        w.count(rail.wheels.end);
        let t = &rail.truth;
        for v in [
            &rail.physical,
            &t.contact,
            &t.x,
            &t.rail_u,
            &t.wheel_u,
            &rail.static_loads,
            &rail.work,
        ] {
            w.values(v);
        }
        w.count(rail.shapes.len());
        for (k, shape) in &rail.shapes {
            w.count(*k);
            w.values(shape);
        }
    }
    w.0
}

fn decode(bytes: &[u8]) -> Option<GroupPiece> {
    let mut r = Reader { rest: bytes };
    let [group, start, end, lo, hi, shifts, rails] = [(); 7].map(|_| r.count());
    let mut piece = GroupPiece {
        group: group?,
        owned: start?..end?,
        dof_range: (lo?, hi?),
        shifts: shifts?,
        rails: Vec::new(),
    };
    for _ in 0..rails? {
        let wheels = r.count()?..r.count()?;
        let [physical, contact, x, rail_u, wheel_u, static_loads, work] = [(); 7].map(|_| r.values());
        let mut rail = RailPiece {
            wheels,
            physical: physical?,
            truth: TraceBlock {
                contact: contact?,
                x: x?,
                rail_u: rail_u?,
                wheel_u: wheel_u?,
                ..TraceBlock::default()
            },
            static_loads: static_loads?,
            work: work?,
            shapes: Vec::new(),
        };
        for _ in 0..r.count()? {
            rail.shapes.push((r.count()?, r.values()?));
        }
        piece.rails.push(rail);
    }
    r.rest.is_empty().then_some(piece)
}

/// Write group `piece.group`'s piece of the scenario `identity` into `dir`.
pub(super) fn store(dir: &Path, identity: u64, piece: &GroupPiece) -> Result<(), PieceError> {
    let file = path(dir, piece.group);
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(&identity.to_le_bytes());
    let mut encoder = zstd::Encoder::new(bytes, 3).map_err(|e| error(&file, e.to_string()))?;
    encoder
        .include_checksum(true)
        .map_err(|e| error(&file, e.to_string()))?;
    std::io::Write::write_all(&mut encoder, &encode(piece)).map_err(|e| error(&file, e.to_string()))?;
    let bytes = encoder.finish().map_err(|e| error(&file, e.to_string()))?;
    Output::check(&file)
        .and_then(|o| o.write(&bytes))
        .map_err(|e| error(&file, e.to_string()))
}

/// Read group `g`'s piece of the scenario `identity` from `dir`; `None`
/// when there is none.
pub(super) fn load(dir: &Path, identity: u64, g: usize) -> Result<Option<GroupPiece>, PieceError> {
    let file = path(dir, g);
    let bytes = match std::fs::read(&file) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(error(&file, format!("cannot read: {e}"))),
    };
    let (head, frame) = bytes
        .split_at_checked(16)
        .ok_or_else(|| error(&file, "too short for a piece"))?;
    if &head[..8] != MAGIC {
        return Err(error(&file, "is not a wildtwin group piece (no WTPIECE1 magic)"));
    }
    let theirs = u64::from_le_bytes(head[8..].try_into().expect("eight bytes"));
    if theirs != identity {
        return Err(error(
            &file,
            format!(
                "is a piece of another scenario (identity {theirs:016x}, this one {identity:016x}): give each \
                 scenario its own pieces folder"
            ),
        ));
    }
    let mut payload = Vec::new();
    zstd::Decoder::new(frame)
        .and_then(|mut d| d.read_to_end(&mut payload))
        .map_err(|e| error(&file, format!("damaged: {e}; delete it and run its shard again")))?;
    let piece = decode(&payload).filter(|p| p.group == g).ok_or_else(|| {
        error(
            &file,
            "damaged: its contents do not parse; delete it and run its shard again",
        )
    })?;
    Ok(Some(piece))
}
