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
//! Then `u_n+1 = u* + K_eff^-1 sum (P_w b_w + M_w m_w)` by one more solve.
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
//! tie, mass-dominated within a step. The inverse is taken of the track up
//! to [`INVERSE_REACH`] decay lengths ahead of the leading wheel, the rest
//! clamped, and after a change of supports renewed within that reach of it
//! (the factor from the change's first row on): beyond, the change is
//! below `exp(-30)`. So a step
//! costs two solves whatever the train, and the contact Newton splits into
//! one small system per vehicle. If two wheels stand closer than that, or
//! [`Simulation::with_one_solve_per_wheel`] asks for it, every wheel's
//! influence `g_w`, `h_w` is solved each step and read wherever needed, and
//! `u_n+1 = u* + sum (P_w g_w + M_w h_w)` needs no further solve.
//! A step allocates nothing.
//!
//! Each vehicle runs on one rail of the track ([`Rider::rail`]); an
//! observer sees one rail and its wheels at a time ([`RailView`]).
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
//! (or back into) `K_eff` and `C`, refactorises on the same pattern, and is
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

pub mod train;
pub mod truth;

use crate::model::assembly::{Assembler, Link, Target, value_index};
use crate::model::beam;
use crate::model::contact::{ContactModel, ContactPatch, circle_rise};
use crate::model::irregularity::{RailDefect, WheelDefect};
use crate::model::track::{Line, Track};
use crate::model::vehicle::Vehicle;
use crate::numerics::dense;
use crate::numerics::envelope::Envelope;
use crate::numerics::solver::{
    NEWMARK_BETA, NEWMARK_GAMMA, SolverError, SparseCholesky, effective_stiffness,
};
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
    rail: usize,
    start: f64,
    radius: f64,
    static_load: f64,
    patch: ContactPatch,
    /// Whether the patch has extent (a moment to carry).
    extended: bool,
    defects: Vec<WheelDefect>,
}

