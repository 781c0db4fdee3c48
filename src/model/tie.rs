//! Ties (sleepers): a rigid body, or a non-uniform beam (Dong 1994,
//! sections 2.3.2 and 3.2).
//!
//! A rigid tie has bounce `U_T` and pitch `theta` (rotation about the axis
//! across the track) with mass `M_t` and pitch inertia `J_t`.
//!
//! A beam tie is a non-uniform Timoshenko (or, by the Euler switch, Euler)
//! beam along its own length, across the track. In the single-rail track
//! model the track is symmetric about its centre line (section 2.7), so half
//! the tie is modelled, from the centre (a plane of symmetry: `phi = 0`,
//! `u' = 0`) to the free end (eq 3.1), with the rail seat at a node. The
//! ballast under it is an elastic foundation along the tie
//! (`k_f = K_b / (L/2)`), and its pitch is a rigid rotation with the pitch
//! inertia of the half tie, on the rotational ballast stiffness of eq 2.33.
//! A track with both rails ([`TieSpan::Whole`]) has the whole tie, free at
//! both ends; its antisymmetric half ([`TieSpan::AntisymmetricHalf`]: the
//! other rail's load the negative of this one's) the half tie with
//! `u = 0` and `phi' = 0` (no moment) at the centre. The symmetric and the
//! antisymmetric half together make up the whole tie exactly.
//!
//! The two halves' pitches twist the tie between its rail seats: Saint-Venant
//! torsion, `1 / k_t = int_{-s}^{s} dy / (G J(y))` over the seats `+-s`
//! ([`TieBeam::torsional_stiffness`]), `J = a b^3 (1/3 - 0.21 (b/a) (1 -
//! b^4 / (12 a^4)))` of the rectangle `a x b` (`a >= b`) of the section's
//! mean width and height (Roark, Table 10.7, case 4: within 4% of the series
//! solution). The symmetric half does not twist; the antisymmetric half's
//! pitch is held by `2 k_t` (the energy `k_t (2 theta)^2 / 2` shared by
//! two halves).
//!
//! Sections are constant along a beam (`Uniform`) or interpolated linearly
//! between stations of a trapezoidal cross-section (`Trapezoid`: height,
//! bottom and top width), the shape of a prestressed concrete tie that is
//! thinner at the centre than at the rail seats (Fig 3.4).

use crate::model::assembly::{BeamMesh, DofCounter, EndCondition};
use crate::model::beam::{BeamTheory, ElementProperties, Section, dof};
use crate::model::modal::ModalError;
use crate::model::reduced_tie::ReducedTie;
use std::sync::{Arc, Mutex};

/// A station of a trapezoidal tie profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Station {
    /// Distance from the tie centre (m).
    pub from_centre: f64,
    /// Section depth (m).
    pub height: f64,
    /// Width of the tie bottom, along the rail (m).
    pub bottom_width: f64,
    /// Width of the tie top (m).
    pub top_width: f64,
}

impl Station {
    /// Area of the trapezoid.
    pub fn area(&self) -> f64 {
        self.height * (self.bottom_width + self.top_width) / 2.0
    }

    /// Second moment of the trapezoid about its horizontal centroidal axis:
    /// `h^3 (a^2 + 4ab + b^2) / (36 (a + b))`.
    pub fn second_moment(&self) -> f64 {
        let (a, b, h) = (self.bottom_width, self.top_width, self.height);
        h.powi(3) * (a * a + 4.0 * a * b + b * b) / (36.0 * (a + b))
    }

    /// Pitch inertia per unit length about the centroid, for density `rho`:
    /// `rho A (w^2 + h^2) / 12`, `w` the mean width (a rectangle's formula on
    /// the mean width).
    pub fn pitch_inertia_per_length(&self, density: f64) -> f64 {
        let w = (self.bottom_width + self.top_width) / 2.0;
        density * self.area() * (w * w + self.height * self.height) / 12.0
    }

    /// Saint-Venant torsion constant of the rectangle of the mean width
    /// and the height (m^4), Roark's approximation (module doc).
    pub fn torsion_constant(&self) -> f64 {
        let w = (self.bottom_width + self.top_width) / 2.0;
        rectangle_torsion_constant(w, self.height)
    }

    fn lerp(a: &Station, b: &Station, y: f64) -> Station {
        let t = (y - a.from_centre) / (b.from_centre - a.from_centre);
        let mix = |p: f64, q: f64| p + t * (q - p);
        Station {
            from_centre: y,
            height: mix(a.height, b.height),
            bottom_width: mix(a.bottom_width, b.bottom_width),
            top_width: mix(a.top_width, b.top_width),
        }
    }
}

