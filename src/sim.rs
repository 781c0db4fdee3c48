//! Vehicle-track interaction in the time domain (Dong 1994, section 2.6).
//!
//! Track and vehicles form one linear system `M a + C v + K u = F + B P(u)`
//! coupled only by the wheel/rail contact forces `P`. Each wheel's contact
//! enters through `b_w`: `+1` on the wheel freedom and `-alpha(x_w)` (eq 2.18)
//! on the rail element under it, so the overlap is `delta_w = -b_w . u - f_w`.
//!
//! Newmark average acceleration (`beta = 1/4`, `gamma = 1/2`) gives, per
//! step, `K_eff u_n+1 = r_n + sum_w P_w b_w` with `K_eff` factorised once.
//! Writing `u* = K_eff^-1 r_n` and `g_w = K_eff^-1 b_w`, the displacement is
//! `u* + sum P_w g_w` exactly, and the contact forces solve the small
//! nonlinear system `P_w = H_w(delta*_w - sum_v (b_w . g_v) P_v)` by Newton's
//! method to a relative tolerance of 1e-10: the contact is solved within the
//! step, with no lag. A step costs `1 + n_wheels` sparse solves and two sparse
//! products, and allocates nothing.
//!
//! The run starts from static equilibrium under gravity and the static wheel
//! loads: the track carries its weight and the wheel loads, each wheel sits
//! at the Hertz overlap of its load, and each vehicle's other freedoms settle
//! on their springs.

use crate::assembly::{Assembler, Link, Target};
use crate::beam;
use crate::contact::ContactLaw;
use crate::irregularity::{RailDefect, WheelDefect};
use crate::solver::{NEWMARK_BETA, NEWMARK_GAMMA, SolverError, SparseCholesky, effective_stiffness};
use crate::track::Track;
use crate::vehicle::Vehicle;
use faer::sparse::SparseColMat;

/// Errors of a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Solver(#[from] SolverError),
    #[error("wheel {wheel} at x = {x:.3} m has left the rail (the rail runs from {from:.3} to {to:.3} m)")]
    OffTrack {
        wheel: usize,
        x: f64,
        from: f64,
        to: f64,
    },
    #[error(
        "time step {dt:e} s is too coarse for the contact resonance near {frequency:.0} Hz of wheel {wheel}: use at most {limit:e} s"
    )]
    TimeStepTooCoarse {
        dt: f64,
        frequency: f64,
        wheel: usize,
        limit: f64,
    },
    #[error("the solution diverged at t = {time:.6} s: {what}")]
    Diverged { time: f64, what: String },
    #[error("the contact forces did not converge at t = {time:.6} s")]
    ContactNotConverged { time: f64 },
    #[error("speed must be a finite number >= 0 m/s (got {0})")]
    BadSpeed(f64),
}

/// A vehicle on the track: its model, where its reference point starts,
/// the contact law of its wheels and each wheel's tread defects.
#[derive(Clone, Debug)]
pub struct Rider {
    pub vehicle: Vehicle,
    /// Reference position along the track at t = 0 (m).
    pub start: f64,
    pub contact: ContactLaw,
    /// Tread defects of each of the vehicle's wheels (same order).
    pub defects: Vec<Vec<WheelDefect>>,
}

/// One wheel in contact, in global terms.
#[derive(Clone, Debug)]
struct ContactWheel {
    dof: usize,
    start: f64,
    radius: f64,
    static_load: f64,
    law: ContactLaw,
    defects: Vec<WheelDefect>,
}

/// Newmark integration of a track with vehicles running over it.
pub struct Simulation {
    track: Track,
    wheels: Vec<ContactWheel>,
    rail_defects: Vec<RailDefect>,
    mass: SparseColMat<usize, f64>,
    damping: SparseColMat<usize, f64>,
    stiffness: SparseColMat<usize, f64>,
    load: Vec<f64>,
    k_eff: SparseCholesky,
    dt: f64,
    speed: f64,
    time: f64,
    distance: f64,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Scratch: right-hand side, u*, and one influence vector per wheel.
    rhs: Vec<f64>,
    work: Vec<f64>,
    influence: Vec<Vec<f64>>,
    links: Vec<[Link; 9]>,
    weights: Vec<[f64; 9]>,
    forces: Vec<f64>,
    newton: Newton,
}

/// Scratch for the contact Newton iteration.
struct Newton {
    free_overlap: Vec<f64>,
    compliance: Vec<f64>,
    jacobian: Vec<f64>,
    step: Vec<f64>,
}

