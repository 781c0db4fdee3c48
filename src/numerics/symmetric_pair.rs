//! Two symmetric matrices `A` and `B` on one pattern, stored for the product
//! `(A x_1)_i + (B x_2)_i` that the Newmark right-hand side needs at every
//! step: `r = F + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a)` (section
//! 2.6, [`crate::sim`]), with `A = M` and `B = C`.
//!
//! Row `i` keeps the columns below the diagonal that either matrix has in
//! it, in runs of contiguous columns (a gap of up to `BRIDGED_GAP` columns
//! is bridged with explicit zeros), each place holding the pair
//! `(a_ik, b_ik)`. (The envelope of the pattern, which the factor fills,
//! would hold about twice the entries on a track: a rail node's row reaches
//! back over the tie freedoms numbered between it and the node before.) One
//! pass down the rows does the whole symmetric product, each stored pair
//! read once and used for both of its entries:
//!
//! ```text
//! y_i += a_ik x1_k + b_ik x2_k   (row i: a dot over the contiguous x_k, k < i)
//! y_k += a_ik x1_i + b_ik x2_i   (column i: an axpy over the contiguous y_k)
//! ```
//!
//! Compressed columns of the complete matrices read, for each entry of each
//! triangle, a row index and two values, and gather `x` through the index;
//! here a pair of entries costs one load of the pair, one of `x` and one
//! load and store of `y`, two values a load, and a run's first column is
//! the only index read. `y_i` takes its column contributions only from the
//! rows after `i`, so it is set, not added to, when the pass reaches row
//! `i`: the product needs no clearing pass. Measured on a 5-car rail, the
//! products with the two whole solves take 4% less time than with the
//! gathering product (README, Benchmarks), not the third the loads
//! suggest: the passes are bound by their rows' overheads as much as by
//! their loads.

use super::vectors::{Kernel, widest};
use faer::sparse::SparseColMat;

/// The widest gap between two columns of a row that one run bridges with
/// explicit zeros: a run's overhead is about that of two entries.
const BRIDGED_GAP: usize = 2;

/// A run of contiguous columns of a row: its first column and where its
/// pairs start in `values` (they end where the next run's pairs start).
#[derive(Clone, Copy, Debug)]
struct Run {
    column: usize,
    at: usize,
}

/// `A` and `B` below the diagonal in runs of contiguous columns, side by
/// side, and their diagonals.
#[derive(Clone, Debug)]
pub struct SymmetricPair {
    /// The runs of row `i` are `runs[run_ptr[i]..run_ptr[i + 1]]`, then one
    /// more run that only marks where the last one ends.
    run_ptr: Vec<usize>,
    runs: Vec<Run>,
    values: Vec<[f64; 2]>,
    diagonal: Vec<[f64; 2]>,
    /// One past the last row that has an entry in each column.
    column_end: Vec<usize>,
}

/// Where an entry of the pattern is stored ([`SymmetricPair::place`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    Diagonal(usize),
    Lower(usize),
}

impl SymmetricPair {
    /// Store the symmetric `a` and `b` ([`Self::store`]).
    pub fn new(a: &SparseColMat<usize, f64>, b: &SparseColMat<usize, f64>) -> Self {
        let mut pair = Self {
            run_ptr: Vec::new(),
            runs: Vec::new(),
            values: Vec::new(),
            diagonal: Vec::new(),
            column_end: Vec::new(),
        };
        pair.store(a, b);
        pair
    }

