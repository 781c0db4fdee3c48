//! Global assembly of symmetric M, C, K from element and support blocks.
//!
//! Every local freedom of a component (a beam node's four freedoms, a rigid
//! tie's bounce and pitch, a sprung mass) is linked to one global index or to
//! none. Constraints of the `dof_a = dof_b` kind (the free-end condition
//! `u' = phi` of eq 3.1) link both local freedoms to the same global index;
//! a zero constraint (`phi' = 0`) links to none. Assembly then simply adds
//! `K_ij` into `(link_i, link_j)`, which is `T^T K T` for the 0/1
//! transformation `T` these links define (Dong 1994, eq 3.1 imposed exactly).
//!
//! The global matrices are stored complete (both triangles) in faer's
//! compressed sparse column format.

use crate::model::beam::{self, BeamField, ELEMENT_DOF, ElementProperties, NODE_DOF};
use faer::sparse::{SparseColMat, SymbolicSparseColMat, Triplet};

/// Where a local freedom sits in the global vector (`None`: held at zero).
pub type Link = Option<usize>;

/// Index of entry `(row, col)` in the stored values of `m`.
pub fn value_index(m: &SparseColMat<usize, f64>, row: usize, col: usize) -> Option<usize> {
    let s = m.symbolic();
    let (ptr, idx) = (s.col_ptr(), s.row_idx());
    let range = ptr[col]..ptr[col + 1];
    idx[range.clone()]
        .binary_search(&row)
        .ok()
        .map(|k| range.start + k)
}

/// Hands out consecutive global indices.
#[derive(Debug, Default)]
pub struct DofCounter(usize);

impl DofCounter {
    /// The next unused global index.
    pub fn next_dof(&mut self) -> usize {
        self.0 += 1;
        self.0 - 1
    }

    /// How many indices were handed out.
    pub fn count(&self) -> usize {
        self.0
    }
}

/// Boundary condition at one end of a beam.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndCondition {
    /// No constraint: the natural conditions hold in the weak sense only.
    Natural,
    /// Free end imposed exactly, eq 3.1: `phi' = 0` and `u' = phi`.
    Free,
    /// Plane of symmetry (the centre of a half tie): `phi = 0`, `u' = 0`.
    Symmetric,
    /// Plane of antisymmetry (the centre of a half tie whose mirror image
    /// is loaded oppositely): `u = 0`, `phi' = 0` (no moment).
    Antisymmetric,
}

/// A beam discretised into Thomas-Abbas elements.
#[derive(Clone, Debug)]
pub struct BeamMesh {
    /// Node coordinates along the beam, increasing (m).
    pub nodes: Vec<f64>,
    /// Properties of element `e`, between nodes `e` and `e + 1`.
    pub elements: Vec<ElementProperties>,
    /// Global links of each node's four freedoms (see [`beam::dof`]).
    pub links: Vec<[Link; NODE_DOF]>,
}

/// The deflection of an element of length `h` with nodal `u` and `du/dx`
/// `q = (u_1, u'_1, u_2, u'_2)` as `c_0 + c_1 xi + c_2 xi^2 + c_3 xi^3`:
/// the Hermite basis of eqs 2.5-2.7 ([`beam::hermite`]) collected by
/// powers of `xi`.
fn deflection_cubic(q: [f64; 4], h: f64) -> [f64; 4] {
    let [u1, s1, u2, s2] = q;
    let (m, d) = (h / 8.0 * (s1 + s2), h / 8.0 * (s1 - s2));
    [(u1 + u2) / 2.0 + d, 0.75 * (u2 - u1) - m, -d, (u1 - u2) / 4.0 + m]
}

impl BeamMesh {
    /// A mesh with the given nodes and element properties, not yet numbered.
    pub fn new(nodes: Vec<f64>, elements: Vec<ElementProperties>) -> Self {
        assert_eq!(nodes.len(), elements.len() + 1, "one element per node gap");
        let links = vec![[None; NODE_DOF]; nodes.len()];
        Self {
            nodes,
            elements,
            links,
        }
    }

