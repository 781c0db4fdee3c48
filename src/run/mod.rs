//! A scenario run: [`prepare`] turns a [`Scenario`] into a [`PreparedPass`]
//! (the line, the static calibration, each rail's observers, the train's
//! simulations settled in static equilibrium, the recording's setup), and
//! [`PreparedPass::run`] steps it to the end (Newmark, section 2.6) in
//! stretches handed to a [`Sink`]: a recording, memory for the detector, or
//! both. Every caller (the command line, the sweep runner, the benches,
//! the tests) runs a pass this way.
//!
//! A segmented pass can also run as shards ([`PreparedPass::run_shard`],
//! each storing its groups' pieces) and be stitched from them
//! ([`PreparedPass::record_from_pieces`]) into the same recording.
//!
//! The number of steps is `ceil(distance / speed / dt)`, the distance
//! being the pass over the site ([`Pass::over_site`]), the scenario's, or
//! its duration times its speed.

pub mod case;
pub mod fit;
pub mod modes;
pub mod observers;
pub mod receptance;
pub mod segmented;
pub mod stretches;

pub use stretches::{RailThreads, STRETCH_S};

use crate::instrument::Instrumentation;
use crate::instrument::RateTooHigh;
use crate::instrument::calibration::{self, CalibrationError, CircuitCalibration, StaticTrack};
use crate::model::track::{Approach, Line, TieBody};
use crate::record::memory::{DaqMemory, detector_recording};
use crate::record::{InputFile, RecordError, Recorder, Setup, Sink, TruthRecord};
use crate::scenario::file::FileError;
use crate::scenario::site::Site;
use crate::scenario::{Key, Parsed, RunLength, Scenario, ScenarioError, defaults};
use crate::sim::SimError;
use crate::sim::train::{Cut, Pass, RailRun, Side, TrainError, TrainRun, WINDOW_MARGIN, WheelId};
use crate::sim::truth::WheelExtremes;
use observers::RailObserver;
use segmented::Pieces;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::{Arc, Mutex, PoisonError};

/// Errors of a pass once prepared.
#[derive(Debug, thiserror::Error)]
pub enum PassError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error(transparent)]
    Rate(#[from] RateTooHigh),
    /// A group of a segmented pass could not be put on the track.
    #[error(transparent)]
    Group(#[from] TrainError),
    /// A shard's piece of a segmented pass could not be written or read.
    #[error(transparent)]
    Piece(#[from] segmented::pieces::PieceError),
}

/// Why a scenario could not be run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The train does not fit its pass: its window, its time step, or a
    /// vehicle of it that does not settle.
    #[error("{file}: {source}")]
    Train { file: String, source: TrainError },
    #[error("{file}: key `chain.sample_rate_hz`: {source}")]
    SampleRate { file: String, source: RateTooHigh },
    /// The recording could not be started where asked.
    #[error(transparent)]
    Create(RecordError),
    /// The pass would take more freedoms than the scenario allows.
    #[error(
        "{file}: the train's window of {ties} ties needs about {estimate:.2e} freedoms a simulation, \
         more than the limit of {limit:.2e} (simulate --max-dof raises it on purpose)"
    )]
    TooLarge {
        file: String,
        ties: usize,
        estimate: usize,
        limit: usize,
    },
    /// The numbers failed: a divergence, a matrix or an iteration, with
    /// the inputs most likely at fault
    /// ([`Scenario::numerical_suspects`]).
    #[error("{context}{failure}; {suspects}")]
    Numerical {
        context: String,
        failure: SimError,
        suspects: String,
    },
    #[error(transparent)]
    Pass(#[from] PassError),
}

