//! Every default of a pass, in one place, each with its source.

/// The speed of a train pass unless given (km/h): 88.5 km/h (55 mph), the
/// speed of CP Rail's instrumented-site tests (Dong 1994, section 4.5).
pub const SPEED_KM_H: f64 = 88.5;

/// The speed of a single-vehicle run on a site unless given (km/h): 80
/// km/h, engineering judgement: inside the 40-120 km/h range of the
/// thesis's flat-impact studies (section 4.5).
pub const SINGLE_VEHICLE_SPEED_KM_H: f64 = 80.0;

/// The time step (s): 2e-5 s. The thesis states no step; this one is this
/// project's convergence study on the CP site: against 5e-5 s it moves a
/// flat's peak contact force by 0.13% (loaded) and 0.35% (empty).
pub const DT_S: f64 = 2.0e-5;

/// Springs over the static contact length of the adaptive contact model
/// when it is chosen by name: 20. The thesis leaves `m` open (section
/// 2.5, eq 2.38); 20 is engineering judgement, a spring every 0.5-1 mm of a
/// 10-20 mm static patch.
pub const ADAPTIVE_SPRINGS: usize = 20;

/// The longest time step a scenario accepts (s): above it the thesis's
/// contact and pad resonances (1-3 kHz, chapter 3) are not resolved at
/// all; the model's own check ([`crate::sim::SimError::TimeStepTooCoarse`])
/// is finer and applies to each vehicle.
pub const MAX_DT_S: f64 = 1.0e-2;
