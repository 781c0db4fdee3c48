//! The finite-element track (Dong 1994, sections 2.3-2.4).
//!
//! The rail is a chain of Thomas-Abbas Timoshenko elements ([`crate::model::beam`]).
//! It rests either
//! - on discrete supports, one per tie: a rail pad (a point spring-damper at
//!   the tie centre, or spread uniformly over the pad length `L_p` along the
//!   rail, eqs 2.24-2.32), an optional fastener (vertical and rotational
//!   springs, section 2.3.5), the tie (rigid body or beam, [`crate::model::tie`]),
//!   and the ballast spread over the tie bottom width `L_s` (eq 2.33); or
//! - on a continuous elastic foundation (beam on elastic foundation: stiffness,
//!   damping and added track mass per length), the models the thesis compares
//!   against (Table 4.1).
//!
//! A distributed pad adds the energy `1/2 int k_p (u_r(x) - U_T - (x - x_c) theta)^2 dx`
//! with `k_p = K_p / L_p` over `[x_c - L_p/2, x_c + L_p/2]`, which gives the
//! blocks K_R, K_RT, K_T of eqs 2.30-2.32; it is integrated exactly (Gauss) over
//! the part of the pad that lies in each rail element, so the mesh need not
//! have nodes at the pad edges. Ballast gives `K_bT = K_b` and
//! `K_btheta = K_b L_s^2 / 12` (eq 2.33, `k_b = K_b / L_s`); damping has the
//! same form with `C` for `K`.
//!
//! At the rail ends: vertical and rotational boundary springs, and extra
//! viscous damping per length over an end zone that absorbs waves
//! (section 2.4.2); in a moving window the end zone's rail elements also
//! get stiffness-proportional damping ([`WINDOW_END_STIFFNESS_DAMPING`]).
//!
//! Freedoms are numbered along the track, each tie's freedoms right after
//! the rail node at (or just past) its centre, so the matrices stay banded.
//!
//! With coupled rails ([`Rails::Coupled`]) the track has two rails on the
//! same nodes, numbered node by node, and every tie two supports (a pad,
//! a seat and a pitch under each rail): a beam tie is one beam from end to
//! end, each half of it owned by the support under its rail, its rail seats
//! nodes; a rigid tie is a rigid half tie under each rail. The two
//! halves' pitches twist the beam tie between its seats (its torsional
//! stiffness, [`crate::model::tie::TieBeam::torsional_stiffness`]).
//!
//! The antisymmetric half ([`Rails::Antisymmetric`]) is the single-rail
//! track whose other rail carries the negative mirror image of its loads:
//! the half tie pinned at the centre, its pitch held by twice the
//! torsional stiffness. With the single-rail (symmetric) track it makes up
//! the coupled track exactly: a load `F` on the left rail of the coupled
//! track moves the left rail by `(H_s + H_a) F / 2` and the right by
//! `(H_s - H_a) F / 2`. It is a linear model (receptance, modes): under
//! gravity it would carry the two rails' weights in opposite directions.
//!
//! A beam tie enters either as its full mesh or, by default
//! ([`TieModel`]), as its Craig-Bampton reduction
//! ([`crate::model::reduced_tie`]): the rail seats (the same freedoms the
//! pads couple to) and the fixed-seat modes, with the ballast, the weight
//! and an offset load projected; its freedoms follow the rail node as a
//! full tie's do.
//!
//! A support-height offset (a void or hard spot, section 6.6) raises (`> 0`)
//! or lowers (`< 0`) the ballast bed under a tie by `d`: the ballast force is
//! `K_b (U_T - d)`, which enters the linear equations as the load `K_b d`
//! ([`Track::support_offset_load`]); lift-off (eqs 2.35-2.36) is the time
//! integrator's business.

use crate::model::assembly::{
    Assembler, BeamMesh, DofCounter, EndCondition, Link, SystemMatrices, Target, scatter, value_index,
};
use crate::model::beam::{self, BeamField, BeamTheory, ElementProperties, GAUSS_4, Section, dof};
use crate::model::reduced_tie::ReducedTie;
use crate::model::tie::{TieBeam, TieSpan};
use faer::sparse::SparseColMat;
use std::sync::Arc;

/// Standard gravity (m/s^2).
pub const GRAVITY: f64 = 9.806_65;

/// The rail as a beam.
#[derive(Clone, Debug, PartialEq)]
pub struct RailSpec {
    pub section: Section,
    pub theory: BeamTheory,
    /// Axial force, tension positive (N); eq 2.19 gives it from temperature.
    pub axial_force: f64,
}

impl RailSpec {
    /// Axial force of a continuously welded rail at `delta_t` kelvin above
    /// its neutral temperature (eq 2.19, compression negative here).
    pub fn thermal_axial_force(section: &Section, expansion_per_k: f64, delta_t: f64) -> f64 {
        -expansion_per_k * section.young * section.area * delta_t
    }
}

/// How a rail pad is represented.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PadModel {
    /// A point spring-damper at the tie centre.
    Point,
    /// Spread uniformly over this length along the rail (m).
    Distributed { length: f64 },
}

/// A rail pad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pad {
    pub model: PadModel,
    /// Total stiffness K_p (N/m); zero for a missing pad.
    pub stiffness: f64,
    /// Total viscous damping C_p (N s/m).
    pub damping: f64,
}

/// An optional fastener between rail and tie (section 2.3.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fastener {
    pub vertical_stiffness: f64,
    pub rotational_stiffness: f64,
}

/// The tie body.
#[derive(Clone, Debug, PartialEq)]
pub enum TieBody {
    /// Lumped mass with pitch inertia (the share under one rail).
    Rigid { mass: f64, pitch_inertia: f64 },
    /// A beam along the tie (half of it under one rail, see [`crate::model::tie`]).
    Beam(Arc<TieBeam>),
}

/// Ballast and subgrade under one tie (the share under one rail).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ballast {
    pub stiffness: f64,
    pub damping: f64,
    /// Tie bottom width along the rail L_s (m), for the pitch terms of eq 2.33.
    pub bottom_width: f64,
}

/// Everything at one tie position.
#[derive(Clone, Debug, PartialEq)]
pub struct TieSupport {
    /// Tie centre along the track (m).
    pub x: f64,
    pub pad: Pad,
    pub fastener: Option<Fastener>,
    pub tie: TieBody,
    pub ballast: Ballast,
    /// Elevation of the ballast bed relative to nominal (m): < 0 a void.
    pub height_offset: f64,
    /// Rail elements in the span from this tie to the next, where it is
    /// meshed finer than the track's `elements_per_span` (an instrumented
    /// crib, whose gauges read the shear field between the elements' nodes).
    pub span_elements: Option<usize>,
}

/// Support of the rail.
#[derive(Clone, Debug, PartialEq)]
pub enum Support {
    /// Discrete ties, sorted by `x`; the rail runs `overhang` beyond the
    /// first and last tie; each span is cut into `elements_per_span`.
    Discrete {
        ties: Vec<TieSupport>,
        overhang: f64,
        elements_per_span: usize,
    },
    /// A beam on elastic foundation from 0 to `length`.
    Continuous {
        length: f64,
        element_length: f64,
        stiffness: f64,
        damping: f64,
        added_mass_per_length: f64,
    },
}

