//! The time step: Newmark's average acceleration (`beta = 1/4`, `gamma = 1/2`,
//! section 2.6), the trial solution, the commit and the divergence checks, and
//! the sparse products it needs.

use super::*;

/// Newmark's integration constants for a step `dt`.
pub(super) struct Newmark {
    pub(super) a0: f64,
    pub(super) a1: f64,
    pub(super) a2: f64,
    pub(super) a3: f64,
    pub(super) a4: f64,
    pub(super) a5: f64,
}

impl Newmark {
    pub(super) fn new(dt: f64) -> Self {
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

/// `(K u)_row` for a complete symmetric sparse K (column `row` = row `row`).
pub(super) fn row_dot(k: &SparseColMat<usize, f64>, row: usize, u: &[f64]) -> f64 {
    let k = k.as_ref();
    let (ptr, idx, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    (ptr[row]..ptr[row + 1]).map(|p| val[p] * u[idx[p]]).sum()
}

/// The diagonal entry `(i, i)` of a sparse matrix.
pub(super) fn diagonal(m: &SparseColMat<usize, f64>, i: usize) -> f64 {
    let m = m.as_ref();
    let (ptr, idx, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    (ptr[i]..ptr[i + 1])
        .filter(|&p| idx[p] == i)
        .map(|p| val[p])
        .sum()
}

/// `y += A x` for a sparse matrix in compressed columns.
pub(super) fn add_product(y: &mut [f64], a: &SparseColMat<usize, f64>, x: &[f64]) {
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

impl Simulation {
    /// Advance one time step: the contact forces and the state of every
    /// liftable support are solved within it (module doc).
    pub fn step(&mut self) -> Result<(), SimError> {
        let c = Newmark::new(self.dt);
        let v0 = self.speed_at(self.time);
        // counted, not summed: step k is at k dt exactly, as the DAQ's
        // samples and a segmented pass's groups count it
        self.steps_taken += 1;
        self.time = self.steps_taken as f64 * self.dt;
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

    /// The work every step must do whatever else it does, as a yardstick
    /// for benchmarks: the Newmark right-hand side, the two solves of
    /// `K_eff` (for `u*` and the contact loads) and the commit's update,
    /// into the step's scratch buffers. The state is left as it was.
    pub fn solves_and_products(&mut self) {
        let c = Newmark::new(self.dt);
        self.newmark_rhs(&c);
        self.k_eff.solve_in_place(&mut self.rhs);
        self.work.copy_from_slice(&self.rhs);
        self.k_eff.solve_in_place(&mut self.work);
        for i in 0..self.u.len() {
            let u_new = self.rhs[i] + self.work[i];
            self.trial[i] = c.a0 * (u_new - self.u[i]) - c.a2 * self.v[i] - c.a3 * self.a[i];
        }
    }

    /// `u_n+1` into `self.trial` for the current support states.
    pub(super) fn trial_step(&mut self, c: &Newmark) -> Result<(), SimError> {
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
        let mut first_loaded = self.work.len();
        for w in 0..self.wheels.len() {
            scatter_weights(&mut self.work, &self.links[w], &self.weights[w], self.forces[w]);
            if self.wheels[w].extended {
                let m = self.moments[w];
                scatter_weights(&mut self.work, &self.links[w][..8], &self.moment_weights[w], m);
            }
            if let Some(&g) = self.links[w].iter().flatten().min() {
                first_loaded = first_loaded.min(g);
            }
        }
        self.k_eff.solve_in_place_from(&mut self.work, first_loaded);
        for ((t, r), d) in self.trial.iter_mut().zip(&self.rhs).zip(&self.work) {
            *t = r + d;
        }
        Ok(())
    }

    /// `r = F + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a)` into
    /// `self.rhs`: the two histories in brackets first, side by side, then
    /// each row of `M` and `C` in one pass over their common pattern (the
    /// window stores them so), read as its column (both are symmetric), so
    /// that each entry of `r` is one sum and nothing is scattered.
    pub(super) fn newmark_rhs(&mut self, c: &Newmark) {
        for (((h, u), v), a) in self.histories.iter_mut().zip(&self.u).zip(&self.v).zip(&self.a) {
            *h = [c.a0 * u + c.a2 * v + c.a3 * a, c.a1 * u + c.a4 * v + c.a5 * a];
        }
        let (m, d) = (self.mass.as_ref(), self.damping.as_ref());
        let (ptr, row) = (m.symbolic().col_ptr(), m.symbolic().row_idx());
        let (m_val, d_val) = (m.val(), d.val());
        for (j, (r, f)) in self.rhs.iter_mut().zip(&self.load).enumerate() {
            let column = ptr[j]..ptr[j + 1];
            let mut sum = *f;
            for ((&i, &mv), &dv) in row[column.clone()]
                .iter()
                .zip(&m_val[column.clone()])
                .zip(&d_val[column])
            {
                let [inertial, viscous] = self.histories[i];
                sum += mv * inertial + dv * viscous;
            }
            *r = sum;
        }
    }

    /// Accept the trial: accelerations, velocities, displacements.
    pub(super) fn commit(&mut self, c: &Newmark) {
        for i in 0..self.u.len() {
            let u_new = self.trial[i];
            let a_new = c.a0 * (u_new - self.u[i]) - c.a2 * self.v[i] - c.a3 * self.a[i];
            self.v[i] += self.dt * ((1.0 - NEWMARK_GAMMA) * self.a[i] + NEWMARK_GAMMA * a_new);
            self.a[i] = a_new;
            self.u[i] = u_new;
        }
    }

    pub(super) fn check_divergence(&mut self) -> Result<(), SimError> {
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
    pub(super) fn forward_kinetic_energy(&self) -> f64 {
        let mass: f64 = self
            .riders
            .iter()
            .map(|r| (0..r.vehicle.dof()).map(|i| r.vehicle.mass[i][i]).sum::<f64>())
            .sum();
        0.5 * mass * self.speed * self.speed
    }
}
