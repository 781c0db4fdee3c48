//! Built-in models that reproduce the thesis's modal results (Dong 1994,
//! chapter 3), and the built-in sites.
//!
//! The site presets are the files in `sites/`, compiled in, so a preset and
//! its file can never disagree.

use crate::model::assembly::EndCondition;
use crate::model::beam::BeamTheory;
use crate::model::modal::{AttachedWheel, ModalError, ModalModel};
use crate::model::tie::{Profile, TieBeam};
use crate::model::track::{Support, TieBody, Track};
use crate::scenario::grammar::{self, GrammarError};
use crate::scenario::site::{Site, SiteError};
use crate::sim::Rider;

/// Built-in site files: (file name, contents).
pub const SITES: [(&str, &str); 5] = [
    (
        "br-newton-clark.toml",
        include_str!("../../sites/br-newton-clark.toml"),
    ),
    (
        "cp-mountain-sub.toml",
        include_str!("../../sites/cp-mountain-sub.toml"),
    ),
    (
        "table-6-1-steady-state.toml",
        include_str!("../../sites/table-6-1-steady-state.toml"),
    ),
    (
        "table-7-1-corrugation.toml",
        include_str!("../../sites/table-7-1-corrugation.toml"),
    ),
    (
        "fig-3-9-car-wheel-track.toml",
        include_str!("../../sites/fig-3-9-car-wheel-track.toml"),
    ),
];

/// The default train of `wildtwin simulate`: (file name, contents).
pub const DEFAULT_CONSIST: (&str, &str) = (
    "cp-test-car-loaded.toml",
    include_str!("../../consists/cp-test-car-loaded.toml"),
);

/// Consist files built into the binary: the default train and the train
/// of the built-in example sweep.
pub const CONSISTS: [(&str, &str); 2] = [
    DEFAULT_CONSIST,
    (
        "cp-test-wheelset.toml",
        include_str!("../../consists/cp-test-wheelset.toml"),
    ),
];

/// A built-in consist's file contents by file name.
pub fn builtin_consist_text(file: &str) -> Option<&'static str> {
    CONSISTS.iter().find(|(n, _)| *n == file).map(|(_, t)| *t)
}

/// The default site of `wildtwin simulate` and `wildtwin calibrate`.
pub const DEFAULT_SITE: &str = "cp-mountain-sub.toml";

/// A built-in site's file contents by file name.
pub fn builtin_site_text(file: &str) -> Option<&'static str> {
    SITES.iter().find(|(n, _)| *n == file).map(|(_, t)| *t)
}

/// A built-in site by file name.
pub fn builtin_site(file: &str) -> Result<Site, SiteError> {
    let (name, text) = SITES
        .iter()
        .find(|(n, _)| *n == file)
        .expect("preset names refer to built-in sites");
    Site::parse(text, &format!("sites/{name}"))
}

/// What a modal preset analyses.
#[derive(Clone, Debug)]
pub enum ModalSubject {
    /// A lone free-free beam, on an elastic foundation `k_f` (N/m^2) if > 0.
    Beam { beam: TieBeam, foundation: f64 },
    /// A track, with wheels rigidly attached.
    Track {
        site: Box<Site>,
        wheels: Vec<AttachedWheel>,
    },
}

impl ModalSubject {
    /// The beam theories in the model, e.g. "Timoshenko rail, Euler ties".
    pub fn theory_label(&self) -> String {
        let name = |t: BeamTheory| match t {
            BeamTheory::Timoshenko => "Timoshenko",
            BeamTheory::Euler => "Euler",
        };
        match self {
            ModalSubject::Beam { beam, .. } => format!("{} beam", name(beam.theory)),
            ModalSubject::Track { site, .. } => {
                let rail = format!("{} rail", name(site.track.rail.theory));
                match site.track.support.ties().first().map(|t| &t.tie) {
                    Some(TieBody::Beam(b)) => format!("{rail}, {} ties", name(b.theory)),
                    Some(TieBody::Rigid { .. }) => format!("{rail}, rigid ties"),
                    None => rail,
                }
            }
        }
    }

    /// A site's tie alone, free-free, on an elastic foundation
    /// `foundation` (N/m^2, 0 for none); `None` if the site's ties are not
    /// beams.
    pub fn tie_of(site: &Site, foundation: f64) -> Option<Self> {
        match site.track.support.ties().first().map(|t| &t.tie) {
            Some(TieBody::Beam(b)) => Some(ModalSubject::Beam {
                beam: (**b).clone(),
                foundation,
            }),
            _ => None,
        }
    }

