//! Vehicle models (Dong 1994, section 2.2, eqs 2.1-2.3, Fig 2.1).
//!
//! Coordinates are vertical displacements, positive up, and pitch angles,
//! positive nose up. Each model is a small linear system `M q'' + C q' + K q =
//! F + contact forces` with springs and dampers written as couplings
//! `k (w . q)^2 / 2`, its mass matrix diagonal but for a complete wheelset's:
//!
//! - Model I (eq 2.1): a loaded wheel, `M_w u_w'' = -P_0 + P_c`; `P_0` is the
//!   whole static wheel load (the wheel's own weight included).
//! - Model II (eq 2.2): wheel, bogie and body in a column, primary `K_1, C_1`
//!   and secondary `K_2, C_2`, gravity on each mass.
//! - Model III (eq 2.3, with the README's slips corrected): two wheels
//!   `L_a` apart under a bogie (bounce `u_b`, pitch `theta_b`, inertia `J_b`)
//!   on primary springs at `+-L_a/2`, a body share `M_c` on the secondary
//!   suspension, and the pitch stiffness `K_theta` between body and bogie.
//!   The body share is taken from the static wheel load:
//!   `M_c = 2 P_0 / g - 2 M_w - M_b`.
//! - A truck on complete wheelsets ([`Vehicle::truck`]): the two sides of
//!   Model III, each with its bogie side and body share, on two wheelsets
//!   ([`crate::model::wheelset`], reduced to their wheels, journals and
//!   modes) whose journals carry the primary springs; the wheels run on
//!   both rails. Each side's body share is `2 P_0 / g - m_ws - M_b` for
//!   the wheelset mass `m_ws`, and the wheels' static loads are the truck's
//!   reactions on a level track (the axle's lever shifts a side-to-side
//!   imbalance a little between the wheels).

use crate::model::track::GRAVITY;
use crate::model::wheelset::ReducedWheelset;
use crate::numerics::dense;

/// A wheel of a vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleWheel {
    /// Index of its vertical freedom in the vehicle.
    pub dof: usize,
    /// Position along the track ahead of the vehicle's reference point (m).
    pub offset: f64,
    /// Static wheel/rail load (N).
    pub static_load: f64,
    /// Rolling radius (m).
    pub radius: f64,
    /// The rail it runs on, counted from its vehicle's (0, or 1 for the
    /// right wheels of a truck on both rails).
    pub rail: usize,
    /// The primary spring-damper at its journal, for a wheel of a complete
    /// wheelset; `None` where the wheel's own freedom carries the primary
    /// suspension (Models I-III).
    pub bearing: Option<Coupling>,
}

/// A spring-damper `(k, c)` on the relative displacement `w . q` of
/// vehicle freedoms.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    pub weights: Vec<(usize, f64)>,
    pub stiffness: f64,
    pub damping: f64,
}

/// A linear vehicle model.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Dense mass, `n x n` (diagonal but for a complete wheelset's).
    pub mass: Vec<Vec<f64>>,
    /// Dense stiffness and damping, `n x n`.
    pub stiffness: Vec<Vec<f64>>,
    pub damping: Vec<Vec<f64>>,
    /// Constant external forces (gravity, the load of Model I), N.
    pub load: Vec<f64>,
    pub wheels: Vec<VehicleWheel>,
}

/// Errors in vehicle parameters.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum VehicleError {
    #[error("{name} must be a finite number > 0 (got {value})")]
    NotPositive { name: &'static str, value: f64 },
    #[error("{name} must be a finite number >= 0 (got {value})")]
    Negative { name: &'static str, value: f64 },
    #[error(
        "the static wheel load {load} N cannot carry the wheels and bogie ({unsprung} N) with a body share left"
    )]
    LoadTooSmall { load: f64, unsprung: f64 },
    #[error("a load imbalance of {imbalance} N would lift a wheel carrying {load} N on average")]
    Imbalance { imbalance: f64, load: f64 },
    #[error("the truck's suspension leaves a freedom unrestrained with its wheels held")]
    Unrestrained,
    #[error("a lone loaded wheel has no truck to stand on complete wheelsets")]
    NoTruck,
}

fn positive(name: &'static str, value: f64) -> Result<f64, VehicleError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(VehicleError::NotPositive { name, value })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, VehicleError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(VehicleError::Negative { name, value })
    }
}

/// The secondary suspension `(K_2, C_2)` of `p` on `w . q`.
fn couple_secondary(
    k: &mut [Vec<f64>],
    c: &mut [Vec<f64>],
    w: &[f64],
    p: &BogieSide,
) -> Result<(), VehicleError> {
    couple(k, w, positive("secondary stiffness", p.secondary_stiffness)?);
    couple(c, w, non_negative("secondary damping", p.secondary_damping)?);
    Ok(())
}

