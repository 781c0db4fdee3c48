//! Single-point wheel/rail contact laws (Dong 1994, section 1.2.2).
//!
//! The overlap `delta = u_r(x) - u_w - f` (eq 2.40: rail displacement under
//! the wheel, less the wheel displacement, less the combined irregularity
//! `f`; positive when the surfaces press together) gives the contact force:
//! - nonlinear Hertz, eq 1.1: `P = C_H delta^1.5`;
//! - linearised Hertz about the static load `P_0`, eq 1.2:
//!   `P = P_0 + K_H (delta - delta_0)`, `K_H = 1.5 C_H delta_0^0.5`,
//!   `delta_0 = (P_0 / C_H)^(2/3)`;
//!
//! both with loss of contact (`P = 0`) when the overlap would make it negative.
//!
//! [`ContactModel`] adds the models that look along the contact patch, on
//! springs sampled at offsets `s` ahead of the point below the axle, each
//! with the gap `g(s) = R - sqrt(R^2 - s^2) + f(s)` between the undeformed
//! wheel and rail (the tread circle plus the irregularities there):
//! - Tunna's maximum-overlap model (section 1.2.2): Hertz on the largest
//!   overlap along the patch, acting where it occurs;
//! - the adaptive multi-point model (section 2.5, eqs 2.37-2.42): `m` equal
//!   springs `k_e` over the static contact length `L_c` (the chord of the
//!   tread circle of height `(P_0/C_H)^(2/3)`, eq 2.37), spaced
//!   `L_c/(m-1)` (eq 2.38), `k_e = P_0 / sum(du_i)` (eq 2.39), continued at
//!   the same spacing over a window wide enough for defects; each spring
//!   carries `k_e delta_i` while compressed (eq 2.41) and the total is
//!   eq 2.42. Each spring's geometric longitudinal force is
//!   `P_i tan(alpha_i)` (eq 2.43), `alpha_i` the slope of the gap there.

/// A contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    Hertz { constant: f64 },
    LinearHertz { constant: f64, static_load: f64 },
}

impl ContactLaw {
    /// Contact force and its derivative with respect to the overlap.
    pub fn force(&self, overlap: f64) -> (f64, f64) {
        match *self {
            ContactLaw::Hertz { constant } => {
                if overlap <= 0.0 {
                    (0.0, 0.0)
                } else {
                    let root = overlap.sqrt();
                    (constant * overlap * root, 1.5 * constant * root)
                }
            }
            ContactLaw::LinearHertz {
                constant,
                static_load,
            } => {
                let d0 = static_overlap(constant, static_load);
                let k = 1.5 * constant * d0.sqrt();
                let p = static_load + k * (overlap - d0);
                if p <= 0.0 { (0.0, 0.0) } else { (p, k) }
            }
        }
    }

    /// The overlap that carries `load` (the inverse of [`Self::force`]).
    pub fn overlap_for(&self, load: f64) -> f64 {
        match *self {
            ContactLaw::Hertz { constant } => static_overlap(constant, load),
            ContactLaw::LinearHertz {
                constant,
                static_load,
            } => {
                let d0 = static_overlap(constant, static_load);
                d0 + (load - static_load) / (1.5 * constant * d0.sqrt())
            }
        }
    }
}