    /// Number node `i`'s freedoms from `counter`, applying `end` if the node
    /// is a beam end.
    pub fn number_node(&mut self, i: usize, counter: &mut DofCounter, end: EndCondition) {
        use beam::dof::*;
        let mut l: [Link; NODE_DOF] = [None; NODE_DOF];
        if end != EndCondition::Antisymmetric {
            l[U] = Some(counter.next_dof());
        }
        match end {
            EndCondition::Natural => {
                l[PHI] = Some(counter.next_dof());
                l[SLOPE] = Some(counter.next_dof());
                l[CURVATURE] = Some(counter.next_dof());
            }
            EndCondition::Free => {
                l[PHI] = Some(counter.next_dof());
                l[SLOPE] = l[PHI];
            }
            EndCondition::Symmetric => {
                l[CURVATURE] = Some(counter.next_dof());
            }
            EndCondition::Antisymmetric => {
                l[PHI] = Some(counter.next_dof());
                l[SLOPE] = Some(counter.next_dof());
            }
        }
        self.links[i] = l;
    }

    /// Number every node in order, with `start` and `finish` end conditions.
    pub fn number_all(&mut self, counter: &mut DofCounter, start: EndCondition, finish: EndCondition) {
        let last = self.nodes.len() - 1;
        for i in 0..=last {
            let end = match i {
                0 => start,
                i if i == last => finish,
                _ => EndCondition::Natural,
            };
            self.number_node(i, counter, end);
        }
    }

    /// Length of element `e`.
    pub fn element_length(&self, e: usize) -> f64 {
        self.nodes[e + 1] - self.nodes[e]
    }

    /// The eight global links of element `e`.
    pub fn element_links(&self, e: usize) -> [Link; ELEMENT_DOF] {
        let mut l = [None; ELEMENT_DOF];
        l[..NODE_DOF].copy_from_slice(&self.links[e]);
        l[NODE_DOF..].copy_from_slice(&self.links[e + 1]);
        l
    }

    /// Total length of the beam.
    pub fn length(&self) -> f64 {
        self.nodes[self.nodes.len() - 1] - self.nodes[0]
    }

    /// Element containing `x` and the natural coordinate there, or `None`
    /// outside the beam.
    pub fn locate(&self, x: f64) -> Option<(usize, f64)> {
        let first = self.nodes[0];
        let last = self.nodes[self.nodes.len() - 1];
        if !(first..=last).contains(&x) {
            return None;
        }
        let e = self
            .nodes
            .partition_point(|&n| n <= x)
            .saturating_sub(1)
            .min(self.elements.len() - 1);
        let h = self.element_length(e);
        Some((e, (2.0 * (x - self.nodes[e]) - h) / h))
    }

    /// [`Self::locate`], searching from element `near` (the element of a
    /// point close by: a walk of a step or two instead of a bisection).
    pub fn locate_near(&self, x: f64, near: usize) -> Option<(usize, f64)> {
        let last = self.elements.len() - 1;
        if !(self.nodes[0]..=self.nodes[last + 1]).contains(&x) {
            return None;
        }
        let mut e = near.min(last);
        while e > 0 && x < self.nodes[e] {
            e -= 1;
        }
        while e < last && x >= self.nodes[e + 1] {
            e += 1;
        }
        let h = self.element_length(e);
        Some((e, (2.0 * (x - self.nodes[e]) - h) / h))
    }

