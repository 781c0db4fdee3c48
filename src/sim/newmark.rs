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

/// Whether two simulations' envelopes share their pattern, so that
/// [`Simulation::step_pair`] can run their trials in one pass: compared in
/// full only when either's pattern number changes (at a window's shift).
#[derive(Debug, Default)]
pub struct SharedPatterns {
    seen: Option<[u64; 2]>,
    shared: bool,
}

impl SharedPatterns {
    fn shared(&mut self, a: &Simulation, b: &Simulation) -> bool {
        let numbers = [a.k_eff.pattern(), b.k_eff.pattern()];
        if self.seen != Some(numbers) {
            self.seen = Some(numbers);
            self.shared = a.k_eff.same_pattern(&b.k_eff);
        }
        self.shared
    }
}

/// `(K u)_row` for a complete symmetric sparse K (column `row` = row `row`).
pub(super) fn row_dot(k: &SparseColMat<usize, f64>, row: usize, u: &[f64]) -> f64 {
    let k = k.as_ref();
    let (ptr, idx, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    (ptr[row]..ptr[row + 1]).map(|p| val[p] * u[idx[p]]).sum()
}

impl Simulation {
    /// Advance one time step: the contact forces and the state of every
    /// liftable support are solved within it (module doc).
    pub fn step(&mut self) -> Result<(), SimError> {
        let c = self.begin_step()?;
        for _ in 0..MAX_SUPPORT_PASSES {
            self.trial_step(&c)?;
            if self.end_trial(&c)? {
                return Ok(());
            }
        }
        Err(SimError::LiftOffNotSettled { time: self.time })
    }

    /// [`Self::step`] of `a` and of `b` on one thread, each with the results
    /// it has on its own, bit for bit. While both need a trial and their
    /// envelopes share a pattern (a train's two rails, `patterns` remembering
    /// which patterns were found alike), the trial's substitutions run for
    /// both in one pass, whose two independent recurrences a core overlaps
    /// ([`crate::numerics::envelope`]). An error of `a` is returned before
    /// `b`'s.
    pub fn step_pair(
        a: &mut Simulation,
        b: &mut Simulation,
        patterns: &mut SharedPatterns,
    ) -> Result<(), SimError> {
        let (ca, cb) = (a.begin_step()?, b.begin_step()?);
        let mut done = [false; 2];
        for _ in 0..MAX_SUPPORT_PASSES {
            if done == [false; 2] && patterns.shared(a, b) {
                Simulation::trial_step_pair(a, b, &ca, &cb)?;
            } else {
                if !done[0] {
                    a.trial_step(&ca)?;
                }
                if !done[1] {
                    b.trial_step(&cb)?;
                }
            }
            if !done[0] {
                done[0] = a.end_trial(&ca)?;
            }
            if !done[1] {
                done[1] = b.end_trial(&cb)?;
            }
            if done == [true; 2] {
                return Ok(());
            }
        }
        let time = if done[0] { b.time } else { a.time };
        Err(SimError::LiftOffNotSettled { time })
    }

    /// The step's start: its time, the train's speed and distance, the
    /// vehicles followed by the window, the selected inverse once a wheel
    /// has left the part it covers; the Newmark constants.
    fn begin_step(&mut self) -> Result<Newmark, SimError> {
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
        Ok(c)
    }

    /// After a trial: commit it (and check for divergence) if no support
    /// changed its state, and say the step is done; else take the changes
    /// into `K_eff` for another trial.
    fn end_trial(&mut self, c: &Newmark) -> Result<bool, SimError> {
        if self.update_support_states(c) {
            self.apply_support_states()?;
            return Ok(false);
        }
        let bounded = self.commit(c);
        self.check_divergence(bounded)?;
        Ok(true)
    }

    /// A yardstick for benchmarks: the Newmark right-hand side, two whole
    /// solves of `K_eff` (for `u*` and the contact loads) and the commit's
    /// update, into the step's scratch buffers, the state left as it was.
    /// A step with the influences read from the selected inverse does
    /// less: one whole solve and the sweeps near the wheels (module doc).
    pub fn solves_and_products(&mut self) {
        let c = Newmark::new(self.dt);
        self.forward_newmark_rhs(&c);
        self.k_eff.back_substitute_whole(&mut self.rhs);
        self.work.copy_from_slice(&self.rhs);
        self.k_eff.solve_in_place(&mut self.work);
        for i in 0..self.u.len() {
            let u_new = self.rhs[i] + self.work[i];
            self.trial[i] = c.a0 * (u_new - self.u[i]) - c.a2 * self.v[i] - c.a3 * self.a[i];
        }
    }

    /// `u_n+1` into `self.trial` for the current support states.
    pub(super) fn trial_step(&mut self, c: &Newmark) -> Result<(), SimError> {
        self.forward_newmark_rhs(c); // L^-1 r
        self.contact_vectors()?;
        self.trial_from_forward_rhs()
    }

    /// [`Self::trial_step`] of `a` and `b`, whose envelopes share a
    /// pattern, their substitutions in one pass: the whole ones, and the
    /// sweeps near the wheels where the two rails' near rows agree (a
    /// train's wheels stand in axles).
    fn trial_step_pair(
        a: &mut Simulation,
        b: &mut Simulation,
        ca: &Newmark,
        cb: &Newmark,
    ) -> Result<(), SimError> {
        a.newmark_rhs(ca);
        b.newmark_rhs(cb);
        let rows = 0..a.k_eff.dim();
        let whole = std::slice::from_ref(&rows);
        a.k_eff
            .forward_substitute_pair(&mut a.rhs, &b.k_eff, &mut b.rhs, whole);
        a.contact_vectors()?;
        b.contact_vectors()?;
        if a.solved_influences || b.solved_influences {
            a.trial_from_forward_rhs()?;
            return b.trial_from_forward_rhs();
        }
        for s in [&mut *a, &mut *b] {
            s.set_near_rows()?;
            s.near_rhs_to_work();
        }
        Simulation::back_substitute_near_pair(a, b);
        a.solve_contact()?;
        b.solve_contact()?;
        for s in [&mut *a, &mut *b] {
            s.near_contact_loads_to_work();
        }
        Simulation::forward_substitute_near_pair(a, b);
        for s in [&mut *a, &mut *b] {
            s.trial_from_near_loads();
        }
        a.k_eff
            .back_substitute_pair(&mut a.trial, &b.k_eff, &mut b.trial, whole);
        Ok(())
    }

    /// `self.work <- L^-T D^-1 self.work` on each one's rows near its
    /// wheels, in one pass if they are the same rows.
    fn back_substitute_near_pair(a: &mut Simulation, b: &mut Simulation) {
        if a.near == b.near {
            a.k_eff
                .back_substitute_pair(&mut a.work, &b.k_eff, &mut b.work, &a.near);
        } else {
            for s in [a, b] {
                s.k_eff.back_substitute(&mut s.work, &s.near);
            }
        }
    }

    /// `self.work <- L^-1 self.work` on each one's rows near its wheels, in
    /// one pass if they are the same rows.
    fn forward_substitute_near_pair(a: &mut Simulation, b: &mut Simulation) {
        if a.near == b.near {
            a.k_eff
                .forward_substitute_pair(&mut a.work, &b.k_eff, &mut b.work, &a.near);
        } else {
            for s in [a, b] {
                s.k_eff.forward_substitute(&mut s.work, &s.near);
            }
        }
    }

    /// The trial from `L^-1 r` in `self.rhs`, the wheels' contact vectors
    /// set.
    fn trial_from_forward_rhs(&mut self) -> Result<(), SimError> {
        if self.solved_influences {
            self.k_eff.back_substitute_whole(&mut self.rhs); // u*
            return self.contact_from_influences();
        }
        self.contact_near_wheels()?;
        self.k_eff.back_substitute_whole(&mut self.trial);
        Ok(())
    }

    /// Each wheel's contact vector (`crate::sim::contact`).
    fn contact_vectors(&mut self) -> Result<(), SimError> {
        for w in 0..self.wheels.len() {
            self.contact_vector(w)?;
        }
        Ok(())
    }

    /// The trial from `u*` in `self.rhs` and the wheels' influences read
    /// from the selected inverse.
    fn contact_from_influences(&mut self) -> Result<(), SimError> {
        self.solve_influences();
        self.solve_contact()?;
        self.add_own_columns();
        Ok(())
    }

    /// The contact forces by sweeps near the wheels (module doc), from
    /// `L^-1 r` in `self.rhs`, and `L^-1` of the trial's right-hand side in
    /// `self.trial`, for the whole backward substitution that gives it.
    fn contact_near_wheels(&mut self) -> Result<(), SimError> {
        self.set_near_rows()?;
        self.near_rhs_to_work();
        self.k_eff.back_substitute(&mut self.work, &self.near); // u* near the wheels
        self.solve_contact()?;
        self.near_contact_loads_to_work();
        self.k_eff.forward_substitute(&mut self.work, &self.near);
        self.trial_from_near_loads();
        Ok(())
    }

    /// `L^-1 r` from `self.rhs` into `self.work` on the rows near the
    /// wheels, whose backward sweep gives `u* = L^-T D^-1 L^-1 r` there
    /// (module doc).
    fn near_rhs_to_work(&mut self) {
        for rows in &self.near {
            self.work[rows.clone()].copy_from_slice(&self.rhs[rows.clone()]);
        }
    }

    /// The contact loads `sum (P_w b_w + M_w m_w)` into `self.work`, zero
    /// elsewhere on the rows near the wheels, for their forward sweep.
    fn near_contact_loads_to_work(&mut self) {
        for rows in &self.near {
            self.work[rows.clone()].fill(0.0);
        }
        self.add_contact_loads_to_work();
    }

    /// `L^-1 r + L^-1 sum (P_w b_w + M_w m_w)` into `self.trial`, from
    /// `L^-1 r` in `self.rhs` and the loads' `L^-1` in `self.work`, taken on
    /// the rows near the wheels (module doc): `u_n+1` is `L^-T D^-1` of it.
    fn trial_from_near_loads(&mut self) {
        self.trial.copy_from_slice(&self.rhs);
        for rows in &self.near {
            for (t, d) in self.trial[rows.clone()].iter_mut().zip(&self.work[rows.clone()]) {
                *t += d;
            }
        }
    }

    /// Add every wheel's contact loads `P_w b_w + M_w m_w` into `self.work`.
    fn add_contact_loads_to_work(&mut self) {
        for w in 0..self.wheels.len() {
            scatter_weights(&mut self.work, &self.links[w], &self.weights[w], self.forces[w]);
            if self.wheels[w].extended {
                let m = self.moments[w];
                scatter_weights(&mut self.work, &self.links[w][..8], &self.moment_weights[w], m);
            }
        }
    }

    /// The rows within a step's reach of the wheels (module doc), in
    /// `self.near`: per wheel, from the first freedom of the rail element
    /// under its patch's rear to [`INVERSE_REACH`] decay lengths ahead of
    /// its patch's front, merged where they meet, then the vehicles'
    /// freedoms. Allocates nothing (the capacity is one range a wheel and
    /// the vehicles').
    pub(super) fn set_near_rows(&mut self) -> Result<(), SimError> {
        self.near.clear();
        let reach = INVERSE_REACH * self.decay_length();
        for w in 0..self.wheels.len() {
            let offsets = &self.wheels[w].patch.offsets;
            let rear = offsets.iter().copied().fold(0.0, f64::min);
            let front = offsets.iter().copied().fold(0.0, f64::max);
            let x = self.wheel_x(w);
            let rail = &self.track.rails[self.wheels[w].rail];
            let (e, _) = rail
                .locate_near(x + rear, self.element[w])
                .ok_or_else(|| self.off_track(w))?;
            let first = rail.element_links(e).iter().flatten().copied().min().unwrap_or(0);
            self.near.push(first..self.rail_dofs_to(x + front + reach));
        }
        self.near.sort_unstable_by_key(|rows| rows.start);
        let mut merged = 0;
        for k in 0..self.near.len() {
            let rows = self.near[k].clone();
            if merged > 0 && rows.start <= self.near[merged - 1].end {
                let last = &mut self.near[merged - 1];
                last.end = last.end.max(rows.end);
            } else {
                self.near[merged] = rows;
                merged += 1;
            }
        }
        self.near.truncate(merged);
        self.near.push(self.track.dof()..self.u.len());
        Ok(())
    }

    /// `y = L^-1 r` into `self.rhs` (`K_eff = L D L^T`), for
    /// `r = F + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a)`: the two
    /// histories in brackets side by side, both products in one pass over
    /// the pair of `M` and `C` ([`SymmetricPair::products`]), then the
    /// forward substitution. (Each row of the substitution run as soon as
    /// the products complete its entry measured 2-3% slower a step.)
    pub(super) fn forward_newmark_rhs(&mut self, c: &Newmark) {
        self.newmark_rhs(c);
        self.k_eff.forward_substitute_whole(&mut self.rhs);
    }

    /// `r` into `self.rhs` ([`Self::forward_newmark_rhs`] before its
    /// substitution).
    fn newmark_rhs(&mut self, c: &Newmark) {
        widest(Histories {
            c,
            u: &self.u,
            v: &self.v,
            a: &self.a,
            histories: &mut self.histories,
        });
        self.mass_damping
            .products(&self.histories, &mut self.history_products);
        widest(LoadsAndProducts {
            load: &self.load,
            products: &self.history_products,
            rhs: &mut self.rhs,
        });
    }

    /// Accept the trial: accelerations, velocities, displacements. Whether
    /// every displacement is finite and within [`DIVERGED_M`].
    pub(super) fn commit(&mut self, c: &Newmark) -> bool {
        widest(Commit {
            c,
            dt: self.dt,
            trial: &self.trial,
            u: &mut self.u,
            v: &mut self.v,
            a: &mut self.a,
        })
    }

    /// The run's end if it diverged: a displacement past [`DIVERGED_M`]
    /// (the commit found none if `bounded`), or kinetic energy the vehicles'
    /// forward motion cannot have given it.
    pub(super) fn check_divergence(&mut self, bounded: bool) -> Result<(), SimError> {
        if !bounded && let Some((i, u)) = self.u.iter().enumerate().find(|(_, u)| !within_bounds(**u)) {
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
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass_damping.first_quadratic(&self.v)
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

/// Whether a displacement is finite and within [`DIVERGED_M`] (not NaN).
#[inline(always)]
fn within_bounds(u: f64) -> bool {
    u.abs() <= DIVERGED_M
}

/// The Newmark histories `[a0 u + a2 v + a3 a, a1 u + a4 v + a5 a]` of
/// each freedom, the vectors `M` and `C` multiply
/// ([`Simulation::newmark_rhs`]).
struct Histories<'a> {
    c: &'a Newmark,
    u: &'a [f64],
    v: &'a [f64],
    a: &'a [f64],
    histories: &'a mut [[f64; 2]],
}

impl Kernel for Histories<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let c = self.c;
        for (((h, u), v), a) in self.histories.iter_mut().zip(self.u).zip(self.v).zip(self.a) {
            *h = [c.a0 * u + c.a2 * v + c.a3 * a, c.a1 * u + c.a4 * v + c.a5 * a];
        }
    }
}

/// `r = F + M h_M + C h_C` from the products (`[M h_M, C h_C]` a freedom).
struct LoadsAndProducts<'a> {
    load: &'a [f64],
    products: &'a [[f64; 2]],
    rhs: &'a mut [f64],
}

