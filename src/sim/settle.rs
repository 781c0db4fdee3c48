//! The start in static equilibrium: the track under gravity and the wheel
//! loads, each wheel at the overlap that carries its load, each vehicle's other
//! freedoms on their springs; and the check of the time step against the
//! contact resonance.

use super::*;

/// Refuse a step coarser than a tenth of the contact resonance period. The
/// resonance is the linearised contact stiffness `K_H` (eq 1.2) on the rail's
/// equivalent mass for a point spring, `3 m_r (E I / K_H)^(1/3)` (eq 3.9's
/// form with `K_H` for `K_e`); the wheel, far heavier, barely moves.
pub(super) fn check_time_step(track: &Track, wheels: &[ContactWheel], dt: f64) -> Result<(), SimError> {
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

impl Simulation {
    /// Static equilibrium (module doc), with every pad and ballast bed that
    /// the static loads would put in tension lifted off.
    pub(super) fn settle(&mut self, riders: &[Rider]) -> Result<(), SimError> {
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
    pub(super) fn settle_with(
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
                r.vehicle
                    .settle_on_held_wheels(&mut self.u[offset..offset + r.vehicle.dof()])
                    .map_err(SimError::Unrestrained)?;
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
}
