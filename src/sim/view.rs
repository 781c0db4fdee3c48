//! One rail of a simulation as its observers see it.

use super::*;

/// One rail of a [`Simulation`] and the wheels on it (numbered from 0 on
/// the rail): what an observer of the rail reads. A track of independent
/// rails has one rail, and its view shows every wheel.
pub struct RailView<'a> {
    pub(super) sim: &'a Simulation,
    pub(super) rail: usize,
    pub(super) wheels: std::ops::Range<usize>,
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