    /// Mesh with `n` elements (per tie span of a track, over a lone
    /// beam); false (and unchanged) for `n = 0` or a continuous track.
    pub fn set_elements(&mut self, n: usize) -> bool {
        match self {
            ModalSubject::Track { site, .. } => site.track.set_elements_per_span(n),
            ModalSubject::Beam { .. } if n == 0 => false,
            ModalSubject::Beam { beam, .. } => {
                beam.elements = n;
                true
            }
        }
    }

    /// The modal model (eq 3.1), and the track it is of if it is one.
    pub fn model(&self) -> Result<(ModalModel, Option<Track>), ModalError> {
        Ok(match self {
            ModalSubject::Beam { beam, foundation } => {
                let (nodes, elements) = beam.full_mesh(*foundation);
                let end = EndCondition::Free; // eq 3.1
                (ModalModel::beam(nodes, elements, end, end), None)
            }
            ModalSubject::Track { site, wheels } => {
                let track = Track::build(site.track.clone());
                let model = if wheels.is_empty() {
                    ModalModel::track(&track)
                } else {
                    ModalModel::track_with_wheels(&track, wheels)?
                };
                (model, Some(track))
            }
        })
    }

    /// Switch every beam in the model to the Euler theory (after eq 2.22).
    pub fn use_euler(&mut self) {
        match self {
            ModalSubject::Beam { beam, .. } => beam.theory = BeamTheory::Euler,
            ModalSubject::Track { site, .. } => {
                site.track.rail.theory = BeamTheory::Euler;
                if let Support::Discrete { ties, .. } = &mut site.track.support {
                    for t in ties {
                        if let TieBody::Beam(b) = &mut t.tie {
                            std::sync::Arc::make_mut(b).theory = BeamTheory::Euler;
                        }
                    }
                }
            }
        }
    }
}

/// A named modal model.
#[derive(Clone, Debug)]
pub struct ModalPreset {
    pub name: &'static str,
    pub description: String,
    pub subject: ModalSubject,
}

/// Names of the modal presets, the first being the default.
pub const MODAL_PRESETS: [&str; 8] = [
    "cn-type-a-tie",
    "ct3-tie",
    "ct3-tie-tbef",
    "fig-3.9-car-wheel-track",
    "br-track",
    "cp-track",
    "table-6.1-track",
    "table-7.1-track",
];

/// The CN Type-A concrete bridge tie of Table 3.1 (section 3.2.1): uniform,
/// with the area from its mass per length and density.
pub fn cn_type_a_tie() -> TieBeam {
    TieBeam {
        length: 3.658,
        young: 3.214e10,
        shear_modulus: 1.340e10,
        shear_coefficient: 0.845, // eq 3.4
        density: 2458.0,
        theory: BeamTheory::Timoshenko,
        profile: Profile::Uniform {
            area: 206.8 / 2458.0,
            second_moment: 6.4936e-4, // 1560 in^4 (the text prints "6.4936 m4")
            // Fig 3.3's section is not in the text; width and depth matter only
            // for a pitch inertia, which a free-free bending analysis never uses.
            width: 0.3,
            height: 0.28,
        },
        rail_seat_from_centre: 0.7525,
        elements: 40,
        modes_below_hz: crate::scenario::defaults::TIE_MODES_BELOW_HZ,
        reductions: Default::default(),
    }
}

/// The CT-3 tie of the CP site (Table 3.2), from `sites/cp-mountain-sub.toml`.
pub fn ct3_tie() -> Result<TieBeam, SiteError> {
    let site = builtin_site("cp-mountain-sub.toml")?;
    match &site.track.support.ties()[0].tie {
        TieBody::Beam(b) => Ok((**b).clone()),
        TieBody::Rigid { .. } => unreachable!("the CP site has beam ties"),
    }
}

/// Table 3.2's TBEF foundation stiffness. The thesis prints
/// "2.977 x 10^8 N/m (4318 lb/in^2)", but 4318 lb/in^2 is 2.977e7 N/m^2, and
/// only 2.977e7 gives the table's near-rigid TBEF modes of 70-72 Hz
/// (eq 3.6's constant term: sqrt(k_f/m)/2pi = 71 Hz with m = 147 kg/m).
pub const CT3_TBEF_FOUNDATION_N_PER_M2: f64 = 2.977e7;