    /// Store the symmetric `a` and `b` (both stored complete, of one order)
    /// in place of what was stored, in the memory it had (a window's shift
    /// stores its new matrices so, and fresh pages would fault): row `i`
    /// below the diagonal is read as column `i` above it, which compressed
    /// columns hold in ascending rows.
    pub fn store(&mut self, a: &SparseColMat<usize, f64>, b: &SparseColMat<usize, f64>) {
        let n = a.nrows();
        assert!(
            a.ncols() == n && b.nrows() == n && b.ncols() == n,
            "two square matrices of one order"
        );
        let (run_ptr, runs, column_end) = (&mut self.run_ptr, &mut self.runs, &mut self.column_end);
        run_ptr.clear();
        runs.clear();
        column_end.clear();
        column_end.extend(1..=n);
        let mut size = 0;
        for i in 0..n {
            run_ptr.push(runs.len());
            let mut last: Option<usize> = None;
            for j in merged(above(a, i), above(b, i)) {
                match last {
                    Some(l) if j - l <= BRIDGED_GAP + 1 => size += j - l,
                    _ => {
                        runs.push(Run { column: j, at: size });
                        size += 1;
                    }
                }
                if last.is_none() {
                    column_end[j] = column_end[j].max(i + 1);
                }
                last = Some(j);
            }
        }
        run_ptr.push(runs.len());
        runs.push(Run { column: n, at: size });
        for j in 1..n {
            column_end[j] = column_end[j].max(column_end[j - 1]);
        }
        self.values.clear();
        self.values.resize(size, [0.0; 2]);
        self.diagonal.clear();
        self.diagonal.resize(n, [0.0; 2]);
        for (side, m) in [a, b].into_iter().enumerate() {
            let m = m.as_ref();
            let (ptr, rows, values) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
            for i in 0..n {
                for p in (ptr[i]..ptr[i + 1]).filter(|&p| rows[p] <= i) {
                    let place = self.place(i, rows[p]).expect("every entry has its place");
                    self.entry_mut(place)[side] += values[p];
                }
            }
        }
    }

    /// Order of the matrices.
    pub fn dim(&self) -> usize {
        self.diagonal.len()
    }

    /// Pairs stored below the diagonal (the bridged zeros included).
    pub fn lower_size(&self) -> usize {
        self.values.len()
    }

    /// Row `i`'s runs: each one's first column and its pairs.
    #[inline(always)]
    fn row_runs(&self, i: usize) -> impl Iterator<Item = (usize, &[[f64; 2]])> {
        let runs = &self.runs[self.run_ptr[i]..=self.run_ptr[i + 1]];
        runs.windows(2)
            .map(|r| (r[0].column, &self.values[r[0].at..r[1].at]))
    }

    /// Where entry `(row, col)` (either triangle) is stored, if it is.
    pub fn place(&self, row: usize, col: usize) -> Option<Place> {
        let (i, k) = (row.max(col), row.min(col));
        if i >= self.dim() {
            return None;
        }
        if i == k {
            return Some(Place::Diagonal(i));
        }
        let runs = &self.runs[self.run_ptr[i]..=self.run_ptr[i + 1]];
        runs.windows(2)
            .find(|r| (r[0].column..r[0].column + r[1].at - r[0].at).contains(&k))
            .map(|r| Place::Lower(r[0].at + k - r[0].column))
    }

    /// The pair `(a, b)` stored at `place`.
    pub fn entry_mut(&mut self, place: Place) -> &mut [f64; 2] {
        match place {
            Place::Diagonal(i) => &mut self.diagonal[i],
            Place::Lower(p) => &mut self.values[p],
        }
    }

    /// The diagonal pair `(a_ii, b_ii)`.
    pub fn diagonal(&self, i: usize) -> [f64; 2] {
        self.diagonal[i]
    }

    /// `y_i = [(A x_1)_i, (B x_2)_i]` for `x_i = [x1_i, x2_i]` (module
    /// doc); allocates nothing.
    pub fn products(&self, x: &[[f64; 2]], y: &mut [[f64; 2]]) {
        let n = self.dim();
        assert!(x.len() == n && y.len() == n, "vectors of the wrong size");
        widest(Products { pair: self, x, y });
    }

