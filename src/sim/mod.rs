//! Vehicle-track interaction in the time domain (Dong 1994, section 2.6).
//!
//! Track and vehicles form one linear system `M a + C v + K u = F + B P(u)`
//! coupled only by the wheel/rail contact forces `P`. Each wheel's contact
//! enters through `b_w`: `+1` on the wheel freedom and `-alpha(x_w)` (eq 2.18)
//! on the rail element under it, so the overlap is `delta_w = -b_w . u - f_w`.
//!
//! Newmark average acceleration (`beta = 1/4`, `gamma = 1/2`) gives, per
//! step, `K_eff u_n+1 = r_n + sum_w (P_w b_w + M_w m_w)` with `K_eff`
//! factorised once. A wheel's contact acts on the rail through its resultant
//! `P_w` at the point below the axle and, for the models that look along the
//! patch ([`crate::model::contact::ContactModel`]), its first moment `M_w` about
//! that point (`m_w = -alpha'(x_w)` on the rail element): the consistent load
//! `sum P_i alpha(x_w + s_i)` of eq 2.18, to first order in `s_i / h` (a 20 mm
//! patch on 150-200 mm elements). Writing `u* = K_eff^-1 r_n`,
//! `g_w = K_eff^-1 b_w` and `h_w = K_eff^-1 m_w`, the displacement is
//! `u* + sum (P_w g_w + M_w h_w)` exactly; the overlaps along each patch are
//! the free ones (the exact field of `u*` at every sample) plus the rail's
//! resulting rise and tilt, and `(P, M)` solve the small nonlinear system
//! `(P, M) = patch forces(overlaps(P, M))` by Newton's method to a relative
//! tolerance of 1e-10: the contact is solved within the step, with no lag.
//! Then `u_n+1 = K_eff^-1 (r_n + sum (P_w b_w + M_w m_w))`.
//!
//! The influences need no solves. The track and the vehicles meet only at
//! the contacts, so `K_eff` is block diagonal: the track's block, then each
//! vehicle's. `K_eff` is factorised in the track's own order (numbered
//! along it) by [`crate::numerics::envelope`], whose selected inverse `Z` holds
//! `K_eff^-1` inside the envelope: every pair of one rail element's
//! freedoms, and every pair of one vehicle's. Wheel `w`'s rise and tilt per
//! unit `P_w` and `M_w` are then `b_w^T Z b_w`, `b_w^T Z m_w` and
//! `m_w^T Z m_w` on its element and its wheel freedom, and wheels of one
//! vehicle load each other through `Z` on the vehicle's freedoms. Between
//! wheels apart on the rail, the load of one reaches the other within a step
//! only through the rail, and there `K_eff` is dominated by
//! `M / (beta dt^2)`: the response decays along the rail as
//! `exp(-x / l)` with `l = (E I dt^2 / m)^(1/4)` (13 cm at dt = 5e-5 s: the
//! beam on the foundation `4 m / dt^2`). Wheels at least
//! [`INFLUENCE_REACH`] decay lengths apart (a bogie's axles are 13) are taken
//! as not loading each other through the rail within the step; their
//! coupling runs through `u*` from the next step on, exactly. So are
//! wheels on the two rails of a track with coupled rails
//! ([`crate::model::track::Rails`]), whose loads meet only through two pads and a
//! tie, mass-dominated within a step: exactly so for a full beam tie
//! (3e-10 of the static load against one solve per wheel), while a reduced
//! tie ([`crate::model::reduced_tie`]) carries a little across within the
//! step through its modes, whose shapes span the whole tie (2e-6 of the
//! static load at its 6 kHz cut-off, 2e-7 at 12 kHz). The inverse is taken of the track up
//! to [`INVERSE_REACH`] decay lengths ahead of the leading wheel, the rest
//! clamped, and after a change of supports renewed within that reach of it
//! (the factor from the change's first row on): beyond, the change is
//! below `exp(-30)`.
//!
//! Nor does a step need two whole solves. With `K_eff = L D L^T`, the
//! forward substitution `y = L^-1 r_n` is taken over the whole track; the
//! contact reads `u* = L^-T D^-1 y` only on the wheels' elements, and the
//! loads `b_w`, `m_w` are zero but there, so both the backward substitution
//! for `u*` and the forward one for the loads run only over the rows from
//! each wheel's element to [`INVERSE_REACH`] decay lengths ahead of it
//! (and the vehicles'), each such stretch on its own: `L^-1` and `L^-T`
//! decay along the rail as `K_eff^-1` does, so what the rows beyond would
//! add is below `exp(-30)` of it. One backward substitution of
//! `y + L^-1 sum (P_w b_w + M_w m_w)` over the whole track gives
//! `u_n+1`. So a step costs one solve and two short sweeps near the wheels
//! whatever the train, and the contact Newton splits into one small system
//! per vehicle. If two wheels stand closer than that, or
//! [`Simulation::with_one_solve_per_wheel`] asks for it, every wheel's
//! influence `g_w`, `h_w` is solved each step and read wherever needed, and
//! `u_n+1 = u* + sum (P_w g_w + M_w h_w)` needs no further solve.
//! A step allocates nothing.
//!
//! Each vehicle runs on one rail of the track ([`Rider::rail`]), or a truck
//! on complete wheelsets on two (each wheel's rail counted from its
//! vehicle's, [`crate::model::vehicle::VehicleWheel::rail`]); the wheels
//! are numbered rail by rail, and a vehicle's wheels load each other within
//! the step whichever rails they run on. An observer sees one rail and its
//! wheels at a time ([`RailView`]).
//!
//! The run starts from static equilibrium under gravity and the static wheel
//! loads: the track carries its weight and the wheel loads, each wheel sits
//! at the overlap that carries its load, and each vehicle's other freedoms
//! settle on their springs.
//!
//! Lift-off (eqs 2.35-2.36): every rail pad, and the ballast under every
//! rigid tie, is a unilateral spring-damper, in contact exactly while its
//! force `k delta + c delta'` is compressive. A step whose trial solution
//! breaks that for some support flips its state, takes its entries out of
//! (or back into) `K_eff` and `C`, refactorises on the same pattern (only
//! the rows of the factor the change reaches: like the rail's response
//! within a step, it dies out within a few decay lengths `l`;
//! [`crate::numerics::envelope::Envelope::refactorise_rows`]), and is
//! solved again, until every state is consistent; the static equilibrium
//! obeys the same rule (with a tie whose pad is open resting on its bed).
//!
//! The infinite track (section 2.4.2): on a [`Line`] the FE window moves
//! with the vehicles by whole ties; each shift builds and factorises the new
//! window and carries displacements, velocities, accelerations and support
//! states across by freedom identity (rail node position, tie of the line).
//!
//! Speed may follow a profile in time. A run is stopped as diverged when a
//! displacement is not finite or exceeds a metre, or when the vertical
//! kinetic energy exceeds the vehicles' forward kinetic energy, its only
//! source.

