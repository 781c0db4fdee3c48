//! Lift-off (eqs 2.35-2.36): each rail pad and the ballast under each rigid tie
//! is a unilateral spring-damper; a step flips the supports whose state its
//! trial solution breaks and refactorises the rows of the factor it changes.

use super::*;
use crate::numerics::symmetric_pair::Place;

/// Flip the supports whose `(violation, index)` is positive: all of them, or
/// only the worst after [`ONE_AT_A_TIME_AFTER`] passes. Whether any flipped.
pub(super) fn flip(candidates: &mut [(f64, usize)], active: &mut [bool], passes: &mut usize) -> bool {
    candidates.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    let violated = candidates.iter().take_while(|c| c.0 > 0.0);
    let take = if *passes >= ONE_AT_A_TIME_AFTER {
        1
    } else {
        usize::MAX
    };
    let mut any = false;
    for &(_, i) in violated.take(take) {
        active[i] = !active[i];
        any = true;
    }
    if any {
        *passes += 1;
    }
    any
}

/// Where one support's entries sit in the stored values of `K_eff` and `C`
/// (`C`'s lower triangle: the pair stores no other).
#[derive(Default)]
pub(super) struct Placed {
    pub(super) k_eff: Vec<(usize, f64)>,
    pub(super) damping: Vec<(Place, f64)>,
    /// The freedoms the support's entries touch, from the first to the last.
    pub(super) dofs: std::ops::Range<usize>,
}

/// The liftable supports: their states and entries, and `K_eff` with the
/// open ones taken out.
pub(super) struct Supports {
    /// Passes made in the current step (or static solution).
    pub(super) passes: usize,
    /// Scratch: `(violation, tie)` of the supports being judged.
    pub(super) candidates: Vec<(f64, usize)>,
    pub(super) pad_active: Vec<bool>,
    pub(super) ballast_active: Vec<bool>,
    pub(super) pads: Vec<Placed>,
    pub(super) ballast: Vec<Option<Placed>>,
    pub(super) k_eff: SparseColMat<usize, f64>,
    /// The states `k_eff` was last built with.
    pub(super) built_pad_active: Vec<bool>,
    pub(super) built_ballast_active: Vec<bool>,
}

impl Supports {
    pub(super) fn empty() -> Self {
        let empty = SparseColMat::<usize, f64>::try_new_from_triplets(0, 0, &[]).expect("empty");
        Self {
            passes: 0,
            candidates: Vec::new(),
            pad_active: Vec::new(),
            ballast_active: Vec::new(),
            pads: Vec::new(),
            ballast: Vec::new(),
            k_eff: empty,
            built_pad_active: Vec::new(),
            built_ballast_active: Vec::new(),
        }
    }

    pub(super) fn new(
        track: &Track,
        k_eff: SparseColMat<usize, f64>,
        mass_damping: &SymmetricPair,
        dt: f64,
    ) -> Self {
        let a1 = Newmark::new(dt).a1;
        let place = |b: &crate::model::track::Block| {
            let touched = b.stiffness.iter().chain(&b.damping).flat_map(|&(r, c, _)| [r, c]);
            let (first, last) = touched.fold((usize::MAX, 0), |(f, l), d| (f.min(d), l.max(d)));
            let mut p = Placed {
                dofs: first..last + 1,
                ..Placed::default()
            };
            for &(r, c, v) in &b.stiffness {
                p.k_eff.extend(value_index(&k_eff, r, c).map(|i| (i, v)));
            }
            for &(r, c, v) in &b.damping {
                p.k_eff.extend(value_index(&k_eff, r, c).map(|i| (i, a1 * v)));
                if r >= c {
                    p.damping.extend(mass_damping.place(r, c).map(|i| (i, v)));
                }
            }
            p
        };
        let n = track.supports.len();
        Self {
            passes: 0,
            candidates: Vec::with_capacity(n),
            pad_active: vec![true; n],
            ballast_active: vec![true; n],
            pads: track.supports.iter().map(|s| place(&s.pad)).collect(),
            ballast: track
                .supports
                .iter()
                .map(|s| s.ballast.as_ref().map(place))
                .collect(),
            k_eff,
            built_pad_active: vec![true; n],
            built_ballast_active: vec![true; n],
        }
    }

    /// Where the present states differ from those `k_eff` was last built
    /// with, if anywhere: the freedoms whose rows of `K_eff` differ, and
    /// the first and last position (m) of the supports changed.
    pub(super) fn changes(&self, track: &Track) -> Option<(std::ops::Range<usize>, f64, f64)> {
        let changed = |now: &[bool], built: &[bool], i: usize| now[i] != built[i];
        let pads = (0..self.pads.len())
            .filter(|&i| changed(&self.pad_active, &self.built_pad_active, i))
            .map(|i| (i, self.pads[i].dofs.clone()));
        let ballast = (0..self.ballast.len())
            .filter(|&i| changed(&self.ballast_active, &self.built_ballast_active, i))
            .filter_map(|i| self.ballast[i].as_ref().map(|p| (i, p.dofs.clone())));
        pads.chain(ballast).fold(None, |change, (i, rows)| {
            let x = track.ties[i].x;
            Some(match change {
                None => (rows, x, x),
                Some((r, from, to)) => (
                    r.start.min(rows.start)..r.end.max(rows.end),
                    from.min(x),
                    to.max(x),
                ),
            })
        })
    }