/// Hertz overlap under a static load, eq 2.37: `(P / C_H)^(2/3)`.
pub fn static_overlap(constant: f64, load: f64) -> f64 {
    (load.max(0.0) / constant).powf(2.0 / 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Overlaps of a rigid perfect wheel pressed `d` into a flat rail.
    fn pressed(patch: &ContactPatch, d: f64, r: f64) -> Vec<f64> {
        patch.offsets.iter().map(|&s| d - circle_rise(s, r)).collect()
    }

    #[test]
    fn adaptive_model_reproduces_fig_2_8() {
        // 82 kN, 20 springs, R = 0.5 m, C_H = 1e11 (Table 4.1): the thesis
        // gives L_c = 18.8 mm and k_e = 70.4 kN/mm. With eq 2.38's spacing
        // L_c/(m-1), two of the 20 springs sit at the patch ends and carry
        // nothing, sum(du_i) = 12.63 du and k_e = 74.1 kN/mm; the thesis's
        // 70.4 matches sum(du_i) = 13.3 du = (2/3) m du, the patch's mean
        // deformation times m, as if every spring stood for an equal share
        // of the patch. Either way eq 2.39 makes the springs carry P_0 at
        // the static overlap, and the law follows Hertz (next test).
        let patch = ContactModel::Adaptive {
            constant: 1e11,
            springs: 20,
        }
        .patch(0.5, 82e3);
        assert!(
            (patch.contact_length - 18.8e-3).abs() < 0.1e-3,
            "{}",
            patch.contact_length
        );
        let du = static_overlap(1e11, 82e3);
        let (lc, spacing) = (patch.contact_length, patch.contact_length / 19.0);
        let sum: f64 = (0..20)
            .map(|j| (du - circle_rise(-lc / 2.0 + j as f64 * spacing, 0.5)).max(0.0))
            .sum();
        assert!((patch.spring_stiffness - 82e3 / sum).abs() < 1e-6 * patch.spring_stiffness);
        assert!(
            (patch.spring_stiffness - 74.1e6).abs() < 0.005 * 74.1e6,
            "{}",
            patch.spring_stiffness
        );
        assert!((patch.spring_stiffness - 70.4e6).abs() < 0.06 * 70.4e6);
    }

    #[test]
    fn adaptive_model_follows_hertz_from_0_2_to_3_times_the_static_load() {
        let (c, r, p0) = (1e11, 0.5, 82e3);
        let patch = ContactModel::Adaptive {
            constant: c,
            springs: 20,
        }
        .patch(r, p0);
        for factor in [0.2, 0.5, 1.0, 2.0, 3.0] {
            let d = static_overlap(c, factor * p0);
            let p = patch.forces(&pressed(&patch, d, r)).force;
            let e = (p - factor * p0) / (factor * p0);
            assert!(e.abs() < 0.02, "{factor} x P0: {p} ({e:+.4})");
        }
    }

    #[test]
    fn tunna_equals_hertz_on_a_perfect_wheel_and_symmetric_patches_push_no_way() {
        let (c, r, p0) = (1e11, 0.4572, 85e3);
        let d = static_overlap(c, p0);
        let tunna = ContactModel::Tunna { constant: c }.patch(r, p0);
        let f = tunna.forces(&pressed(&tunna, d, r));
        assert!((f.force - p0).abs() < 1e-6 * p0 && f.moment.abs() < 1e-9);
        let adaptive = ContactModel::Adaptive {
            constant: c,
            springs: 20,
        }
        .patch(r, p0);
        let delta = pressed(&adaptive, d, r);
        let tread: Vec<f64> = adaptive.offsets.iter().map(|&s| circle_rise(s, r)).collect();
        assert!(adaptive.longitudinal_force(&delta, &tread).abs() < 1e-6 * p0);
        // contact shifted ahead by 5 mm (the wheel climbing): resisting, P s / R
        let shifted: Vec<f64> = adaptive
            .offsets
            .iter()
            .map(|&s| d - circle_rise(s - 0.005, r))
            .collect();
        let f = adaptive.forces(&shifted);
        let fx = adaptive.longitudinal_force(&shifted, &tread);
        assert!(
            (fx - f.force * 0.005 / r).abs() < 0.02 * fx,
            "{fx} vs {}",
            f.force * 0.005 / r
        );
    }

    #[test]
    fn linearised_law_is_tangent_to_hertz_at_the_static_load() {
        let (c, p0) = (1e11, 82e3);
        let hertz = ContactLaw::Hertz { constant: c };
        let lin = ContactLaw::LinearHertz {
            constant: c,
            static_load: p0,
        };
        let d0 = hertz.overlap_for(p0);
        let (ph, kh) = hertz.force(d0);
        let (pl, kl) = lin.force(d0);
        assert!((ph - p0).abs() < 1e-6 * p0 && (pl - p0).abs() < 1e-6 * p0);
        assert!((kh - kl).abs() < 1e-9 * kh);
        // eq 1.2 for the BR wheel: K_H = 1.5 C_H d0^0.5
        assert!((kl - 1.5 * c * d0.sqrt()).abs() < 1.0);
        assert_eq!(hertz.force(-1e-6), (0.0, 0.0));
        assert!((lin.overlap_for(2.0 * p0) - d0 - p0 / kl).abs() < 1e-15);
    }
}

/// A wheel/rail contact model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactModel {
    /// A single-point law at the point below the axle.
    Point(ContactLaw),
    /// Tunna's maximum overlap, Hertz constant `C_H`.
    Tunna { constant: f64 },
    /// The adaptive multi-point model with `springs` springs over the static
    /// contact length (20 in Fig 2.8).
    Adaptive { constant: f64, springs: usize },
}