/// Springs and dampers at the two rail ends (section 2.4.2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Boundary {
    pub vertical_stiffness: f64,
    pub rotational_stiffness: f64,
    /// Extra viscous damping per length on the end zones (N s/m^2).
    pub end_damping: f64,
    /// Length of each end zone (m).
    pub end_damping_length: f64,
    /// Stiffness-proportional damping `beta_R` of the rail elements in the
    /// end zones (s; [`crate::model::beam::ElementProperties::stiffness_damping`]).
    pub end_stiffness_damping: f64,
}

/// A complete track description in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackSpec {
    pub rail: RailSpec,
    pub support: Support,
    pub boundary: Boundary,
    pub rails: Rails,
    pub tie_model: TieModel,
}

impl TrackSpec {
    /// Rail elements per tie span of a discretely supported track.
    pub fn elements_per_span(&self) -> Option<usize> {
        match &self.support {
            Support::Discrete {
                elements_per_span, ..
            } => Some(*elements_per_span),
            Support::Continuous { .. } => None,
        }
    }

    /// Mesh each tie span with `n` rail elements; false (and unchanged) on
    /// a continuous foundation or for `n = 0`.
    pub fn set_elements_per_span(&mut self, n: usize) -> bool {
        match &mut self.support {
            Support::Discrete {
                elements_per_span, ..
            } if n > 0 => {
                *elements_per_span = n;
                true
            }
            _ => false,
        }
    }
}

impl TrackSpec {
    /// The critical speed of eq 6.1 (m/s), `V_cr = (4 k_f E I / m_TR^2)^(1/4)`,
    /// the speed of the slowest bending wave of the rail on the equivalent
    /// foundation of the first tie: `k_f = K_s / L_t` with the pad and
    /// ballast in series (eqs 3.11-3.12), `m_TR = m_r + M_t / L_t` with the
    /// tie mass under one rail. 358 m/s on the Table 6.1 track at 0.7 m
    /// spacing, as section 6.3 computes it. `None` off a discrete track.
    pub fn critical_speed(&self) -> Option<f64> {
        let ties = self.support.ties();
        let [first, second, ..] = ties else { return None };
        let spacing = second.x - first.x;
        let (kp, kb) = (first.pad.stiffness, first.ballast.stiffness);
        let k_f = kp * kb / (kp + kb) / spacing;
        let tie_mass = match &first.tie {
            TieBody::Rigid { mass, .. } => *mass,
            TieBody::Beam(beam) => beam.mass() / 2.0,
        };
        let m_tr = self.rail.section.mass_per_length() + tie_mass / spacing;
        Some((4.0 * k_f * self.rail.section.bending_rigidity() / (m_tr * m_tr)).powf(0.25))
    }
}

/// How the track's two rails are modelled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rails {
    /// One rail, the other its mirror image: the thesis's symmetric
    /// single-rail model (section 2.7), each tie's half under the rail, with
    /// its own wheels on each rail run on a track of its own.
    #[default]
    Independent,
    /// Both rails on one track, coupled through the ties: a beam tie is one
    /// beam under both rails, free at both ends (the thesis's
    /// recommendation for a three-dimensional model, section 8.3), each
    /// rail's half pitching rigidly with the tie's torsion between the two;
    /// a rigid tie stays a rigid half tie under each rail, so rigid ties do
    /// not couple the rails.
    Coupled,
    /// One rail, the other the negative of its mirror image: the
    /// antisymmetric half of a coupled track, for linear analyses (module
    /// doc). Not a site's choice: a simulation refuses it.
    Antisymmetric,
}

impl Rails {
    /// The names of the site file and the command line.
    pub const NAMES: [&'static str; 2] = ["independent", "coupled"];

    /// The model of a name in [`Self::NAMES`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "independent" => Some(Rails::Independent),
            "coupled" => Some(Rails::Coupled),
            _ => None,
        }
    }

    /// Its name: in [`Self::NAMES`], or "antisymmetric".
    pub fn name(self) -> &'static str {
        match self {
            Rails::Independent => "independent",
            Rails::Coupled => "coupled",
            Rails::Antisymmetric => "antisymmetric",
        }
    }

    /// Rails on one track: 1 or 2.
    pub fn count(self) -> usize {
        self.tie_span().seats()
    }

    /// The part of a beam tie each support models.
    pub fn tie_span(self) -> TieSpan {
        match self {
            Rails::Independent => TieSpan::SymmetricHalf,
            Rails::Coupled => TieSpan::Whole,
            Rails::Antisymmetric => TieSpan::AntisymmetricHalf,
        }
    }
}

/// How a beam tie enters the track.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TieModel {
    /// Its Craig-Bampton reduction: the rail seats and the fixed-seat modes
    /// below the tie's cut-off ([`crate::model::reduced_tie`]).
    #[default]
    Reduced,
    /// The full beam, every node's freedoms.
    Full,
}

impl TieModel {
    /// The names of the site file and the command line.
    pub const NAMES: [&'static str; 2] = ["reduced", "full"];

    /// The model of a name in [`Self::NAMES`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "reduced" => Some(TieModel::Reduced),
            "full" => Some(TieModel::Full),
            _ => None,
        }
    }

    /// Its name in [`Self::NAMES`].
    pub fn name(self) -> &'static str {
        match self {
            TieModel::Reduced => "reduced",
            TieModel::Full => "full",
        }
    }
}

/// The freedoms of a tie's body beyond its seat and pitch.
#[derive(Clone, Debug)]
pub enum TieFreedoms {
    /// A rigid tie: none.
    Rigid,
    /// A full beam tie: its mesh (the half under the rail, coordinates from
    /// the tie centre, or with coupled rails the whole tie from its left
    /// end, shared by its two supports) and the elements this support owns
    /// (all of a half tie, or the half of a whole tie under its rail).
    Beam {
        mesh: BeamMesh,
        elements: std::ops::Range<usize>,
    },
    /// A reduced beam tie: its reduction, the half of it this support owns,
    /// and the global index of each reduced freedom (the seats, then the
    /// modes), shared by the two supports of a whole tie.
    Reduced {
        tie: Arc<ReducedTie>,
        half: usize,
        dofs: Vec<usize>,
    },
}

/// The freedoms of one assembled tie under one rail (a support): with
/// coupled rails, two per tie.
#[derive(Clone, Debug)]
pub struct TieDofs {
    /// The tie (index into the track's ties) and the rail it supports.
    pub tie: usize,
    pub rail: usize,
    pub x: f64,
    /// The tie's vertical freedom under the rail (a rigid tie's bounce or a
    /// beam tie's rail-seat node).
    pub seat: usize,
    /// Pitch, if modelled (distributed pad or a fastener's rotational spring).
    pub pitch: Option<usize>,
    /// The rest of the tie's body.
    pub body: TieFreedoms,
}

/// The stiffness and damping entries one support element adds to the
/// global matrices, so that lift-off can take them out again.
#[derive(Clone, Debug, Default)]
pub struct Block {
    pub stiffness: Vec<(usize, usize, f64)>,
    pub damping: Vec<(usize, usize, f64)>,
}

impl Block {
    fn of(asm: &Assembler) -> Self {
        Self {
            stiffness: asm.entries(Target::Stiffness),
            damping: asm.entries(Target::Damping),
        }
    }
}

/// The support elements at one tie that can lift off (eqs 2.35-2.36).
#[derive(Clone, Debug)]
pub struct SupportBlocks {
    /// The rail pad (rail from tie, eq 2.35).
    pub pad: Block,
    /// The ballast under a rigid tie (tie from ballast, eq 2.36); `None` for
    /// a beam tie, whose ballast is a foundation along its length.
    pub ballast: Option<Block>,
}

