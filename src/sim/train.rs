//! Whole trains on both rails (Dong 1994, sections 2.2 and 4.6).
//!
//! A train is an ordered list of cars. Each car has two trucks; each truck
//! side is the 5-DOF Model III of eq 2.3 ([`Vehicle::bogie_side`]) with its
//! own share of the body, so every wheel carries its own static load and
//! tread. The thesis models one rail under symmetric vehicles; a train runs
//! on two rails, as the site's track says ([`Rails`]):
//! - independent (the default): each rail an FE track of its own (the
//!   site's single-rail model: the tie's share under one rail, rigid or a
//!   half-tie beam on its symmetry plane) with its truck sides on it, as the
//!   thesis's validated model assumes; the two run on two threads;
//! - coupled: both rails and all truck sides on one track whose beam ties
//!   are whole beams under both rails, twisting between their seats (the
//!   thesis's 3-D recommendation, section 8.3), so an impact on one rail
//!   reaches the other through the ties; one thread.
//!
//! On coupled rails the trucks may stand on complete wheelsets
//! ([`Train::wheelset`], [`Vehicle::truck`]): one vehicle a truck, both
//! sides and both axles, its wheels on both rails, so the axle joins them
//! too. The carbody's roll, which would also couple the rails, is not
//! modelled.
//! Wheels of one rail interact through that rail: the across-wheel force
//! of section 4.6 reaches the next wheel with the rail wave delay.
//!
//! Geometry, from the front of the train (x decreasing towards the rear):
//! car `k`'s front coupler at `-sum_{j<k} L_j`; its leading truck centre
//! `(L - T)/2` behind that and its trailing truck `T` further back, for
//! length over couplers `L` and truck centres `T`; each truck's axles
//! `+-L_a/2` about its centre. A car's static wheel load `W` with an
//! end-to-end imbalance `E` (leading truck less trailing, per wheel) and a
//! side-to-side imbalance `S` (left less right, per wheel) gives truck side
//! loads `W +- E/2 +- S/2`.

use crate::model::contact::{ContactLaw, ContactModel};
use crate::model::irregularity::{RailDefect, WheelDefect};
use crate::model::track::{Line, Rails};
use crate::model::vehicle::{BogieSide, Vehicle, VehicleError, VehicleWheel};
use crate::model::wheelset::{ReducedWheelset, Wheelset};
use crate::sim::truth::Observer;
use crate::sim::{RailView, Rider, SharedPatterns, SimError, Simulation};

use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Left or right rail, looking in the direction of travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// A wheel's place in the train: car, truck and axle counted from 1 in the
/// direction of travel (truck 1 and axle 1 lead), and its side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct WheelId {
    pub car: usize,
    pub truck: usize,
    pub axle: usize,
    pub side: Side,
}

impl std::fmt::Display for WheelId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "car {} truck {} axle {} {}",
            self.car,
            self.truck,
            self.axle,
            self.side.name()
        )
    }
}

/// How a car type runs on each rail.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunningGear {
    /// Two trucks of two axles; each truck side is Model III (eq 2.3), its
    /// `static_load` and `load_imbalance` set per car.
    Trucks(BogieSide),
    /// A lone loaded wheel per rail, Model I (eq 2.1): a test wheel pressed
    /// on the rail by a constant load, like the British Rail test rig's.
    LoadedWheel { wheel_mass: f64, wheel_radius: f64 },
}

impl RunningGear {
    /// Axle positions ahead of the truck centre (m), leading first.
    fn axle_offsets(&self) -> Vec<f64> {
        match self {
            RunningGear::Trucks(p) => vec![p.axle_spacing / 2.0, -p.axle_spacing / 2.0],
            RunningGear::LoadedWheel { .. } => vec![0.0],
        }
    }

    /// The vehicle of one truck side whose wheels carry `load` each.
    pub fn vehicle(&self, load: f64) -> Result<Vehicle, VehicleError> {
        match *self {
            RunningGear::Trucks(mut p) => {
                p.static_load = load;
                p.load_imbalance = 0.0;
                Vehicle::bogie_side(&p)
            }
            RunningGear::LoadedWheel {
                wheel_mass,
                wheel_radius,
            } => Vehicle::loaded_wheel(wheel_mass, load, wheel_radius),
        }
    }

    /// The wheel radius (m).
    pub fn wheel_radius(&self) -> f64 {
        match *self {
            RunningGear::Trucks(p) => p.wheel_radius,
            RunningGear::LoadedWheel { wheel_radius, .. } => wheel_radius,
        }
    }
}

/// A type of car: geometry and running gear.
#[derive(Clone, Debug, PartialEq)]
pub struct CarType {
    pub name: String,
    pub length_over_couplers: f64,
    /// Distance between truck centres (m; unused for a lone test wheel).
    pub truck_centres: f64,
    pub gear: RunningGear,
    /// Static wheel loads of the loaded and the empty car (N).
    pub loaded_wheel_load: f64,
    pub empty_wheel_load: f64,
}

