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