/// The assembled track: mesh, numbering, matrices and load vectors.
#[derive(Clone, Debug)]
pub struct Track {
    pub spec: TrackSpec,
    /// The rails: one, or with coupled rails the left and the right.
    pub rails: Vec<BeamMesh>,
    /// The supports, tie by tie and within a tie rail by rail.
    pub ties: Vec<TieDofs>,
    pub matrices: SystemMatrices,
    /// Consistent gravity load (N), positive up.
    pub gravity: Vec<f64>,
    /// Load from support-height offsets (N).
    pub support_offset_load: Vec<f64>,
    /// Per support, the entries of its pad and ballast.
    pub supports: Vec<SupportBlocks>,
    /// Per support, the pad's mean compression `-(u_r - U_T - (x - x_c) theta)`
    /// over its integration points, as weights on freedoms.
    pad_compression: Vec<Vec<(usize, f64)>>,
}

impl Track {
    /// Mesh, number and assemble the track once.
    pub fn build(spec: TrackSpec) -> Self {
        let mut rails = vec![rail_mesh(&spec); spec.rails.count()];
        let mut counter = DofCounter::default();
        let span = spec.rails.tie_span();
        let ties = number(
            &mut rails,
            spec.support.ties(),
            span,
            spec.tie_model,
            &mut counter,
        );
        let n = counter.count();
        Track {
            matrices: assemble(&spec, &rails, &ties, n),
            supports: support_blocks(&spec, &rails, &ties),
            pad_compression: pad_compressions(&spec, &rails, &ties),
            gravity: gravity_load(&spec, &rails, &ties, n),
            support_offset_load: offset_load(&spec, &ties, n),
            rails,
            ties,
            spec,
        }
    }

    /// The support of tie `tie` under rail `rail`.
    pub fn support_index(&self, tie: usize, rail: usize) -> usize {
        tie * self.rails.len() + rail
    }

    /// The tie of support `i`.
    pub fn support_tie(&self, i: usize) -> &TieSupport {
        &self.spec.support.ties()[self.ties[i].tie]
    }

    /// Number of freedoms.
    pub fn dof(&self) -> usize {
        self.matrices.dof()
    }

    /// Rail `rail`'s field at `x` (m along the track), or `None` off the rail.
    pub fn rail_field(&self, rail: usize, x: f64, u: &[f64]) -> Option<BeamField> {
        self.rails[rail].field(x, u)
    }

    /// Axial strain `N / (E A)` of the rail (eq 2.21's second term).
    pub fn rail_axial_strain(&self) -> f64 {
        let s = &self.spec.rail.section;
        self.spec.rail.axial_force / (s.young * s.area)
    }

    /// Rail bending strain at height `y` above the neutral axis, with the
    /// axial strain (eq 2.21), tension positive.
    pub fn rail_normal_strain(&self, rail: usize, x: f64, y: f64, u: &[f64]) -> Option<f64> {
        Some(
            self.rail_field(rail, x, u)?
                .normal_strain(y, self.rail_axial_strain()),
        )
    }

    /// Rail-web shear strain at the neutral axis (eq 2.22).
    pub fn rail_shear_strain(&self, rail: usize, x: f64, u: &[f64]) -> Option<f64> {
        Some(self.rail_field(rail, x, u)?.shear_strain())
    }

    /// Consistent load vector of a vertical point force on rail `rail` at
    /// `x` (eq 2.18), positive up.
    pub fn rail_point_load(&self, rail: usize, x: f64, force: f64) -> Option<Vec<f64>> {
        let mesh = &self.rails[rail];
        let (e, xi) = mesh.locate(x)?;
        let mut f = vec![0.0; self.dof()];
        let local = beam::point_load(force, xi, mesh.element_length(e));
        scatter(&mut f, &mesh.element_links(e), &local);
        Some(f)
    }

    /// Pad force at support `i` for displacements `u` and velocities `v`,
    /// positive in compression: `-int k_p (u_r - u_t) + c_p (v_r - v_t) dx`
    /// over the pad (eq 2.27's `F_T` with the sign of a load).
    pub fn pad_force(&self, i: usize, u: &[f64], v: &[f64]) -> f64 {
        let pad = &self.support_tie(i).pad;
        let (mut delta, mut rate) = (0.0, 0.0);
        for &(g, w) in &self.pad_compression[i] {
            delta += w * u[g];
            rate += w * v[g];
        }
        pad.stiffness * delta + pad.damping * rate
    }

    /// Ballast force under support `i`, positive in compression:
    /// `-(K_b (U_T - d) + C_b V_T)`, over the half tie for a beam tie.
    pub fn ballast_force(&self, i: usize, u: &[f64], v: &[f64]) -> f64 {
        let (s, d) = (self.support_tie(i), &self.ties[i]);
        let (mean_u, mean_v) = match &d.body {
            TieFreedoms::Rigid => (u[d.seat], v[d.seat]),
            TieFreedoms::Beam { mesh, elements } => {
                let length: f64 = elements.clone().map(|e| mesh.element_length(e)).sum();
                let mean = |q: &[f64]| {
                    let total: f64 = elements
                        .clone()
                        .map(|e| {
                            let w = beam::distributed_load(|_| 1.0, mesh.element_length(e));
                            mesh.element_values(e, q)
                                .iter()
                                .zip(w)
                                .map(|(a, b)| a * b)
                                .sum::<f64>()
                        })
                        .sum();
                    total / length
                };
                (mean(u), mean(v))
            }
            TieFreedoms::Reduced { tie, half, dofs } => {
                let h = &tie.halves[*half];
                let mean =
                    |q: &[f64]| dofs.iter().zip(&h.unit_load).map(|(&g, w)| w * q[g]).sum::<f64>() / h.length;
                (mean(u), mean(v))
            }
        };
        -(s.ballast.stiffness * (mean_u - s.height_offset) + s.ballast.damping * mean_v)
    }

    /// The stiffness with the open supports taken out (a pad where
    /// `pad_active[i]` is false, the ballast of a rigid tie where
    /// `ballast_active[i]` is), for a static solution with lift-off.
    pub fn static_stiffness(&self, pad_active: &[bool], ballast_active: &[bool]) -> SparseColMat<usize, f64> {
        let mut k = self.matrices.stiffness.clone();
        let open = self.supports.iter().enumerate().flat_map(|(i, s)| {
            let pad = (!pad_active[i]).then_some(&s.pad);
            let ballast = s.ballast.as_ref().filter(|_| !ballast_active[i]);
            pad.into_iter().chain(ballast)
        });
        for b in open {
            for &(r, c, v) in &b.stiffness {
                if let Some(i) = value_index(&k, r, c) {
                    k.val_mut()[i] -= v;
                }
            }
        }
        k
    }

    /// The first and last rail coordinates (the same for both rails).
    pub fn rail_extent(&self) -> (f64, f64) {
        let nodes = &self.rails[0].nodes;
        (nodes[0], nodes[nodes.len() - 1])
    }
}

