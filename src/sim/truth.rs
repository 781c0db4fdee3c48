//! Ground truth of a run: what the simulation knows and a detector does not.
//!
//! [`GroundTruth`] observes a [`Simulation`] after every step and keeps, per
//! wheel, the contact force history with its peak and minimum, and the rail's
//! displacement, neutral-axis shear strain (eq 2.22) and acceleration under
//! the wheel; the bearing (primary suspension) force; and the pad and ballast
//! forces at chosen ties. [`Extremes`] keeps only each wheel's peak and
//! minimum, for long runs of many wheels. The engine does not know who
//! listens: anything implementing [`Observer`] can be driven by [`run`].

use crate::sim::{RailView, SimError, Simulation};

/// Something that watches a simulation step by step.
pub trait Observer {
    fn observe(&mut self, sim: &RailView);
}

/// Advance `sim` by `steps`, calling `observer` after each.
pub fn run(sim: &mut Simulation, steps: usize, observer: &mut dyn Observer) -> Result<(), SimError> {
    observer.observe(&sim.rail(0));
    for _ in 0..steps {
        sim.step()?;
        observer.observe(&sim.rail(0));
    }
    Ok(())
}

/// What is recorded of each wheel, in the order of [`GroundTruth::rows`].
const WHEEL_COLUMNS: [&str; 7] = [
    "x_m",
    "contact_n",
    "longitudinal_n",
    "rail_u_m",
    "rail_shear",
    "rail_accel_m_s2",
    "bearing_n",
];

/// Extremes of one wheel's contact force: over the whole run, and on the
/// instrumented stretch alone (the `site_` fields: the truth a detector's
/// reading is scored against; NaN while the wheel has not been on it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelExtremes {
    pub static_load: f64,
    pub peak: f64,
    pub peak_time: f64,
    pub peak_x: f64,
    pub min: f64,
    pub site_peak: f64,
    pub site_peak_time: f64,
    pub site_peak_x: f64,
}

/// The stretch `[from, to]` (m) along a rail whose peaks are kept apart:
/// the instrumented one, from the first gauge to the last.
pub type Stretch = Option<[f64; 2]>;

/// The shortest stretch holding every position of `xs` (none for none).
pub fn stretch_of(xs: impl IntoIterator<Item = f64>) -> Stretch {
    xs.into_iter().fold(None, |z, x| match z {
        None => Some([x, x]),
        Some([a, b]) => Some([a.min(x), b.max(x)]),
    })
}

impl WheelExtremes {
    /// The extremes of a wheel whose first contact force is its static
    /// load `p`, at time `t` and position `x`.
    pub fn starting(p: f64, t: f64, x: f64) -> Self {
        Self {
            static_load: p,
            peak: p,
            peak_time: t,
            peak_x: x,
            min: p,
            site_peak: f64::NAN,
            site_peak_time: f64::NAN,
            site_peak_x: f64::NAN,
        }
    }

    /// The extremes of a wheel of static load `static_load` not yet
    /// observed (NaN).
    pub fn unobserved(static_load: f64) -> Self {
        Self {
            peak: f64::NAN,
            peak_time: f64::NAN,
            peak_x: f64::NAN,
            min: f64::NAN,
            ..Self::starting(static_load, f64::NAN, f64::NAN)
        }
    }

    /// Take in the contact force `p` at time `t` and position `x`, on
    /// `stretch` or not.
    pub fn update(&mut self, p: f64, t: f64, x: f64, stretch: Stretch) {
        if self.peak.is_nan() || p > self.peak {
            (self.peak, self.peak_time, self.peak_x) = (p, t, x);
        }
        self.min = if self.min.is_nan() { p } else { self.min.min(p) };
        let on_site = stretch.is_some_and(|[a, b]| (a..=b).contains(&x));
        if on_site && (self.site_peak.is_nan() || p > self.site_peak) {
            (self.site_peak, self.site_peak_time, self.site_peak_x) = (p, t, x);
        }
    }
}

