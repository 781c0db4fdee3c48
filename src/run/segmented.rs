//! Segmented passes: a long train run as groups of cars, each in a short
//! moving window of its own, stitched into one pass.
//!
//! A wheel loads the rail within a few decay lengths (about 1 m) of it, and
//! one car's wheels reach the next car's only across their coupling. So the
//! train is cut at couplings into groups of cars ([`Plan`]). Each group runs
//! over the same line in its own window (section 2.4.2), its cars' trucks
//! with the nearest trucks ([`Cut::guard_trucks`]) of each neighbouring group carried
//! along as guards, so that the rail about each cut is loaded as in the
//! whole train. A group's run starts, settled in static equilibrium as the
//! whole train's does, [`Cut::run_in_m`] before it is first needed, so that its
//! wheels reach the site past their start's transient.
//!
//! The pass is stitched in time at the couplings. At observation `k` (time
//! `k dt`) the front coupler is at `F_k = F_0 + k v dt`; a point `x` of the
//! site (a sensor's centre, a station of the scene's rail shape) is then
//! `F_k - x` behind it, inside one group's span of couplers `[C_g, C_g+1)`
//! (the first group's reaching forward and the last's back without end),
//! and that group's run gives its value. Each wheel's truth comes from its
//! own group's run. The stitched physical signals go through the site's one
//! measurement chain ([`Daq::observe_values`]), so the filters and the noise
//! run on as in a whole-train run. The groups are stitched in the train's
//! order whatever order they finish in, so the pass is the same numbers on
//! any number of threads; a shard of an array job runs its share of the
//! groups and stores their pieces ([`pieces`]), and the pass stitched from
//! them is the same too. Outside its group's run a wheel's truth
//! (contact force, rail displacement) is NaN, its position the train's and
//! its displacement in the scene zero; its extremes are over its group's
//! run.

use super::observers::RailObserver;
use super::{PassError, RunControl, STRETCH_S};
use crate::instrument::{Daq, DaqSamples, Sensor, read_sensors};
use crate::model::irregularity::RailDefect;
use crate::model::track::Line;
use crate::record::Sink;
use crate::sim::RailView;
use crate::sim::train::{self, Cut, Part, Pass, PlacedWheel, RailRun, Train, TrainRun};
use crate::sim::truth::{Observer, Stretch, TraceBlock, WheelExtremes, wheel_truth};
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::Ordering;

pub mod pieces;

/// One group of a segmented pass.
#[derive(Clone, Debug)]
pub struct Group {
    /// Its cars (counted from 0).
    pub cars: Range<usize>,
    /// Its trucks with the guards, and where the train is when it starts.
    pub part: Part,
    /// The stretch of the train it is stitched from: distances behind the
    /// front coupler, from its first car's front coupler to its last's rear
    /// one (without end at the train's ends).
    pub span: [f64; 2],
    /// The observation its run starts at (its settled start).
    pub start: usize,
    /// The observations it gives to the pass.
    pub owned: Range<usize>,
    /// Its window.
    pub pass: Pass,
}

impl Group {
    /// The steps its run takes.
    pub fn steps(&self) -> usize {
        self.owned.end.saturating_sub(self.start + 1)
    }
}

/// The groups of a segmented pass and how its time runs.
#[derive(Clone, Debug)]
pub struct Plan {
    pub groups: Vec<Group>,
    /// The front coupler's position at the start (m).
    front: f64,
    /// The train's advance a step (m).
    advance: f64,
}

