//! The Thomas-Abbas Timoshenko beam element (Dong 1994, section 2.3.1).
//!
//! Two nodes, four degrees of freedom per node (eq 2.4):
//! `{u_n, phi_n, (du/dx)_n, (dphi/dx)_n, u_n+1, phi_n+1, (du/dx)_n+1, (dphi/dx)_n+1}`.
//! Deflection `u` and section rotation `phi` are interpolated independently by
//! cubic Hermite polynomials in `xi = (2x - h)/h` (eqs 2.5-2.7):
//!
//! ```text
//! alpha_1 = beta_2 = (2 - 3 xi + xi^3)/4        alpha_3 = beta_4 =  h (1 - xi)(1 - xi^2)/8
//! alpha_5 = beta_6 = (2 + 3 xi - xi^3)/4        alpha_7 = beta_8 = -h (1 + xi)(1 - xi^2)/8
//! ```
//!
//! Element matrices (all integrals exact by 4-point Gauss, the integrands
//! being polynomials of degree 6 at most):
//! - mass, eq 2.11: `m_ij = rho h/2 * int(A a_i a_j + I b_i b_j)` plus an added
//!   translational mass per length (track mass of a beam-on-foundation model);
//! - stiffness, eq 2.15: bending `2E/h int(I b_i' b_j')`, shear
//!   `kappa G h/2 int(A (4/h^2 a_i' a_j' + b_i b_j - 2/h b_i a_j' - 2/h b_j a_i'))`,
//!   foundation `h/2 int(k_f a_i a_j)`;
//! - damping per length, eq 2.16: `h/2 int(c_f a_i a_j)`;
//! - geometric stiffness of an axial force, eq 2.20: `2/h int(N a_i' a_j')`,
//!   with `N` positive in tension (a rail above its neutral temperature is in
//!   compression, eq 2.19, which lowers the bending stiffness);
//! - consistent loads, eqs 2.17-2.18.
//!
//! The Euler switch (after eq 2.22): a shear modulus of 2e13 Pa and no rotary
//! inertia turn the element into an Euler-Bernoulli beam.
//!
//! Strains (eqs 2.21-2.22): bending strain at height `Y` above the neutral
//! axis `-Y dphi/dx + N/(EA)` (tension positive; the thesis prints `+Y`, with
//! its sign convention for `phi` left implicit), shear strain at the neutral
//! axis `du/dx - phi`.

/// Degrees of freedom per beam node.
pub const NODE_DOF: usize = 4;
/// Degrees of freedom per beam element.
pub const ELEMENT_DOF: usize = 8;

/// Local index of each nodal freedom inside a node's block of four.
pub mod dof {
    /// Vertical displacement `u` (positive up).
    pub const U: usize = 0;
    /// Section rotation `phi`.
    pub const PHI: usize = 1;
    /// Slope `du/dx`.
    pub const SLOPE: usize = 2;
    /// Rotation gradient `dphi/dx` (curvature).
    pub const CURVATURE: usize = 3;
}

/// Shear modulus that switches the element to Euler-Bernoulli behaviour
/// (Dong 1994, paragraph after eq 2.22).
pub const EULER_SWITCH_SHEAR_PA: f64 = 2.0e13;

/// An 8x8 element matrix.
pub type ElementMatrix = [[f64; ELEMENT_DOF]; ELEMENT_DOF];

/// Which beam theory an element follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BeamTheory {
    /// Shear deformation and rotary inertia included.
    Timoshenko,
    /// The Euler switch: `G = 2e13 Pa`, no rotary inertia.
    Euler,
}

/// Cross-section and material of one element (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Young's modulus E (Pa).
    pub young: f64,
    /// Shear modulus G (Pa).
    pub shear_modulus: f64,
    /// Timoshenko shear coefficient kappa.
    pub shear_coefficient: f64,
    /// Cross-sectional area A (m^2).
    pub area: f64,
    /// Second moment of area I (m^4).
    pub second_moment: f64,
    /// Mass density rho (kg/m^3).
    pub density: f64,
}

impl Section {
    /// Mass per unit length `rho A` (kg/m).
    pub fn mass_per_length(&self) -> f64 {
        self.density * self.area
    }

    /// Bending rigidity `E I` (N m^2).
    pub fn bending_rigidity(&self) -> f64 {
        self.young * self.second_moment
    }
}