/// Nodes and element properties of the rail.
fn rail_mesh(spec: &TrackSpec) -> BeamMesh {
    let props = |k_f: f64, c_f: f64, added: f64| ElementProperties {
        section: spec.rail.section,
        theory: spec.rail.theory,
        foundation_stiffness: k_f,
        foundation_damping: c_f,
        added_mass_per_length: added,
        axial_force: spec.rail.axial_force,
        stiffness_damping: 0.0,
    };
    let (nodes, base) = match &spec.support {
        Support::Discrete {
            ties,
            overhang,
            elements_per_span,
        } => (
            discrete_rail_nodes(ties, *overhang, *elements_per_span),
            props(0.0, 0.0, 0.0),
        ),
        Support::Continuous {
            length,
            element_length,
            stiffness,
            damping,
            added_mass_per_length,
        } => {
            let n = (length / element_length).round().max(1.0) as usize;
            let nodes = (0..=n).map(|i| length * i as f64 / n as f64).collect();
            (nodes, props(*stiffness, *damping, *added_mass_per_length))
        }
    };
    let (first, last) = (nodes[0], nodes[nodes.len() - 1]);
    let zone = spec.boundary.end_damping_length;
    let elements = nodes
        .windows(2)
        .map(|w: &[f64]| {
            let mid = (w[0] + w[1]) / 2.0;
            let mut p = base;
            if mid - first < zone || last - mid < zone {
                p.foundation_damping += spec.boundary.end_damping;
                p.stiffness_damping = spec.boundary.end_stiffness_damping;
            }
            p
        })
        .collect();
    BeamMesh::new(nodes, elements)
}

/// Rail nodes: every tie centre, each span cut into `per_span` equal
/// elements (or the tie's own `span_elements`), the overhangs into elements
/// no longer than the spans'.
fn discrete_rail_nodes(ties: &[TieSupport], overhang: f64, per_span: usize) -> Vec<f64> {
    let xs: Vec<f64> = ties.iter().map(|t| t.x).collect();
    let mut target = f64::INFINITY;
    for w in xs.windows(2) {
        target = target.min((w[1] - w[0]) / per_span as f64);
    }
    if !target.is_finite() {
        target = overhang.max(1e-3) / per_span as f64;
    }
    let split = |a: f64, b: f64, n: usize| (1..=n).map(move |i| a + (b - a) * i as f64 / n as f64);
    let over_n = (overhang / target - 1e-9).ceil().max(1.0) as usize;
    let mut nodes = vec![xs[0] - overhang];
    nodes.extend(split(xs[0] - overhang, xs[0], over_n));
    for (t, w) in ties.iter().zip(xs.windows(2)) {
        nodes.extend(split(w[0], w[1], t.span_elements.unwrap_or(per_span)));
    }
    let end = xs[xs.len() - 1];
    nodes.extend(split(end, end + overhang, over_n));
    nodes
}

impl Support {
    /// The ties of a discretely supported track (none for a continuous one).
    pub fn ties(&self) -> &[TieSupport] {
        match self {
            Support::Discrete { ties, .. } => ties,
            Support::Continuous { .. } => &[],
        }
    }

    /// Translational track mass per length added to the rail's own.
    fn added_mass_per_length(&self) -> f64 {
        match self {
            Support::Continuous {
                added_mass_per_length,
                ..
            } => *added_mass_per_length,
            Support::Discrete { .. } => 0.0,
        }
    }
}

/// Number rail nodes in order (at each node, every rail's), each tie's
/// freedoms after the first rail node at or beyond its centre.
fn number(
    rails: &mut [BeamMesh],
    supports: &[TieSupport],
    span: TieSpan,
    model: TieModel,
    counter: &mut DofCounter,
) -> Vec<TieDofs> {
    let last = rails[0].nodes.len() - 1;
    let mut ties = Vec::with_capacity(supports.len() * rails.len());
    let mut next = 0;
    for i in 0..=last {
        for rail in rails.iter_mut() {
            rail.number_node(i, counter, EndCondition::Natural);
        }
        while next < supports.len() && (supports[next].x <= rails[0].nodes[i] + 1e-9 || i == last) {
            ties.extend(number_tie(next, &supports[next], span, model, counter));
            next += 1;
        }
    }
    ties
}

fn assemble(spec: &TrackSpec, rails: &[BeamMesh], ties: &[TieDofs], dof: usize) -> SystemMatrices {
    let mut asm = Assembler::default();
    for rail in rails {
        rail.assemble_into(&mut asm);
        assemble_boundary(&mut asm, &spec.boundary, rail);
    }
    for d in ties {
        let (support, rail) = (&spec.support.ties()[d.tie], &rails[d.rail]);
        assemble_tie(&mut asm, support, d);
        assemble_pad(&mut asm, rail, support, d);
        assemble_fastener(&mut asm, rail, support, d);
    }
    assemble_torsion(&mut asm, spec, ties);
    asm.finish(dof)
}

/// The beam ties' torsion between their halves' pitches: `k_t` between
/// the two of a whole tie, `2 k_t` holding an antisymmetric half's, none
/// in a symmetric half (module doc of [`crate::model::tie`]).
fn assemble_torsion(asm: &mut Assembler, spec: &TrackSpec, ties: &[TieDofs]) {
    if spec.rails == Rails::Independent {
        // a symmetric half has none: not integrated for each of its ties
        return;
    }
    let rails = spec.rails.count();
    for supports in ties.chunks(rails) {
        let TieBody::Beam(tb) = &spec.support.ties()[supports[0].tie].tie else {
            continue;
        };
        let k_t = tb.torsional_stiffness();
        match (spec.rails, supports) {
            (Rails::Coupled, [left, right]) => {
                if let (Some(l), Some(r)) = (left.pitch, right.pitch) {
                    asm.add_coupling(Target::Stiffness, &[Some(l), Some(r)], &[1.0, -1.0], k_t);
                }
            }
            (Rails::Antisymmetric, [half]) => {
                if let Some(p) = half.pitch {
                    asm.add_diagonal(Target::Stiffness, p, 2.0 * k_t);
                }
            }
            _ => {}
        }
    }
}

fn support_blocks(spec: &TrackSpec, rails: &[BeamMesh], ties: &[TieDofs]) -> Vec<SupportBlocks> {
    ties.iter()
        .map(|d| {
            let (s, rail) = (&spec.support.ties()[d.tie], &rails[d.rail]);
            let mut pad = Assembler::default();
            assemble_pad(&mut pad, rail, s, d);
            let ballast = matches!(s.tie, TieBody::Rigid { .. }).then(|| {
                let mut b = Assembler::default();
                assemble_rigid_ballast(&mut b, s, d);
                Block::of(&b)
            });
            SupportBlocks {
                pad: Block::of(&pad),
                ballast,
            }
        })
        .collect()
}

/// Each pad's compression as weights on freedoms: the relative displacement
/// of [`pad_weights`] averaged over [`for_pad_points`], negated.
fn pad_compressions(spec: &TrackSpec, rails: &[BeamMesh], ties: &[TieDofs]) -> Vec<Vec<(usize, f64)>> {
    ties.iter()
        .map(|d| {
            let (s, rail) = (&spec.support.ties()[d.tie], &rails[d.rail]);
            let mut weights: Vec<(usize, f64)> = Vec::new();
            for_pad_points(rail, s, |e, xi, share| {
                let links = coupling_links(rail, e, d);
                for (l, w) in links.iter().zip(pad_weights(rail, e, xi, s.x)) {
                    let Some(g) = *l else { continue };
                    match weights.iter_mut().find(|(h, _)| *h == g) {
                        Some((_, total)) => *total -= share * w,
                        None => weights.push((g, -share * w)),
                    }
                }
            });
            weights
        })
        .collect()
}