mod contact;
mod influence;
mod newmark;
mod settle;
mod supports;
pub mod train;
pub mod truth;
mod view;
mod window;

use contact::*;
use influence::*;
pub use newmark::SharedPatterns;
use newmark::*;
use settle::*;
use supports::*;
pub use view::RailView;
use window::*;

use crate::model::assembly::{Link, value_index};
use crate::model::beam;
use crate::model::contact::{ContactModel, ContactPatch, circle_rise};
use crate::model::irregularity::{RailDefect, WheelDefect};
use crate::model::track::{Line, Rails, Track};
use crate::model::vehicle::Vehicle;
use crate::numerics::dense;
use crate::numerics::envelope::Envelope;
use crate::numerics::solver::{
    NEWMARK_BETA, NEWMARK_GAMMA, SolverError, SparseCholesky, effective_stiffness,
};
use crate::numerics::symmetric_pair::SymmetricPair;
use crate::numerics::vectors::{Kernel, widest};
use faer::sparse::SparseColMat;

/// Errors of a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Solver(#[from] SolverError),
    #[error("wheel {wheel} at x = {x:.3} m has left the rail (the rail runs from {from:.3} to {to:.3} m)")]
    OffTrack {
        wheel: usize,
        x: f64,
        from: f64,
        to: f64,
    },
    #[error(
        "time step {dt:e} s is too coarse for the contact resonance near {frequency:.0} Hz of wheel {wheel}: use at most {limit:e} s"
    )]
    TimeStepTooCoarse {
        dt: f64,
        frequency: f64,
        wheel: usize,
        limit: f64,
    },
    #[error("the solution diverged at t = {time:.6} s: {what}")]
    Diverged { time: f64, what: String },
    #[error("the contact forces did not converge at t = {time:.6} s")]
    ContactNotConverged { time: f64 },
    #[error("the lift-off of pads and ties did not settle within a step at t = {time:.6} s")]
    LiftOffNotSettled { time: f64 },
    #[error("a speed profile needs points of increasing time with finite speeds >= 0")]
    BadSpeedProfile,
    #[error("speed must be a finite number >= 0 m/s (got {0})")]
    BadSpeed(f64),
    #[error("a vehicle's suspension leaves a freedom unrestrained with its wheels held: {0}")]
    Unrestrained(dense::Singular),
    #[error("a vehicle runs on rail {rail}, but the track has {rails} rail(s)")]
    NoSuchRail { rail: usize, rails: usize },
    #[error(
        "the antisymmetric half of a track is a linear model (receptance, modes): under gravity and wheels it would load its mirror rail upwards"
    )]
    AntisymmetricHalf,
}

