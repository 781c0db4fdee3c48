//! The complete wheelset: the axle joining a vehicle's two wheels, as a
//! non-uniform Timoshenko beam with the wheels lumped on it (Dong 1994,
//! section 3.2.3, Figs 3.5-3.6, Table 3.3).
//!
//! The axle is a beam along its own length, across the track, of circular
//! sections stepped from the body to the wheel seats and the journals
//! (`A = pi d^2 / 4`, `I = pi d^4 / 64`), meshed with the rail's elements
//! ([`crate::model::beam`]) and free at both ends. Each wheel's rim and web
//! are a mass `M_w` and a rotary inertia `J_w` (about the track's direction)
//! lumped at its rolling circle, where it meets the rail; the hubs are
//! clamped on the axle. The wheelset runs on the primary suspension at its
//! journals: a spring-damper `K_1, C_1` to the side frame at each (the
//! thesis's TBS model; its FTB model is the free-free beam).
//!
//! In the time domain a truck stands on two of them
//! ([`crate::model::vehicle::Vehicle::truck`]), each reduced to its
//! wheels, journals and fixed-interface modes ([`ReducedWheelset`]).
//!
//! Its receptance at the two rolling circles ([`WheelsetModel::receptance`],
//! `(K - omega^2 M + i omega C)^-1` on the wheels' vertical freedoms, the
//! side frames held) is what the wheels of one axle present to the two
//! rails. A rigid axle whose roll inertia is `m (b/2)^2` (`m` its mass, `b`
//! the distance between the rolling circles) presents two independent
//! wheels of mass `m / 2` each: in the wheels' own displacements its mass
//! matrix, `m/4 [1 1; 1 1] + I / b^2 [1 -1; -1 1]`, is then `m/2` times the
//! identity. So the axle couples the rails only by its bending and by a
//! roll inertia other than `m (b/2)^2`.
//!
//! The geometry of Fig 3.5 is not in the thesis's text. The AAR Type C
//! axle of [`Wheelset::aar_type_c`] has the thesis's material and wheels
//! on rolling circles 1.5 m apart, and the axle's six dimensions (three
//! diameters, the wheel seat's length, the journals' place and the length)
//! fitted within the bounds of a freight axle to six of Table 3.3's
//! numbers: the two rigid modes on the bearing springs (9.3, 12.9 Hz: the
//! mass and roll inertia) and the free-free 115, 287, 1027 and 1032 Hz.
//! Its other three, 679, 1327 and 2112 Hz, check it (tested: within 10%).

use crate::model::assembly::{Assembler, BeamMesh, DofCounter, EndCondition, Target};
use crate::model::beam::{BeamTheory, ElementProperties, Section, dof};
use crate::model::modal::{ModalError, natural_frequencies};
use crate::model::reduced_tie::{craig_bampton, project, project_vector};
use crate::model::track::GRAVITY;
use faer::Mat;
use faer::c64;
use faer::linalg::solvers::Solve;
use std::f64::consts::PI;

/// How a train's trucks carry their wheels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wheelsets {
    /// Each truck side's wheels on their own (Model III, the thesis's).
    #[default]
    Split,
    /// The complete wheelset under each axle ([`Wheelset::aar_type_c`]),
    /// joining the two rails' wheels (coupled rails only).
    Complete,
}

impl Wheelsets {
    /// The names of a scenario and the command line.
    pub const NAMES: [&'static str; 2] = ["split", "complete"];

    /// The choice of a name in [`Self::NAMES`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "split" => Some(Wheelsets::Split),
            "complete" => Some(Wheelsets::Complete),
            _ => None,
        }
    }

    /// Its name in [`Self::NAMES`].
    pub fn name(self) -> &'static str {
        match self {
            Wheelsets::Split => "split",
            Wheelsets::Complete => "complete",
        }
    }
}

/// A stretch of the axle of one diameter, from the centre outwards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxleStep {
    /// Where the stretch ends, from the axle's centre (m).
    pub to: f64,
    /// Its diameter (m).
    pub diameter: f64,
}

