//! The vehicle-track model of Dong (1994), chapter 2: the rail and tie
//! beams, their assembly into the track, the vehicles, the wheel/rail
//! contact, wheel and rail irregularities, tread profiles, and the modal
//! analysis of chapter 3.

pub mod assembly;
pub mod beam;
pub mod contact;
pub mod irregularity;
pub mod modal;
pub mod reduced_tie;
pub mod tie;
pub mod track;
pub mod treads;
pub mod vehicle;
pub mod wheelset;
