//! The numerical kernels under the model: the sparse Cholesky of the
//! static solutions and the Newmark constants, the envelope factor with its
//! selected inverse that the time step solves with, the mass and damping
//! stored for the step's products, small dense systems with a pivot
//! check, and the vectors the step's kernels run on.

pub mod dense;
pub mod envelope;
pub mod solver;
pub mod symmetric_pair;
pub mod vectors;