/// Where a tread defect sits on the wheel.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// The defect's start is this far round the wheel (rad) from the
    /// contact point at the start of the run.
    Phase(f64),
    /// The defect's start meets the rail at this track position (m) in the
    /// first revolution after the wheel reaches it.
    StrikesAt(f64),
}

/// A tread defect of one wheel; its start on the wheel is fixed when the
/// train is put on the track ([`Placement`]).
#[derive(Clone, Debug)]
pub struct TreadDefect {
    pub description: String,
    pub placement: Placement,
    pub defect: WheelDefect,
}

impl TreadDefect {
    /// The defect with its start at the arc position the placement gives,
    /// for a wheel of radius `r` whose contact starts at track position `x0`
    /// in the whole train's run, on a run that starts after the wheel has
    /// rolled `rolled` (m; a group of a segmented pass): the arc it has
    /// rolled is taken off the start.
    fn placed(&self, x0: f64, r: f64, rolled: f64) -> WheelDefect {
        let circumference = 2.0 * std::f64::consts::PI * r;
        let start = match self.placement {
            Placement::Phase(angle) => angle * r,
            Placement::StrikesAt(x) => x - x0,
        };
        let start = (start - rolled).rem_euclid(circumference);
        let mut d = self.defect.clone();
        match &mut d {
            WheelDefect::Haversine { start: s, .. }
            | WheelDefect::Chord { start: s, .. }
            | WheelDefect::Measured { start: s, .. } => *s = start,
        }
        d
    }
}

/// One car of a train.
#[derive(Clone, Debug)]
pub struct Car {
    pub kind: CarType,
    /// Whether the car is loaded, for reports ("loaded", "empty", "explicit").
    pub load_state: String,
    /// Mean static wheel load (N).
    pub wheel_load: f64,
    /// Leading truck less trailing truck, per wheel (N).
    pub end_imbalance: f64,
    /// Left less right, per wheel (N).
    pub side_imbalance: f64,
}

impl Car {
    /// Static load of every wheel of the truck side (`truck` 1 or 2).
    pub fn side_load(&self, truck: usize, side: Side) -> f64 {
        let end = if truck == 1 { 0.5 } else { -0.5 } * self.end_imbalance;
        let lateral = match side {
            Side::Left => 0.5,
            Side::Right => -0.5,
        } * self.side_imbalance;
        self.wheel_load + end + lateral
    }

    /// Truck centres behind the car's front coupler (m): two trucks
    /// `truck_centres` apart about the car's middle, or a lone test wheel
    /// at the middle.
    fn truck_offsets(&self) -> Vec<f64> {
        let (l, t) = (self.kind.length_over_couplers, self.kind.truck_centres);
        match self.kind.gear {
            RunningGear::Trucks(_) => vec![(l - t) / 2.0, (l + t) / 2.0],
            RunningGear::LoadedWheel { .. } => vec![l / 2.0],
        }
    }
}

/// A train: cars in order, the contact model of every wheel, and the tread
/// defects of the wheels that have them.
#[derive(Clone, Debug)]
pub struct Train {
    pub name: String,
    pub source: String,
    pub cars: Vec<Car>,
    pub contact: ContactModel,
    pub treads: BTreeMap<WheelId, Vec<TreadDefect>>,
    /// Complete wheelsets under every truck (on coupled rails only), or
    /// `None`: each truck side's wheels on their own (Model III).
    pub wheelset: Option<Wheelset>,
}

/// A wheel of a train as placed on one rail.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedWheel {
    pub id: WheelId,
    /// Contact position at the start (m).
    pub x: f64,
    pub static_load: f64,
    pub radius: f64,
}

/// Which of a train's trucks a simulation carries, and how far the train
/// has run when it starts: the whole train from the start, or a group of
/// a segmented pass (`crate::run::segmented`).
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// Trucks in train order ([`Train::truck_count`]).
    pub trucks: std::ops::Range<usize>,
    /// The distance the train has run (m) when this part's run starts.
    pub rolled: f64,
}

impl Part {
    /// Every truck of `train`, from the start.
    pub fn whole(train: &Train) -> Self {
        Self {
            trucks: 0..train.truck_count(),
            rolled: 0.0,
        }
    }
}

/// A truck (or lone test wheel) of a train: which car and truck, and its
/// centre's distance behind the train's front coupler (m).
struct TruckPlace<'a> {
    car: usize,
    truck: usize,
    offset: f64,
    kind: &'a Car,
}