/// Wheel positions of Fig 3.9: four wheels, axle spacing 1.74 m within each
/// vehicle and 2.9 m between the vehicles' adjacent wheelsets, centred on the
/// 16.24 m track (the text does not give them; centring is our choice).
pub fn fig_3_9_wheels() -> Vec<AttachedWheel> {
    let (la, lw, length) = (1.74, 2.9, 16.24);
    let first = (length - (2.0 * la + lw)) / 2.0;
    [first, first + la, first + la + lw, first + 2.0 * la + lw]
        .into_iter()
        .map(|x| AttachedWheel {
            x,
            mass: 500.0,                    // Fig 3.9, M_w
            sprung: Some((10000.0, 3.0e6)), // Fig 3.9, M_c and K_1
        })
        .collect()
}

/// A modal preset by name.
pub fn modal_preset(name: &str) -> Result<Option<ModalPreset>, SiteError> {
    let track = |file: &str, wheels: Vec<AttachedWheel>| -> Result<ModalSubject, SiteError> {
        Ok(ModalSubject::Track {
            site: Box::new(builtin_site(file)?),
            wheels,
        })
    };
    let (description, subject) = match name {
        "cn-type-a-tie" => (
            "CN Type-A concrete bridge tie, free-free (Table 3.1)",
            ModalSubject::Beam {
                beam: cn_type_a_tie(),
                foundation: 0.0,
            },
        ),
        "ct3-tie" => (
            "CT-3 concrete tie, free-free (Table 3.2, FTB)",
            ModalSubject::Beam {
                beam: ct3_tie()?,
                foundation: 0.0,
            },
        ),
        "ct3-tie-tbef" => (
            "CT-3 concrete tie on an elastic foundation (Table 3.2, TBEF)",
            ModalSubject::Beam {
                beam: ct3_tie()?,
                foundation: CT3_TBEF_FOUNDATION_N_PER_M2,
            },
        ),
        "fig-3.9-car-wheel-track" => (
            "car-wheel-track system, four wheels with sprung masses (Fig 3.9, Table 3.4)",
            track("fig-3-9-car-wheel-track.toml", fig_3_9_wheels())?,
        ),
        "br-track" => (
            "British Rail test track (Table 4.1)",
            track("br-newton-clark.toml", vec![])?,
        ),
        "cp-track" => (
            "CP Rail detector site track (Table 4.2)",
            track("cp-mountain-sub.toml", vec![])?,
        ),
        "table-6.1-track" => (
            "steady-state study track (Table 6.1)",
            track("table-6-1-steady-state.toml", vec![])?,
        ),
        "table-7.1-track" => (
            "corrugation study track (Table 7.1)",
            track("table-7-1-corrugation.toml", vec![])?,
        ),
        _ => return Ok(None),
    };
    Ok(Some(ModalPreset {
        name: MODAL_PRESETS.iter().find(|n| **n == name).expect("listed"),
        description: description.to_string(),
        subject,
    }))
}

/// A time-domain case: a track, vehicles on it, rail defects, a speed and
/// how far the vehicles run.
#[derive(Clone, Debug)]
pub struct InteractionCase {
    pub description: String,
    pub track: crate::model::track::TrackSpec,
    pub riders: Vec<crate::sim::Rider>,
    pub rail_defects: Vec<crate::model::irregularity::RailDefect>,
    pub speed: f64,
    pub distance: f64,
}

/// A vehicle named that is not built in, or more starts than vehicles.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseError {
    #[error("--vehicle {0}: the vehicles are: {vehicles}", vehicles = VEHICLES.join(", "))]
    UnknownVehicle(String),
    #[error("more --at-m than --vehicle")]
    MoreStartsThanVehicles,
    #[error("--tread {spec}: there are wheels 0 to {last}")]
    NoSuchWheel { spec: String, last: usize },
    #[error(transparent)]
    Grammar(#[from] GrammarError),
}