impl Kernel for LoadsAndProducts<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        for ((r, f), [inertial, viscous]) in self.rhs.iter_mut().zip(self.load).zip(self.products) {
            *r = f + inertial + viscous;
        }
    }
}

/// [`Simulation::commit`]'s kernel: Newmark's acceleration and velocity
/// from the trial's displacements (section 2.6); whether every
/// displacement is within bounds.
struct Commit<'a> {
    c: &'a Newmark,
    dt: f64,
    trial: &'a [f64],
    u: &'a mut [f64],
    v: &'a mut [f64],
    a: &'a mut [f64],
}

impl Kernel for Commit<'_> {
    type Output = bool;

    #[inline(always)]
    fn run(self) -> bool {
        let Commit {
            c,
            dt,
            trial,
            u,
            v,
            a,
        } = self;
        let mut bounded = true;
        for (((u, v), a), &u_new) in u.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).zip(trial) {
            let a_new = c.a0 * (u_new - *u) - c.a2 * *v - c.a3 * *a;
            *v += dt * ((1.0 - NEWMARK_GAMMA) * *a + NEWMARK_GAMMA * a_new);
            *a = a_new;
            *u = u_new;
            bounded &= within_bounds(u_new);
        }
        bounded
    }
}

/// The trial's velocities `a1 (u_n+1 - u_n) - a4 v_n - a5 a_n` (section
/// 2.6), for the supports' forces ([`Simulation::update_support_states`]).
pub(super) struct TrialVelocities<'a> {
    pub(super) c: &'a Newmark,
    pub(super) trial: &'a [f64],
    pub(super) u: &'a [f64],
    pub(super) v: &'a [f64],
    pub(super) a: &'a [f64],
    pub(super) velocities: &'a mut [f64],
}

