//! One typed description of a pass: [`Scenario`]. The command line, the
//! sweep runner, the benches, the tests and a Rust user all describe a
//! train pass by one, and [`crate::run::prepare`] turns it into a pass.
//!
//! A scenario is a site, a consist and a detector configuration (each a
//! [`Source`]: a file's name, its TOML text and the folder its relative
//! paths start from) and the run's own settings, each with its default in
//! [`defaults`]. Its TOML form is the `[base]` of a sweep file:
//!
//! ```toml
//! site = "sites/cp-mountain-sub.toml"     # relative to the scenario file
//! consist = "consists/cp-test-car-loaded.toml"
//! detector = "detector.toml"              # optional: the built-in configuration
//! speed_km_h = 88.5                       # defaults::SPEED_KM_H
//! dt_s = 2.0e-5                           # defaults::DT_S
//! approach_ties = "rigid"                 # optional: the site's
//! rails = "coupled"                       # optional: the site's
//! tie_model = "full"                      # optional: the site's (beam ties reduced or full)
//! wheelsets = "complete"                  # optional: "split" (each truck side's wheels on their own)
//! segments = 4                            # optional: "auto" ("whole", or groups of cars; run::segmented)
//! guard_trucks = 2                        # a segmented pass's guards a side (default 2; sim::train::Cut)
//! run_in_m = 20.0                         # a segmented pass's groups' run-in (m, default 10)
//! window_ties = 40                        # optional: the train's own
//! elements_per_span = 8                   # optional: the site's
//! start_m = 1.0                           # optional: the leading axle's start (m, tie 0 at 0)
//! distance_m = 8.4                        # or duration_s; default: the whole site
//! rail_defects = ["dip:10:150:2"]         # the grammar of `grammar::rail_defect`
//! contact = "adaptive"                    # optional: the consist's; grammar::CONTACT_MODELS
//! springs = 20                            # defaults::ADAPTIVE_SPRINGS
//! ```
//!
//! [`Scenario::validate`] applies the same rules as the file path: every
//! document is parsed and validated, and every run key is checked, with a
//! typed error naming the key. A scenario's identity is the CRC-64/XZ of
//! its canonical form ([`Scenario::canonical`]): every document's keys
//! sorted, numbers in Rust's shortest round-trip form, then the run keys.

pub mod consist;
pub mod defaults;
pub mod file;
pub mod grammar;
pub mod presets;
pub mod profile;
pub mod site;

use crate::model::irregularity::RailDefect;
pub use crate::model::track::{Approach, Rails, TieModel};

use crate::model::track::Line;
use crate::model::wheelset::{Wheelset, Wheelsets};
use crate::sim::train::{Cut, Segments, Train};
use file::FileError;
use grammar::GrammarError;
use site::Site;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A document of a scenario: its name in messages, its TOML text, and
/// where its relative paths (wheel profiles) start.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    pub name: String,
    /// The file's name without folder and extension: recordings and
    /// attachments are named by it.
    pub stem: String,
    pub text: String,
    pub dir: PathBuf,
}

/// The suffix of a built-in document's name.
const BUILT_IN: &str = " (built in)";

impl Source {
    /// A file on disk.
    pub fn read(path: &Path) -> Result<Self, FileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| FileError::Read {
            file: name.clone(),
            source,
        })?;
        Ok(Self {
            name,
            stem: stem(path),
            text,
            dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        })
    }

    /// A document given in memory: `name` in messages, relative paths from
    /// `dir`.
    pub fn text(name: &str, text: &str, dir: &Path) -> Self {
        Self {
            name: name.to_string(),
            stem: stem(Path::new(name)),
            text: text.to_string(),
            dir: dir.to_path_buf(),
        }
    }

    /// A file compiled into the program, from `folder`.
    fn built_in(folder: &str, (file, text): (&str, &str)) -> Self {
        Self {
            name: format!("{folder}/{file}{BUILT_IN}"),
            stem: stem(Path::new(file)),
            text: text.to_string(),
            dir: PathBuf::from(folder),
        }
    }

    /// The default site, [`presets::DEFAULT_SITE`].
    pub fn default_site() -> Self {
        let text = presets::builtin_site_text(presets::DEFAULT_SITE).expect("the default site is built in");
        Self::built_in("sites", (presets::DEFAULT_SITE, text))
    }

    /// The default train, [`presets::DEFAULT_CONSIST`].
    pub fn default_consist() -> Self {
        Self::built_in("consists", presets::DEFAULT_CONSIST)
    }

    /// A built-in consist file by name ([`presets::CONSISTS`]).
    pub fn built_in_consist(file: &str) -> Option<Self> {
        presets::builtin_consist_text(file).map(|text| Self::built_in("consists", (file, text)))
    }

    /// The detector's built-in configuration.
    pub fn default_detector() -> Self {
        Self {
            name: "the built-in detector configuration".into(),
            stem: "detector".into(),
            text: detector::DEFAULT_TOML.to_string(),
            dir: PathBuf::new(),
        }
    }

    /// Whether it is compiled in rather than read from a file.
    pub fn is_built_in(&self) -> bool {
        self.name.ends_with(BUILT_IN) || *self == Self::default_detector()
    }
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or("run".into(), |s| s.to_string_lossy().into_owned())
}