fn assemble_boundary(asm: &mut Assembler, b: &Boundary, rail: &BeamMesh) {
    for node in [0, rail.nodes.len() - 1] {
        let l = rail.links[node];
        if let Some(u) = l[dof::U] {
            asm.add_diagonal(Target::Stiffness, u, b.vertical_stiffness);
        }
        if let Some(phi) = l[dof::PHI] {
            asm.add_diagonal(Target::Stiffness, phi, b.rotational_stiffness);
        }
    }
}

/// Consistent gravity load of rail (with any added track mass) and ties,
/// and the preload of the boundary springs: they stand for the track beyond
/// the ends, which sags under its own weight, so they are neutral at that
/// far-field deflection ([`far_field_deflection`]) rather than at zero.
fn gravity_load(spec: &TrackSpec, rails: &[BeamMesh], ties: &[TieDofs], dof: usize) -> Vec<f64> {
    let mut g = vec![0.0; dof];
    let rail_weight = -(spec.rail.section.mass_per_length() + spec.support.added_mass_per_length()) * GRAVITY;
    let supports = spec.support.ties();
    for rail in rails {
        rail.add_distributed_load(&mut g, |_| rail_weight);
        let ends = [0, rail.nodes.len() - 1];
        for (end, tie) in ends.into_iter().zip([supports.first(), supports.last()]) {
            if let Some(u) = rail.links[end][dof::U] {
                g[u] += spec.boundary.vertical_stiffness * far_field_deflection(spec, tie);
            }
        }
    }
    for d in ties {
        add_tie_gravity(&mut g, &supports[d.tie], d);
    }
    g
}

/// Static deflection under gravity of the rail far from any load: for
/// discrete supports like `tie`, the pad carries a span of rail and the
/// ballast that and the tie, `-(W_r / K_p + (W_r + W_t) / K_b)`; on a
/// continuous foundation, `-m g / k_f`.
pub fn far_field_deflection(spec: &TrackSpec, tie: Option<&TieSupport>) -> f64 {
    let rail_mass = spec.rail.section.mass_per_length() + spec.support.added_mass_per_length();
    match (&spec.support, tie) {
        (Support::Continuous { stiffness, .. }, _) => -rail_mass * GRAVITY / stiffness,
        (Support::Discrete { ties, .. }, Some(t)) if ties.len() >= 2 => {
            let spacing = (ties[ties.len() - 1].x - ties[0].x) / (ties.len() - 1) as f64;
            let w_rail = rail_mass * GRAVITY * spacing;
            let w_tie = match &t.tie {
                TieBody::Rigid { mass, .. } => mass * GRAVITY,
                TieBody::Beam(b) => b.mass() / 2.0 * GRAVITY,
            };
            let pad = if t.pad.stiffness > 0.0 {
                w_rail / t.pad.stiffness
            } else {
                0.0
            };
            -(pad + (w_rail + w_tie) / t.ballast.stiffness)
        }
        _ => 0.0,
    }
}

fn offset_load(spec: &TrackSpec, ties: &[TieDofs], dof: usize) -> Vec<f64> {
    let mut f = vec![0.0; dof];
    for d in ties {
        add_offset_load(&mut f, &spec.support.ties()[d.tie], d);
    }
    f
}

fn has_pitch(s: &TieSupport) -> bool {
    matches!(s.pad.model, PadModel::Distributed { .. })
        || s.fastener.is_some_and(|f| f.rotational_stiffness > 0.0)
}

/// The supports of tie `tie` over `span`: a rigid half tie under each
/// rail; a half-tie beam (symmetric or antisymmetric at the centre, free at
/// its end) under one rail, or one whole-tie beam (free at both ends) under
/// two, full or reduced as `model` says; each support with its pitch if
/// modelled.
fn number_tie(
    tie: usize,
    s: &TieSupport,
    span: TieSpan,
    model: TieModel,
    counter: &mut DofCounter,
) -> Vec<TieDofs> {
    let rails = span.seats();
    let support = |rail: usize, seat: usize, body: TieFreedoms| TieDofs {
        tie,
        rail,
        x: s.x,
        seat,
        pitch: None,
        body,
    };
    let mut supports: Vec<TieDofs> = match (&s.tie, model) {
        (TieBody::Rigid { .. }, _) => (0..rails)
            .map(|rail| support(rail, counter.next_dof(), TieFreedoms::Rigid))
            .collect(),
        (TieBody::Beam(tb), TieModel::Full) => number_full_beam(tb, ballast_per_length(s, tb), span, counter)
            .into_iter()
            .enumerate()
            .map(|(rail, (seat, body))| support(rail, seat, body))
            .collect(),
        (TieBody::Beam(tb), TieModel::Reduced) => {
            let reduced = tb
                .reduced(span)
                .expect("a bare tie with its seats held is positive definite (its site was checked)");
            let dofs = number_reduced(reduced.seats, reduced.dof(), counter);
            (0..rails)
                .map(|rail| {
                    let body = TieFreedoms::Reduced {
                        tie: reduced.clone(),
                        half: rail,
                        dofs: dofs.clone(),
                    };
                    support(rail, dofs[rail], body)
                })
                .collect()
        }
    };
    if has_pitch(s) {
        for d in &mut supports {
            d.pitch = Some(counter.next_dof());
        }
    }
    supports
}

/// Global numbers of a reduced tie's freedoms, in the tie's order (the
/// seats, then the modes), handed out modes first: the modes couple only
/// to the seats, so numbered before them they are eliminated by the
/// factorisation apart from the rail, and the chain of rows each solve
/// runs along (rail node, seat, next rail node) does not pass through them.
fn number_reduced(seats: usize, dof: usize, counter: &mut DofCounter) -> Vec<usize> {
    let modes: Vec<usize> = (seats..dof).map(|_| counter.next_dof()).collect();
    let seats = (0..seats).map(|_| counter.next_dof());
    seats.chain(modes).collect()
}

/// The full beam of a tie's `span` on its ballast `(k_f, c_f)` per length,
/// numbered: each support's seat freedom and body.
fn number_full_beam(
    tb: &TieBeam,
    (k_f, c_f): (f64, f64),
    span: TieSpan,
    counter: &mut DofCounter,
) -> Vec<(usize, TieFreedoms)> {
    let tie = tb.numbered_mesh(span, k_f, c_f, counter);
    tie.seats
        .into_iter()
        .zip(tie.halves)
        .map(|(seat, elements)| {
            let mesh = tie.mesh.clone();
            (seat, TieFreedoms::Beam { mesh, elements })
        })
        .collect()
}

/// The ballast under a beam tie as a foundation along it, per length:
/// `k_f = K_b / (L / 2)` and `c_f = C_b / (L / 2)`.
fn ballast_per_length(s: &TieSupport, tb: &TieBeam) -> (f64, f64) {
    let half = tb.length / 2.0;
    (s.ballast.stiffness / half, s.ballast.damping / half)
}