impl Plan {
    /// `groups` groups, cut as `cut` says, of the train of `cx` on `pass`
    /// for `steps` steps, the stitched points lying within `reach` (m).
    pub fn new(cx: &Context, pass: &Pass, groups: usize, cut: Cut, reach: [f64; 2], steps: usize) -> Self {
        let (train, line) = (cx.train, cx.line);
        let advance = cx.speed * cx.dt;
        let front = pass.lead_x + train.lead_axle_offset();
        let couplers = train.coupler_offsets();
        let truck_cars = train.truck_cars();
        let cars = train.cars.len();
        let run_in = (cut.run_in_m / advance).ceil() as usize;
        let groups = (0..groups)
            .map(|g| {
                let cars = g * cars / groups..(g + 1) * cars / groups;
                let first = truck_cars.partition_point(|&c| c < cars.start);
                let last = truck_cars.partition_point(|&c| c < cars.end);
                let trucks =
                    first.saturating_sub(cut.guard_trucks)..(last + cut.guard_trucks).min(truck_cars.len());
                let span = [
                    if g == 0 {
                        f64::NEG_INFINITY
                    } else {
                        couplers[cars.start]
                    },
                    if g + 1 == groups {
                        f64::INFINITY
                    } else {
                        couplers[cars.end]
                    },
                ];
                // F_k in [reach_0 + span_0, reach_1 + span_1), two steps to spare
                let from = ((reach[0] + span[0] - front) / advance).ceil() - 2.0;
                let to = ((reach[1] + span[1] - front) / advance).floor() + 2.0;
                let owned = (from.clamp(0.0, (steps + 1) as f64) as usize)
                    ..(to.clamp(-1.0, steps as f64) + 1.0) as usize;
                let start = owned.start.saturating_sub(run_in);
                Group {
                    pass: pass.for_trucks(train, line, &trucks),
                    part: Part {
                        trucks,
                        rolled: start as f64 * advance,
                    },
                    cars,
                    span,
                    start,
                    owned,
                }
            })
            .collect();
        Self {
            groups,
            front,
            advance,
        }
    }

    /// The group whose cars are over `x` at observation `k`.
    fn owner(&self, k: usize, x: f64) -> usize {
        let behind = self.front + k as f64 * self.advance - x;
        self.groups
            .partition_point(|g| g.span[1] <= behind)
            .min(self.groups.len() - 1)
    }
}

/// What one rail of a group's run gives the pass.
#[derive(Clone, Debug, Default)]
struct RailPiece {
    /// Its core wheels, as the whole rail numbers them.
    wheels: Range<usize>,
    /// Each sensor's physical value, a row per owned observation.
    physical: Vec<f64>,
    /// Per owned observation, its core wheels' truth (`times` and
    /// `shapes` unused).
    truth: TraceBlock,
    /// The scene's rail shape at the owned observations that take one.
    shapes: Vec<(usize, Vec<f64>)>,
    /// The core wheels' contact forces at the settled start.
    static_loads: Vec<f64>,
    /// The core wheels' longitudinal work at the first owned observation,
    /// and then over the owned observations (J).
    work: Vec<f64>,
}

/// A group's run: each rail's piece, and its window's size and shifts.
struct GroupPiece {
    group: usize,
    owned: Range<usize>,
    rails: Vec<RailPiece>,
    dof_range: (usize, usize),
    shifts: usize,
}

/// Watches one rail of a group's run and keeps what the pass takes of it.
struct Probe<'a> {
    sensors: &'a [Sensor],
    baselines: &'a [f64],
    stations: &'a [f64],
    shape_every: usize,
    start: usize,
    owned: Range<usize>,
    /// The group's rail's wheels that are core wheels.
    core: Range<usize>,
    next: usize,
    scratch: Vec<f64>,
    piece: RailPiece,
}