/// Everything that defines one beam element apart from its length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementProperties {
    pub section: Section,
    pub theory: BeamTheory,
    /// Elastic foundation stiffness per length k_f (N/m^2).
    pub foundation_stiffness: f64,
    /// Foundation (viscous) damping per length c_f (N s/m^2).
    pub foundation_damping: f64,
    /// Translational mass per length added to the beam's own (kg/m).
    pub added_mass_per_length: f64,
    /// Axial force N, positive in tension (N).
    pub axial_force: f64,
    /// Stiffness-proportional damping `beta_R` (s): the element's damping
    /// gains `beta_R` times its elastic (bending and shear) stiffness. Zero
    /// on a physical beam; a moving window's end zones use it to absorb
    /// what the trapezoidal rule leaves undamped ([`crate::model::track::WINDOW_END_STIFFNESS_DAMPING`]).
    pub stiffness_damping: f64,
}

impl ElementProperties {
    /// A bare beam: no foundation, no damping, no added mass, no axial force.
    pub fn bare(section: Section, theory: BeamTheory) -> Self {
        Self {
            section,
            theory,
            foundation_stiffness: 0.0,
            foundation_damping: 0.0,
            added_mass_per_length: 0.0,
            axial_force: 0.0,
            stiffness_damping: 0.0,
        }
    }

    fn effective_shear_modulus(&self) -> f64 {
        match self.theory {
            BeamTheory::Timoshenko => self.section.shear_modulus,
            BeamTheory::Euler => EULER_SWITCH_SHEAR_PA,
        }
    }

    fn rotary_inertia(&self) -> f64 {
        match self.theory {
            BeamTheory::Timoshenko => self.section.density * self.section.second_moment,
            BeamTheory::Euler => 0.0,
        }
    }
}

/// The cubic Hermite basis of one field (u or phi) at `xi`: values and
/// `d/dxi` of the four polynomials multiplying (value_n, gradient_n,
/// value_n+1, gradient_n+1), eq 2.6.
#[derive(Clone, Copy, Debug)]
pub struct Hermite {
    pub value: [f64; 4],
    pub d_xi: [f64; 4],
}

/// Hermite basis on an element of length `h` at natural coordinate `xi`.
pub fn hermite(xi: f64, h: f64) -> Hermite {
    let value = [
        (2.0 - 3.0 * xi + xi * xi * xi) / 4.0,
        h * (1.0 - xi) * (1.0 - xi * xi) / 8.0,
        (2.0 + 3.0 * xi - xi * xi * xi) / 4.0,
        -h * (1.0 + xi) * (1.0 - xi * xi) / 8.0,
    ];
    let d_xi = [
        (3.0 * xi * xi - 3.0) / 4.0,
        h * (3.0 * xi * xi - 2.0 * xi - 1.0) / 8.0,
        (3.0 - 3.0 * xi * xi) / 4.0,
        h * (3.0 * xi * xi + 2.0 * xi - 1.0) / 8.0,
    ];
    Hermite { value, d_xi }
}

/// Element DOF indices that the deflection `u` uses (alpha_1,3,5,7 != 0).
pub const U_DOFS: [usize; 4] = [0, 2, 4, 6];
/// Element DOF indices that the rotation `phi` uses (beta_2,4,6,8 != 0).
pub const PHI_DOFS: [usize; 4] = [1, 3, 5, 7];

/// Shape functions over the eight element DOFs at `xi`: `alpha_i`, `beta_i`
/// and their `xi`-derivatives.
#[derive(Clone, Copy, Debug)]
pub struct ShapeFunctions {
    pub alpha: [f64; ELEMENT_DOF],
    pub beta: [f64; ELEMENT_DOF],
    pub d_alpha: [f64; ELEMENT_DOF],
    pub d_beta: [f64; ELEMENT_DOF],
}

/// The alpha and beta vectors of eq 2.6 at `xi` on an element of length `h`.
pub fn shape_functions(xi: f64, h: f64) -> ShapeFunctions {
    let basis = hermite(xi, h);
    let mut s = ShapeFunctions {
        alpha: [0.0; ELEMENT_DOF],
        beta: [0.0; ELEMENT_DOF],
        d_alpha: [0.0; ELEMENT_DOF],
        d_beta: [0.0; ELEMENT_DOF],
    };
    for k in 0..4 {
        s.alpha[U_DOFS[k]] = basis.value[k];
        s.d_alpha[U_DOFS[k]] = basis.d_xi[k];
        s.beta[PHI_DOFS[k]] = basis.value[k];
        s.d_beta[PHI_DOFS[k]] = basis.d_xi[k];
    }
    s
}

/// 4-point Gauss-Legendre rule on [-1, 1]: exact for polynomials of degree 7.
pub const GAUSS_4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// Mass, damping, stiffness and geometric stiffness of one element.
#[derive(Clone, Copy, Debug)]
pub struct ElementMatrices {
    pub mass: ElementMatrix,
    pub damping: ElementMatrix,
    /// Elastic stiffness including foundation and geometric stiffness.
    pub stiffness: ElementMatrix,
}