impl InteractionCase {
    /// Built-in `vehicles` on `site`'s track, each starting at its `at`
    /// (default: tie 4), at [`crate::scenario::defaults::SINGLE_VEHICLE_SPEED_KM_H`],
    /// running until tie 5 from the end.
    pub fn on_site(site: Site, vehicles: &[String], at: &[f64]) -> Result<Self, CaseError> {
        let ties = site.track.support.ties();
        let default_start = ties.get(4.min(ties.len().saturating_sub(1))).map_or(0.0, |t| t.x);
        if at.len() > vehicles.len() {
            return Err(CaseError::MoreStartsThanVehicles);
        }
        let mut riders = Vec::new();
        for (i, name) in vehicles.iter().enumerate() {
            let (vehicle, contact) = vehicle(name).ok_or_else(|| CaseError::UnknownVehicle(name.clone()))?;
            riders.push(Rider {
                defects: vec![Vec::new(); vehicle.wheels.len()],
                vehicle,
                start: at.get(i).copied().unwrap_or(default_start),
                contact,
                rail: 0,
            });
        }
        let end = ties.len().saturating_sub(5);
        let distance = ties.get(end).map_or(1.0, |t| t.x) - default_start;
        Ok(InteractionCase {
            description: format!("{} on {}", vehicles.join(", "), site.name),
            track: site.track,
            riders,
            rail_defects: vec![],
            speed: crate::scenario::defaults::SINGLE_VEHICLE_SPEED_KM_H / 3.6,
            distance: distance.max(1.0),
        })
    }

    /// Add a tread defect in the grammar of [`grammar::tread_defect`] to its
    /// wheel (counting every wheel of the case from 0).
    pub fn add_tread(&mut self, spec: &str) -> Result<(), CaseError> {
        let wheel = grammar::tread_wheel(spec)?;
        let count = self.riders.iter().map(|r| r.vehicle.wheels.len()).sum::<usize>();
        let mut slots = self.riders.iter_mut().flat_map(|r| {
            let radii: Vec<f64> = r.vehicle.wheels.iter().map(|w| w.radius).collect();
            r.defects.iter_mut().zip(radii)
        });
        let (defects, radius) = slots.nth(wheel).ok_or_else(|| CaseError::NoSuchWheel {
            spec: spec.to_string(),
            last: count.saturating_sub(1),
        })?;
        defects.push(grammar::tread_defect(spec, radius)?);
        Ok(())
    }

    /// Every vehicle's contact model by name, linearised (`linear-hertz`)
    /// at each vehicle's static wheel load.
    pub fn set_contact(&mut self, name: &str, springs: usize) -> Result<(), GrammarError> {
        for r in &mut self.riders {
            let static_load = r.vehicle.wheels[0].static_load;
            r.contact = grammar::contact_model(name, &r.contact, static_load, springs)?;
        }
        Ok(())
    }
}

/// Names of the time-domain presets, the first being the default.
pub const INTERACTION_PRESETS: [&str; 5] = [
    "br-haversine",
    "cp-loaded-flats",
    "cp-empty-flats",
    "steady-table-6.1",
    "corrugation-table-7.1",
];

/// A time-domain preset by name.
pub fn interaction_preset(name: &str) -> Result<Option<InteractionCase>, SiteError> {
    Ok(Some(match name {
        "br-haversine" => br_haversine()?,
        "cp-loaded-flats" => cp_flats(146.8e3, "loaded")?,
        "cp-empty-flats" => cp_flats(31.1e3, "empty")?,
        "steady-table-6.1" => steady_table_6_1()?,
        "corrugation-table-7.1" => corrugation_table_7_1()?,
        _ => return Ok(None),
    }))
}

/// The CP Rail test car's bogie side (Table 4.2): 146.8 kN loaded, 31.1 kN
/// empty per wheel; Table 4.2 gives no pitch stiffness.
pub fn cp_bogie(static_load: f64) -> crate::model::vehicle::BogieSide {
    crate::model::vehicle::BogieSide {
        wheel_mass: 650.0,
        bogie_mass: 500.0,
        bogie_pitch_inertia: 176.0,
        primary_stiffness: 788e6,
        primary_damping: 3.5e3,
        secondary_stiffness: 6.11e6,
        secondary_damping: 158e3,
        pitch_stiffness: 0.0,
        axle_spacing: 1.78,
        static_load,
        load_imbalance: 0.0,
        wheel_radius: 0.4572,
    }
}

/// Table 6.1's Model III bogie side (3000 kg bogie, axles 2.6 m apart, 85 kN).
pub fn table_6_1_bogie() -> crate::model::vehicle::BogieSide {
    crate::model::vehicle::BogieSide {
        wheel_mass: 500.0,
        bogie_mass: 3000.0,
        bogie_pitch_inertia: 2800.0,
        primary_stiffness: 1.5e6,
        primary_damping: 10e3,
        secondary_stiffness: 0.6e6,
        secondary_damping: 20e3,
        pitch_stiffness: 0.0,
        axle_spacing: 2.6,
        static_load: 85e3,
        load_imbalance: 0.0,
        wheel_radius: 0.4572,
    }
}