impl RunError {
    /// Whether the scenario's inputs are at fault (and not the run).
    pub fn is_input(&self) -> bool {
        match self {
            RunError::Scenario(_)
            | RunError::SampleRate { .. }
            | RunError::Create(_)
            | RunError::TooLarge { .. } => true,
            // a train's numerical failures are `Numerical`; of the rest
            // only a bad speed is the inputs'
            RunError::Train { source, .. } => match source {
                TrainError::Sim { source, .. } => matches!(source, SimError::BadSpeed(_)),
                _ => true,
            },
            // a matrix that cannot be factorised, or a step too coarse
            // for the model, comes of the inputs; a divergence may not
            RunError::Numerical { failure, .. } => {
                matches!(failure, SimError::Solver(_) | SimError::TimeStepTooCoarse { .. })
            }
            // a missing or foreign piece is the merge's inputs
            RunError::Pass(PassError::Piece(_)) => true,
            RunError::Pass(_) => false,
        }
    }
}

/// How a run is driven: an interrupt it checks between stretches, a
/// count of the steps done on all rails, and where its rails run.
#[derive(Clone, Debug)]
pub struct RunControl {
    pub interrupt: Arc<AtomicBool>,
    pub progress: Arc<AtomicUsize>,
    pub threads: RailThreads,
}

impl RunControl {
    pub fn new(threads: RailThreads) -> Self {
        Self {
            interrupt: Arc::default(),
            progress: Arc::default(),
            threads,
        }
    }
}

impl Default for RunControl {
    /// A lone pass: each rail on a thread of its own.
    fn default() -> Self {
        Self::new(RailThreads::OnePerRail)
    }
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct PassOutcome {
    /// Steps done (fewer than planned if interrupted).
    pub steps: usize,
    pub planned_steps: usize,
    pub simulated_s: f64,
    pub interrupted: bool,
    /// Each wheel's extremes, per rail in the order of the setup.
    pub extremes: Vec<Vec<WheelExtremes>>,
}

/// One wheel's result, for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelResult {
    pub id: WheelId,
    pub tread: String,
    /// Where it started (m).
    pub start_x: f64,
    pub extremes: WheelExtremes,
    /// Work done by the longitudinal contact force (J).
    pub longitudinal_work: f64,
}

/// A scenario ready to run.
pub struct PreparedPass {
    pub scenario: Scenario,
    pub parsed: Parsed,
    pub pass: Pass,
    pub steps: usize,
    pub calibration: Vec<CircuitCalibration>,
    pub setup: Setup,
    engine: Engine,
}

/// How a prepared pass runs: the whole train in one window, settled, with
/// each rail's observers; or in groups ([`segmented`]), built as they run.
enum Engine {
    Whole {
        rails: TrainRun,
        observers: Vec<RailObserver>,
    },
    Segmented(Box<segmented::SegmentedPass>),
}

impl Engine {
    /// The whole train's rails and wheels.
    fn rails(&self) -> &[RailRun] {
        match self {
            Engine::Whole { rails, .. } => &rails.rails,
            Engine::Segmented(s) => &s.rails,
        }
    }
}

/// The static calibration of `site`'s load circuits (`file` names it), as a detector is
/// calibrated before service (section 4.3.2): each circuit's constant,
/// linearity and detecting window on the FE track with lift-off.
pub fn calibrate(site: &Site, file: &str) -> Result<Vec<CircuitCalibration>, RunError> {
    let line = site.line().ok_or_else(|| {
        ScenarioError::File(FileError::Invalid {
            file: file.to_string(),
            key: "track.support".into(),
            rule: "a site's circuits sit in the cribs of discrete ties; this track is continuous".into(),
        })
    })?;
    Ok(site_statics(&line, site)?.calibration)
}

/// What a site's static track gives a pass: its load circuits' calibration
/// and each rail's sensors' zeros on the unloaded track.
#[derive(Clone, Debug, PartialEq)]
pub struct SiteStatics {
    pub calibration: Vec<CircuitCalibration>,
    /// Per rail, in the order of [`Side::BOTH`]: each of its sensors' zero.
    pub zeros: Vec<Vec<f64>>,
}

/// How many lines' and instrumentations' [`SiteStatics`] a process keeps.
const STATICS_KEPT: usize = 4;