/// The adaptive model's springs extend this far either side of the point
/// below the axle (m): beyond a 100 mm flat's half-length and the largest
/// contact patch under impact.
pub const ADAPTIVE_WINDOW_HALF_WIDTH: f64 = 0.06;

/// Sample offsets and spring data of one wheel's contact.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactPatch {
    pub model: ContactModel,
    /// Offsets `s` ahead of the point below the axle (m).
    pub offsets: Vec<f64>,
    /// Adaptive model: stiffness of each element spring (N/m).
    pub spring_stiffness: f64,
    /// Adaptive model: static contact length (m).
    pub contact_length: f64,
}

/// Rise of the tread circle of radius `r` at `s` from its lowest point.
pub fn circle_rise(s: f64, r: f64) -> f64 {
    let s = s.min(r);
    r - (r * r - s * s).sqrt()
}

impl ContactModel {
    /// The model and its settings in words: `adaptive, 20 springs, C_H
    /// 1.15e11 N/m^1.5`.
    pub fn describe(&self) -> String {
        let c = self.hertz_constant();
        match *self {
            ContactModel::Point(ContactLaw::Hertz { .. }) => format!("hertz, C_H {c:e} N/m^1.5"),
            ContactModel::Point(ContactLaw::LinearHertz { .. }) => format!("linear hertz, C_H {c:e} N/m^1.5"),
            ContactModel::Tunna { .. } => format!("tunna, C_H {c:e} N/m^1.5"),
            ContactModel::Adaptive { springs, .. } => {
                format!("adaptive, {springs} springs, C_H {c:e} N/m^1.5")
            }
        }
    }

    /// The Hertz constant of the model.
    pub fn hertz_constant(&self) -> f64 {
        match *self {
            ContactModel::Point(ContactLaw::Hertz { constant })
            | ContactModel::Point(ContactLaw::LinearHertz { constant, .. })
            | ContactModel::Tunna { constant }
            | ContactModel::Adaptive { constant, .. } => constant,
        }
    }

