//! The wheels' compliances: the selected inverse of the envelope factor within
//! reach of the wheels, or one solve per wheel (the module docs of [`super`]).

use super::*;

/// Whether every two wheels stand at least [`INFLUENCE_REACH`] decay
/// lengths `l = (E I dt^2 / m)^(1/4)` apart along the rail (module doc).
pub(super) fn wheels_apart(track: &Track, wheels: &[ContactWheel], dt: f64) -> bool {
    let decay = decay_length(track, dt);
    (0..track.rails.len()).all(|rail| {
        let mut x: Vec<f64> = wheels
            .iter()
            .filter(|w| w.rail == rail)
            .map(|w| w.start)
            .collect();
        x.sort_by(f64::total_cmp);
        x.windows(2).all(|p| p[1] - p[0] >= INFLUENCE_REACH * decay)
    })
}

/// The rail's decay length within a step, `l = (E I dt^2 / m)^(1/4)`
/// (module doc).
pub(super) fn decay_length(track: &Track, dt: f64) -> f64 {
    let rail = &track.spec.rail.section;
    (rail.bending_rigidity() * dt * dt / rail.mass_per_length()).powf(0.25)
}

impl Simulation {
    /// The selected inverse the compliances are read from (module doc):
    /// each vehicle's block, and the track's from the rearmost wheel's
    /// element to [`INVERSE_REACH`] decay lengths and a margin ahead of the
    /// leading wheel, with the track beyond clamped: its effect on the
    /// compliances is below `exp(-30)`. The margin is a tie spacing (the
    /// most the vehicles run between window shifts, which take the inverse
    /// anew) or 10 decay lengths if more; on a track that does not move
    /// with them, the step takes the inverse anew once the leading wheel
    /// has run through the margin.
    pub(super) fn select_inverse(&mut self) -> Result<(), SimError> {
        if self.solved_influences {
            return Ok(());
        }
        let (mut rear, mut front) = (usize::MAX, f64::NEG_INFINITY);
        for w in 0..self.wheels.len() {
            let x = self.wheel_x(w);
            front = front.max(x);
            let rail = &self.track.rails[self.wheels[w].rail];
            let (e, _) = rail.locate(x).ok_or_else(|| self.off_track(w))?;
            rear = rear.min(rail.element_links(e).iter().flatten().copied().min().unwrap_or(0));
        }
        let ties = self.track.spec.support.ties();
        let spacing = match ties {
            [a, b, ..] => b.x - a.x,
            _ => 0.0,
        };
        let margin = spacing.max(10.0 * self.decay_length());
        self.inverse_covers = front + margin;
        let reach = front + INVERSE_REACH * self.decay_length() + margin;
        self.inverse_end = self.rail_dofs_to(reach);
        self.inverse_start = rear.min(self.inverse_end);
        self.k_eff
            .select_inverse(self.inverse_start..self.inverse_end, self.inverse_end);
        for block in vehicle_ranges(&self.riders, self.track.dof()) {
            self.k_eff.select_inverse(block.clone(), block.end);
        }
        Ok(())
    }

    /// After supports between `from` and `to` (m) changed, the selected
    /// inverse anew where the change reaches: [`INVERSE_REACH`] decay
    /// lengths either side. The factor changes beyond, and so does the
    /// inverse, but by less than `exp(-30)` of the (already small) change a
    /// pad makes to `K_eff`: below rounding.
    pub(super) fn update_inverse(&mut self, from: f64, to: f64) {
        let reach = INVERSE_REACH * self.decay_length();
        let (first_x, _) = self.track.rail_extent();
        let start = if from - reach <= first_x {
            0
        } else {
            self.rail_dofs_to(from - reach)
        };
        let end = self.rail_dofs_to(to + reach).min(self.inverse_end);
        let start = start.max(self.inverse_start);
        if start < end {
            self.k_eff.select_inverse(start..end, self.inverse_end);
        }
    }

    /// The freedoms numbered up to the rail element at `x` (clamped to the
    /// rails), that element's included on every rail: the track's numbering
    /// runs along it.
    pub(super) fn rail_dofs_to(&self, x: f64) -> usize {
        let (first, last) = self.track.rail_extent();
        let x = x.clamp(first, last);
        let last_dof = |rail: &crate::model::assembly::BeamMesh| {
            let (e, _) = rail.locate(x).expect("inside the rail");
            rail.element_links(e).iter().flatten().copied().max().unwrap_or(0)
        };
        self.track.rails.iter().map(last_dof).max().unwrap_or(0) + 1
    }

    /// The rail's decay length within a step, `l = (E I dt^2 / m)^(1/4)`.
    pub(super) fn decay_length(&self) -> f64 {
        decay_length(&self.track, self.dt)
    }