impl Simulation {
    /// Assemble track and vehicles, factorise `K_eff` for step `dt`, and
    /// settle the system in static equilibrium.
    pub fn new(
        track: Track,
        riders: Vec<Rider>,
        rail_defects: Vec<RailDefect>,
        speed: f64,
        dt: f64,
    ) -> Result<Self, SimError> {
        if !(speed.is_finite() && speed >= 0.0) {
            return Err(SimError::BadSpeed(speed));
        }
        let n_track = track.dof();
        let n = n_track + riders.iter().map(|r| r.vehicle.dof()).sum::<usize>();
        let mut asm = Assembler::default();
        asm.add_matrix(Target::Mass, &track.matrices.mass);
        asm.add_matrix(Target::Damping, &track.matrices.damping);
        asm.add_matrix(Target::Stiffness, &track.matrices.stiffness);
        let mut load = vec![0.0; n];
        for (l, (g, o)) in load
            .iter_mut()
            .zip(track.gravity.iter().zip(&track.support_offset_load))
        {
            *l = g + o;
        }
        let mut wheels = Vec::new();
        let mut offset = n_track;
        for r in &riders {
            let v = &r.vehicle;
            let links: Vec<Link> = (0..v.dof()).map(|i| Some(offset + i)).collect();
            for i in 0..v.dof() {
                asm.add_diagonal(Target::Mass, offset + i, v.mass[i]);
                load[offset + i] += v.load[i];
            }
            asm.add_block(Target::Stiffness, &links, |i, j| v.stiffness[i][j]);
            asm.add_block(Target::Damping, &links, |i, j| v.damping[i][j]);
            for (k, w) in v.wheels.iter().enumerate() {
                wheels.push(ContactWheel {
                    dof: offset + w.dof,
                    start: r.start + w.offset,
                    radius: w.radius,
                    static_load: w.static_load,
                    law: r.contact,
                    defects: r.defects.get(k).cloned().unwrap_or_default(),
                });
            }
            offset += v.dof();
        }
        let matrices = asm.finish(n);
        check_time_step(&track, &wheels, dt)?;
        let k_eff = SparseCholesky::factorise(&effective_stiffness(&matrices, dt)?)?;
        let nw = wheels.len();
        let mut sim = Self {
            mass: matrices.mass,
            damping: matrices.damping,
            stiffness: matrices.stiffness,
            load,
            k_eff,
            dt,
            speed,
            time: 0.0,
            distance: 0.0,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            rhs: vec![0.0; n],
            work: vec![0.0; n],
            influence: vec![vec![0.0; n]; nw],
            links: vec![[None; 9]; nw],
            weights: vec![[0.0; 9]; nw],
            forces: wheels.iter().map(|w| w.static_load).collect(),
            newton: Newton {
                free_overlap: vec![0.0; nw],
                compliance: vec![0.0; nw * nw],
                jacobian: vec![0.0; nw * nw],
                step: vec![0.0; nw],
            },
            wheels,
            rail_defects,
            track,
        };
        sim.settle(&riders)?;
        Ok(sim)
    }