/// Saint-Venant torsion constant of a `w x h` rectangle (m^4):
/// `a b^3 (1/3 - 0.21 (b/a) (1 - b^4 / (12 a^4)))`, `a >= b` its sides.
fn rectangle_torsion_constant(w: f64, h: f64) -> f64 {
    let (a, b) = (w.max(h), w.min(h));
    let r = b / a;
    a * b.powi(3) * (1.0 / 3.0 - 0.21 * r * (1.0 - r.powi(4) / 12.0))
}

/// The part of a tie a track's support models (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TieSpan {
    /// The half under one rail of a track symmetric about its centre line:
    /// `phi = 0`, `u' = 0` at the tie centre.
    SymmetricHalf,
    /// The half under one rail of a track whose other rail is loaded by
    /// the negative mirror image: `u = 0`, `phi' = 0` at the centre.
    AntisymmetricHalf,
    /// The whole tie under both rails, free at both ends.
    Whole,
}

impl TieSpan {
    /// The rail seats it has: 1 or 2.
    pub fn seats(self) -> usize {
        match self {
            TieSpan::SymmetricHalf | TieSpan::AntisymmetricHalf => 1,
            TieSpan::Whole => 2,
        }
    }

    /// The condition at the tie centre of a half tie.
    fn centre(self) -> EndCondition {
        match self {
            TieSpan::AntisymmetricHalf => EndCondition::Antisymmetric,
            _ => EndCondition::Symmetric,
        }
    }
}

/// The cross-section of a tie along its length.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// Constant section.
    Uniform {
        area: f64,
        second_moment: f64,
        /// Width along the rail, for the pitch inertia (m).
        width: f64,
        /// Depth, for the pitch inertia (m).
        height: f64,
    },
    /// Stations from the centre (first at 0) to the end (last at L/2).
    Trapezoid(Vec<Station>),
}

/// Integrate `f` over `[a, b]` by the midpoint rule on `n` strips.
fn midpoint_rule(a: f64, b: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
    let dy = (b - a) / n as f64;
    (0..n).map(|i| f(a + (i as f64 + 0.5) * dy) * dy).sum()
}

/// Intervals a piece of a tie's profile is cut into by
/// [`TieBeam::integrate`].
const PIECE_CUTS: usize = 8;

/// A tie as a beam: material, length, profile, rail seat.
#[derive(Clone, Debug, PartialEq)]
pub struct TieBeam {
    pub length: f64,
    pub young: f64,
    pub shear_modulus: f64,
    pub shear_coefficient: f64,
    pub density: f64,
    pub theory: BeamTheory,
    pub profile: Profile,
    /// Distance of the rail seat (the rail centre line) from the tie centre.
    pub rail_seat_from_centre: f64,
    /// Elements over the whole length (the half tie gets half of them).
    pub elements: usize,
    /// The reduced tie keeps its fixed-seat modes below this (Hz).
    pub modes_below_hz: f64,
    /// Its reductions once built.
    pub reductions: Reductions,
}

/// The reductions of a tie beam ([`TieBeam::reduced`]), built on first use
/// and shared by every support of the tie type: per rail count (the half
/// tie, the whole), with the tie they were built from, so that a tie whose
/// fields have changed since (a theory switched, a cut-off moved) is
/// reduced anew rather than given a stale reduction.
#[derive(Default)]
pub struct Reductions(Mutex<Vec<Reduction>>);

/// One reduction: the span, the tie as it was, the result.
type Reduction = (TieSpan, Box<TieBeam>, Arc<ReducedTie>);

impl Reductions {
    fn built(&self) -> std::sync::MutexGuard<'_, Vec<Reduction>> {
        self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl Clone for Reductions {
    fn clone(&self) -> Self {
        Self(Mutex::new(self.built().clone()))
    }
}

impl PartialEq for Reductions {
    /// A cache: it never makes two ties differ.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for Reductions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let spans: Vec<TieSpan> = self.built().iter().map(|r| r.0).collect();
        write!(f, "Reductions {{ built for: {spans:?} }}")
    }
}