    /// The wheels that load each other within a step (module doc): each
    /// vehicle's (whose wheels may be on both rails, so apart in the
    /// simulation's order), or all of them with solved influences; each
    /// group a range of [`Simulation::group_members`].
    pub(super) fn set_groups(&mut self) {
        self.group_members.clear();
        self.groups.clear();
        if self.solved_influences {
            self.group_members.extend(0..self.wheels.len());
            self.groups.push(0..self.wheels.len());
            return;
        }
        for local in vehicle_ranges(&self.riders, 0) {
            let start = self.group_members.len();
            let inside = (0..self.wheels.len()).filter(|&w| local.contains(&self.wheels[w].local));
            self.group_members.extend(inside);
            self.groups.push(start..self.group_members.len());
        }
    }

    /// Each wheel's `g_w = K_eff^-1 b_w` in column `w`, and its
    /// `h_w = K_eff^-1 m_w` in column `n_w + w` if any patch has extent.
    pub(super) fn solve_influences(&mut self) {
        let (n, nw) = (self.u.len(), self.wheels.len());
        self.columns.fill(0.0);
        for w in 0..nw {
            scatter_weights(
                &mut self.columns[w * n..(w + 1) * n],
                &self.links[w],
                &self.weights[w],
                1.0,
            );
            if self.wheels[w].extended {
                scatter_weights(
                    &mut self.columns[(nw + w) * n..(nw + w + 1) * n],
                    &self.links[w][..8],
                    &self.moment_weights[w],
                    1.0,
                );
            }
        }
        let count = self.column_count();
        self.k_eff.solve_columns_in_place(&mut self.columns, count);
    }

    /// `u_n+1 = u* + sum (P g + M h)` from the solved influences.
    pub(super) fn add_own_columns(&mut self) {
        let (n, nw) = (self.u.len(), self.wheels.len());
        self.trial.copy_from_slice(&self.rhs);
        for w in 0..nw {
            let force = self.forces[w];
            for (t, c) in self.trial.iter_mut().zip(&self.columns[w * n..(w + 1) * n]) {
                *t += force * c;
            }
            if self.wheels[w].extended {
                let moment = self.moments[w];
                for (t, c) in self
                    .trial
                    .iter_mut()
                    .zip(&self.columns[(nw + w) * n..(nw + w + 1) * n])
                {
                    *t += moment * c;
                }
            }
        }
    }

    /// Influence columns when solved: one force column per wheel, and as
    /// many moment columns if any patch has extent; none otherwise.
    pub(super) fn column_count(&self) -> usize {
        if !self.solved_influences {
            return 0;
        }
        self.wheels.len() * if self.moments_needed { 2 } else { 1 }
    }

    /// Column `k` of the influence vectors.
    pub(super) fn column(&self, k: usize) -> &[f64] {
        let n = self.u.len();
        &self.columns[k * n..(k + 1) * n]
    }

    /// Rise and tilt under `w` per unit `P_v`, `M_v` from the solved
    /// influences of `v`.
    pub(super) fn solved_compliance(&self, w: usize, v: usize) -> [f64; 4] {
        let g = self.column(v);
        let h = self.wheels[v]
            .extended
            .then(|| self.column(self.wheels.len() + v));
        let rise = |x: Option<&[f64]>| x.map_or(0.0, |x| -self.dot_b(w, x));
        let tilt = |x: Option<&[f64]>| match x {
            Some(x) if self.wheels[w].extended => -self.dot_m(w, x),
            _ => 0.0,
        };
        [rise(Some(g)), rise(h), tilt(Some(g)), tilt(h)]
    }

    /// Rise and tilt under `w` per unit `P_v`, `M_v` from the selected
    /// inverse: on `w`'s own rail element and wheel, or, for another wheel of
    /// its vehicle, through the vehicle's freedoms alone.
    pub(super) fn selected_compliance(&self, w: usize, v: usize) -> [f64; 4] {
        let z = |i: usize, j: usize| {
            self.k_eff
                .inverse(i, j)
                .expect("a rail element's and a vehicle's freedoms lie inside the envelope")
        };
        let wheel_pair = z(self.wheels[w].dof, self.wheels[v].dof);
        if w != v {
            return [-wheel_pair, 0.0, 0.0, 0.0];
        }
        let (links, b, m) = (&self.links[w], &self.weights[w], &self.moment_weights[w]);
        let (mut bzb, mut bzm, mut mzm) = (wheel_pair, 0.0, 0.0);
        for i in 0..8 {
            let Some(gi) = links[i] else { continue };
            for j in 0..8 {
                let Some(gj) = links[j] else { continue };
                let zij = z(gi, gj);
                bzb += b[i] * zij * b[j];
                bzm += b[i] * zij * m[j];
                mzm += m[i] * zij * m[j];
            }
        }
        if self.wheels[w].extended {
            [-bzb, -bzm, -bzm, -mzm]
        } else {
            [-bzb, 0.0, 0.0, 0.0]
        }
    }
}