    /// Static equilibrium (module doc).
    fn settle(&mut self, riders: &[Rider]) -> Result<(), SimError> {
        let n_track = self.track.dof();
        let mut k_track = SparseCholesky::factorise(&self.track.matrices.stiffness)?;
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
                let wheel = &self.wheels[w];
                let (rail, f) = (self.rail_under(w), self.irregularity(w));
                self.u[wheel.dof] = rail - f - wheel.law.overlap_for(self.forces[w]);
            }
            let mut offset = n_track;
            for r in riders {
                settle_vehicle(&r.vehicle, &mut self.u[offset..offset + r.vehicle.dof()]);
                offset += r.vehicle.dof();
            }
            // wheel equilibrium: the contact force the vehicle needs
            let mut change = 0.0_f64;
            for w in 0..self.wheels.len() {
                let d = self.wheels[w].dof;
                let ku: f64 = row_dot(&self.stiffness, d, &self.u);
                let needed = ku - self.load[d];
                change = change.max((needed - self.forces[w]).abs() / self.wheels[w].static_load);
                self.forces[w] = needed;
            }
            if change < 1e-12 {
                return Ok(());
            }
        }
        Err(SimError::ContactNotConverged { time: 0.0 })
    }

    /// Contact position of wheel `w` now.
    pub fn wheel_x(&self, w: usize) -> f64 {
        self.wheels[w].start + self.distance
    }

    /// Combined wheel and rail irregularity under wheel `w` now.
    fn irregularity(&self, w: usize) -> f64 {
        let wheel = &self.wheels[w];
        let x = self.wheel_x(w);
        let tread: f64 = wheel
            .defects
            .iter()
            .map(|d| d.depth(self.distance, wheel.radius))
            .sum();
        let rail: f64 = self.rail_defects.iter().map(|d| d.depth(x)).sum();
        tread + rail
    }

    fn rail_under(&self, w: usize) -> f64 {
        self.links[w][..8]
            .iter()
            .zip(&self.weights[w][..8])
            .map(|(l, b)| l.map_or(0.0, |g| -b * self.u[g]))
            .sum()
    }

    /// Fill `links[w]`, `weights[w]` with the contact vector `b_w` at the
    /// wheel's current position.
    fn contact_vector(&mut self, w: usize) -> Result<(), SimError> {
        let x = self.wheel_x(w);
        let rail = &self.track.rail;
        let Some((e, xi)) = rail.locate(x) else {
            let (from, to) = self.track.rail_extent();
            return Err(SimError::OffTrack {
                wheel: w,
                x,
                from,
                to,
            });
        };
        let alpha = beam::shape_functions(xi, rail.element_length(e)).alpha;
        let links = &mut self.links[w];
        links[..8].copy_from_slice(&rail.element_links(e));
        links[8] = Some(self.wheels[w].dof);
        for (b, a) in self.weights[w][..8].iter_mut().zip(alpha) {
            *b = -a;
        }
        self.weights[w][8] = 1.0;
        Ok(())
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<(), SimError> {
        let dt = self.dt;
        let (a0, a1) = (
            1.0 / (NEWMARK_BETA * dt * dt),
            NEWMARK_GAMMA / (NEWMARK_BETA * dt),
        );
        let (a2, a3) = (1.0 / (NEWMARK_BETA * dt), 1.0 / (2.0 * NEWMARK_BETA) - 1.0);
        let (a4, a5) = (
            NEWMARK_GAMMA / NEWMARK_BETA - 1.0,
            dt / 2.0 * (NEWMARK_GAMMA / NEWMARK_BETA - 2.0),
        );
        self.time += dt;
        self.distance += self.speed * dt;
        // r = F + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a)
        self.rhs.copy_from_slice(&self.load);
        for (i, w) in self.work.iter_mut().enumerate() {
            *w = a0 * self.u[i] + a2 * self.v[i] + a3 * self.a[i];
        }
        add_product(&mut self.rhs, &self.mass, &self.work);
        for (i, w) in self.work.iter_mut().enumerate() {
            *w = a1 * self.u[i] + a4 * self.v[i] + a5 * self.a[i];
        }
        add_product(&mut self.rhs, &self.damping, &self.work);
        self.k_eff.solve_in_place(&mut self.rhs); // u*
        for w in 0..self.wheels.len() {
            self.contact_vector(w)?;
            let g = &mut self.influence[w];
            g.fill(0.0);
            for (l, b) in self.links[w].iter().zip(&self.weights[w]) {
                if let Some(i) = l {
                    g[*i] += b;
                }
            }
            self.k_eff.solve_in_place(g);
        }
        self.solve_contact()?;
        // u_n+1 = u* + sum P g; then accelerations and velocities
        for i in 0..self.u.len() {
            let mut u_new = self.rhs[i];
            for (p, g) in self.forces.iter().zip(&self.influence) {
                u_new += p * g[i];
            }
            let a_new = a0 * (u_new - self.u[i]) - a2 * self.v[i] - a3 * self.a[i];
            self.v[i] += dt * ((1.0 - NEWMARK_GAMMA) * self.a[i] + NEWMARK_GAMMA * a_new);
            self.a[i] = a_new;
            self.u[i] = u_new;
        }
        self.check_divergence()
    }

    /// Newton's method on `P_w = H_w(delta*_w + sum_v c_wv P_v)`.
    fn solve_contact(&mut self) -> Result<(), SimError> {
        let nw = self.wheels.len();
        for w in 0..nw {
            let rail_star: f64 = self.dot_b(w, &self.rhs);
            self.newton.free_overlap[w] = -rail_star - self.irregularity(w);
            for v in 0..nw {
                self.newton.compliance[w * nw + v] = -self.dot_b(w, &self.influence[v]);
            }
        }
        let scale = self.wheels.iter().map(|w| w.static_load).fold(1.0, f64::max);
        for _ in 0..60 {
            let mut worst = 0.0_f64;
            for w in 0..nw {
                let overlap = self.newton.free_overlap[w]
                    + (0..nw)
                        .map(|v| self.newton.compliance[w * nw + v] * self.forces[v])
                        .sum::<f64>();
                let (h, dh) = self.wheels[w].law.force(overlap);
                let residual = self.forces[w] - h;
                worst = worst.max(residual.abs());
                self.newton.step[w] = -residual;
                for v in 0..nw {
                    let identity = if v == w { 1.0 } else { 0.0 };
                    self.newton.jacobian[w * nw + v] = identity - dh * self.newton.compliance[w * nw + v];
                }
            }
            if worst <= 1e-10 * scale {
                return Ok(());
            }
            solve_dense(&mut self.newton.jacobian, &mut self.newton.step, nw);
            for (p, d) in self.forces.iter_mut().zip(&self.newton.step) {
                *p = (*p + d).max(0.0);
            }
        }
        Err(SimError::ContactNotConverged { time: self.time })
    }

    fn dot_b(&self, w: usize, x: &[f64]) -> f64 {
        self.links[w]
            .iter()
            .zip(&self.weights[w])
            .map(|(l, b)| l.map_or(0.0, |g| b * x[g]))
            .sum()
    }

    fn check_divergence(&self) -> Result<(), SimError> {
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
        Ok(())
    }

    /// Time since the start (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Contact force of each wheel (N, compression positive).
    pub fn contact_forces(&self) -> &[f64] {
        &self.forces
    }

    /// Displacements, velocities and accelerations of every freedom.
    pub fn state(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.u, &self.v, &self.a)
    }

    /// The track being run over.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The global freedom of wheel `w`.
    pub fn wheel_dof(&self, w: usize) -> usize {
        self.wheels[w].dof
    }

    /// Bearing (primary suspension) force on wheel `w`, positive in
    /// compression: the spring and damper forces the vehicle exerts on the
    /// wheel, `-(K q + C q')_wheel` (for a loaded wheel, Model I, its load
    /// less its weight).
    pub fn bearing_force(&self, w: usize) -> f64 {
        let d = self.wheels[w].dof;
        let elastic = row_dot(&self.stiffness, d, &self.u) + row_dot(&self.damping, d, &self.v);
        elastic - (self.load[d] + diagonal(&self.mass, d) * crate::track::GRAVITY)
    }

    /// Number of wheels in contact.
    pub fn wheel_count(&self) -> usize {
        self.wheels.len()
    }

    /// Number of freedoms.
    pub fn dof(&self) -> usize {
        self.u.len()
    }
}