/// The [`SiteStatics`] of `site` on `line`, computed once a process for each
/// line and instrumentation (the last [`STATICS_KEPT`] of them), so that a
/// sweep's passes over one site calibrate it once: about 0.3 s of the 2 to 5
/// s of a lone wheelset's pass over the CP site. A function of the two
/// alone, so the values kept are those computed anew.
fn site_statics(line: &Line, site: &Site) -> Result<SiteStatics, PassError> {
    type Kept = Vec<(Line, Instrumentation, SiteStatics)>;
    static KEPT: Mutex<Kept> = Mutex::new(Vec::new());
    let kept = || KEPT.lock().unwrap_or_else(PoisonError::into_inner);
    let find = |kept: &Kept| {
        kept.iter()
            .find(|(l, i, _)| l == line && *i == site.instruments)
            .map(|(_, _, statics)| statics.clone())
    };
    if let Some(statics) = find(&kept()) {
        return Ok(statics);
    }
    let statics = computed_site_statics(line, site)?;
    let mut kept = kept();
    if find(&kept).is_none() {
        if kept.len() == STATICS_KEPT {
            kept.remove(0);
        }
        kept.push((line.clone(), site.instruments.clone(), statics.clone()));
    }
    Ok(statics)
}

/// [`SiteStatics`] computed: the circuits calibrated statically, then each
/// rail's zeros on the unloaded track.
fn computed_site_statics(line: &Line, site: &Site) -> Result<SiteStatics, PassError> {
    let mut statics = StaticTrack::for_instruments(line, &site.instruments)?;
    let calibration = calibration::calibrate(&mut statics, &site.instruments)?;
    let zeros = Side::BOTH
        .into_iter()
        .map(|side| calibration::baselines(&mut statics, &site.instruments.on(side)))
        .collect::<Result<_, _>>()?;
    Ok(SiteStatics { calibration, zeros })
}

/// Steps of `dt` for `distance` at `speed`.
pub fn steps_for(distance: f64, speed: f64, dt: f64) -> usize {
    (distance / speed / dt).ceil() as usize
}

/// Prepare `scenario`: validate it, lay its line, calibrate the site's
/// circuits statically, zero its sensors, settle its train.
pub fn prepare(scenario: &Scenario) -> Result<PreparedPass, RunError> {
    let parsed = scenario.parse()?;
    let (speed, dt) = (scenario.speed_m_s(), scenario.dt_s);
    let consist_error = |source| RunError::Train {
        file: scenario.consist.name.clone(),
        source,
    };
    let distance = match scenario.length {
        RunLength::OverSite => None,
        RunLength::Distance(d) => Some(d),
        RunLength::Duration(t) => Some(t * speed),
    };
    let Parsed {
        site, line, train, ..
    } = &parsed;
    let pass = Pass::over_site(train, line, scenario.start_m, distance, scenario.window_ties)
        .map_err(consist_error)?;
    let groups = scenario.segments.groups_for(train.cars.len());
    if groups > 1 && scenario.window_ties.is_some() {
        return Err(RunError::Scenario(ScenarioError::Key {
            key: Key::WindowTies,
            value: pass.window_ties.to_string(),
            rule: format!(
                "sizes one window for the whole train, and this pass runs in {groups} groups of cars, each in a \
                 window of its own: set segments = \"whole\" to use it"
            ),
        }));
    }
    if groups <= 1 && scenario.cut != Cut::default() {
        let cut = Cut::default();
        let (key, value) = if scenario.cut.guard_trucks != cut.guard_trucks {
            (Key::GuardTrucks, scenario.cut.guard_trucks.to_string())
        } else {
            (Key::RunInM, scenario.cut.run_in_m.to_string())
        };
        return Err(RunError::Scenario(ScenarioError::Key {
            key,
            value,
            rule: format!(
                "shapes the groups of a segmented pass, and this pass runs the whole train in one window \
                 (segments = \"{}\"; \"auto\" cuts trains of more than {} cars): set segments to a number of groups",
                scenario.segments.name(),
                crate::sim::train::AUTO_CARS
            ),
        }));
    }
    let steps = steps_for(pass.distance, speed, dt);
    let SiteStatics { calibration, zeros } = site_statics(line, site)?;
    let observers = observers::observers(site, line, &zeros, dt).map_err(|e| match e {
        PassError::Rate(source) => RunError::SampleRate {
            file: scenario.site.name.clone(),
            source,
        },
        e => e.into(),
    })?;
    let engine = if groups > 1 {
        let cx = segmented::Context {
            train,
            line,
            rail_defects: &parsed.rail_defects,
            speed,
            dt,
        };
        let plan = segmented::Plan::new(&cx, &pass, groups, scenario.cut, reach(site, line), steps);
        let widest = plan.groups.iter().map(|g| &g.pass).max_by_key(|p| p.window_ties);
        check_size(scenario, widest.unwrap_or(&pass), line)?;
        let rails = pass.rail_runs(train).map_err(consist_error)?;
        Engine::Segmented(Box::new(segmented::SegmentedPass::new(plan, rails, observers)))
    } else {
        check_size(scenario, &pass, line)?;
        let rails = pass
            .build(train, line, &parsed.rail_defects, speed, dt)
            .map_err(|e| train_error(scenario, e))?;
        Engine::Whole { rails, observers }
    };
    let setup = observers::setup(
        site,
        line,
        train,
        engine.rails(),
        &calibration,
        metadata(scenario, &parsed),
        attachments(scenario),
    );
    Ok(PreparedPass {
        scenario: scenario.clone(),
        parsed,
        pass,
        steps,
        calibration,
        setup,
        engine,
    })
}

