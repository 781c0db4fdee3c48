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
use faer::sparse::{SparseColMat, Triplet};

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

    /// The beam's displacement at `x` for the global state `u`, located
    /// from element `near` ([`Self::locate_near`]), or `None` outside.
    pub fn displacement_near(&self, x: f64, near: usize, u: &[f64]) -> Option<f64> {
        let (e, xi) = self.locate_near(x, near)?;
        let value = beam::hermite(xi, self.element_length(e)).value;
        let links = self.element_links(e);
        Some(
            beam::U_DOFS
                .iter()
                .zip(value)
                .map(|(&k, a)| links[k].map_or(0.0, |g| a * u[g]))
                .sum(),
        )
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
        self.add_scaled_matrix(t, m, 1.0);
    }

    /// Add `factor` times every stored entry of an assembled matrix.
    pub fn add_scaled_matrix(&mut self, t: Target, m: &SparseColMat<usize, f64>, factor: f64) {
        let m = m.as_ref();
        let (col_ptr, row_idx, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
        let list = self.target(t);
        for j in 0..m.ncols() {
            for k in col_ptr[j]..col_ptr[j + 1] {
                list.push(Triplet::new(row_idx[k], j, factor * val[k]));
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
