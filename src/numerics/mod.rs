//! The numerical kernels under the model: small dense systems with a
//! pivot check.

pub mod dense;