/// Refuse `pass` if its window would take more freedoms than the scenario
/// allows.
fn check_size(scenario: &Scenario, pass: &Pass, line: &Line) -> Result<(), RunError> {
    let estimate = pass.window_freedoms(line);
    if estimate > scenario.max_dof {
        return Err(RunError::TooLarge {
            file: scenario.consist.name.clone(),
            ties: pass.window_ties,
            estimate,
            limit: scenario.max_dof,
        });
    }
    Ok(())
}

/// A train that could not be put on the track, as the run reports it: a
/// simulation's numerical failure with its likely inputs, else the
/// consist's.
fn train_error(scenario: &Scenario, e: TrainError) -> RunError {
    match e {
        TrainError::Sim { side, source }
            if source.is_numerical() || matches!(source, SimError::TimeStepTooCoarse { .. }) =>
        {
            RunError::Numerical {
                context: format!("{}: ", crate::sim::train::rails_label(side)),
                failure: source,
                suspects: scenario.numerical_suspects(),
            }
        }
        e => RunError::Train {
            file: scenario.consist.name.clone(),
            source: e,
        },
    }
}

/// The stretch of track a segmented pass stitches: the scene's rail
/// stations, every sensor's gauges and the stretch whose wheels' truth is
/// recorded by default (m), so that a wheel there is in its group's run.
fn reach(site: &Site, line: &Line) -> [f64; 2] {
    let stations = observers::shape_stations(line);
    let points = site.instruments.sensors.iter().flat_map(|s| s.positions());
    let truth = TruthRecord::near(&site.instruments.sensors)
        .zone
        .into_iter()
        .flatten();
    points
        .chain(stations)
        .chain(truth)
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], x| {
            [a.min(x), b.max(x)]
        })
}