/// Element matrices of eqs 2.11, 2.15, 2.16 and 2.20 for length `h`.
pub fn element_matrices(p: &ElementProperties, h: f64) -> ElementMatrices {
    let zero = [[0.0; ELEMENT_DOF]; ELEMENT_DOF];
    let mut out = ElementMatrices {
        mass: zero,
        damping: zero,
        stiffness: zero,
    };
    let s = &p.section;
    let translational = s.mass_per_length() + p.added_mass_per_length;
    let rotary = p.rotary_inertia();
    let bending = s.young * s.second_moment;
    let shear = s.shear_coefficient * p.effective_shear_modulus() * s.area;
    for &(xi, w) in &GAUSS_4 {
        let f = shape_functions(xi, h);
        // d/dx = (2/h) d/dxi
        let ax: [f64; ELEMENT_DOF] = f.d_alpha.map(|d| 2.0 * d / h);
        let bx: [f64; ELEMENT_DOF] = f.d_beta.map(|d| 2.0 * d / h);
        let jac = w * h / 2.0; // dx = h/2 dxi
        for i in 0..ELEMENT_DOF {
            for j in 0..ELEMENT_DOF {
                out.mass[i][j] +=
                    jac * (translational * f.alpha[i] * f.alpha[j] + rotary * f.beta[i] * f.beta[j]);
                out.damping[i][j] += jac * p.foundation_damping * f.alpha[i] * f.alpha[j];
                let shear_strain_product = (ax[i] - f.beta[i]) * (ax[j] - f.beta[j]);
                let elastic = bending * bx[i] * bx[j] + shear * shear_strain_product;
                out.damping[i][j] += jac * p.stiffness_damping * elastic;
                out.stiffness[i][j] += jac
                    * (elastic
                        + p.foundation_stiffness * f.alpha[i] * f.alpha[j]
                        + p.axial_force * ax[i] * ax[j]);
            }
        }
    }
    out
}

/// Consistent nodal loads of a point force `force` at `xi` (eq 2.18).
pub fn point_load(force: f64, xi: f64, h: f64) -> [f64; ELEMENT_DOF] {
    shape_functions(xi, h).alpha.map(|a| force * a)
}

/// Consistent nodal loads of a distributed load `p(xi)` per unit length
/// (eq 2.17), integrated by 4-point Gauss (exact for `p` up to cubic).
pub fn distributed_load(p: impl Fn(f64) -> f64, h: f64) -> [f64; ELEMENT_DOF] {
    let mut f = [0.0; ELEMENT_DOF];
    for &(xi, w) in &GAUSS_4 {
        let s = shape_functions(xi, h);
        let q = p(xi) * w * h / 2.0;
        for (fi, a) in f.iter_mut().zip(s.alpha) {
            *fi += q * a;
        }
    }
    f
}

/// The beam field at one point, recovered from the element's nodal values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamField {
    /// Vertical displacement u (m), positive up.
    pub displacement: f64,
    /// Section rotation phi (rad).
    pub rotation: f64,
    /// Slope du/dx.
    pub slope: f64,
    /// Rotation gradient dphi/dx (1/m).
    pub curvature: f64,
}

impl BeamField {
    /// The value a node's freedom `local` ([`dof`]) would hold here.
    pub fn nodal_value(&self, local: usize) -> f64 {
        match local {
            dof::U => self.displacement,
            dof::PHI => self.rotation,
            dof::SLOPE => self.slope,
            dof::CURVATURE => self.curvature,
            _ => panic!("a beam node has {NODE_DOF} freedoms, not {local}"),
        }
    }

    /// Shear strain at the neutral axis, `du/dx - phi` (eq 2.22).
    pub fn shear_strain(&self) -> f64 {
        self.slope - self.rotation
    }

    /// Bending strain at height `y` above the neutral axis plus the axial
    /// strain `N/(EA)`, tension positive (eq 2.21).
    pub fn normal_strain(&self, y: f64, axial_strain: f64) -> f64 {
        -y * self.curvature + axial_strain
    }
}

/// Field at `xi` from element nodal values `eta` (eqs 2.5, 2.21, 2.22).
pub fn field(eta: &[f64; ELEMENT_DOF], xi: f64, h: f64) -> BeamField {
    let s = shape_functions(xi, h);
    let dot = |a: &[f64; ELEMENT_DOF]| a.iter().zip(eta).map(|(a, e)| a * e).sum::<f64>();
    BeamField {
        displacement: dot(&s.alpha),
        rotation: dot(&s.beta),
        slope: 2.0 / h * dot(&s.d_alpha),
        curvature: 2.0 / h * dot(&s.d_beta),
    }
}