/// Update each wheel's extremes with the simulation's present contact
/// forces; the first observation sets the static loads.
fn record_extremes(wheels: &mut Vec<WheelExtremes>, sim: &RailView, stretch: Stretch) {
    let t = sim.time();
    for (w, &p) in sim.contact_forces().iter().enumerate() {
        let x = sim.wheel_x(w);
        if w == wheels.len() {
            wheels.push(WheelExtremes::starting(p, t, x));
        }
        wheels[w].update(p, t, x, stretch);
    }
}

/// Only the extremes of every wheel's contact force: what a long run with
/// many wheels keeps when it needs no time histories.
#[derive(Clone, Debug, Default)]
pub struct Extremes {
    pub wheels: Vec<WheelExtremes>,
    pub stretch: Stretch,
}

impl Observer for Extremes {
    fn observe(&mut self, sim: &RailView) {
        record_extremes(&mut self.wheels, sim, self.stretch);
    }
}

/// The recorded truth.
#[derive(Clone, Debug, Default)]
pub struct GroundTruth {
    /// Ties whose pad and ballast forces are recorded.
    pub ties: Vec<usize>,
    /// Fixed positions along the rail (m) whose neutral-axis shear strain is
    /// recorded, as a shear gauge there would see it.
    pub gauges: Vec<f64>,
    /// Column names of [`Self::rows`].
    pub columns: Vec<String>,
    /// One row per observed instant.
    pub rows: Vec<Vec<f64>>,
    pub wheels: Vec<WheelExtremes>,
}

impl GroundTruth {
    /// A recorder for a simulation with `wheels` wheels, recording pad and
    /// ballast forces at `ties`.
    pub fn new(wheels: usize, ties: Vec<usize>, gauges: Vec<f64>) -> Self {
        let mut columns = vec!["t_s".to_string()];
        for w in 0..wheels {
            for c in WHEEL_COLUMNS {
                columns.push(format!("wheel{w}_{c}"));
            }
        }
        for t in &ties {
            columns.push(format!("tie{t}_pad_n"));
            columns.push(format!("tie{t}_ballast_n"));
        }
        for g in 0..gauges.len() {
            columns.push(format!("gauge{g}_shear"));
        }
        Self {
            ties,
            gauges,
            columns,
            rows: Vec::new(),
            wheels: Vec::new(),
        }
    }
}

impl Observer for GroundTruth {
    fn observe(&mut self, sim: &RailView) {
        let (u, v, a) = sim.state();
        let track = sim.track();
        let t = sim.time();
        let mut row = Vec::with_capacity(self.columns.len());
        row.push(t);
        for w in 0..sim.wheel_count() {
            let x = sim.wheel_x(w);
            let p = sim.contact_forces()[w];
            let field = sim.rail_field(x, u);
            row.extend([
                x,
                p,
                sim.longitudinal_forces()[w],
                field.map_or(f64::NAN, |f| f.displacement),
                field.map_or(f64::NAN, |f| f.shear_strain()),
                sim.rail_field(x, a).map_or(f64::NAN, |f| f.displacement),
                sim.bearing_force(w),
            ]);
        }
        record_extremes(&mut self.wheels, sim, None);
        for &i in &self.ties {
            let support = track.support_index(i, sim.index());
            row.push(track.pad_force(support, u, v));
            row.push(track.ballast_force(support, u, v));
        }
        for &x in &self.gauges {
            row.push(track.rail_shear_strain(sim.index(), x, u).unwrap_or(f64::NAN));
        }
        debug_assert_eq!(row.len(), self.columns.len(), "a value for every column");
        self.rows.push(row);
    }
}

