//! Site files (`sites/*.toml`): parse, validate, and turn into a typed
//! [`TrackSpec`] in SI units.
//!
//! Keys carry their unit as a suffix (`stiffness_n_per_m`). Every rule broken
//! is reported with the file, the full key and the rule, e.g.
//! `sites/x.toml: key `pad.stiffness_n_per_m`: must be > 0 (got -2e8)`.
//! Unknown keys are errors too, so a misspelt key is never silently ignored.
//!
//! ```toml
//! [site]       name, source
//! [rail]       young_pa, shear_pa, shear_coefficient, area_m2, second_moment_m4,
//!              mass_per_length_kg_per_m, theory = "timoshenko" | "euler",
//!              axial_force_n | temperature_above_neutral_k (+ thermal_expansion_per_k)
//! [track]      support = "discrete" | "continuous"
//!              discrete: tie_count + tie_spacing_m, or tie_positions_m = [...];
//!                        elements_per_span, overhang_m
//!              continuous: length_m, element_length_m
//!              boundary_vertical_stiffness_n_per_m, boundary_rotational_stiffness_n_m_per_rad,
//!              end_damping_n_s_per_m2, end_damping_length_m,
//!              approach_ties = "as-site" | "rigid" (the ties a run lays beyond the site:
//!              its end ties repeated, or those with a beam tie as its rigid half tie),
//!              rails = "independent" | "coupled" (each rail on its own half ties, the
//!              thesis's symmetric model, the default; or both rails on whole beam ties,
//!              see `track::Rails`; a continuous foundation has one rail),
//!              tie_model = "reduced" | "full" (a beam tie as its Craig-Bampton
//!              reduction, the default, or as the full beam: `track::TieModel`)
//! [pad]        model = "point" | "distributed", length_m, stiffness_n_per_m, damping_n_s_per_m
//! [tie]        model = "rigid": mass_kg, pitch_inertia_kg_m2
//!              model = "beam": length_m, young_pa, shear_pa, shear_coefficient, density_kg_per_m3,
//!                      theory, elements, rail_seat_from_centre_m, modes_below_hz
//!                      (the reduced tie's cut-off), and either
//!                      area_m2 + second_moment_m4 + width_m + height_m (uniform) or
//!                      [[tie.station]] from_centre_m, height_m, bottom_width_m, top_width_m
//! [ballast]    stiffness_n_per_m, damping_n_s_per_m, bottom_width_m
//! [fastener]   vertical_stiffness_n_per_m, rotational_stiffness_n_m_per_rad   (optional)
//! [foundation] stiffness_n_per_m2, damping_n_s_per_m2, added_mass_kg_per_m   (continuous)
//! [[tie_override]] tie (0-based index), last_tie (to apply it to a range), pad_length_m,
//!              pad_stiffness_n_per_m, pad_damping_n_s_per_m,
//!              ballast_stiffness_n_per_m, ballast_damping_n_s_per_m, height_offset_m
//! ```
//!
//! The detector's instruments (`[instrumentation]`, `[[bar]]`,
//! `[[circuit]]`, `[[accelerometer]]`, `[[foot_gauge]]`, `[chain]`) are
//! documented in [`instruments`].

mod instruments;

pub use instruments::{DEFAULT_SAMPLE_RATE_HZ, INSTRUMENTED_ELEMENTS_PER_SPAN};

use crate::instrument::Instrumentation;
use crate::model::beam::{BeamTheory, Section};
use crate::model::tie::{Profile, Station, TieBeam, TieSpan};
use crate::model::track::{
    Approach, Ballast, Boundary, Fastener, Line, Pad, PadModel, RailSpec, Rails, Support, TieBody, TieModel,
    TieSupport, TrackSpec,
};
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;

/// Thermal expansion of rail steel (1/K), the usual value for carbon rail
/// steel (AREMA Manual for Railway Engineering, ch. 4; 11.5e-6 /K).
pub const RAIL_THERMAL_EXPANSION_PER_K: f64 = 11.5e-6;

/// Errors of site files.
pub type SiteError = FileError;

use crate::scenario::file::{FileError, Rule, Validator, location};
use crate::scenario::{Source, defaults};

