//! Envelope (skyline) `L D L^T` factorisation in the given order, its
//! solves, and the selected inverse: the entries of `A^-1` inside the
//! envelope.
//!
//! A track numbered along its length ([`crate::model::track`]: each rail node, then
//! the ties at it) is a band of a few tens of freedoms with a wider row at
//! each beam tie. Row `i` of the envelope holds the columns from the first
//! structural non-zero `f_i` of row `i` of `A` up to the diagonal; the factor
//! fills inside the envelope and nowhere else (George and Liu, *Computer
//! Solution of Large Sparse Positive Definite Systems*, 1981, ch. 4), so
//! storing it row by row makes the factorisation and both substitutions
//! runs over contiguous memory with no permutation. Row by row (Crout):
//!
//! ```text
//! g_ij = a_ij - sum_{k<j} g_ik l_jk,   l_ij = g_ij / d_j,   d_i = a_ii - sum_{j<i} g_ij l_ij
//! ```
//!
//! The selected inverse `Z = A^-1` inside the envelope follows from
//! `Z = L^-T D^-1 L^-1`, column by column from the last (Takahashi, Fagan and
//! Chen 1973; Erisman and Tinney 1975):
//!
//! ```text
//! z_ij = -sum_{k in S_j} l_kj z_ik   (i in S_j),   z_jj = 1/d_j - sum_{k in S_j} l_kj z_kj
//! ```
//!
//! where `S_j = {k > j : f_k <= j}` is column `j`'s structure; every `z_ik`
//! it needs (`i, k` in `S_j`) lies inside the envelope, so the recurrence
//! stays there and costs about as much as the factorisation. It gives, for
//! instance, the rail's compliance under a wheel within a time step without
//! a solve ([`crate::sim`]).
//!
//! Ranges of freedoms may be declared dense, so that the inverse covers all
//! their pairs (a vehicle's freedoms, coupled through its body).
//!
//! A substitution is a recurrence down the rows: each row's dot product (or
//! update) waits on the rows just before it, so row by row a solve leaves
//! most of a core's arithmetic idle, bound by its rows' latency rather
//! than by their loads. The substitutions run instead by blocks of
//! consecutive rows that share their first column `f` (a rail node's four
//! freedoms, a beam tie's modes), up to [`BLOCK_ROWS`] rows `b0..b1`: the
//! rectangle of their columns `f..b0` is a product with values already
//! known, its rows' dot products (forward) or its columns' updates
//! (backward) independent of each other, and only the small triangle
//! inside the block is a recurrence:
//!
//! ```text
//! forward:  y_i = x_i - sum_{f<=k<b0} l_ik y_k - sum_{b0<=k<i} l_ik y_k       (i in b0..b1, in order)
//! backward: z_i = x_i / d_i - sum_{i<k<b1} l_ki z_k   (i from b1 - 1), then x_k -= sum_i l_ik z_i (k in f..b0)
//! ```
//!
//! (`x_i / d_i` as `x_i` times the stored reciprocal of `d_i`.) On a
//! 200-tie CP track a forward substitution takes 0.69 of the time row by
//! row, a backward 0.72 (README, Benchmarks). Two envelopes
//! of one pattern (a train's two rails) are substituted in one pass down
//! the blocks ([`Envelope::forward_substitute_pair`],
//! [`Envelope::back_substitute_pair`]): two independent recurrences the
//! core overlaps, each block's pattern read once, each system's values
//! computed in the same order as on its own, so bit for bit the same.

use crate::numerics::solver::SolverError;
use crate::numerics::vectors::{Kernel, widest};
use faer::sparse::SparseColMat;
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

/// The source of [`Envelope::pattern`]: a number for each pattern analysed
/// in this process.
static PATTERNS: AtomicU64 = AtomicU64::new(0);

/// `A = L D L^T` in the envelope of `A`, with the selected inverse.
#[derive(Clone, Debug)]
pub struct Envelope {
    /// First column of each row's envelope.
    first: Vec<usize>,
    /// The substitutions' blocks: runs of at most [`BLOCK_ROWS`]
    /// consecutive rows with one first column, block `b` the rows
    /// `blocks[b]..blocks[b + 1]`.
    blocks: Vec<usize>,
    /// Where each row's strictly lower entries start in `lower`.
    start: Vec<usize>,
    lower: Vec<f64>,
    diagonal: Vec<f64>,
    /// `1 / d_i`: the backward substitution multiplies by it.
    reciprocal: Vec<f64>,
    /// Column structure `S_j` of the envelope: rows and places in `lower`.
    column_ptr: Vec<usize>,
    column_entries: Vec<(usize, usize)>,
    /// The selected inverse, in the layout of `lower` and `diagonal`.
    inverse_lower: Vec<f64>,
    inverse_diagonal: Vec<f64>,
    /// Where each row's entries of `A` on and below the diagonal lie among
    /// the analysed matrix's stored values, and where they go: row `i`'s
    /// are `row_entries[row_ptr[i]..row_ptr[i + 1]]`, each `(value,
    /// place)` with `place` in `lower`, or `NO_PLACE` for the diagonal.
    row_ptr: Vec<usize>,
    row_entries: Vec<(usize, usize)>,
    /// The stored values the analysed matrix had: a matrix refactorised
    /// must have its pattern.
    values_analysed: usize,
    /// `min(first[k] for k >= i)`: no row from `i` on reaches back before it.
    reach_from: Vec<usize>,
    /// Scratch: a row of the factor before it is computed anew.
    old_row: Vec<f64>,
    /// This pattern's number ([`Self::pattern`]).
    pattern: u64,
}

