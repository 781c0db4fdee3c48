//! The wayside wheel impact load detector algorithm (placeholder).
//!
//! This crate will turn recorded crib channels into per-wheel readings and
//! alarms, knowing nothing of the simulator. It holds no code yet.