/// How far a pass runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RunLength {
    /// Until the trailing axle has left the site
    /// ([`crate::sim::train::Pass::over_site`]).
    #[default]
    OverSite,
    /// The leading axle runs this far (m).
    Distance(f64),
    /// For this long (s).
    Duration(f64),
}

/// A description of one train pass over an instrumented site.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub site: Source,
    pub consist: Source,
    pub detector: Source,
    pub speed_km_h: f64,
    pub dt_s: f64,
    /// The ties beyond the site's ends; `None`: the site's own choice.
    pub approach_ties: Option<Approach>,
    /// The rail model; `None`: the site's.
    pub rails: Option<Rails>,
    /// The beam-tie model; `None`: the site's.
    pub tie_model: Option<TieModel>,
    /// The trucks' wheels: each side's on their own, or complete wheelsets
    /// (coupled rails only).
    pub wheelsets: Wheelsets,
    /// One window for the whole train, or groups of cars stitched into one
    /// pass ([`crate::run::segmented`]).
    pub segments: Segments,
    /// How a segmented pass's groups are cut: the guard trucks each group
    /// carries of each neighbour, and its run-in (keys `guard_trucks` and
    /// `run_in_m`; only a segmented pass takes them).
    pub cut: Cut,
    /// The moving window's ties; `None`: the train plus its margins.
    pub window_ties: Option<usize>,
    /// Rail elements per tie span; `None`: the site's.
    pub elements_per_span: Option<usize>,
    /// Where the leading axle starts (m, tie 0 at 0); `None`: before the site.
    pub start_m: Option<f64>,
    pub length: RunLength,
    /// Rail defects in the grammar of [`grammar::rail_defect`].
    pub rail_defects: Vec<String>,
    /// A contact model replacing the consist's, by name
    /// ([`grammar::CONTACT_MODELS`]).
    pub contact: Option<String>,
    /// Springs of the adaptive contact model when `contact` names it.
    pub springs: usize,
    /// The most freedoms a simulation of the pass may have
    /// ([`defaults::MAX_DOF`]); it changes no result, so it is not part of
    /// the scenario's identity.
    pub max_dof: usize,
}

impl Default for Scenario {
    /// The main job: the default train over the default site.
    fn default() -> Self {
        Self::new(Source::default_site(), Source::default_consist())
    }
}

/// The keys of a scenario besides its documents, as files and sweeps name
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    SpeedKmH,
    DtS,
    ApproachTies,
    Rails,
    TieModel,
    Wheelsets,
    Segments,
    GuardTrucks,
    RunInM,
    WindowTies,
    ElementsPerSpan,
    StartM,
    DistanceM,
    DurationS,
    RailDefects,
    Contact,
    Springs,
}

impl Key {
    pub const ALL: [Key; 17] = [
        Key::SpeedKmH,
        Key::DtS,
        Key::ApproachTies,
        Key::Rails,
        Key::TieModel,
        Key::Wheelsets,
        Key::Segments,
        Key::GuardTrucks,
        Key::RunInM,
        Key::WindowTies,
        Key::ElementsPerSpan,
        Key::StartM,
        Key::DistanceM,
        Key::DurationS,
        Key::RailDefects,
        Key::Contact,
        Key::Springs,
    ];

