//! Sweeps: many train passes over varied scenarios, each read by the
//! detector and scored against its truth, into one results table; and the
//! alarm thresholds tuned on it.
//!
//! - [`spec`]: the sweep file, its expansion into runs and their identities;
//! - [`execute`]: one run, from scenario to result rows;
//! - [`runner`]: the output folder, resume, shards and merge;
//! - [`table`]: the results as CSV and Parquet;
//! - [`tune`]: ROC, confusion matrix and recommended threshold per rule;
//! - [`report`]: the HTML report with its SVG plots.

pub mod execute;
pub mod report;
pub mod runner;
pub mod spec;
pub mod table;
pub mod tune;

/// The built-in example sweep: (file name, contents).
pub const EXAMPLE: (&str, &str) = (
    "flats-example.toml",
    include_str!("../../sweeps/flats-example.toml"),
);