impl Kernel for TrialVelocities<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let c = self.c;
        let state = self.trial.iter().zip(self.u).zip(self.v).zip(self.a);
        for (w, (((t, u), v), a)) in self.velocities.iter_mut().zip(state) {
            *w = c.a1 * (t - u) - c.a4 * v - c.a5 * a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::site::Site;
    use crate::sim::train::Pass;
    use std::path::Path;

    /// Largest `|a - b|` over `max |b|`.
    fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
    }

    /// The sweeps near the wheels (module doc of `sim`) against whole
    /// solves for the same contact loads, on the 5-car CP consist's first
    /// rail (20 wheels, adaptive contact, dt = 2e-5 s) 200 steps into its
    /// run: the free overlaps the contact read and the trial `u_n+1`
    /// everywhere.
    #[test]
    fn sweeps_near_the_wheels_give_what_whole_solves_give() {
        let line = Site::load(Path::new("sites/cp-mountain-sub.toml"))
            .unwrap()
            .line()
            .unwrap();
        let train = crate::scenario::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).unwrap();
        let pass = Pass::over_site(&train, &line, None, None, None).unwrap();
        let mut sim = pass
            .build(&train, &line, &[], 88.5 / 3.6, 2e-5)
            .unwrap()
            .sims
            .remove(0);
        for _ in 0..200 {
            sim.step().unwrap();
        }
        assert!(!sim.solved_influences, "the wheels stand apart");
        let c = Newmark::new(sim.dt);
        sim.trial_step(&c).unwrap();
        let near: usize = sim.near.iter().map(|rows| rows.len()).sum();
        assert!(
            near < sim.dof() / 2,
            "{near} of {} rows near the wheels",
            sim.dof()
        );
        let (free, trial) = (sim.free.concat(), sim.trial.clone());
        sim.forward_newmark_rhs(&c);
        sim.k_eff.back_substitute_whole(&mut sim.rhs);
        let mut whole_free = Vec::new();
        for w in 0..sim.wheels.len() {
            let x = sim.wheel_x(w);
            let rail = &sim.track.rails[sim.wheels[w].rail];
            for (i, s) in sim.wheels[w].patch.offsets.iter().enumerate() {
                let u = rail.field(x + s, &sim.rhs).unwrap().displacement;
                whole_free.push(u - sim.rhs[sim.wheels[w].dof] - sim.gap[w][i]);
            }
        }
        sim.work.fill(0.0);
        sim.add_contact_loads_to_work();
        sim.k_eff.solve_in_place(&mut sim.work);
        let whole_trial: Vec<f64> = sim.rhs.iter().zip(&sim.work).map(|(r, d)| r + d).collect();
        let (free_error, trial_error) = (
            relative_difference(&free, &whole_free),
            relative_difference(&trial, &whole_trial),
        );
        eprintln!(
            "near rows {near} of {}: free overlaps {free_error:e}, u_n+1 {trial_error:e}",
            sim.dof()
        );
        assert!(free_error < 1e-11, "free overlaps {free_error:e} of the largest");
        assert!(trial_error < 1e-12, "u_n+1 {trial_error:e} of the largest");
    }
}