/// A spring or damper between vehicle freedoms: `value * w w^T`.
fn couple(m: &mut [Vec<f64>], w: &[f64], value: f64) {
    for i in 0..w.len() {
        for j in 0..w.len() {
            m[i][j] += value * w[i] * w[j];
        }
    }
}

/// Parameters of the 5-DOF bogie side (Model III).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BogieSide {
    pub wheel_mass: f64,
    pub bogie_mass: f64,
    pub bogie_pitch_inertia: f64,
    pub primary_stiffness: f64,
    pub primary_damping: f64,
    pub secondary_stiffness: f64,
    pub secondary_damping: f64,
    pub pitch_stiffness: f64,
    pub axle_spacing: f64,
    /// Mean static wheel load (N).
    pub static_load: f64,
    /// Leading less trailing static wheel load (N): an end-to-end imbalance,
    /// carried by a constant pitch moment `imbalance L_a / 2` on the bogie.
    pub load_imbalance: f64,
    pub wheel_radius: f64,
}

impl Vehicle {
    fn zeros(n: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        (vec![vec![0.0; n]; n], vec![vec![0.0; n]; n])
    }

    /// The diagonal mass matrix of `masses`.
    fn diagonal(masses: &[f64]) -> Vec<Vec<f64>> {
        let n = masses.len();
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { masses[i] } else { 0.0 }).collect())
            .collect()
    }

    /// Model I: a wheel of mass `wheel_mass` pressed on the rail by a
    /// constant `static_load` (eq 2.1).
    pub fn loaded_wheel(wheel_mass: f64, static_load: f64, radius: f64) -> Result<Self, VehicleError> {
        let (stiffness, damping) = Self::zeros(1);
        Ok(Self {
            mass: Self::diagonal(&[positive("wheel mass", wheel_mass)?]),
            stiffness,
            damping,
            load: vec![-positive("static wheel load", static_load)?],
            wheels: vec![VehicleWheel {
                dof: 0,
                offset: 0.0,
                static_load,
                radius: positive("wheel radius", radius)?,
                rail: 0,
                bearing: None,
            }],
        })
    }

    /// Model II: wheel, bogie, body (eq 2.2); freedoms `[u_w, u_b, u_c]`.
    #[allow(clippy::too_many_arguments)]
    pub fn wheel_bogie_body(
        wheel_mass: f64,
        bogie_mass: f64,
        body_mass: f64,
        primary: (f64, f64),
        secondary: (f64, f64),
        radius: f64,
    ) -> Result<Self, VehicleError> {
        let masses = [
            positive("wheel mass", wheel_mass)?,
            positive("bogie mass", bogie_mass)?,
            positive("body mass", body_mass)?,
        ];
        let (mut k, mut c) = Self::zeros(3);
        couple(
            &mut k,
            &[1.0, -1.0, 0.0],
            positive("primary stiffness", primary.0)?,
        );
        couple(
            &mut c,
            &[1.0, -1.0, 0.0],
            non_negative("primary damping", primary.1)?,
        );
        couple(
            &mut k,
            &[0.0, 1.0, -1.0],
            positive("secondary stiffness", secondary.0)?,
        );
        couple(
            &mut c,
            &[0.0, 1.0, -1.0],
            non_negative("secondary damping", secondary.1)?,
        );
        Ok(Self {
            mass: Self::diagonal(&masses),
            stiffness: k,
            damping: c,
            load: masses.iter().map(|m| -m * GRAVITY).collect(),
            wheels: vec![VehicleWheel {
                dof: 0,
                offset: 0.0,
                static_load: masses.iter().sum::<f64>() * GRAVITY,
                radius: positive("wheel radius", radius)?,
                rail: 0,
                bearing: None,
            }],
        })
    }

    /// Model III: a bogie side (eq 2.3); freedoms `[u_w1 (leading), u_w2,
    /// u_b, theta_b, u_c]`. The reference point is the bogie centre; the
    /// leading wheel is `L_a/2` ahead of it.
    pub fn bogie_side(p: &BogieSide) -> Result<Self, VehicleError> {
        let m_w = positive("wheel mass", p.wheel_mass)?;
        let m_b = positive("bogie mass", p.bogie_mass)?;
        let j_b = positive("bogie pitch inertia", p.bogie_pitch_inertia)?;
        let half = positive("axle spacing", p.axle_spacing)? / 2.0;
        let load = positive("static wheel load", p.static_load)?;
        let unsprung = (2.0 * m_w + m_b) * GRAVITY;
        let m_c = (2.0 * load - unsprung) / GRAVITY;
        if m_c <= 0.0 {
            return Err(VehicleError::LoadTooSmall {
                load,
                unsprung: unsprung / 2.0,
            });
        }
        let (mut k, mut c) = Self::zeros(5);
        let (k1, c1) = (
            positive("primary stiffness", p.primary_stiffness)?,
            non_negative("primary damping", p.primary_damping)?,
        );
        // leading wheel over u_b + half theta, trailing under u_b - half theta
        for w in [[1.0, 0.0, -1.0, -half, 0.0], [0.0, 1.0, -1.0, half, 0.0]] {
            couple(&mut k, &w, k1);
            couple(&mut c, &w, c1);
        }
        couple_secondary(&mut k, &mut c, &[0.0, 0.0, 1.0, 0.0, -1.0], p)?;
        couple(
            &mut k,
            &[0.0, 0.0, 0.0, 1.0, 0.0],
            non_negative("pitch stiffness", p.pitch_stiffness)?,
        );
        let mass = Self::diagonal(&[m_w, m_w, m_b, j_b, m_c]);
        let radius = positive("wheel radius", p.wheel_radius)?;
        let imbalance = p.load_imbalance;
        if !(imbalance.is_finite() && imbalance.abs() < 2.0 * (load - m_w * GRAVITY)) {
            return Err(VehicleError::Imbalance { imbalance, load });
        }
        let wheel = |dof: usize, offset: f64, static_load: f64| VehicleWheel {
            dof,
            offset,
            static_load,
            radius,
            rail: 0,
            bearing: None,
        };
        // a nose-down moment presses the leading primary spring harder
        let moment = -imbalance * half;
        Ok(Self {
            load: vec![
                -m_w * GRAVITY,
                -m_w * GRAVITY,
                -m_b * GRAVITY,
                moment,
                -m_c * GRAVITY,
            ],
            mass,
            stiffness: k,
            damping: c,
            wheels: vec![
                wheel(0, half, load + imbalance / 2.0),
                wheel(1, -half, load - imbalance / 2.0),
            ],
        })
    }

    /// A truck on complete wheelsets running on both rails (module doc):
    /// `sides` the left and the right bogie side (Model III, each with its
    /// own static wheel load; their wheel masses are the wheelset's),
    /// `wheelset` each axle's. Freedoms: the leading axle's reduced
    /// wheelset, the trailing's, then per side `[u_b, theta_b, u_c]`; wheels
    /// left leading, left trailing, right leading, right trailing.
    pub fn truck(sides: [&BogieSide; 2], wheelset: &ReducedWheelset) -> Result<Self, VehicleError> {
        let r = wheelset.dof();
        let n = 2 * r + 6;
        let (mut k, mut c) = Self::zeros(n);
        let mut mass = vec![vec![0.0; n]; n];
        let mut load = vec![0.0; n];
        for axle in 0..2 {
            let at = axle * r;
            for i in 0..r {
                load[at + i] = wheelset.weight[i];
                for j in 0..r {
                    mass[at + i][at + j] = wheelset.mass[i][j];
                    k[at + i][at + j] = wheelset.stiffness[i][j];
                }
            }
        }
        let mut wheels = Vec::new();
        for (side, p) in sides.iter().enumerate() {
            let m_b = positive("bogie mass", p.bogie_mass)?;
            let j_b = positive("bogie pitch inertia", p.bogie_pitch_inertia)?;
            let half = positive("axle spacing", p.axle_spacing)? / 2.0;
            let static_load = positive("static wheel load", p.static_load)?;
            let unsprung = (wheelset.total_mass + m_b) * GRAVITY;
            let m_c = (2.0 * static_load - unsprung) / GRAVITY;
            if m_c <= 0.0 {
                return Err(VehicleError::LoadTooSmall {
                    load: static_load,
                    unsprung: unsprung / 2.0,
                });
            }
            let (k1, c1) = (
                positive("primary stiffness", p.primary_stiffness)?,
                non_negative("primary damping", p.primary_damping)?,
            );
            let (bounce, pitch, body) = (2 * r + 3 * side, 2 * r + 3 * side + 1, 2 * r + 3 * side + 2);
            let radius = positive("wheel radius", p.wheel_radius)?;
            // leading journal under u_b + half theta, trailing under u_b - half theta
            for (axle, lever) in [(0, -half), (1, half)] {
                let journal = axle * r + wheelset.journals[side];
                let weights = vec![(journal, 1.0), (bounce, -1.0), (pitch, lever)];
                let mut w = vec![0.0; n];
                for &(i, v) in &weights {
                    w[i] = v;
                }
                couple(&mut k, &w, k1);
                couple(&mut c, &w, c1);
                wheels.push(VehicleWheel {
                    dof: axle * r + wheelset.wheels[side],
                    offset: -lever,
                    static_load,
                    radius,
                    rail: side,
                    bearing: Some(Coupling {
                        weights,
                        stiffness: k1,
                        damping: c1,
                    }),
                });
            }
            let mut secondary = vec![0.0; n];
            (secondary[bounce], secondary[body]) = (1.0, -1.0);
            couple_secondary(&mut k, &mut c, &secondary, p)?;
            let mut pitch_spring = vec![0.0; n];
            pitch_spring[pitch] = 1.0;
            couple(
                &mut k,
                &pitch_spring,
                non_negative("pitch stiffness", p.pitch_stiffness)?,
            );
            for (i, m) in [(bounce, m_b), (pitch, j_b), (body, m_c)] {
                mass[i][i] = m;
                if i != pitch {
                    load[i] = -m * GRAVITY;
                }
            }
        }
        let mut truck = Self {
            mass,
            stiffness: k,
            damping: c,
            load,
            wheels,
        };
        for (w, reaction) in truck.level_reactions()?.into_iter().enumerate() {
            truck.wheels[w].static_load = reaction;
        }
        Ok(truck)
    }

    /// The wheels' reactions with every wheel held at the same height and
    /// the rest settled on its springs under the loads (N, up): at a wheel,
    /// `P = (K u)_wheel - F_wheel`.
    fn level_reactions(&self) -> Result<Vec<f64>, VehicleError> {
        let mut u = vec![0.0; self.dof()];
        self.settle_on_held_wheels(&mut u)
            .map_err(|_| VehicleError::Unrestrained)?;
        Ok(self
            .wheels
            .iter()
            .map(|w| {
                let elastic: f64 = (0..self.dof()).map(|j| self.stiffness[w.dof][j] * u[j]).sum();
                elastic - self.load[w.dof]
            })
            .collect())
    }

    /// Settle the freedoms other than the wheels' on their springs under
    /// the loads, the wheels held where `u` has them: `K_rr u_r = F_r -
    /// K_rw u_w`. Singular when the springs leave a freedom unrestrained.
    pub fn settle_on_held_wheels(&self, u: &mut [f64]) -> Result<(), dense::Singular> {
        let wheel: Vec<bool> = (0..self.dof())
            .map(|i| self.wheels.iter().any(|w| w.dof == i))
            .collect();
        let rest: Vec<usize> = (0..self.dof()).filter(|&i| !wheel[i]).collect();
        let n = rest.len();
        if n == 0 {
            return Ok(());
        }
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n];
        for (r, &i) in rest.iter().enumerate() {
            b[r] = self.load[i];
            for j in 0..self.dof() {
                if wheel[j] {
                    b[r] -= self.stiffness[i][j] * u[j];
                }
            }
            for (c, &j) in rest.iter().enumerate() {
                a[r * n + c] = self.stiffness[i][j];
            }
        }
        dense::solve(&mut a, &mut b, n)?;
        for (r, &i) in rest.iter().enumerate() {
            u[i] = b[r];
        }
        Ok(())
    }

    /// Number of freedoms.
    pub fn dof(&self) -> usize {
        self.mass.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cp_bogie() -> BogieSide {
        crate::scenario::presets::cp_bogie(146.8e3) // Table 4.2, loaded car
    }

    #[test]
    fn bogie_side_weighs_twice_its_static_wheel_load() {
        let v = Vehicle::bogie_side(&cp_bogie()).unwrap();
        let weight: f64 = -v.load.iter().sum::<f64>();
        assert!((weight - 2.0 * 146.8e3).abs() < 1e-6);
        assert_eq!(v.wheels[0].offset, 0.89);
        // stiffness matrix of eq 2.3: bogie pitch term La^2 K1 / 2
        assert!((v.stiffness[3][3] - 1.78f64.powi(2) * 788e6 / 2.0).abs() < 1.0);
        assert!((v.stiffness[2][2] - (2.0 * 788e6 + 6.11e6)).abs() < 1e-3);
        assert_eq!(v.stiffness[0][3], -0.89 * 788e6);
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = cp_bogie();
        p.wheel_mass = -1.0;
        assert_eq!(
            Vehicle::bogie_side(&p).unwrap_err().to_string(),
            "wheel mass must be a finite number > 0 (got -1)"
        );
        p.wheel_mass = 650.0;
        p.static_load = 5e3;
        assert!(matches!(
            Vehicle::bogie_side(&p),
            Err(VehicleError::LoadTooSmall { .. })
        ));
    }
}