/// The most rows a block of the substitutions holds.
const BLOCK_ROWS: usize = 8;

/// A block's rows in a factor ([`Envelope::block_rows`]).
struct BlockRows<'a, const M: usize> {
    rectangle: [&'a [f64]; M],
    triangle: [&'a [f64]; M],
}

/// [`Envelope::forward_blocks`]'s kernel.
struct ForwardBlocks<'a, 'x, const S: usize> {
    envelope: &'a Envelope,
    lowers: [&'a [f64]; S],
    xs: [&'x mut [f64]; S],
    ranges: &'a [Range<usize>],
}

impl<const S: usize> Kernel for ForwardBlocks<'_, '_, S> {
    type Output = ();

    #[inline(always)]
    fn run(mut self) {
        for range in self.ranges {
            for (rows, f) in self.envelope.range_blocks(range) {
                self.envelope
                    .substitute_block::<true, S>(&self.lowers, &mut self.xs, rows, f);
            }
        }
    }
}

/// [`Envelope::back_blocks`]'s kernel.
struct BackBlocks<'a, 'x, const S: usize> {
    envelope: &'a Envelope,
    factors: [(&'a [f64], &'a [f64]); S],
    xs: [&'x mut [f64]; S],
    ranges: &'a [Range<usize>],
}

impl<const S: usize> Kernel for BackBlocks<'_, '_, S> {
    type Output = ();

    #[inline(always)]
    fn run(mut self) {
        for range in self.ranges.iter().rev() {
            for ((_, reciprocal), x) in self.factors.iter().zip(self.xs.iter_mut()) {
                for (xi, r) in x[range.clone()].iter_mut().zip(&reciprocal[range.clone()]) {
                    *xi *= r;
                }
            }
            let lowers = self.factors.map(|(lower, _)| lower);
            for (rows, f) in self.envelope.range_blocks(range).rev() {
                self.envelope
                    .substitute_block::<false, S>(&lowers, &mut self.xs, rows, f);
            }
        }
    }
}

/// The place of a diagonal entry in [`Envelope::row_entries`].
const NO_PLACE: usize = usize::MAX;

impl Envelope {
    /// Analyse the envelope of the symmetric `a` (stored complete; only its
    /// lower triangle is read), with every pair within each of `dense`
    /// inside it, and factorise.
    pub fn factorise(a: &SparseColMat<usize, f64>, dense: &[Range<usize>]) -> Result<Self, SolverError> {
        let n = a.nrows();
        let a_ref = a.as_ref();
        let (ptr, rows) = (a_ref.symbolic().col_ptr(), a_ref.symbolic().row_idx());
        let mut first: Vec<usize> = (0..n).collect();
        for j in 0..n {
            for &i in &rows[ptr[j]..ptr[j + 1]] {
                if i > j {
                    first[i] = first[i].min(j);
                }
            }
        }
        for block in dense {
            for i in block.clone() {
                first[i] = first[i].min(block.start);
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut size = 0;
        for (i, f) in first.iter().enumerate() {
            start.push(size);
            size += i - f;
        }
        start.push(size);
        let (column_ptr, column_entries) = column_structure(&first, &start);
        let (row_ptr, row_entries) = row_structure(a, &first, &start);
        let mut reach_from = first.clone();
        for i in (0..n.saturating_sub(1)).rev() {
            reach_from[i] = reach_from[i].min(reach_from[i + 1]);
        }
        let widest = (0..n).map(|i| i - first[i]).max().unwrap_or(0);
        let mut envelope = Self {
            blocks: blocks(&first),
            first,
            start,
            lower: vec![0.0; size],
            diagonal: vec![0.0; n],
            reciprocal: vec![0.0; n],
            column_ptr,
            column_entries,
            inverse_lower: vec![0.0; size],
            inverse_diagonal: vec![0.0; n],
            row_ptr,
            row_entries,
            values_analysed: a.val().len(),
            reach_from,
            old_row: vec![0.0; widest + 1],
            pattern: PATTERNS.fetch_add(1, Ordering::Relaxed),
        };
        envelope.refactorise(a)?;
        Ok(envelope)
    }

    /// Factorise anew a matrix of the pattern analysed; allocates nothing.
    pub fn refactorise(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolverError> {
        self.refactorise_rows(a, 0..self.dim()).map(|_| ())
    }

    /// Factorise anew a matrix of the pattern analysed that differs from the
    /// last one factorised only in the rows and columns `changed`; allocates
    /// nothing. The rows of the factor before `changed` stay as they are
    /// (they depend only on the rows of `a` before them). From
    /// `changed.start` on each row is computed anew, until the rows after
    /// `changed` come out as they were: once no row from `i` on reaches
    /// back to a row that changed, rows `i..` would be computed from the
    /// same values as before, so they are left. The change a support makes
    /// to `K_eff` dies out within a few decay lengths of a time step
    /// (`crate::sim`), far less than a window. The rows computed, from
    /// `changed.start`.
    pub fn refactorise_rows(
        &mut self,
        a: &SparseColMat<usize, f64>,
        changed: Range<usize>,
    ) -> Result<usize, SolverError> {
        let n = self.dim();
        assert_eq!(
            a.val().len(),
            self.values_analysed,
            "the matrix has the pattern analysed"
        );
        let values = a.val();
        let mut last_changed = None;
        for i in changed.start.min(n)..n {
            let beyond = i >= changed.end;
            if beyond && last_changed.is_none_or(|d| self.reach_from[i] > d) {
                return Ok(i - changed.start);
            }
            let row = self.start[i]..self.start[i + 1];
            if beyond {
                let old = &mut self.old_row[..=row.len()];
                old[..row.len()].copy_from_slice(&self.lower[row.clone()]);
                old[row.len()] = self.diagonal[i];
            }
            self.lower[row.clone()].fill(0.0);
            self.diagonal[i] = 0.0;
            for &(p, place) in &self.row_entries[self.row_ptr[i]..self.row_ptr[i + 1]] {
                if place == NO_PLACE {
                    self.diagonal[i] += values[p];
                } else {
                    self.lower[place] += values[p];
                }
            }
            self.factor_row(i)?;
            let old = &self.old_row[..=row.len()];
            if !beyond || self.lower[row.clone()] != old[..row.len()] || self.diagonal[i] != old[row.len()] {
                last_changed = Some(i);
            }
        }
        Ok(n - changed.start.min(n))
    }

    /// Row `i` of `L` and `d_i` from the rows above (module doc).
    fn factor_row(&mut self, i: usize) -> Result<(), SolverError> {
        let fi = self.first[i];
        let (above, rest) = self.lower.split_at_mut(self.start[i]);
        let row = &mut rest[..i - fi];
        for j in fi..i {
            let fj = self.first[j];
            let lo = fi.max(fj);
            let row_j = &above[self.start[j] + lo - fj..self.start[j] + j - fj];
            let dot: f64 = row[lo - fi..j - fi].iter().zip(row_j).map(|(g, l)| g * l).sum();
            row[j - fi] -= dot;
        }
        let mut d = self.diagonal[i];
        for (g, dj) in row.iter_mut().zip(&self.diagonal[fi..i]) {
            let l = *g / dj;
            d -= *g * l;
            *g = l;
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(SolverError::NotPositiveDefinite { pivot: i });
        }
        self.diagonal[i] = d;
        self.reciprocal[i] = 1.0 / d;
        Ok(())
    }

    /// Order of the matrix.
    pub fn dim(&self) -> usize {
        self.diagonal.len()
    }

    /// Entries of the envelope below the diagonal.
    pub fn envelope_size(&self) -> usize {
        self.lower.len()
    }

    /// A number that changes only when the pattern does: the envelope of
    /// one analysis (refactorised or cloned) keeps it, every analysis takes
    /// a new one. Two envelopes with one number share their pattern; with
    /// two, [`Self::same_pattern`] tells.
    pub fn pattern(&self) -> u64 {
        self.pattern
    }

    /// Whether `other` has this envelope's rows, so that the two can be
    /// substituted in one pass ([`Self::forward_substitute_pair`]).
    pub fn same_pattern(&self, other: &Envelope) -> bool {
        self.first == other.first
    }

    /// Overwrite `x` with `A^-1 x`; allocates nothing.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        self.forward_substitute_whole(x);
        self.back_substitute_whole(x);
    }

    /// `x[r] <- L[r, r]^-1 x[r]` for each of the disjoint `ranges` on its
    /// own (the forward substitution of a solve, rows in order): for a
    /// range that starts at `x`'s first non-zero and runs to the end, the
    /// exact `L^-1 x` there. Rows outside the ranges are left as they are;
    /// allocates nothing.
    pub fn forward_substitute(&self, x: &mut [f64], ranges: &[Range<usize>]) {
        assert_eq!(x.len(), self.dim(), "right-hand side of the wrong size");
        self.forward_blocks([&self.lower], [x], ranges);
    }

    /// [`Self::forward_substitute`] over all rows: `x <- L^-1 x`, the first
    /// half of a solve.
    pub fn forward_substitute_whole(&self, x: &mut [f64]) {
        self.forward_substitute(x, std::slice::from_ref(&(0..self.dim())));
    }

    /// `x[r] <- L[r, r]^-T D[r, r]^-1 x[r]` for each of the disjoint
    /// `ranges` on its own (the diagonal and backward substitution of a
    /// solve, rows from the last): over all rows, `L^-T D^-1 x`. Rows
    /// outside the ranges are left as they are; allocates nothing.
    pub fn back_substitute(&self, x: &mut [f64], ranges: &[Range<usize>]) {
        assert_eq!(x.len(), self.dim(), "right-hand side of the wrong size");
        self.back_blocks([(&self.lower, &self.reciprocal)], [x], ranges);
    }

    /// [`Self::back_substitute`] over all rows: `x <- L^-T D^-1 x`, which
    /// completes a solve from `L^-1 b`.
    pub fn back_substitute_whole(&self, x: &mut [f64]) {
        self.back_substitute(x, std::slice::from_ref(&(0..self.dim())));
    }

    /// [`Self::forward_substitute`] of this envelope on `x` and of `other`,
    /// of the same pattern ([`Self::same_pattern`]), on `y`, over the same
    /// `ranges`, in one pass down the blocks: the same values bit for bit
    /// as the two on their own (module doc).
    pub fn forward_substitute_pair(
        &self,
        x: &mut [f64],
        other: &Envelope,
        y: &mut [f64],
        ranges: &[Range<usize>],
    ) {
        self.assert_pair(x, other, y);
        self.forward_blocks([&self.lower, &other.lower], [x, y], ranges);
    }

    /// [`Self::back_substitute`] of this envelope on `x` and of `other`, of
    /// the same pattern, on `y`, over the same `ranges`, in one pass: the
    /// same values bit for bit as the two on their own (module doc).
    pub fn back_substitute_pair(
        &self,
        x: &mut [f64],
        other: &Envelope,
        y: &mut [f64],
        ranges: &[Range<usize>],
    ) {
        self.assert_pair(x, other, y);
        self.back_blocks(
            [(&self.lower, &self.reciprocal), (&other.lower, &other.reciprocal)],
            [x, y],
            ranges,
        );
    }

    /// Each block of rows that meets `range`, clipped to it, in
    /// order, with its first column (clipped to the range's start).
    #[inline(always)]
    fn range_blocks<'a>(
        &'a self,
        range: &'a Range<usize>,
    ) -> impl DoubleEndedIterator<Item = (Range<usize>, usize)> + 'a {
        let from = self
            .blocks
            .partition_point(|&b| b <= range.start)
            .saturating_sub(1);
        let to = self.blocks.partition_point(|&b| b < range.end);
        (from..to.max(from)).filter_map(move |b| {
            let rows = self.blocks[b].max(range.start)..self.blocks[b + 1].min(range.end);
            (!rows.is_empty()).then(|| (rows, self.first[self.blocks[b]].max(range.start)))
        })
    }

    /// The forward substitution of `S` systems of this pattern (their
    /// factors `lowers`), block by block (module doc).
    fn forward_blocks<const S: usize>(
        &self,
        lowers: [&[f64]; S],
        xs: [&mut [f64]; S],
        ranges: &[Range<usize>],
    ) {
        widest(ForwardBlocks {
            envelope: self,
            lowers,
            xs,
            ranges,
        });
    }

    /// The backward substitution of `S` systems of this pattern (their
    /// factors and the reciprocals of their diagonals), block by block from
    /// the last (module doc).
    fn back_blocks<const S: usize>(
        &self,
        factors: [(&[f64], &[f64]); S],
        xs: [&mut [f64]; S],
        ranges: &[Range<usize>],
    ) {
        widest(BackBlocks {
            envelope: self,
            factors,
            xs,
            ranges,
        });
    }

    /// The block of `rows` (first column `f`) of the forward substitution
    /// (`FORWARD`) or the backward one, with its size as a constant.
    #[inline(always)]
    fn substitute_block<const FORWARD: bool, const S: usize>(
        &self,
        lowers: &[&[f64]; S],
        xs: &mut [&mut [f64]; S],
        rows: Range<usize>,
        f: usize,
    ) {
        match rows.len() {
            1 => self.block::<FORWARD, S, 1>(lowers, xs, rows.start, f),
            2 => self.block::<FORWARD, S, 2>(lowers, xs, rows.start, f),
            3 => self.block::<FORWARD, S, 3>(lowers, xs, rows.start, f),
            4 => self.block::<FORWARD, S, 4>(lowers, xs, rows.start, f),
            5 => self.block::<FORWARD, S, 5>(lowers, xs, rows.start, f),
            6 => self.block::<FORWARD, S, 6>(lowers, xs, rows.start, f),
            7 => self.block::<FORWARD, S, 7>(lowers, xs, rows.start, f),
            _ => self.block::<FORWARD, S, BLOCK_ROWS>(lowers, xs, rows.start, f),
        }
    }

    /// [`Self::forward_block`] or [`Self::back_block`].
    #[inline(always)]
    fn block<const FORWARD: bool, const S: usize, const M: usize>(
        &self,
        lowers: &[&[f64]; S],
        xs: &mut [&mut [f64]; S],
        b0: usize,
        f: usize,
    ) {
        if FORWARD {
            self.forward_block::<S, M>(lowers, xs, b0, f);
        } else {
            self.back_block::<S, M>(lowers, xs, b0, f);
        }
    }

    /// The `M` rows of the block from `b0` in `lower` (a factor of this
    /// pattern), from column `f`: each row's rectangle (columns `f..b0`)
    /// and triangle (columns `b0..b0 + r` of row `b0 + r`).
    #[inline(always)]
    fn block_rows<'a, const M: usize>(&self, lower: &'a [f64], b0: usize, f: usize) -> BlockRows<'a, M> {
        // filled by a loop: `std::array::from_fn` is not inlined into the
        // AVX2 build of a kernel (`crate::numerics::vectors`)
        let width = b0 - f;
        let mut rows = BlockRows {
            rectangle: [&lower[..0]; M],
            triangle: [&lower[..0]; M],
        };
        for r in 0..M {
            let place = self.start[b0 + r] + f - self.first[b0 + r];
            rows.rectangle[r] = &lower[place..place + width];
            rows.triangle[r] = &lower[place + width..place + width + r];
        }
        rows
    }

    /// Rows `b0..b0 + M` of `L^-1 x` in each system: the rectangle of the
    /// block's columns `f..b0`, a dot product for each row, all of them
    /// independent, then the triangle inside the block.
    #[inline(always)]
    fn forward_block<const S: usize, const M: usize>(
        &self,
        lowers: &[&[f64]; S],
        xs: &mut [&mut [f64]; S],
        b0: usize,
        f: usize,
    ) {
        for (lower, x) in lowers.iter().zip(xs.iter_mut()) {
            let BlockRows { rectangle, triangle } = self.block_rows::<M>(lower, b0, f);
            let mut sums = [0.0; M];
            for (c, xc) in x[f..b0].iter().enumerate() {
                for r in 0..M {
                    sums[r] += rectangle[r][c] * xc;
                }
            }
            let mut block = [0.0; M];
            for r in 0..M {
                let mut t = x[b0 + r] - sums[r];
                for q in 0..r {
                    t -= triangle[r][q] * block[q];
                }
                block[r] = t;
            }
            x[b0..b0 + M].copy_from_slice(&block);
        }
    }

    /// Rows `b0..b0 + M` of the backward substitution in each system, from
    /// `D^-1` of them: the triangle inside the block from its last row,
    /// then the rectangle of columns `f..b0` takes the block's values, each
    /// column's update independent of the others.
    #[inline(always)]
    fn back_block<const S: usize, const M: usize>(
        &self,
        lowers: &[&[f64]; S],
        xs: &mut [&mut [f64]; S],
        b0: usize,
        f: usize,
    ) {
        for (lower, x) in lowers.iter().zip(xs.iter_mut()) {
            let BlockRows { rectangle, triangle } = self.block_rows::<M>(lower, b0, f);
            let mut block = [0.0; M];
            block.copy_from_slice(&x[b0..b0 + M]);
            for r in (0..M).rev() {
                let xi = block[r];
                for q in 0..r {
                    block[q] -= triangle[r][q] * xi;
                }
            }
            x[b0..b0 + M].copy_from_slice(&block);
            for (c, xc) in x[f..b0].iter_mut().enumerate() {
                let mut t = *xc;
                for r in 0..M {
                    t -= rectangle[r][c] * block[r];
                }
                *xc = t;
            }
        }
    }

    /// The sizes a pair's substitution needs ([`Self::same_pattern`] is the
    /// caller's to know: it reads every row).
    fn assert_pair(&self, x: &[f64], other: &Envelope, y: &[f64]) {
        assert!(
            x.len() == self.dim() && y.len() == self.dim() && other.lower.len() == self.lower.len(),
            "two right-hand sides for two envelopes of one pattern"
        );
    }

    /// Overwrite the `columns` right-hand sides stored one after the other
    /// in `x` with their solutions.
    pub fn solve_columns_in_place(&self, x: &mut [f64], columns: usize) {
        let n = self.dim();
        assert_eq!(x.len(), n * columns, "right-hand sides of the wrong size");
        for column in x.chunks_exact_mut(n.max(1)).take(columns) {
            self.solve_in_place(column);
        }
    }

    /// The selected inverse (module doc) of the leading block
    /// `A[..end, ..end]` in the envelope's columns `columns` (within
    /// `..end`): the factor's rows before `end` are that block's own factor,
    /// so the recurrence run down the columns, with each `S_j` cut at the
    /// block's end, gives the block's inverse, reading the entries of the
    /// columns from `columns.end` to `end` as they are stored (all of them
    /// exact when `columns.end` is `end`). For a block decoupled from the
    /// freedoms before it (a vehicle) that is `A^-1` there; for the track's
    /// leading freedoms, it is `A^-1` with the freedoms beyond clamped,
    /// which differs little from `A^-1` far from them. Other entries keep
    /// their former values. Allocates nothing.
    pub fn select_inverse(&mut self, columns: Range<usize>, end: usize) {
        let end = end.min(self.dim());
        for j in (columns.start..columns.end.min(end)).rev() {
            let all = &self.column_entries[self.column_ptr[j]..self.column_ptr[j + 1]];
            let structure = &all[..all.partition_point(|&(k, _)| k < end)];
            for &(i, place_ij) in structure {
                let mut sum = 0.0;
                for &(k, place_kj) in structure {
                    sum += self.lower[place_kj] * self.inverse_at(i, k);
                }
                self.inverse_lower[place_ij] = -sum;
            }
            let mut z = self.reciprocal[j];
            for &(_, place_kj) in structure {
                z -= self.lower[place_kj] * self.inverse_lower[place_kj];
            }
            self.inverse_diagonal[j] = z;
        }
    }

    /// `(A^-1)_ij` from [`Self::select_inverse`], or `None` outside the
    /// envelope.
    pub fn inverse(&self, i: usize, j: usize) -> Option<f64> {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        if r == c {
            return Some(self.inverse_diagonal[r]);
        }
        (c >= self.first[r]).then(|| self.inverse_lower[self.start[r] + c - self.first[r]])
    }

    /// `(A^-1)_ik` for `i, k` known to lie inside the envelope.
    fn inverse_at(&self, i: usize, k: usize) -> f64 {
        let (r, c) = if i >= k { (i, k) } else { (k, i) };
        if r == c {
            self.inverse_diagonal[r]
        } else {
            self.inverse_lower[self.start[r] + c - self.first[r]]
        }
    }
}

/// The substitutions' blocks of rows ([`Envelope::blocks`]): a block ends
/// where a row's first column differs from the block's, or at
/// [`BLOCK_ROWS`] rows.
fn blocks(first: &[usize]) -> Vec<usize> {
    let mut blocks = vec![0];
    for i in 1..first.len() {
        let b0 = blocks[blocks.len() - 1];
        if first[i] != first[b0] || i - b0 == BLOCK_ROWS {
            blocks.push(i);
        }
    }
    if !first.is_empty() {
        blocks.push(first.len());
    }
    blocks
}

/// Each column's structure `S_j` (rows `k > j` with `f_k <= j`, ascending)
/// and the places of `l_kj`, in compressed columns.
fn column_structure(first: &[usize], start: &[usize]) -> (Vec<usize>, Vec<(usize, usize)>) {
    let n = first.len();
    let mut count = vec![0usize; n + 1];
    for (k, &f) in first.iter().enumerate() {
        for j in f..k {
            count[j + 1] += 1;
        }
    }
    for j in 0..n {
        count[j + 1] += count[j];
    }
    let mut next = count.clone();
    let mut entries = vec![(0, 0); count[n]];
    for (k, &f) in first.iter().enumerate() {
        for j in f..k {
            entries[next[j]] = (k, start[k] + j - f);
            next[j] += 1;
        }
    }
    (count, entries)
}

/// Each row's entries of `a` on and below the diagonal: where they lie
/// among its stored values and their places in the envelope's `lower`
/// ([`NO_PLACE`] for the diagonal), row by row.
fn row_structure(
    a: &SparseColMat<usize, f64>,
    first: &[usize],
    start: &[usize],
) -> (Vec<usize>, Vec<(usize, usize)>) {
    let n = first.len();
    let a = a.as_ref();
    let (ptr, rows) = (a.symbolic().col_ptr(), a.symbolic().row_idx());
    let mut count = vec![0usize; n + 1];
    for j in 0..n {
        for &i in rows[ptr[j]..ptr[j + 1]].iter().filter(|&&i| i >= j) {
            count[i + 1] += 1;
        }
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let mut next = count.clone();
    let mut entries = vec![(0, 0); count[n]];
    for j in 0..n {
        for (p, &i) in rows.iter().enumerate().take(ptr[j + 1]).skip(ptr[j]) {
            if i >= j {
                let place = if i == j { NO_PLACE } else { start[i] + j - first[i] };
                entries[next[i]] = (p, place);
                next[i] += 1;
            }
        }
    }
    (count, entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric positive-definite matrix with a ragged envelope: a
    /// tridiagonal chain, a row reaching far back (a beam tie's seat), and
    /// a dense block at the end decoupled from the rest (a vehicle).
    fn ragged(n: usize) -> SparseColMat<usize, f64> {
        let mut t = Vec::new();
        let mut add = |i: usize, j: usize, v: f64| {
            t.push(faer::sparse::Triplet::new(i, j, v));
            if i != j {
                t.push(faer::sparse::Triplet::new(j, i, v));
            }
        };
        for i in 0..n - 3 {
            add(i, i, 4.0 + (i % 3) as f64);
            if i + 1 < n - 3 {
                add(i + 1, i, -1.0 + 0.1 * (i % 5) as f64);
            }
        }
        add(n - 5, 2, 0.7);
        add(n - 4, n - 9, -0.4);
        for i in n - 3..n {
            add(i, i, 3.0);
        }
        add(n - 1, n - 3, 1.0);
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    }

    /// The last three freedoms: the block coupled densely.
    const VEHICLE: Range<usize> = 27..30;

    /// `A^-1` by solves of the unit vectors: `z[j][i] = (A^-1)_ij`.
    fn dense_inverse(a: &SparseColMat<usize, f64>) -> Vec<Vec<f64>> {
        let n = a.nrows();
        let envelope = Envelope::factorise(a, &[]).unwrap();
        (0..n)
            .map(|j| {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                envelope.solve_in_place(&mut e);
                e
            })
            .collect()
    }

    #[test]
    fn solves_match_the_matrix() {
        let a = ragged(30);
        let envelope = Envelope::factorise(&a, &[]).unwrap();
        let x_true: Vec<f64> = (0..30).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; 30];
        let d = a.to_dense();
        for i in 0..30 {
            b[i] = (0..30).map(|j| d[(i, j)] * x_true[j]).sum();
        }
        envelope.solve_in_place(&mut b);
        let err = b
            .iter()
            .zip(&x_true)
            .map(|(x, t)| (x - t).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-13, "{err:e}");
    }

    /// Each range on its own: the leading block `A[..20, ..20]` and the
    /// decoupled vehicle solved as their own systems, the rows between
    /// never read (NaN there would spread); a forward substitution from a
    /// right-hand side's first non-zero is the whole one.
    #[test]
    fn substitutions_over_ranges_solve_each_range_on_its_own() {
        let a = ragged(30);
        let envelope = Envelope::factorise(&a, &[VEHICLE]).unwrap();
        let d = a.to_dense();
        let x_true: Vec<f64> = (0..30).map(|i| (i as f64 * 0.37).sin()).collect();
        let ranges = [0..20, VEHICLE];
        let mut b = vec![f64::NAN; 30];
        for range in &ranges {
            for i in range.clone() {
                b[i] = range.clone().map(|j| d[(i, j)] * x_true[j]).sum();
            }
        }
        envelope.forward_substitute(&mut b, &ranges);
        envelope.back_substitute(&mut b, &ranges);
        for range in &ranges {
            for i in range.clone() {
                assert!(
                    (b[i] - x_true[i]).abs() < 1e-13,
                    "row {i}: {} vs {}",
                    b[i],
                    x_true[i]
                );
            }
        }
        assert!(b[20..VEHICLE.start].iter().all(|x| x.is_nan()));
        let late: Vec<f64> = (0..30).map(|i| if i < 5 { 0.0 } else { x_true[i] }).collect();
        let (mut whole, mut from) = (late.clone(), late);
        envelope.solve_in_place(&mut whole);
        envelope.forward_substitute(&mut from, std::slice::from_ref(&(5..30)));
        envelope.back_substitute(&mut from, std::slice::from_ref(&(0..30)));
        assert_eq!(whole, from);
    }

    /// A track-like matrix: six nodes of four freedoms, each coupled
    /// densely to itself and to the node before (a node's rows share their
    /// first column: blocks of four, the first two nodes' eight rows one
    /// block), then ten freedoms coupled densely to each other and to the
    /// last node (a beam tie's modes: a block of eight and one of two).
    /// Diagonally dominant.
    fn blocked() -> SparseColMat<usize, f64> {
        let mut t = Vec::new();
        let value = |i: usize, j: usize| -0.3 + 0.05 * ((i * 7 + j * 3) % 5) as f64;
        let mut add = |i: usize, j: usize, v: f64| {
            t.push(faer::sparse::Triplet::new(i, j, v));
            if i != j {
                t.push(faer::sparse::Triplet::new(j, i, v));
            }
        };
        for i in 0..34usize {
            let from = if i < 24 { (i / 4).saturating_sub(1) * 4 } else { 20 };
            for j in from..i {
                add(i, j, value(i, j));
            }
            add(i, i, 12.0 + (i % 3) as f64);
        }
        SparseColMat::try_new_from_triplets(34, 34, &t).unwrap()
    }

    /// The substitutions row by row, one dot product or update a row: the
    /// reference for the blocked ones.
    fn by_rows(e: &Envelope, x: &mut [f64], ranges: &[Range<usize>], forward: bool) {
        let row = |i: usize, from: usize| {
            let fi = e.first[i].max(from);
            (fi, &e.lower[e.start[i] + fi - e.first[i]..e.start[i + 1]])
        };
        if forward {
            for range in ranges {
                for i in range.clone() {
                    let (fi, l) = row(i, range.start);
                    x[i] -= l.iter().zip(&x[fi..i]).map(|(l, y)| l * y).sum::<f64>();
                }
            }
            return;
        }
        for range in ranges.iter().rev() {
            for i in range.clone() {
                x[i] /= e.diagonal[i];
            }
            for i in range.clone().rev() {
                let ((fi, l), xi) = (row(i, range.start), x[i]);
                for (y, l) in x[fi..i].iter_mut().zip(l) {
                    *y -= l * xi;
                }
            }
        }
    }

    /// The blocked substitutions give what row-by-row ones give, over the
    /// whole rows and over ranges that start and end inside blocks, and a
    /// solve the matrix's own solution.
    #[test]
    fn blocked_substitutions_give_what_rows_give() {
        let a = blocked();
        let envelope = Envelope::factorise(&a, &[]).unwrap();
        assert_eq!(envelope.blocks, [0, 8, 12, 16, 20, 24, 32, 34]);
        let d = a.to_dense();
        let x_true: Vec<f64> = (0..34).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b: Vec<f64> = (0..34)
            .map(|i| (0..34).map(|j| d[(i, j)] * x_true[j]).sum())
            .collect();
        envelope.solve_in_place(&mut b);
        let error = b
            .iter()
            .zip(&x_true)
            .map(|(x, t)| (x - t).abs())
            .fold(0.0, f64::max);
        assert!(error < 1e-14, "{error:e}");
        let ranges: [&[Range<usize>]; 4] = [
            std::slice::from_ref(&(0..34)),
            std::slice::from_ref(&(6..34)),
            &[1..7, 9..22, 23..34],
            &[0..13, 26..31],
        ];
        for ranges in ranges {
            for forward in [true, false] {
                let mut blocked: Vec<f64> = (0..34).map(|i| (i as f64 * 1.3).cos()).collect();
                let mut rows = blocked.clone();
                if forward {
                    envelope.forward_substitute(&mut blocked, ranges);
                } else {
                    envelope.back_substitute(&mut blocked, ranges);
                }
                by_rows(&envelope, &mut rows, ranges, forward);
                for (i, (p, q)) in blocked.iter().zip(&rows).enumerate() {
                    assert!(
                        (p - q).abs() <= 1e-14 * q.abs().max(1.0),
                        "{ranges:?}, forward {forward}, row {i}: {p} against {q}"
                    );
                }
            }
        }
    }

    #[test]
    fn two_envelopes_of_one_pattern_substitute_in_one_pass_bit_for_bit() {
        let a = ragged(30);
        let mut b = a.clone();
        for (k, v) in b.val_mut().iter_mut().enumerate() {
            *v *= 1.0 + 0.05 * (k as f64).sin();
        }
        let (ea, eb) = (
            Envelope::factorise(&a, &[VEHICLE]).unwrap(),
            Envelope::factorise(&b, &[VEHICLE]).unwrap(),
        );
        assert!(ea.same_pattern(&eb) && ea.pattern() != eb.pattern());
        assert!(!ea.same_pattern(&Envelope::factorise(&a, &[]).unwrap()));
        // a zero right-hand side entry keeps its sign through both passes
        let rhs = |shift: f64| -> Vec<f64> {
            (0..30)
                .map(|i| if i < 3 { -0.0 } else { (i as f64 + shift).cos() })
                .collect()
        };
        let (mut x, mut y) = (rhs(0.0), rhs(0.4));
        let (mut x_alone, mut y_alone) = (x.clone(), y.clone());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // the whole rows, then two ranges on their own (as near the wheels)
        let near = [4..11, 15..30];
        for ranges in [std::slice::from_ref(&(0..30)), &near[..]] {
            ea.forward_substitute_pair(&mut x, &eb, &mut y, ranges);
            ea.forward_substitute(&mut x_alone, ranges);
            eb.forward_substitute(&mut y_alone, ranges);
            assert_eq!((bits(&x), bits(&y)), (bits(&x_alone), bits(&y_alone)));
            ea.back_substitute_pair(&mut x, &eb, &mut y, ranges);
            ea.back_substitute(&mut x_alone, ranges);
            eb.back_substitute(&mut y_alone, ranges);
            assert_eq!((bits(&x), bits(&y)), (bits(&x_alone), bits(&y_alone)));
        }
        assert_ne!(bits(&x), bits(&y));
    }

    #[test]
    fn selected_inverse_is_the_inverse_inside_the_envelope() {
        let a = ragged(30);
        let mut envelope = Envelope::factorise(&a, &[VEHICLE]).unwrap();
        envelope.select_inverse(0..30, 30);
        let mut inside = 0;
        for (j, column) in dense_inverse(&a).iter().enumerate() {
            for (i, zij) in column.iter().enumerate() {
                if let Some(v) = envelope.inverse(i, j) {
                    inside += 1;
                    assert!((v - zij).abs() < 1e-13, "({i}, {j}): {v} vs {zij}");
                }
            }
        }
        // the far-reaching rows and the dense block widen the band
        assert!(inside > 3 * 30, "{inside} entries inside");
        assert!(envelope.inverse(29, 28).is_some(), "dense block pair");
        assert!(envelope.inverse(29, 0).is_none());
    }

    #[test]
    fn a_leading_block_and_a_decoupled_block_have_their_own_inverses() {
        let a = ragged(30);
        let mut envelope = Envelope::factorise(&a, &[VEHICLE]).unwrap();
        envelope.select_inverse(VEHICLE, VEHICLE.end);
        envelope.select_inverse(5..20, 20);
        let z = dense_inverse(&a);
        for j in VEHICLE {
            for (i, zij) in z[j].iter().enumerate().skip(VEHICLE.start) {
                let v = envelope.inverse(i, j).unwrap();
                assert!((v - zij).abs() < 1e-13, "vehicle ({i}, {j})");
            }
        }
        // the leading block A[..20, ..20], inverted densely
        let mut t = Vec::new();
        let d = a.to_dense();
        for i in 0..20 {
            for j in 0..20 {
                if d[(i, j)] != 0.0 {
                    t.push(faer::sparse::Triplet::new(i, j, d[(i, j)]));
                }
            }
        }
        let lead = SparseColMat::try_new_from_triplets(20, 20, &t).unwrap();
        let mut checked = 0;
        for (j, column) in dense_inverse(&lead).iter().enumerate().skip(5) {
            for (i, zij) in column.iter().enumerate().skip(5) {
                if let Some(v) = envelope.inverse(i, j) {
                    assert!((v - zij).abs() < 1e-13, "leading ({i}, {j})");
                    checked += 1;
                }
            }
        }
        assert!(checked > 30);
    }

    /// A symmetric band of half-width 2 (diagonally dominant: a change
    /// dies out along it), its diagonal raised by `bump` in rows 200-202.
    fn band(n: usize, bump: f64) -> SparseColMat<usize, f64> {
        let mut t = Vec::new();
        for i in 0..n {
            let raised = if (200..203).contains(&i) { bump } else { 0.0 };
            t.push(faer::sparse::Triplet::new(i, i, 4.0 + (i % 3) as f64 + raised));
            for (k, v) in [(1, -1.0 + 0.1 * (i % 5) as f64), (2, 0.3)] {
                if i + k < n {
                    t.push(faer::sparse::Triplet::new(i + k, i, v));
                    t.push(faer::sparse::Triplet::new(i, i + k, v));
                }
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    }

    /// A change to a few rows is refactorised only as far as the factor
    /// changes, and gives exactly the factor of the changed matrix: on a
    /// long band, a few tens of rows of 600; on the ragged matrix, past its
    /// row that reaches back before the change (none of whose rows may be
    /// left as they were).
    #[test]
    fn refactorising_a_local_change_stops_where_the_factor_is_as_it_was() {
        let mut envelope = Envelope::factorise(&band(600, 0.0), &[]).unwrap();
        let changed = band(600, 1.5);
        let rows = envelope.refactorise_rows(&changed, 200..203).unwrap();
        let full = Envelope::factorise(&changed, &[]).unwrap();
        assert_eq!(envelope.lower, full.lower);
        assert_eq!(envelope.diagonal, full.diagonal);
        eprintln!("a change to rows 200-202 of 600: {rows} rows computed");
        assert!((4..100).contains(&rows), "{rows} rows computed");

        let n = 40;
        let a = ragged(n);
        let mut envelope = Envelope::factorise(&a, &[]).unwrap();
        let mut b = a.clone();
        let p = {
            let s = b.as_ref().symbolic();
            (s.col_ptr()[10]..s.col_ptr()[11])
                .find(|&p| s.row_idx()[p] == 10)
                .unwrap()
        };
        b.val_mut()[p] += 2.0;
        let rows = envelope.refactorise_rows(&b, 10..11).unwrap();
        let full = Envelope::factorise(&b, &[]).unwrap();
        assert_eq!(envelope.lower, full.lower);
        assert_eq!(envelope.diagonal, full.diagonal);
        assert!(
            rows > n - 5 - 10,
            "{rows} rows computed: the row at {} reaches back to 2",
            n - 5
        );
    }

    #[test]
    fn refactorising_follows_new_values_and_refuses_an_indefinite_matrix() {
        let a = ragged(20);
        let mut envelope = Envelope::factorise(&a, &[]).unwrap();
        let mut b = a.clone();
        for v in b.val_mut() {
            *v *= 2.0;
        }
        envelope.refactorise(&b).unwrap();
        let mut x = vec![1.0; 20];
        // a change in the last rows only: the same factor as from scratch
        let mut c = b.clone();
        let last = c.val().len() - 1;
        c.val_mut()[last] += 1.0;
        let mut partial = envelope.clone();
        partial.refactorise_rows(&c, 17..20).unwrap();
        let full = Envelope::factorise(&c, &[]).unwrap();
        assert_eq!(partial.lower, full.lower);
        assert_eq!(partial.diagonal, full.diagonal);
        envelope.solve_in_place(&mut x);
        let mut y = vec![1.0; 20];
        Envelope::factorise(&a, &[]).unwrap().solve_in_place(&mut y);
        for (x, y) in x.iter().zip(&y) {
            assert!((2.0 * x - y).abs() < 1e-14);
        }
        for v in b.val_mut() {
            *v = -*v;
        }
        assert!(matches!(
            envelope.refactorise(&b),
            Err(SolverError::NotPositiveDefinite { pivot: 0 })
        ));
    }
}
