//! Where a channel's samples are kept, and how the detector reads them.
//!
//! The detector reads a channel through [`Samples`]: its length, one sample
//! at an index, and runs of samples in order. A channel is kept either in
//! memory (`Vec<f64>`, what [`crate::Recording`] holds by default and what
//! a simulation hands over), or paged out to a scratch file ([`Paged`]):
//! the reader of a recording file writes each channel's samples there a
//! page at a time ([`PagedWriter`]) and the detector reads them back
//! through a few cached pages a channel, so its memory stays the same
//! however long the recording (`detector::reader::read_mcap_file_paged`).
//! A channel the detector derives (a crib's load) is computed once and
//! kept as its input is ([`Samples::sink`]). Both hold the same values, so
//! the detector's report is the same from either.
//!
//! The scratch file is unlinked as soon as it is created: it takes disk
//! space (8 bytes a sample a channel) only while the recording is open, and
//! never outlives the process.

use std::cell::RefCell;
use std::fs::File;
use std::ops::Range;
use std::os::unix::fs::FileExt;
use std::rc::Rc;

/// A channel's samples, read by index or in runs.
pub trait Samples {
    /// Where a channel derived from this one is kept: as this one is.
    type Sink: SampleSink;

    /// A new, empty channel kept as this one is.
    fn sink(&self) -> Self::Sink;

    fn len(&self) -> usize;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `k` (`k < len`).
    fn get(&self, k: usize) -> f64;

    /// The samples of `range` in order, handed to `f` in consecutive runs.
    fn chunks(&self, range: Range<usize>, f: &mut dyn FnMut(&[f64])) {
        const RUN: usize = 256;
        let mut run = [0.0; RUN];
        let mut k = range.start;
        while k < range.end {
            let n = (range.end - k).min(RUN);
            for (i, x) in run[..n].iter_mut().enumerate() {
                *x = self.get(k + i);
            }
            f(&run[..n]);
            k += n;
        }
    }
}

impl Samples for Vec<f64> {
    type Sink = Vec<f64>;

    fn sink(&self) -> Vec<f64> {
        Vec::new()
    }

    fn len(&self) -> usize {
        self.as_slice().len()
    }

    fn get(&self, k: usize) -> f64 {
        self[k]
    }

    fn chunks(&self, range: Range<usize>, f: &mut dyn FnMut(&[f64])) {
        f(&self[range]);
    }
}

/// A channel derived from one kept in `S`, kept as it is.
pub type Stored<S> = <<S as Samples>::Sink as SampleSink>::Storage;

/// Where a series is assembled as its samples arrive.
pub trait SampleSink {
    /// The storage it becomes.
    type Storage: Samples;

    fn len(&self) -> usize;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn extend_from_slice(&mut self, samples: &[f64]);

    /// `count` missing samples (`NaN`).
    fn extend_missing(&mut self, count: usize);

    fn finish(self) -> Self::Storage;
}

impl SampleSink for Vec<f64> {
    type Storage = Vec<f64>;

    fn len(&self) -> usize {
        self.as_slice().len()
    }

    fn extend_from_slice(&mut self, samples: &[f64]) {
        Vec::extend_from_slice(self, samples);
    }

    fn extend_missing(&mut self, count: usize) {
        self.resize(self.as_slice().len() + count, f64::NAN);
    }

    fn finish(self) -> Vec<f64> {
        self
    }
}

/// Samples a page (128 kB of doubles).
pub const PAGE: usize = 1 << 14;

/// Pages a [`Paged`] channel keeps in memory: the detector reads a
/// channel forwards, a page and the samples either side of it at a time.
pub const CACHED_PAGES: usize = 2;

/// Samples moved between a page and the file at a time.
const PIECE: usize = 1024;

/// A scratch file of pages of samples, shared by a recording's channels,
/// unlinked from its directory as soon as it is created. The first I/O
/// error is kept and reported by [`Scratch::check`]; the pages it hits
/// read as missing samples meanwhile.
pub struct Scratch {
    file: File,
    end: std::cell::Cell<u64>,
    error: RefCell<Option<std::io::Error>>,
}