impl Observer for Probe<'_> {
    fn observe(&mut self, sim: &RailView) {
        let k = self.next;
        self.next += 1;
        let p = &mut self.piece;
        if k == self.start {
            p.static_loads = sim.contact_forces()[self.core.clone()].to_vec();
        }
        if k == self.owned.start {
            p.work = sim.longitudinal_work()[self.core.clone()].to_vec();
        }
        if !self.owned.contains(&k) {
            return;
        }
        read_sensors(self.sensors, self.baselines, sim, &mut self.scratch);
        p.physical.extend_from_slice(&self.scratch);
        for w in self.core.clone() {
            p.truth.push_wheel(wheel_truth(sim, w));
        }
        let (u, _, _) = sim.state();
        if self.shape_every > 0 && k.is_multiple_of(self.shape_every) {
            let shape = self
                .stations
                .iter()
                .map(|&x| sim.rail_field(x, u).map_or(0.0, |f| f.displacement))
                .collect();
            p.shapes.push((k, shape));
        }
        if k + 1 == self.owned.end {
            let work = &sim.longitudinal_work()[self.core.clone()];
            p.work.iter_mut().zip(work).for_each(|(w, &end)| *w = end - *w);
        }
    }
}

/// What a group's run is made of: the train, its line and rail defects,
/// the speed and step.
#[derive(Clone, Copy)]
pub struct Context<'a> {
    pub train: &'a Train,
    pub line: &'a Line,
    pub rail_defects: &'a [RailDefect],
    pub speed: f64,
    pub dt: f64,
}

/// A segmented pass: its plan, the site's measurement chain of each rail,
/// the whole train's wheels, and what its groups' runs have shown so far.
pub struct SegmentedPass {
    pub plan: Plan,
    daqs: Vec<Daq>,
    /// The whole train's rails and their wheels, as the setup lists them.
    pub rails: Vec<RailRun>,
    /// The stitched points: each sensor's centre per rail, the scene's
    /// stations, and how often a shape is taken.
    sensor_x: Vec<Vec<f64>>,
    stations: Vec<f64>,
    shape_every: usize,
    stretches: Vec<Stretch>,
    /// Each wheel's extremes and longitudinal work, per rail.
    pub extremes: Vec<Vec<WheelExtremes>>,
    pub work: Vec<Vec<f64>>,
    /// The fewest and most freedoms of a group's window, and its shifts.
    pub dof_range: Option<(usize, usize)>,
    pub shifts: usize,
    /// The observations stitched so far.
    stitched: usize,
}

impl SegmentedPass {
    /// The pass of `plan` with the whole train's `rails` and each rail's
    /// `observers` (their DAQs stitch the pass; their traces give the
    /// scene's stations and stretches).
    pub fn new(plan: Plan, rails: Vec<RailRun>, observers: Vec<RailObserver>) -> Self {
        let sensor_x = observers
            .iter()
            .map(|(d, _)| {
                d.sensors
                    .iter()
                    .map(|s| {
                        let p = s.positions();
                        p.iter().sum::<f64>() / p.len().max(1) as f64
                    })
                    .collect()
            })
            .collect();
        let stations = observers
            .first()
            .map_or_else(Vec::new, |(_, t)| t.stations.clone());
        let shape_every = observers.first().map_or(0, |(_, t)| t.shape_every);
        let stretches = observers.iter().map(|(_, t)| t.stretch).collect();
        Self {
            extremes: rails
                .iter()
                .map(|r| {
                    r.wheels
                        .iter()
                        .map(|w| WheelExtremes::unobserved(w.static_load))
                        .collect()
                })
                .collect(),
            work: rails.iter().map(|r| vec![0.0; r.wheels.len()]).collect(),
            plan,
            daqs: observers.into_iter().map(|(d, _)| d).collect(),
            rails,
            sensor_x,
            stations,
            shape_every,
            stretches,
            dof_range: None,
            shifts: 0,
            stitched: 0,
        }
    }

    /// The distance the train has run in the observations stitched (m).
    pub fn distance_run(&self) -> f64 {
        self.stitched.saturating_sub(1) as f64 * self.plan.advance
    }