    /// `x^T A x`.
    pub fn first_quadratic(&self, x: &[f64]) -> f64 {
        assert_eq!(x.len(), self.dim(), "vector of the wrong size");
        (0..self.dim())
            .map(|i| x[i] * (self.diagonal[i][0] * x[i] + 2.0 * self.below_diagonal_dot(i, 0, x)))
            .sum()
    }

    /// `sum_{k < i} m_ik x_k` over row `i`'s stored entries, of `A` (`side`
    /// 0) or `B` (1).
    fn below_diagonal_dot(&self, i: usize, side: usize, x: &[f64]) -> f64 {
        self.row_runs(i)
            .map(|(first, pairs)| {
                pairs
                    .iter()
                    .zip(&x[first..])
                    .map(|(p, xk)| p[side] * xk)
                    .sum::<f64>()
            })
            .sum()
    }

    /// `(B x)_i`: row `i` below the diagonal, the diagonal, and the rows
    /// after `i` that have an entry in column `i`.
    pub fn second_row_dot(&self, i: usize, x: &[f64]) -> f64 {
        assert_eq!(x.len(), self.dim(), "vector of the wrong size");
        let own = self.below_diagonal_dot(i, 1, x);
        let below: f64 = (i + 1..self.column_end[i])
            .filter_map(|k| match self.place(k, i) {
                Some(Place::Lower(p)) => Some(self.values[p][1] * x[k]),
                _ => None,
            })
            .sum();
        own + self.diagonal[i][1] * x[i] + below
    }
}

/// [`SymmetricPair::products`]'s kernel.
struct Products<'a> {
    pair: &'a SymmetricPair,
    x: &'a [[f64; 2]],
    y: &'a mut [[f64; 2]],
}

impl Kernel for Products<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let Products { pair, x, y } = self;
        for i in 0..pair.dim() {
            let xi = x[i];
            let d = pair.diagonal[i];
            let mut sum = [d[0] * xi[0], d[1] * xi[1]];
            for (first, pairs) in pair.row_runs(i) {
                let end = first + pairs.len();
                for ((p, xk), yk) in pairs.iter().zip(&x[first..end]).zip(&mut y[first..end]) {
                    sum[0] += p[0] * xk[0];
                    sum[1] += p[1] * xk[1];
                    yk[0] += p[0] * xi[0];
                    yk[1] += p[1] * xi[1];
                }
            }
            y[i] = sum;
        }
    }
}

/// The rows above the diagonal in column `i` of `m`, ascending.
fn above(m: &SparseColMat<usize, f64>, i: usize) -> &[usize] {
    let m = m.as_ref();
    let (ptr, rows) = (m.symbolic().col_ptr(), m.symbolic().row_idx());
    let column = &rows[ptr[i]..ptr[i + 1]];
    &column[..column.partition_point(|&j| j < i)]
}