    /// The beam's displacement at each of the ascending points `x` for the
    /// global state `u` into `out` (NaN outside the beam), each located by
    /// walking on from the last one's element, the first from element
    /// `near` (the element of a point close by, [`Self::locate_near`]). The element's cubic is formed once for all the
    /// points on it (a contact patch's springs), in powers of `xi`:
    /// `u(xi) = sum_k alpha_k(xi) q_k` with the deflection's Hermite basis
    /// of [`beam::hermite`] and the element's nodal `u` and `du/dx` in `q`,
    /// so each point costs its `xi` and three multiply-adds (equal to the
    /// basis summed term by term but for rounding).
    pub fn displacements_along(&self, x: impl Iterator<Item = f64>, near: usize, u: &[f64], out: &mut [f64]) {
        let mut near = near;
        // the element read last: its ends, centre, 2 / h and cubic in xi
        let (mut from, mut to, mut centre, mut scale) = (f64::NAN, f64::NAN, 0.0, 0.0);
        let mut cubic = [0.0; 4];
        for (o, x) in out.iter_mut().zip(x) {
            if !(from <= x && x < to) {
                let Some((e, _)) = self.locate_near(x, near) else {
                    *o = f64::NAN;
                    continue;
                };
                let links = self.element_links(e);
                let q = beam::U_DOFS.map(|k| links[k].map_or(0.0, |g| u[g]));
                let h = self.element_length(e);
                cubic = deflection_cubic(q, h);
                (from, centre, scale) = (self.nodes[e], self.nodes[e] + h / 2.0, 2.0 / h);
                // the last element holds its far end too (`locate_near`)
                to = if e + 1 == self.elements.len() {
                    self.nodes[e + 1].next_up()
                } else {
                    self.nodes[e + 1]
                };
                near = e;
            }
            let xi = (x - centre) * scale;
            *o = cubic[0] + xi * (cubic[1] + xi * (cubic[2] + xi * cubic[3]));
        }
    }

    /// Element `e`'s nodal values taken from the global vector `u`.
    pub fn element_values(&self, e: usize, u: &[f64]) -> [f64; ELEMENT_DOF] {
        self.element_links(e).map(|l| l.map_or(0.0, |g| u[g]))
    }

    /// The beam field at `x` for the global state `u`, or `None` outside.
    pub fn field(&self, x: f64, u: &[f64]) -> Option<BeamField> {
        let (e, xi) = self.locate(x)?;
        Some(beam::field(
            &self.element_values(e, u),
            xi,
            self.element_length(e),
        ))
    }

    /// Add every element's mass, damping and stiffness.
    pub fn assemble_into(&self, asm: &mut Assembler) {
        self.assemble_elements_into(asm, 0..self.elements.len());
    }

    /// Add the mass, damping and stiffness of the elements in `elements`.
    pub fn assemble_elements_into(&self, asm: &mut Assembler, elements: std::ops::Range<usize>) {
        for e in elements {
            let props = &self.elements[e];
            let m = beam::element_matrices(props, self.element_length(e));
            let links = self.element_links(e);
            asm.add_block(Target::Mass, &links, |i, j| m.mass[i][j]);
            asm.add_block(Target::Damping, &links, |i, j| m.damping[i][j]);
            asm.add_block(Target::Stiffness, &links, |i, j| m.stiffness[i][j]);
        }
    }

    /// Add the consistent load of a distributed load `q(x)` (N/m) over the
    /// whole beam into `f` (eq 2.17).
    pub fn add_distributed_load(&self, f: &mut [f64], q: impl Fn(usize) -> f64) {
        self.add_distributed_load_over(f, 0..self.elements.len(), q);
    }

    /// [`Self::add_distributed_load`] over the elements in `elements`.
    pub fn add_distributed_load_over(
        &self,
        f: &mut [f64],
        elements: std::ops::Range<usize>,
        q: impl Fn(usize) -> f64,
    ) {
        for e in elements {
            let load = beam::distributed_load(|_| q(e), self.element_length(e));
            scatter(f, &self.element_links(e), &load);
        }
    }
}

/// Add a local vector into the global one through its links.
pub fn scatter(f: &mut [f64], links: &[Link], local: &[f64]) {
    for (l, v) in links.iter().zip(local) {
        if let Some(g) = l {
            f[*g] += v;
        }
    }
}

/// Which global matrix a block goes into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    Mass,
    Damping,
    Stiffness,
}