    /// Its name in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Key::SpeedKmH => "speed_km_h",
            Key::DtS => "dt_s",
            Key::ApproachTies => "approach_ties",
            Key::Rails => "rails",
            Key::TieModel => "tie_model",
            Key::Wheelsets => "wheelsets",
            Key::Segments => "segments",
            Key::GuardTrucks => "guard_trucks",
            Key::RunInM => "run_in_m",
            Key::WindowTies => "window_ties",
            Key::ElementsPerSpan => "elements_per_span",
            Key::StartM => "start_m",
            Key::DistanceM => "distance_m",
            Key::DurationS => "duration_s",
            Key::RailDefects => "rail_defects",
            Key::Contact => "contact",
            Key::Springs => "springs",
        }
    }

    /// Its flag on `wildtwin simulate`.
    pub fn flag(self) -> &'static str {
        match self {
            Key::SpeedKmH => "--speed-km-h",
            Key::DtS => "--dt-s",
            Key::ApproachTies => "--approach-ties",
            Key::Rails => "--rails",
            Key::TieModel => "--tie-model",
            Key::Wheelsets => "--wheelsets",
            Key::Segments => "--segments",
            Key::GuardTrucks => "--guard-trucks",
            Key::RunInM => "--run-in-m",
            Key::WindowTies => "--window-ties",
            Key::ElementsPerSpan => "--elements-per-span",
            Key::StartM => "--at-m",
            Key::DistanceM => "--distance-m",
            Key::DurationS => "--duration-s",
            Key::RailDefects => "--rail-defect",
            Key::Contact => "--contact",
            Key::Springs => "--springs",
        }
    }

    /// The key of a name in a scenario file.
    pub fn from_name(name: &str) -> Option<Key> {
        Key::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A scenario that breaks a rule.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A site or consist document (or a file it names) breaks a rule.
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Detector(#[from] detector::ConfigError),
    /// A run key breaks a rule.
    #[error("key `{}` = {value}: {rule}", key.name())]
    Key { key: Key, value: String, rule: String },
    #[error("key `{0}`: is not a key; the keys are {keys}", keys = key_names())]
    UnknownKey(String),
    /// A defect or model spec breaks its grammar.
    #[error("key `{}`: {source}", key.name())]
    Grammar { key: Key, source: GrammarError },
}

impl ScenarioError {
    /// The message in the terms of `wildtwin simulate`'s flags.
    pub fn in_flags(&self) -> String {
        match self {
            ScenarioError::Key { key, value, rule } => format!("{} {value}: {rule}", key.flag()),
            ScenarioError::Grammar { source, .. } => source.to_string(),
            e => e.to_string(),
        }
    }
}

fn key_names() -> String {
    let names: Vec<&str> = DOCUMENTS
        .into_iter()
        .chain(Key::ALL.iter().map(|k| k.name()))
        .collect();
    names.join(", ")
}

fn key_error(key: Key, value: impl std::fmt::Display, rule: &str) -> ScenarioError {
    ScenarioError::Key {
        key,
        value: short_number(value.to_string()),
        rule: rule.to_string(),
    }
}

/// A number as a message shows it: in exponent form when plain digits
/// would run long (`1e300`, not 301 digits).
pub fn short_number(text: String) -> String {
    match text.parse::<f64>() {
        Ok(v) if text.len() > 16 && v.is_finite() => format!("{v:e}"),
        _ => text,
    }
}

/// A scenario's documents read and its run keys applied: what a pass is
/// prepared from.
#[derive(Clone, Debug)]
pub struct Parsed {
    pub site: Site,
    /// The site's track with the scenario's rails, approaches and mesh.
    pub line: Line,
    /// The consist, with the scenario's contact model.
    pub train: Train,
    pub detector: detector::Config,
    pub rail_defects: Vec<RailDefect>,
}

impl Scenario {
    /// `consist` over `site` with every default.
    pub fn new(site: Source, consist: Source) -> Self {
        Self {
            site,
            consist,
            detector: Source::default_detector(),
            speed_km_h: defaults::SPEED_KM_H,
            dt_s: defaults::DT_S,
            approach_ties: None,
            rails: None,
            tie_model: None,
            wheelsets: Wheelsets::Split,
            segments: Segments::Auto,
            cut: Cut::default(),
            window_ties: None,
            elements_per_span: None,
            start_m: None,
            length: RunLength::OverSite,
            rail_defects: Vec::new(),
            contact: None,
            springs: defaults::ADAPTIVE_SPRINGS,
            max_dof: defaults::MAX_DOF,
        }
    }

    pub fn with_site(mut self, site: Source) -> Self {
        self.site = site;
        self
    }

    pub fn with_consist(mut self, consist: Source) -> Self {
        self.consist = consist;
        self
    }

    pub fn with_detector(mut self, detector: Source) -> Self {
        self.detector = detector;
        self
    }

    pub fn with_speed_km_h(mut self, v: f64) -> Self {
        self.speed_km_h = v;
        self
    }

    pub fn with_dt_s(mut self, dt: f64) -> Self {
        self.dt_s = dt;
        self
    }

    pub fn with_approach_ties(mut self, a: Approach) -> Self {
        self.approach_ties = Some(a);
        self
    }

    pub fn with_rails(mut self, r: Rails) -> Self {
        self.rails = Some(r);
        self
    }

    pub fn with_tie_model(mut self, m: TieModel) -> Self {
        self.tie_model = Some(m);
        self
    }

    pub fn with_window_ties(mut self, n: usize) -> Self {
        self.window_ties = Some(n);
        self
    }

    pub fn with_elements_per_span(mut self, n: usize) -> Self {
        self.elements_per_span = Some(n);
        self
    }

    pub fn with_start_m(mut self, x: f64) -> Self {
        self.start_m = Some(x);
        self
    }

    pub fn with_length(mut self, length: RunLength) -> Self {
        self.length = length;
        self
    }

    pub fn with_rail_defect(mut self, spec: &str) -> Self {
        self.rail_defects.push(spec.to_string());
        self
    }

    pub fn with_max_dof(mut self, max_dof: usize) -> Self {
        self.max_dof = max_dof;
        self
    }

    pub fn with_contact(mut self, name: &str, springs: usize) -> Self {
        self.contact = Some(name.to_string());
        self.springs = springs;
        self
    }

    /// The speed in m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.speed_km_h / 3.6
    }

    /// The inputs most likely at fault when a run of this scenario fails
    /// numerically (diverges, or a matrix or Newton iteration fails): the
    /// site's and consist's numbers beyond railway practice
    /// ([`file::outliers`]), the furthest out first, then the time step.
    pub fn numerical_suspects(&self) -> String {
        let mut named: Vec<String> = [&self.site, &self.consist]
            .into_iter()
            .flat_map(|source| file::named_outliers(&source.name, &source.text))
            .map(|named| format!("{named}, beyond railway practice"))
            .take(3)
            .collect();
        named.push(format!("the time step --dt-s {:e} s", self.dt_s));
        format!("the inputs most likely at fault: {}", named.join("; "))
    }

    /// Check every rule a scenario file is held to.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.parse().map(|_| ())
    }

    /// Check the run keys, then read and validate the documents.
    pub fn parse(&self) -> Result<Parsed, ScenarioError> {
        self.check_keys()?;
        let site = Site::parse(&self.site.text, &self.site.name)?;
        let mut train = consist::parse(&self.consist.text, &self.consist.name, &self.consist.dir)?;
        let detector = detector::Config::from_toml(&self.detector.name, &self.detector.text)?;
        if let Some(name) = &self.contact {
            train.contact =
                grammar::contact_model(name, &train.contact, 0.0, self.springs).map_err(|source| {
                    ScenarioError::Grammar {
                        key: Key::Contact,
                        source,
                    }
                })?;
        }
        let rail_defects = self
            .rail_defects
            .iter()
            .map(|spec| grammar::rail_defect(spec))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|source| ScenarioError::Grammar {
                key: Key::RailDefects,
                source,
            })?;
        let line = self.line(&site)?;
        if self.wheelsets == Wheelsets::Complete {
            if line.site.rails != Rails::Coupled {
                return Err(key_error(
                    Key::Wheelsets,
                    "complete",
                    "joins the two rails' wheels: needs rails = \"coupled\"",
                ));
            }
            train.wheelset = Some(Wheelset::aar_type_c());
        }
        Ok(Parsed {
            site,
            line,
            train,
            detector,
            rail_defects,
        })
    }

    /// The run keys' own rules.
    fn check_keys(&self) -> Result<(), ScenarioError> {
        let v = self.speed_km_h;
        if !(v.is_finite() && (defaults::MIN_SPEED_KM_H..=defaults::MAX_SPEED_KM_H).contains(&v)) {
            return Err(key_error(
                Key::SpeedKmH,
                v,
                &format!(
                    "must be from {} to {} (the thesis runs to 1440 km/h)",
                    defaults::MIN_SPEED_KM_H,
                    defaults::MAX_SPEED_KM_H
                ),
            ));
        }
        if let Some(rule) = defaults::time_step_rule(self.dt_s) {
            return Err(key_error(Key::DtS, self.dt_s, &rule));
        }
        if let Some(x) = self.start_m.filter(|x| !x.is_finite()) {
            return Err(key_error(Key::StartM, x, "must be a finite number"));
        }
        match self.length {
            RunLength::Distance(d) if !(d.is_finite() && d > 0.0 && d <= defaults::MAX_DISTANCE_M) => {
                return Err(key_error(
                    Key::DistanceM,
                    d,
                    &format!("must be > 0 and at most {} m", defaults::MAX_DISTANCE_M),
                ));
            }
            RunLength::Duration(t) if !(t.is_finite() && t > 0.0 && t <= defaults::MAX_DURATION_S) => {
                return Err(key_error(
                    Key::DurationS,
                    t,
                    &format!("must be > 0 and at most {} s", defaults::MAX_DURATION_S),
                ));
            }
            _ => {}
        }
        if self.cut.guard_trucks > defaults::MAX_GUARD_TRUCKS {
            return Err(key_error(
                Key::GuardTrucks,
                self.cut.guard_trucks,
                &format!("must be from 0 to {}", defaults::MAX_GUARD_TRUCKS),
            ));
        }
        let r = self.cut.run_in_m;
        if !(r.is_finite() && (0.0..=defaults::MAX_RUN_IN_M).contains(&r)) {
            return Err(key_error(
                Key::RunInM,
                r,
                &format!("must be from 0 to {} m", defaults::MAX_RUN_IN_M),
            ));
        }
        if self.window_ties == Some(0) {
            return Err(key_error(Key::WindowTies, 0, "must be an integer > 0"));
        }
        if let Some(n) = self.elements_per_span
            && !(1..=defaults::MAX_ELEMENTS).contains(&n)
        {
            return Err(key_error(
                Key::ElementsPerSpan,
                n,
                &format!("must be from 1 to {}", defaults::MAX_ELEMENTS),
            ));
        }
        Ok(())
    }

    /// The site's track with this scenario's rails, mesh and approaches.
    fn line(&self, site: &Site) -> Result<Line, ScenarioError> {
        let not_discrete = |key: &str| FileError::Invalid {
            file: self.site.name.clone(),
            key: key.to_string(),
            rule: "a train runs on discrete ties; this site is continuously supported".into(),
        };
        let mut track = site.track.clone();
        if let Some(n) = self.elements_per_span
            && !track.set_elements_per_span(n)
        {
            return Err(not_discrete("track.support").into());
        }
        if let Some(rails) = self.rails {
            track.rails = rails;
        }
        if let Some(model) = self.tie_model {
            track.tie_model = model;
        }
        let approach = self.approach_ties.unwrap_or(site.approach);
        Line::new(track)
            .map(|l| l.with_approach(approach))
            .ok_or_else(|| not_discrete("track.support").into())
    }

    /// Set the run key `name` from its TOML value, as a scenario file or
    /// a sweep's dimension gives it.
    pub fn set(&mut self, name: &str, value: &toml::Value) -> Result<(), ScenarioError> {
        let key = Key::from_name(name).ok_or_else(|| ScenarioError::UnknownKey(name.to_string()))?;
        let number = || value_number(value).ok_or_else(|| key_error(key, value, "must be a number"));
        let count = || match value {
            toml::Value::Integer(n) if *n > 0 => Ok(*n as usize),
            v => Err(key_error(key, v, "must be an integer > 0")),
        };
        let name_of = |names: &[&str]| {
            value
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| key_error(key, value, &format!("must be one of {names:?}")))
        };
        match key {
            Key::SpeedKmH => self.speed_km_h = number()?,
            Key::DtS => self.dt_s = number()?,
            Key::ApproachTies => {
                let name = name_of(&Approach::NAMES)?;
                let a = Approach::from_name(&name)
                    .ok_or_else(|| key_error(key, value, &format!("must be one of {:?}", Approach::NAMES)))?;
                self.approach_ties = Some(a);
            }
            Key::Rails => {
                let name = name_of(&Rails::NAMES)?;
                let r = Rails::from_name(&name)
                    .ok_or_else(|| key_error(key, value, &format!("must be one of {:?}", Rails::NAMES)))?;
                self.rails = Some(r);
            }
            Key::TieModel => {
                let name = name_of(&TieModel::NAMES)?;
                let m = TieModel::from_name(&name)
                    .ok_or_else(|| key_error(key, value, &format!("must be one of {:?}", TieModel::NAMES)))?;
                self.tie_model = Some(m);
            }
            Key::Wheelsets => {
                let name = name_of(&Wheelsets::NAMES)?;
                self.wheelsets = Wheelsets::from_name(&name).ok_or_else(|| {
                    key_error(key, value, &format!("must be one of {:?}", Wheelsets::NAMES))
                })?;
            }
            Key::Segments => {
                let text = match value {
                    toml::Value::Integer(n) => Some(n.to_string()),
                    v => v.as_str().map(str::to_string),
                };
                self.segments = text
                    .as_deref()
                    .and_then(Segments::parse)
                    .ok_or_else(|| key_error(key, value, Segments::RULE))?;
            }
            Key::GuardTrucks => {
                self.cut.guard_trucks = match value {
                    toml::Value::Integer(n) if *n >= 0 => *n as usize,
                    v => return Err(key_error(key, v, "must be an integer >= 0")),
                }
            }
            Key::RunInM => self.cut.run_in_m = number()?,
            Key::WindowTies => self.window_ties = Some(count()?),
            Key::ElementsPerSpan => self.elements_per_span = Some(count()?),
            Key::StartM => self.start_m = Some(number()?),
            Key::DistanceM => self.length = RunLength::Distance(number()?),
            Key::DurationS => self.length = RunLength::Duration(number()?),
            Key::RailDefects => {
                let specs = value.as_array().and_then(|a| {
                    a.iter()
                        .map(|v| v.as_str().map(str::to_string))
                        .collect::<Option<Vec<_>>>()
                });
                self.rail_defects =
                    specs.ok_or_else(|| key_error(key, value, "must be an array of strings"))?;
            }
            Key::Contact => self.contact = Some(name_of(&grammar::CONTACT_MODELS)?),
            Key::Springs => self.springs = count()?,
        }
        Ok(())
    }

    /// The run keys that differ from the defaults, as TOML values.
    pub fn run_keys(&self) -> Vec<(Key, toml::Value)> {
        use toml::Value as V;
        let mut out = vec![
            (Key::SpeedKmH, V::Float(self.speed_km_h)),
            (Key::DtS, V::Float(self.dt_s)),
        ];
        let mut some = |key, v: Option<V>| {
            if let Some(v) = v {
                out.push((key, v));
            }
        };
        some(
            Key::ApproachTies,
            self.approach_ties.map(|a| V::String(a.name().into())),
        );
        some(Key::Rails, self.rails.map(|r| V::String(r.name().into())));
        some(Key::TieModel, self.tie_model.map(|m| V::String(m.name().into())));
        some(
            Key::Wheelsets,
            (self.wheelsets != Wheelsets::Split).then(|| V::String(self.wheelsets.name().into())),
        );
        some(
            Key::Segments,
            match self.segments {
                Segments::Auto => None,
                Segments::Whole => Some(V::String("whole".into())),
                Segments::Groups(n) => Some(V::Integer(n as i64)),
            },
        );
        let cut = Cut::default();
        some(
            Key::GuardTrucks,
            (self.cut.guard_trucks != cut.guard_trucks).then_some(V::Integer(self.cut.guard_trucks as i64)),
        );
        some(
            Key::RunInM,
            (self.cut.run_in_m != cut.run_in_m).then_some(V::Float(self.cut.run_in_m)),
        );
        some(Key::WindowTies, self.window_ties.map(|n| V::Integer(n as i64)));
        some(
            Key::ElementsPerSpan,
            self.elements_per_span.map(|n| V::Integer(n as i64)),
        );
        some(Key::StartM, self.start_m.map(V::Float));
        match self.length {
            RunLength::OverSite => {}
            RunLength::Distance(d) => some(Key::DistanceM, Some(V::Float(d))),
            RunLength::Duration(t) => some(Key::DurationS, Some(V::Float(t))),
        }
        if !self.rail_defects.is_empty() {
            let specs = self.rail_defects.iter().map(|s| V::String(s.clone())).collect();
            some(Key::RailDefects, Some(V::Array(specs)));
        }
        some(Key::Contact, self.contact.clone().map(V::String));
        if self.springs != defaults::ADAPTIVE_SPRINGS {
            some(Key::Springs, Some(V::Integer(self.springs as i64)));
        }
        out
    }

    /// The scenario as a scenario file: the documents by name (a built-in
    /// one as its name says), then the run keys that are set.
    pub fn to_toml(&self) -> String {
        let mut table = toml::Table::new();
        table.insert("site".into(), self.site.name.clone().into());
        table.insert("consist".into(), self.consist.name.clone().into());
        if !self.detector.is_built_in() {
            table.insert("detector".into(), self.detector.name.clone().into());
        }
        for (key, value) in self.run_keys() {
            table.insert(key.name().into(), value);
        }
        toml::to_string(&table).expect("a table of strings and numbers is TOML")
    }

    /// A scenario file: documents found by `files` (relative to the file),
    /// a missing key at its default. `file` names it in errors.
    pub fn from_toml(text: &str, file: &str, files: &dyn Files) -> Result<Self, ScenarioError> {
        let syntax = |message: String| FileError::Syntax {
            file: file.to_string(),
            message,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| syntax(e.message().to_string()))?;
        let document = |key: &str| -> Result<Option<Source>, ScenarioError> {
            let Some(v) = table.get(key) else { return Ok(None) };
            let invalid = |rule: String| FileError::Invalid {
                file: file.to_string(),
                key: key.to_string(),
                rule,
            };
            let path = v
                .as_str()
                .ok_or_else(|| invalid("must be a file path (string)".into()))?;
            Ok(Some(files.read(path).map_err(invalid)?))
        };
        let site = document("site")?.unwrap_or_else(Source::default_site);
        let consist = document("consist")?.unwrap_or_else(Source::default_consist);
        let mut scenario = Scenario::new(site, consist);
        if let Some(d) = document("detector")? {
            scenario.detector = d;
        }
        for (key, value) in table.iter().filter(|(k, _)| !DOCUMENTS.contains(&k.as_str())) {
            scenario.set(key, value)?;
        }
        Ok(scenario)
    }

    /// The canonical form, hashed for the identity: each document's keys
    /// sorted, then the run keys. The keys a sweep has always had come in
    /// a fixed order; the later ones only when set, so that a scenario
    /// that does not use them keeps the identity it had.
    pub fn canonical(&self) -> String {
        let mut out = String::new();
        for (name, source) in [
            ("site", &self.site),
            ("consist", &self.consist),
            ("detector", &self.detector),
        ] {
            let table: toml::Value = source
                .text
                .parse::<toml::Table>()
                .map(toml::Value::Table)
                .unwrap_or_else(|_| toml::Value::String(source.text.clone()));
            out.push_str(name);
            out.push('=');
            canonical_value(&mut out, &table);
            out.push('\n');
        }
        let distance = match self.length {
            RunLength::Distance(d) => Some(d),
            _ => None,
        };
        let _ = write!(
            out,
            "speed_km_h={:?}\ndt_s={:?}\napproach_ties={:?}\nwindow_ties={:?}\nstart_m={:?}\ndistance_m={:?}\n",
            self.speed_km_h,
            self.dt_s,
            self.approach_ties.map(Approach::name),
            self.window_ties,
            self.start_m,
            distance
        );
        let later = [
            Key::Rails,
            Key::TieModel,
            Key::Wheelsets,
            Key::Segments,
            Key::GuardTrucks,
            Key::RunInM,
            Key::ElementsPerSpan,
            Key::DurationS,
            Key::RailDefects,
            Key::Contact,
            Key::Springs,
        ];
        for (key, value) in self.run_keys().into_iter().filter(|(k, _)| later.contains(k)) {
            let _ = write!(out, "{}=", key.name());
            canonical_value(&mut out, &value);
            out.push('\n');
        }
        out
    }

    /// The identity: CRC-64/XZ of [`Self::canonical`].
    pub fn identity(&self) -> u64 {
        CRC64.checksum(self.canonical().as_bytes())
    }
}