impl Train {
    /// Every truck in train order.
    fn trucks(&self) -> Vec<TruckPlace<'_>> {
        let mut front = 0.0;
        let mut out = Vec::new();
        for (k, car) in self.cars.iter().enumerate() {
            for (t, offset) in car.truck_offsets().into_iter().enumerate() {
                out.push(TruckPlace {
                    car: k + 1,
                    truck: t + 1,
                    offset: front + offset,
                    kind: car,
                });
            }
            front += car.kind.length_over_couplers;
        }
        out
    }

    /// The number of trucks (a lone test wheel counts as one).
    pub fn truck_count(&self) -> usize {
        self.trucks().len()
    }

    /// Each truck's car (counted from 0), in train order.
    pub fn truck_cars(&self) -> Vec<usize> {
        self.trucks().iter().map(|t| t.car - 1).collect()
    }

    /// Each car's front coupler's distance behind the train's front
    /// coupler (m), and the train's rear coupler's last.
    pub fn coupler_offsets(&self) -> Vec<f64> {
        let mut at = 0.0;
        let mut out = vec![0.0];
        for car in &self.cars {
            at += car.kind.length_over_couplers;
            out.push(at);
        }
        out
    }

    /// The leading axle's distance behind the front coupler (m).
    pub fn lead_axle_offset(&self) -> f64 {
        self.axle_offsets().first().copied().unwrap_or(0.0)
    }

    /// Every axle's distance behind the front coupler (m), in train order.
    fn axle_offsets(&self) -> Vec<f64> {
        self.axle_offsets_of(&(0..self.truck_count()))
    }

    /// The axles of `trucks`, as [`Self::axle_offsets`].
    fn axle_offsets_of(&self, trucks: &std::ops::Range<usize>) -> Vec<f64> {
        self.trucks()[trucks.clone()]
            .iter()
            .flat_map(|t| {
                t.kind
                    .kind
                    .gear
                    .axle_offsets()
                    .into_iter()
                    .map(move |a| t.offset - a)
            })
            .collect()
    }

    /// Distance from the leading to the trailing axle (m).
    pub fn wheel_span(&self) -> f64 {
        let offsets = self.axle_offsets();
        match (offsets.first(), offsets.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Length over couplers (m).
    pub fn length(&self) -> f64 {
        self.cars.iter().map(|c| c.kind.length_over_couplers).sum()
    }

    /// Number of axles.
    pub fn axles(&self) -> usize {
        self.axle_offsets().len()
    }

    /// The contact model of a wheel carrying `load`: a linearised Hertz law
    /// is linearised about it.
    fn contact_for(&self, load: f64) -> ContactModel {
        match self.contact {
            ContactModel::Point(ContactLaw::LinearHertz { constant, .. }) => {
                ContactModel::Point(ContactLaw::LinearHertz {
                    constant,
                    static_load: load,
                })
            }
            other => other,
        }
    }

    /// The vehicles of one rail of `part` of the train, whose leading
    /// axle starts the whole train's run at `lead_x`: the riders (one per
    /// truck side, in train order, on track rail `rail`) and their wheels.
    pub fn riders(
        &self,
        side: Side,
        rail: usize,
        lead_x: f64,
        part: &Part,
    ) -> Result<(Vec<Rider>, Vec<PlacedWheel>), (WheelId, VehicleError)> {
        let Some(&first) = self.axle_offsets().first() else {
            return Ok((Vec::new(), Vec::new()));
        };
        let (mut riders, mut wheels) = (Vec::new(), Vec::new());
        for t in self.trucks().drain(part.trucks.clone()) {
            let id = |axle| WheelId {
                car: t.car,
                truck: t.truck,
                axle,
                side,
            };
            let load = t.kind.side_load(t.truck, side);
            let vehicle = t.kind.kind.gear.vehicle(load).map_err(|e| (id(1), e))?;
            let centre = lead_x - (t.offset - first);
            let mut defects = Vec::new();
            for (a, w) in vehicle.wheels.iter().enumerate() {
                let (treads, placed) = self.place_wheel(id(a + 1), centre, w, part.rolled);
                defects.push(treads);
                wheels.push(placed);
            }
            riders.push(Rider {
                vehicle,
                start: centre + part.rolled,
                contact: self.contact_for(load),
                defects,
                rail,
            });
        }
        Ok((riders, wheels))
    }

    /// Wheel `id` of a vehicle whose reference point starts the whole
    /// train's run at `centre`, on a run that starts `rolled` later: its
    /// tread defects placed where it rolls, and its place (in the whole
    /// train's run).
    fn place_wheel(
        &self,
        id: WheelId,
        centre: f64,
        w: &VehicleWheel,
        rolled: f64,
    ) -> (Vec<WheelDefect>, PlacedWheel) {
        let x = centre + w.offset;
        let treads = self
            .treads
            .get(&id)
            .map(|ts| ts.iter().map(|t| t.placed(x, w.radius, rolled)).collect())
            .unwrap_or_default();
        let placed = PlacedWheel {
            id,
            x,
            static_load: w.static_load,
            radius: w.radius,
        };
        (treads, placed)
    }

    /// The trucks on complete wheelsets `wheelset`, on both rails of a
    /// coupled track, with the leading axle at `lead_x`: one vehicle a
    /// truck ([`Vehicle::truck`]), and each side's wheels.
    pub fn truck_riders(
        &self,
        wheelset: &ReducedWheelset,
        lead_x: f64,
        part: &Part,
    ) -> Result<TruckRiders, (WheelId, VehicleError)> {
        let Some(&first) = self.axle_offsets().first() else {
            return Ok((Vec::new(), [Vec::new(), Vec::new()]));
        };
        let (mut riders, mut wheels) = (Vec::new(), [Vec::new(), Vec::new()]);
        for t in self.trucks().drain(part.trucks.clone()) {
            let id = |axle, side| WheelId {
                car: t.car,
                truck: t.truck,
                axle,
                side,
            };
            let RunningGear::Trucks(gear) = t.kind.kind.gear else {
                return Err((id(1, Side::Left), VehicleError::NoTruck));
            };
            let side = |s: Side| BogieSide {
                static_load: t.kind.side_load(t.truck, s),
                load_imbalance: 0.0,
                ..gear
            };
            let (left, right) = (side(Side::Left), side(Side::Right));
            let vehicle = Vehicle::truck([&left, &right], wheelset).map_err(|e| (id(1, Side::Left), e))?;
            let centre = lead_x - (t.offset - first);
            let mut defects = Vec::new();
            for (k, w) in vehicle.wheels.iter().enumerate() {
                let (treads, placed) =
                    self.place_wheel(id(k % 2 + 1, Side::BOTH[w.rail]), centre, w, part.rolled);
                defects.push(treads);
                wheels[w.rail].push(placed);
            }
            riders.push(Rider {
                vehicle,
                start: centre + part.rolled,
                contact: self.contact,
                defects,
                rail: 0,
            });
        }
        Ok((riders, wheels))
    }
}

/// The trucks of a train on complete wheelsets, and the left and the
/// right rail's wheels ([`Train::truck_riders`]).
pub type TruckRiders = (Vec<Rider>, [Vec<PlacedWheel>; 2]);

/// Track beyond the outermost wheels in a window sized for the train (m):
/// eight times the decay length (about 1 m) of the rail's static
/// deflection on timber or concrete ties.
pub const WINDOW_MARGIN: f64 = 8.0;

/// The least track beyond the outermost wheels a window may leave (m).
pub const MIN_WINDOW_MARGIN: f64 = 3.0;

/// How far before the site's first tie the leading axle starts (m).
pub const LEAD_IN: f64 = 3.0;

/// How far past the site's last tie the trailing axle ends (m).
pub const LEAD_OUT: f64 = 1.0;

/// Trains of more cars than this are segmented by `auto`.
pub const AUTO_CARS: usize = 8;

/// Cars a group of an `auto` segmentation holds (the last may hold fewer).
pub const AUTO_GROUP_CARS: usize = 2;

/// How a train's pass is run: in one window, or cut at couplings into
/// groups of cars (`crate::run::segmented`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Segments {
    /// One window for the whole train.
    Whole,
    /// Whole up to [`AUTO_CARS`] cars, else groups of [`AUTO_GROUP_CARS`].
    Auto,
    /// This many groups of cars, as even as the cars allow.
    Groups(usize),
}