/// Table 7.1's bogie side (85 kN, axles 2.4 m apart).
pub fn table_7_1_bogie() -> crate::model::vehicle::BogieSide {
    crate::model::vehicle::BogieSide {
        wheel_mass: 650.0,
        bogie_mass: 2400.0,
        bogie_pitch_inertia: 2000.0,
        primary_stiffness: 1.5e6,
        primary_damping: 4.5e3,
        secondary_stiffness: 0.6e6,
        secondary_damping: 15e3,
        pitch_stiffness: 0.0,
        axle_spacing: 2.4,
        static_load: 85e3,
        load_imbalance: 0.0,
        wheel_radius: 0.4572,
    }
}

/// Names of the built-in vehicles for `simulate --vehicle`.
pub const VEHICLES: [&str; 5] = ["br-wheel", "cp-loaded", "cp-empty", "table-6.1", "table-7.1"];

/// A built-in vehicle and the contact model it runs with.
pub fn vehicle(
    name: &str,
) -> Option<(
    crate::model::vehicle::Vehicle,
    crate::model::contact::ContactModel,
)> {
    use crate::model::contact::{ContactLaw, ContactModel};
    use crate::model::vehicle::Vehicle;
    let adaptive = |constant| ContactModel::Adaptive {
        constant,
        springs: 20,
    };
    let hertz = |constant| ContactModel::Point(ContactLaw::Hertz { constant });
    let valid = "the built-in parameters are valid";
    Some(match name {
        "br-wheel" => (
            Vehicle::loaded_wheel(500.0, 82e3, 0.5).expect(valid),
            hertz(1.0e11),
        ),
        "cp-loaded" => (
            Vehicle::bogie_side(&cp_bogie(146.8e3)).expect(valid),
            adaptive(1.15e11),
        ),
        "cp-empty" => (
            Vehicle::bogie_side(&cp_bogie(31.1e3)).expect(valid),
            adaptive(1.15e11),
        ),
        "table-6.1" => (
            Vehicle::bogie_side(&table_6_1_bogie()).expect(valid),
            hertz(1.0e11),
        ),
        "table-7.1" => (
            Vehicle::bogie_side(&table_7_1_bogie()).expect(valid),
            adaptive(1.0e11),
        ),
        _ => return None,
    })
}

/// The CP Rail test car's bogie side (Table 4.2) on the CP site, 88.5 km/h
/// (section 4.5), adaptive contact (C_H = 1.15e11). The measured treads L12
/// and L11 of Fig 4.14 are not in the text: the leading wheel carries a
/// 63.5 mm (2.5 in) haversine flat and the trailing one a 38 mm (1.5 in)
/// one, placed to strike near the site's middle ties. `static_load`:
/// 146.8 kN loaded, 31.1 kN empty.
pub fn cp_flats(static_load: f64, state: &str) -> Result<InteractionCase, SiteError> {
    use crate::model::contact::ContactModel;
    use crate::model::irregularity::WheelDefect;
    use crate::model::vehicle::Vehicle;
    let site = builtin_site("cp-mountain-sub.toml")?;
    let ties = site.track.support.ties();
    let radius = 0.4572;
    let bogie = cp_bogie(static_load);
    let start = ties[3].x;
    let flat = |length: f64, strike_x: f64, wheel_start: f64| WheelDefect::Haversine {
        start: strike_x - wheel_start - length / 2.0,
        length,
        depth: WheelDefect::haversine_depth(length, radius),
    };
    let (lead, trail) = (start + 0.89, start - 0.89);
    Ok(InteractionCase {
        description: format!("CP Rail test car, {state}, flats 63.5 and 38 mm, 88.5 km/h (Table 4.2)"),
        riders: vec![Rider {
            rail: 0,
            vehicle: Vehicle::bogie_side(&bogie).expect("Table 4.2 values are valid"),
            start,
            contact: ContactModel::Adaptive {
                constant: 1.15e11,
                springs: 20,
            },
            defects: vec![
                vec![flat(0.0635, ties[10].x + 0.3, lead)],
                vec![flat(0.038, ties[10].x + 0.3 - 1.78 + 0.15, trail)],
            ],
        }],
        rail_defects: vec![],
        speed: 88.5 / 3.6,
        distance: ties[16].x - start,
        track: site.track,
    })
}

