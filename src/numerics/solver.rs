//! Sparse symmetric positive-definite solves, and the Newmark effective
//! stiffness.
//!
//! Newmark's method (average acceleration: `beta = 1/4`, `gamma = 1/2`,
//! unconditionally stable, no numerical damping) advances
//! `M a + C v + K u = F` by solving, each step, `K_eff u_n+1 = F_eff` with
//!
//! ```text
//! K_eff = K + M / (beta dt^2) + gamma C / (beta dt)
//! ```
//!
//! `K_eff` is symmetric positive definite for a supported track. The time
//! integration factorises it in the track's own order ([`crate::numerics::envelope`],
//! for its selected inverse); the static solutions (equilibrium,
//! calibration, modes) use the sparse Cholesky factor here (faer,
//! fill-reducing ordering), whose solve scratch is allocated once with the
//! factor, so a solve allocates nothing.

use crate::model::assembly::{SystemMatrices, linear_combination};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::SparseColMat;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::{Conj, MatMut, Par, Side};

/// Errors of a factorisation.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error(
        "the matrix is not positive definite (pivot {pivot}): the structure is unsupported or a stiffness is negative"
    )]
    NotPositiveDefinite { pivot: usize },
    #[error("the factorisation ran out of memory")]
    OutOfMemory,
    #[error("the time step must be positive and finite, got {0} s")]
    BadTimeStep(f64),
}

/// A sparse Cholesky factor `A = L L^T` with its solve scratch.
pub struct SparseCholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    scratch: MemBuffer,
    factor_scratch: MemBuffer,
}

impl SparseCholesky {
    /// Analyse and factorise a symmetric positive-definite matrix stored
    /// complete (only its lower triangle is read).
    pub fn factorise(a: &SparseColMat<usize, f64>) -> Result<Self, SolverError> {
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|_| SolverError::OutOfMemory)?;
        let scratch = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
            .map_err(|_| SolverError::OutOfMemory)?;
        let factor_scratch =
            MemBuffer::try_new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()))
                .map_err(|_| SolverError::OutOfMemory)?;
        let mut chol = Self {
            values: vec![0.0; symbolic.len_val()],
            symbolic,
            scratch,
            factor_scratch,
        };
        chol.refactorise(a)?;
        Ok(chol)
    }

    /// Factorise anew a matrix with the same pattern as the first one,
    /// reusing the ordering, the symbolic analysis and the scratch memory:
    /// allocates nothing.
    pub fn refactorise(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolverError> {
        let symbolic = &self.symbolic;
        symbolic
            .factorize_numeric_llt(
                &mut self.values,
                a.as_ref(),
                Side::Lower,
                LltRegularization {
                    dynamic_regularization_delta: 0.0,
                    dynamic_regularization_epsilon: 0.0,
                },
                Par::Seq,
                MemStack::new(&mut self.factor_scratch),
                Default::default(),
            )
            .map_err(|e| match e {
                faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } => {
                    SolverError::NotPositiveDefinite { pivot: index }
                }
            })?;
        Ok(())
    }

    /// Order of the matrix.
    pub fn dim(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Non-zeros in the factor L.
    pub fn factor_nonzeros(&self) -> usize {
        self.values.len()
    }

    /// Overwrite `rhs` with `A^-1 rhs`; allocates nothing.
    ///
    /// # Panics
    /// If `rhs` is not of the matrix's order: a programming error.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = self.dim();
        assert_eq!(rhs.len(), n, "right-hand side of the wrong size");
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
    }
}

/// Newmark average-acceleration parameters.
pub const NEWMARK_BETA: f64 = 0.25;
pub const NEWMARK_GAMMA: f64 = 0.5;

/// `K + M / (beta dt^2) + gamma C / (beta dt)`, assembled complete.
pub fn effective_stiffness(m: &SystemMatrices, dt: f64) -> Result<SparseColMat<usize, f64>, SolverError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SolverError::BadTimeStep(dt));
    }
    Ok(linear_combination(&[
        (&m.stiffness, 1.0),
        (&m.mass, 1.0 / (NEWMARK_BETA * dt * dt)),
        (&m.damping, NEWMARK_GAMMA / (NEWMARK_BETA * dt)),
    ]))
}