/// Tie inertia and ballast: rigid bounce and pitch, or the beam (full or
/// reduced) on its ballast foundation plus rigid pitch.
fn assemble_tie(asm: &mut Assembler, s: &TieSupport, d: &TieDofs) {
    let pitch_inertia = match (&s.tie, &d.body) {
        (TieBody::Rigid { mass, pitch_inertia }, _) => {
            asm.add_diagonal(Target::Mass, d.seat, *mass);
            assemble_rigid_ballast(asm, s, d);
            *pitch_inertia
        }
        (TieBody::Beam(tb), body) => {
            match body {
                TieFreedoms::Beam { mesh, elements } => mesh.assemble_elements_into(asm, elements.clone()),
                TieFreedoms::Reduced { tie, half, dofs } => {
                    let (k_f, c_f) = ballast_per_length(s, tb);
                    let (h, n) = (&tie.halves[*half], dofs.len());
                    let links: Vec<Link> = dofs.iter().map(|&g| Some(g)).collect();
                    asm.add_block(Target::Mass, &links, |i, j| h.mass[i * n + j]);
                    asm.add_block(Target::Stiffness, &links, |i, j| {
                        h.stiffness[i * n + j] + k_f * h.foundation[i * n + j]
                    });
                    asm.add_block(Target::Damping, &links, |i, j| c_f * h.foundation[i * n + j]);
                }
                TieFreedoms::Rigid => unreachable!("beam ties are numbered with a beam's freedoms"),
            }
            if let Some(p) = d.pitch {
                add_ballast_pitch(asm, s, p);
            }
            tb.half_pitch_inertia()
        }
    };
    if let Some(p) = d.pitch {
        asm.add_diagonal(Target::Mass, p, pitch_inertia);
    }
}

/// Ballast under a rigid tie: bounce and pitch terms of eq 2.33.
fn assemble_rigid_ballast(asm: &mut Assembler, s: &TieSupport, d: &TieDofs) {
    asm.add_diagonal(Target::Stiffness, d.seat, s.ballast.stiffness);
    asm.add_diagonal(Target::Damping, d.seat, s.ballast.damping);
    if let Some(p) = d.pitch {
        add_ballast_pitch(asm, s, p);
    }
}

/// `K_btheta = K_b L_s^2 / 12`, and the same for damping (eq 2.33).
fn add_ballast_pitch(asm: &mut Assembler, s: &TieSupport, pitch: usize) {
    let l2 = s.ballast.bottom_width.powi(2) / 12.0;
    asm.add_diagonal(Target::Stiffness, pitch, s.ballast.stiffness * l2);
    asm.add_diagonal(Target::Damping, pitch, s.ballast.damping * l2);
}

/// Local freedoms of a rail-to-tie coupling: the rail element's eight, then
/// the tie's seat and pitch.
fn coupling_links(rail: &BeamMesh, e: usize, d: &TieDofs) -> [Link; 10] {
    let mut l = [None; 10];
    l[..8].copy_from_slice(&rail.element_links(e));
    l[8] = Some(d.seat);
    l[9] = d.pitch;
    l
}

/// Relative displacement `u_r(x) - U_T - (x - x_c) theta` as weights on the
/// coupling's ten local freedoms, at `xi` in rail element `e`.
fn pad_weights(rail: &BeamMesh, e: usize, xi: f64, x_c: f64) -> [f64; 10] {
    let h = rail.element_length(e);
    let alpha = beam::shape_functions(xi, h).alpha;
    let x = rail.nodes[e] + (xi + 1.0) * h / 2.0;
    let mut w = [0.0; 10];
    w[..8].copy_from_slice(&alpha);
    w[8] = -1.0;
    w[9] = -(x - x_c);
    w
}

/// Visit the pad's integration points: `(rail element, xi, share)` with
/// shares summing to 1 (one point for a point pad; 4-point Gauss over the
/// part of a distributed pad in each element, exact for eqs 2.30-2.32).
fn for_pad_points(rail: &BeamMesh, s: &TieSupport, mut visit: impl FnMut(usize, f64, f64)) {
    match s.pad.model {
        PadModel::Point => {
            let (e, xi) = rail.locate(s.x).expect("ties lie on the rail");
            visit(e, xi, 1.0);
        }
        PadModel::Distributed { length } => {
            let (a, b) = (s.x - length / 2.0, s.x + length / 2.0);
            // the elements the pad overlaps: from the one ending past `a`
            // to the one starting before `b`
            let first = rail.nodes[1..].partition_point(|&x| x <= a);
            for e in first..rail.elements.len() {
                if rail.nodes[e] >= b {
                    break;
                }
                let (x0, x1) = (rail.nodes[e].max(a), rail.nodes[e + 1].min(b));
                if x1 <= x0 {
                    continue;
                }
                let h = rail.element_length(e);
                let to_xi = |x: f64| (2.0 * (x - rail.nodes[e]) - h) / h;
                let (xi0, xi1) = (to_xi(x0), to_xi(x1));
                for &(g, wg) in &GAUSS_4 {
                    visit(
                        e,
                        xi0 + (g + 1.0) * (xi1 - xi0) / 2.0,
                        wg * (x1 - x0) / 2.0 / length,
                    );
                }
            }
        }
    }
}

/// Pad stiffness and damping, point or distributed (eqs 2.24-2.32).
fn assemble_pad(asm: &mut Assembler, rail: &BeamMesh, s: &TieSupport, d: &TieDofs) {
    for_pad_points(rail, s, |e, xi, share| {
        let links = coupling_links(rail, e, d);
        let w = pad_weights(rail, e, xi, s.x);
        asm.add_coupling(Target::Stiffness, &links, &w, s.pad.stiffness * share);
        asm.add_coupling(Target::Damping, &links, &w, s.pad.damping * share);
    });
}

/// Fastener springs between the rail at the tie centre and the tie.
fn assemble_fastener(asm: &mut Assembler, rail: &BeamMesh, s: &TieSupport, d: &TieDofs) {
    let Some(f) = s.fastener else { return };
    let (e, xi) = rail.locate(s.x).expect("ties lie on the rail");
    let links = coupling_links(rail, e, d);
    let w = pad_weights(rail, e, xi, s.x);
    asm.add_coupling(Target::Stiffness, &links, &w, f.vertical_stiffness);
    if d.pitch.is_some() {
        let mut r = [0.0; 10];
        r[..8].copy_from_slice(&beam::shape_functions(xi, rail.element_length(e)).beta);
        r[9] = -1.0;
        asm.add_coupling(Target::Stiffness, &links, &r, f.rotational_stiffness);
    }
}

fn add_tie_gravity(g: &mut [f64], s: &TieSupport, d: &TieDofs) {
    match (&s.tie, &d.body) {
        (TieBody::Rigid { mass, .. }, _) => g[d.seat] -= mass * GRAVITY,
        (TieBody::Beam(_), TieFreedoms::Beam { mesh, elements }) => {
            mesh.add_distributed_load_over(g, elements.clone(), |e| {
                -mesh.elements[e].section.mass_per_length() * GRAVITY
            })
        }
        (TieBody::Beam(_), TieFreedoms::Reduced { tie, half, dofs }) => {
            for (&i, m) in dofs.iter().zip(&tie.halves[*half].mass_load) {
                g[i] -= m * GRAVITY;
            }
        }
        (TieBody::Beam(_), TieFreedoms::Rigid) => {
            unreachable!("beam ties are numbered with a beam's freedoms")
        }
    }
}