/// Collects triplets for M, C and K.
#[derive(Debug, Default)]
pub struct Assembler {
    mass: Vec<Triplet<usize, usize, f64>>,
    damping: Vec<Triplet<usize, usize, f64>>,
    stiffness: Vec<Triplet<usize, usize, f64>>,
}

/// The assembled global matrices of a structure.
#[derive(Clone, Debug)]
pub struct SystemMatrices {
    pub mass: SparseColMat<usize, f64>,
    pub damping: SparseColMat<usize, f64>,
    pub stiffness: SparseColMat<usize, f64>,
}

impl SystemMatrices {
    /// Number of global freedoms.
    pub fn dof(&self) -> usize {
        self.mass.nrows()
    }
}

/// `diag(m, b_1, b_2, ...)`: `m` with the dense square `blocks` after it
/// along the diagonal (their non-zero entries), built column by column in
/// ascending rows, with no sort: a window's track matrices with its
/// vehicles, which couple to the track only through the contact.
pub fn with_diagonal_blocks(
    m: &SparseColMat<usize, f64>,
    blocks: &[&[Vec<f64>]],
) -> SparseColMat<usize, f64> {
    let m = m.as_ref();
    let (added, entries): (usize, usize) = (
        blocks.iter().map(|b| b.len()).sum(),
        blocks.iter().map(|b| b.len() * b.len()).sum(),
    );
    let mut col_ptr = Vec::with_capacity(m.ncols() + 1 + added);
    col_ptr.extend_from_slice(m.symbolic().col_ptr());
    let (mut rows, mut values) = (
        Vec::with_capacity(m.val().len() + entries),
        Vec::with_capacity(m.val().len() + entries),
    );
    rows.extend_from_slice(m.symbolic().row_idx());
    values.extend_from_slice(m.val());
    let mut offset = m.ncols();
    for block in blocks {
        for j in 0..block.len() {
            for (i, row) in block.iter().enumerate().filter(|(_, row)| row[j] != 0.0) {
                rows.push(offset + i);
                values.push(row[j]);
            }
            col_ptr.push(rows.len());
        }
        offset += block.len();
    }
    SparseColMat::new(
        SymbolicSparseColMat::new_checked(offset, offset, col_ptr, None, rows),
        values,
    )
}

/// `sum_k c_k A_k` for the `(A_k, c_k)` of `terms`, all of one order, on
/// the union of their patterns: each column's rows merged in ascending
/// order, each entry summed over the terms in their order, with no sort.
pub fn linear_combination(terms: &[(&SparseColMat<usize, f64>, f64)]) -> SparseColMat<usize, f64> {
    let n = terms.first().map_or(0, |(a, _)| a.ncols());
    assert!(
        terms.iter().all(|(a, _)| a.nrows() == n && a.ncols() == n),
        "matrices of one order"
    );
    let parts: Vec<_> = terms
        .iter()
        .map(|(a, c)| (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val(), *c))
        .collect();
    // at most every term's entries: allocated once, as a grown vector's
    // fresh pages would each fault
    let most: usize = terms.iter().map(|(a, _)| a.compute_nnz()).sum();
    let (mut col_ptr, mut rows, mut values) = (
        Vec::with_capacity(n + 1),
        Vec::with_capacity(most),
        Vec::with_capacity(most),
    );
    col_ptr.push(0);
    let mut cursors = vec![0; parts.len()];
    for j in 0..n {
        for (cursor, (ptr, ..)) in cursors.iter_mut().zip(&parts) {
            *cursor = ptr[j];
        }
        loop {
            let next = parts
                .iter()
                .zip(&cursors)
                .filter(|&((ptr, ..), &p)| p < ptr[j + 1])
                .map(|((_, idx, ..), &p)| idx[p])
                .min();
            let Some(row) = next else { break };
            let mut sum = 0.0;
            for (cursor, (ptr, idx, val, c)) in cursors.iter_mut().zip(&parts) {
                if *cursor < ptr[j + 1] && idx[*cursor] == row {
                    sum += c * val[*cursor];
                    *cursor += 1;
                }
            }
            rows.push(row);
            values.push(sum);
        }
        col_ptr.push(rows.len());
    }
    SparseColMat::new(
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows),
        values,
    )
}

