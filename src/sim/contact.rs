//! The wheel/rail contact within a step: each wheel's patch on the rail (tread,
//! rail irregularity), the free overlaps along it, and the contact Newton per
//! vehicle on the resultant and first moment of each wheel's contact (eq 2.18).

use super::*;

/// Scratch for the contact Newton iteration over `(P_w, M_w)`.
pub(super) struct Newton {
    /// Rise (`[w][v][0..2]`: per unit P_v, per unit M_v) and tilt of the rail
    /// under wheel `w` relative to the wheel, `n_w x n_w x 4` (filled for
    /// the pairs of one group); the Jacobian and step of the largest group.
    pub(super) compliance: Vec<[f64; 4]>,
    pub(super) jacobian: Vec<f64>,
    pub(super) step: Vec<f64>,
}

impl Simulation {
    /// Contact position of wheel `w` now.
    pub fn wheel_x(&self, w: usize) -> f64 {
        self.wheels[w].start + self.distance
    }

    /// The gap between the undeformed tread and rail at each of wheel
    /// `w`'s patch offsets into `self.gap[w]`: the tread's height above the
    /// point below the axle there (the tread circle's rise and the tread's
    /// defects at that arc position, [`tread_circle`]) into `self.tread[w]`,
    /// and the rail's defects.
    pub(super) fn fill_gap(&mut self, w: usize) {
        let wheel = &self.wheels[w];
        let tread = &mut self.tread[w];
        for (t, &(rise, _)) in tread.iter_mut().zip(&wheel.circle) {
            *t = rise;
        }
        for defect in &wheel.defects {
            let arcs = wheel.circle.iter().map(|&(_, arc)| self.distance + arc);
            defect.add_depths(arcs, wheel.radius, tread);
        }
        if self.rail_defects.is_empty() {
            self.gap[w].copy_from_slice(&self.tread[w]);
            return;
        }
        for i in 0..self.gap[w].len() {
            self.gap[w][i] = self.tread[w][i] + self.rail_depth_at(w, self.wheels[w].patch.offsets[i]);
        }
    }

    /// Depth of the rail's defects at offset `s` ahead of wheel `w`.
    pub(super) fn rail_depth_at(&self, w: usize, s: f64) -> f64 {
        let x = self.wheel_x(w) + s;
        self.rail_defects.iter().map(|d| d.depth(x)).sum()
    }

    /// The wheel's settled depth below the rail under it carrying `load`:
    /// the overlap below the axle that makes the patch carry `load`, found by
    /// bisection on the (monotone) patch force against a rigid rail.
    pub(super) fn settled_overlap(&mut self, w: usize, load: f64) -> f64 {
        self.fill_gap(w);
        let patch = &self.wheels[w].patch;
        let gap = &self.gap[w];
        let delta = &mut self.overlap[w];
        let mut force_at = |d: f64| {
            for (o, g) in delta.iter_mut().zip(gap) {
                *o = d - g;
            }
            patch.forces(delta).force
        };
        let (mut lo, mut hi) = (-1e-2, 1e-2);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if force_at(mid) < load { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi)
    }

    pub(super) fn rail_under(&self, w: usize) -> f64 {
        self.links[w][..8]
            .iter()
            .zip(&self.weights[w][..8])
            .map(|(l, b)| l.map_or(0.0, |g| -b * self.u[g]))
            .sum()
    }

    /// The error of wheel `w` off the rail.
    pub(super) fn off_track(&self, w: usize) -> SimError {
        let (from, to) = self.track.rail_extent();
        SimError::OffTrack {
            wheel: w,
            x: self.wheel_x(w),
            from,
            to,
        }
    }

    /// Fill `links[w]`, `weights[w]` with the contact vector `b_w` at the
    /// wheel's current position.
    pub(super) fn contact_vector(&mut self, w: usize) -> Result<(), SimError> {
        let x = self.wheel_x(w);
        let rail = &self.track.rails[self.wheels[w].rail];
        let Some((e, xi)) = rail.locate_near(x, self.element[w]) else {
            return Err(self.off_track(w));
        };
        let h = rail.element_length(e);
        let f = beam::shape_functions(xi, h);
        self.element[w] = e;
        let links = &mut self.links[w];
        links[..8].copy_from_slice(&rail.element_links(e));
        links[8] = Some(self.wheels[w].dof);
        for (b, a) in self.weights[w][..8].iter_mut().zip(f.alpha) {
            *b = -a;
        }
        self.weights[w][8] = 1.0;
        for (m, d) in self.moment_weights[w].iter_mut().zip(f.d_alpha) {
            *m = -2.0 / h * d;
        }
        Ok(())
    }

    /// Newton's method on `(P_w, M_w) = patch forces(overlaps)` (module
    /// doc), group by group: wheels of different groups do not load each
    /// other within the step.
    pub(super) fn solve_contact(&mut self) -> Result<(), SimError> {
        self.prepare_contact();
        for g in 0..self.groups.len() {
            self.solve_group_contact(self.groups[g].clone())?;
        }
        self.finish_contact();
        Ok(())
    }