impl Scratch {
    /// A new scratch file in the system's temporary directory (`TMPDIR`).
    pub fn create() -> std::io::Result<Rc<Scratch>> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNT: AtomicU64 = AtomicU64::new(0);
        let path = std::env::temp_dir().join(format!(
            ".detector-scratch-{}-{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        ));
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)?;
        std::fs::remove_file(&path)?;
        Ok(Rc::new(Scratch {
            file,
            end: std::cell::Cell::new(0),
            error: RefCell::new(None),
        }))
    }

    /// The first I/O error met writing or reading the pages, if any.
    pub fn check(&self) -> std::io::Result<()> {
        match self.error.borrow_mut().take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn keep(&self, e: std::io::Error) {
        self.error.borrow_mut().get_or_insert(e);
    }

    /// Write `samples` at the file's end; returns where.
    fn write_page(&self, samples: &[f64]) -> u64 {
        let at = self.end.get();
        let mut bytes = [0u8; 8 * PIECE];
        for (i, piece) in samples.chunks(PIECE).enumerate() {
            for (b, x) in bytes.chunks_exact_mut(8).zip(piece) {
                b.copy_from_slice(&x.to_le_bytes());
            }
            let offset = at + (8 * PIECE * i) as u64;
            if let Err(e) = self.file.write_all_at(&bytes[..8 * piece.len()], offset) {
                self.keep(e);
            }
        }
        self.end.set(at + 8 * samples.len() as u64);
        at
    }

    /// Read `out.len()` samples from `at`.
    fn read_page(&self, at: u64, out: &mut [f64]) {
        let mut bytes = [0u8; 8 * PIECE];
        for (i, piece) in out.chunks_mut(PIECE).enumerate() {
            let bytes = &mut bytes[..8 * piece.len()];
            if let Err(e) = self.file.read_exact_at(bytes, at + (8 * PIECE * i) as u64) {
                self.keep(e);
                piece.fill(f64::NAN);
                continue;
            }
            for (x, b) in piece.iter_mut().zip(bytes.chunks_exact(8)) {
                *x = f64::from_le_bytes(b.try_into().expect("eight bytes"));
            }
        }
    }
}

/// A channel being written to a [`Scratch`] file a page at a time.
pub struct PagedWriter {
    scratch: Rc<Scratch>,
    pages: Vec<u64>,
    page: Vec<f64>,
    len: usize,
}

impl PagedWriter {
    pub fn new(scratch: Rc<Scratch>) -> Self {
        Self {
            scratch,
            pages: Vec::new(),
            page: Vec::with_capacity(PAGE),
            len: 0,
        }
    }

    fn flush(&mut self) {
        let at = self.scratch.write_page(&self.page);
        self.pages.push(at);
        self.page.clear();
    }
}

impl SampleSink for PagedWriter {
    type Storage = Paged;

    fn len(&self) -> usize {
        self.len
    }

    fn extend_from_slice(&mut self, mut samples: &[f64]) {
        self.len += samples.len();
        while !samples.is_empty() {
            let n = (PAGE - self.page.len()).min(samples.len());
            self.page.extend_from_slice(&samples[..n]);
            samples = &samples[n..];
            if self.page.len() == PAGE {
                self.flush();
            }
        }
    }

    fn extend_missing(&mut self, mut count: usize) {
        self.len += count;
        while count > 0 {
            let n = (PAGE - self.page.len()).min(count);
            self.page.resize(self.page.len() + n, f64::NAN);
            count -= n;
            if self.page.len() == PAGE {
                self.flush();
            }
        }
    }

    fn finish(mut self) -> Paged {
        if !self.page.is_empty() {
            self.flush();
        }
        Paged {
            scratch: self.scratch,
            pages: self.pages,
            len: self.len,
            cache: RefCell::new(Cache::default()),
        }
    }
}

/// The pages of a channel held in memory, most recently used first.
#[derive(Default)]
struct Cache {
    pages: Vec<(usize, Vec<f64>)>,
}

/// A channel paged out to a [`Scratch`] file, read back through
/// [`CACHED_PAGES`] cached pages.
pub struct Paged {
    scratch: Rc<Scratch>,
    /// Where each page starts in the file.
    pages: Vec<u64>,
    len: usize,
    cache: RefCell<Cache>,
}

impl std::fmt::Debug for Paged {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Paged({} samples in {} pages)", self.len, self.pages.len())
    }
}