impl SimError {
    /// Whether the numbers failed (a divergence, a matrix not positive
    /// definite, an iteration that did not converge) rather than a rule.
    pub fn is_numerical(&self) -> bool {
        matches!(
            self,
            SimError::Diverged { .. }
                | SimError::ContactNotConverged { .. }
                | SimError::LiftOffNotSettled { .. }
                | SimError::Solver(_)
        )
    }
}

/// A vehicle on the track: its model, where its reference point starts,
/// the contact model of its wheels and each wheel's tread defects.
#[derive(Clone, Debug)]
pub struct Rider {
    pub vehicle: Vehicle,
    /// Reference position along the track at t = 0 (m).
    pub start: f64,
    pub contact: ContactModel,
    /// Tread defects of each of the vehicle's wheels (same order).
    pub defects: Vec<Vec<WheelDefect>>,
    /// The rail its wheels run on (0, or 1 on a track with coupled rails).
    pub rail: usize,
}

/// One wheel in contact, in global terms.
#[derive(Clone, Debug)]
struct ContactWheel {
    /// Global index of the wheel's freedom: the track's freedoms, then
    /// `local` within the vehicles' block.
    dof: usize,
    local: usize,
    /// The primary spring at its journal, its freedoms counted as `local`
    /// (a complete wheelset's wheel; see [`Simulation::bearing_force`]).
    bearing: Option<crate::model::vehicle::Coupling>,
    rail: usize,
    start: f64,
    radius: f64,
    static_load: f64,
    patch: ContactPatch,
    /// Per patch offset `s`: the tread circle's rise there and the arc
    /// `r asin(s / r)` from the point below the axle (fixed for the run).
    circle: Vec<(f64, f64)>,
    /// Whether the patch has extent (a moment to carry).
    extended: bool,
    defects: Vec<WheelDefect>,
}