    /// The patch for a wheel of radius `r` carrying `static_load`.
    pub fn patch(&self, radius: f64, static_load: f64) -> ContactPatch {
        let du = static_overlap(self.hertz_constant(), static_load);
        let contact_length = 2.0 * (2.0 * radius * du - du * du).max(0.0).sqrt();
        match *self {
            ContactModel::Point(_) => ContactPatch {
                model: *self,
                offsets: vec![0.0],
                spring_stiffness: 0.0,
                contact_length,
            },
            ContactModel::Tunna { .. } | ContactModel::Adaptive { .. } => {
                let m = match *self {
                    ContactModel::Adaptive { springs, .. } => springs.max(2),
                    _ => 20,
                };
                let spacing = contact_length / (m - 1) as f64; // eq 2.38
                let n = (ADAPTIVE_WINDOW_HALF_WIDTH / spacing).ceil() as i64;
                // adaptive: springs symmetric about the centre, two of them at
                // the patch's ends +-L_c/2; Tunna: a sample below the axle
                let adaptive = matches!(self, ContactModel::Adaptive { .. });
                let shift = if adaptive && m % 2 == 0 { 0.5 } else { 0.0 };
                let offsets: Vec<f64> = (-n..=n).map(|j| (j as f64 + shift) * spacing).collect();
                let deformation: f64 = offsets
                    .iter()
                    .map(|&s| (du - circle_rise(s, radius)).max(0.0))
                    .sum();
                ContactPatch {
                    model: *self,
                    offsets,
                    spring_stiffness: static_load / deformation, // eq 2.39
                    contact_length,
                }
            }
        }
    }
}

/// Forces of a patch for the overlaps `delta[i]` at its offsets.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PatchForces {
    /// Total vertical force (N), eq 2.42.
    pub force: f64,
    /// First moment `sum P_i s_i` about the point below the axle (N m).
    pub moment: f64,
    /// Derivatives of force and moment with respect to a uniform change of
    /// overlap (`d/dc`) and a change `s_i e` (`d/de`).
    pub dforce: (f64, f64),
    pub dmoment: (f64, f64),
}

impl ContactPatch {
    /// Forces for the overlaps `delta` (one per offset).
    pub fn forces(&self, delta: &[f64]) -> PatchForces {
        match self.model {
            ContactModel::Point(law) => {
                let (p, k) = law.force(delta[0]);
                PatchForces {
                    force: p,
                    dforce: (k, 0.0),
                    ..Default::default()
                }
            }
            ContactModel::Tunna { constant } => {
                let (i, d) = delta
                    .iter()
                    .copied()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("a patch has offsets");
                let (p, k) = ContactLaw::Hertz { constant }.force(d);
                let s = self.offsets[i];
                PatchForces {
                    force: p,
                    moment: p * s,
                    dforce: (k, k * s),
                    dmoment: (k * s, k * s * s),
                }
            }
            ContactModel::Adaptive { .. } => {
                let k = self.spring_stiffness;
                let mut f = PatchForces::default();
                for (&d, &s) in delta.iter().zip(&self.offsets) {
                    if d > 0.0 {
                        f.force += k * d;
                        f.moment += k * d * s;
                        f.dforce.0 += k;
                        f.dforce.1 += k * s;
                        f.dmoment.0 += k * s;
                        f.dmoment.1 += k * s * s;
                    }
                }
                f
            }
        }
    }

    /// Geometric longitudinal force (eq 2.43), positive when it resists
    /// forward motion: `sum P_i tan(alpha_i)`, `tan(alpha_i)` the slope of the
    /// tread surface `tread` (height above the point below the axle) at each
    /// loaded sample, which in contact is the rail surface's slope too; for
    /// overlaps `delta` at the offsets.
    pub fn longitudinal_force(&self, delta: &[f64], tread: &[f64]) -> f64 {
        let gap = tread;
        let n = self.offsets.len();
        if n < 2 {
            return 0.0;
        }
        let slope = |i: usize| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (gap[b] - gap[a]) / (self.offsets[b] - self.offsets[a])
        };
        match self.model {
            ContactModel::Point(_) => 0.0,
            ContactModel::Tunna { .. } => {
                let f = self.forces(delta);
                let i = self
                    .offsets
                    .iter()
                    .position(|&s| f.force > 0.0 && (s * f.force - f.moment).abs() < 1e-9 * f.force.max(1.0));
                i.map_or(0.0, |i| f.force * slope(i))
            }
            ContactModel::Adaptive { .. } => (0..n)
                .filter(|&i| delta[i] > 0.0)
                .map(|i| self.spring_stiffness * delta[i] * slope(i))
                .sum(),
        }
    }
}