/// A wheelset: the axle's material and steps, its wheels and journals.
#[derive(Clone, Debug, PartialEq)]
pub struct Wheelset {
    pub young: f64,
    pub shear_modulus: f64,
    /// Eq 3.8, `6 (1 + nu) / (7 + 6 nu)` for a solid circle.
    pub shear_coefficient: f64,
    pub density: f64,
    pub theory: BeamTheory,
    /// The axle from its centre to its end, symmetric about the centre;
    /// the last step ends at the axle's half length.
    pub steps: Vec<AxleStep>,
    /// Each wheel's rim and web: mass (kg) and rotary inertia (kg m^2),
    /// lumped at its rolling circle `wheel_from_centre` (m) from the centre.
    pub wheel_mass: f64,
    pub wheel_rotary_inertia: f64,
    pub wheel_from_centre: f64,
    /// The journal (bearing) centres, from the axle's centre (m).
    pub journal_from_centre: f64,
    /// Elements over the whole axle, about.
    pub elements: usize,
    /// The reduced wheelset keeps its fixed-interface modes below this (Hz).
    pub modes_below_hz: f64,
}

/// A wheelset reduced to its wheels' and journals' vertical freedoms and
/// its fixed-interface modes below a cut-off: the Craig-Bampton reduction
/// the ties have ([`crate::model::reduced_tie`]), `K_r = T^T K T`,
/// `M_r = T^T M T` and its weight `-g T^T M 1_u` (1 on every vertical
/// freedom: the consistent load of the axle's weight and the wheels').
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedWheelset {
    /// The reduced freedoms of the left and the right wheel (the first
    /// two), and of the left and the right journal (the next two, or the
    /// wheels' own where a journal stands at its wheel); then the modes.
    pub wheels: [usize; 2],
    pub journals: [usize; 2],
    pub stiffness: Vec<Vec<f64>>,
    pub mass: Vec<Vec<f64>>,
    /// Its weight on each reduced freedom (N, up).
    pub weight: Vec<f64>,
    /// The whole wheelset's mass (kg).
    pub total_mass: f64,
    /// The retained modes' frequencies (Hz), ascending.
    pub mode_frequencies_hz: Vec<f64>,
}

impl ReducedWheelset {
    /// Reduced freedoms: wheels, journals, modes.
    pub fn dof(&self) -> usize {
        self.mass.len()
    }
}

/// The wheelset assembled: its mesh and matrices, and where its wheels and
/// journals are.
#[derive(Clone, Debug)]
pub struct WheelsetModel {
    pub mesh: BeamMesh,
    pub stiffness: Mat<f64>,
    pub mass: Mat<f64>,
    /// The vertical freedom of the left and the right wheel's rolling circle.
    pub wheels: [usize; 2],
    /// The vertical freedom of the left and the right journal.
    pub journals: [usize; 2],
}

