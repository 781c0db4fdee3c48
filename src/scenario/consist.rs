//! Consist files (`consists/*.toml`): parse, validate, and turn into a typed
//! [`Train`] in SI units.
//!
//! ```toml
//! [consist]        name, source, seed (for random defects),
//!                  contact = "adaptive" | "hertz" | "linear-hertz" | "tunna",
//!                  hertz_constant_n_per_m1_5 (C_H, default 1.15e11, Table 4.2),
//!                  springs (adaptive model, default 20)
//! [car_type.NAME]  a car type of the consist's own (keys of consists/car-types.toml;
//!                  model = "trucks" (default) or "loaded-wheel", a lone Model I test wheel),
//!                  optionally base = "library-type" with only the keys it changes
//! [[car]]          type, load = "loaded" | "empty" or wheel_load_kn,
//!                  end_imbalance_kn (leading truck less trailing, per wheel),
//!                  side_imbalance_kn (left less right, per wheel), count (repeat)
//! [[wheel]]        car, truck, axle (from 1, in the direction of travel),
//!                  side = "left" | "right", tread = "perfect" | "profile" | a kind of
//!                  `wildtwin wheel-profile` with its sizes (length_mm, depth_mm, pits,
//!                  orders, amplitudes_mm, seed), file (for "profile", relative to the
//!                  consist file), phase_deg or strikes_at_m
//! [[random_defect]] tread, share (of all wheels not named in [[wheel]]),
//!                  length_mm = [min, max], depth_mm = [min, max] (uniform), and the
//!                  other sizes as for [[wheel]]; phases uniform, drawn from `seed`
//! ```
//!
//! Errors name the file, the entry and the rule: `consists/x.toml: key
//! `car[3].type`: unknown car type "hoper"; the types are ...`.

use crate::model::contact::{ContactLaw, ContactModel};
use crate::model::irregularity::{SplitMix64, WheelDefect};
use crate::model::treads::{Tread, TreadParams};
use crate::model::vehicle::BogieSide;
use crate::scenario::file::{FileError, Rule, Validator, location};
use crate::scenario::{Source, defaults};
use crate::sim::train::{Car, CarType, Placement, RunningGear, Side, Train, TreadDefect, WheelId};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The car-type library (`consists/car-types.toml`), built in.
pub const CAR_TYPES: &str = include_str!("../../consists/car-types.toml");

/// The Hertz constant of a freight wheel on rail (N/m^1.5, Table 4.2).
pub const DEFAULT_HERTZ_CONSTANT: f64 = 1.15e11;