impl TieBeam {
    /// The Craig-Bampton reduction of the tie's `span` with its modes below
    /// [`Self::modes_below_hz`], built once ([`crate::model::reduced_tie`]).
    pub fn reduced(&self, span: TieSpan) -> Result<Arc<ReducedTie>, ModalError> {
        {
            let mut built = self.reductions.built();
            // the ties compare without their caches
            built.retain(|(r, tie, _)| *r != span || **tie == *self);
            if let Some((_, _, reduced)) = built.iter().find(|(r, _, _)| *r == span) {
                return Ok(reduced.clone());
            }
        }
        let reduced = Arc::new(ReducedTie::new(self, span, self.modes_below_hz)?);
        let snapshot = Box::new(self.without_reductions());
        self.reductions.built().push((span, snapshot, reduced.clone()));
        Ok(reduced)
    }

    /// The torsional stiffness between the two rail seats (N m/rad),
    /// `1 / int_{-s}^{s} dy / (G J(y))` (module doc), by the midpoint rule
    /// on 2000 strips: Roark's `J` swaps the rectangle's sides where the
    /// mean width passes the height, a kink inside a piece of the profile
    /// that [`Self::integrate`]'s rule is not exact across.
    pub fn torsional_stiffness(&self) -> f64 {
        let s = self.rail_seat_from_centre;
        let compliance = 2.0
            * midpoint_rule(0.0, s, 2000, |y| {
                1.0 / (self.shear_modulus * self.station(y).torsion_constant())
            });
        1.0 / compliance
    }

    /// The tie with an empty cache of reductions.
    fn without_reductions(&self) -> Self {
        Self {
            length: self.length,
            young: self.young,
            shear_modulus: self.shear_modulus,
            shear_coefficient: self.shear_coefficient,
            density: self.density,
            theory: self.theory,
            profile: self.profile.clone(),
            rail_seat_from_centre: self.rail_seat_from_centre,
            elements: self.elements,
            modes_below_hz: self.modes_below_hz,
            reductions: Reductions::default(),
        }
    }

    /// The station at distance `y` from the centre (|y| <= L/2).
    pub fn station(&self, y: f64) -> Station {
        let y = y.abs();
        match &self.profile {
            Profile::Uniform { width, height, .. } => Station {
                from_centre: y,
                height: *height,
                bottom_width: *width,
                top_width: *width,
            },
            Profile::Trapezoid(st) => {
                let k = st.partition_point(|s| s.from_centre <= y).clamp(1, st.len() - 1);
                Station::lerp(&st[k - 1], &st[k], y)
            }
        }
    }

    /// The beam section at distance `y` from the centre.
    pub fn section(&self, y: f64) -> Section {
        let (area, second_moment) = match &self.profile {
            Profile::Uniform {
                area, second_moment, ..
            } => (*area, *second_moment),
            Profile::Trapezoid(_) => {
                let s = self.station(y);
                (s.area(), s.second_moment())
            }
        };
        Section {
            young: self.young,
            shear_modulus: self.shear_modulus,
            shear_coefficient: self.shear_coefficient,
            area,
            second_moment,
            density: self.density,
        }
    }

    /// Integrate `f(y)` over `[a, b]` (`0 <= a <= b <= L/2`) piece by piece
    /// between the profile's stations, where the section's dimensions are
    /// linear in `y`: each piece in [`PIECE_CUTS`] intervals, each by the
    /// 3-point Gauss-Legendre rule, exact for a polynomial of up to the
    /// fifth degree. The mass per length (a trapezoid's area) is of the
    /// second degree in `y` within a piece and the pitch inertia of the
    /// fourth, so both are exact (test: 1e-9 of a million-strip midpoint
    /// rule). A window's build asks for each tie's, so they must be cheap:
    /// 24 values a piece, where a 2000-strip midpoint rule took a fifth of
    /// a window's build.
    fn integrate(&self, a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
        const NODES: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
        const WEIGHTS: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
        let stations: &[Station] = match &self.profile {
            Profile::Uniform { .. } => &[],
            Profile::Trapezoid(st) => st,
        };
        let breaks = stations.iter().map(|s| s.from_centre).filter(|&y| y > a && y < b);
        let ends: Vec<f64> = std::iter::once(a)
            .chain(breaks)
            .chain(std::iter::once(b))
            .collect();
        let mut total = 0.0;
        for piece in ends.windows(2) {
            let h = (piece[1] - piece[0]) / PIECE_CUTS as f64;
            for k in 0..PIECE_CUTS {
                let mid = piece[0] + (k as f64 + 0.5) * h;
                total += NODES
                    .iter()
                    .zip(WEIGHTS)
                    .map(|(t, w)| w * f(mid + t * h / 2.0))
                    .sum::<f64>()
                    * h
                    / 2.0;
            }
        }
        total
    }