    /// Take out of `K_eff` and `damping` the entries of the supports that
    /// opened since they were last built, and put back those of the
    /// supports that closed (the rest are as they were: rounding apart, the
    /// matrices with every open support taken out).
    pub(super) fn apply(&mut self, mass_damping: &mut SymmetricPair) {
        let k = self.k_eff.val_mut();
        let mut update = |p: &Placed, now: bool| {
            let sign = if now { 1.0 } else { -1.0 };
            for &(i, v) in &p.k_eff {
                k[i] += sign * v;
            }
            for &(place, v) in &p.damping {
                mass_damping.entry_mut(place)[1] += sign * v;
            }
        };
        for (i, p) in self.pads.iter().enumerate() {
            if self.pad_active[i] != self.built_pad_active[i] {
                update(p, self.pad_active[i]);
            }
        }
        for (i, p) in self.ballast.iter().enumerate() {
            if let Some(p) = p
                .as_ref()
                .filter(|_| self.ballast_active[i] != self.built_ballast_active[i])
            {
                update(p, self.ballast_active[i]);
            }
        }
        self.built_pad_active.copy_from_slice(&self.pad_active);
        self.built_ballast_active.copy_from_slice(&self.ballast_active);
    }
}

impl Simulation {
    /// Open the supports the trial puts in tension and close those it would
    /// compress (eqs 2.35-2.36); whether any changed. A pad or ballast bed is
    /// a unilateral spring-damper: in contact exactly when its force
    /// `k delta + c delta'` at the trial's displacements and velocities (zero
    /// velocities for a static solution) is compressive, which leaves a
    /// penetrated but fast-separating support open, as it should be.
    pub(super) fn update_support_states_with(&mut self, velocity_known: bool) -> bool {
        if !self.lift_off {
            return false;
        }
        // a dead band of 1e-4 static loads (8.5 N for 85 kN) keeps a support
        // at the edge of contact from flipping to and fro; once supports go
        // one at a time, it doubles every pass, so that a cycle among
        // supports near zero force (an empty wheel landing after a flat)
        // ends with them as they are
        let widening = self.supports.passes.saturating_sub(ONE_AT_A_TIME_AFTER).min(60) as i32;
        let tolerance =
            1e-4 * self.wheels.iter().map(|w| w.static_load).fold(1.0, f64::max) * 2f64.powi(widening);
        let velocity: &[f64] = if velocity_known { &self.work } else { &self.zeros };
        let n = self.supports.pad_active.len();
        // how far each support is from its state's condition (> 0: flip it)
        let violation = |force: f64, active: bool| {
            if active {
                -force - tolerance
            } else {
                force - tolerance
            }
        };
        let mut candidates = std::mem::take(&mut self.supports.candidates);
        candidates.clear();
        for i in 0..n {
            if self.track.support_tie(i).pad.stiffness > 0.0 {
                let active = self.supports.pad_active[i];
                let force = self.track.pad_force(i, &self.trial, velocity);
                candidates.push((violation(force, active), i));
            }
        }
        // pads first: a tie freed of its rail bears on the ballast again
        let mut changed = flip(
            &mut candidates,
            &mut self.supports.pad_active,
            &mut self.supports.passes,
        );
        if !changed {
            candidates.clear();
            for i in (0..n).filter(|&i| self.supports.ballast[i].is_some()) {
                let active = self.supports.ballast_active[i];
                let force = self.track.ballast_force(i, &self.trial, velocity);
                // at rest a tie freed of its rail lies on its bed: it cannot float
                let floating = !velocity_known && active && !self.supports.pad_active[i];
                if !floating {
                    candidates.push((violation(force, active), i));
                }
            }
            changed = flip(
                &mut candidates,
                &mut self.supports.ballast_active,
                &mut self.supports.passes,
            );
        }
        self.supports.candidates = candidates;
        changed
    }

    /// [`Self::update_support_states_with`] at the trial's velocities.
    pub(super) fn update_support_states(&mut self, c: &Newmark) -> bool {
        widest(TrialVelocities {
            c,
            trial: &self.trial,
            u: &self.u,
            v: &self.v,
            a: &self.a,
            velocities: &mut self.work,
        });
        self.update_support_states_with(true)
    }

    /// Take the open supports out of `K_eff` and `C` and refactorise.
    pub(super) fn apply_support_states(&mut self) -> Result<(), SimError> {
        let Some((rows, from, to)) = self.supports.changes(&self.track) else {
            return Ok(());
        };
        self.supports.apply(&mut self.mass_damping);
        let first = rows.start;
        self.k_eff.refactorise_rows(&self.supports.k_eff, rows)?;
        if first < self.inverse_end && !self.solved_influences {
            self.update_inverse(from, to);
        }
        Ok(())
    }

    /// Whether the pad (rail on tie) at tie `i` is in contact.
    pub fn pad_in_contact(&self, i: usize) -> bool {
        self.supports.pad_active[i]
    }

    /// Whether the ballast under tie `i` is in contact.
    pub fn ballast_in_contact(&self, i: usize) -> bool {
        self.supports.ballast_active[i]
    }
}