type Result<T, E = FileError> = std::result::Result<T, E>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConsistFile {
    consist: Option<MetaFile>,
    #[serde(default)]
    car_type: BTreeMap<String, CarTypeFile>,
    #[serde(default)]
    car: Vec<CarFile>,
    #[serde(default)]
    wheel: Vec<WheelFile>,
    #[serde(default)]
    random_defect: Vec<RandomDefectFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LibraryFile {
    car_type: BTreeMap<String, CarTypeFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MetaFile {
    name: Option<String>,
    source: Option<String>,
    seed: Option<u64>,
    contact: Option<String>,
    hertz_constant_n_per_m1_5: Option<f64>,
    springs: Option<i64>,
}

#[derive(Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
struct CarTypeFile {
    base: Option<String>,
    model: Option<String>,
    description: Option<String>,
    source: Option<String>,
    length_over_couplers_m: Option<f64>,
    truck_centres_m: Option<f64>,
    axle_spacing_m: Option<f64>,
    wheel_diameter_m: Option<f64>,
    loaded_wheel_load_kn: Option<f64>,
    empty_wheel_load_kn: Option<f64>,
    wheel_mass_kg: Option<f64>,
    sideframe_mass_kg: Option<f64>,
    sideframe_pitch_inertia_kg_m2: Option<f64>,
    primary_stiffness_n_per_m: Option<f64>,
    primary_damping_n_s_per_m: Option<f64>,
    secondary_stiffness_n_per_m: Option<f64>,
    secondary_damping_n_s_per_m: Option<f64>,
    pitch_stiffness_n_m_per_rad: Option<f64>,
}

impl CarTypeFile {
    /// `self` with every key it leaves out taken from `base`.
    fn over(self, base: &CarTypeFile) -> CarTypeFile {
        let b = base.clone();
        CarTypeFile {
            base: None,
            model: self.model.or(b.model),
            description: self.description.or(b.description),
            source: self.source.or(b.source),
            length_over_couplers_m: self.length_over_couplers_m.or(b.length_over_couplers_m),
            truck_centres_m: self.truck_centres_m.or(b.truck_centres_m),
            axle_spacing_m: self.axle_spacing_m.or(b.axle_spacing_m),
            wheel_diameter_m: self.wheel_diameter_m.or(b.wheel_diameter_m),
            loaded_wheel_load_kn: self.loaded_wheel_load_kn.or(b.loaded_wheel_load_kn),
            empty_wheel_load_kn: self.empty_wheel_load_kn.or(b.empty_wheel_load_kn),
            wheel_mass_kg: self.wheel_mass_kg.or(b.wheel_mass_kg),
            sideframe_mass_kg: self.sideframe_mass_kg.or(b.sideframe_mass_kg),
            sideframe_pitch_inertia_kg_m2: self
                .sideframe_pitch_inertia_kg_m2
                .or(b.sideframe_pitch_inertia_kg_m2),
            primary_stiffness_n_per_m: self.primary_stiffness_n_per_m.or(b.primary_stiffness_n_per_m),
            primary_damping_n_s_per_m: self.primary_damping_n_s_per_m.or(b.primary_damping_n_s_per_m),
            secondary_stiffness_n_per_m: self.secondary_stiffness_n_per_m.or(b.secondary_stiffness_n_per_m),
            secondary_damping_n_s_per_m: self.secondary_damping_n_s_per_m.or(b.secondary_damping_n_s_per_m),
            pitch_stiffness_n_m_per_rad: self.pitch_stiffness_n_m_per_rad.or(b.pitch_stiffness_n_m_per_rad),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CarFile {
    #[serde(rename = "type")]
    kind: Option<String>,
    load: Option<String>,
    wheel_load_kn: Option<f64>,
    end_imbalance_kn: Option<f64>,
    side_imbalance_kn: Option<f64>,
    count: Option<i64>,
}

/// A tread's sizes as given in a `[[wheel]]` or drawn for a random defect.
struct SizesFile {
    length_mm: Option<f64>,
    depth_mm: Option<f64>,
    pits: Option<i64>,
    orders: Option<Vec<f64>>,
    amplitudes_mm: Option<Vec<f64>>,
    seed: Option<u64>,
    file: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WheelFile {
    car: Option<i64>,
    truck: Option<i64>,
    axle: Option<i64>,
    side: Option<String>,
    tread: Option<String>,
    phase_deg: Option<f64>,
    strikes_at_m: Option<f64>,
    length_mm: Option<f64>,
    depth_mm: Option<f64>,
    pits: Option<i64>,
    orders: Option<Vec<f64>>,
    amplitudes_mm: Option<Vec<f64>>,
    seed: Option<u64>,
    file: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RandomDefectFile {
    tread: Option<String>,
    share: Option<f64>,
    length_mm: Option<[f64; 2]>,
    depth_mm: Option<[f64; 2]>,
    pits: Option<i64>,
    orders: Option<Vec<f64>>,
    amplitudes_mm: Option<Vec<f64>>,
    file: Option<String>,
}

/// Read and validate a consist file; profile files are found relative to
/// its directory.
pub fn load(path: &Path) -> Result<Train> {
    let source = Source::read(path)?;
    parse(&source.text, &source.name, &source.dir)
}

/// Parse and validate consist TOML; `file` names it in errors and `dir` is
/// where its profile files are looked for.
pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Train> {
    let raw: ConsistFile = toml::from_str(text).map_err(|e| FileError::Syntax {
        file: file.to_string(),
        message: e.message().to_string() + &location(text, e.span()),
    })?;
    let library = library()?;
    Reader {
        v: Validator { file },
        dir,
        library,
    }
    .train(raw)
}

/// The names of the library's car types.
pub fn car_type_names() -> Vec<String> {
    library().map(|l| l.into_keys().collect()).unwrap_or_default()
}

fn library() -> Result<BTreeMap<String, CarTypeFile>> {
    let file = "consists/car-types.toml (built in)";
    let raw: LibraryFile = toml::from_str(CAR_TYPES).map_err(|e| FileError::Syntax {
        file: file.into(),
        message: e.message().to_string() + &location(CAR_TYPES, e.span()),
    })?;
    Ok(raw.car_type)
}

struct Reader<'a> {
    v: Validator<'a>,
    dir: &'a Path,
    library: BTreeMap<String, CarTypeFile>,
}

impl Reader<'_> {
    fn train(&self, raw: ConsistFile) -> Result<Train> {
        let v = &self.v;
        let meta = v.required("consist", raw.consist)?;
        let contact = self.contact(&meta)?;
        let name = v.required("consist.name", meta.name)?;
        let types = self.car_types(raw.car_type)?;
        let mut cars = Vec::new();
        for (i, c) in raw.car.into_iter().enumerate() {
            let key = format!("car[{i}]");
            let count = v.count(&format!("{key}.count"), c.count, Some(1), 1)?;
            if cars.len() + count > defaults::MAX_CARS {
                return Err(v.invalid(
                    &format!("{key}.count"),
                    format!(
                        "{count} makes the train {} cars, more than the limit of {}: the longest trains \
                         run are about 680 cars (scenario::defaults::MAX_CARS)",
                        cars.len() + count,
                        defaults::MAX_CARS
                    ),
                ));
            }
            let car = self.car(&key, c, &types)?;
            cars.extend(std::iter::repeat_n(car, count));
        }
        if cars.is_empty() {
            return Err(v.invalid("car", "a consist needs at least one [[car]]"));
        }
        let mut treads = BTreeMap::new();
        let mut named = BTreeMap::new();
        for (i, w) in raw.wheel.into_iter().enumerate() {
            let key = format!("wheel[{i}]");
            let (id, tread) = self.wheel(&key, w, &cars)?;
            if let Some(first) = named.insert(id, key.clone()) {
                return Err(v.invalid(&key, format!("{id} is already named by {first}")));
            }
            if let Some(t) = tread {
                treads.insert(id, vec![t]);
            }
        }
        self.random_defects(
            &raw.random_defect,
            meta.seed.unwrap_or(1),
            &cars,
            &named,
            &mut treads,
        )?;
        Ok(Train {
            name,
            source: meta.source.unwrap_or_default(),
            cars,
            contact,
            treads,
            wheelset: None,
        })
    }

    fn contact(&self, meta: &MetaFile) -> Result<ContactModel> {
        let v = &self.v;
        let constant = v.num_or(
            "consist.hertz_constant_n_per_m1_5",
            meta.hertz_constant_n_per_m1_5,
            DEFAULT_HERTZ_CONSTANT,
            Rule::Positive,
        )?;
        let springs = v.count("consist.springs", meta.springs, Some(20), 2)?;
        Ok(
            match v.choice(
                "consist.contact",
                meta.contact.as_deref(),
                Some("adaptive"),
                &["adaptive", "hertz", "linear-hertz", "tunna"],
            )? {
                "hertz" => ContactModel::Point(ContactLaw::Hertz { constant }),
                "linear-hertz" => ContactModel::Point(ContactLaw::LinearHertz {
                    constant,
                    static_load: 0.0, // each truck side's, when the train is placed
                }),
                "tunna" => ContactModel::Tunna { constant },
                _ => ContactModel::Adaptive { constant, springs },
            },
        )
    }

    /// The library's types and the consist's own (which may not reuse a
    /// library name), all validated.
    fn car_types(&self, own: BTreeMap<String, CarTypeFile>) -> Result<BTreeMap<String, CarType>> {
        let mut types = BTreeMap::new();
        for (name, raw) in &self.library {
            let lib = Validator {
                file: "consists/car-types.toml (built in)",
            };
            types.insert(name.clone(), car_type(&lib, name, raw.clone())?);
        }
        for (name, raw) in own {
            let key = format!("car_type.{name}");
            if self.library.contains_key(&name) {
                return Err(self.v.invalid(
                    &key,
                    "is a library type's name: give yours another name (use `base` to start from it)",
                ));
            }
            let raw = match raw.base.clone() {
                None => raw,
                Some(base) => match self.library.get(&base) {
                    Some(b) => raw.over(b),
                    None => {
                        return Err(self.v.invalid(
                            &format!("{key}.base"),
                            format!(
                                "unknown library type \"{base}\"; the types are {}",
                                self.type_list()
                            ),
                        ));
                    }
                },
            };
            types.insert(name.clone(), car_type(&self.v, &name, raw)?);
        }
        Ok(types)
    }

    fn type_list(&self) -> String {
        self.library.keys().cloned().collect::<Vec<_>>().join(", ")
    }

    fn car(&self, key: &str, c: CarFile, types: &BTreeMap<String, CarType>) -> Result<Car> {
        let v = &self.v;
        let name = v.required(&format!("{key}.type"), c.kind)?;
        let Some(kind) = types.get(&name) else {
            let own: Vec<&String> = types.keys().filter(|k| !self.library.contains_key(*k)).collect();
            let mut known = self.type_list();
            if !own.is_empty() {
                known += &format!(" and this file's {own:?}");
            }
            return Err(v.invalid(
                &format!("{key}.type"),
                format!("unknown car type \"{name}\"; the types are {known}"),
            ));
        };
        let (load_state, wheel_load) = match (c.load.as_deref(), c.wheel_load_kn) {
            (Some(_), Some(_)) => {
                return Err(v.invalid(key, "give either `load` or `wheel_load_kn`, not both"));
            }
            (_, Some(kn)) => (
                "explicit".to_string(),
                v.check(&format!("{key}.wheel_load_kn"), kn, Rule::Positive)? * 1e3,
            ),
            (state, None) => {
                match v.choice(
                    &format!("{key}.load"),
                    state,
                    Some("loaded"),
                    &["loaded", "empty"],
                )? {
                    "empty" => ("empty".to_string(), kind.empty_wheel_load),
                    _ => ("loaded".to_string(), kind.loaded_wheel_load),
                }
            }
        };
        let imbalance = |k: &str, x: Option<f64>| {
            v.num_or(&format!("{key}.{k}"), x, 0.0, Rule::Finite)
                .map(|x| x * 1e3)
        };
        let car = Car {
            kind: kind.clone(),
            load_state,
            wheel_load,
            end_imbalance: imbalance("end_imbalance_kn", c.end_imbalance_kn)?,
            side_imbalance: imbalance("side_imbalance_kn", c.side_imbalance_kn)?,
        };
        // every truck side must carry its wheels and sideframe with a body share left
        for truck in 1..=trucks(&car) {
            for side in Side::BOTH {
                if let Err(e) = car.kind.gear.vehicle(car.side_load(truck, side)) {
                    return Err(v.invalid(key, format!("truck {truck} {} side: {e}", side.name())));
                }
            }
        }
        Ok(car)
    }

    fn wheel(&self, key: &str, w: WheelFile, cars: &[Car]) -> Result<(WheelId, Option<TreadDefect>)> {
        let v = &self.v;
        let index = |k: &str, x: Option<i64>, max: usize| -> Result<usize> {
            let n = v.count(&format!("{key}.{k}"), x, None, 1)?;
            if n > max {
                return Err(v.invalid(
                    &format!("{key}.{k}"),
                    format!("must be from 1 to {max} (got {n})"),
                ));
            }
            Ok(n)
        };
        let car = index("car", w.car, cars.len())?;
        let c = &cars[car - 1];
        let id = WheelId {
            car,
            truck: index("truck", w.truck, trucks(c))?,
            axle: index("axle", w.axle, trucks(c))?,
            side: match v.choice(
                &format!("{key}.side"),
                w.side.as_deref(),
                None,
                &["left", "right"],
            )? {
                "left" => Side::Left,
                _ => Side::Right,
            },
        };
        let placement = match (w.phase_deg, w.strikes_at_m) {
            (Some(_), Some(_)) => {
                return Err(v.invalid(key, "give either `phase_deg` or `strikes_at_m`, not both"));
            }
            (_, Some(x)) => Placement::StrikesAt(v.check(&format!("{key}.strikes_at_m"), x, Rule::Finite)?),
            (p, None) => Placement::Phase(
                v.num_or(&format!("{key}.phase_deg"), p, 0.0, Rule::Finite)?
                    .to_radians(),
            ),
        };
        let kind = v.required(&format!("{key}.tread"), w.tread)?;
        let radius = c.kind.gear.wheel_radius();
        let sizes = SizesFile {
            length_mm: w.length_mm,
            depth_mm: w.depth_mm,
            pits: w.pits,
            orders: w.orders,
            amplitudes_mm: w.amplitudes_mm,
            seed: w.seed,
            file: w.file,
        };
        let tread = self.tread(key, &kind, &sizes, radius)?;
        Ok((
            id,
            tread.map(|(description, defect)| TreadDefect {
                description,
                placement,
                defect,
            }),
        ))
    }

    /// A tread of `kind` with its sizes, or `None` for a perfect wheel.
    fn tread(
        &self,
        key: &str,
        kind: &str,
        sizes: &SizesFile,
        radius: f64,
    ) -> Result<Option<(String, WheelDefect)>> {
        let v = &self.v;
        if kind == "perfect" {
            return Ok(None);
        }
        if kind == "profile" {
            let name = v.required(&format!("{key}.file"), sizes.file.clone())?;
            let path: PathBuf = self.dir.join(&name);
            let profile = crate::scenario::profile::load(&path)
                .map_err(|e| v.invalid(&format!("{key}.file"), format!("profile \"{name}\": {e}")))?;
            let described = format!("profile {name} ({})", profile.source);
            return Ok(Some((
                described,
                WheelDefect::Measured {
                    start: 0.0,
                    profile: Arc::new(profile.profile),
                },
            )));
        }
        if sizes.file.is_some() {
            return Err(v.invalid(&format!("{key}.file"), "only a tread = \"profile\" reads a file"));
        }
        let pits = match sizes.pits {
            Some(n) if n < 1 => return Err(v.invalid(&format!("{key}.pits"), "must be at least 1")),
            p => p.map(|n| n as usize),
        };
        for (param, size) in [("length_mm", sizes.length_mm), ("depth_mm", sizes.depth_mm)] {
            if let Some(size) = size {
                v.check(&format!("{key}.{param}"), size, Rule::Positive)?;
            }
        }
        for (j, a) in sizes.amplitudes_mm.iter().flatten().enumerate() {
            v.check(&format!("{key}.amplitudes_mm[{j}]"), *a, Rule::NonNegative)?;
        }
        let params = TreadParams {
            length_mm: sizes.length_mm,
            depth_mm: sizes.depth_mm,
            pits,
            orders: sizes.orders.clone(),
            amplitudes_mm: sizes.amplitudes_mm.clone(),
            seed: sizes.seed,
        };
        let tread = Tread::from_kind(kind, &params, radius).map_err(|e| match e.param {
            "kind" => v.invalid(&format!("{key}.tread"), format!("{}, perfect or profile", e.rule)),
            param => v.invalid(&format!("{key}.{param}"), e.rule),
        })?;
        Ok(Some((tread.describe(), tread.defect(0.0, radius))))
    }

    /// Seeded defects on the wheels not named in `[[wheel]]`: each wheel in
    /// train order draws which defect (by the shares) it gets, its sizes
    /// (uniform in their ranges) and its phase (uniform round the wheel).
    fn random_defects(
        &self,
        specs: &[RandomDefectFile],
        seed: u64,
        cars: &[Car],
        named: &BTreeMap<WheelId, String>,
        treads: &mut BTreeMap<WheelId, Vec<TreadDefect>>,
    ) -> Result<()> {
        let v = &self.v;
        let mut shares = Vec::new();
        for (i, s) in specs.iter().enumerate() {
            let key = format!("random_defect[{i}]");
            let share = v.num(&format!("{key}.share"), s.share, Rule::NonNegative)?;
            let kind = v.required(&format!("{key}.tread"), s.tread.clone())?;
            for (k, range) in [("length_mm", s.length_mm), ("depth_mm", s.depth_mm)] {
                let Some([lo, hi]) = range else { continue };
                if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi) {
                    return Err(v.invalid(
                        &format!("{key}.{k}"),
                        format!("must be [min, max] with 0 < min <= max (got [{lo}, {hi}])"),
                    ));
                }
                for (j, size) in [lo, hi].into_iter().enumerate() {
                    v.check(&format!("{key}.{k}[{j}]"), size, Rule::Positive)?;
                }
            }
            shares.push((key, kind, share));
        }
        let total: f64 = shares.iter().map(|s| s.2).sum();
        if total > 1.0 + 1e-12 {
            return Err(v.invalid(
                "random_defect",
                format!("the shares add up to {total}, more than 1"),
            ));
        }
        if specs.is_empty() {
            return Ok(());
        }
        let mut rng = SplitMix64(seed);
        for (c, car) in cars.iter().enumerate() {
            for truck in 1..=trucks(car) {
                for axle in 1..=trucks(car) {
                    for side in Side::BOTH {
                        let id = WheelId {
                            car: c + 1,
                            truck,
                            axle,
                            side,
                        };
                        let (pick, size, depth, phase) = (rng.unit(), rng.unit(), rng.unit(), rng.unit());
                        if named.contains_key(&id) {
                            continue;
                        }
                        let mut edge = 0.0;
                        let Some(i) = shares.iter().position(|s| {
                            edge += s.2;
                            pick < edge
                        }) else {
                            continue;
                        };
                        let s = &specs[i];
                        let within = |r: Option<[f64; 2]>, u: f64| r.map(|[lo, hi]| lo + u * (hi - lo));
                        let sizes = SizesFile {
                            length_mm: within(s.length_mm, size),
                            depth_mm: within(s.depth_mm, depth),
                            pits: s.pits,
                            orders: s.orders.clone(),
                            amplitudes_mm: s.amplitudes_mm.clone(),
                            seed: Some((rng.unit() * (1u64 << 53) as f64) as u64),
                            file: s.file.clone(),
                        };
                        let radius = car.kind.gear.wheel_radius();
                        if let Some((description, defect)) =
                            self.tread(&shares[i].0, &shares[i].1, &sizes, radius)?
                        {
                            treads.insert(
                                id,
                                vec![TreadDefect {
                                    description,
                                    placement: Placement::Phase(2.0 * std::f64::consts::PI * phase),
                                    defect,
                                }],
                            );
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// Trucks per car, and axles per truck: two, or one for a lone test wheel.
fn trucks(car: &Car) -> usize {
    match car.kind.gear {
        RunningGear::Trucks(_) => 2,
        RunningGear::LoadedWheel { .. } => 1,
    }
}

/// A validated car type from its file entry.
fn car_type(v: &Validator, name: &str, raw: CarTypeFile) -> Result<CarType> {
    let key = |k: &str| format!("car_type.{name}.{k}");
    let pos = |k: &str, x: Option<f64>| v.num(&key(k), x, Rule::Positive);
    let non_neg = |k: &str, x: Option<f64>| v.num(&key(k), x, Rule::NonNegative);
    let length = pos("length_over_couplers_m", raw.length_over_couplers_m)?;
    let radius = pos("wheel_diameter_m", raw.wheel_diameter_m)? / 2.0;
    let loads = (
        pos("loaded_wheel_load_kn", raw.loaded_wheel_load_kn)? * 1e3,
        pos("empty_wheel_load_kn", raw.empty_wheel_load_kn)? * 1e3,
    );
    let model = v.choice(
        &key("model"),
        raw.model.as_deref(),
        Some("trucks"),
        &["trucks", "loaded-wheel"],
    )?;
    if model == "loaded-wheel" {
        return Ok(CarType {
            name: name.to_string(),
            length_over_couplers: length,
            truck_centres: 0.0,
            gear: RunningGear::LoadedWheel {
                wheel_mass: pos("wheel_mass_kg", raw.wheel_mass_kg)?,
                wheel_radius: radius,
            },
            loaded_wheel_load: loads.0,
            empty_wheel_load: loads.1,
        });
    }
    let centres = pos("truck_centres_m", raw.truck_centres_m)?;
    let axles = pos("axle_spacing_m", raw.axle_spacing_m)?;
    if centres <= axles {
        return Err(v.invalid(
            &key("truck_centres_m"),
            "must exceed the axle spacing (the trucks would overlap)",
        ));
    }
    if length < centres + axles {
        return Err(v.invalid(
            &key("length_over_couplers_m"),
            format!(
                "must be at least the truck centres plus an axle spacing ({} m)",
                centres + axles
            ),
        ));
    }
    let side = BogieSide {
        wheel_mass: pos("wheel_mass_kg", raw.wheel_mass_kg)?,
        bogie_mass: pos("sideframe_mass_kg", raw.sideframe_mass_kg)?,
        bogie_pitch_inertia: pos("sideframe_pitch_inertia_kg_m2", raw.sideframe_pitch_inertia_kg_m2)?,
        primary_stiffness: pos("primary_stiffness_n_per_m", raw.primary_stiffness_n_per_m)?,
        primary_damping: non_neg("primary_damping_n_s_per_m", raw.primary_damping_n_s_per_m)?,
        secondary_stiffness: pos("secondary_stiffness_n_per_m", raw.secondary_stiffness_n_per_m)?,
        secondary_damping: non_neg("secondary_damping_n_s_per_m", raw.secondary_damping_n_s_per_m)?,
        pitch_stiffness: v.num_or(
            &key("pitch_stiffness_n_m_per_rad"),
            raw.pitch_stiffness_n_m_per_rad,
            0.0,
            Rule::NonNegative,
        )?,
        axle_spacing: axles,
        static_load: 0.0,
        load_imbalance: 0.0,
        wheel_radius: radius,
    };
    Ok(CarType {
        name: name.to_string(),
        length_over_couplers: length,
        truck_centres: centres,
        gear: RunningGear::Trucks(side),
        loaded_wheel_load: loads.0,
        empty_wheel_load: loads.1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(text: &str) -> Result<Train> {
        parse(text, "test.toml", Path::new("consists"))
    }

    const ONE_CAR: &str = "[consist]\nname = \"one\"\n[[car]]\ntype = \"cp-1988-test-car\"\n";

    #[test]
    fn the_library_types_are_valid() {
        let t = parse_text(ONE_CAR).unwrap();
        assert_eq!(t.cars[0].wheel_load, 146.8e3);
        assert_eq!(car_type_names().len(), 4);
        for name in car_type_names() {
            let text = format!("[consist]\nname = \"x\"\n[[car]]\ntype = \"{name}\"\nload = \"empty\"\n");
            parse_text(&text).unwrap();
        }
    }

    #[test]
    fn bad_entries_name_file_and_key() {
        let err = |t: &str| parse_text(t).unwrap_err().to_string();
        let e = err("[consist]\nname = \"x\"\n[[car]]\ntype = \"hoper\"\n");
        assert!(
            e.starts_with("test.toml: key `car[0].type`: unknown car type \"hoper\""),
            "{e}"
        );
        let twice = format!(
            "{ONE_CAR}[[wheel]]\ncar = 1\ntruck = 1\naxle = 1\nside = \"left\"\ntread = \"perfect\"\n\
             [[wheel]]\ncar = 1\ntruck = 1\naxle = 1\nside = \"left\"\ntread = \"haversine-flat\"\n"
        );
        assert_eq!(
            err(&twice),
            "test.toml: key `wheel[1]`: car 1 truck 1 axle 1 left is already named by wheel[0]"
        );
        let missing = format!(
            "{ONE_CAR}[[wheel]]\ncar = 1\ntruck = 2\naxle = 1\nside = \"right\"\ntread = \"profile\"\nfile = \"wheels/none.csv\"\n"
        );
        let e = err(&missing);
        assert!(
            e.starts_with("test.toml: key `wheel[0].file`: profile \"wheels/none.csv\":"),
            "{e}"
        );
        let big = format!(
            "{ONE_CAR}[[wheel]]\ncar = 2\ntruck = 1\naxle = 1\nside = \"left\"\ntread = \"perfect\"\n"
        );
        assert_eq!(
            err(&big),
            "test.toml: key `wheel[0].car`: must be from 1 to 1 (got 2)"
        );
        let size = format!(
            "{ONE_CAR}[[wheel]]\ncar = 1\ntruck = 1\naxle = 1\nside = \"left\"\ntread = \"haversine-flat\"\nlength_mm = -3\n"
        );
        assert_eq!(
            err(&size),
            "test.toml: key `wheel[0].length_mm`: must be a finite number > 0 (got -3)"
        );
        let light = "[consist]\nname = \"x\"\n[[car]]\ntype = \"cp-1988-test-car\"\nwheel_load_kn = 5\n";
        assert!(
            err(light).contains("key `car[0]`: truck 1 left side: the static wheel load"),
            "{}",
            err(light)
        );
    }

    #[test]
    fn inline_types_start_from_a_base() {
        let text = "[consist]\nname = \"x\"\n[car_type.heavy]\nbase = \"coal-gondola-286k\"\nloaded_wheel_load_kn = 170\n\
                    [[car]]\ntype = \"heavy\"\ncount = 3\n";
        let t = parse_text(text).unwrap();
        assert_eq!(t.cars.len(), 3);
        assert_eq!(t.cars[2].wheel_load, 170e3);
        assert_eq!(t.cars[2].kind.truck_centres, 12.34);
    }

    #[test]
    fn random_defects_follow_their_seed_and_share() {
        let text = "[consist]\nname = \"x\"\nseed = 5\n[[car]]\ntype = \"coal-gondola-286k\"\ncount = 100\n\
                    [[random_defect]]\ntread = \"haversine-flat\"\nshare = 0.1\nlength_mm = [25, 75]\n";
        let a = parse_text(text).unwrap();
        let b = parse_text(text).unwrap();
        let count = a.treads.len();
        assert!((50..=110).contains(&count), "{count} of 800 wheels");
        assert_eq!(
            a.treads.keys().collect::<Vec<_>>(),
            b.treads.keys().collect::<Vec<_>>()
        );
        for t in a.treads.values() {
            let WheelDefect::Haversine { length, .. } = t[0].defect else {
                panic!()
            };
            assert!((0.025..=0.075).contains(&length));
        }
    }
}