/// Newmark integration of a track with vehicles running over it.
pub struct Simulation {
    track: Track,
    wheels: Vec<ContactWheel>,
    rail_defects: Vec<RailDefect>,
    /// `M` and `C` side by side, for the Newmark right-hand side.
    mass_damping: SymmetricPair,
    stiffness: SparseColMat<usize, f64>,
    load: Vec<f64>,
    k_eff: Envelope,
    supports: Supports,
    /// The moving window, for a run on a [`Line`].
    window: Option<Window>,
    /// The vehicles, for reassembly when the window moves.
    riders: Vec<Rider>,
    /// Freedoms of all vehicles together (after the track's).
    vehicle_dof: usize,
    /// Whether pads and ballast may lift off (eqs 2.35-2.36).
    lift_off: bool,
    /// Speed against time, if it varies (see [`Simulation::set_speed_profile`]).
    speed_profile: Vec<(f64, f64)>,
    steps_since_energy_check: usize,
    dt: f64,
    speed: f64,
    time: f64,
    /// Steps taken: the time is `steps_taken dt`.
    steps_taken: u64,
    distance: f64,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Scratch: right-hand side (then u*), products, the trial u_n+1, a zero
    /// vector, influence vectors of each wheel's force and moment.
    rhs: Vec<f64>,
    work: Vec<f64>,
    trial: Vec<f64>,
    zeros: Vec<f64>,
    /// Scratch: each freedom's `(a0 u + a2 v + a3 a, a1 u + a4 v + a5 a)`,
    /// and `M` and `C` times them.
    histories: Vec<[f64; 2]>,
    history_products: Vec<[f64; 2]>,
    /// With solved influences (module doc), each wheel's `g_w`, `n` values
    /// one after another, then its `h_w` when any wheel's patch has extent;
    /// empty when they are read from the selected inverse.
    columns: Vec<f64>,
    /// Whether the influences are solved (module doc): asked for, or two
    /// wheels stand within [`INFLUENCE_REACH`] decay lengths.
    solved_influences: bool,
    exact_influences: bool,
    /// Whether any wheel's patch has extent (moment columns needed).
    moments_needed: bool,
    /// The track's freedoms whose selected inverse holds the wheels'
    /// compliances, in the leading block up to `inverse_end`
    /// ([`Simulation::select_inverse`]).
    inverse_start: usize,
    inverse_end: usize,
    /// How far the leading wheel may run with the present inverse (m).
    inverse_covers: f64,
    /// The wheels that load each other within a step: each vehicle's, or
    /// all of them with solved influences ([`Simulation::set_groups`]): the
    /// wheels of group `g` are `group_members[groups[g]]`.
    groups: Vec<std::ops::Range<usize>>,
    group_members: Vec<usize>,
    /// The rows within a step's reach of the wheels, ascending
    /// ([`Simulation::set_near_rows`]).
    near: Vec<std::ops::Range<usize>>,
    /// Each wheel's contact vectors: links, force weights `b_w`, moment
    /// weights `m_w` (rail entries only).
    links: Vec<[Link; 9]>,
    weights: Vec<[f64; 9]>,
    /// Each wheel's rail element.
    element: Vec<usize>,
    moment_weights: Vec<[f64; 8]>,
    /// Per wheel: resultant force, first moment, longitudinal force, and the
    /// work the longitudinal force has consumed.
    forces: Vec<f64>,
    moments: Vec<f64>,
    longitudinal: Vec<f64>,
    work_done: Vec<f64>,
    /// Per wheel and patch sample: tread height, gap, free overlap, overlap.
    tread: Vec<Vec<f64>>,
    gap: Vec<Vec<f64>>,
    free: Vec<Vec<f64>>,
    overlap: Vec<Vec<f64>>,
    newton: Newton,
}

/// Add `scale * weights` into `x` at `links`.
fn scatter_weights(x: &mut [f64], links: &[Link], weights: &[f64], scale: f64) {
    for (l, b) in links.iter().zip(weights) {
        if let Some(i) = l {
            x[*i] += scale * b;
        }
    }
}

/// Each rider's vehicle freedoms, counted from `offset` (the track's
/// freedoms).
fn vehicle_ranges(riders: &[Rider], offset: usize) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    riders.iter().scan(offset, |at, r| {
        *at += r.vehicle.dof();
        Some(*at - r.vehicle.dof()..*at)
    })
}

/// Decay lengths from the leading wheel beyond which the track is clamped
/// in the selected inverse (module doc).
const INVERSE_REACH: f64 = 30.0;

/// Decay lengths beyond which wheels are taken as not loading each other
/// through the rail within a step: the response to a unit load there is
/// below `exp(-10)`, 5e-5, of its own, and it reaches the other wheel one
/// step later through `u*`.
const INFLUENCE_REACH: f64 = 10.0;

