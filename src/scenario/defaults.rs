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

/// How far the CP test car's results (the default job) move when the time
/// step is doubled from [`DT_S`] to 4e-5 s, as shares of the static wheel
/// load: the wheels' contact extremes (peak, minimum, peak on the site) and
/// the detector's maximum readings. Upper bounds of what
/// `tests/convergence.rs` measures (3.8% and 3.9%); a run at a coarser step
/// is warned with them. Refining the default instead (to 1e-5 s) moves
/// them by 0.90% and 0.70%, and the detector's average readings by 0.13%:
/// the impact peaks of a flat and a shelled tread are not converged to 0.5%
/// at the default, the averages are.
pub const DT_DOUBLED_CONTACT_CHANGE: f64 = 0.04;
pub const DT_DOUBLED_READING_CHANGE: f64 = 0.04;

/// How far rigid approach ties move the site's results against the site's
/// own ties (`tests/trains.rs`, the CP car on the CP site): perfect wheels'
/// contact forces on the site by up to 2% of the static load (measured
/// 1.1%), defective wheels' peaks there by up to 3% (measured 2.0%). A run
/// that asks for them is warned with these.
pub const RIGID_APPROACH_PERFECT_CHANGE: f64 = 0.02;
pub const RIGID_APPROACH_PEAK_CHANGE: f64 = 0.03;

/// How far halving the rail's elements a span (the CP site's 4 to 2)
/// moves the CP test car's results (`tests/convergence.rs`): its contact
/// extremes by up to 5% of the static load (measured 4.4%), the detector's
/// maxima by up to 1.5% (measured 1.0%). A run with fewer elements a span
/// than its site's is warned with these.
pub const MESH_HALVED_CONTACT_CHANGE: f64 = 0.05;
pub const MESH_HALVED_READING_CHANGE: f64 = 0.015;

/// How far a window shorter than the default margin
/// ([`crate::sim::train::WINDOW_MARGIN`], 8 m beyond the outermost wheels)
/// moves the results (`tests/convergence.rs`): 7.0 m (the CP test car in
/// 47 ties instead of 51, 8.2 m) moved its perfect wheels' contact extremes
/// by 1.7% of the static load, 5.8 m (43 ties) by 7.2%, where 11.3 m (61
/// ties) moved them by 0.02%. A run with a shorter margin is warned with
/// this bound, 10%.
pub const SHORT_WINDOW_CHANGE: f64 = 0.10;

/// How far a segmented pass's cut moves the results from the whole
/// window's (`tests/segmented.rs`, measured), with which a run with fewer
/// guard trucks than the default (`sim::train::Cut`, two a side) is
/// warned: the 20-car coal train's detector readings (share of the
/// wheel's average) with one guard truck a side 0.61%, with two 0.13%; the
/// 5-car CP consist's perfect wheels' contact extremes (share of static)
/// with one 0.056%, with none 0.16%.
pub const ONE_GUARD_READING_CHANGE: f64 = 0.0061;
pub const TWO_GUARDS_READING_CHANGE: f64 = 0.0013;
pub const ONE_GUARD_CONTACT_CHANGE: f64 = 0.00056;
pub const NO_GUARDS_CONTACT_CHANGE: f64 = 0.0016;

/// How far the default run-in (10 m) leaves the loaded CP consist's struck
/// wheels from a run-in of 40 m, as a share of the static load
/// (`tests/segmented.rs`, measured 0.34%; 25 m: 0.18%). A run with a
/// shorter run-in is warned with it.
pub const RUN_IN_CONTACT_CHANGE: f64 = 0.0034;

/// The most guard trucks a side a segmented pass's group may carry
/// (`guard_trucks`): 16, eight cars' worth. Beyond a few the group is most
/// of a short train and the cut saves nothing; more is a typing error.
/// Engineering judgement.
pub const MAX_GUARD_TRUCKS: usize = 16;

/// The longest run-in a segmented pass's group may take (`run_in_m`): 1
/// km. The groups settle within 10-25 m (`tests/segmented.rs`); each
/// metre more is paid for by every group. Engineering judgement.
pub const MAX_RUN_IN_M: f64 = 1000.0;

/// The cut-off of a reduced beam tie (Hz): it keeps its fixed-seat modes
/// below 6 kHz (`tie.modes_below_hz`, [`crate::model::reduced_tie`]).
/// Twice the 3 kHz top of the band a wheel excites (the thesis's impact
/// spectra, and a hammer test's range); see the convergence test
/// `reduced_ties_converge_with_their_cut_off` for what it costs in
/// accuracy.
pub const TIE_MODES_BELOW_HZ: f64 = 6000.0;

/// Springs over the static contact length of the adaptive contact model
/// when it is chosen by name: 20. The thesis leaves `m` open (section
/// 2.5, eq 2.38); 20 is engineering judgement, a spring every 0.5-1 mm of a
/// 10-20 mm static patch.
pub const ADAPTIVE_SPRINGS: usize = 20;