/// The 56 kg/m rail of Table 4.1, a fixture for unit tests.
#[cfg(test)]
pub(crate) const TABLE_4_1_RAIL: Section = Section {
    young: 2.07e11,
    shear_modulus: 8.1e10,
    shear_coefficient: 0.34,
    area: 7.17e-3,
    second_moment: 2.35e-5,
    density: 56.0 / 7.17e-3,
};

#[cfg(test)]
mod tests {
    use super::*;

    fn steel() -> Section {
        TABLE_4_1_RAIL
    }

    #[test]
    fn shape_functions_interpolate_nodal_values_and_gradients() {
        let h = 0.37;
        for (xi, node) in [(-1.0, 0), (1.0, 1)] {
            let s = shape_functions(xi, h);
            for i in 0..ELEMENT_DOF {
                let is = |d: usize| if i == node * 4 + d { 1.0 } else { 0.0 };
                assert!((s.alpha[i] - is(dof::U)).abs() < 1e-14);
                assert!((s.beta[i] - is(dof::PHI)).abs() < 1e-14);
                assert!((2.0 / h * s.d_alpha[i] - is(dof::SLOPE)).abs() < 1e-14);
                assert!((2.0 / h * s.d_beta[i] - is(dof::CURVATURE)).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn mass_matrix_carries_the_element_mass() {
        let p = ElementProperties::bare(steel(), BeamTheory::Timoshenko);
        let h = 0.2;
        let m = element_matrices(&p, h).mass;
        // rigid translation: u = 1 at both nodes, all else 0
        let t = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let total: f64 = (0..8)
            .flat_map(|i| (0..8).map(move |j| (i, j)))
            .map(|(i, j)| t[i] * m[i][j] * t[j])
            .sum();
        assert!((total - 56.0 * h).abs() < 1e-12 * 56.0 * h);
    }

    #[test]
    fn rigid_motions_store_no_strain_energy() {
        let p = ElementProperties::bare(steel(), BeamTheory::Timoshenko);
        let h = 0.3;
        let k = element_matrices(&p, h).stiffness;
        let translation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        // rigid rotation by theta: u = theta x, phi = theta, du/dx = theta
        let rotation = [0.0, 1.0, 1.0, 0.0, h, 1.0, 1.0, 0.0];
        for v in [translation, rotation] {
            for row in k.iter() {
                let f: f64 = row.iter().zip(v).map(|(a, b)| a * b).sum();
                assert!(f.abs() < 1e-6 * 2.07e11 * 2.35e-5, "force {f}");
            }
        }
    }

    #[test]
    fn stiffness_is_symmetric() {
        let mut p = ElementProperties::bare(steel(), BeamTheory::Timoshenko);
        p.foundation_stiffness = 4e7;
        p.axial_force = -1e6;
        let k = element_matrices(&p, 0.25).stiffness;
        for i in 0..8 {
            for j in 0..8 {
                assert!((k[i][j] - k[j][i]).abs() <= 1e-9 * k[i][i].abs().max(k[j][j].abs()));
            }
        }
    }

    #[test]
    fn consistent_loads_sum_to_the_applied_force() {
        let h = 0.5;
        let f = point_load(1000.0, 0.3, h);
        assert!((f[0] + f[4] - 1000.0).abs() < 1e-9);
        let q = distributed_load(|_| 200.0, h);
        assert!((q[0] + q[4] - 200.0 * h).abs() < 1e-9);
        // the uniform load's consistent moments are +-q h^2/12
        assert!((q[2] - 200.0 * h * h / 12.0).abs() < 1e-9);
        assert!((q[6] + 200.0 * h * h / 12.0).abs() < 1e-9);
    }

    #[test]
    fn field_recovers_a_cubic_exactly() {
        // u = x^3, phi = x^2 on an element from 0 to h
        let h: f64 = 0.4;
        let eta = [0.0, 0.0, 0.0, 0.0, h.powi(3), h * h, 3.0 * h * h, 2.0 * h];
        let xi = 0.2;
        let x = (xi + 1.0) * h / 2.0;
        let f = field(&eta, xi, h);
        assert!((f.displacement - x.powi(3)).abs() < 1e-14);
        assert!((f.rotation - x * x).abs() < 1e-14);
        assert!((f.slope - 3.0 * x * x).abs() < 1e-13);
        assert!((f.curvature - 2.0 * x).abs() < 1e-13);
        assert!((f.shear_strain() - (3.0 * x * x - x * x)).abs() < 1e-13);
    }
}