impl Simulation {
    /// Assemble track and vehicles, factorise `K_eff` for step `dt`, and
    /// settle the system in static equilibrium.
    pub fn new(
        track: Track,
        riders: Vec<Rider>,
        rail_defects: Vec<RailDefect>,
        speed: f64,
        dt: f64,
    ) -> Result<Self, SimError> {
        if !(speed.is_finite() && speed >= 0.0) {
            return Err(SimError::BadSpeed(speed));
        }
        if track.spec.rails == Rails::Antisymmetric {
            return Err(SimError::AntisymmetricHalf);
        }
        let rails = track.rails.len();
        let wheel_rails = riders
            .iter()
            .flat_map(|r| r.vehicle.wheels.iter().map(|w| r.rail + w.rail));
        if let Some(rail) = wheel_rails.clone().find(|&rail| rail >= rails) {
            return Err(SimError::NoSuchRail { rail, rails });
        }
        // wheels are numbered rail by rail (in vehicle order on each)
        let mut riders = riders;
        riders.sort_by_key(|r| r.rail);
        let mut wheels = Vec::new();
        let mut offset = 0;
        for r in &riders {
            for (k, w) in r.vehicle.wheels.iter().enumerate() {
                let patch = r.contact.patch(w.radius, w.static_load);
                let bearing = w.bearing.clone().map(|mut b| {
                    for (i, _) in &mut b.weights {
                        *i += offset;
                    }
                    b
                });
                wheels.push(ContactWheel {
                    dof: offset + w.dof,
                    local: offset + w.dof,
                    bearing,
                    rail: r.rail + w.rail,
                    start: r.start + w.offset,
                    radius: w.radius,
                    static_load: w.static_load,
                    extended: patch.offsets.len() > 1,
                    circle: patch.offsets.iter().map(|&s| tread_circle(s, w.radius)).collect(),
                    patch,
                    defects: r.defects.get(k).cloned().unwrap_or_default(),
                });
            }
            offset += r.vehicle.dof();
        }
        wheels.sort_by_key(|w| w.rail);
        check_time_step(&track, &wheels, dt)?;
        let nw = wheels.len();
        let empty = || SparseColMat::<usize, f64>::try_new_from_triplets(0, 0, &[]).expect("empty");
        let mut sim = Self {
            mass_damping: SymmetricPair::new(&empty(), &empty()),
            stiffness: empty(),
            load: Vec::new(),
            k_eff: Envelope::factorise(&empty(), &[])?,
            supports: Supports::empty(),
            window: None,
            riders,
            vehicle_dof: offset,
            lift_off: true,
            speed_profile: Vec::new(),
            steps_since_energy_check: 0,
            dt,
            speed,
            time: 0.0,
            steps_taken: 0,
            distance: 0.0,
            u: Vec::new(),
            v: Vec::new(),
            a: Vec::new(),
            rhs: Vec::new(),
            work: Vec::new(),
            trial: Vec::new(),
            zeros: Vec::new(),
            histories: Vec::new(),
            history_products: Vec::new(),
            columns: Vec::new(),
            solved_influences: false,
            exact_influences: false,
            moments_needed: wheels.iter().any(|w| w.extended),
            inverse_start: 0,
            inverse_end: 0,
            inverse_covers: f64::INFINITY,
            groups: Vec::new(),
            group_members: Vec::new(),
            near: Vec::with_capacity(nw + 1),
            links: vec![[None; 9]; nw],
            weights: vec![[0.0; 9]; nw],
            element: vec![0; nw],
            moment_weights: vec![[0.0; 8]; nw],
            forces: wheels.iter().map(|w| w.static_load).collect(),
            moments: vec![0.0; nw],
            longitudinal: vec![0.0; nw],
            work_done: vec![0.0; nw],
            tread: wheels.iter().map(|w| vec![0.0; w.patch.offsets.len()]).collect(),
            gap: wheels.iter().map(|w| vec![0.0; w.patch.offsets.len()]).collect(),
            free: wheels.iter().map(|w| vec![0.0; w.patch.offsets.len()]).collect(),
            overlap: wheels.iter().map(|w| vec![0.0; w.patch.offsets.len()]).collect(),
            newton: Newton {
                compliance: vec![[0.0; 4]; nw * nw],
                jacobian: vec![0.0; 4 * nw * nw],
                step: vec![0.0; 2 * nw],
            },
            wheels,
            rail_defects,
            track,
        };
        sim.install_track(None)?;
        let riders = std::mem::take(&mut sim.riders);
        sim.settle(&riders)?;
        sim.riders = riders;
        Ok(sim)
    }

