//! The moving window (section 2.4.2): the window on its line, moved with the
//! vehicles by whole ties, the state carried across a shift by freedom
//! identity (a rail freedom new to the window from the old rail a spacing
//! behind it).

use super::*;
use crate::model::assembly::{SystemMatrices, with_diagonal_blocks};

/// The FE window on a line.
pub(super) struct Window {
    pub(super) line: Line,
    pub(super) first: i64,
    pub(super) count: usize,
    pub(super) shifts: usize,
    /// The fewest and most freedoms the window has had (it has as many
    /// ties throughout, but a site's finer spans enter and leave it).
    pub(super) dof_range: (usize, usize),
}

/// Where a freedom of the new window takes its state from in the old one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum StateSource {
    /// The freedom of the same identity ([`DofKey`]).
    Same(usize),
    /// For a freedom new to the window: the same freedom of the rail node
    /// one tie spacing behind, or of the tie before.
    Behind(usize),
    /// For a rail freedom that is no node of the old window but lies on its
    /// rail (a node of a span meshed differently in the new window, as the
    /// rear overhang is when the window's end passes an instrumented crib):
    /// the old rail's field at the node, the nodal value `local` of
    /// [`crate::model::beam::BeamField`], for its displacement, velocity
    /// and acceleration alike.
    OnRail { rail: usize, x: f64, local: usize },
    /// For a rail freedom new to the window whose position a spacing behind
    /// is no node of the old window (a span meshed differently from the one
    /// behind it): the old rail's field there, as [`Self::OnRail`].
    RailField { rail: usize, x: f64, local: usize },
    /// None: starts at zero.
    Rest,
}

/// Where each freedom of the new window takes its state from in the old
/// one: the freedom of the same identity if the old window has it; else a
/// rail freedom the old rail reaches from the old rail's field there; else
/// (for displacements, [`carry_state`]) the new rail span ahead from the
/// rail one spacing behind it and the new tie from the tie before it (the
/// track ahead of the vehicles is nearly at rest and, a tie spacing apart,
/// alike).
pub(super) fn state_sources(old: &Track, old_first: i64, new: &Track, new_first: i64) -> Vec<StateSource> {
    use crate::model::track::DofKey;
    use std::collections::HashMap;
    let old_keys: HashMap<DofKey, usize> = old
        .dof_keys(old_first)
        .into_iter()
        .enumerate()
        .filter_map(|(g, k)| k.map(|k| (k, g)))
        .collect();
    let ties = new.spec.support.ties();
    let spacing = ties[ties.len() - 1].x - ties[ties.len() - 2].x;
    let spacing_nm = (spacing * 1e9).round() as i64;
    let reaches = |rail: usize, x: f64| {
        let nodes = &old.rails[rail].nodes;
        nodes.first().is_some_and(|&a| a <= x) && nodes.last().is_some_and(|&b| x <= b)
    };
    new.dof_keys(new_first)
        .into_iter()
        .map(|key| {
            let Some(key) = key else { return StateSource::Rest };
            if let Some(&g) = old_keys.get(&key) {
                return StateSource::Same(g);
            }
            if let DofKey::Rail { rail, x_nm, local } = key
                && reaches(rail, x_nm as f64 * 1e-9)
            {
                return StateSource::OnRail {
                    rail,
                    x: x_nm as f64 * 1e-9,
                    local,
                };
            }
            let behind = match key {
                DofKey::Rail { rail, x_nm, local } => DofKey::Rail {
                    rail,
                    x_nm: x_nm - spacing_nm,
                    local,
                },
                DofKey::Tie { tie, local } => DofKey::Tie { tie: tie - 1, local },
            };
            match (old_keys.get(&behind), behind) {
                (Some(&g), _) => StateSource::Behind(g),
                (None, DofKey::Rail { rail, x_nm, local }) => StateSource::RailField {
                    rail,
                    x: x_nm as f64 * 1e-9,
                    local,
                },
                (None, DofKey::Tie { .. }) => StateSource::Rest,
            }
        })
        .collect()
}

/// Copy a state from the old window `old` to the new by [`state_sources`]:
/// freedoms on the old rail from its field, and the freedoms new to the
/// window taken from behind if `ahead` (displacements), else zero
/// (velocities and accelerations: a merged span starts at rest); vehicles
/// as they are.
pub(super) fn carry_state(
    sources: &[StateSource],
    old: &Track,
    from: &[f64],
    to: &mut [f64],
    vehicle_dof: usize,
    ahead: bool,
) {
    for (t, source) in to.iter_mut().zip(sources) {
        *t = match *source {
            StateSource::Same(g) => from[g],
            StateSource::OnRail { rail, x, local } => old.rails[rail]
                .field(x, from)
                .map_or(0.0, |f| f.nodal_value(local)),
            StateSource::Behind(g) if ahead => from[g],
            StateSource::RailField { rail, x, local } if ahead => old.rails[rail]
                .field(x, from)
                .map_or(0.0, |f| f.nodal_value(local)),
            _ => 0.0,
        };
    }
    let (old_n, new_n) = (from.len() - vehicle_dof, to.len() - vehicle_dof);
    to[new_n..].copy_from_slice(&from[old_n..]);
}