    /// Run group `g` to the end of its owned observations, counting its
    /// steps in `control`'s progress: its rails' simulations as tasks of
    /// rayon's pool when `control` runs groups side by side (so that the
    /// last batch's one group still uses every core), else in turn.
    fn run_group(&self, g: usize, cx: Context, control: &RunControl) -> Result<GroupPiece, PassError> {
        let group = &self.plan.groups[g];
        let mut run =
            group
                .pass
                .build_part(cx.train, cx.line, cx.rail_defects, cx.speed, cx.dt, &group.part)?;
        let mut probes: Vec<Probe> = run
            .rails
            .iter()
            .enumerate()
            .map(|(r, rail)| {
                let core = core_wheels(rail, group);
                let first = rail.wheels.get(core.start).map_or(0, |w| {
                    self.rails[r]
                        .wheels
                        .iter()
                        .position(|v| v.id == w.id)
                        .expect("a group's wheel is the train's")
                });
                let sensors = &self.daqs[r].sensors;
                Probe {
                    sensors,
                    baselines: self.daqs[r].baselines(),
                    stations: &self.stations,
                    shape_every: self.shape_every,
                    start: group.start,
                    owned: group.owned.clone(),
                    next: group.start,
                    scratch: vec![0.0; sensors.len()],
                    piece: RailPiece {
                        wheels: first..first + core.len(),
                        ..RailPiece::default()
                    },
                    core,
                }
            })
            .collect();
        train::observe_rails(&run, &mut probes);
        if batch_size(control) > 1 {
            train::run_rails_on_pool(&mut run, &mut probes, group.steps(), &control.progress)?;
        } else {
            train::run_rails_in_turn(&mut run, &mut probes, group.steps(), &control.progress)?;
        }
        Ok(GroupPiece {
            group: g,
            owned: group.owned.clone(),
            dof_range: per_rail_dof_range(&run),
            shifts: run.sims.iter().map(|s| s.window_shifts()).sum(),
            rails: probes.into_iter().map(|p| p.piece).collect(),
        })
    }

    /// The groups that give the pass anything, in the train's order: the
    /// ones a shard's share is dealt from.
    pub fn runs(&self) -> Vec<usize> {
        (0..self.plan.groups.len())
            .filter(|&g| !self.plan.groups[g].owned.is_empty())
            .collect()
    }

    /// Group `g`'s piece: run, or read from a shards' pieces folder.
    fn piece(
        &self,
        g: usize,
        cx: Context,
        source: Pieces,
        control: &RunControl,
    ) -> Result<GroupPiece, PassError> {
        match source {
            Pieces::Run => self.run_group(g, cx, control),
            Pieces::Stored { dir, identity } => {
                let piece = pieces::load(dir, identity, g)?.ok_or_else(|| {
                    let cars = &self.plan.groups[g].cars;
                    let place = self.runs().iter().position(|&r| r == g).unwrap_or(g);
                    pieces::PieceError {
                        file: pieces::path(dir, g).display().to_string(),
                        what: format!(
                            "is missing: group {g} (cars {} to {}), place {place} among the groups that run, is run \
                             by shard {place} mod N of N shards: run that shard, then merge",
                            cars.start + 1,
                            cars.end
                        ),
                    }
                })?;
                control
                    .progress
                    .fetch_add(self.plan.groups[g].steps() * piece.rails.len(), Ordering::Relaxed);
                Ok(piece)
            }
        }
    }

    /// Run this shard's share of the groups (those at places `index`,
    /// `index + count`, ... of [`Self::runs`]) and store each one's piece in
    /// `dir`, keeping any piece already there: a shard run again resumes.
    /// Stops between batches when interrupted.
    pub fn run_shard(
        &mut self,
        cx: Context,
        (index, count): (usize, usize),
        dir: &Path,
        identity: u64,
        control: &RunControl,
    ) -> Result<ShardOutcome, PassError> {
        let mine: Vec<usize> = self
            .runs()
            .into_iter()
            .skip(index)
            .step_by(count.max(1))
            .collect();
        let mut outcome = ShardOutcome {
            groups: mine.len(),
            ..ShardOutcome::default()
        };
        let mut todo = Vec::new();
        for &g in &mine {
            match pieces::load(dir, identity, g)? {
                Some(_) => outcome.kept += 1,
                None => todo.push(g),
            }
        }
        for chunk in todo.chunks(batch_size(control)) {
            if control.interrupt.load(Ordering::Relaxed) {
                outcome.interrupted = true;
                break;
            }
            let run = |&g: &usize| -> Result<(), PassError> {
                let piece = self.run_group(g, cx, control)?;
                pieces::store(dir, identity, &piece)?;
                Ok(())
            };
            let done: Vec<Result<(), PassError>> = chunk.par_iter().map(run).collect();
            for d in done {
                d?;
                outcome.ran += 1;
            }
        }
        Ok(outcome)
    }