    /// A run on a [`Line`] whose FE window of `window_ties` ties moves with
    /// the vehicles (section 2.4.2): whenever their mean position passes the
    /// window's middle tie by half a spacing, the rearmost tie and span are
    /// cut off and a new one is merged ahead, keeping the vehicles central.
    pub fn on_line(
        line: Line,
        window_ties: usize,
        riders: Vec<Rider>,
        rail_defects: Vec<RailDefect>,
        speed: f64,
        dt: f64,
    ) -> Result<Self, SimError> {
        let starts: Vec<f64> = riders
            .iter()
            .flat_map(|r| r.vehicle.wheels.iter().map(move |w| r.start + w.offset))
            .collect();
        let centre = starts.iter().sum::<f64>() / starts.len().max(1) as f64;
        let first = line.tie_near(centre) - (window_ties / 2) as i64;
        let track = Track::build(line.window(first, window_ties));
        let mut sim = Self::new(track, riders, rail_defects, speed, dt)?;
        let dof = sim.dof();
        sim.window = Some(Window {
            line,
            first,
            count: window_ties,
            shifts: 0,
            dof_range: (dof, dof),
        });
        Ok(sim)
    }

    /// Solve each wheel's influence every step (module doc: the reference
    /// the influences read from the selected inverse are checked against).
    pub fn with_one_solve_per_wheel(mut self) -> Result<Self, SimError> {
        self.exact_influences = true;
        let previous = self.track.clone();
        let first = self.window.as_ref().map_or(0, |w| w.first);
        self.install_track(Some((&previous, first, first)))?;
        Ok(self)
    }

    /// Entries of the factor of `K_eff` below its diagonal (the work of a
    /// solve).
    pub fn factor_entries(&self) -> usize {
        self.k_eff.envelope_size()
    }

    /// Whole solves of `K_eff` a step (without lift-off's repeats): one,
    /// with the sweeps near the wheels, when the influences are read from
    /// the selected inverse (module doc), else one for `u*` and one per
    /// influence column.
    pub fn solves_per_step(&self) -> usize {
        1 + self.column_count()
    }

    /// Keep every pad and ballast bed bonded (no lift-off), re-settling the
    /// static state accordingly.
    pub fn without_lift_off(mut self) -> Result<Self, SimError> {
        self.lift_off = false;
        self.supports.pad_active.fill(true);
        self.supports.ballast_active.fill(true);
        self.apply_support_states()?;
        let riders = std::mem::take(&mut self.riders);
        self.settle(&riders)?;
        self.riders = riders;
        Ok(self)
    }

    /// Let the speed vary in time: `(t_s, v_m_s)` points, piecewise linear,
    /// held constant beyond the last (the distance is integrated exactly).
    pub fn set_speed_profile(&mut self, points: Vec<(f64, f64)>) -> Result<(), SimError> {
        let ordered = points.windows(2).all(|w| w[1].0 > w[0].0);
        let valid = points
            .iter()
            .all(|&(t, v)| t.is_finite() && v.is_finite() && v >= 0.0);
        if points.is_empty() || !ordered || !valid {
            return Err(SimError::BadSpeedProfile);
        }
        self.speed_profile = points;
        self.speed = self.speed_at(self.time);
        Ok(())
    }