    /// Newton's method on one group's wheels (`group` a range of
    /// `group_members`).
    pub(super) fn solve_group_contact(&mut self, group: std::ops::Range<usize>) -> Result<(), SimError> {
        let nw = self.wheels.len();
        let size = 2 * group.len();
        let scale = self.wheels.iter().map(|w| w.static_load).fold(1.0, f64::max);
        for _ in 0..60 {
            let mut worst = 0.0_f64;
            for (i, gw) in group.clone().enumerate() {
                let w = self.group_members[gw];
                let f = self.patch_forces(w, group.clone());
                let (rp, rm) = (self.forces[w] - f.force, self.moments[w] - f.moment);
                worst = worst.max(rp.abs()).max(rm.abs() / 0.1);
                self.newton.step[2 * i] = -rp;
                self.newton.step[2 * i + 1] = -rm;
                for (j, gv) in group.clone().enumerate() {
                    let v = self.group_members[gv];
                    let [a, b, c, d] = self.newton.compliance[w * nw + v];
                    let jac = &mut self.newton.jacobian;
                    let unit = if i == j { 1.0 } else { 0.0 };
                    jac[(2 * i) * size + 2 * j] = unit - (f.dforce.0 * a + f.dforce.1 * c);
                    jac[(2 * i) * size + 2 * j + 1] = -(f.dforce.0 * b + f.dforce.1 * d);
                    jac[(2 * i + 1) * size + 2 * j] = -(f.dmoment.0 * a + f.dmoment.1 * c);
                    jac[(2 * i + 1) * size + 2 * j + 1] = unit - (f.dmoment.0 * b + f.dmoment.1 * d);
                }
            }
            if worst <= 1e-10 * scale {
                return Ok(());
            }
            dense::solve(
                &mut self.newton.jacobian[..size * size],
                &mut self.newton.step[..size],
                size,
            )
            .map_err(|e| SimError::Diverged {
                time: self.time,
                what: format!("the contact Newton's Jacobian: {e}"),
            })?;
            for (i, gw) in group.clone().enumerate() {
                let w = self.group_members[gw];
                self.forces[w] = (self.forces[w] + self.newton.step[2 * i]).max(0.0);
                self.moments[w] += self.newton.step[2 * i + 1];
            }
        }
        Err(SimError::ContactNotConverged { time: self.time })
    }

    /// Gaps and free overlaps along every patch, and the compliances
    /// within each group.
    pub(super) fn prepare_contact(&mut self) {
        let nw = self.wheels.len();
        for w in 0..nw {
            self.fill_gap(w);
            self.fill_free_overlaps(w);
        }
        for g in 0..self.groups.len() {
            for gw in self.groups[g].clone() {
                for gv in self.groups[g].clone() {
                    let (w, v) = (self.group_members[gw], self.group_members[gv]);
                    self.newton.compliance[w * nw + v] = if self.solved_influences {
                        self.solved_compliance(w, v)
                    } else {
                        self.selected_compliance(w, v)
                    };
                }
            }
        }
    }

    /// The free overlaps along wheel `w`'s patch into `self.free[w]`: the
    /// rail's displacement `u*` at each offset (NaN off the rail) less the
    /// wheel's and the gap there (`self.gap[w]`, [`Self::fill_gap`]). `u*`,
    /// the step's displacements without this step's contact loads, is
    /// whole in `rhs` with solved influences, else in `work` near the
    /// wheels only (`Simulation::trial_step`).
    fn fill_free_overlaps(&mut self, w: usize) {
        let x = self.wheel_x(w);
        let wheel = &self.wheels[w];
        let state = if self.solved_influences {
            &self.rhs
        } else {
            &self.work
        };
        let free = &mut self.free[w];
        let points = wheel.patch.offsets.iter().map(|s| x + s);
        self.track.rails[wheel.rail].displacements_along(points, self.element[w], state, free);
        let wheel_u = state[wheel.dof];
        for (f, g) in free.iter_mut().zip(&self.gap[w]) {
            *f = *f - wheel_u - g;
        }
    }

    /// Patch forces of wheel `w` for the current `(P, M)` of its group
    /// (a range of `group_members`), leaving the overlaps in
    /// `self.overlap[w]`.
    pub(super) fn patch_forces(
        &mut self,
        w: usize,
        group: std::ops::Range<usize>,
    ) -> crate::model::contact::PatchForces {
        let nw = self.wheels.len();
        let (mut rise, mut tilt) = (0.0, 0.0);
        for gv in group {
            let v = self.group_members[gv];
            let [a, b, c, d] = self.newton.compliance[w * nw + v];
            rise += a * self.forces[v] + b * self.moments[v];
            tilt += c * self.forces[v] + d * self.moments[v];
        }
        let offsets = &self.wheels[w].patch.offsets;
        for ((o, f), s) in self.overlap[w].iter_mut().zip(&self.free[w]).zip(offsets) {
            *o = f + rise + s * tilt;
        }
        self.wheels[w].patch.forces(&self.overlap[w])
    }

    /// Longitudinal forces (eq 2.43) and the work they consume over the step.
    pub(super) fn finish_contact(&mut self) {
        for w in 0..self.wheels.len() {
            let f = self.wheels[w]
                .patch
                .longitudinal_force(&self.overlap[w], &self.tread[w]);
            self.longitudinal[w] = f;
            self.work_done[w] += f * self.speed * self.dt;
        }
    }

    pub(super) fn dot_m(&self, w: usize, x: &[f64]) -> f64 {
        self.links[w][..8]
            .iter()
            .zip(&self.moment_weights[w])
            .map(|(l, m)| l.map_or(0.0, |g| m * x[g]))
            .sum()
    }

    pub(super) fn dot_b(&self, w: usize, x: &[f64]) -> f64 {
        self.links[w]
            .iter()
            .zip(&self.weights[w])
            .map(|(l, b)| l.map_or(0.0, |g| b * x[g]))
            .sum()
    }
}

/// The tread circle of radius `r` at offset `s` ahead of the point below the
/// axle: its rise there, and the arc `r asin(s / r)` to that point.
pub(super) fn tread_circle(s: f64, r: f64) -> (f64, f64) {
    (circle_rise(s, r), r * (s / r).clamp(-1.0, 1.0).asin())
}
