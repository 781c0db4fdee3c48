//! wildtwin: a digital twin of a wayside wheel impact load detector.
//!
//! The physics is the finite-element vehicle-track model of R. Dong,
//! *Vertical Dynamics of Railway Vehicle-Track System* (Concordia University,
//! 1994). Module docs cite the thesis's equations and tables.

pub mod assembly;
pub mod beam;
pub mod calibration;
pub mod consist;
pub mod contact;
pub mod envelope;
pub mod evaluate;
pub mod instrument;
pub mod irregularity;
pub mod modal;
pub mod numerics;
pub mod presets;
pub mod profile;
pub mod record;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod site;
pub mod solver;
pub mod sweep;
pub mod tie;
pub mod track;
pub mod train;
pub mod treads;
pub mod truth;
pub mod vehicle;