    /// Speed at time `t` (m/s).
    pub fn speed_at(&self, t: f64) -> f64 {
        let p = &self.speed_profile;
        if p.is_empty() {
            return self.speed;
        }
        let k = p.partition_point(|&(ti, _)| ti <= t);
        match k {
            0 => p[0].1,
            k if k == p.len() => p[k - 1].1,
            k => {
                let ((t0, v0), (t1, v1)) = (p[k - 1], p[k]);
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            }
        }
    }

    /// Distance the vehicles have run (m).
    pub fn distance(&self) -> f64 {
        self.distance
    }

    /// The fewest and the most freedoms the simulation has had: on a moving
    /// window they change as finer spans enter and leave it.
    pub fn dof_range(&self) -> (usize, usize) {
        self.window
            .as_ref()
            .map_or((self.dof(), self.dof()), |w| w.dof_range)
    }

    /// How many times the window has moved.
    pub fn window_shifts(&self) -> usize {
        self.window.as_ref().map_or(0, |w| w.shifts)
    }

    /// Time since the start (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Contact force of each wheel (N, compression positive).
    pub fn contact_forces(&self) -> &[f64] {
        &self.forces
    }

    /// Geometric longitudinal force of each wheel (N, resisting positive), eq 2.43.
    pub fn longitudinal_forces(&self) -> &[f64] {
        &self.longitudinal
    }

    /// Work each wheel's geometric longitudinal force has consumed (J).
    pub fn longitudinal_work(&self) -> &[f64] {
        &self.work_done
    }

    /// Displacements, velocities and accelerations of every freedom.
    pub fn state(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.u, &self.v, &self.a)
    }

    /// The track being run over.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The global freedom of wheel `w`.
    pub fn wheel_dof(&self, w: usize) -> usize {
        self.wheels[w].dof
    }

    /// Bearing (primary suspension) force on wheel `w`, positive in
    /// compression: the spring and damper forces the vehicle exerts on the
    /// wheel, `-(K q + C q')_wheel` (for a loaded wheel, Model I, its load
    /// less its weight); on a complete wheelset, the force of the primary
    /// spring-damper at the wheel's journal, `k (w . q) + c (w . q')`.
    pub fn bearing_force(&self, w: usize) -> f64 {
        if let Some(b) = &self.wheels[w].bearing {
            let n_track = self.track.dof();
            let along = |x: &[f64]| b.weights.iter().map(|&(i, c)| c * x[n_track + i]).sum::<f64>();
            return b.stiffness * along(&self.u) + b.damping * along(&self.v);
        }
        let d = self.wheels[w].dof;
        let elastic = row_dot(&self.stiffness, d, &self.u) + self.mass_damping.second_row_dot(d, &self.v);
        elastic - (self.load[d] + self.mass_damping.diagonal(d)[0] * crate::model::track::GRAVITY)
    }

    /// Number of wheels in contact.
    pub fn wheel_count(&self) -> usize {
        self.wheels.len()
    }

    /// Rail `rail` of the track and the wheels on it, as its observers see
    /// them.
    pub fn rail(&self, rail: usize) -> RailView<'_> {
        let first = self
            .wheels
            .iter()
            .position(|w| w.rail >= rail)
            .unwrap_or(self.wheels.len());
        let count = self.wheels[first..].iter().take_while(|w| w.rail == rail).count();
        RailView {
            sim: self,
            rail,
            wheels: first..first + count,
        }
    }

    /// Number of freedoms.
    pub fn dof(&self) -> usize {
        self.u.len()
    }
}

/// A displacement that ends a run as diverged (m): a metre is no railway.
const DIVERGED_M: f64 = 1.0;

/// Steps between checks of the energy bound.
const ENERGY_CHECK_INTERVAL: usize = 100;

/// Slack on the energy bound (J), for a vehicle at rest.
const ENERGY_MARGIN_J: f64 = 1.0e3;

/// How often a step may be repeated for support lift-off before giving up.
const MAX_SUPPORT_PASSES: usize = 40;

/// After this many passes in one step, only the worst-violated support is
/// flipped per pass, which ends the cycles that flipping several at once can
/// fall into.
const ONE_AT_A_TIME_AFTER: usize = 8;