/// The CRC-64 of scenario identities.
const CRC64: crc::Crc<u64> = crc::Crc::<u64>::new(&crc::CRC_64_XZ);

/// The keys of a scenario that name its documents.
pub const DOCUMENTS: [&str; 3] = ["site", "consist", "detector"];

fn value_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// `value` with its tables' keys sorted, whatever the map's own order.
pub fn canonical_value(out: &mut String, value: &toml::Value) {
    match value {
        toml::Value::Table(t) => {
            let mut keys: Vec<&String> = t.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                let _ = write!(out, "{k:?}:");
                canonical_value(out, &t[k]);
            }
            out.push('}');
        }
        toml::Value::Array(a) => {
            out.push('[');
            for (i, v) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical_value(out, v);
            }
            out.push(']');
        }
        toml::Value::Float(f) => {
            let _ = write!(out, "{f:?}");
        }
        toml::Value::Integer(i) => {
            let _ = write!(out, "{i}");
        }
        toml::Value::String(s) => {
            let _ = write!(out, "{s:?}");
        }
        other => {
            let _ = write!(out, "{other}");
        }
    }
}

/// Where a scenario's documents are found.
pub trait Files {
    /// The document at `path` (as a scenario or sweep file writes it).
    fn read(&self, path: &str) -> Result<Source, String>;
}

