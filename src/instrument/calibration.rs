//! Static calibration of a site's load circuits, as a wayside detector is
//! calibrated before service with a loading fixture (the thesis's CP site
//! was calibrated with the NRC vertical loading fixture, section 4.3.2; the
//! AAR's WILD specification asks for static calibration).
//!
//! The FE track under gravity is loaded statically by a vertical force `P`
//! on the rail at a chosen position, with lift-off (eqs 2.35-2.36: a pad in
//! tension opens, a rigid tie whose ballast would pull lifts off its bed,
//! a tie freed of its rail rests on its bed), and each circuit's
//! shear-strain differential is read relative to the unloaded track's:
//! - the **constant** `C = P / d(P)` for the calibration load at the crib
//!   centre (N per unit strain differential). For a Timoshenko rail with
//!   no support between the gauges `d = P / (kappa G A)` exactly, so `C`
//!   is `kappa G A` up to the mesh's error;
//! - the **linearity error**, `max |C d(P_k) - P_k| / (2 P)` over eight
//!   loads from `P/4` to `2P` (a share of full scale);
//! - the **detecting window**, the length over which the reading
//!   `C d(x) / P` of the load moved across the crib stays within the
//!   tolerance of 1 (section 4.3.2: about 280 mm at the CP site).

use crate::instrument::{Instrumentation, Measurand, Sensor};
use crate::model::track::{Line, Rails, Track};
use crate::numerics::solver::{SolverError, SparseCholesky};
use crate::sim::train::Side;

/// Passes of the lift-off iteration before it is declared unsettled.
const MAX_PASSES: usize = 200;

/// Position step of the window sweep (m).
const SWEEP_STEP: f64 = 0.002;

/// Ties of approach track either side of the site in the calibration model.
const APPROACH_TIES: i64 = 12;

/// Errors of a calibration.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Solver(#[from] SolverError),
    #[error("the supports' lift-off states did not settle under a static load at x = {x} m")]
    NotSettled { x: f64 },
    #[error("circuit {name}: the gauges at {x1} m and {x2} m read no differential under a load between them")]
    NoReading { name: String, x1: f64, x2: f64 },
}

/// A circuit's calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct CircuitCalibration {
    pub side: Side,
    pub name: String,
    /// The crib centre (midway between the gauges) where it was loaded (m).
    pub crib_centre: f64,
    /// Load per unit strain differential (N).
    pub constant: f64,
    /// Largest deviation from the line through zero, as a share of the
    /// full scale `2 P`.
    pub linearity_error: f64,
    /// Length of the flat detecting window (m), and its ends.
    pub window: f64,
    pub window_from: f64,
    pub window_to: f64,
    /// The unloaded track's strain differential (the circuit's zero).
    pub zero: f64,
}

/// The track of a site with its approaches, solved statically with
/// lift-off.
pub struct StaticTrack {
    pub track: Track,
    pad_active: Vec<bool>,
    ballast_active: Vec<bool>,
    factor: SparseCholesky,
    /// Gravity and the support-offset loads.
    dead_load: Vec<f64>,
    zeros: Vec<f64>,
    /// Supports flip only when their force is past this (N), as in the
    /// time integration.
    tolerance: f64,
}

impl StaticTrack {
    /// The site of `line` with [`APPROACH_TIES`] of approach either side.
    pub fn of_site(line: &Line, tolerance: f64) -> Result<Self, CalibrationError> {
        let n = line.site.support.ties().len();
        // the calibration wheelset loads both rails alike, which by symmetry
        // is the single-rail model whether or not the site couples its rails
        let mut spec = line.window(-APPROACH_TIES, n + 2 * APPROACH_TIES as usize);
        spec.rails = Rails::Independent;
        let track = Track::build(spec);
        let ties = track.ties.len();
        let (pad_active, ballast_active) = (vec![true; ties], vec![true; ties]);
        let factor = SparseCholesky::factorise(&track.static_stiffness(&pad_active, &ballast_active))?;
        let dead_load = track
            .gravity
            .iter()
            .zip(&track.support_offset_load)
            .map(|(g, o)| g + o)
            .collect();
        Ok(Self {
            zeros: vec![0.0; track.dof()],
            track,
            pad_active,
            ballast_active,
            factor,
            dead_load,
            tolerance,
        })
    }

    /// The site of `line` for `instruments`: supports flip when their force
    /// is past 1e-4 of the calibration load (the time integration's dead
    /// band).
    pub fn for_instruments(line: &Line, instruments: &Instrumentation) -> Result<Self, CalibrationError> {
        Self::of_site(line, 1e-4 * instruments.calibration.load)
    }

    /// Displacements under the dead load and a downward force `load` at `x`
    /// (none if `load` is 0).
    pub fn solve(&mut self, x: f64, load: f64) -> Result<Vec<f64>, CalibrationError> {
        let point = self
            .track
            .rail_point_load(0, x, -load)
            .unwrap_or_else(|| vec![0.0; self.track.dof()]);
        for _ in 0..MAX_PASSES {
            let mut u: Vec<f64> = self.dead_load.iter().zip(&point).map(|(d, p)| d + p).collect();
            self.factor.solve_in_place(&mut u);
            if !self.update_states(&u) {
                return Ok(u);
            }
            let k = self
                .track
                .static_stiffness(&self.pad_active, &self.ballast_active);
            self.factor.refactorise(&k)?;
        }
        Err(CalibrationError::NotSettled { x })
    }

