//! A single-vehicle run of `wildtwin simulate`: a preset, or built-in
//! vehicles on a site's track, with its ground truth (contact forces, tie
//! forces, rail shear at gauges) as a table, JSON or CSV.

use super::SimulateArgs;
use crate::modes::set_elements_per_span;
use crate::{input_error, write_atomically};
use anyhow::Result;
use wildtwin::run::case::{self, CaseError, CaseOutcome, CaseRun};
use wildtwin::scenario::defaults;
use wildtwin::scenario::grammar;
use wildtwin::scenario::presets::{self, InteractionCase};
use wildtwin::scenario::site::Site;
use wildtwin::sim::truth::GroundTruth;
use wildtwin::sim::{Rider, SimError};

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
    let site = Site::load(path)?;
    let ties = site.track.support.ties();
    let default_start = ties.get(4.min(ties.len().saturating_sub(1))).map_or(0.0, |t| t.x);
    if args.at.len() > args.vehicle.len() {
        return Err(input_error("more --at than --vehicle"));
    }
    let mut riders = Vec::new();
    for (i, name) in args.vehicle.iter().enumerate() {
        let (vehicle, contact) = presets::vehicle(name).ok_or_else(|| {
            input_error(format!(
                "--vehicle {name}: the vehicles are: {}",
                presets::VEHICLES.join(", ")
            ))
        })?;
        let defects = vec![Vec::new(); vehicle.wheels.len()];
        let start = args.at.get(i).copied().unwrap_or(default_start);
        riders.push(Rider {
            vehicle,
            start,
            contact,
            defects,
            rail: 0,
        });
    }
    let end = ties.len().saturating_sub(5);
    let distance = ties.get(end).map_or(1.0, |t| t.x) - default_start;
    Ok(InteractionCase {
        description: format!("{} on {}", args.vehicle.join(", "), site.name),
        track: site.track,
        riders,
        rail_defects: vec![],
        speed: defaults::SINGLE_VEHICLE_SPEED_KM_H / 3.6,
        distance: distance.max(1.0),
    })
}

/// A `--tread` defect on its wheel of `case`.
fn apply_tread(spec: &str, case: &mut InteractionCase) -> Result<()> {
    let wheel = grammar::tread_wheel(spec).map_err(spec_error)?;
    let count = case.riders.iter().map(|r| r.vehicle.wheels.len()).sum::<usize>();
    let mut slots = case.riders.iter_mut().flat_map(|r| {
        let radii: Vec<f64> = r.vehicle.wheels.iter().map(|w| w.radius).collect();
        r.defects.iter_mut().zip(radii)
    });
    let (defects, radius) = slots.nth(wheel).ok_or_else(|| {
        input_error(format!(
            "--tread {spec}: there are wheels 0 to {}",
            count.saturating_sub(1)
        ))
    })?;
    defects.push(grammar::tread_defect(spec, radius).map_err(spec_error)?);
    Ok(())
}

/// A flag's spec that breaks its grammar: exit status 2.
fn spec_error(e: grammar::GrammarError) -> anyhow::Error {
    input_error(e.to_string())
}

fn truth_csv(truth: &GroundTruth) -> String {
    let mut text = truth.columns.join(",");
    text.push('\n');
    for row in &truth.rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        text += &cells.join(",");
        text.push('\n');
    }
    text
}

/// Run the single vehicle the arguments describe and print its truth.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let mut case = interaction_case(args)?;
    for t in &args.tread {
        apply_tread(t, &mut case)?;
    }
    for r in &args.rail {
        case.rail_defects
            .push(grammar::rail_defect(r).map_err(spec_error)?);
    }
    if let Some(t) = args.duration_s
        && !(t.is_finite() && t > 0.0)
    {
        return Err(input_error(format!(
            "--duration-s must be a finite number > 0 (got {t})"
        )));
    }
    if let Some(v) = args.speed_km_h {
        if !(v.is_finite() && v >= 0.0) {
            return Err(input_error(format!(
                "--speed-km-h must be a finite number >= 0 (got {v})"
            )));
        }
        case.speed = v / 3.6;
    }
    if let Some(d) = args.distance_m {
        if !(d.is_finite() && d > 0.0) {
            return Err(input_error(format!(
                "--distance-m must be a finite number > 0 (got {d})"
            )));
        }
        case.distance = d;
    }
    if let Some(n) = args.elements_per_span {
        set_elements_per_span(&mut case.track, n)?;
    }
    if let Some(name) = &args.contact {
        for r in &mut case.riders {
            let static_load = r.vehicle.wheels[0].static_load;
            r.contact =
                grammar::contact_model(name, &r.contact, static_load, args.springs).map_err(spec_error)?;
        }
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
    };
    let started = std::time::Instant::now();
    let CaseOutcome { truth, steps, sim } = case::run(&case, &how).map_err(|e| match e {
        CaseError::NoSuchTie { .. } | CaseError::GaugeOffRail { .. } => input_error(format!("--{e}")),
        CaseError::BadWindow => input_error(format!("--window: {e}")),
        CaseError::Setup(SimError::BadSpeedProfile) => input_error(format!(
            "--speed-profile {}: {}",
            args.speed_profile.as_deref().unwrap_or(""),
            grammar::SPEED_PROFILE_RULE
        )),
        e if e.is_input() => input_error(e.to_string()),
        e => e.into(),
    })?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = &args.csv {
        write_atomically(path, &truth_csv(&truth))?;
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
            "wheels": wheels,
            "ties": ties,
            "gauges": gauges,
            "run": {"dof": sim.dof(), "steps": steps, "dt_s": args.dt, "wall_s": wall, "window_shifts": sim.window_shifts()},
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: {} dof, {steps} steps of {:e} s in {wall:.2} s",
            case.description,
            sim.dof(),
            args.dt
        );
        println!(
            "{:>5} {:>12} {:>12} {:>12} {:>10} {:>10}",
            "wheel", "static_kN", "peak_kN", "min_kN", "peak_t_s", "peak_x_m"
        );
        for (i, w) in truth.wheels.iter().enumerate() {
            println!(
                "{i:>5} {:>12.1} {:>12.1} {:>12.1} {:>10.5} {:>10.3}",
                w.static_load / 1e3,
                w.peak / 1e3,
                w.min / 1e3,
                w.peak_time,
                w.peak_x
            );
        }
        for g in &gauges {
            println!(
                "gauge at {} m: peak |shear strain| {:.1} microstrain",
                g["x_m"],
                g["peak_shear"].as_f64().unwrap_or(0.0) * 1e6
            );
        }
        for t in &ties {
            println!(
                "tie {}: peak pad {:.1} kN, peak ballast {:.1} kN",
                t["tie"],
                t["peak_pad_n"].as_f64().unwrap_or(0.0) / 1e3,
                t["peak_ballast_n"].as_f64().unwrap_or(0.0) / 1e3
            );
        }
    }
    Ok(())
}