impl Segments {
    /// The scenario key's rule.
    pub const RULE: &'static str = "must be \"whole\", \"auto\" or a number of groups >= 1";

    /// Its name in a scenario (the number of groups as a number).
    pub fn name(self) -> String {
        match self {
            Segments::Whole => "whole".into(),
            Segments::Auto => "auto".into(),
            Segments::Groups(n) => n.to_string(),
        }
    }

    /// `whole`, `auto` or a number of groups.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "whole" => Some(Segments::Whole),
            "auto" => Some(Segments::Auto),
            n => n.parse().ok().filter(|&n| n >= 1).map(Segments::Groups),
        }
    }

    /// The groups a train of `cars` cars runs in (1: the whole train).
    pub fn groups_for(self, cars: usize) -> usize {
        match self {
            Segments::Whole => 1,
            Segments::Auto if cars > AUTO_CARS => cars.div_ceil(AUTO_GROUP_CARS),
            Segments::Auto => 1,
            Segments::Groups(n) => n.min(cars).max(1),
        }
    }
}

/// How the groups of a segmented pass are cut: the trucks of each
/// neighbouring group a group carries as guards, and the track its run
/// covers before it is first needed (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    pub guard_trucks: usize,
    pub run_in_m: f64,
}

impl Default for Cut {
    /// Two guard trucks a side (a whole neighbouring car): the 20-car coal
    /// train in pairs of cars came within 0.48% of static of the whole
    /// window for its struck wheels, its detector readings within 0.13%,
    /// against 0.55% and 0.61% with one, at 1.28 times the cost
    /// (`tests/segmented.rs`, README). A 10 m run-in.
    fn default() -> Self {
        Self {
            guard_trucks: 2,
            run_in_m: 10.0,
        }
    }
}