    /// Flip the supports whose state the solution `u` contradicts: pads
    /// first, then the ballast of rigid ties (a tie whose pad is open lies
    /// on its bed). Whether any changed.
    fn update_states(&mut self, u: &[f64]) -> bool {
        let tol = self.tolerance;
        let wrong = |force: f64, active: bool| if active { force < -tol } else { force > tol };
        let mut changed = false;
        for i in 0..self.pad_active.len() {
            if wrong(self.track.pad_force(i, u, &self.zeros), self.pad_active[i]) {
                self.pad_active[i] = !self.pad_active[i];
                changed = true;
            }
        }
        if changed {
            return true;
        }
        for i in 0..self.ballast_active.len() {
            let rigid = self.track.supports[i].ballast.is_some();
            let resting = self.ballast_active[i] && !self.pad_active[i];
            if rigid
                && !resting
                && wrong(
                    self.track.ballast_force(i, u, &self.zeros),
                    self.ballast_active[i],
                )
            {
                self.ballast_active[i] = !self.ballast_active[i];
                changed = true;
            }
        }
        changed
    }
}

/// Every sensor's reading in the unloaded track (in the order of
/// `sensors`), the zero a DAQ starts from.
pub fn baselines(statics: &mut StaticTrack, sensors: &[Sensor]) -> Result<Vec<f64>, CalibrationError> {
    let u = statics.solve(0.0, 0.0)?;
    let zeros = vec![0.0; u.len()];
    Ok(sensors
        .iter()
        .map(|s| s.read(&statics.track, 0, &u, &zeros).unwrap_or(0.0))
        .collect())
}

/// Calibrate every circuit of `instruments` on `statics` (the site's
/// track, [`StaticTrack::for_instruments`]).
pub fn calibrate(
    statics: &mut StaticTrack,
    instruments: &Instrumentation,
) -> Result<Vec<CircuitCalibration>, CalibrationError> {
    let mut out = Vec::new();
    for s in &instruments.sensors {
        if let Measurand::ShearDifference { gauges } = s.measurand {
            out.push(calibrate_circuit(statics, s, gauges, instruments)?);
        }
    }
    Ok(out)
}

fn calibrate_circuit(
    statics: &mut StaticTrack,
    sensor: &Sensor,
    [x1, x2]: [f64; 2],
    instruments: &Instrumentation,
) -> Result<CircuitCalibration, CalibrationError> {
    let spec = instruments.calibration;
    let p = spec.load;
    let zeros = vec![0.0; statics.track.dof()];
    let read = |statics: &mut StaticTrack, x: f64, load: f64| -> Result<f64, CalibrationError> {
        let u = statics.solve(x, load)?;
        Ok(sensor.read(&statics.track, 0, &u, &zeros).unwrap_or(0.0))
    };
    let zero = read(statics, 0.0, 0.0)?;
    let centre = (x1 + x2) / 2.0;
    let d = read(statics, centre, p)? - zero;
    if d.abs() < f64::EPSILON {
        return Err(CalibrationError::NoReading {
            name: sensor.name.clone(),
            x1,
            x2,
        });
    }
    let constant = p / d;
    let mut linearity_error = 0.0_f64;
    for k in 1..=8 {
        let load = 2.0 * p * k as f64 / 8.0;
        let reading = constant * (read(statics, centre, load)? - zero);
        linearity_error = linearity_error.max((reading - load).abs() / (2.0 * p));
    }
    // the window: from the crib centre outwards until the reading leaves
    // the tolerance, the crossing interpolated between sweep points
    let ratio = |statics: &mut StaticTrack, x: f64| -> Result<f64, CalibrationError> {
        Ok(constant * (read(statics, x, p)? - zero) / p - 1.0)
    };
    let reach = x2 - x1;
    let mut edge = |dir: f64| -> Result<f64, CalibrationError> {
        let mut last = (centre, ratio(statics, centre)?);
        let mut s = SWEEP_STEP;
        while s <= reach {
            let x = centre + dir * s;
            let r = ratio(statics, x)?;
            if r.abs() > spec.tolerance {
                let target = spec.tolerance * r.signum();
                let share = (target - last.1) / (r - last.1);
                return Ok(last.0 + share * (x - last.0));
            }
            last = (x, r);
            s += SWEEP_STEP;
        }
        Ok(last.0)
    };
    let (from, to) = (edge(-1.0)?, edge(1.0)?);
    Ok(CircuitCalibration {
        side: sensor.side,
        name: sensor.name.clone(),
        crib_centre: centre,
        constant,
        linearity_error,
        window: to - from,
        window_from: from,
        window_to: to,
        zero,
    })
}