impl Simulation {
    /// Assemble the coupled system on `self.track`, factorise `K_eff`, size
    /// the buffers; with `previous` (the old window's track and first tie),
    /// carry the state across by freedom identity (module doc of the window).
    pub(super) fn install_track(&mut self, previous: Option<(&Track, i64, i64)>) -> Result<(), SimError> {
        let track = &self.track;
        let n_track = track.dof();
        let n = n_track + self.vehicle_dof;
        let mut load = vec![0.0; n];
        for (l, (g, o)) in load
            .iter_mut()
            .zip(track.gravity.iter().zip(&track.support_offset_load))
        {
            *l = g + o;
        }
        let mut offset = n_track;
        for r in &self.riders {
            for (l, v) in load[offset..].iter_mut().zip(&r.vehicle.load) {
                *l += v;
            }
            offset += r.vehicle.dof();
        }
        for w in &mut self.wheels {
            w.dof = n_track + w.local;
        }
        let with_vehicles = |track: &SparseColMat<usize, f64>, of: fn(&Vehicle) -> &[Vec<f64>]| {
            let blocks: Vec<&[Vec<f64>]> = self.riders.iter().map(|r| of(&r.vehicle)).collect();
            with_diagonal_blocks(track, &blocks)
        };
        let matrices = SystemMatrices {
            mass: with_vehicles(&track.matrices.mass, |v| &v.mass),
            damping: with_vehicles(&track.matrices.damping, |v| &v.damping),
            stiffness: with_vehicles(&track.matrices.stiffness, |v| &v.stiffness),
        };
        self.mass_damping.store(&matrices.mass, &matrices.damping);
        let k_eff_matrix = effective_stiffness(&matrices, self.dt)?;
        self.k_eff = Envelope::factorise(
            &k_eff_matrix,
            &vehicle_ranges(&self.riders, n_track).collect::<Vec<_>>(),
        )?;
        let mut supports = Supports::new(track, k_eff_matrix, &self.mass_damping, self.dt);
        let (mut u, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if let Some((old, old_first, new_first)) = previous {
            let sources = state_sources(old, old_first, track, new_first);
            carry_state(&sources, old, &self.u, &mut u, self.vehicle_dof, true);
            carry_state(&sources, old, &self.v, &mut v, self.vehicle_dof, false);
            carry_state(&sources, old, &self.a, &mut a, self.vehicle_dof, false);
            // support states travel with their ties; a merged tie takes the
            // state of the tie behind it, as its displacements do
            let shift = (new_first - old_first) as usize;
            let old_n = self.supports.pad_active.len();
            for i in 0..supports.pad_active.len() {
                let j = (i + shift).min(old_n - 1);
                supports.pad_active[i] = self.supports.pad_active[j];
                supports.ballast_active[i] = self.supports.ballast_active[j];
            }
        }
        self.stiffness = matrices.stiffness;
        self.load = load;
        self.supports = supports;
        (self.u, self.v, self.a) = (u, v, a);
        for buffer in [&mut self.rhs, &mut self.work, &mut self.trial, &mut self.zeros] {
            buffer.clear();
            buffer.resize(n, 0.0);
        }
        for buffer in [&mut self.histories, &mut self.history_products] {
            buffer.clear();
            buffer.resize(n, [0.0; 2]);
        }
        self.solved_influences = self.exact_influences || !wheels_apart(&self.track, &self.wheels, self.dt);
        self.set_groups();
        let count = self.column_count();
        self.columns.clear();
        self.columns.resize(n * count, 0.0);
        self.select_inverse()?;
        self.apply_support_states()
    }

    /// Move the window forward if the vehicles have passed its middle.
    pub(super) fn follow_vehicles(&mut self) -> Result<(), SimError> {
        let Some(window) = &self.window else { return Ok(()) };
        let nw = self.wheels.len().max(1);
        let mean = (0..self.wheels.len()).map(|w| self.wheel_x(w)).sum::<f64>() / nw as f64;
        let target = window.line.tie_near(mean) - (window.count / 2) as i64;
        if target <= window.first {
            return Ok(());
        }
        let (old_first, count) = (window.first, window.count);
        let spec = window.line.window(target, count);
        let old = std::mem::replace(&mut self.track, Track::build(spec));
        self.install_track(Some((&old, old_first, target)))?;
        let window = self.window.as_mut().expect("checked above");
        window.first = target;
        window.shifts += 1;
        let dof = self.u.len();
        window.dof_range = (window.dof_range.0.min(dof), window.dof_range.1.max(dof));
        Ok(())
    }
}
