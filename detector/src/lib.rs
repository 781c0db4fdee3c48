//! A Salient-style wayside wheel impact load detector: the recorded crib
//! channels in, per-wheel readings, alarms and the host telegram out. It
//! knows nothing of the simulator: its [`input`] types are the contract,
//! filled from a wildtwin MCAP recording by [`reader`] or from memory by
//! anyone.
//!
//! - [`samples`]: a channel's samples in memory or paged out to a scratch
//!   file, read the same way;
//! - [`signal`]: a crib's load from its shear-strain differential, and the
//!   wheel passages in it (hysteresis);
//! - [`detect`]: passages linked into wheels, speed and acceleration,
//!   axles, trucks and cars, per-crib and per-wheel readings, alarms;
//! - [`config`]: the settings and the alarm rules (TOML);
//! - [`telegram`]: the framed binary report with its CRC-32.

pub mod config;
pub mod detect;
pub mod input;
pub mod reader;
pub mod samples;
pub mod signal;
pub mod synthetic;
pub mod telegram;

pub use config::{Config, ConfigError, DEFAULT_TOML, Measure, N_PER_KIP, Rule};
pub use detect::{CribReading, DetectError, Report, TrainSummary, WheelReading, detect};
pub use input::{Accelerometer, Crib, Issue, Rail, Recording, Scale, Series, SeriesBuilder};
pub use reader::{DaqBlock, ReadError, read_mcap, read_mcap_file, read_mcap_file_paged};