fn add_offset_load(f: &mut [f64], s: &TieSupport, d: &TieDofs) {
    if s.height_offset == 0.0 {
        return;
    }
    match (&s.tie, &d.body) {
        (TieBody::Beam(tb), TieFreedoms::Beam { mesh, elements }) => {
            let q = ballast_per_length(s, tb).0 * s.height_offset;
            mesh.add_distributed_load_over(f, elements.clone(), |_| q);
        }
        (TieBody::Beam(tb), TieFreedoms::Reduced { tie, half, dofs }) => {
            let q = ballast_per_length(s, tb).0 * s.height_offset;
            for (&i, w) in dofs.iter().zip(&tie.halves[*half].unit_load) {
                f[i] += q * w;
            }
        }
        _ => f[d.seat] += s.ballast.stiffness * s.height_offset,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rail() -> RailSpec {
        RailSpec {
            section: beam::TABLE_4_1_RAIL,
            theory: BeamTheory::Timoshenko,
            axial_force: 0.0,
        }
    }

    /// A three-tie track with distributed pads and rigid ties.
    fn three_ties(pad_length: f64, per_span: usize) -> Track {
        let tie = |x: f64| TieSupport {
            x,
            pad: Pad {
                model: PadModel::Distributed { length: pad_length },
                stiffness: 2.8e8,
                damping: 3.0e4,
            },
            fastener: None,
            tie: TieBody::Rigid {
                mass: 143.0,
                pitch_inertia: 1.2,
            },
            ballast: Ballast {
                stiffness: 4.66e7,
                damping: 4.0e4,
                bottom_width: 0.3,
            },
            height_offset: 0.0,
            span_elements: None,
        };
        Track::build(TrackSpec {
            rail: rail(),
            support: Support::Discrete {
                ties: vec![tie(0.0), tie(0.6), tie(1.2)],
                overhang: 0.3,
                elements_per_span: per_span,
            },
            boundary: Boundary::default(),
            rails: Rails::Independent,
            tie_model: TieModel::Reduced,
        })
    }

    fn energy(m: &faer::sparse::SparseColMat<usize, f64>, v: &[f64]) -> f64 {
        let d = m.to_dense();
        (0..v.len())
            .flat_map(|i| (0..v.len()).map(move |j| (i, j)))
            .map(|(i, j)| v[i] * d[(i, j)] * v[j])
            .sum()
    }

    /// A rigid translation of the rail alone: u = 1 at every rail node.
    fn rail_translation(t: &Track) -> Vec<f64> {
        let mut v = vec![0.0; t.dof()];
        for l in &t.rails[0].links {
            v[l[dof::U].unwrap()] = 1.0;
        }
        v
    }

    #[test]
    fn distributed_pads_carry_their_total_stiffness_and_damping() {
        // eq 2.30 over the pad: sum of k_ij for a rigid rail translation = K_p,
        // whatever the mesh (the pad edges here fall inside elements).
        for per_span in [2, 3, 5] {
            let t = three_ties(0.16, per_span);
            let v = rail_translation(&t);
            let k = energy(&t.matrices.stiffness, &v);
            let c = energy(&t.matrices.damping, &v);
            assert!((k - 3.0 * 2.8e8).abs() < 1e-6 * k, "{per_span}: {k}");
            assert!((c - 3.0 * 3.0e4).abs() < 1e-6 * c, "{per_span}: {c}");
        }
    }

    #[test]
    fn tie_pitch_stiffness_is_pad_plus_ballast_eqs_2_32_2_33() {
        let t = three_ties(0.16, 4);
        let mut v = vec![0.0; t.dof()];
        v[t.ties[1].pitch.unwrap()] = 1.0;
        let k = energy(&t.matrices.stiffness, &v);
        let expected = 2.8e8 * 0.16f64.powi(2) / 12.0 + 4.66e7 * 0.3f64.powi(2) / 12.0;
        assert!((k - expected).abs() < 1e-9 * expected, "{k} vs {expected}");
    }

    #[test]
    fn freedoms_are_numbered_along_the_track() {
        // each tie's freedoms follow the rail node at its centre, so every
        // coupling stays within a narrow band
        let t = three_ties(0.16, 4);
        let k = t.matrices.stiffness.to_dense();
        let band = (0..t.dof())
            .flat_map(|i| (0..t.dof()).map(move |j| (i, j)))
            .filter(|&(i, j)| k[(i, j)] != 0.0)
            .map(|(i, j)| i.abs_diff(j))
            .max()
            .unwrap();
        assert!(band <= 12, "half-bandwidth {band}");
    }
}

/// End damping a moving window gets when its site specifies none: Table
/// 6.1's extra viscous damping on the end elements (N s/m^2).
pub const WINDOW_END_DAMPING: f64 = 20.0e3;

/// Stiffness-proportional damping `beta_R` of a moving window's end zones
/// (s): the damping ratio `beta_R omega / 2` is 0.5 at 1 kHz and grows
/// with frequency. Each cut and merge changes the system at the window's
/// end; where the end lies in an instrumented crib's fine mesh (32
/// elements a span), that excites the rail's shear modes of 16 kHz and up,
/// which the average-acceleration rule keeps undamped and, at a step of
/// 5e-5 s, maps near 8 kHz. They rang on through the rail to the circuits
/// and set the end pads chattering: a burst of up to 4% of a circuit's
/// full scale each time a window's end left a crib, 8 m behind the last
/// wheel. The thesis's end damping (viscous, section 2.4.2) absorbs the
/// track's waves but not these. The end zone (the overhang and half the
/// first span) lies more than 8 decay lengths from the nearest wheel in a
/// window of the default margin, artificial already; damping it harder
/// brings a window's results closer to a longer window's
/// (`tests/segmented.rs`, `tests/convergence.rs`, `tests/interaction.rs`).
pub const WINDOW_END_STIFFNESS_DAMPING: f64 = 1.6e-4;

/// The ties a [`Line`] lays beyond its site's ends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Approach {
    /// The site's first and last tie repeated, as they are.
    #[default]
    AsSite,
    /// Those ties, but a beam tie as the rigid body of its half tie's mass
    /// and pitch inertia (the thesis's rigid-tie model, sections 2.3.3 and
    /// 6.5): the approach track then costs 2 freedoms a tie instead of a
    /// reduced beam's 12 (a full beam's 98), and the site keeps its beam ties.
    Rigid,
}

impl Approach {
    /// The names of the approaches in files and on the command line.
    pub const NAMES: [&str; 2] = ["as-site", "rigid"];

    /// The approach of a name in [`Self::NAMES`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "as-site" => Some(Approach::AsSite),
            "rigid" => Some(Approach::Rigid),
            _ => None,
        }
    }

    /// Its name in [`Self::NAMES`].
    pub fn name(self) -> &'static str {
        match self {
            Approach::AsSite => "as-site",
            Approach::Rigid => "rigid",
        }
    }
}

/// A track as long as a run needs (section 2.4.2): the site's ties where it
/// has them, and beyond its ends its first and last tie repeated at the end
/// spacings (as [`Approach`] says), so that features of the site stand at
/// fixed places while a window of ties moves along.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub site: TrackSpec,
    pub approach: Approach,
    /// The rigid ties that stand for the site's first and last beam ties
    /// on rigid approaches (their integrals taken once).
    rigid_ends: [Option<TieBody>; 2],
}

impl Line {
    /// The line of a discretely supported site.
    pub fn new(site: TrackSpec) -> Option<Self> {
        (site.support.ties().len() >= 2).then_some(Self {
            site,
            approach: Approach::AsSite,
            rigid_ends: [None, None],
        })
    }