/// The scenario as the recording's `scenario` metadata gives it.
fn metadata(scenario: &Scenario, parsed: &Parsed) -> BTreeMap<String, String> {
    [
        ("site_file", scenario.site.name.clone()),
        ("consist_file", scenario.consist.name.clone()),
        ("speed_m_s", scenario.speed_m_s().to_string()),
        ("dt_s", scenario.dt_s.to_string()),
        ("rails", parsed.line.site.rails.name().to_string()),
        ("tie_model", parsed.line.site.tie_model.name().to_string()),
        ("wheelsets", scenario.wheelsets.name().to_string()),
        ("approach_ties", parsed.line.approach.name().to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// The site and consist files, attached to the recording as
/// `site/STEM.toml` and `consist/STEM.toml`.
fn attachments(scenario: &Scenario) -> Vec<InputFile> {
    [("site", &scenario.site), ("consist", &scenario.consist)]
        .into_iter()
        .map(|(kind, source)| InputFile {
            name: format!("{kind}/{}.toml", source.stem),
            data: source.text.clone().into_bytes(),
        })
        .collect()
}

/// What a segmented pass's groups are run with: the parsed train, line
/// and rail defects, the scenario's speed and step.
fn group_context<'a>(parsed: &'a Parsed, scenario: &Scenario) -> segmented::Context<'a> {
    segmented::Context {
        train: &parsed.train,
        line: &parsed.line,
        rail_defects: &parsed.rail_defects,
        speed: scenario.speed_m_s(),
        dt: scenario.dt_s,
    }
}

impl PreparedPass {
    /// Run to the end (or the interrupt), each stretch to `sink`.
    pub fn run(&mut self, sink: &mut impl Sink, control: &RunControl) -> Result<PassOutcome, RunError> {
        self.run_from(sink, control, Pieces::Run)
    }

    /// The segmented pass, or why this pass is not one.
    fn segmented(&mut self) -> Result<(&mut segmented::SegmentedPass, segmented::Context<'_>), RunError> {
        let Engine::Segmented(pass) = &mut self.engine else {
            return Err(RunError::Scenario(ScenarioError::Key {
                key: Key::Segments,
                value: self.scenario.segments.name(),
                rule:
                    "runs this train whole, in one window: shards and their pieces are groups of a segmented \
                       pass (set segments to auto for a long train, or a number of groups)"
                        .into(),
            }));
        };
        Ok((pass, group_context(&self.parsed, &self.scenario)))
    }

    /// Run shard `shard` (index, count) of the segmented pass's groups,
    /// storing their pieces in `dir` (and keeping those already there).
    pub fn run_shard(
        &mut self,
        shard: (usize, usize),
        dir: &Path,
        control: &RunControl,
    ) -> Result<segmented::ShardOutcome, RunError> {
        let identity = self.scenario.identity();
        let (pass, cx) = self.segmented()?;
        let outcome = pass.run_shard(cx, shard, dir, identity, control);
        outcome.map_err(|e| self.failure(e))
    }

    /// [`Self::record`] from the pieces its shards stored in `dir`.
    pub fn record_from_pieces(
        &mut self,
        dir: &Path,
        path: Option<&Path>,
        sink: &mut impl Sink,
        control: &RunControl,
    ) -> Result<(PassOutcome, Option<PathBuf>), RunError> {
        self.segmented()?;
        let identity = self.scenario.identity();
        self.record_from(path, sink, control, Pieces::Stored { dir, identity })
    }

    /// A pass's failure as the scenario's error.
    fn failure(&self, e: PassError) -> RunError {
        match e {
            PassError::Sim(failure) if failure.is_numerical() => RunError::Numerical {
                context: String::new(),
                failure,
                suspects: self.scenario.numerical_suspects(),
            },
            PassError::Group(e) => train_error(&self.scenario, e),
            e => e.into(),
        }
    }

    fn run_from(
        &mut self,
        sink: &mut impl Sink,
        control: &RunControl,
        source: Pieces,
    ) -> Result<PassOutcome, RunError> {
        let dt = self.scenario.dt_s;
        let done = match &mut self.engine {
            Engine::Whole { rails, observers } => stretches::run(
                rails,
                observers,
                self.steps,
                dt,
                sink,
                &control.interrupt,
                &control.progress,
                control.threads,
            ),
            Engine::Segmented(pass) => pass.run(
                group_context(&self.parsed, &self.scenario),
                self.steps,
                sink,
                control,
                source,
            ),
        }
        .map_err(|e| self.failure(e))?;
        let extremes = match &self.engine {
            Engine::Whole { observers, .. } => observers.iter().map(|(_, t)| t.extremes.clone()).collect(),
            Engine::Segmented(pass) => pass.extremes.clone(),
        };
        Ok(PassOutcome {
            steps: done,
            planned_steps: self.steps,
            simulated_s: done as f64 * dt,
            interrupted: done < self.steps,
            extremes,
        })
    }

    /// Run into `sink` and, with `path`, into a recording there, finished
    /// with what was simulated (or removed if the run fails). Returns the
    /// outcome and the recording's path.
    pub fn record(
        &mut self,
        path: Option<&Path>,
        sink: &mut impl Sink,
        control: &RunControl,
    ) -> Result<(PassOutcome, Option<PathBuf>), RunError> {
        self.record_from(path, sink, control, Pieces::Run)
    }

    fn record_from(
        &mut self,
        path: Option<&Path>,
        sink: &mut impl Sink,
        control: &RunControl,
        source: Pieces,
    ) -> Result<(PassOutcome, Option<PathBuf>), RunError> {
        let mut recorder = match path {
            Some(p) => Some(Recorder::create(p, self.setup.clone()).map_err(RunError::Create)?),
            None => None,
        };
        let outcome = match self.run_from(&mut (&mut recorder, sink), control, source) {
            Ok(o) => o,
            Err(e) => {
                if let Some(r) = recorder {
                    r.abandon();
                }
                return Err(e);
            }
        };
        let rate = self.setup.chain.sample_rate;
        let written = match recorder {
            Some(r) => Some(
                r.finish(&outcome.extremes, outcome.simulated_s, rate, outcome.interrupted)
                    .map_err(PassError::from)?,
            ),
            None => None,
        };
        Ok((outcome, written))
    }

    /// The detector's input from the DAQ samples `memory` kept of this run.
    pub fn detector_input(&self, memory: &DaqMemory) -> detector::Recording {
        detector_recording(&self.setup, memory)
    }

    /// The steps of all rails, as [`RunControl::progress`] counts them.
    pub fn progress_total(&self) -> usize {
        match &self.engine {
            Engine::Whole { rails, .. } => self.steps * rails.rails.len(),
            Engine::Segmented(pass) => {
                pass.plan.groups.iter().map(|g| g.steps()).sum::<usize>() * pass.rails.len()
            }
        }
    }

    /// The ties of the pass's window (of a segmented pass, its widest
    /// group's).
    pub fn window_ties(&self) -> usize {
        match &self.engine {
            Engine::Whole { .. } => self.pass.window_ties,
            Engine::Segmented(pass) => pass
                .plan
                .groups
                .iter()
                .map(|g| g.pass.window_ties)
                .max()
                .unwrap_or(0),
        }
    }

    /// The groups of cars the pass runs in (1: the whole train).
    pub fn groups(&self) -> usize {
        match &self.engine {
            Engine::Whole { .. } => 1,
            Engine::Segmented(pass) => pass.plan.groups.len(),
        }
    }

    /// Freedoms per rail of the first simulation's window (now; of a
    /// segmented pass, the most a group's window has had).
    pub fn dof_per_rail(&self) -> usize {
        match &self.engine {
            Engine::Whole { rails, .. } => {
                let first = &rails.sims[0];
                first.dof() / first.track().rails.len()
            }
            Engine::Segmented(_) => self.dof_per_rail_range().1,
        }
    }

    /// The fewest and the most freedoms per rail the first simulation's
    /// window has had so far (of a segmented pass, over its groups').
    pub fn dof_per_rail_range(&self) -> (usize, usize) {
        match &self.engine {
            Engine::Whole { rails, .. } => {
                let first = &rails.sims[0];
                let (lo, hi) = first.dof_range();
                let rails = first.track().rails.len();
                (lo / rails, hi / rails)
            }
            Engine::Segmented(pass) => pass.dof_range.unwrap_or((0, 0)),
        }
    }

    /// The distance the train has run so far (m).
    pub fn distance_run(&self) -> f64 {
        match &self.engine {
            Engine::Whole { rails, .. } => rails.sims[0].distance(),
            Engine::Segmented(pass) => pass.distance_run(),
        }
    }

    /// How often the first simulation's window has moved (of a segmented
    /// pass, its groups' windows all together).
    pub fn window_shifts(&self) -> usize {
        match &self.engine {
            Engine::Whole { rails, .. } => rails.sims[0].window_shifts(),
            Engine::Segmented(pass) => pass.shifts,
        }
    }

    /// The train's speed at the start (m/s).
    pub fn start_speed(&self) -> f64 {
        self.scenario.speed_m_s()
    }

    /// The settings the pass runs with, by the names of the scenario's keys:
    /// the time step, the window, the rail mesh, the approach ties, the rail
    /// and tie models and the reduced tie's cut-off, the contact model.
    /// The beam ties' cut-off is `null` on a track of rigid ties.
    pub fn settings(&self) -> serde_json::Map<String, serde_json::Value> {
        use serde_json::Value;
        let site = &self.parsed.line.site;
        let cut_off = site.support.ties().iter().find_map(|t| match &t.tie {
            TieBody::Beam(b) => Some(b.modes_below_hz),
            TieBody::Rigid { .. } => None,
        });
        [
            ("dt_s", Value::from(self.scenario.dt_s)),
            ("window_ties", Value::from(self.window_ties())),
            ("segments", Value::from(self.scenario.segments.name())),
            ("groups", Value::from(self.groups())),
            ("guard_trucks", Value::from(self.scenario.cut.guard_trucks)),
            ("run_in_m", Value::from(self.scenario.cut.run_in_m)),
            (
                "elements_per_span",
                site.elements_per_span().map_or(Value::Null, Value::from),
            ),
            ("approach_ties", Value::from(self.parsed.line.approach.name())),
            ("rails", Value::from(site.rails.name())),
            ("tie_model", Value::from(site.tie_model.name())),
            ("wheelsets", Value::from(self.scenario.wheelsets.name())),
            ("tie_modes_below_hz", cut_off.map_or(Value::Null, Value::from)),
            ("contact", Value::from(self.parsed.train.contact.describe())),
            ("truth", Value::from(self.setup.truth.wheels())),
            (
                "truth_zone_m",
                self.setup
                    .truth
                    .zone
                    .map_or(Value::Null, |z| Value::from(z.to_vec())),
            ),
            ("truth_every_steps", Value::from(self.setup.truth.every)),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }

    /// Warnings for settings the scenario asks for that are coarser than
    /// the defaults, each with how far it may move the results (the
    /// measured bounds in [`defaults`]).
    pub fn coarse_settings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let dt = self.scenario.dt_s;
        if dt > defaults::DT_S * (1.0 + 1e-9) {
            out.push(format!(
                "the time step {dt:e} s is coarser than the default {:e} s: doubling the default moved the CP \
                 test car's contact extremes by up to {:.0}% of the static load and its detector maxima by up to \
                 {:.0}% (tests/convergence.rs); a coarser step may move them more",
                defaults::DT_S,
                defaults::DT_DOUBLED_CONTACT_CHANGE * 100.0,
                defaults::DT_DOUBLED_READING_CHANGE * 100.0
            ));
        }
        let margin = self.pass.window_margin(&self.parsed.train, &self.parsed.line);
        if margin < WINDOW_MARGIN - 1e-9 {
            out.push(format!(
                "a window of {} ties leaves {margin:.1} m of track beyond the outermost wheels, less than the \
                 default {WINDOW_MARGIN} m: 7.0 m moved the CP test car's perfect wheels' contact extremes by up to \
                 {:.0}% of the static load (tests/convergence.rs)",
                self.pass.window_ties,
                defaults::SHORT_WINDOW_CHANGE * 100.0
            ));
        }
        let site_mesh = self.parsed.site.track.elements_per_span();
        if let (Some(mesh), Some(site_mesh)) = (self.scenario.elements_per_span, site_mesh)
            && mesh < site_mesh
        {
            out.push(format!(
                "{mesh} rail elements a span are fewer than the site's {site_mesh}: halving the CP site's 4 moved the \
                 CP test car's contact extremes by up to {:.0}% of the static load and its detector maxima by up to \
                 {:.1}% (tests/convergence.rs)",
                defaults::MESH_HALVED_CONTACT_CHANGE * 100.0,
                defaults::MESH_HALVED_READING_CHANGE * 100.0
            ));
        }
        let (cut, default_cut) = (self.scenario.cut, Cut::default());
        if self.groups() > 1 && cut.guard_trucks < default_cut.guard_trucks {
            out.push(format!(
                "guard_trucks = {} is fewer than the default {} a side: with one, the 20-car coal train's detector \
                 readings moved {:.2}% from the whole window's (with two {:.2}%); without guards the 5-car CP \
                 consist's perfect wheels moved {:.1} times as far as with one (tests/segmented.rs)",
                cut.guard_trucks,
                default_cut.guard_trucks,
                defaults::ONE_GUARD_READING_CHANGE * 100.0,
                defaults::TWO_GUARDS_READING_CHANGE * 100.0,
                defaults::NO_GUARDS_CONTACT_CHANGE / defaults::ONE_GUARD_CONTACT_CHANGE
            ));
        }
        if self.groups() > 1 && cut.run_in_m < default_cut.run_in_m {
            out.push(format!(
                "run_in_m = {} is shorter than the default {} m, which moved the loaded CP consist's struck \
                 wheels by {:.2}% of the static load against 40 m (tests/segmented.rs): a shorter one may stitch \
                 in wheels that have not settled",
                cut.run_in_m,
                default_cut.run_in_m,
                defaults::RUN_IN_CONTACT_CHANGE * 100.0
            ));
        }
        if self.scenario.approach_ties == Some(Approach::Rigid) {
            out.push(format!(
                "rigid approach ties move the site's contact forces against the site's own ties by up to {:.0}% of \
                 the static load for perfect wheels and {:.0}% for defective wheels' peaks (tests/trains.rs)",
                defaults::RIGID_APPROACH_PERFECT_CHANGE * 100.0,
                defaults::RIGID_APPROACH_PEAK_CHANGE * 100.0
            ));
        }
        out.extend(defaults::lift_off_speed_warning(
            &self.parsed.site.track,
            self.scenario.speed_km_h / 3.6,
        ));
        out
    }

    /// Every wheel's result after `outcome`, by wheel.
    pub fn wheel_results(&self, outcome: &PassOutcome) -> Vec<WheelResult> {
        let mut out = Vec::new();
        for (r, (rail, extremes)) in self.engine.rails().iter().zip(&outcome.extremes).enumerate() {
            let work = match &self.engine {
                Engine::Whole { rails, .. } => rails.view(r).longitudinal_work().to_vec(),
                Engine::Segmented(pass) => pass.work[r].clone(),
            };
            for (w, (placed, e)) in rail.wheels.iter().zip(extremes).enumerate() {
                out.push(WheelResult {
                    id: placed.id,
                    tread: observers::tread_label(&self.parsed.train, &placed.id),
                    start_x: placed.x,
                    extremes: *e,
                    longitudinal_work: work[w],
                });
            }
        }
        out.sort_by_key(|w| w.id);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The statics kept for a line and instrumentation are those computed
    /// anew for it, and another line (rigid approach ties) has its own.
    #[test]
    fn a_sites_statics_kept_are_those_computed_anew() {
        let site = Site::load(Path::new("sites/cp-mountain-sub.toml")).unwrap();
        let line = site.line().unwrap();
        let rigid = line.clone().with_approach(Approach::Rigid);
        let kept = site_statics(&line, &site).unwrap();
        let kept_rigid = site_statics(&rigid, &site).unwrap();
        assert_ne!(kept, kept_rigid, "the approach ties move the calibration");
        assert_eq!(
            site_statics(&line, &site).unwrap(),
            computed_site_statics(&line, &site).unwrap()
        );
        assert_eq!(
            site_statics(&rigid, &site).unwrap(),
            computed_site_statics(&rigid, &site).unwrap()
        );
        assert_eq!(kept.zeros.len(), 2);
        assert_eq!(kept.zeros[0].len(), site.instruments.on(Side::Left).len());
    }
}