/// Errors in putting a train on the track.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(
        "the train's axles span {span:.2} m, so a window of {ties} ties ({length:.2} m) leaves less than {MIN_WINDOW_MARGIN} m of track beyond them: use at least {needed} ties"
    )]
    WindowTooShort {
        ties: usize,
        length: f64,
        span: f64,
        needed: usize,
    },
    #[error("a train runs on discrete ties (the site's track is continuously supported)")]
    NotDiscrete,
    #[error(
        "complete wheelsets join the two rails' wheels: they need coupled rails (the site's track.rails = \"independent\")"
    )]
    WheelsetNeedsCoupledRails,
    #[error(
        "complete wheelsets carry wheels of two loads, which one linearised Hertz law cannot: use contact = \"hertz\""
    )]
    WheelsetNeedsOneContactLaw,
    #[error("the wheelset cannot be reduced to its wheels, journals and modes: {0}")]
    Wheelset(String),
    #[error("{id}: {source}")]
    Vehicle { id: WheelId, source: VehicleError },
    /// A simulation failed: of one side's rail, or (`None`) of both rails
    /// coupled.
    #[error("{}: {source}", rails_label(*side))]
    Sim { side: Option<Side>, source: SimError },
}

/// "left rail", "right rail", or "both rails" (`None`: coupled).
pub fn rails_label(side: Option<Side>) -> String {
    match side {
        Some(s) => format!("{} rail", s.name()),
        None => "both rails".to_string(),
    }
}

/// The mean tie spacing of `line`'s site (m).
fn site_spacing(line: &Line) -> f64 {
    let ties = line.site.support.ties();
    (ties[ties.len() - 1].x - ties[0].x) / (ties.len() - 1) as f64
}

/// A train's pass over a site: where its leading axle starts, how far it
/// runs, and the FE window it runs in.
#[derive(Clone, Debug, PartialEq)]
pub struct Pass {
    pub lead_x: f64,
    pub distance: f64,
    pub window_ties: usize,
}

impl Pass {
    /// The pass of `train` over the ties of `line`'s site: the leading axle
    /// [`LEAD_IN`] before the first tie (or at `lead_x`), running until the
    /// trailing axle is [`LEAD_OUT`] past the last (or `distance`), in a
    /// window of `window_ties` (default: the train plus [`WINDOW_MARGIN`]
    /// at each end).
    pub fn over_site(
        train: &Train,
        line: &Line,
        lead_x: Option<f64>,
        distance: Option<f64>,
        window_ties: Option<usize>,
    ) -> Result<Self, TrainError> {
        let ties = line.site.support.ties();
        let (first, last) = (ties[0].x, ties[ties.len() - 1].x);
        let spacing = site_spacing(line);
        let span = train.wheel_span();
        let ties_for = |margin: f64| ((span + 2.0 * margin) / spacing).ceil() as usize + 1;
        let window_ties = match window_ties {
            None => ties_for(WINDOW_MARGIN),
            Some(n) if n >= ties_for(MIN_WINDOW_MARGIN) => n,
            Some(n) => {
                return Err(TrainError::WindowTooShort {
                    ties: n,
                    length: n.saturating_sub(1) as f64 * spacing,
                    span,
                    needed: ties_for(MIN_WINDOW_MARGIN),
                });
            }
        };
        let lead_x = lead_x.unwrap_or(first - LEAD_IN);
        let distance = distance.unwrap_or((last + LEAD_OUT - (lead_x - span)).max(0.0));
        Ok(Self {
            lead_x,
            distance,
            window_ties,
        })
    }

    /// This pass for `trucks` of `train` alone: the same start and
    /// distance, in a window that leaves [`WINDOW_MARGIN`] beyond their
    /// outermost wheels at each end. A window is centred on its wheels'
    /// mean position ([`Simulation::on_line`]), which for a group with
    /// guards lies off the middle of its span, so the window spans twice
    /// the farther end's distance from the mean.
    pub fn for_trucks(&self, train: &Train, line: &Line, trucks: &std::ops::Range<usize>) -> Self {
        let axles = train.axle_offsets_of(trucks);
        let mean = axles.iter().sum::<f64>() / axles.len().max(1) as f64;
        let half = axles.iter().map(|a| (a - mean).abs()).fold(0.0, f64::max);
        Self {
            window_ties: ((2.0 * (half + WINDOW_MARGIN)) / site_spacing(line)).ceil() as usize + 1,
            ..self.clone()
        }
    }

    /// The track beyond `train`'s outermost wheels at each end of the
    /// window (m): at least [`WINDOW_MARGIN`] by default.
    pub fn window_margin(&self, train: &Train, line: &Line) -> f64 {
        let length = self.window_ties.saturating_sub(1) as f64 * site_spacing(line);
        (length - train.wheel_span()) / 2.0
    }

    /// About how many freedoms a simulation of this pass has, measured on
    /// small windows before the big one is built: its site ties at the
    /// count a tie of (up to) the site's first 64 ties, the rest at the
    /// growth of an approach window by one tie.
    pub fn window_freedoms(&self, line: &Line) -> usize {
        use crate::model::track::Track;
        let dof = |first: i64, n: usize| Track::build(line.window(first, n)).dof();
        let site_ties = line.site.support.ties().len().min(self.window_ties);
        let sample = site_ties.min(64);
        let site = dof(0, sample) * site_ties / sample;
        let far = -(self.window_ties as i64) - 10;
        let approach = dof(far, 4) - dof(far, 3);
        site + (self.window_ties - site_ties) * approach
    }