/// Newmark integration of a track with vehicles running over it.
pub struct Simulation {
    track: Track,
    wheels: Vec<ContactWheel>,
    rail_defects: Vec<RailDefect>,
    mass: SparseColMat<usize, f64>,
    damping: SparseColMat<usize, f64>,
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
    /// The wheels that load each other within a step: each vehicle's (in
    /// the wheel order, vehicle by vehicle), or all of them with solved
    /// influences.
    groups: Vec<std::ops::Range<usize>>,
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

/// The FE window on a line.
struct Window {
    line: Line,
    first: i64,
    count: usize,
    shifts: usize,
}

/// Where each freedom of the new window takes its state from in the old
/// one: the freedom of the same identity ([`DofKey`]) if the old window has
/// it, else (for displacements: `ahead`) the new rail span ahead from the
/// rail one spacing behind it and the new tie from the tie before it (the
/// track ahead of the vehicles is nearly at rest and, a tie spacing apart,
/// alike); the second of each pair is that fallback.
fn state_sources(
    old: &Track,
    old_first: i64,
    new: &Track,
    new_first: i64,
) -> Vec<(Option<usize>, Option<usize>)> {
    use crate::model::track::DofKey;
    use std::collections::HashMap;
    let old_keys: HashMap<DofKey, usize> = old
        .dof_keys(old_first)
        .into_iter()
        .enumerate()
        .filter_map(|(g, k)| k.map(|k| (k, g)))
        .collect();
    let ties = new.spec.support.ties();
    let spacing = ties[ties.len() - 1].x - ties[ties.len() - 2].x;
    let spacing_nm = (spacing * 1e9).round() as i64;
    new.dof_keys(new_first)
        .into_iter()
        .map(|key| {
            let Some(key) = key else { return (None, None) };
            let behind = match key {
                DofKey::Rail { rail, x_nm, local } => DofKey::Rail {
                    rail,
                    x_nm: x_nm - spacing_nm,
                    local,
                },
                DofKey::Tie { tie, local } => DofKey::Tie { tie: tie - 1, local },
            };
            (old_keys.get(&key).copied(), old_keys.get(&behind).copied())
        })
        .collect()
}

/// Copy a state from the old window to the new by [`state_sources`]: with
/// the fallback if `ahead` (displacements), else zero (velocities and
/// accelerations: a merged span starts at rest); vehicles as they are.
fn carry_state(
    sources: &[(Option<usize>, Option<usize>)],
    from: &[f64],
    to: &mut [f64],
    vehicle_dof: usize,
    ahead: bool,
) {
    for (t, &(same, behind)) in to.iter_mut().zip(sources) {
        let source = same.or(if ahead { behind } else { None });
        *t = source.map_or(0.0, |i| from[i]);
    }
    let (old_n, new_n) = (from.len() - vehicle_dof, to.len() - vehicle_dof);
    to[new_n..].copy_from_slice(&from[old_n..]);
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

/// Whether every two wheels stand at least [`INFLUENCE_REACH`] decay
/// lengths `l = (E I dt^2 / m)^(1/4)` apart along the rail (module doc).
fn wheels_apart(track: &Track, wheels: &[ContactWheel], dt: f64) -> bool {
    let decay = decay_length(track, dt);
    (0..track.rails.len()).all(|rail| {
        let mut x: Vec<f64> = wheels
            .iter()
            .filter(|w| w.rail == rail)
            .map(|w| w.start)
            .collect();
        x.sort_by(f64::total_cmp);
        x.windows(2).all(|p| p[1] - p[0] >= INFLUENCE_REACH * decay)
    })
}

/// The rail's decay length within a step, `l = (E I dt^2 / m)^(1/4)`
/// (module doc).
fn decay_length(track: &Track, dt: f64) -> f64 {
    let rail = &track.spec.rail.section;
    (rail.bending_rigidity() * dt * dt / rail.mass_per_length()).powf(0.25)
}

/// Decay lengths from the leading wheel beyond which the track is clamped
/// in the selected inverse (module doc).
const INVERSE_REACH: f64 = 30.0;

/// Decay lengths beyond which wheels are taken as not loading each other
/// through the rail within a step: the response to a unit load there is
/// below `exp(-10)`, 5e-5, of its own, and it reaches the other wheel one
/// step later through `u*`.
const INFLUENCE_REACH: f64 = 10.0;

/// Scratch for the contact Newton iteration over `(P_w, M_w)`.
struct Newton {
    /// Rise (`[w][v][0..2]`: per unit P_v, per unit M_v) and tilt of the rail
    /// under wheel `w` relative to the wheel, `n_w x n_w x 4` (filled for
    /// the pairs of one group); the Jacobian and step of the largest group.
    compliance: Vec<[f64; 4]>,
    jacobian: Vec<f64>,
    step: Vec<f64>,
}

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
        let rails = track.rails.len();
        if let Some(r) = riders.iter().find(|r| r.rail >= rails) {
            return Err(SimError::NoSuchRail { rail: r.rail, rails });
        }
        // wheels are numbered rail by rail
        let mut riders = riders;
        riders.sort_by_key(|r| r.rail);
        let mut wheels = Vec::new();
        let mut offset = 0;
        for r in &riders {
            for (k, w) in r.vehicle.wheels.iter().enumerate() {
                let patch = r.contact.patch(w.radius, w.static_load);
                wheels.push(ContactWheel {
                    dof: offset + w.dof,
                    local: offset + w.dof,
                    rail: r.rail,
                    start: r.start + w.offset,
                    radius: w.radius,
                    static_load: w.static_load,
                    extended: patch.offsets.len() > 1,
                    patch,
                    defects: r.defects.get(k).cloned().unwrap_or_default(),
                });
            }
            offset += r.vehicle.dof();
        }
        check_time_step(&track, &wheels, dt)?;
        let nw = wheels.len();
        let empty = || SparseColMat::<usize, f64>::try_new_from_triplets(0, 0, &[]).expect("empty");
        let mut sim = Self {
            mass: empty(),
            damping: empty(),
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
            distance: 0.0,
            u: Vec::new(),
            v: Vec::new(),
            a: Vec::new(),
            rhs: Vec::new(),
            work: Vec::new(),
            trial: Vec::new(),
            zeros: Vec::new(),
            columns: Vec::new(),
            solved_influences: false,
            exact_influences: false,
            moments_needed: wheels.iter().any(|w| w.extended),
            inverse_start: 0,
            inverse_end: 0,
            inverse_covers: f64::INFINITY,
            groups: Vec::new(),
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
        sim.window = Some(Window {
            line,
            first,
            count: window_ties,
            shifts: 0,
        });
        Ok(sim)
    }

    /// Assemble the coupled system on `self.track`, factorise `K_eff`, size
    /// the buffers; with `previous` (the old window's track and first tie),
    /// carry the state across by freedom identity (module doc of the window).
    fn install_track(&mut self, previous: Option<(&Track, i64, i64)>) -> Result<(), SimError> {
        let track = &self.track;
        let n_track = track.dof();
        let n = n_track + self.vehicle_dof;
        let mut asm = Assembler::default();
        asm.add_matrix(Target::Mass, &track.matrices.mass);
        asm.add_matrix(Target::Damping, &track.matrices.damping);
        asm.add_matrix(Target::Stiffness, &track.matrices.stiffness);
        let mut load = vec![0.0; n];
        for (l, (g, o)) in load
            .iter_mut()
            .zip(track.gravity.iter().zip(&track.support_offset_load))
        {
            *l = g + o;
        }
        let mut offset = n_track;
        for r in &self.riders {
            let v = &r.vehicle;
            let links: Vec<Link> = (0..v.dof()).map(|i| Some(offset + i)).collect();
            for i in 0..v.dof() {
                asm.add_diagonal(Target::Mass, offset + i, v.mass[i]);
                load[offset + i] += v.load[i];
            }
            asm.add_block(Target::Stiffness, &links, |i, j| v.stiffness[i][j]);
            asm.add_block(Target::Damping, &links, |i, j| v.damping[i][j]);
            offset += v.dof();
        }
        for w in &mut self.wheels {
            w.dof = n_track + w.local;
        }
        let matrices = asm.finish(n);
        let k_eff_matrix = effective_stiffness(&matrices, self.dt)?;
        self.k_eff = Envelope::factorise(
            &k_eff_matrix,
            &vehicle_ranges(&self.riders, n_track).collect::<Vec<_>>(),
        )?;
        let mut supports = Supports::new(track, k_eff_matrix, &matrices.damping, self.dt);
        let (mut u, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if let Some((old, old_first, new_first)) = previous {
            let sources = state_sources(old, old_first, track, new_first);
            carry_state(&sources, &self.u, &mut u, self.vehicle_dof, true);
            carry_state(&sources, &self.v, &mut v, self.vehicle_dof, false);
            carry_state(&sources, &self.a, &mut a, self.vehicle_dof, false);
            // support states travel with their ties; a merged tie takes the
            // state of the tie behind it, as its displacements do
            let shift = (new_first - old_first) as usize;
            let old_n = self.supports.pad_active.len();
            for i in 0..supports.pad_active.len() {
                let j = (i + shift).min(old_n - 1);
                supports.pad_active[i] = self.supports.pad_active[j];
                supports.ballast_active[i] = self.supports.ballast_active[j];
            }
        }
        self.mass = matrices.mass;
        self.damping = matrices.damping;
        self.stiffness = matrices.stiffness;
        self.load = load;
        self.supports = supports;
        (self.u, self.v, self.a) = (u, v, a);
        for buffer in [&mut self.rhs, &mut self.work, &mut self.trial, &mut self.zeros] {
            buffer.clear();
            buffer.resize(n, 0.0);
        }
        self.solved_influences = self.exact_influences || !wheels_apart(&self.track, &self.wheels, self.dt);
        self.groups = if self.solved_influences {
            std::iter::once(0..self.wheels.len()).collect()
        } else {
            vehicle_ranges(&self.riders, 0)
                .map(|r| self.wheel_range(r))
                .collect()
        };
        let count = self.column_count();
        self.columns.clear();
        self.columns.resize(n * count, 0.0);
        self.select_inverse()?;
        self.apply_support_states()
    }

    /// The selected inverse the compliances are read from (module doc):
    /// each vehicle's block, and the track's from the rearmost wheel's
    /// element to [`INVERSE_REACH`] decay lengths and a margin ahead of the
    /// leading wheel, with the track beyond clamped: its effect on the
    /// compliances is below `exp(-30)`. The margin is a tie spacing (the
    /// most the vehicles run between window shifts, which take the inverse
    /// anew) or 10 decay lengths if more; on a track that does not move
    /// with them, the step takes the inverse anew once the leading wheel
    /// has run through the margin.
    fn select_inverse(&mut self) -> Result<(), SimError> {
        if self.solved_influences {
            return Ok(());
        }
        let (mut rear, mut front) = (usize::MAX, f64::NEG_INFINITY);
        for w in 0..self.wheels.len() {
            let x = self.wheel_x(w);
            front = front.max(x);
            let rail = &self.track.rails[self.wheels[w].rail];
            let (e, _) = rail.locate(x).ok_or_else(|| self.off_track(w))?;
            rear = rear.min(rail.element_links(e).iter().flatten().copied().min().unwrap_or(0));
        }
        let ties = self.track.spec.support.ties();
        let spacing = match ties {
            [a, b, ..] => b.x - a.x,
            _ => 0.0,
        };
        let margin = spacing.max(10.0 * self.decay_length());
        self.inverse_covers = front + margin;
        let reach = front + INVERSE_REACH * self.decay_length() + margin;
        self.inverse_end = self.rail_dofs_to(reach);
        self.inverse_start = rear.min(self.inverse_end);
        self.k_eff
            .select_inverse(self.inverse_start..self.inverse_end, self.inverse_end);
        for block in vehicle_ranges(&self.riders, self.track.dof()) {
            self.k_eff.select_inverse(block.clone(), block.end);
        }
        Ok(())
    }

    /// After supports between `from` and `to` (m) changed, the selected
    /// inverse anew where the change reaches: [`INVERSE_REACH`] decay
    /// lengths either side. The factor changes beyond, and so does the
    /// inverse, but by less than `exp(-30)` of the (already small) change a
    /// pad makes to `K_eff`: below rounding.
    fn update_inverse(&mut self, from: f64, to: f64) {
        let reach = INVERSE_REACH * self.decay_length();
        let (first_x, _) = self.track.rail_extent();
        let start = if from - reach <= first_x {
            0
        } else {
            self.rail_dofs_to(from - reach)
        };
        let end = self.rail_dofs_to(to + reach).min(self.inverse_end);
        let start = start.max(self.inverse_start);
        if start < end {
            self.k_eff.select_inverse(start..end, self.inverse_end);
        }
    }

    /// The freedoms numbered up to the rail element at `x` (clamped to the
    /// rails), that element's included on every rail: the track's numbering
    /// runs along it.
    fn rail_dofs_to(&self, x: f64) -> usize {
        let (first, last) = self.track.rail_extent();
        let x = x.clamp(first, last);
        let last_dof = |rail: &crate::model::assembly::BeamMesh| {
            let (e, _) = rail.locate(x).expect("inside the rail");
            rail.element_links(e).iter().flatten().copied().max().unwrap_or(0)
        };
        self.track.rails.iter().map(last_dof).max().unwrap_or(0) + 1
    }

    /// The rail's decay length within a step, `l = (E I dt^2 / m)^(1/4)`.
    fn decay_length(&self) -> f64 {
        decay_length(&self.track, self.dt)
    }

    /// The wheels (in the simulation's order) whose freedoms lie in the
    /// vehicle freedoms `local` (counted from the first vehicle's).
    fn wheel_range(&self, local: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let inside = |w: &ContactWheel| local.contains(&w.local);
        let first = self.wheels.iter().position(inside).unwrap_or(0);
        let count = self.wheels.iter().filter(|w| inside(w)).count();
        first..first + count
    }

    /// Move the window forward if the vehicles have passed its middle.
    fn follow_vehicles(&mut self) -> Result<(), SimError> {
        let Some(window) = &self.window else { return Ok(()) };
        let nw = self.wheels.len().max(1);
        let mean = (0..self.wheels.len()).map(|w| self.wheel_x(w)).sum::<f64>() / nw as f64;
        let target = window.line.tie_near(mean) - (window.count / 2) as i64;
        if target <= window.first {
            return Ok(());
        }
        let (old_first, count) = (window.first, window.count);
        let spec = window.line.window(target, count);
        let old = std::mem::replace(&mut self.track, Track::build(spec));
        self.install_track(Some((&old, old_first, target)))?;
        let window = self.window.as_mut().expect("checked above");
        window.first = target;
        window.shifts += 1;
        Ok(())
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

    /// Solves of `K_eff` a step (without lift-off's repeats): two with the
    /// influences read from the selected inverse, else one for `u*` and one
    /// per influence column.
    pub fn solves_per_step(&self) -> usize {
        if self.solved_influences {
            1 + self.column_count()
        } else {
            2
        }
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

    /// How many times the window has moved.
    pub fn window_shifts(&self) -> usize {
        self.window.as_ref().map_or(0, |w| w.shifts)
    }

    /// Static equilibrium (module doc), with every pad and ballast bed that
    /// the static loads would put in tension lifted off.
    fn settle(&mut self, riders: &[Rider]) -> Result<(), SimError> {
        self.supports.passes = 0;
        for _ in 0..MAX_SUPPORT_PASSES {
            let stiffness = self
                .track
                .static_stiffness(&self.supports.pad_active, &self.supports.ballast_active);
            self.settle_with(riders, &stiffness)?;
            self.trial.copy_from_slice(&self.u);
            if !self.update_support_states_with(false) {
                self.apply_support_states()?;
                return Ok(());
            }
        }
        Err(SimError::LiftOffNotSettled { time: 0.0 })
    }

    /// Static equilibrium for the current support states.
    fn settle_with(
        &mut self,
        riders: &[Rider],
        track_stiffness: &SparseColMat<usize, f64>,
    ) -> Result<(), SimError> {
        let n_track = self.track.dof();
        let mut k_track = SparseCholesky::factorise(track_stiffness)?;
        for _ in 0..50 {
            // the track under its weight and the current wheel loads
            self.work.fill(0.0);
            self.work[..n_track].copy_from_slice(&self.load[..n_track]);
            for w in 0..self.wheels.len() {
                self.contact_vector(w)?;
                for (l, b) in self.links[w][..8].iter().zip(&self.weights[w][..8]) {
                    if let Some(g) = l {
                        self.work[*g] += self.forces[w] * b;
                    }
                }
            }
            k_track.solve_in_place(&mut self.work[..n_track]);
            self.u[..n_track].copy_from_slice(&self.work[..n_track]);
            // each wheel at the overlap of its load, the rest on their springs
            for w in 0..self.wheels.len() {
                self.u[self.wheels[w].dof] = self.rail_under(w) - self.settled_overlap(w, self.forces[w]);
            }
            let mut offset = n_track;
            for r in riders {
                settle_vehicle(&r.vehicle, &mut self.u[offset..offset + r.vehicle.dof()])?;
                offset += r.vehicle.dof();
            }
            // wheel equilibrium: the contact force the vehicle needs
            let mut change = 0.0_f64;
            for w in 0..self.wheels.len() {
                let d = self.wheels[w].dof;
                let needed = row_dot(&self.stiffness, d, &self.u) - self.load[d];
                change = change.max((needed - self.forces[w]).abs() / self.wheels[w].static_load);
                self.forces[w] = needed;
            }
            if change < 1e-12 {
                return Ok(());
            }
        }
        Err(SimError::ContactNotConverged { time: 0.0 })
    }

    /// Contact position of wheel `w` now.
    pub fn wheel_x(&self, w: usize) -> f64 {
        self.wheels[w].start + self.distance
    }

    /// The tread's height above the point below wheel `w`'s axle at offset
    /// `s` ahead of it: the tread circle's rise and the tread's defects at
    /// that arc position.
    fn tread_at(&self, w: usize, s: f64) -> f64 {
        let wheel = &self.wheels[w];
        let r = wheel.radius;
        let arc = self.distance + r * (s / r).clamp(-1.0, 1.0).asin();
        circle_rise(s, r) + wheel.defects.iter().map(|d| d.depth(arc, r)).sum::<f64>()
    }

    /// Gap between the undeformed tread and rail at offset `s`: the tread's
    /// height and the rail's defects there.
    fn gap_at(&self, w: usize, s: f64) -> f64 {
        self.tread_at(w, s) + self.rail_depth_at(w, s)
    }

    /// Depth of the rail's defects at offset `s` ahead of wheel `w`.
    fn rail_depth_at(&self, w: usize, s: f64) -> f64 {
        let x = self.wheel_x(w) + s;
        self.rail_defects.iter().map(|d| d.depth(x)).sum()
    }

    /// The wheel's settled depth below the rail under it carrying `load`:
    /// the overlap below the axle that makes the patch carry `load`, found by
    /// bisection on the (monotone) patch force against a rigid rail.
    fn settled_overlap(&mut self, w: usize, load: f64) -> f64 {
        for i in 0..self.gap[w].len() {
            self.gap[w][i] = self.gap_at(w, self.wheels[w].patch.offsets[i]);
        }
        let patch = &self.wheels[w].patch;
        let gap = &self.gap[w];
        let delta = &mut self.overlap[w];
        let mut force_at = |d: f64| {
            for (o, g) in delta.iter_mut().zip(gap) {
                *o = d - g;
            }
            patch.forces(delta).force
        };
        let (mut lo, mut hi) = (-1e-2, 1e-2);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if force_at(mid) < load { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi)
    }

    fn rail_under(&self, w: usize) -> f64 {
        self.links[w][..8]
            .iter()
            .zip(&self.weights[w][..8])
            .map(|(l, b)| l.map_or(0.0, |g| -b * self.u[g]))
            .sum()
    }

    /// The error of wheel `w` off the rail.
    fn off_track(&self, w: usize) -> SimError {
        let (from, to) = self.track.rail_extent();
        SimError::OffTrack {
            wheel: w,
            x: self.wheel_x(w),
            from,
            to,
        }
    }

    /// Fill `links[w]`, `weights[w]` with the contact vector `b_w` at the
    /// wheel's current position.
    fn contact_vector(&mut self, w: usize) -> Result<(), SimError> {
        let x = self.wheel_x(w);
        let rail = &self.track.rails[self.wheels[w].rail];
        let Some((e, xi)) = rail.locate_near(x, self.element[w]) else {
            return Err(self.off_track(w));
        };
        let h = rail.element_length(e);
        let f = beam::shape_functions(xi, h);
        self.element[w] = e;
        let links = &mut self.links[w];
        links[..8].copy_from_slice(&rail.element_links(e));
        links[8] = Some(self.wheels[w].dof);
        for (b, a) in self.weights[w][..8].iter_mut().zip(f.alpha) {
            *b = -a;
        }
        self.weights[w][8] = 1.0;
        for (m, d) in self.moment_weights[w].iter_mut().zip(f.d_alpha) {
            *m = -2.0 / h * d;
        }
        Ok(())
    }

    /// Advance one time step: the contact forces and the state of every
    /// liftable support are solved within it (module doc).
    pub fn step(&mut self) -> Result<(), SimError> {
        let c = Newmark::new(self.dt);
        let v0 = self.speed_at(self.time);
        self.time += self.dt;
        self.speed = self.speed_at(self.time);
        self.distance += 0.5 * (v0 + self.speed) * self.dt;
        self.follow_vehicles()?;
        if !self.solved_influences && (0..self.wheels.len()).any(|w| self.wheel_x(w) > self.inverse_covers) {
            self.select_inverse()?;
        }
        self.supports.passes = 0;
        for _ in 0..MAX_SUPPORT_PASSES {
            self.trial_step(&c)?;
            if !self.update_support_states(&c) {
                self.commit(&c);
                return self.check_divergence();
            }
            self.apply_support_states()?;
        }
        Err(SimError::LiftOffNotSettled { time: self.time })
    }

    /// `u_n+1` into `self.trial` for the current support states.
    fn trial_step(&mut self, c: &Newmark) -> Result<(), SimError> {
        self.newmark_rhs(c);
        self.k_eff.solve_in_place(&mut self.rhs); // u*
        for w in 0..self.wheels.len() {
            self.contact_vector(w)?;
        }
        if self.solved_influences {
            self.solve_influences();
        }
        self.solve_contact()?;
        if self.solved_influences {
            self.add_own_columns();
            return Ok(());
        }
        // u_n+1 = u* + K_eff^-1 sum (P b + M m)
        self.work.fill(0.0);
        for w in 0..self.wheels.len() {
            scatter_weights(&mut self.work, &self.links[w], &self.weights[w], self.forces[w]);
            if self.wheels[w].extended {
                let m = self.moments[w];
                scatter_weights(&mut self.work, &self.links[w][..8], &self.moment_weights[w], m);
            }
        }
        self.k_eff.solve_in_place(&mut self.work);
        for ((t, r), d) in self.trial.iter_mut().zip(&self.rhs).zip(&self.work) {
            *t = r + d;
        }
        Ok(())
    }

    /// `r = F + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a)` into
    /// `self.rhs`, column by column of `M` and `C` in one pass.
    fn newmark_rhs(&mut self, c: &Newmark) {
        self.rhs.copy_from_slice(&self.load);
        let (m, d) = (self.mass.as_ref(), self.damping.as_ref());
        let (m_ptr, m_row, m_val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
        let (d_ptr, d_row, d_val) = (d.symbolic().col_ptr(), d.symbolic().row_idx(), d.val());
        for j in 0..self.u.len() {
            let (u, v, a) = (self.u[j], self.v[j], self.a[j]);
            let inertial = c.a0 * u + c.a2 * v + c.a3 * a;
            let viscous = c.a1 * u + c.a4 * v + c.a5 * a;
            for p in m_ptr[j]..m_ptr[j + 1] {
                self.rhs[m_row[p]] += m_val[p] * inertial;
            }
            for p in d_ptr[j]..d_ptr[j + 1] {
                self.rhs[d_row[p]] += d_val[p] * viscous;
            }
        }
    }

    /// Each wheel's `g_w = K_eff^-1 b_w` in column `w`, and its
    /// `h_w = K_eff^-1 m_w` in column `n_w + w` if any patch has extent.
    fn solve_influences(&mut self) {
        let (n, nw) = (self.u.len(), self.wheels.len());
        self.columns.fill(0.0);
        for w in 0..nw {
            scatter_weights(
                &mut self.columns[w * n..(w + 1) * n],
                &self.links[w],
                &self.weights[w],
                1.0,
            );
            if self.wheels[w].extended {
                scatter_weights(
                    &mut self.columns[(nw + w) * n..(nw + w + 1) * n],
                    &self.links[w][..8],
                    &self.moment_weights[w],
                    1.0,
                );
            }
        }
        let count = self.column_count();
        self.k_eff.solve_columns_in_place(&mut self.columns, count);
    }

    /// `u_n+1 = u* + sum (P g + M h)` from the solved influences.
    fn add_own_columns(&mut self) {
        let (n, nw) = (self.u.len(), self.wheels.len());
        self.trial.copy_from_slice(&self.rhs);
        for w in 0..nw {
            let force = self.forces[w];
            for (t, c) in self.trial.iter_mut().zip(&self.columns[w * n..(w + 1) * n]) {
                *t += force * c;
            }
            if self.wheels[w].extended {
                let moment = self.moments[w];
                for (t, c) in self
                    .trial
                    .iter_mut()
                    .zip(&self.columns[(nw + w) * n..(nw + w + 1) * n])
                {
                    *t += moment * c;
                }
            }
        }
    }

    /// Influence columns when solved: one force column per wheel, and as
    /// many moment columns if any patch has extent; none otherwise.
    fn column_count(&self) -> usize {
        if !self.solved_influences {
            return 0;
        }
        self.wheels.len() * if self.moments_needed { 2 } else { 1 }
    }

    /// Column `k` of the influence vectors.
    fn column(&self, k: usize) -> &[f64] {
        let n = self.u.len();
        &self.columns[k * n..(k + 1) * n]
    }

    /// Accept the trial: accelerations, velocities, displacements.
    fn commit(&mut self, c: &Newmark) {
        for i in 0..self.u.len() {
            let u_new = self.trial[i];
            let a_new = c.a0 * (u_new - self.u[i]) - c.a2 * self.v[i] - c.a3 * self.a[i];
            self.v[i] += self.dt * ((1.0 - NEWMARK_GAMMA) * self.a[i] + NEWMARK_GAMMA * a_new);
            self.a[i] = a_new;
            self.u[i] = u_new;
        }
    }

    /// Open the supports the trial puts in tension and close those it would
    /// compress (eqs 2.35-2.36); whether any changed. A pad or ballast bed is
    /// a unilateral spring-damper: in contact exactly when its force
    /// `k delta + c delta'` at the trial's displacements and velocities (zero
    /// velocities for a static solution) is compressive, which leaves a
    /// penetrated but fast-separating support open, as it should be.
    fn update_support_states_with(&mut self, velocity_known: bool) -> bool {
        if !self.lift_off {
            return false;
        }
        // a dead band of 1e-4 static loads (8.5 N for 85 kN) keeps a support
        // at the edge of contact from flipping to and fro; once supports go
        // one at a time, it doubles every pass, so that a cycle among
        // supports near zero force (an empty wheel landing after a flat)
        // ends with them as they are
        let widening = self.supports.passes.saturating_sub(ONE_AT_A_TIME_AFTER).min(60) as i32;
        let tolerance =
            1e-4 * self.wheels.iter().map(|w| w.static_load).fold(1.0, f64::max) * 2f64.powi(widening);
        let velocity: &[f64] = if velocity_known { &self.work } else { &self.zeros };
        let n = self.supports.pad_active.len();
        // how far each support is from its state's condition (> 0: flip it)
        let violation = |force: f64, active: bool| {
            if active {
                -force - tolerance
            } else {
                force - tolerance
            }
        };
        let mut candidates = std::mem::take(&mut self.supports.candidates);
        candidates.clear();
        for i in 0..n {
            if self.track.support_tie(i).pad.stiffness > 0.0 {
                let active = self.supports.pad_active[i];
                let force = self.track.pad_force(i, &self.trial, velocity);
                candidates.push((violation(force, active), i));
            }
        }
        // pads first: a tie freed of its rail bears on the ballast again
        let mut changed = flip(
            &mut candidates,
            &mut self.supports.pad_active,
            &mut self.supports.passes,
        );
        if !changed {
            candidates.clear();
            for i in (0..n).filter(|&i| self.supports.ballast[i].is_some()) {
                let active = self.supports.ballast_active[i];
                let force = self.track.ballast_force(i, &self.trial, velocity);
                // at rest a tie freed of its rail lies on its bed: it cannot float
                let floating = !velocity_known && active && !self.supports.pad_active[i];
                if !floating {
                    candidates.push((violation(force, active), i));
                }
            }
            changed = flip(
                &mut candidates,
                &mut self.supports.ballast_active,
                &mut self.supports.passes,
            );
        }
        self.supports.candidates = candidates;
        changed
    }

    /// [`Self::update_support_states_with`] at the trial's velocities.
    fn update_support_states(&mut self, c: &Newmark) -> bool {
        for i in 0..self.u.len() {
            self.work[i] = c.a1 * (self.trial[i] - self.u[i]) - c.a4 * self.v[i] - c.a5 * self.a[i];
        }
        self.update_support_states_with(true)
    }

    /// Take the open supports out of `K_eff` and `C` and refactorise.
    fn apply_support_states(&mut self) -> Result<(), SimError> {
        let Some((first, from, to)) = self.supports.first_change(&self.track) else {
            return Ok(());
        };
        self.supports.apply(&mut self.damping);
        self.k_eff.refactorise_from(&self.supports.k_eff, first)?;
        if first < self.inverse_end && !self.solved_influences {
            self.update_inverse(from, to);
        }
        Ok(())
    }

    /// Whether the pad (rail on tie) at tie `i` is in contact.
    pub fn pad_in_contact(&self, i: usize) -> bool {
        self.supports.pad_active[i]
    }

    /// Whether the ballast under tie `i` is in contact.
    pub fn ballast_in_contact(&self, i: usize) -> bool {
        self.supports.ballast_active[i]
    }

    /// Newton's method on `(P_w, M_w) = patch forces(overlaps)` (module
    /// doc), group by group: wheels of different groups do not load each
    /// other within the step.
    fn solve_contact(&mut self) -> Result<(), SimError> {
        self.prepare_contact();
        for g in 0..self.groups.len() {
            self.solve_group_contact(self.groups[g].clone())?;
        }
        self.finish_contact();
        Ok(())
    }

    /// Newton's method on one group's wheels.
    fn solve_group_contact(&mut self, group: std::ops::Range<usize>) -> Result<(), SimError> {
        let nw = self.wheels.len();
        let size = 2 * group.len();
        let scale = self.wheels.iter().map(|w| w.static_load).fold(1.0, f64::max);
        for _ in 0..60 {
            let mut worst = 0.0_f64;
            for (i, w) in group.clone().enumerate() {
                let f = self.patch_forces(w, group.clone());
                let (rp, rm) = (self.forces[w] - f.force, self.moments[w] - f.moment);
                worst = worst.max(rp.abs()).max(rm.abs() / 0.1);
                self.newton.step[2 * i] = -rp;
                self.newton.step[2 * i + 1] = -rm;
                for (j, v) in group.clone().enumerate() {
                    let [a, b, c, d] = self.newton.compliance[w * nw + v];
                    let jac = &mut self.newton.jacobian;
                    let unit = if i == j { 1.0 } else { 0.0 };
                    jac[(2 * i) * size + 2 * j] = unit - (f.dforce.0 * a + f.dforce.1 * c);
                    jac[(2 * i) * size + 2 * j + 1] = -(f.dforce.0 * b + f.dforce.1 * d);
                    jac[(2 * i + 1) * size + 2 * j] = -(f.dmoment.0 * a + f.dmoment.1 * c);
                    jac[(2 * i + 1) * size + 2 * j + 1] = unit - (f.dmoment.0 * b + f.dmoment.1 * d);
                }
            }
            if worst <= 1e-10 * scale {
                return Ok(());
            }
            dense::solve(
                &mut self.newton.jacobian[..size * size],
                &mut self.newton.step[..size],
                size,
            )
            .map_err(|e| SimError::Diverged {
                time: self.time,
                what: format!("the contact Newton's Jacobian: {e}"),
            })?;
            for (i, w) in group.clone().enumerate() {
                self.forces[w] = (self.forces[w] + self.newton.step[2 * i]).max(0.0);
                self.moments[w] += self.newton.step[2 * i + 1];
            }
        }
        Err(SimError::ContactNotConverged { time: self.time })
    }

    /// Gaps and free overlaps along every patch, and the compliances
    /// within each group.
    fn prepare_contact(&mut self) {
        let nw = self.wheels.len();
        for w in 0..nw {
            let x = self.wheel_x(w);
            let wheel_u = self.rhs[self.wheels[w].dof];
            for i in 0..self.gap[w].len() {
                let s = self.wheels[w].patch.offsets[i];
                self.tread[w][i] = self.tread_at(w, s);
                self.gap[w][i] = self.tread[w][i] + self.rail_depth_at(w, s);
                let rail = self.track.rails[self.wheels[w].rail]
                    .displacement_near(x + s, self.element[w], &self.rhs)
                    .unwrap_or(f64::NAN);
                self.free[w][i] = rail - wheel_u - self.gap[w][i];
            }
        }
        for g in 0..self.groups.len() {
            for w in self.groups[g].clone() {
                for v in self.groups[g].clone() {
                    self.newton.compliance[w * nw + v] = if self.solved_influences {
                        self.solved_compliance(w, v)
                    } else {
                        self.selected_compliance(w, v)
                    };
                }
            }
        }
    }

    /// Rise and tilt under `w` per unit `P_v`, `M_v` from the solved
    /// influences of `v`.
    fn solved_compliance(&self, w: usize, v: usize) -> [f64; 4] {
        let g = self.column(v);
        let h = self.wheels[v]
            .extended
            .then(|| self.column(self.wheels.len() + v));
        let rise = |x: Option<&[f64]>| x.map_or(0.0, |x| -self.dot_b(w, x));
        let tilt = |x: Option<&[f64]>| match x {
            Some(x) if self.wheels[w].extended => -self.dot_m(w, x),
            _ => 0.0,
        };
        [rise(Some(g)), rise(h), tilt(Some(g)), tilt(h)]
    }

    /// Rise and tilt under `w` per unit `P_v`, `M_v` from the selected
    /// inverse: on `w`'s own rail element and wheel, or, for another wheel of
    /// its vehicle, through the vehicle's freedoms alone.
    fn selected_compliance(&self, w: usize, v: usize) -> [f64; 4] {
        let z = |i: usize, j: usize| {
            self.k_eff
                .inverse(i, j)
                .expect("a rail element's and a vehicle's freedoms lie inside the envelope")
        };
        let wheel_pair = z(self.wheels[w].dof, self.wheels[v].dof);
        if w != v {
            return [-wheel_pair, 0.0, 0.0, 0.0];
        }
        let (links, b, m) = (&self.links[w], &self.weights[w], &self.moment_weights[w]);
        let (mut bzb, mut bzm, mut mzm) = (wheel_pair, 0.0, 0.0);
        for i in 0..8 {
            let Some(gi) = links[i] else { continue };
            for j in 0..8 {
                let Some(gj) = links[j] else { continue };
                let zij = z(gi, gj);
                bzb += b[i] * zij * b[j];
                bzm += b[i] * zij * m[j];
                mzm += m[i] * zij * m[j];
            }
        }
        if self.wheels[w].extended {
            [-bzb, -bzm, -bzm, -mzm]
        } else {
            [-bzb, 0.0, 0.0, 0.0]
        }
    }

    /// Patch forces of wheel `w` for the current `(P, M)` of its group,
    /// leaving the overlaps in `self.overlap[w]`.
    fn patch_forces(
        &mut self,
        w: usize,
        group: std::ops::Range<usize>,
    ) -> crate::model::contact::PatchForces {
        let nw = self.wheels.len();
        let (mut rise, mut tilt) = (0.0, 0.0);
        for v in group {
            let [a, b, c, d] = self.newton.compliance[w * nw + v];
            rise += a * self.forces[v] + b * self.moments[v];
            tilt += c * self.forces[v] + d * self.moments[v];
        }
        let offsets = &self.wheels[w].patch.offsets;
        for ((o, f), s) in self.overlap[w].iter_mut().zip(&self.free[w]).zip(offsets) {
            *o = f + rise + s * tilt;
        }
        self.wheels[w].patch.forces(&self.overlap[w])
    }

    /// Longitudinal forces (eq 2.43) and the work they consume over the step.
    fn finish_contact(&mut self) {
        for w in 0..self.wheels.len() {
            let f = self.wheels[w]
                .patch
                .longitudinal_force(&self.overlap[w], &self.tread[w]);
            self.longitudinal[w] = f;
            self.work_done[w] += f * self.speed * self.dt;
        }
    }

    fn dot_m(&self, w: usize, x: &[f64]) -> f64 {
        self.links[w][..8]
            .iter()
            .zip(&self.moment_weights[w])
            .map(|(l, m)| l.map_or(0.0, |g| m * x[g]))
            .sum()
    }

    fn dot_b(&self, w: usize, x: &[f64]) -> f64 {
        self.links[w]
            .iter()
            .zip(&self.weights[w])
            .map(|(l, b)| l.map_or(0.0, |g| b * x[g]))
            .sum()
    }

    fn check_divergence(&mut self) -> Result<(), SimError> {
        let limit = 1.0; // a metre of displacement is no railway
        if let Some((i, u)) = self
            .u
            .iter()
            .enumerate()
            .find(|(_, u)| !u.is_finite() || u.abs() > limit)
        {
            return Err(SimError::Diverged {
                time: self.time,
                what: format!("displacement of freedom {i} is {u:e} m"),
            });
        }
        self.steps_since_energy_check += 1;
        if self.steps_since_energy_check >= ENERGY_CHECK_INTERVAL {
            self.steps_since_energy_check = 0;
            let kinetic = self.kinetic_energy();
            let bound = self.forward_kinetic_energy() + ENERGY_MARGIN_J;
            if kinetic.is_nan() || kinetic > bound {
                return Err(SimError::Diverged {
                    time: self.time,
                    what: format!(
                        "vertical kinetic energy {kinetic:e} J exceeds the vehicles' forward kinetic energy {bound:e} J, its only source"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Kinetic energy of the vertical motion, `v^T M v / 2` (J).
    pub fn kinetic_energy(&mut self) -> f64 {
        self.work.fill(0.0);
        add_product(&mut self.work, &self.mass, &self.v);
        0.5 * self.work.iter().zip(&self.v).map(|(a, b)| a * b).sum::<f64>()
    }

    /// Kinetic energy of the vehicles' forward motion (J).
    fn forward_kinetic_energy(&self) -> f64 {
        let mass: f64 = self
            .riders
            .iter()
            .map(|r| r.vehicle.mass.iter().sum::<f64>())
            .sum();
        0.5 * mass * self.speed * self.speed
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
    /// less its weight).
    pub fn bearing_force(&self, w: usize) -> f64 {
        let d = self.wheels[w].dof;
        let elastic = row_dot(&self.stiffness, d, &self.u) + row_dot(&self.damping, d, &self.v);
        elastic - (self.load[d] + diagonal(&self.mass, d) * crate::model::track::GRAVITY)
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

/// One rail of a [`Simulation`] and the wheels on it (numbered from 0 on
/// the rail): what an observer of the rail reads. A track of independent
/// rails has one rail, and its view shows every wheel.
pub struct RailView<'a> {
    sim: &'a Simulation,
    rail: usize,
    wheels: std::ops::Range<usize>,
}

impl RailView<'_> {
    /// The rail's index in the track.
    pub fn index(&self) -> usize {
        self.rail
    }

    /// Time since the start (s).
    pub fn time(&self) -> f64 {
        self.sim.time
    }

    /// The track being run over (read the rail with [`Self::index`]).
    pub fn track(&self) -> &Track {
        &self.sim.track
    }

    /// Displacements, velocities and accelerations of every freedom.
    pub fn state(&self) -> (&[f64], &[f64], &[f64]) {
        self.sim.state()
    }

    /// Number of wheels on the rail.
    pub fn wheel_count(&self) -> usize {
        self.wheels.len()
    }

    /// Contact position of the rail's wheel `w`.
    pub fn wheel_x(&self, w: usize) -> f64 {
        self.sim.wheel_x(self.wheels.start + w)
    }

    /// Contact force of each of the rail's wheels (N).
    pub fn contact_forces(&self) -> &[f64] {
        &self.sim.forces[self.wheels.clone()]
    }

    /// Geometric longitudinal force of each of the rail's wheels (N).
    pub fn longitudinal_forces(&self) -> &[f64] {
        &self.sim.longitudinal[self.wheels.clone()]
    }

    /// Work each of the rail's wheels' longitudinal force has consumed (J).
    pub fn longitudinal_work(&self) -> &[f64] {
        &self.sim.work_done[self.wheels.clone()]
    }

    /// The global freedom of the rail's wheel `w`.
    pub fn wheel_dof(&self, w: usize) -> usize {
        self.sim.wheel_dof(self.wheels.start + w)
    }

    /// Bearing force on the rail's wheel `w` ([`Simulation::bearing_force`]).
    pub fn bearing_force(&self, w: usize) -> f64 {
        self.sim.bearing_force(self.wheels.start + w)
    }

    /// Rail displacement field at `x` (m), or `None` off the rail.
    pub fn rail_field(&self, x: f64, u: &[f64]) -> Option<crate::model::beam::BeamField> {
        self.sim.track.rail_field(self.rail, x, u)
    }
}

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

/// Flip the supports whose `(violation, index)` is positive: all of them, or
/// only the worst after [`ONE_AT_A_TIME_AFTER`] passes. Whether any flipped.
fn flip(candidates: &mut [(f64, usize)], active: &mut [bool], passes: &mut usize) -> bool {
    candidates.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    let violated = candidates.iter().take_while(|c| c.0 > 0.0);
    let take = if *passes >= ONE_AT_A_TIME_AFTER {
        1
    } else {
        usize::MAX
    };
    let mut any = false;
    for &(_, i) in violated.take(take) {
        active[i] = !active[i];
        any = true;
    }
    if any {
        *passes += 1;
    }
    any
}

/// Newmark's integration constants for a step `dt`.
struct Newmark {
    a0: f64,
    a1: f64,
    a2: f64,
    a3: f64,
    a4: f64,
    a5: f64,
}

impl Newmark {
    fn new(dt: f64) -> Self {
        let (b, g) = (NEWMARK_BETA, NEWMARK_GAMMA);
        Self {
            a0: 1.0 / (b * dt * dt),
            a1: g / (b * dt),
            a2: 1.0 / (b * dt),
            a3: 1.0 / (2.0 * b) - 1.0,
            a4: g / b - 1.0,
            a5: dt / 2.0 * (g / b - 2.0),
        }
    }
}

/// Where one support's entries sit in the stored values of `K_eff` and `C`.
#[derive(Default)]
struct Placed {
    k_eff: Vec<(usize, f64)>,
    damping: Vec<(usize, f64)>,
    /// The first freedom the support's entries touch.
    first_dof: usize,
}

/// The liftable supports: their states and entries, and `K_eff` with the
/// open ones taken out.
struct Supports {
    /// Passes made in the current step (or static solution).
    passes: usize,
    /// Scratch: `(violation, tie)` of the supports being judged.
    candidates: Vec<(f64, usize)>,
    pad_active: Vec<bool>,
    ballast_active: Vec<bool>,
    pads: Vec<Placed>,
    ballast: Vec<Option<Placed>>,
    k_eff: SparseColMat<usize, f64>,
    /// The states `k_eff` was last built with.
    built_pad_active: Vec<bool>,
    built_ballast_active: Vec<bool>,
}

impl Supports {
    fn empty() -> Self {
        let empty = SparseColMat::<usize, f64>::try_new_from_triplets(0, 0, &[]).expect("empty");
        Self {
            passes: 0,
            candidates: Vec::new(),
            pad_active: Vec::new(),
            ballast_active: Vec::new(),
            pads: Vec::new(),
            ballast: Vec::new(),
            k_eff: empty,
            built_pad_active: Vec::new(),
            built_ballast_active: Vec::new(),
        }
    }

    fn new(
        track: &Track,
        k_eff: SparseColMat<usize, f64>,
        damping: &SparseColMat<usize, f64>,
        dt: f64,
    ) -> Self {
        let a1 = Newmark::new(dt).a1;
        let place = |b: &crate::model::track::Block| {
            let mut p = Placed {
                first_dof: usize::MAX,
                ..Placed::default()
            };
            for &(r, c, _) in b.stiffness.iter().chain(&b.damping) {
                p.first_dof = p.first_dof.min(r).min(c);
            }
            for &(r, c, v) in &b.stiffness {
                p.k_eff.extend(value_index(&k_eff, r, c).map(|i| (i, v)));
            }
            for &(r, c, v) in &b.damping {
                p.k_eff.extend(value_index(&k_eff, r, c).map(|i| (i, a1 * v)));
                p.damping.extend(value_index(damping, r, c).map(|i| (i, v)));
            }
            p
        };
        let n = track.supports.len();
        Self {
            passes: 0,
            candidates: Vec::with_capacity(n),
            pad_active: vec![true; n],
            ballast_active: vec![true; n],
            pads: track.supports.iter().map(|s| place(&s.pad)).collect(),
            ballast: track
                .supports
                .iter()
                .map(|s| s.ballast.as_ref().map(place))
                .collect(),
            k_eff,
            built_pad_active: vec![true; n],
            built_ballast_active: vec![true; n],
        }
    }

    /// Where the present states differ from those `k_eff` was last built
    /// with, if anywhere: the first freedom whose row of `K_eff` differs,
    /// and the first and last position (m) of the supports changed.
    fn first_change(&self, track: &Track) -> Option<(usize, f64, f64)> {
        let changed = |now: &[bool], built: &[bool], i: usize| now[i] != built[i];
        let pads = (0..self.pads.len())
            .filter(|&i| changed(&self.pad_active, &self.built_pad_active, i))
            .map(|i| (i, self.pads[i].first_dof));
        let ballast = (0..self.ballast.len())
            .filter(|&i| changed(&self.ballast_active, &self.built_ballast_active, i))
            .filter_map(|i| self.ballast[i].as_ref().map(|p| (i, p.first_dof)));
        pads.chain(ballast).fold(None, |change, (i, dof)| {
            let x = track.ties[i].x;
            Some(match change {
                None => (dof, x, x),
                Some((first, from, to)) => (first.min(dof), from.min(x), to.max(x)),
            })
        })
    }

    /// Take out of `K_eff` and `damping` the entries of the supports that
    /// opened since they were last built, and put back those of the
    /// supports that closed (the rest are as they were: rounding apart, the
    /// matrices with every open support taken out).
    fn apply(&mut self, damping: &mut SparseColMat<usize, f64>) {
        let (k, c) = (self.k_eff.val_mut(), damping.val_mut());
        let mut update = |p: &Placed, now: bool| {
            let sign = if now { 1.0 } else { -1.0 };
            for &(i, v) in &p.k_eff {
                k[i] += sign * v;
            }
            for &(i, v) in &p.damping {
                c[i] += sign * v;
            }
        };
        for (i, p) in self.pads.iter().enumerate() {
            if self.pad_active[i] != self.built_pad_active[i] {
                update(p, self.pad_active[i]);
            }
        }
        for (i, p) in self.ballast.iter().enumerate() {
            if let Some(p) = p
                .as_ref()
                .filter(|_| self.ballast_active[i] != self.built_ballast_active[i])
            {
                update(p, self.ballast_active[i]);
            }
        }
        self.built_pad_active.copy_from_slice(&self.pad_active);
        self.built_ballast_active.copy_from_slice(&self.ballast_active);
    }
}

/// Refuse a step coarser than a tenth of the contact resonance period. The
/// resonance is the linearised contact stiffness `K_H` (eq 1.2) on the rail's
/// equivalent mass for a point spring, `3 m_r (E I / K_H)^(1/3)` (eq 3.9's
/// form with `K_H` for `K_e`); the wheel, far heavier, barely moves.
fn check_time_step(track: &Track, wheels: &[ContactWheel], dt: f64) -> Result<(), SimError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SolverError::BadTimeStep(dt).into());
    }
    let rail = &track.spec.rail.section;
    for (i, w) in wheels.iter().enumerate() {
        let c_h = w.patch.model.hertz_constant();
        let k_h = 1.5 * c_h * crate::model::contact::static_overlap(c_h, w.static_load).sqrt(); // eq 1.2
        let m_eq = 3.0 * rail.mass_per_length() * (rail.bending_rigidity() / k_h).cbrt();
        let frequency = (k_h / m_eq).sqrt() / (2.0 * std::f64::consts::PI);
        let limit = 0.1 / frequency;
        if dt > limit {
            return Err(SimError::TimeStepTooCoarse {
                dt,
                frequency,
                wheel: i,
                limit,
            });
        }
    }
    Ok(())
}

/// Settle a vehicle's non-wheel freedoms on their springs, wheels held; a
/// vehicle whose springs leave a freedom unrestrained is refused.
fn settle_vehicle(v: &Vehicle, u: &mut [f64]) -> Result<(), SimError> {
    let wheel: Vec<bool> = (0..v.dof())
        .map(|i| v.wheels.iter().any(|w| w.dof == i))
        .collect();
    let rest: Vec<usize> = (0..v.dof()).filter(|&i| !wheel[i]).collect();
    let n = rest.len();
    if n == 0 {
        return Ok(());
    }
    let mut a = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    for (r, &i) in rest.iter().enumerate() {
        b[r] = v.load[i];
        for j in 0..v.dof() {
            if wheel[j] {
                b[r] -= v.stiffness[i][j] * u[j];
            }
        }
        for (c, &j) in rest.iter().enumerate() {
            a[r * n + c] = v.stiffness[i][j];
        }
    }
    dense::solve(&mut a, &mut b, n).map_err(SimError::Unrestrained)?;
    for (r, &i) in rest.iter().enumerate() {
        u[i] = b[r];
    }
    Ok(())
}

/// `(K u)_row` for a complete symmetric sparse K (column `row` = row `row`).
fn row_dot(k: &SparseColMat<usize, f64>, row: usize, u: &[f64]) -> f64 {
    let k = k.as_ref();
    let (ptr, idx, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    (ptr[row]..ptr[row + 1]).map(|p| val[p] * u[idx[p]]).sum()
}

/// The diagonal entry `(i, i)` of a sparse matrix.
fn diagonal(m: &SparseColMat<usize, f64>, i: usize) -> f64 {
    let m = m.as_ref();
    let (ptr, idx, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    (ptr[i]..ptr[i + 1])
        .filter(|&p| idx[p] == i)
        .map(|p| val[p])
        .sum()
}

/// `y += A x` for a sparse matrix in compressed columns.
fn add_product(y: &mut [f64], a: &SparseColMat<usize, f64>, x: &[f64]) {
    let a = a.as_ref();
    let (ptr, idx, val) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    for (j, xj) in x.iter().enumerate() {
        if *xj != 0.0 {
            for p in ptr[j]..ptr[j + 1] {
                y[idx[p]] += val[p] * xj;
            }
        }
    }
}