impl Wheelset {
    /// The thesis's AAR Type C wheelset (section 3.2.3: steel, 350 kg and
    /// 25 kg m^2 wheels, `T_w` of eq 3.8 with `nu = 0.3`) on rolling
    /// circles 1.5 m apart, its axle fitted to Table 3.3 (module doc): body
    /// 0.2025 m across, wheel seats 0.26 m across over 0.625-0.875 m from
    /// the middle, journals 0.162 m across centred 1.03 m out, 2.38 m
    /// overall; 1319 kg in all.
    pub fn aar_type_c() -> Self {
        let nu: f64 = 0.3;
        Self {
            young: 2.1e11,
            shear_modulus: 8.077e10,
            shear_coefficient: 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu),
            density: 7757.0,
            theory: BeamTheory::Timoshenko,
            steps: vec![
                AxleStep {
                    to: 0.625,
                    diameter: 0.2025,
                },
                AxleStep {
                    to: 0.875,
                    diameter: 0.26,
                },
                AxleStep {
                    to: 1.19,
                    diameter: 0.162,
                },
            ],
            wheel_mass: 350.0,
            wheel_rotary_inertia: 25.0,
            wheel_from_centre: 0.75,
            journal_from_centre: 1.03,
            elements: 96,
            modes_below_hz: 6000.0,
        }
    }

    /// Half the axle's length (m).
    pub fn half_length(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.to)
    }

    /// The axle's section at `y` from its centre.
    fn section(&self, y: f64) -> Section {
        let y = y.abs();
        let d = self
            .steps
            .iter()
            .find(|s| y <= s.to)
            .or(self.steps.last())
            .map_or(0.0, |s| s.diameter);
        Section {
            young: self.young,
            shear_modulus: self.shear_modulus,
            shear_coefficient: self.shear_coefficient,
            area: PI * d * d / 4.0,
            second_moment: PI * d.powi(4) / 64.0,
            density: self.density,
        }
    }

    /// The whole wheelset's mass (kg): the axle and the two wheels.
    pub fn mass(&self) -> f64 {
        self.axle_moment(0) + 2.0 * self.wheel_mass
    }

    /// Its roll inertia about the axle's centre (kg m^2), the axle a
    /// slender rod, plus the wheels' `2 M_w (b/2)^2 + 2 J_w`.
    pub fn roll_inertia(&self) -> f64 {
        self.axle_moment(2)
            + 2.0 * (self.wheel_mass * self.wheel_from_centre.powi(2) + self.wheel_rotary_inertia)
    }

    /// The axle's `k`-th moment of mass about its centre, both halves:
    /// `2 sum rho A (y_1^(k+1) - y_0^(k+1)) / (k + 1)` over its steps.
    fn axle_moment(&self, k: i32) -> f64 {
        let mut inner = 0.0_f64;
        let half: f64 = self
            .steps
            .iter()
            .map(|s| {
                let m = self.section(s.to).mass_per_length() * (s.to.powi(k + 1) - inner.powi(k + 1))
                    / f64::from(k + 1);
                inner = s.to;
                m
            })
            .sum();
        2.0 * half
    }

    /// Node coordinates from `-L/2` to `L/2`: every step's end, the rolling
    /// circles, the journals and the centre as nodes, the rest about
    /// `L / elements` apart, symmetric about the centre.
    fn nodes(&self) -> Vec<f64> {
        let half = self.half_length();
        let mut breaks: Vec<f64> = self
            .steps
            .iter()
            .map(|s| s.to)
            .chain([self.wheel_from_centre, self.journal_from_centre])
            .filter(|&y| y > 0.0 && y < half)
            .collect();
        breaks.push(0.0);
        breaks.push(half);
        breaks.sort_by(f64::total_cmp);
        breaks.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let target = 2.0 * half / self.elements.max(2) as f64;
        let mut right = vec![0.0];
        for w in breaks.windows(2) {
            let n = ((w[1] - w[0]) / target).round().max(1.0) as usize;
            right.extend((1..=n).map(|i| w[0] + (w[1] - w[0]) * i as f64 / n as f64));
        }
        right
            .iter()
            .rev()
            .map(|y| -y)
            .chain(right[1..].iter().copied())
            .collect()
    }

    /// Mesh, number and assemble the free-free wheelset.
    pub fn model(&self) -> WheelsetModel {
        let nodes = self.nodes();
        let elements = nodes
            .windows(2)
            .map(|w| ElementProperties::bare(self.section((w[0] + w[1]) / 2.0), self.theory))
            .collect();
        let mut mesh = BeamMesh::new(nodes, elements);
        let mut counter = DofCounter::default();
        mesh.number_all(&mut counter, EndCondition::Free, EndCondition::Free);
        let node_at = |y: f64| {
            mesh.nodes
                .iter()
                .position(|&x| (x - y).abs() < 1e-9)
                .expect("wheels and journals are nodes")
        };
        let wheel_nodes = [node_at(-self.wheel_from_centre), node_at(self.wheel_from_centre)];
        let journal_nodes = [
            node_at(-self.journal_from_centre),
            node_at(self.journal_from_centre),
        ];
        let mut asm = Assembler::default();
        mesh.assemble_into(&mut asm);
        for &node in &wheel_nodes {
            let links = mesh.links[node];
            asm.add_diagonal(Target::Mass, links[dof::U].expect("free"), self.wheel_mass);
            asm.add_diagonal(
                Target::Mass,
                links[dof::PHI].expect("free"),
                self.wheel_rotary_inertia,
            );
        }
        let matrices = asm.finish(counter.count());
        let u_of = |node: usize| mesh.links[node][dof::U].expect("free");
        WheelsetModel {
            stiffness: matrices.stiffness.to_dense(),
            mass: matrices.mass.to_dense(),
            wheels: wheel_nodes.map(u_of),
            journals: journal_nodes.map(u_of),
            mesh,
        }
    }
}