    /// Both rails' simulations of `train` on `line`, each settled in
    /// static equilibrium, at `speed` with step `dt`: one per rail, built in
    /// parallel (independent rails), or one for both (coupled rails).
    pub fn build(
        &self,
        train: &Train,
        line: &Line,
        rail_defects: &[RailDefect],
        speed: f64,
        dt: f64,
    ) -> Result<TrainRun, TrainError> {
        self.build_part(train, line, rail_defects, speed, dt, &Part::whole(train))
    }

    /// The whole train's wheels on each rail, left then right, in the
    /// order its simulations number them ([`Self::build`]), without
    /// building them; each [`RailRun`] names rail `k` of simulation 0.
    pub fn rail_runs(&self, train: &Train) -> Result<Vec<RailRun>, TrainError> {
        let whole = Part::whole(train);
        let vehicle = |(id, source)| TrainError::Vehicle { id, source };
        let wheels = match &train.wheelset {
            Some(wheelset) => {
                train
                    .truck_riders(&reduced_wheelset(wheelset)?, self.lead_x, &whole)
                    .map_err(vehicle)?
                    .1
            }
            None => {
                let side = |s| {
                    train
                        .riders(s, 0, self.lead_x, &whole)
                        .map(|(_, w)| w)
                        .map_err(vehicle)
                };
                [side(Side::Left)?, side(Side::Right)?]
            }
        };
        Ok(both_rails(wheels))
    }

    /// [`Self::build`] for `part` of the train: its trucks alone, placed
    /// where the whole train has them after it has run `part.rolled` (this
    /// pass's `lead_x` is the whole train's start).
    pub fn build_part(
        &self,
        train: &Train,
        line: &Line,
        rail_defects: &[RailDefect],
        speed: f64,
        dt: f64,
        part: &Part,
    ) -> Result<TrainRun, TrainError> {
        if line.site.support.ties().len() < 2 {
            return Err(TrainError::NotDiscrete);
        }
        let riders = |side: Side, rail: usize| {
            train
                .riders(side, rail, self.lead_x, part)
                .map_err(|(id, source)| TrainError::Vehicle { id, source })
        };
        let simulate = |riders: Vec<Rider>, side: Option<Side>| {
            Simulation::on_line(
                line.clone(),
                self.window_ties,
                riders,
                rail_defects.to_vec(),
                speed,
                dt,
            )
            .map_err(|source| TrainError::Sim { side, source })
        };
        match (line.site.rails, &train.wheelset) {
            (Rails::Coupled, Some(wheelset)) => {
                if matches!(train.contact, ContactModel::Point(ContactLaw::LinearHertz { .. })) {
                    return Err(TrainError::WheelsetNeedsOneContactLaw);
                }
                let reduced = reduced_wheelset(wheelset)?;
                let (riders, wheels) = train
                    .truck_riders(&reduced, self.lead_x, part)
                    .map_err(|(id, source)| TrainError::Vehicle { id, source })?;
                Ok(TrainRun::on_both_rails(simulate(riders, None)?, wheels))
            }
            (_, Some(_)) => Err(TrainError::WheelsetNeedsCoupledRails),
            // an antisymmetric track is refused by its simulations
            (Rails::Independent | Rails::Antisymmetric, None) => std::thread::scope(|scope| {
                let handles: Vec<_> = Side::BOTH
                    .into_iter()
                    .map(|side| {
                        scope.spawn(move || {
                            let (riders, wheels) = riders(side, 0)?;
                            Ok((simulate(riders, Some(side))?, wheels))
                        })
                    })
                    .collect();
                let mut run = TrainRun::default();
                for (k, (h, side)) in handles.into_iter().zip(Side::BOTH).enumerate() {
                    let (sim, wheels) = h.join().expect("building a rail does not panic")?;
                    run.sims.push(sim);
                    run.rails.push(RailRun {
                        side,
                        wheels,
                        sim: k,
                        rail: 0,
                    });
                }
                Ok(run)
            }),
            (Rails::Coupled, None) => {
                let (mut all, mut wheels) = (Vec::new(), [Vec::new(), Vec::new()]);
                for (rail, side) in Side::BOTH.into_iter().enumerate() {
                    let (riders, placed) = riders(side, rail)?;
                    all.extend(riders);
                    wheels[rail] = placed;
                }
                Ok(TrainRun::on_both_rails(simulate(all, None)?, wheels))
            }
        }
    }
}

/// `wheelset` reduced to its wheels, journals and modes below its cut-off.
fn reduced_wheelset(wheelset: &Wheelset) -> Result<ReducedWheelset, TrainError> {
    wheelset
        .model()
        .reduced(wheelset.modes_below_hz)
        .map_err(|e| TrainError::Wheelset(e.to_string()))
}

/// The left and the right rail's `wheels` as rails 0 and 1 of simulation 0.
fn both_rails(wheels: [Vec<PlacedWheel>; 2]) -> Vec<RailRun> {
    Side::BOTH
        .into_iter()
        .zip(wheels)
        .enumerate()
        .map(|(rail, (side, wheels))| RailRun {
            side,
            wheels,
            sim: 0,
            rail,
        })
        .collect()
}