/// The ascending union of two ascending lists.
fn merged<'a>(a: &'a [usize], b: &'a [usize]) -> impl Iterator<Item = usize> + 'a {
    let (mut p, mut q) = (0, 0);
    std::iter::from_fn(move || {
        let next = match (a.get(p), b.get(q)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => return None,
        };
        p += usize::from(a.get(p) == Some(&next));
        q += usize::from(b.get(q) == Some(&next));
        Some(next)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric matrix of order `n` with the entries `(i, j)` of
    /// `pattern` (and their mirrors) and a diagonal, valued by `value`.
    fn symmetric(
        n: usize,
        pattern: &[(usize, usize)],
        value: impl Fn(usize, usize) -> f64,
    ) -> SparseColMat<usize, f64> {
        let mut triplets: Vec<faer::sparse::Triplet<usize, usize, f64>> = (0..n)
            .map(|i| faer::sparse::Triplet::new(i, i, value(i, i)))
            .collect();
        for &(i, j) in pattern {
            triplets.push(faer::sparse::Triplet::new(i, j, value(i.max(j), i.min(j))));
            triplets.push(faer::sparse::Triplet::new(j, i, value(i.max(j), i.min(j))));
        }
        SparseColMat::try_new_from_triplets(n, n, &triplets).unwrap()
    }

    /// `A x` by compressed columns, the reference.
    fn product(a: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
        let a = a.as_ref();
        let (ptr, rows, values) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
        let mut y = vec![0.0; x.len()];
        for j in 0..x.len() {
            for p in ptr[j]..ptr[j + 1] {
                y[rows[p]] += values[p] * x[j];
            }
        }
        y
    }

    /// Two matrices whose patterns differ (each has entries the other
    /// lacks), so the pair holds explicit zeros of each, with a gap bridged
    /// and one not; every operation against the compressed-column
    /// reference.
    #[test]
    fn the_pair_gives_what_each_matrix_gives() {
        let n = 9;
        let a = symmetric(n, &[(1, 0), (2, 1), (4, 3), (8, 6), (7, 2), (7, 6)], |i, j| {
            1.0 + i as f64 + 0.1 * j as f64
        });
        let b = symmetric(n, &[(2, 0), (3, 2), (5, 1), (5, 3), (8, 7)], |i, j| {
            -2.0 + 0.5 * i as f64 - 0.3 * j as f64
        });
        let pair = SymmetricPair::new(&a, &b);
        // rows 0-8 as runs of columns: none, 0, 0-1, 2, 3, 1-3 (column 2
        // a bridged zero), none, 2 and 6 (a gap of 3 columns), 6-7
        let runs_of_rows = [0, 1, 2, 1, 1, 3, 0, 2, 2];
        assert_eq!(pair.lower_size(), runs_of_rows.iter().sum::<usize>());
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos()).collect();
        let x: Vec<[f64; 2]> = x1.iter().zip(&x2).map(|(&p, &q)| [p, q]).collect();
        let mut y = vec![[f64::NAN; 2]; n];
        pair.products(&x, &mut y);
        let (ya, yb) = (product(&a, &x1), product(&b, &x2));
        for i in 0..n {
            assert!((y[i][0] - ya[i]).abs() < 1e-13, "A x at row {i}");
            assert!((y[i][1] - yb[i]).abs() < 1e-13, "B x at row {i}");
            assert!(
                (pair.second_row_dot(i, &x2) - yb[i]).abs() < 1e-13,
                "row {i} of B x"
            );
        }
        let quadratic: f64 = ya.iter().zip(&x1).map(|(p, q)| p * q).sum();
        assert!((pair.first_quadratic(&x1) - quadratic).abs() < 1e-12);
        assert_eq!(pair.place(7, 2), pair.place(2, 7));
        assert_eq!(pair.place(1, 1), Some(Place::Diagonal(1)));
        assert_eq!(pair.place(3, 0), None, "row 3 has column 2 alone");
        assert_eq!(pair.place(7, 4), None, "the gap in row 7 is not bridged");
        assert!(
            matches!(pair.place(5, 2), Some(Place::Lower(_))),
            "the gap in row 5 is"
        );
    }

    /// An entry changed through its place changes the product as it
    /// changes the matrix (lift-off takes a support's damping out so).
    #[test]
    fn an_entry_changed_in_place_changes_the_product() {
        let n = 4;
        let a = symmetric(n, &[(1, 0), (3, 2)], |_, _| 1.0);
        let b = symmetric(
            n,
            &[(1, 0), (3, 2)],
            |i, j| if i == 3 && j == 2 { 5.0 } else { 2.0 },
        );
        let mut pair = SymmetricPair::new(&a, &b);
        let place = pair.place(2, 3).unwrap();
        pair.entry_mut(place)[1] -= 5.0;
        let x = vec![[1.0, 1.0]; n];
        let mut y = vec![[0.0; 2]; n];
        pair.products(&x, &mut y);
        assert_eq!(y[2][1], 2.0);
        assert_eq!(y[3][1], 2.0);
        assert_eq!(y[1][1], 4.0);
    }
}
