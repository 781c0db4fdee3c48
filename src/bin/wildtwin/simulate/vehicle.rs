//! A single-vehicle run of `wildtwin simulate`: a preset, or built-in
//! vehicles on a site's track, with its ground truth (contact forces, tie
//! forces, rail shear at gauges) as a table, JSON or CSV.

use super::SimulateArgs;
use crate::{input_error, write_atomically};
use anyhow::Result;
use wildtwin::run::case::{self, CaseError, CaseOutcome, CaseRun};
use wildtwin::scenario::presets::{self, InteractionCase};
use wildtwin::scenario::site::Site;
use wildtwin::scenario::{TieModel, defaults, grammar};

/// The case the arguments ask for: a preset, or vehicles on a site.
fn interaction_case(args: &SimulateArgs) -> Result<InteractionCase> {
    let Some(path) = &args.site else {
        let name = args.preset.as_deref().unwrap_or(presets::INTERACTION_PRESETS[0]);
        return presets::interaction_preset(name)?.ok_or_else(|| {
            input_error(format!(
                "unknown preset `{name}`; the presets are: {}",
                presets::INTERACTION_PRESETS.join(", ")
            ))
        });
    };
    InteractionCase::on_site(Site::load(path)?, &args.vehicle, &args.at)
        .map_err(|e| input_error(e.to_string()))
}

/// A flag's spec that breaks its grammar: exit status 2.
fn spec_error(e: impl std::fmt::Display) -> anyhow::Error {
    input_error(e.to_string())
}