/// A train's simulations: one per rail (independent rails) or one for both
/// (coupled), and each rail's side and wheels.
#[derive(Default)]
pub struct TrainRun {
    pub sims: Vec<Simulation>,
    /// Left, then right.
    pub rails: Vec<RailRun>,
}

/// One rail of a train: its side, its wheels in its simulation's order, and
/// which simulation and which rail of its track it is.
pub struct RailRun {
    pub side: Side,
    pub wheels: Vec<PlacedWheel>,
    pub sim: usize,
    pub rail: usize,
}

impl TrainRun {
    /// One simulation of both rails of a coupled track, with the left and
    /// the right rail's wheels.
    fn on_both_rails(sim: Simulation, wheels: [Vec<PlacedWheel>; 2]) -> Self {
        Self {
            sims: vec![sim],
            rails: both_rails(wheels),
        }
    }

    /// Rail `r` as its observer sees it.
    pub fn view(&self, r: usize) -> RailView<'_> {
        let rail = &self.rails[r];
        self.sims[rail.sim].rail(rail.rail)
    }
}

/// Let each rail's observer see its simulation's present state (the
/// settled start, before [`run_rails`]).
pub fn observe_rails<O: Observer>(run: &TrainRun, observers: &mut [O]) {
    for (r, observer) in observers.iter_mut().enumerate().take(run.rails.len()) {
        observer.observe(&run.view(r));
    }
}

/// Advance every simulation of the train by `steps`, each on its own
/// thread (they are independent, so the result does not depend on the
/// threads), calling its rails' observers after each step; `progress`
/// counts the steps done over all rails. The first error of any
/// simulation is returned.
pub fn run_rails<O: Observer + Send>(
    run: &mut TrainRun,
    observers: &mut [O],
    steps: usize,
    progress: &AtomicUsize,
) -> Result<(), SimError> {
    let failed = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let handles: Vec<_> = per_simulation(run, observers)
            .into_iter()
            .map(|(sim, rails, mine)| {
                let failed = &failed;
                scope.spawn(move || advance(sim, &rails, mine, steps, progress, failed))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a rail's thread does not panic"))
            .collect::<Result<Vec<()>, SimError>>()
            .map(|_| ())
    })
}

/// [`run_rails`] with each simulation a task of rayon's pool rather than a
/// thread of its own, so that a pool running several trains (a segmented
/// pass's groups) keeps every core busy when fewer trains than cores are
/// left. The first error, in the simulations' order, is returned. (Two
/// simulations a task, stepped side by side as [`run_rails_in_turn`] steps
/// them, measured no faster here: 20 cars in 10 groups on two cores, 93.8
/// and 95.0 s against 93.9 and 93.9 s.)
pub fn run_rails_on_pool<O: Observer + Send>(
    run: &mut TrainRun,
    observers: &mut [O],
    steps: usize,
    progress: &AtomicUsize,
) -> Result<(), SimError> {
    let failed = AtomicBool::new(false);
    let done: Vec<Result<(), SimError>> = per_simulation(run, observers)
        .into_par_iter()
        .map(|(sim, rails, mine)| advance(sim, &rails, mine, steps, progress, &failed))
        .collect();
    done.into_iter().collect()
}

/// [`run_rails`] on the caller's thread, two simulations at a time stepped
/// side by side ([`advance_pair`]; the same result: they are independent).
/// The first error of the first pair is returned.
pub fn run_rails_in_turn<O: Observer>(
    run: &mut TrainRun,
    observers: &mut [O],
    steps: usize,
    progress: &AtomicUsize,
) -> Result<(), SimError> {
    let never = AtomicBool::new(false);
    let mut work = per_simulation(run, observers).into_iter();
    while let Some(first) = work.next() {
        match work.next() {
            Some(second) => advance_pair(first, second, steps, progress)?,
            None => {
                let (sim, rails, mine) = first;
                advance(sim, &rails, mine, steps, progress, &never)?;
            }
        }
    }
    Ok(())
}

/// Each simulation with its track rails and their observers (the train's
/// rails list a simulation's rails together, and `observers` follow them).
type SimulationWork<'a, O> = (&'a mut Simulation, Vec<usize>, &'a mut [O]);

/// The train's simulations, each with the work of its rails
/// ([`SimulationWork`]).
fn per_simulation<'a, O>(run: &'a mut TrainRun, observers: &'a mut [O]) -> Vec<SimulationWork<'a, O>> {
    assert_eq!(run.rails.len(), observers.len(), "one observer per rail");
    let rails_of = rails_per_sim(run);
    let mut rest = observers;
    run.sims
        .iter_mut()
        .zip(rails_of)
        .map(|(sim, rails)| {
            let (mine, others) = std::mem::take(&mut rest).split_at_mut(rails.len());
            rest = others;
            (sim, rails, mine)
        })
        .collect()
}

/// The track rails of each simulation, in the order of the train's rails
/// (which list a simulation's rails together).
fn rails_per_sim(run: &TrainRun) -> Vec<Vec<usize>> {
    let mut of = vec![Vec::new(); run.sims.len()];
    for r in &run.rails {
        of[r.sim].push(r.rail);
    }
    of
}

