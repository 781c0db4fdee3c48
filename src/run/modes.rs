//! A modal analysis (Dong 1994, chapter 3): the lowest natural frequencies
//! of a tie, a track or a car-wheel-track system (the eigenproblem of eq
//! 3.1), the track's pinned-pinned rail mode, and the mode shapes along the
//! main beam.

pub use crate::model::modal::ModalError;

use crate::model::modal;
use crate::scenario::presets::ModalSubject;

/// What a modal analysis gives.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalOutcome {
    pub dof: usize,
    /// The lowest `count` frequencies (Hz).
    pub frequencies: Vec<f64>,
    /// The pinned-pinned rail mode of a track (Hz).
    pub pinned_pinned: Option<f64>,
    /// With shapes: the main beam's nodes and each mode's deflection at
    /// them, scaled to a largest magnitude of 1.
    pub shapes: Option<(Vec<f64>, Vec<Vec<f64>>)>,
}

/// `outcome` if its frequencies are real: each finite, and none negative
/// beyond round-off (a millionth of the highest), which a rigid-body mode
/// may show. A matrix too ill-conditioned to solve gives frequencies of
/// hundreds of digits of either sign.
fn real_frequencies(outcome: ModalOutcome) -> Result<ModalOutcome, ModalError> {
    let top = outcome.frequencies.iter().fold(1.0_f64, |a, f| a.max(f.abs()));
    match outcome
        .frequencies
        .iter()
        .find(|f| !f.is_finite() || **f < -1e-6 * top)
    {
        Some(&frequency) => Err(ModalError::IllConditioned { frequency }),
        None => Ok(outcome),
    }
}

/// The lowest `count` modes of `subject`, with their shapes if asked.
pub fn analyse(subject: &ModalSubject, count: usize, shapes: bool) -> Result<ModalOutcome, ModalError> {
    real_frequencies(modes_of(subject, count, shapes)?)
}

fn modes_of(subject: &ModalSubject, count: usize, shapes: bool) -> Result<ModalOutcome, ModalError> {
    let (model, track) = subject.model()?;
    if track.is_none() && !shapes {
        return Ok(ModalOutcome {
            dof: model.dof(),
            frequencies: model.frequencies(count)?,
            pinned_pinned: None,
            shapes: None,
        });
    }
    // a track needs every mode to find the pinned-pinned one
    let wanted = if track.is_some() { model.dof() } else { count };
    let mut modes = model.modes(wanted)?;
    let pinned_pinned = track.as_ref().and_then(|t| modal::pinned_pinned_hz(t, &modes));
    modes.truncate(count);
    let line = &model.line;
    let deflection = |m: &modal::Mode| -> Vec<f64> {
        let u: Vec<f64> = line
            .nodes
            .iter()
            .map(|&x| line.field(x, &m.shape).map_or(0.0, |f| f.displacement))
            .collect();
        let peak = u.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        u.iter()
            .map(|v| if peak > 0.0 { v / peak } else { 0.0 })
            .collect()
    };
    Ok(ModalOutcome {
        dof: model.dof(),
        frequencies: modes.iter().map(|m| m.frequency_hz).collect(),
        pinned_pinned,
        shapes: shapes.then(|| (line.nodes.clone(), modes.iter().map(deflection).collect())),
    })
}