impl Paged {
    /// The first I/O error its scratch file met, if any (shared by the
    /// channels of the file).
    pub fn check(&self) -> std::io::Result<()> {
        self.scratch.check()
    }

    /// Run `f` on page `p` (read in if it is not cached).
    fn with_page<T>(&self, p: usize, f: impl FnOnce(&[f64]) -> T) -> T {
        let mut cache = self.cache.borrow_mut();
        let cache = &mut *cache;
        if let Some(i) = cache.pages.iter().position(|(q, _)| *q == p) {
            if i > 0 {
                let hit = cache.pages.remove(i);
                cache.pages.insert(0, hit);
            }
        } else {
            let mut page = if cache.pages.len() == CACHED_PAGES {
                cache.pages.pop().expect("a full cache").1
            } else {
                Vec::new()
            };
            let n = (self.len - p * PAGE).min(PAGE);
            page.resize(n, 0.0);
            self.scratch.read_page(self.pages[p], &mut page);
            cache.pages.insert(0, (p, page));
        }
        f(&cache.pages[0].1)
    }
}

impl Samples for Paged {
    type Sink = PagedWriter;

    fn sink(&self) -> PagedWriter {
        PagedWriter::new(self.scratch.clone())
    }

    fn len(&self) -> usize {
        self.len
    }

    fn get(&self, k: usize) -> f64 {
        assert!(k < self.len, "sample {k} of {}", self.len);
        self.with_page(k / PAGE, |page| page[k % PAGE])
    }

    fn chunks(&self, range: Range<usize>, f: &mut dyn FnMut(&[f64])) {
        let mut k = range.start;
        while k < range.end {
            let (p, at) = (k / PAGE, k % PAGE);
            let n = (PAGE - at).min(range.end - k);
            self.with_page(p, |page| f(&page[at..at + n]));
            k += n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples in pieces across page boundaries, with gaps, read back
    /// one at a time and in runs.
    #[test]
    fn a_paged_channel_reads_back_what_was_written() {
        let scratch = Scratch::create().unwrap();
        let mut paged = PagedWriter::new(scratch.clone());
        let mut other = PagedWriter::new(scratch.clone());
        let mut plain: Vec<f64> = Vec::new();
        for piece in 0..40 {
            let samples: Vec<f64> = (0..(piece * 997) % 3001)
                .map(|i| (piece * 10_000 + i) as f64)
                .collect();
            for sink in [&mut plain as &mut dyn Fill, &mut paged] {
                sink.fill(&samples, piece % 7);
            }
            other.extend_from_slice(&[-1.0; 300]);
        }
        let paged = paged.finish();
        let other = other.finish();
        scratch.check().unwrap();
        assert_eq!(paged.len(), plain.len());
        assert!(paged.len() > 3 * PAGE);
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        // backwards, so that every read misses the cache at page ends
        assert!((0..plain.len()).rev().all(|k| same(paged.get(k), plain[k])));
        let mut runs = Vec::new();
        paged.chunks(5..plain.len() - 3, &mut |run| runs.extend_from_slice(run));
        assert!(
            runs.iter()
                .zip(&plain[5..plain.len() - 3])
                .all(|(a, b)| same(*a, *b))
        );
        assert_eq!(runs.len(), plain.len() - 8);
        assert!((0..other.len()).all(|k| other.get(k) == -1.0));
    }

    trait Fill {
        fn fill(&mut self, samples: &[f64], missing: usize);
    }

    impl<S: SampleSink> Fill for S {
        fn fill(&mut self, samples: &[f64], missing: usize) {
            self.extend_missing(missing);
            self.extend_from_slice(samples);
        }
    }
}