impl Assembler {
    fn target(&mut self, t: Target) -> &mut Vec<Triplet<usize, usize, f64>> {
        match t {
            Target::Mass => &mut self.mass,
            Target::Damping => &mut self.damping,
            Target::Stiffness => &mut self.stiffness,
        }
    }

    /// Add the block `value(i, j)` between local freedoms with these links.
    pub fn add_block(&mut self, t: Target, links: &[Link], value: impl Fn(usize, usize) -> f64) {
        let list = self.target(t);
        for (i, li) in links.iter().enumerate() {
            let Some(gi) = li else { continue };
            for (j, lj) in links.iter().enumerate() {
                let Some(gj) = lj else { continue };
                let v = value(i, j);
                if v != 0.0 {
                    list.push(Triplet::new(*gi, *gj, v));
                }
            }
        }
    }

    /// Add every stored entry of an assembled matrix.
    pub fn add_matrix(&mut self, t: Target, m: &SparseColMat<usize, f64>) {
        let m = m.as_ref();
        let (col_ptr, row_idx, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
        let list = self.target(t);
        for j in 0..m.ncols() {
            for k in col_ptr[j]..col_ptr[j + 1] {
                list.push(Triplet::new(row_idx[k], j, val[k]));
            }
        }
    }

    /// Add `value` at `(i, i)`.
    pub fn add_diagonal(&mut self, t: Target, i: usize, value: f64) {
        if value != 0.0 {
            self.target(t).push(Triplet::new(i, i, value));
        }
    }

    /// Add a spring (or dashpot) of `value` acting on the relative motion
    /// `w . q` of the linked freedoms: the block `value * w w^T`.
    pub fn add_coupling(&mut self, t: Target, links: &[Link], w: &[f64], value: f64) {
        if value != 0.0 {
            self.add_block(t, links, |i, j| value * w[i] * w[j]);
        }
    }

    /// The entries collected so far for one matrix, as `(row, col, value)`.
    pub fn entries(&self, t: Target) -> Vec<(usize, usize, f64)> {
        let list = match t {
            Target::Mass => &self.mass,
            Target::Damping => &self.damping,
            Target::Stiffness => &self.stiffness,
        };
        list.iter().map(|e| (e.row, e.col, e.val)).collect()
    }

    /// Build the sparse matrices of a system with `dof` freedoms; duplicate
    /// entries are summed.
    pub fn finish(self, dof: usize) -> SystemMatrices {
        let build = |t: &[Triplet<usize, usize, f64>]| {
            SparseColMat::try_new_from_triplets(dof, dof, t)
                .expect("assembled indices lie inside the numbered freedoms")
        };
        SystemMatrices {
            mass: build(&self.mass),
            damping: build(&self.damping),
            stiffness: build(&self.stiffness),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix of order `n` from `(row, col, value)` entries.
    fn matrix(n: usize, entries: &[(usize, usize, f64)]) -> SparseColMat<usize, f64> {
        let triplets: Vec<_> = entries.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
        SparseColMat::try_new_from_triplets(n, n, &triplets).unwrap()
    }

    /// Column pointers, rows and values: what two builds must share.
    fn parts(m: &SparseColMat<usize, f64>) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let m = m.as_ref();
        (
            m.symbolic().col_ptr().to_vec(),
            m.symbolic().row_idx().to_vec(),
            m.val().to_vec(),
        )
    }

    /// The walk along a patch's points gives each point's displacement as
    /// [`BeamMesh::field`] does (within 1e-12 of the largest nodal value:
    /// the cubic is summed in another order), on a mesh of uneven elements
    /// with a pinned (antisymmetric) end whose `u` has no freedom, for
    /// points that cross several elements, start from a hint far off, or
    /// run off the beam.
    #[test]
    fn displacements_along_points_are_the_displacements_at_them() {
        let nodes = vec![0.0, 0.1, 0.25, 0.27, 0.6, 1.0];
        let props = ElementProperties::bare(beam::TABLE_4_1_RAIL, beam::BeamTheory::Timoshenko);
        let mut mesh = BeamMesh::new(nodes, vec![props; 5]);
        let mut counter = DofCounter::default();
        mesh.number_all(&mut counter, EndCondition::Antisymmetric, EndCondition::Natural);
        let u: Vec<f64> = (0..counter.next_dof())
            .map(|k| ((k * 7919) % 13) as f64 * 1e-4 - 5e-4)
            .collect();
        let scale = u.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        for (first, step, near) in [
            (0.0, 1e-3, 0),
            (0.05, 0.01, 4),
            (0.2, 2e-3, 2),
            (0.9, 0.002, 0),
            (-0.01, 0.02, 3),
        ] {
            let x: Vec<f64> = (0..121).map(|i| first + i as f64 * step).collect();
            let mut walked = vec![0.0; x.len()];
            mesh.displacements_along(x.iter().copied(), near, &u, &mut walked);
            for (x, w) in x.iter().zip(&walked) {
                match mesh.field(*x, &u).map(|f| f.displacement) {
                    Some(d) => assert!((w - d).abs() <= 1e-12 * scale, "x {x}: {w} against {d}"),
                    None => assert!(w.is_nan(), "x {x} off the beam: {w}"),
                }
            }
        }
    }

    /// The direct builders of a window's matrices against the triplet
    /// assembly they replace: a track-like matrix with two vehicles' dense
    /// blocks after it (a zero in one block left out), and `K + a M + b C`
    /// of three matrices whose patterns differ, on the union of them.
    #[test]
    fn direct_builds_give_what_the_triplet_assembly_gives() {
        let track = matrix(
            3,
            &[(0, 0, 4.0), (1, 0, -1.0), (0, 1, -1.0), (1, 1, 3.0), (2, 2, 2.0)],
        );
        let first = vec![vec![1.0, 0.5], vec![0.5, 2.0]];
        let second = vec![vec![5.0, 0.0, 1.0], vec![0.0, 6.0, 0.0], vec![1.0, 0.0, 7.0]];
        let built = with_diagonal_blocks(&track, &[&first, &second]);
        let mut asm = Assembler::default();
        asm.add_matrix(Target::Mass, &track);
        asm.add_block(Target::Mass, &[Some(3), Some(4)], |i, j| first[i][j]);
        asm.add_block(Target::Mass, &[Some(5), Some(6), Some(7)], |i, j| second[i][j]);
        assert_eq!(parts(&built), parts(&asm.finish(8).mass));

        let k = matrix(4, &[(0, 0, 2.0), (1, 1, 3.0), (3, 0, 1.0), (0, 3, 1.0)]);
        let m = matrix(4, &[(0, 0, 1.0), (2, 2, 1.0), (2, 1, 0.25), (1, 2, 0.25)]);
        let c = matrix(4, &[(3, 3, 0.5), (1, 0, 0.1), (0, 1, 0.1), (0, 0, 0.2)]);
        let sum = linear_combination(&[(&k, 1.0), (&m, 10.0), (&c, -2.0)]);
        let (col_ptr, rows, values) = parts(&sum);
        assert_eq!(col_ptr, vec![0, 3, 6, 8, 10], "the union of the patterns");
        assert_eq!(rows, vec![0, 1, 3, 0, 1, 2, 1, 2, 0, 3]);
        let expected = [11.6, -0.2, 1.0, -0.2, 3.0, 2.5, 2.5, 10.0, 1.0, -1.0];
        for (got, want) in values.iter().zip(expected) {
            assert!((got - want).abs() < 1e-15, "{got} against {want}");
        }
    }
}