    /// Run every group (or read its piece, `source`) and stitch the pass
    /// into `sink` in stretches of [`STRETCH_S`], until done or
    /// interrupted: groups run in batches, on all cores with
    /// [`super::RailThreads::OnePerRail`], and the stitched observations up
    /// to the next batch's first are handed on. Returns the steps stitched.
    pub fn run(
        &mut self,
        cx: Context,
        steps: usize,
        sink: &mut impl Sink,
        control: &RunControl,
        source: Pieces,
    ) -> Result<usize, PassError> {
        let batch = batch_size(control);
        let stretch = ((STRETCH_S / cx.dt).round() as usize).max(1);
        let observations = steps + 1;
        let runs = self.runs();
        let mut live: Vec<GroupPiece> = Vec::new();
        let mut next = 0;
        for (b, chunk) in runs.chunks(batch).enumerate() {
            if control.interrupt.load(Ordering::Relaxed) {
                break;
            }
            let run = |&g: &usize| self.piece(g, cx, source, control);
            let pieces: Vec<Result<GroupPiece, PassError>> = if batch > 1 {
                chunk.par_iter().map(run).collect()
            } else {
                chunk.iter().map(run).collect()
            };
            for piece in pieces {
                let piece = piece?;
                self.take_stats(&piece);
                live.push(piece);
            }
            let until = runs.get((b + 1) * batch).map_or(observations, |&g| {
                self.plan.groups[g].owned.start.min(observations)
            });
            while next < until {
                let end = (next + stretch).min(until);
                let rails = self.stitch(&live, next..end, cx.dt);
                sink.write(&rails, self.daqs.first().map_or(1.0, Daq::rate))?;
                next = end;
                self.stitched = next;
                if control.interrupt.load(Ordering::Relaxed) {
                    return Ok(next.saturating_sub(1));
                }
            }
            live.retain(|p| p.owned.end > next);
        }
        Ok(next.saturating_sub(1))
    }