/// Step one simulation `steps` times, showing each of its `rails` to its
/// observer after each step, unless `failed` is set (by another
/// simulation); an error of this one sets it.
fn advance<O: Observer>(
    sim: &mut Simulation,
    rails: &[usize],
    observers: &mut [O],
    steps: usize,
    progress: &AtomicUsize,
    failed: &AtomicBool,
) -> Result<(), SimError> {
    for _ in 0..steps {
        if failed.load(Ordering::Relaxed) {
            break;
        }
        if let Err(e) = sim.step() {
            failed.store(true, Ordering::Relaxed);
            return Err(e);
        }
        observe_step(sim, rails, observers, progress);
    }
    Ok(())
}

/// [`advance`] of two simulations on one thread, stepped side by side
/// ([`Simulation::step_pair`]: a train's two rails substitute in one pass),
/// with the results each has on its own.
fn advance_pair<O: Observer>(
    (sim_a, rails_a, observers_a): SimulationWork<'_, O>,
    (sim_b, rails_b, observers_b): SimulationWork<'_, O>,
    steps: usize,
    progress: &AtomicUsize,
) -> Result<(), SimError> {
    let mut patterns = SharedPatterns::default();
    for _ in 0..steps {
        Simulation::step_pair(sim_a, sim_b, &mut patterns)?;
        observe_step(sim_a, &rails_a, observers_a, progress);
        observe_step(sim_b, &rails_b, observers_b, progress);
    }
    Ok(())
}

/// Show each of `sim`'s `rails` to its observer after a step, and count
/// their steps.
fn observe_step<O: Observer>(sim: &Simulation, rails: &[usize], observers: &mut [O], progress: &AtomicUsize) {
    for (&rail, observer) in rails.iter().zip(observers.iter_mut()) {
        observer.observe(&sim.rail(rail));
    }
    progress.fetch_add(rails.len(), Ordering::Relaxed);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(load: f64) -> Car {
        Car {
            kind: CarType {
                name: "test".into(),
                length_over_couplers: 16.0,
                truck_centres: 12.0,
                gear: RunningGear::Trucks(crate::scenario::presets::cp_bogie(load)),
                loaded_wheel_load: load,
                empty_wheel_load: load,
            },
            load_state: "loaded".into(),
            wheel_load: load,
            end_imbalance: 10e3,
            side_imbalance: 4e3,
        }
    }

    fn train(cars: usize) -> Train {
        Train {
            name: "test".into(),
            source: String::new(),
            cars: (0..cars).map(|_| car(146.8e3)).collect(),
            contact: ContactModel::Point(ContactLaw::Hertz { constant: 1e11 }),
            treads: BTreeMap::new(),
            wheelset: None,
        }
    }

    #[test]
    fn wheels_are_placed_by_car_geometry() {
        let t = train(2);
        let (riders, wheels) = t.riders(Side::Left, 0, 100.0, &Part::whole(&t)).unwrap();
        assert_eq!(riders.len(), 4);
        let xs: Vec<f64> = wheels.iter().map(|w| w.x).collect();
        // car 1: trucks 2 m and 14 m behind its front, axles 0.89 m either side
        let expect = [100.0, 98.22, 88.0, 86.22, 84.0, 82.22, 72.0, 70.22];
        for (x, e) in xs.iter().zip(expect) {
            assert!((x - e).abs() < 1e-9, "{xs:?}");
        }
        assert!((t.wheel_span() - 29.78).abs() < 1e-9);
        assert_eq!(
            wheels[5].id,
            WheelId {
                car: 2,
                truck: 1,
                axle: 2,
                side: Side::Left
            }
        );
    }

    #[test]
    fn imbalances_split_the_loads() {
        let c = car(100e3);
        assert_eq!(c.side_load(1, Side::Left), 107e3);
        assert_eq!(c.side_load(2, Side::Right), 93e3);
        let total: f64 = [1, 2]
            .iter()
            .flat_map(|&t| Side::BOTH.map(|s| c.side_load(t, s)))
            .sum();
        assert_eq!(total, 400e3);
    }

    #[test]
    fn a_defect_strikes_where_it_is_placed() {
        let tread = TreadDefect {
            description: "flat".into(),
            placement: Placement::StrikesAt(10.3),
            defect: WheelDefect::Haversine {
                start: 0.0,
                length: 0.05,
                depth: 1e-4,
            },
        };
        let r = 0.4572;
        let d = tread.placed(8.0, r, 0.0);
        // after rolling 2.3 m the contact point's arc is 2.3 m: the start
        assert!(d.depth(2.3 + 0.025, r) > 0.99e-4);
        let phased = TreadDefect {
            placement: Placement::Phase(std::f64::consts::PI),
            ..tread
        };
        let WheelDefect::Haversine { start, .. } = phased.placed(8.0, r, 0.0) else {
            panic!()
        };
        assert!((start - std::f64::consts::PI * r).abs() < 1e-12);
    }
}
