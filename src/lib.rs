//! wildtwin: a digital twin of a wayside wheel impact load detector.
//!
//! The physics is the finite-element vehicle-track model of R. Dong,
//! *Vertical Dynamics of Railway Vehicle-Track System* (Concordia University,
//! 1994). Module docs cite the thesis's equations and tables.
//!
//! The parts, from the files a user writes down to the detector's score:
//!
//! - [`scenario`]: one typed [`scenario::Scenario`] of a pass (the site, the
//!   consist, the detector configuration and the run's settings, with their
//!   defaults), the site, consist and profile files it reads, the presets;
//! - [`run`]: [`run::prepare`] a scenario and run it into a
//!   [`record::Sink`], the one way every caller runs a pass;
//! - [`model`]: the FE track, the vehicles, the contact, the irregularities;
//! - [`numerics`]: the factorisations and solves under them;
//! - [`sim`]: the time step (Newmark with lift-off and the contact Newton),
//!   its observers and the train's simulations;
//! - [`instrument`]: the site's gauges, the measurement chain, the static
//!   calibration;
//! - [`record`]: the MCAP recording, memory sinks, the Rerun export;
//! - [`evaluate`]: the detector's readings against the truth;
//! - [`sweep`]: many passes, their results and tuned thresholds.
//!
//! A recorded pass in a few lines: a lone wheelset over the default site,
//! its channels kept in memory and read by the detector.
//!
//! ```
//! use wildtwin::record::memory::DaqMemory;
//! use wildtwin::run::{self, RunControl};
//! use wildtwin::scenario::{RunLength, Scenario, Source};
//!
//! let wheelset = Source::built_in_consist("cp-test-wheelset.toml").unwrap();
//! let scenario = Scenario::default()
//!     .with_consist(wheelset)
//!     .with_dt_s(5e-5)
//!     .with_start_m(1.0)
//!     .with_length(RunLength::Distance(8.4));
//! let mut pass = run::prepare(&scenario)?;
//! let mut memory = DaqMemory::default();
//! let (outcome, _) = pass.record(None, &mut memory, &RunControl::default())?;
//! assert!(!outcome.interrupted);
//! let report = detector::detect(&pass.detector_input(&memory), &pass.parsed.detector)?;
//! assert_eq!(report.wheels.len(), 2); // the wheel on each rail
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod evaluate;
pub mod instrument;
pub mod model;
pub mod numerics;
pub mod plot;
pub mod record;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod sweep;