/// Steady-state running (chapter 6, Table 6.1): the Model III bogie side
/// (3000 kg bogie, 2.6 m axles, 85 kN) on the 0.6 m track at 148 km/h, the
/// tie-passing resonance of section 6.2 (52 Hz against the first coupled
/// frequency of 51 Hz). Perfect wheels and rail.
pub fn steady_table_6_1() -> Result<InteractionCase, SiteError> {
    use crate::model::contact::{ContactLaw, ContactModel};
    use crate::model::vehicle::Vehicle;
    let site = builtin_site("table-6-1-steady-state.toml")?;
    let ties = site.track.support.ties();
    let bogie = table_6_1_bogie();
    let start = ties[4].x + 1.3;
    Ok(InteractionCase {
        description: "steady state, Model III on the Table 6.1 track, 148 km/h".into(),
        riders: vec![Rider {
            rail: 0,
            vehicle: Vehicle::bogie_side(&bogie).expect("Table 6.1 values are valid"),
            start,
            contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }),
            defects: vec![vec![], vec![]],
        }],
        rail_defects: vec![],
        speed: 41.0,
        distance: ties[14].x - start,
        track: site.track,
    })
}

/// Short-pitch corrugation (chapter 7, Table 7.1): 0.2 mm peak-to-peak,
/// 60 mm wavelength over the whole track, the Table 7.1 bogie side at
/// 252 km/h (the pinned-pinned resonance the thesis reports), adaptive contact.
pub fn corrugation_table_7_1() -> Result<InteractionCase, SiteError> {
    use crate::model::contact::ContactModel;
    use crate::model::irregularity::RailDefect;
    use crate::model::vehicle::Vehicle;
    let site = builtin_site("table-7-1-corrugation.toml")?;
    let ties = site.track.support.ties();
    let bogie = table_7_1_bogie();
    let start = ties[4].x + 1.2;
    let (x0, x1) = (ties[0].x, ties[ties.len() - 1].x);
    Ok(InteractionCase {
        description: "corrugation 0.2 mm x 60 mm, Table 7.1 bogie side at 252 km/h".into(),
        riders: vec![Rider {
            rail: 0,
            vehicle: Vehicle::bogie_side(&bogie).expect("Table 7.1 values are valid"),
            start,
            contact: ContactModel::Adaptive {
                constant: 1.0e11,
                springs: 20,
            },
            defects: vec![vec![], vec![]],
        }],
        rail_defects: vec![RailDefect::Corrugation {
            start: x0,
            length: x1 - x0,
            wavelength: 0.060,
            peak_to_peak: 0.2e-3,
        }],
        speed: 252.0 / 3.6,
        distance: ties[15].x - start,
        track: site.track,
    })
}

/// The British Rail test of Newton and Clark (Table 4.1, section 4.3.1): a
/// 1-DOF loaded wheel (500 kg, 82 kN) at 117 km/h over a haversine dip
/// 2.15 mm deep and 150 mm long ground into the rail. The dip's place in the
/// span is not given (Fig 4.3 is missing): it is centred at the midspan after
/// tie 10 of the 21-tie track. The wheel radius, not in Table 4.1, is 0.5 m
/// (Fig 2.8's contact length, README). Pad and ballast damping: the site's.
pub fn br_haversine() -> Result<InteractionCase, SiteError> {
    use crate::model::contact::{ContactLaw, ContactModel};
    use crate::model::irregularity::RailDefect;
    use crate::model::vehicle::Vehicle;
    let site = builtin_site("br-newton-clark.toml")?;
    let ties = site.track.support.ties();
    let midspan = (ties[10].x + ties[11].x) / 2.0;
    let vehicle = Vehicle::loaded_wheel(500.0, 82e3, 0.5).expect("Table 4.1 values are valid");
    let start = ties[4].x;
    Ok(InteractionCase {
        description: "British Rail haversine dip test (Table 4.1), 1-DOF wheel at 117 km/h".into(),
        rail_defects: vec![RailDefect::HaversineDip {
            start: midspan - 0.075,
            length: 0.150,
            depth: 2.15e-3,
        }],
        riders: vec![Rider {
            rail: 0,
            vehicle,
            start,
            contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }), // Table 4.1, C_H
            defects: vec![vec![]],
        }],
        speed: 117.0 / 3.6,
        distance: ties[15].x - start,
        track: site.track,
    })
}