impl GroundTruth {
    /// The time histories as CSV: the columns, then a row per step.
    pub fn csv(&self) -> String {
        let mut text = self.columns.join(",");
        text.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
            text += &cells.join(",");
            text.push('\n');
        }
        text
    }

    /// Largest value of a column, if it exists.
    pub fn column_peak(&self, name: &str, magnitude: bool) -> Option<f64> {
        let c = self.columns.iter().position(|n| n == name)?;
        Some(
            self.rows
                .iter()
                .map(|r| if magnitude { r[c].abs() } else { r[c] })
                .fold(f64::MIN, f64::max),
        )
    }
}

/// One stretch of a [`Trace`]: per simulation step its time and, per
/// wheel (rows of `wheels` values), the contact force (N), contact
/// position (m), rail displacement under the wheel and the wheel's own
/// displacement (m, up positive); and the rail's shape at the trace's
/// stations every `shape_every` steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceBlock {
    pub wheels: usize,
    pub times: Vec<f64>,
    pub contact: Vec<f64>,
    pub x: Vec<f64>,
    pub rail_u: Vec<f64>,
    pub wheel_u: Vec<f64>,
    /// `(time, rail displacement at each station)`.
    pub shapes: Vec<(f64, Vec<f64>)>,
}

impl TraceBlock {
    /// Add a wheel's `[contact, x, rail_u, wheel_u]` to the present step.
    pub fn push_wheel(&mut self, [p, x, rail_u, wheel_u]: [f64; 4]) {
        self.contact.push(p);
        self.x.push(x);
        self.rail_u.push(rail_u);
        self.wheel_u.push(wheel_u);
    }
}

/// Wheel `w`'s truth of a [`TraceBlock`] now: its contact force, position,
/// the rail's displacement under it (NaN off the window's rail) and its
/// own displacement.
pub fn wheel_truth(sim: &RailView, w: usize) -> [f64; 4] {
    let (u, _, _) = sim.state();
    let x = sim.wheel_x(w);
    [
        sim.contact_forces()[w],
        x,
        sim.rail_field(x, u).map_or(f64::NAN, |f| f.displacement),
        u[sim.wheel_dof(w)],
    ]
}

/// The full ground truth of a long run, streamed: every wheel at every
/// step, drained block by block ([`Trace::take`]) so memory stays bounded,
/// with each wheel's extremes kept for the whole run.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Stations along the rail (m) whose displacement makes the shape.
    pub stations: Vec<f64>,
    pub shape_every: usize,
    steps: usize,
    pub block: TraceBlock,
    pub extremes: Vec<WheelExtremes>,
    /// Where the extremes' site peaks are taken.
    pub stretch: Stretch,
}

impl Trace {
    /// A trace that samples the rail's shape at `stations` every
    /// `shape_every` steps (0: never) and keeps the site peaks of the
    /// wheels on `stretch`.
    pub fn new(stations: Vec<f64>, shape_every: usize, stretch: Stretch) -> Self {
        Self {
            stations,
            shape_every,
            stretch,
            ..Self::default()
        }
    }

    /// The block recorded since the last call.
    pub fn take(&mut self) -> TraceBlock {
        let wheels = self.block.wheels;
        std::mem::replace(
            &mut self.block,
            TraceBlock {
                wheels,
                ..TraceBlock::default()
            },
        )
    }
}

impl Observer for Trace {
    fn observe(&mut self, sim: &RailView) {
        let (u, _, _) = sim.state();
        let b = &mut self.block;
        b.wheels = sim.wheel_count();
        b.times.push(sim.time());
        for w in 0..sim.wheel_count() {
            b.push_wheel(wheel_truth(sim, w));
        }
        if self.shape_every > 0 && self.steps.is_multiple_of(self.shape_every) {
            let shape = self
                .stations
                .iter()
                .map(|&x| sim.rail_field(x, u).map_or(0.0, |f| f.displacement))
                .collect();
            b.shapes.push((sim.time(), shape));
        }
        self.steps += 1;
        record_extremes(&mut self.extremes, sim, self.stretch);
    }
}

/// Two observers watching the same run.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe(&mut self, sim: &RailView) {
        self.0.observe(sim);
        self.1.observe(sim);
    }
}