    /// Mass of the whole tie (kg).
    pub fn mass(&self) -> f64 {
        let half = self.length / 2.0;
        2.0 * self.integrate(0.0, half, |y| self.section(y).mass_per_length())
    }

    /// Pitch inertia of the half tie under one rail (kg m^2).
    pub fn half_pitch_inertia(&self) -> f64 {
        self.integrate(0.0, self.length / 2.0, |y| {
            self.station(y).pitch_inertia_per_length(self.density)
        })
    }

    /// Node coordinates (from the centre) of a mesh over `[from, to]` with
    /// about `self.elements * (to - from) / length` elements and nodes at
    /// every breakpoint in `at`.
    fn nodes_between(&self, from: f64, to: f64, at: &[f64]) -> Vec<f64> {
        let mut breaks: Vec<f64> = std::iter::once(from)
            .chain(at.iter().copied().filter(|&p| p > from && p < to))
            .chain(std::iter::once(to))
            .collect();
        breaks.dedup();
        let target = self.length / self.elements as f64;
        let mut nodes = vec![from];
        for w in breaks.windows(2) {
            let n = ((w[1] - w[0]) / target).round().max(1.0) as usize;
            nodes.extend((1..=n).map(|i| w[0] + (w[1] - w[0]) * i as f64 / n as f64));
        }
        nodes
    }

    /// Element properties on the given nodes, each from the section at the
    /// element's midpoint, with foundation `k_f` and `c_f` per length.
    fn elements_on(&self, nodes: &[f64], k_f: f64, c_f: f64) -> Vec<ElementProperties> {
        nodes
            .windows(2)
            .map(|w| {
                let mut p = ElementProperties::bare(self.section((w[0] + w[1]) / 2.0), self.theory);
                p.foundation_stiffness = k_f;
                p.foundation_damping = c_f;
                p
            })
            .collect()
    }

    /// Nodes and elements of the whole tie, end to end (x from `-L/2`), on
    /// a uniform elastic foundation `k_f` (0 for free-free).
    pub fn full_mesh(&self, k_f: f64) -> (Vec<f64>, Vec<ElementProperties>) {
        let half = self.length / 2.0;
        let seat = self.rail_seat_from_centre;
        let nodes: Vec<f64> = self.nodes_between(-half, half, &[-seat, 0.0, seat]);
        let elements = self.elements_on(&nodes, k_f, 0.0);
        (nodes, elements)
    }

    /// Nodes and elements of the whole tie under both rails (y from `-L/2`
    /// to `L/2`), on the ballast foundation `k_f`, `c_f`: the half mesh of
    /// [`Self::half_mesh`] and its mirror image, so that the two models
    /// agree node for node.
    pub fn whole_mesh(&self, k_f: f64, c_f: f64) -> WholeTieMesh {
        let half = self.half_mesh(k_f, c_f);
        let centre_node = half.nodes.len() - 1;
        let nodes: Vec<f64> = half
            .nodes
            .iter()
            .rev()
            .map(|y| -y)
            .chain(half.nodes[1..].iter().copied())
            .collect();
        let elements = half
            .elements
            .iter()
            .rev()
            .chain(&half.elements)
            .copied()
            .collect();
        WholeTieMesh {
            nodes,
            elements,
            seat_nodes: [centre_node - half.seat_node, centre_node + half.seat_node],
            centre_node,
        }
    }

    /// The beam of `span` on the foundation `k_f`, `c_f` per length, its
    /// freedoms numbered from `counter`.
    pub fn numbered_mesh(&self, span: TieSpan, k_f: f64, c_f: f64, counter: &mut DofCounter) -> NumberedTie {
        let (mut mesh, seat_nodes, halves, ends) = if span.seats() == 1 {
            let half = self.half_mesh(k_f, c_f);
            let all = std::iter::once(0..half.elements.len()).collect();
            let mesh = BeamMesh::new(half.nodes, half.elements);
            (
                mesh,
                vec![half.seat_node],
                all,
                (span.centre(), EndCondition::Free),
            )
        } else {
            let whole = self.whole_mesh(k_f, c_f);
            let (c, n) = (whole.centre_node, whole.elements.len());
            let mesh = BeamMesh::new(whole.nodes, whole.elements);
            (
                mesh,
                whole.seat_nodes.to_vec(),
                vec![0..c, c..n],
                (EndCondition::Free, EndCondition::Free),
            )
        };
        mesh.number_all(counter, ends.0, ends.1);
        let seats = seat_nodes
            .iter()
            .map(|&node| mesh.links[node][dof::U].expect("a seat node has a free u"))
            .collect();
        NumberedTie { mesh, seats, halves }
    }