    /// Fold a group's window sizes and its rails' work into the pass's.
    fn take_stats(&mut self, piece: &GroupPiece) {
        let (lo, hi) = piece.dof_range;
        self.dof_range = Some(self.dof_range.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        self.shifts += piece.shifts;
        for (r, rail) in piece.rails.iter().enumerate() {
            for (w, &work) in rail.wheels.clone().zip(&rail.work) {
                self.work[r][w] = work;
            }
            for (w, &p) in rail.wheels.clone().zip(&rail.static_loads) {
                self.extremes[r][w].static_load = p;
            }
        }
    }

    /// The observations `ks` of every rail, stitched from the `live`
    /// groups' pieces: its DAQ samples and its truth.
    fn stitch(&mut self, live: &[GroupPiece], ks: Range<usize>, dt: f64) -> Vec<(DaqSamples, TraceBlock)> {
        let piece_of = |g: usize, k: usize| live.iter().find(|p| p.group == g && p.owned.contains(&k));
        let mut out = Vec::new();
        for r in 0..self.daqs.len() {
            let n = self.rails[r].wheels.len();
            let mut block = TraceBlock {
                wheels: n,
                ..TraceBlock::default()
            };
            let mut physical = vec![0.0; self.sensor_x[r].len()];
            for k in ks.clone() {
                let t = k as f64 * dt;
                for (j, (value, &x)) in physical.iter_mut().zip(&self.sensor_x[r]).enumerate() {
                    let piece = piece_of(self.plan.owner(k, x), k).expect("a live group owns every point");
                    let row = k - piece.owned.start;
                    *value = piece.rails[r].physical[row * self.sensor_x[r].len() + j];
                }
                self.daqs[r].observe_values(t, &physical);
                block.times.push(t);
                // a wheel outside its group's run: NaN, where the train puts it
                let row = block.contact.len();
                for wheel in &self.rails[r].wheels {
                    block.push_wheel([f64::NAN, wheel.x + k as f64 * self.plan.advance, f64::NAN, 0.0]);
                }
                // each running group's core wheels from its own run
                for piece in live.iter().filter(|p| p.owned.contains(&k)) {
                    let rail = &piece.rails[r];
                    let first = (k - piece.owned.start) * rail.wheels.len();
                    for (i, w) in rail.wheels.clone().enumerate() {
                        let (at, to) = (first + i, row + w);
                        let truth = &rail.truth;
                        block.contact[to] = truth.contact[at];
                        block.x[to] = truth.x[at];
                        block.rail_u[to] = truth.rail_u[at];
                        block.wheel_u[to] = truth.wheel_u[at];
                        if !truth.contact[at].is_nan() {
                            self.extremes[r][w].update(truth.contact[at], t, truth.x[at], self.stretches[r]);
                        }
                    }
                }
                if self.shape_every > 0 && k.is_multiple_of(self.shape_every) {
                    let shape = self
                        .stations
                        .iter()
                        .enumerate()
                        .map(|(i, &x)| {
                            let p =
                                piece_of(self.plan.owner(k, x), k).expect("a live group owns every point");
                            let shapes = &p.rails[r].shapes;
                            let at = shapes
                                .binary_search_by_key(&k, |(s, _)| *s)
                                .expect("an owned observation has its shape");
                            shapes[at].1[i]
                        })
                        .collect();
                    block.shapes.push((t, shape));
                }
            }
            out.push((self.daqs[r].take(), block));
        }
        out
    }
}

/// Groups run side by side: twice the threads of rayon's pool (their rails'
/// simulations are its tasks, so a long one does not leave the other
/// threads idle until the batch ends), or one.
fn batch_size(control: &RunControl) -> usize {
    match control.threads {
        super::RailThreads::OnePerRail => 2 * rayon::current_num_threads().max(1),
        super::RailThreads::Caller => 1,
    }
}

/// Where a segmented pass's group pieces come from.
#[derive(Clone, Copy, Debug)]
pub enum Pieces<'a> {
    /// Each group is run.
    Run,
    /// Each group's piece is read from the shards' folder `dir`, written
    /// for the scenario of `identity` ([`SegmentedPass::run_shard`]).
    Stored { dir: &'a Path, identity: u64 },
}

/// What a shard did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShardOutcome {
    /// The groups it owns.
    pub groups: usize,
    /// Those it ran now, and those whose pieces it found there already.
    pub ran: usize,
    pub kept: usize,
    pub interrupted: bool,
}

/// The wheels of `rail` (a group's run's) that belong to `group`'s cars.
fn core_wheels(rail: &RailRun, group: &Group) -> Range<usize> {
    let core = |w: &PlacedWheel| group.cars.contains(&(w.id.car - 1));
    let first = rail.wheels.iter().position(core).unwrap_or(0);
    let count = rail.wheels.iter().filter(|w| core(w)).count();
    first..first + count
}

/// The fewest and most freedoms per rail `run`'s first simulation's
/// window has had.
fn per_rail_dof_range(run: &TrainRun) -> (usize, usize) {
    let first = &run.sims[0];
    let (lo, hi) = first.dof_range();
    let rails = first.track().rails.len();
    (lo / rails, hi / rails)
}