/// Files on disk relative to a folder (the scenario file's); a built-in
/// document by the name it is given (`sites/cp-mountain-sub.toml (built
/// in)`).
pub struct OnDisk(pub PathBuf);

impl Files for OnDisk {
    fn read(&self, path: &str) -> Result<Source, String> {
        if let Some(source) = built_in(path) {
            return Ok(source);
        }
        Source::read(&self.0.join(path)).map_err(|e| match e {
            FileError::Read { file, source } => format!("cannot read {file}: {source}"),
            e => e.to_string(),
        })
    }
}

/// The built-in files by their folder and file name, wherever a path puts
/// them (`../sites/cp-mountain-sub.toml`): what a built-in sweep names.
pub struct BuiltIn;

impl Files for BuiltIn {
    fn read(&self, path: &str) -> Result<Source, String> {
        let path = Path::new(path);
        let name = |p: Option<&Path>| {
            p.and_then(|p| p.file_name())
                .map_or(String::new(), |f| f.to_string_lossy().into_owned())
        };
        let (folder, file) = (name(path.parent()), name(Some(path)));
        built_in(&format!("{folder}/{file}{BUILT_IN}"))
            .ok_or_else(|| format!("{}: not a built-in file", path.display()))
    }
}

/// The built-in document a name gives, if it is one.
fn built_in(name: &str) -> Option<Source> {
    let (folder, file) = name.strip_suffix(BUILT_IN)?.split_once('/')?;
    match folder {
        "sites" => presets::builtin_site_text(file).map(|t| Source::built_in("sites", (file, t))),
        "consists" => Source::built_in_consist(file),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_main_job_and_valid() {
        let s = Scenario::default();
        assert_eq!(s.speed_km_h, defaults::SPEED_KM_H);
        assert!(s.site.name.contains("cp-mountain-sub.toml"));
        s.validate().expect("the default scenario is valid");
    }

    #[test]
    fn a_bad_key_is_named_in_file_and_flag_terms() {
        let e = Scenario::default().with_speed_km_h(-5.0).validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "key `speed_km_h` = -5: must be from 1 to 2000 (the thesis runs to 1440 km/h)"
        );
        assert_eq!(
            e.in_flags(),
            "--speed-km-h -5: must be from 1 to 2000 (the thesis runs to 1440 km/h)"
        );
        let e = Scenario::default().with_speed_km_h(1e300).validate().unwrap_err();
        assert!(e.to_string().contains("from 1 to 2000"), "{e}");
        let e = Scenario::default()
            .with_rail_defect("dip:1")
            .validate()
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("key `rail_defects`: --rail-defect dip:1:"),
            "{e}"
        );
        let e = Scenario::default()
            .with_contact("rigid", 20)
            .validate()
            .unwrap_err();
        assert!(
            e.in_flags().starts_with("--contact rigid: must be one of"),
            "{}",
            e.in_flags()
        );
    }

    #[test]
    fn the_toml_form_round_trips() {
        let s = Scenario::default()
            .with_speed_km_h(100.0)
            .with_dt_s(5e-5)
            .with_approach_ties(Approach::Rigid)
            .with_length(RunLength::Duration(0.25))
            .with_rail_defect("dip:1:150:2")
            .with_contact("hertz", 20);
        let text = s.to_toml();
        let back = Scenario::from_toml(&text, "s.toml", &OnDisk(PathBuf::from("."))).unwrap();
        assert_eq!(back, s, "{text}");
        assert_eq!(back.identity(), s.identity());
    }

    #[test]
    fn keys_a_sweep_never_set_leave_the_identity_alone() {
        let s = Scenario::default();
        let canonical = s.canonical();
        assert!(canonical.ends_with("distance_m=None\n"), "{canonical}");
        let with = s.clone().with_rails(Rails::Coupled);
        assert_ne!(with.identity(), s.identity());
    }

    #[test]
    fn segments_are_whole_auto_or_a_count_and_part_of_the_identity() {
        let mut s = Scenario::default();
        assert_eq!(s.segments, Segments::Auto);
        s.set("segments", &toml::Value::Integer(4)).unwrap();
        assert_eq!(s.segments, Segments::Groups(4));
        assert_ne!(s.identity(), Scenario::default().identity());
        s.set("segments", &toml::Value::String("whole".into())).unwrap();
        assert_eq!(s.segments, Segments::Whole);
        let text = s.to_toml();
        let back = Scenario::from_toml(&text, "s.toml", &OnDisk(PathBuf::from("."))).unwrap();
        assert_eq!(back.segments, Segments::Whole, "{text}");
        for bad in [toml::Value::Integer(0), toml::Value::String("some".into())] {
            let e = s.set("segments", &bad).unwrap_err().to_string();
            assert!(e.contains("key `segments`") && e.contains(Segments::RULE), "{e}");
        }
    }

    #[test]
    fn the_cut_is_two_keys_checked_and_part_of_the_identity_when_set() {
        let mut s = Scenario::default();
        let plain = s.identity();
        let cut = Cut::default();
        s.set("guard_trucks", &toml::Value::Integer(cut.guard_trucks as i64))
            .unwrap();
        s.set("run_in_m", &toml::Value::Float(cut.run_in_m)).unwrap();
        assert_eq!(s.identity(), plain, "the defaults leave the identity as it was");
        s.set("guard_trucks", &toml::Value::Integer(0)).unwrap();
        s.set("run_in_m", &toml::Value::Integer(25)).unwrap();
        assert_eq!(
            s.cut,
            Cut {
                guard_trucks: 0,
                run_in_m: 25.0
            }
        );
        assert_ne!(s.identity(), plain);
        let text = s.to_toml();
        let back = Scenario::from_toml(&text, "s.toml", &OnDisk(PathBuf::from("."))).unwrap();
        assert_eq!(back.cut, s.cut, "{text}");
        for bad in [toml::Value::Integer(-1), toml::Value::Float(1.5)] {
            let e = s.set("guard_trucks", &bad).unwrap_err().to_string();
            assert!(
                e.contains("key `guard_trucks`") && e.contains("integer >= 0"),
                "{e}"
            );
        }
        s.set("guard_trucks", &toml::Value::Integer(17)).unwrap();
        let e = s.validate().unwrap_err().in_flags();
        assert_eq!(e, "--guard-trucks 17: must be from 0 to 16");
        s.set("guard_trucks", &toml::Value::Integer(2)).unwrap();
        for bad in [-1.0, f64::NAN, 1001.0] {
            s.cut.run_in_m = bad;
            let e = s.validate().unwrap_err().to_string();
            assert!(
                e.contains("key `run_in_m`") && e.contains("from 0 to 1000 m"),
                "{e}"
            );
        }
    }

    #[test]
    fn the_tie_model_is_a_key_of_its_own() {
        let mut s = Scenario::default();
        s.set("tie_model", &toml::Value::String("full".into())).unwrap();
        assert_eq!(s.tie_model, Some(TieModel::Full));
        assert_ne!(s.identity(), Scenario::default().identity());
        let e = s
            .set("tie_model", &toml::Value::String("half".into()))
            .unwrap_err();
        assert!(
            e.in_flags()
                .contains(r#"--tie-model "half": must be one of ["reduced", "full"]"#),
            "{}",
            e.in_flags()
        );
        let parsed = s.parse().unwrap();
        assert_eq!(parsed.line.site.tie_model, TieModel::Full);
    }

    #[test]
    fn a_misspelt_key_is_refused_with_the_keys() {
        let e = Scenario::from_toml("sped_km_h = 3.0", "s.toml", &OnDisk(PathBuf::from("."))).unwrap_err();
        assert!(
            e.to_string()
                .contains("`sped_km_h`: is not a key; the keys are site, consist"),
            "{e}"
        );
    }
}