    /// Nodes and elements of the half tie under one rail (y from 0 at the
    /// centre to L/2), with node `seat_node` at the rail seat.
    pub fn half_mesh(&self, k_f: f64, c_f: f64) -> HalfTieMesh {
        let half = self.length / 2.0;
        let seat = self.rail_seat_from_centre;
        let nodes = self.nodes_between(0.0, half, &[seat]);
        let seat_node = nodes
            .iter()
            .position(|&y| (y - seat).abs() < 1e-12)
            .expect("the rail seat is a breakpoint of the mesh");
        let elements = self.elements_on(&nodes, k_f, c_f);
        HalfTieMesh {
            nodes,
            elements,
            seat_node,
        }
    }
}

/// A tie's beam numbered for a track: the half tie under one rail
/// (symmetric or antisymmetric at the centre, free at its end) or the whole
/// tie under two (free at both ends), with each rail's seat freedom and the elements
/// each rail's support owns.
#[derive(Clone, Debug)]
pub struct NumberedTie {
    pub mesh: BeamMesh,
    /// The `u` freedom of each rail seat, rail by rail.
    pub seats: Vec<usize>,
    /// The elements under each rail: all of a half tie, or each half of a
    /// whole tie.
    pub halves: Vec<std::ops::Range<usize>>,
}

/// The mesh of a whole tie on its ballast, from its left end, with the
/// nodes under the rails and at the centre.
#[derive(Clone, Debug)]
pub struct WholeTieMesh {
    pub nodes: Vec<f64>,
    pub elements: Vec<ElementProperties>,
    /// The nodes under the left and the right rail.
    pub seat_nodes: [usize; 2],
    /// The node at the centre: elements before it are the left half.
    pub centre_node: usize,
}

/// The mesh of a half tie and the node under the rail.
#[derive(Clone, Debug)]
pub struct HalfTieMesh {
    pub nodes: Vec<f64>,
    pub elements: Vec<ElementProperties>,
    pub seat_node: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reduces_to_rectangle() {
        let s = Station {
            from_centre: 0.0,
            height: 0.2,
            bottom_width: 0.3,
            top_width: 0.3,
        };
        assert!((s.area() - 0.06).abs() < 1e-15);
        assert!((s.second_moment() - 0.3 * 0.008 / 12.0).abs() < 1e-15);
    }

    /// The tie's mass and pitch inertia against the midpoint rule on a
    /// million strips, on the CP site's CT-3 tie (a trapezoid profile of
    /// several pieces) and a uniform one.
    #[test]
    fn the_integrals_are_those_of_a_fine_midpoint_rule() {
        let site =
            crate::scenario::site::Site::load(std::path::Path::new("sites/cp-mountain-sub.toml")).unwrap();
        let line = site.line().unwrap();
        let crate::model::track::TieBody::Beam(ct3) = &line.site.support.ties()[0].tie else {
            panic!("the CP site has beam ties")
        };
        let midpoint = |a: f64, b: f64, f: &dyn Fn(f64) -> f64| midpoint_rule(a, b, 1_000_000, f);
        for tie in [ct3.as_ref().clone(), crate::scenario::presets::cn_type_a_tie()] {
            let half = tie.length / 2.0;
            let mass = 2.0 * midpoint(0.0, half, &|y| tie.section(y).mass_per_length());
            let pitch = midpoint(0.0, half, &|y| {
                tie.station(y).pitch_inertia_per_length(tie.density)
            });
            for (what, got, want) in [
                ("mass", tie.mass(), mass),
                ("pitch inertia", tie.half_pitch_inertia(), pitch),
            ] {
                assert!(((got - want) / want).abs() < 1e-9, "{what}: {got} against {want}");
            }
        }
    }

    #[test]
    fn triangle_second_moment() {
        // a triangle (top width 0): b h^3 / 36
        let s = Station {
            from_centre: 0.0,
            height: 0.3,
            bottom_width: 0.2,
            top_width: 0.0,
        };
        assert!((s.second_moment() - 0.2 * 0.027 / 36.0).abs() < 1e-15);
    }
}