/// A validated site.
#[derive(Clone, Debug, PartialEq)]
pub struct Site {
    pub name: String,
    pub source: String,
    pub track: TrackSpec,
    /// The detector's sensors and measurement chain (none on a site
    /// without instrumentation).
    pub instruments: Instrumentation,
    /// The model of the ties a run lays beyond the site's ends.
    pub approach: Approach,
}

impl Site {
    /// The line a train runs on: this site's track with its approaches, or
    /// `None` for a continuously supported track.
    pub fn line(&self) -> Option<Line> {
        Line::new(self.track.clone()).map(|l| l.with_approach(self.approach))
    }

    /// Read and validate a site file.
    pub fn load(path: &Path) -> Result<Self, SiteError> {
        let source = Source::read(path)?;
        Self::parse(&source.text, &source.name)
    }

    /// Parse and validate site TOML; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, SiteError> {
        let raw: SiteFile = toml::from_str(text).map_err(|e| SiteError::Syntax {
            file: file.to_string(),
            message: e.message().to_string() + &location(text, e.span()),
        })?;
        let v = Validator { file };
        v.site(raw)
    }
}

/// A length rounded to the nanometre, for messages (0.6, not 0.5999999999999996).
fn round_nm(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SiteFile {
    site: Option<MetaFile>,
    rail: Option<RailFile>,
    track: Option<TrackFile>,
    pad: Option<PadFile>,
    tie: Option<TieFile>,
    ballast: Option<BallastFile>,
    fastener: Option<FastenerFile>,
    foundation: Option<FoundationFile>,
    #[serde(default)]
    tie_override: Vec<OverrideFile>,
    instrumentation: Option<instruments::InstrumentationFile>,
    #[serde(default)]
    bar: Vec<instruments::BarFile>,
    #[serde(default)]
    circuit: Vec<instruments::CircuitFile>,
    #[serde(default)]
    accelerometer: Vec<instruments::PointSensorFile>,
    #[serde(default)]
    foot_gauge: Vec<instruments::PointSensorFile>,
    chain: Option<instruments::ChainFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MetaFile {
    name: Option<String>,
    source: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RailFile {
    young_pa: Option<f64>,
    shear_pa: Option<f64>,
    shear_coefficient: Option<f64>,
    area_m2: Option<f64>,
    second_moment_m4: Option<f64>,
    mass_per_length_kg_per_m: Option<f64>,
    theory: Option<String>,
    axial_force_n: Option<f64>,
    temperature_above_neutral_k: Option<f64>,
    thermal_expansion_per_k: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrackFile {
    support: Option<String>,
    tie_count: Option<i64>,
    tie_spacing_m: Option<f64>,
    tie_positions_m: Option<Vec<f64>>,
    elements_per_span: Option<i64>,
    overhang_m: Option<f64>,
    length_m: Option<f64>,
    element_length_m: Option<f64>,
    boundary_vertical_stiffness_n_per_m: Option<f64>,
    boundary_rotational_stiffness_n_m_per_rad: Option<f64>,
    end_damping_n_s_per_m2: Option<f64>,
    end_damping_length_m: Option<f64>,
    approach_ties: Option<String>,
    rails: Option<String>,
    tie_model: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PadFile {
    model: Option<String>,
    length_m: Option<f64>,
    stiffness_n_per_m: Option<f64>,
    damping_n_s_per_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TieFile {
    model: Option<String>,
    mass_kg: Option<f64>,
    pitch_inertia_kg_m2: Option<f64>,
    length_m: Option<f64>,
    young_pa: Option<f64>,
    shear_pa: Option<f64>,
    shear_coefficient: Option<f64>,
    density_kg_per_m3: Option<f64>,
    theory: Option<String>,
    elements: Option<i64>,
    rail_seat_from_centre_m: Option<f64>,
    modes_below_hz: Option<f64>,
    area_m2: Option<f64>,
    second_moment_m4: Option<f64>,
    width_m: Option<f64>,
    height_m: Option<f64>,
    #[serde(default)]
    station: Vec<StationFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StationFile {
    from_centre_m: Option<f64>,
    height_m: Option<f64>,
    bottom_width_m: Option<f64>,
    top_width_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BallastFile {
    stiffness_n_per_m: Option<f64>,
    damping_n_s_per_m: Option<f64>,
    bottom_width_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FastenerFile {
    vertical_stiffness_n_per_m: Option<f64>,
    rotational_stiffness_n_m_per_rad: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FoundationFile {
    stiffness_n_per_m2: Option<f64>,
    damping_n_s_per_m2: Option<f64>,
    added_mass_kg_per_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OverrideFile {
    tie: Option<i64>,
    last_tie: Option<i64>,
    pad_length_m: Option<f64>,
    pad_stiffness_n_per_m: Option<f64>,
    pad_damping_n_s_per_m: Option<f64>,
    ballast_stiffness_n_per_m: Option<f64>,
    ballast_damping_n_s_per_m: Option<f64>,
    height_offset_m: Option<f64>,
}

type Result<T, E = SiteError> = std::result::Result<T, E>;

impl Validator<'_> {
    fn theory(&self, key: &str, v: Option<&str>) -> Result<BeamTheory> {
        Ok(
            match self.choice(key, v, Some("timoshenko"), &["timoshenko", "euler"])? {
                "euler" => BeamTheory::Euler,
                _ => BeamTheory::Timoshenko,
            },
        )
    }

    fn site(&self, raw: SiteFile) -> Result<Site> {
        let meta = self.required("site", raw.site)?;
        let name = self.required("site.name", meta.name)?;
        let source = meta.source.unwrap_or_default();
        let rail = self.rail(self.required("rail", raw.rail)?)?;
        let track = self.required("track", raw.track)?;
        let boundary = self.boundary(&track)?;
        let parts = instruments::Parts {
            instrumentation: raw.instrumentation,
            bars: raw.bar,
            circuits: raw.circuit,
            accelerometers: raw.accelerometer,
            foot_gauges: raw.foot_gauge,
            chain: raw.chain,
        };
        let (support, instruments) = match self.choice(
            "track.support",
            track.support.as_deref(),
            None,
            &["discrete", "continuous"],
        )? {
            "continuous" => {
                if !(parts.bars.is_empty()
                    && parts.circuits.is_empty()
                    && parts.accelerometers.is_empty()
                    && parts.foot_gauges.is_empty())
                {
                    return Err(self.invalid(
                        "track.support",
                        "sensors are placed in the cribs of discrete ties; this track is continuous",
                    ));
                }
                let support = self.continuous(&track, self.required("foundation", raw.foundation)?)?;
                let mut no_ties = [];
                (support, self.instruments(parts, &mut no_ties)?)
            }
            _ => {
                let discrete = DiscreteParts {
                    pad: self.required("pad", raw.pad)?,
                    tie: self.required("tie", raw.tie)?,
                    ballast: self.required("ballast", raw.ballast)?,
                    fastener: raw.fastener,
                    overrides: raw.tie_override,
                };
                let mut support = self.discrete(&track, discrete)?;
                let Support::Discrete { ties, .. } = &mut support else {
                    unreachable!("discrete parts make a discrete support")
                };
                let instruments = self.instruments(parts, ties)?;
                (support, instruments)
            }
        };
        let approach = Approach::from_name(self.choice(
            "track.approach_ties",
            track.approach_ties.as_deref(),
            Some("as-site"),
            &Approach::NAMES,
        )?)
        .expect("choice returns one of the names");
        let rails = Rails::from_name(self.choice(
            "track.rails",
            track.rails.as_deref(),
            Some("independent"),
            &Rails::NAMES,
        )?)
        .expect("choice returns one of the names");
        let tie_model = TieModel::from_name(self.choice(
            "track.tie_model",
            track.tie_model.as_deref(),
            Some("reduced"),
            &TieModel::NAMES,
        )?)
        .expect("choice returns one of the names");
        if rails == Rails::Coupled && support.ties().is_empty() {
            return Err(self.invalid(
                "track.rails",
                "\"coupled\" needs discrete ties to couple the rails (the track is a continuous foundation)"
                    .to_string(),
            ));
        }
        Ok(Site {
            name,
            source,
            track: TrackSpec {
                rail,
                support,
                boundary,
                rails,
                tie_model,
            },
            instruments,
            approach,
        })
    }

    fn rail(&self, r: RailFile) -> Result<RailSpec> {
        use Rule::*;
        let section = Section {
            young: self.num("rail.young_pa", r.young_pa, Positive)?,
            shear_modulus: self.num("rail.shear_pa", r.shear_pa, Positive)?,
            shear_coefficient: self.num("rail.shear_coefficient", r.shear_coefficient, Positive)?,
            area: self.num("rail.area_m2", r.area_m2, Positive)?,
            second_moment: self.num("rail.second_moment_m4", r.second_moment_m4, Positive)?,
            density: 0.0,
        };
        let mass = self.num(
            "rail.mass_per_length_kg_per_m",
            r.mass_per_length_kg_per_m,
            Positive,
        )?;
        let section = Section {
            density: mass / section.area,
            ..section
        };
        let axial_force = match (r.axial_force_n, r.temperature_above_neutral_k) {
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    "rail.temperature_above_neutral_k",
                    "give either rail.axial_force_n or rail.temperature_above_neutral_k, not both",
                ));
            }
            (Some(n), None) => self.check("rail.axial_force_n", n, Finite)?,
            (None, Some(dt)) => {
                let dt = self.check("rail.temperature_above_neutral_k", dt, Finite)?;
                let a = self.num_or(
                    "rail.thermal_expansion_per_k",
                    r.thermal_expansion_per_k,
                    RAIL_THERMAL_EXPANSION_PER_K,
                    Positive,
                )?;
                RailSpec::thermal_axial_force(&section, a, dt)
            }
            (None, None) => 0.0,
        };
        Ok(RailSpec {
            section,
            theory: self.theory("rail.theory", r.theory.as_deref())?,
            axial_force,
        })
    }

    fn boundary(&self, t: &TrackFile) -> Result<Boundary> {
        use Rule::NonNegative;
        Ok(Boundary {
            vertical_stiffness: self.num_or(
                "track.boundary_vertical_stiffness_n_per_m",
                t.boundary_vertical_stiffness_n_per_m,
                0.0,
                NonNegative,
            )?,
            rotational_stiffness: self.num_or(
                "track.boundary_rotational_stiffness_n_m_per_rad",
                t.boundary_rotational_stiffness_n_m_per_rad,
                0.0,
                NonNegative,
            )?,
            end_damping: self.num_or(
                "track.end_damping_n_s_per_m2",
                t.end_damping_n_s_per_m2,
                0.0,
                NonNegative,
            )?,
            end_damping_length: self.num_or(
                "track.end_damping_length_m",
                t.end_damping_length_m,
                0.0,
                NonNegative,
            )?,
            end_stiffness_damping: 0.0,
        })
    }

    fn continuous(&self, t: &TrackFile, f: FoundationFile) -> Result<Support> {
        use Rule::*;
        let length = self.num("track.length_m", t.length_m, Positive)?;
        let element_length = self.num("track.element_length_m", t.element_length_m, Positive)?;
        if element_length > length {
            return Err(self.invalid(
                "track.element_length_m",
                format!("must not exceed track.length_m = {length} (got {element_length})"),
            ));
        }
        let (elements, most) = (
            length / element_length,
            crate::scenario::defaults::MAX_CONTINUOUS_ELEMENTS,
        );
        if elements > most as f64 {
            return Err(self.invalid(
                "track.element_length_m",
                format!("{elements:.3e} elements over track.length_m, more than the limit of {most}"),
            ));
        }
        Ok(Support::Continuous {
            length,
            element_length,
            stiffness: self.num("foundation.stiffness_n_per_m2", f.stiffness_n_per_m2, Positive)?,
            damping: self.num_or(
                "foundation.damping_n_s_per_m2",
                f.damping_n_s_per_m2,
                0.0,
                NonNegative,
            )?,
            added_mass_per_length: self.num_or(
                "foundation.added_mass_kg_per_m",
                f.added_mass_kg_per_m,
                0.0,
                NonNegative,
            )?,
        })
    }

    fn tie_positions(&self, t: &TrackFile) -> Result<Vec<f64>> {
        if let Some(xs) = &t.tie_positions_m {
            if t.tie_count.is_some() || t.tie_spacing_m.is_some() {
                return Err(self.invalid(
                    "track.tie_positions_m",
                    "give either tie_positions_m or tie_count with tie_spacing_m, not both",
                ));
            }
            if xs.len() < 2 {
                return Err(self.invalid("track.tie_positions_m", "needs at least 2 ties"));
            }
            if xs.len() > defaults::MAX_SITE_TIES {
                return Err(self.invalid(
                    "track.tie_positions_m",
                    format!(
                        "{} ties, more than the limit of {} (scenario::defaults::MAX_SITE_TIES)",
                        xs.len(),
                        defaults::MAX_SITE_TIES
                    ),
                ));
            }
            for (i, w) in xs.windows(2).enumerate() {
                self.check(&format!("track.tie_positions_m[{i}]"), w[0], Rule::Finite)?;
                if !w[1].is_finite() || w[1] <= w[0] {
                    return Err(self.invalid(
                        &format!("track.tie_positions_m[{}]", i + 1),
                        format!(
                            "must be finite and greater than the previous tie ({} m), got {}",
                            w[0], w[1]
                        ),
                    ));
                }
            }
            return Ok(xs.clone());
        }
        let n = self.count("track.tie_count", t.tie_count, None, 2)?;
        if n > defaults::MAX_SITE_TIES {
            return Err(self.invalid(
                "track.tie_count",
                format!(
                    "{n} ties, more than the limit of {}: a site is its instrumented stretch and a few \
                     ties either side, and a run lays the approaches itself (scenario::defaults::MAX_SITE_TIES)",
                    defaults::MAX_SITE_TIES
                ),
            ));
        }
        let s = self.num("track.tie_spacing_m", t.tie_spacing_m, Rule::Positive)?;
        Ok((0..n).map(|i| i as f64 * s).collect())
    }

    fn discrete(&self, t: &TrackFile, parts: DiscreteParts) -> Result<Support> {
        use Rule::*;
        let xs = self.tie_positions(t)?;
        let min_spacing = xs.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
        let pad = self.pad(&parts.pad, min_spacing)?;
        let tie = self.tie(&parts.tie)?;
        let ballast = Ballast {
            stiffness: self.num(
                "ballast.stiffness_n_per_m",
                parts.ballast.stiffness_n_per_m,
                Positive,
            )?,
            damping: self.num_or(
                "ballast.damping_n_s_per_m",
                parts.ballast.damping_n_s_per_m,
                0.0,
                NonNegative,
            )?,
            bottom_width: self.num("ballast.bottom_width_m", parts.ballast.bottom_width_m, Positive)?,
        };
        let fastener = match parts.fastener {
            None => None,
            Some(f) => Some(Fastener {
                vertical_stiffness: self.num(
                    "fastener.vertical_stiffness_n_per_m",
                    f.vertical_stiffness_n_per_m,
                    NonNegative,
                )?,
                rotational_stiffness: self.num_or(
                    "fastener.rotational_stiffness_n_m_per_rad",
                    f.rotational_stiffness_n_m_per_rad,
                    0.0,
                    NonNegative,
                )?,
            }),
        };
        let mut ties: Vec<TieSupport> = xs
            .iter()
            .map(|&x| TieSupport {
                x,
                pad,
                fastener,
                tie: tie.clone(),
                ballast,
                height_offset: 0.0,
                span_elements: None,
            })
            .collect();
        for (i, o) in parts.overrides.iter().enumerate() {
            self.apply_override(&mut ties, i, o)?;
        }
        let elements_per_span = self.elements("track.elements_per_span", t.elements_per_span, Some(4), 1)?;
        let overhang = self.num_or("track.overhang_m", t.overhang_m, min_spacing / 2.0, Positive)?;
        if let PadModel::Distributed { length } = pad.model
            && overhang < length / 2.0
        {
            return Err(self.invalid(
                "track.overhang_m",
                format!(
                    "must be at least half the pad length ({} m), got {overhang}",
                    length / 2.0
                ),
            ));
        }
        Ok(Support::Discrete {
            ties,
            overhang,
            elements_per_span,
        })
    }

    fn pad(&self, p: &PadFile, min_spacing: f64) -> Result<Pad> {
        use Rule::*;
        let model = match self.choice("pad.model", p.model.as_deref(), None, &["point", "distributed"])? {
            "distributed" => {
                let length = self.num("pad.length_m", p.length_m, Positive)?;
                if length >= min_spacing {
                    return Err(self.invalid(
                        "pad.length_m",
                        format!(
                            "must be less than the smallest tie spacing ({} m), got {length}",
                            round_nm(min_spacing)
                        ),
                    ));
                }
                PadModel::Distributed { length }
            }
            _ => {
                if p.length_m.is_some() {
                    return Err(self.invalid("pad.length_m", "applies only to pad.model = \"distributed\""));
                }
                PadModel::Point
            }
        };
        Ok(Pad {
            model,
            stiffness: self.num("pad.stiffness_n_per_m", p.stiffness_n_per_m, Positive)?,
            damping: self.num_or("pad.damping_n_s_per_m", p.damping_n_s_per_m, 0.0, NonNegative)?,
        })
    }

    fn tie(&self, t: &TieFile) -> Result<TieBody> {
        use Rule::*;
        match self.choice("tie.model", t.model.as_deref(), None, &["rigid", "beam"])? {
            "rigid" => Ok(TieBody::Rigid {
                mass: self.num("tie.mass_kg", t.mass_kg, Positive)?,
                pitch_inertia: self.num_or(
                    "tie.pitch_inertia_kg_m2",
                    t.pitch_inertia_kg_m2,
                    0.0,
                    NonNegative,
                )?,
            }),
            _ => Ok(TieBody::Beam(Arc::new(self.tie_beam(t)?))),
        }
    }

    fn tie_beam(&self, t: &TieFile) -> Result<TieBeam> {
        use Rule::*;
        let length = self.num("tie.length_m", t.length_m, Positive)?;
        let seat = self.num("tie.rail_seat_from_centre_m", t.rail_seat_from_centre_m, Positive)?;
        if seat >= length / 2.0 {
            return Err(self.invalid(
                "tie.rail_seat_from_centre_m",
                format!(
                    "must be less than half the tie length ({} m), got {seat}",
                    length / 2.0
                ),
            ));
        }
        let profile = if t.station.is_empty() {
            Profile::Uniform {
                area: self.num("tie.area_m2", t.area_m2, Positive)?,
                second_moment: self.num("tie.second_moment_m4", t.second_moment_m4, Positive)?,
                width: self.num("tie.width_m", t.width_m, Positive)?,
                height: self.num("tie.height_m", t.height_m, Positive)?,
            }
        } else {
            Profile::Trapezoid(self.stations(&t.station, length)?)
        };
        Ok(TieBeam {
            length,
            young: self.num("tie.young_pa", t.young_pa, Positive)?,
            shear_modulus: self.num("tie.shear_pa", t.shear_pa, Positive)?,
            shear_coefficient: self.num("tie.shear_coefficient", t.shear_coefficient, Positive)?,
            density: self.num("tie.density_kg_per_m3", t.density_kg_per_m3, Positive)?,
            theory: self.theory("tie.theory", t.theory.as_deref())?,
            profile,
            rail_seat_from_centre: seat,
            elements: self.elements("tie.elements", t.elements, Some(40), 4)?,
            modes_below_hz: self.num_or(
                "tie.modes_below_hz",
                t.modes_below_hz,
                defaults::TIE_MODES_BELOW_HZ,
                Positive,
            )?,
            reductions: Default::default(),
        })
        .and_then(|tie| self.reducible(tie))
    }

    /// The tie, once both its reductions (half and whole) are built: a tie
    /// that cannot be reduced is refused here rather than when a track is
    /// assembled.
    fn reducible(&self, tie: TieBeam) -> Result<TieBeam> {
        for span in [TieSpan::SymmetricHalf, TieSpan::Whole] {
            if let Err(e) = tie.reduced(span) {
                return Err(self.invalid(
                    "tie",
                    format!("cannot be reduced to its rail seats and modes: {e}"),
                ));
            }
        }
        Ok(tie)
    }

    fn stations(&self, raw: &[StationFile], length: f64) -> Result<Vec<Station>> {
        use Rule::*;
        let mut out: Vec<Station> = Vec::with_capacity(raw.len());
        for (i, s) in raw.iter().enumerate() {
            let key = |k: &str| format!("tie.station[{i}].{k}");
            let st = Station {
                from_centre: self.num(&key("from_centre_m"), s.from_centre_m, NonNegative)?,
                height: self.num(&key("height_m"), s.height_m, Positive)?,
                bottom_width: self.num(&key("bottom_width_m"), s.bottom_width_m, Positive)?,
                top_width: self.num(&key("top_width_m"), s.top_width_m, Positive)?,
            };
            if let Some(prev) = out.last()
                && st.from_centre <= prev.from_centre
            {
                return Err(self.invalid(
                    &key("from_centre_m"),
                    format!(
                        "stations must increase from the centre (previous {} m, got {})",
                        prev.from_centre, st.from_centre
                    ),
                ));
            }
            out.push(st);
        }
        let (first, last) = (out[0].from_centre, out[out.len() - 1].from_centre);
        if first != 0.0 {
            return Err(self.invalid(
                "tie.station[0].from_centre_m",
                format!("the first station must be at the centre, 0 m (got {first})"),
            ));
        }
        if (last - length / 2.0).abs() > 1e-9 {
            return Err(self.invalid(
                &format!("tie.station[{}].from_centre_m", out.len() - 1),
                format!(
                    "the last station must be at the tie end, tie.length_m / 2 = {} m (got {last})",
                    length / 2.0
                ),
            ));
        }
        Ok(out)
    }

    fn apply_override(&self, ties: &mut [TieSupport], i: usize, o: &OverrideFile) -> Result<()> {
        use Rule::*;
        let key = |k: &str| format!("tie_override[{i}].{k}");
        let n = ties.len() as i64;
        let index = |k: &str, v: i64| {
            if (0..n).contains(&v) {
                Ok(v as usize)
            } else {
                Err(self.invalid(
                    &key(k),
                    format!("must be a tie index from 0 to {} (got {v})", n - 1),
                ))
            }
        };
        let first = index("tie", self.required(&key("tie"), o.tie)?)?;
        let last = match o.last_tie {
            None => first,
            Some(v) => index("last_tie", v)?,
        };
        if last < first {
            return Err(self.invalid(
                &key("last_tie"),
                format!("must not be before tie {first} (got {last})"),
            ));
        }
        for t in &mut ties[first..=last] {
            if let Some(v) = o.pad_length_m {
                let v = self.check(&key("pad_length_m"), v, Positive)?;
                let PadModel::Distributed { length } = &mut t.pad.model else {
                    return Err(self.invalid(
                        &key("pad_length_m"),
                        "applies only to pad.model = \"distributed\"",
                    ));
                };
                *length = v;
            }
            if let Some(v) = o.pad_stiffness_n_per_m {
                t.pad.stiffness = self.check(&key("pad_stiffness_n_per_m"), v, NonNegative)?;
            }
            if let Some(v) = o.pad_damping_n_s_per_m {
                t.pad.damping = self.check(&key("pad_damping_n_s_per_m"), v, NonNegative)?;
            }
            if let Some(v) = o.ballast_stiffness_n_per_m {
                t.ballast.stiffness = self.check(&key("ballast_stiffness_n_per_m"), v, Positive)?;
            }
            if let Some(v) = o.ballast_damping_n_s_per_m {
                t.ballast.damping = self.check(&key("ballast_damping_n_s_per_m"), v, NonNegative)?;
            }
            if let Some(v) = o.height_offset_m {
                t.height_offset = self.check(&key("height_offset_m"), v, Finite)?;
            }
        }
        Ok(())
    }
}

struct DiscreteParts {
    pad: PadFile,
    tie: TieFile,
    ballast: BallastFile,
    fastener: Option<FastenerFile>,
    overrides: Vec<OverrideFile>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::train::Side;

    const MINIMAL: &str = r#"
[site]
name = "test"
[rail]
young_pa = 2.07e11
shear_pa = 8.1e10
shear_coefficient = 0.34
area_m2 = 7.17e-3
second_moment_m4 = 2.35e-5
mass_per_length_kg_per_m = 56.0
[track]
support = "discrete"
tie_count = 5
tie_spacing_m = 0.6
[pad]
model = "distributed"
length_m = 0.16
stiffness_n_per_m = 2.8e8
[tie]
model = "rigid"
mass_kg = 143.0
[ballast]
stiffness_n_per_m = 4.66e7
bottom_width_m = 0.3
"#;

    fn error_of(text: &str) -> String {
        Site::parse(text, "t.toml").unwrap_err().to_string()
    }

    #[test]
    fn minimal_site_parses() {
        let s = Site::parse(MINIMAL, "t.toml").unwrap();
        assert_eq!(s.track.support.ties().len(), 5);
        assert!((s.track.rail.section.mass_per_length() - 56.0).abs() < 1e-9);
    }

    #[test]
    fn negative_stiffness_names_the_key_and_rule() {
        let e = error_of(&MINIMAL.replace("stiffness_n_per_m = 2.8e8", "stiffness_n_per_m = -2.8e8"));
        assert_eq!(
            e,
            "t.toml: key `pad.stiffness_n_per_m`: must be a finite number > 0 (got -280000000)"
        );
    }

    #[test]
    fn pad_wider_than_spacing_is_refused() {
        let e = error_of(&MINIMAL.replace("length_m = 0.16", "length_m = 0.65"));
        assert!(
            e.starts_with("t.toml: key `pad.length_m`: must be less than the smallest tie spacing"),
            "{e}"
        );
    }

    #[test]
    fn missing_key_is_named() {
        let e = error_of(&MINIMAL.replace("mass_kg = 143.0", ""));
        assert_eq!(e, "t.toml: key `tie.mass_kg`: missing (required)");
    }

    #[test]
    fn unknown_key_is_refused() {
        let e = error_of(&MINIMAL.replace("mass_kg = 143.0", "mass_kg = 143.0\nmas_kg = 1.0"));
        assert!(e.contains("unknown field `mas_kg`"), "{e}");
    }

    #[test]
    fn override_out_of_range_is_refused() {
        let e = error_of(&format!(
            "{MINIMAL}\n[[tie_override]]\ntie = 9\nheight_offset_m = -0.002\n"
        ));
        assert_eq!(
            e,
            "t.toml: key `tie_override[0].tie`: must be a tie index from 0 to 4 (got 9)"
        );
    }

    #[test]
    fn temperature_gives_compression() {
        let s = Site::parse(
            &MINIMAL.replace(
                "mass_per_length_kg_per_m = 56.0",
                "mass_per_length_kg_per_m = 56.0\ntemperature_above_neutral_k = 30",
            ),
            "t.toml",
        )
        .unwrap();
        let expected = -11.5e-6 * 2.07e11 * 7.17e-3 * 30.0;
        assert!((s.track.rail.axial_force - expected).abs() < 1e-6 * expected.abs());
    }

    #[test]
    fn a_bar_expands_to_named_circuits_in_refined_cribs() {
        let text = format!(
            "{MINIMAL}[[bar]]\nname = \"A\"\nrails = [\"left\"]\nfirst_crib = 1\ncribs = 2\ngauge_from_tie_m = 0.16\n\
             [[accelerometer]]\nname = \"acc\"\nx_m = 0.3\n"
        );
        let s = Site::parse(&text, "t.toml").unwrap();
        let names: Vec<(&str, Side)> = s
            .instruments
            .sensors
            .iter()
            .map(|x| (x.name.as_str(), x.side))
            .collect();
        assert_eq!(
            names,
            [
                ("A1", Side::Left),
                ("A2", Side::Left),
                ("acc", Side::Left),
                ("acc", Side::Right)
            ]
        );
        let crate::instrument::Measurand::ShearDifference { gauges } = s.instruments.sensors[1].measurand
        else {
            panic!("a circuit")
        };
        assert!(
            (gauges[0] - 1.36).abs() < 1e-12 && (gauges[1] - 1.64).abs() < 1e-12,
            "{gauges:?}"
        );
        let refined: Vec<Option<usize>> = s.track.support.ties().iter().map(|t| t.span_elements).collect();
        assert_eq!(refined, [Some(32), Some(32), Some(32), None, None]);
        // no chain keys: every stage off, 10 kHz with the default filter
        let chain = &s.instruments.chain;
        assert_eq!(chain.circuit, crate::instrument::Stages::default());
        assert_eq!(chain.sample_rate, DEFAULT_SAMPLE_RATE_HZ);
    }

    #[test]
    fn an_override_applies_to_a_range_of_ties() {
        let text = format!("{MINIMAL}[[tie_override]]\ntie = 1\nlast_tie = 3\npad_length_m = 0.12\n");
        let s = Site::parse(&text, "t.toml").unwrap();
        let lengths: Vec<f64> = s
            .track
            .support
            .ties()
            .iter()
            .map(|t| match t.pad.model {
                PadModel::Distributed { length } => length,
                PadModel::Point => 0.0,
            })
            .collect();
        assert_eq!(lengths, [0.16, 0.12, 0.12, 0.12, 0.16]);
        let e = error_of(&format!("{MINIMAL}[[tie_override]]\ntie = 3\nlast_tie = 1\n"));
        assert!(
            e.contains("key `tie_override[0].last_tie`: must not be before tie 3"),
            "{e}"
        );
    }
}