impl WheelsetModel {
    /// The Craig-Bampton reduction (see [`ReducedWheelset`]) keeping the
    /// fixed-interface modes below `modes_below_hz`.
    pub fn reduced(&self, modes_below_hz: f64) -> Result<ReducedWheelset, ModalError> {
        let mut interface = self.wheels.to_vec();
        for j in self.journals {
            if !interface.contains(&j) {
                interface.push(j);
            }
        }
        let place = |dof: usize| {
            interface
                .iter()
                .position(|&i| i == dof)
                .expect("on the interface")
        };
        let (t, mode_frequencies_hz) =
            craig_bampton(&self.stiffness, &self.mass, &interface, modes_below_hz)?;
        let n = self.mass.nrows();
        let vertical: Vec<f64> = (0..n)
            .map(|i| {
                let node_u = self.mesh.links.iter().any(|l| l[dof::U] == Some(i));
                if node_u { 1.0 } else { 0.0 }
            })
            .collect();
        let weight: Vec<f64> = (0..n)
            .map(|i| -GRAVITY * (0..n).map(|j| self.mass[(i, j)] * vertical[j]).sum::<f64>())
            .collect();
        let square = |flat: Vec<f64>| {
            let r = t.ncols();
            (0..r).map(|i| flat[i * r..(i + 1) * r].to_vec()).collect()
        };
        let total_mass = -vertical.iter().zip(&weight).map(|(v, w)| v * w).sum::<f64>() / GRAVITY;
        Ok(ReducedWheelset {
            wheels: self.wheels.map(place),
            journals: self.journals.map(place),
            stiffness: square(project(&t, &self.stiffness)),
            mass: square(project(&t, &self.mass)),
            weight: project_vector(&t, &weight),
            total_mass,
            mode_frequencies_hz,
        })
    }

    /// The lowest `count` natural frequencies (Hz), free-free or (with
    /// `journal_spring` N/m) on a spring to ground at each journal.
    pub fn frequencies(&self, journal_spring: f64, count: usize) -> Result<Vec<f64>, ModalError> {
        let mut k = self.stiffness.clone();
        for &j in &self.journals {
            k[(j, j)] += journal_spring;
        }
        natural_frequencies(&k, &self.mass, count)
    }

    /// The receptance matrix (m/N) at the two rolling circles at `f` Hz,
    /// the journals on `(K_1, C_1)` to a held side frame:
    /// `H[i][j]` is wheel `i`'s displacement per unit force on wheel `j`.
    pub fn receptance(&self, f: f64, primary: (f64, f64)) -> [[c64; 2]; 2] {
        let omega = 2.0 * PI * f;
        let n = self.stiffness.nrows();
        let mut a = Mat::<c64>::from_fn(n, n, |i, j| {
            c64::new(self.stiffness[(i, j)] - omega * omega * self.mass[(i, j)], 0.0)
        });
        for &j in &self.journals {
            a[(j, j)] += c64::new(primary.0, omega * primary.1);
        }
        let mut rhs = Mat::<c64>::zeros(n, 2);
        for (c, &w) in self.wheels.iter().enumerate() {
            rhs[(w, c)] = c64::new(1.0, 0.0);
        }
        let x = a.partial_piv_lu().solve(&rhs);
        let at = |i: usize, j: usize| x[(self.wheels[i], j)];
        [[at(0, 0), at(0, 1)], [at(1, 0), at(1, 1)]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rigid axle with no mass of its own and wheels with no rotary
    /// inertia (roll inertia exactly `m (b/2)^2`), free: the two wheels are
    /// independent masses, `H = -1 / (M_w omega^2)` each and nothing across
    /// (module doc). Tolerance 1e-5 of the point receptance (measured
    /// 1.8e-6: the rounding of an axle made 1e6 times stiffer than steel).
    #[test]
    fn a_rigid_axle_with_its_mass_in_the_wheels_is_two_independent_wheels() {
        let mut w = Wheelset::aar_type_c();
        w.young *= 1e6;
        w.shear_modulus *= 1e6;
        w.density = 1e-9;
        w.wheel_rotary_inertia = 0.0;
        let f = 50.0;
        let h = w.model().receptance(f, (0.0, 0.0));
        let omega = 2.0 * PI * f;
        let lone = -1.0 / (w.wheel_mass * omega * omega);
        for (i, row) in h.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let expected = if i == j { lone } else { 0.0 };
                assert!((v - c64::new(expected, 0.0)).norm() < 1e-5 * lone.abs(), "{h:?}");
            }
        }
    }
}
