//! A single-vehicle case run (a preset, or built-in vehicles on a site's
//! track: [`InteractionCase`]), without instruments: the case's vehicles
//! from static equilibrium (section 2.6) on a fixed FE track or a moving
//! window (section 2.4.2), observed by [`GroundTruth`] (every wheel's
//! contact force, the pad and ballast forces at chosen ties, the rail's
//! shear strain at chosen positions).
//!
//! The run lasts the case's distance at its speed, the time its speed
//! profile takes to run that distance, or a duration given; steps of `dt`,
//! `ceil(duration / dt)` of them.

use crate::model::track::{Line, Track};
use crate::scenario::presets::InteractionCase;
use crate::sim::truth::{self, GroundTruth};
use crate::sim::{SimError, Simulation};

/// How a case is run.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseRun {
    pub dt: f64,
    /// Run on a moving window of this many ties instead of the whole track.
    pub window: Option<usize>,
    /// Speed against time, (s, m/s), instead of the case's constant speed.
    pub speed_profile: Option<Vec<(f64, f64)>>,
    /// How long to run (s); default: the case's distance.
    pub duration: Option<f64>,
    /// Ties whose pad and ballast forces are recorded (0-based).
    pub ties: Vec<usize>,
    /// Rail positions where the neutral-axis shear strain is recorded (m).
    pub gauges: Vec<f64>,
    /// The most freedoms the simulation may have: a bigger track is
    /// refused before it is built.
    pub max_dof: usize,
    /// Keep every pad and ballast bed bonded (no lift-off).
    pub bonded: bool,
}

/// Why a case could not be run.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error("tie {tie}: the track has ties 0 to {last}")]
    NoSuchTie { tie: usize, last: usize },
    #[error("a window needs a discretely supported track and at least 4 ties")]
    BadWindow,
    #[error("a speed profile needs points of increasing time with finite speeds >= 0")]
    BadSpeedProfile,
    #[error("the speed profile stops the vehicles before they run the distance")]
    StopsShort,
    #[error("gauge {x}: the rail runs from {from} to {to} m")]
    GaugeOffRail { x: f64, from: f64, to: f64 },
    #[error(
        "the track of {ties} ties needs about {estimate:.2e} freedoms, more than the limit of \
         {limit:.2e} (simulate --max-dof raises it on purpose)"
    )]
    TooLarge {
        ties: usize,
        estimate: usize,
        limit: usize,
    },
    /// The case's own numbers (time step, speed, a singular track) at fault.
    #[error(transparent)]
    Setup(SimError),
    /// The run failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl CaseError {
    /// Whether the case's inputs are at fault (and not the run).
    pub fn is_input(&self) -> bool {
        !matches!(self, CaseError::Sim(_))
    }
}

/// What a case run gives.
pub struct CaseOutcome {
    pub truth: GroundTruth,
    pub steps: usize,
    /// The simulation as it ended: its freedoms, window shifts, work.
    pub sim: Simulation,
}

/// The ties the case's simulation spans (its window, or the whole track)
/// and about how many freedoms they take, from windows of 4 and 5 ties
/// built (the growth by one tie times the rest), before anything big is
/// built; `None` on a continuously supported track, whose size the case
/// fixes.
fn freedoms(case: &InteractionCase, window: Option<usize>) -> Option<(usize, usize)> {
    let line = Line::new(case.track.clone())?;
    let ties = window.unwrap_or(line.site.support.ties().len());
    let dof = |n: usize| Track::build(line.window(0, n)).dof();
    Some((ties, dof(4) + ties.saturating_sub(4) * (dof(5) - dof(4))))
}

/// Run `case` as `how` says.
pub fn run(case: &InteractionCase, how: &CaseRun) -> Result<CaseOutcome, CaseError> {
    if let Some((ties, estimate)) = freedoms(case, how.window)
        && estimate > how.max_dof
    {
        return Err(CaseError::TooLarge {
            ties,
            estimate,
            limit: how.max_dof,
        });
    }
    let track = Track::build(case.track.clone());
    let ties = track.spec.support.ties().len();
    if let Some(&tie) = how.ties.iter().find(|&&t| t >= ties) {
        return Err(CaseError::NoSuchTie {
            tie,
            last: ties.saturating_sub(1),
        });
    }
    let (riders, defects) = (case.riders.clone(), case.rail_defects.clone());
    let built = match how.window {
        None => Simulation::new(track, riders, defects, case.speed, how.dt),
        Some(n) => {
            let line = Line::new(case.track.clone())
                .filter(|_| n >= 4)
                .ok_or(CaseError::BadWindow)?;
            Simulation::on_line(line, n, riders, defects, case.speed, how.dt)
        }
    };
    let mut sim = built.map_err(|e| match e {
        SimError::TimeStepTooCoarse { .. } | SimError::BadSpeed(_) | SimError::Solver(_) => {
            CaseError::Setup(e)
        }
        e => CaseError::Sim(e),
    })?;
    if how.bonded {
        sim = sim.without_lift_off().map_err(CaseError::Sim)?;
    }
    if let Some(points) = &how.speed_profile {
        sim.set_speed_profile(points.clone())
            .map_err(|_| CaseError::BadSpeedProfile)?;
    }
    let duration = match how.duration {
        Some(t) => t,
        None if how.speed_profile.is_some() => time_to_run(&sim, case.distance),
        None if case.speed > 0.0 => case.distance / case.speed,
        None => 0.0,
    };
    if !duration.is_finite() {
        return Err(CaseError::StopsShort);
    }
    let steps = (duration / how.dt).ceil() as usize;
    let (from, to) = sim.track().rail_extent();
    if let Some(&x) = how.gauges.iter().find(|&&x| !(from..=to).contains(&x)) {
        return Err(CaseError::GaugeOffRail { x, from, to });
    }
    let mut truth = GroundTruth::new(sim.wheel_count(), how.ties.clone(), how.gauges.clone());
    truth::run(&mut sim, steps, &mut truth)?;
    Ok(CaseOutcome { truth, steps, sim })
}

/// Time for the vehicles of `sim` to run `distance` under its speed profile
/// (infinite if they stop short of it).
fn time_to_run(sim: &Simulation, distance: f64) -> f64 {
    let (mut t, mut d, dt) = (0.0, 0.0, 1e-4);
    while d < distance {
        let (v0, v1) = (sim.speed_at(t), sim.speed_at(t + dt));
        if v0 == 0.0 && v1 == 0.0 && sim.speed_at(f64::MAX) == 0.0 {
            return f64::INFINITY;
        }
        d += 0.5 * (v0 + v1) * dt;
        t += dt;
    }
    t
}