/// Refuse a step coarser than a tenth of the contact resonance period. The
/// resonance is the linearised contact stiffness `K_H` (eq 1.2) on the rail's
/// equivalent mass for a point spring, `3 m_r (E I / K_H)^(1/3)` (eq 3.9's
/// form with `K_H` for `K_e`); the wheel, far heavier, barely moves.
fn check_time_step(track: &Track, wheels: &[ContactWheel], dt: f64) -> Result<(), SimError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SolverError::BadTimeStep(dt).into());
    }
    let rail = &track.spec.rail.section;
    for (i, w) in wheels.iter().enumerate() {
        let k_h = w.law.force(w.law.overlap_for(w.static_load)).1;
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

/// Settle a vehicle's non-wheel freedoms on their springs, wheels held.
fn settle_vehicle(v: &Vehicle, u: &mut [f64]) {
    let wheel: Vec<bool> = (0..v.dof())
        .map(|i| v.wheels.iter().any(|w| w.dof == i))
        .collect();
    let rest: Vec<usize> = (0..v.dof()).filter(|&i| !wheel[i]).collect();
    let n = rest.len();
    if n == 0 {
        return;
    }
    let mut a = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    for (r, &i) in rest.iter().enumerate() {
        b[r] = v.load[i];
        for j in 0..v.dof() {
            if wheel[j] {
                b[r] -= v.stiffness[i][j] * u[j];
            }
        }
        for (c, &j) in rest.iter().enumerate() {
            a[r * n + c] = v.stiffness[i][j];
        }
    }
    solve_dense(&mut a, &mut b, n);
    for (r, &i) in rest.iter().enumerate() {
        u[i] = b[r];
    }
}

/// `(K u)_row` for a complete symmetric sparse K (column `row` = row `row`).
fn row_dot(k: &SparseColMat<usize, f64>, row: usize, u: &[f64]) -> f64 {
    let k = k.as_ref();
    let (ptr, idx, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    (ptr[row]..ptr[row + 1]).map(|p| val[p] * u[idx[p]]).sum()
}

/// The diagonal entry `(i, i)` of a sparse matrix.
fn diagonal(m: &SparseColMat<usize, f64>, i: usize) -> f64 {
    let m = m.as_ref();
    let (ptr, idx, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    (ptr[i]..ptr[i + 1])
        .filter(|&p| idx[p] == i)
        .map(|p| val[p])
        .sum()
}

/// `y += A x` for a sparse matrix in compressed columns.
fn add_product(y: &mut [f64], a: &SparseColMat<usize, f64>, x: &[f64]) {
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

/// Solve the dense `n x n` system `a x = b` in place (Gaussian elimination
/// with partial pivoting); `b` becomes `x`.
fn solve_dense(a: &mut [f64], b: &mut [f64], n: usize) {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        let pivot = a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] / pivot;
            for c in k..n {
                a[i * n + c] -= f * a[k * n + c];
            }
            b[i] -= f * b[k];
        }
    }
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|c| a[k * n + c] * b[c]).sum();
        b[k] = (b[k] - s) / a[k * n + k];
    }
}