    /// The line with approach ties of model `approach`.
    pub fn with_approach(self, approach: Approach) -> Self {
        let ties = self.site.support.ties();
        let rigid = |t: &TieSupport| match (&t.tie, approach) {
            (TieBody::Beam(b), Approach::Rigid) => Some(TieBody::Rigid {
                mass: b.mass() / 2.0,
                pitch_inertia: b.half_pitch_inertia(),
            }),
            _ => None,
        };
        let rigid_ends = [rigid(&ties[0]), rigid(&ties[ties.len() - 1])];
        Self {
            approach,
            rigid_ends,
            ..self
        }
    }

    /// Tie `i` of the line (0 is the site's first), at its position.
    pub fn tie(&self, i: i64) -> TieSupport {
        let ties = self.site.support.ties();
        let n = ties.len() as i64;
        if (0..n).contains(&i) {
            return ties[i as usize].clone();
        }
        let (template, anchor, spacing, steps, end) = if i < 0 {
            (&ties[0], ties[0].x, ties[1].x - ties[0].x, i, 0)
        } else {
            let last = &ties[n as usize - 1];
            (last, last.x, last.x - ties[n as usize - 2].x, i - (n - 1), 1)
        };
        let tie = self.rigid_ends[end]
            .clone()
            .unwrap_or_else(|| template.tie.clone());
        TieSupport {
            x: anchor + steps as f64 * spacing,
            span_elements: None,
            tie,
            ..template.clone()
        }
    }

    /// The window of `count` ties from tie `first`, with the site's rail,
    /// mesh and boundary springs, and end damping to absorb the waves that
    /// reach the window's ends and the disturbance of each cut and merge
    /// (section 2.4.2): the site's, or if it has none Table 6.1's
    /// [`WINDOW_END_DAMPING`] over one span at each end.
    pub fn window(&self, first: i64, count: usize) -> TrackSpec {
        let Support::Discrete {
            overhang,
            elements_per_span,
            ..
        } = &self.site.support
        else {
            unreachable!("a line is discretely supported")
        };
        TrackSpec {
            rail: self.site.rail.clone(),
            support: Support::Discrete {
                ties: (0..count as i64).map(|k| self.tie(first + k)).collect(),
                overhang: *overhang,
                elements_per_span: *elements_per_span,
            },
            boundary: self.window_boundary(),
            rails: self.site.rails,
            tie_model: self.site.tie_model,
        }
    }

    /// The site's boundary, completed for a window: end damping (the site's,
    /// or [`WINDOW_END_DAMPING`] over one span, and
    /// [`WINDOW_END_STIFFNESS_DAMPING`] on the zone's rail), and boundary springs (the
    /// site's, or those of the semi-infinite Euler beam on the equivalent
    /// foundation that the cut-off track is, `K_v = 4 E I beta^3` and
    /// `K_r = 2 E I beta`, `beta = (k_f / 4 E I)^(1/4)`, `k_f = K_s / L_t` by
    /// eqs 3.11-3.12; the thesis's Fig 3.9 values, 33.4 MN/m and
    /// 11.69 MN m/rad, are exactly these for its 40 MN/m^2 foundation).
    fn window_boundary(&self) -> Boundary {
        let mut b = self.site.boundary;
        let ties = self.site.support.ties();
        if b.end_damping == 0.0 {
            b.end_damping = WINDOW_END_DAMPING;
            b.end_damping_length = ties[1].x - ties[0].x;
        }
        b.end_stiffness_damping = WINDOW_END_STIFFNESS_DAMPING;
        if b.vertical_stiffness == 0.0 && b.rotational_stiffness == 0.0 {
            let (ei, beta) = (self.site.rail.section.bending_rigidity(), self.beta());
            b.vertical_stiffness = 4.0 * ei * beta.powi(3);
            b.rotational_stiffness = 2.0 * ei * beta;
        }
        b
    }

    /// The rail's wavenumber on the equivalent foundation of the site's
    /// first tie (1/m): `beta = (k_f / 4 E I)^(1/4)`, `k_f = K_s / L_t`,
    /// `K_s` the pad and ballast in series (eqs 3.11-3.12).
    fn beta(&self) -> f64 {
        let ties = self.site.support.ties();
        let t = &ties[0];
        let (kp, kb) = (t.pad.stiffness, t.ballast.stiffness);
        let k_s = kp * kb / (kp + kb); // eq 3.12
        let k_f = k_s / (ties[1].x - ties[0].x); // eq 3.11
        (k_f / (4.0 * self.site.rail.section.bending_rigidity())).powf(0.25)
    }

    /// The decay length `1 / beta` of the rail's static deflection (m),
    /// the unit a window's margin beyond its wheels is measured in: about
    /// 0.88 m on the CP site, 0.74 m on the Table 6.1 track.
    pub fn decay_length(&self) -> f64 {
        1.0 / self.beta()
    }

    /// Index of the line's tie nearest `x`.
    pub fn tie_near(&self, x: f64) -> i64 {
        let ties = self.site.support.ties();
        let (x0, s0) = (ties[0].x, ties[1].x - ties[0].x);
        let n = ties.len();
        let (xl, sl) = (ties[n - 1].x, ties[n - 1].x - ties[n - 2].x);
        if x < x0 {
            ((x - x0) / s0).round() as i64
        } else if x > xl {
            (n - 1) as i64 + ((x - xl) / sl).round() as i64
        } else {
            ties.iter()
                .enumerate()
                .min_by(|a, b| (a.1.x - x).abs().total_cmp(&(b.1.x - x).abs()))
                .map_or(0, |(i, _)| i as i64)
        }
    }
}

/// What a global freedom of a track window is, so that a state can be
/// carried from one window to the next: a rail freedom at a node position
/// (nanometres) or a freedom of a tie of the line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DofKey {
    Rail { rail: usize, x_nm: i64, local: usize },
    Tie { tie: i64, local: usize },
}

impl Track {
    /// The key of every freedom, for a window whose first tie is line tie
    /// `first`.
    pub fn dof_keys(&self, first: i64) -> Vec<Option<DofKey>> {
        let mut keys = vec![None; self.dof()];
        let mut set = |g: usize, k: DofKey| {
            if keys[g].is_none() {
                keys[g] = Some(k);
            }
        };
        for (rail, mesh) in self.rails.iter().enumerate() {
            for (node, links) in mesh.links.iter().enumerate() {
                let x_nm = (mesh.nodes[node] * 1e9).round() as i64;
                for (local, l) in links.iter().enumerate() {
                    if let Some(g) = l {
                        set(*g, DofKey::Rail { rail, x_nm, local });
                    }
                }
            }
        }
        for d in &self.ties {
            let tie = first + d.tie as i64;
            set(
                d.seat,
                DofKey::Tie {
                    tie,
                    local: 2 * d.rail,
                },
            );
            if let Some(p) = d.pitch {
                set(
                    p,
                    DofKey::Tie {
                        tie,
                        local: 2 * d.rail + 1,
                    },
                );
            }
            match &d.body {
                TieFreedoms::Rigid => {}
                TieFreedoms::Beam { mesh, .. } => {
                    for (j, links) in mesh.links.iter().enumerate() {
                        for (k, l) in links.iter().enumerate() {
                            if let Some(g) = l {
                                set(
                                    *g,
                                    DofKey::Tie {
                                        tie,
                                        local: 4 + 4 * j + k,
                                    },
                                );
                            }
                        }
                    }
                }
                TieFreedoms::Reduced { dofs, .. } => {
                    for (k, &g) in dofs.iter().enumerate() {
                        set(g, DofKey::Tie { tie, local: 4 + k });
                    }
                }
            }
        }
        keys
    }
}