/// The lowest speed a train pass accepts (km/h): 1 km/h. Slower than
/// walking pace a pass is a static load, which `wildtwin calibrate`
/// measures; slower still, a pass over a site would run for hours.
/// Engineering judgement.
pub const MIN_SPEED_KM_H: f64 = 1.0;

/// The share of the critical speed of eq 6.1 above which a run on
/// liftable supports is warned: 0.5. On the Table 6.1 track at 0.7 m
/// spacing (critical speed 358 m/s) the rail ahead of a steadily running
/// wheel lifts off its pads and ties, and its uplift grows without bound,
/// from between 205 and 215 m/s (0.57-0.60 of it); with bonded supports the
/// same run is steady to 400 m/s (`tests/steady_state_speed.rs`).
pub const LIFT_OFF_SPEED_SHARE: f64 = 0.5;

/// A warning for a run at `speed` (m/s) on `track`'s liftable supports at
/// more than [`LIFT_OFF_SPEED_SHARE`] of its critical speed.
pub fn lift_off_speed_warning(track: &crate::model::track::TrackSpec, speed: f64) -> Option<String> {
    let critical = track.critical_speed()?;
    (speed > LIFT_OFF_SPEED_SHARE * critical).then(|| {
        format!(
            "{speed:.0} m/s is {:.2} of the track's critical speed {critical:.0} m/s (eq 6.1): on liftable pads and \
             ballast the rail ahead of a steadily running wheel lifts off and its uplift grows without bound from \
             0.57-0.60 of it on the Table 6.1 track (a single vehicle with --supports bonded runs the linear track of \
             section 6.3)",
            speed / critical
        )
    })
}

/// The highest speed a run accepts (km/h): 2000. The thesis studies steady
/// running up to 400 m/s (1440 km/h, section 6.3, past the critical
/// speed); faster is a typing error.
pub const MAX_SPEED_KM_H: f64 = 2000.0;

/// The longest run (s) and distance (m) accepted: an hour and 100 km. A
/// 130-car unit train passes a site in about 85 s; more is a typing error
/// that would run for days.
pub const MAX_DURATION_S: f64 = 3600.0;
pub const MAX_DISTANCE_M: f64 = 100_000.0;

/// The most cars a consist may have: 1000. The longest trains run are
/// about 680 cars (BHP Iron Ore's record train of 2001, 682 cars, 7.35 km);
/// a larger count is a typing error, and would fill the memory before a
/// step is taken.
pub const MAX_CARS: usize = 1000;

/// The most ties a site may have: 20,000 (12 km at 0.6 m). A site is its
/// instrumented stretch and a few ties either side (tens of ties); a run
/// lays the approaches itself. Engineering judgement.
pub const MAX_SITE_TIES: usize = 20_000;

/// The most freedoms one simulation of a pass may have unless raised
/// (`simulate --max-dof`): 2,000,000, about six times one rail's window
/// under a 130-car unit train on as-site ties (346,751). Its envelope
/// factor takes gigabytes. Engineering judgement.
pub const MAX_DOF: usize = 2_000_000;

/// The shortest time step a run accepts (s): 1e-7 s, 200 times finer
/// than the default, which is converged already (see [`DT_S`]); a finer
/// step is a typing error, and below about 1e-150 s the effective
/// stiffness `K + M / (beta dt^2)` of Newmark's scheme overflows.
/// Engineering judgement.
pub const MIN_DT_S: f64 = 1.0e-7;

/// The rules of a time step `dt` (s), if it breaks them: finite, from
/// [`MIN_DT_S`] to below [`MAX_DT_S`].
pub fn time_step_rule(dt: f64) -> Option<String> {
    (!(dt.is_finite() && (MIN_DT_S..MAX_DT_S).contains(&dt)))
        .then(|| format!("must be from {MIN_DT_S:e} s to below {MAX_DT_S} s"))
}

/// The finest mesh a site may ask for: 1000 beam elements a tie span or a
/// tie (0.6 mm elements on a 0.6 m span), far past the mesh convergence
/// of `tests/mesh_convergence.rs` (4 a span, 32 at the instruments), and
/// shorter than the rail's depth a hundred times over, where beam theory
/// has nothing more to say. Engineering judgement.
pub const MAX_ELEMENTS: usize = 1000;

/// The most elements a continuously supported rail may have: 100,000
/// (10 km at 0.1 m, or 100 m at 1 mm), far beyond any receptance or modal
/// model of a beam on an elastic foundation. Engineering judgement.
pub const MAX_CONTINUOUS_ELEMENTS: usize = 100_000;

/// The longest time step a scenario accepts (s): above it the thesis's
/// contact and pad resonances (1-3 kHz, chapter 3) are not resolved at
/// all; the model's own check ([`crate::sim::SimError::TimeStepTooCoarse`])
/// is finer and applies to each vehicle.
pub const MAX_DT_S: f64 = 1.0e-2;