/// Run the single vehicle the arguments describe and print its truth.
pub fn run(args: &SimulateArgs) -> Result<()> {
    if let Some(path) = &args.csv {
        crate::check_output(path)?;
    }
    let mut case = interaction_case(args)?;
    for t in &args.tread {
        case.add_tread(t).map_err(spec_error)?;
    }
    for r in &args.rail {
        case.rail_defects
            .push(grammar::rail_defect(r).map_err(spec_error)?);
    }
    if let Some(t) = args.duration_s
        && !(t.is_finite() && t > 0.0 && t <= defaults::MAX_DURATION_S)
    {
        return Err(input_error(format!(
            "--duration-s must be > 0 and at most {} (got {t})",
            defaults::MAX_DURATION_S
        )));
    }
    if let Some(v) = args.speed_km_h {
        if !(0.0..=defaults::MAX_SPEED_KM_H).contains(&v) {
            return Err(input_error(format!(
                "--speed-km-h must be >= 0 and at most {} (got {v})",
                defaults::MAX_SPEED_KM_H
            )));
        }
        case.speed = v / 3.6;
    }
    if let Some(d) = args.distance_m {
        if !(d.is_finite() && d > 0.0 && d <= defaults::MAX_DISTANCE_M) {
            return Err(input_error(format!(
                "--distance-m must be > 0 and at most {} (got {d})",
                defaults::MAX_DISTANCE_M
            )));
        }
        case.distance = d;
    }
    if let Some(rule) = defaults::time_step_rule(args.dt) {
        let dt = wildtwin::scenario::short_number(args.dt.to_string());
        return Err(input_error(format!("--dt-s {dt}: {rule}")));
    }
    if let Some(n) = args.elements_per_span
        && !(n <= defaults::MAX_ELEMENTS && case.track.set_elements_per_span(n))
    {
        return Err(input_error(format!(
            "--elements-per-span must be from 1 to {}, on a discretely supported track",
            defaults::MAX_ELEMENTS
        )));
    }
    if let Some(model) = args.tie_model.as_deref().and_then(TieModel::from_name) {
        case.track.tie_model = model;
    }
    if let Some(name) = &args.contact {
        case.set_contact(name, args.springs).map_err(spec_error)?;
    }
    let speed_profile = match &args.speed_profile {
        Some(text) => Some(grammar::speed_profile(text).map_err(spec_error)?),
        None => None,
    };
    let how = CaseRun {
        dt: args.dt,
        window: args.window,
        speed_profile,
        duration: args.duration_s,
        ties: args.ties.clone(),
        gauges: args.gauges.clone(),
        max_dof: args.max_dof,
        bonded: args.supports == super::Supports::Bonded,
    };
    if !how.bonded
        && let Some(warning) = defaults::lift_off_speed_warning(&case.track, case.speed)
    {
        eprintln!("warning: {warning}");
    }
    let started = std::time::Instant::now();
    let CaseOutcome { truth, steps, sim } = case::run(&case, &how).map_err(|e| match e {
        CaseError::NoSuchTie { .. } => input_error(format!("--record-{e}")),
        CaseError::GaugeOffRail { .. } => input_error(format!("--record-shear-at-m: {e}")),
        CaseError::BadWindow => input_error(format!("--window-ties: {e}")),
        CaseError::BadSpeedProfile => input_error(format!(
            "--speed-profile {}: {}",
            args.speed_profile.as_deref().unwrap_or(""),
            grammar::SPEED_PROFILE_RULE
        )),
        e if e.is_input() => input_error(e.to_string()),
        e => e.into(),
    })?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = &args.csv {
        write_atomically(path, truth.csv())?;
    }
    let wheels: Vec<serde_json::Value> = truth
        .wheels
        .iter()
        .enumerate()
        .map(|(i, w)| {
            serde_json::json!({
                "id": i,
                "static_load_n": w.static_load,
                "peak_contact_n": w.peak,
                "min_contact_n": w.min,
                "peak_time_s": w.peak_time,
                "peak_x_m": w.peak_x,
                "peak_rail_shear": truth.column_peak(&format!("wheel{i}_rail_shear"), true),
                "peak_bearing_n": truth.column_peak(&format!("wheel{i}_bearing_n"), false),
                "peak_longitudinal_n": truth.column_peak(&format!("wheel{i}_longitudinal_n"), true),
                "longitudinal_work_j": sim.longitudinal_work()[i],
            })
        })
        .collect();
    let ties: Vec<serde_json::Value> = args
        .ties
        .iter()
        .map(|t| {
            serde_json::json!({
                "tie": t,
                "peak_pad_n": truth.column_peak(&format!("tie{t}_pad_n"), false),
                "peak_ballast_n": truth.column_peak(&format!("tie{t}_ballast_n"), false),
            })
        })
        .collect();
    let gauges: Vec<serde_json::Value> = args
        .gauges
        .iter()
        .enumerate()
        .map(|(g, x)| serde_json::json!({"x_m": x, "peak_shear": truth.column_peak(&format!("gauge{g}_shear"), true)}))
        .collect();
    if args.json {
        let out = serde_json::json!({
            "model": case.description,
            "speed_m_s": case.speed,
            "wheels": wheels,
            "ties": ties,
            "gauges": gauges,
            "run": {
                "dof": sim.dof(), "steps": steps, "dt_s": args.dt, "wall_s": wall,
                "wall_per_simulated": wall / (steps as f64 * args.dt).max(1e-12),
                "window_shifts": sim.window_shifts(),
                "vectors": wildtwin::numerics::vectors::in_use().name(),
            },
        });
        crate::print_json(&out)?;
    } else {
        let speed = match &args.speed_profile {
            Some(p) => format!("speed profile {p} km/h"),
            None => format!("{:.1} km/h", case.speed * 3.6),
        };
        say!(
            "{}: {speed}, {} dof, {steps} steps of {:e} s in {wall:.2} s wall: {}",
            case.description,
            sim.dof(),
            args.dt,
            crate::progress::wall_per_simulated(wall, steps as f64 * args.dt)
        );
        say!(
            "{:>5} {:>12} {:>12} {:>12} {:>10} {:>10}",
            "wheel",
            "static_kN",
            "peak_kN",
            "min_kN",
            "peak_t_s",
            "peak_x_m"
        );
        for (i, w) in truth.wheels.iter().enumerate() {
            say!(
                "{i:>5} {:>12.1} {:>12.1} {:>12.1} {:>10.5} {:>10.3}",
                w.static_load / 1e3,
                w.peak / 1e3,
                w.min / 1e3,
                w.peak_time,
                w.peak_x
            );
        }
        for g in &gauges {
            say!(
                "gauge at {} m: peak |shear strain| {:.1} microstrain",
                g["x_m"],
                g["peak_shear"].as_f64().unwrap_or(0.0) * 1e6
            );
        }
        for t in &ties {
            say!(
                "tie {}: peak pad {:.1} kN, peak ballast {:.1} kN",
                t["tie"],
                t["peak_pad_n"].as_f64().unwrap_or(0.0) / 1e3,
                t["peak_ballast_n"].as_f64().unwrap_or(0.0) / 1e3
            );
        }
    }
    Ok(())
}
