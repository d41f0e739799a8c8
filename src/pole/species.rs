//! Pole materials: two bamboo species of the thesis, PVC, and custom.

use super::beam::Section;

/// A wall-thickness rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallRule {
    /// `t = slope · D + intercept` in millimetres (erratum E4: the thesis prints D and t swapped).
    Linear { slope: f64, intercept_mm: f64 },
    /// A fixed wall (mm).
    Fixed { thickness_mm: f64 },
}

impl WallRule {
    /// The wall (mm) for outer diameter `d_mm`.
    pub fn wall_mm(&self, d_mm: f64) -> f64 {
        match *self {
            WallRule::Linear {
                slope,
                intercept_mm,
            } => slope * d_mm + intercept_mm,
            WallRule::Fixed { thickness_mm } => thickness_mm,
        }
    }
    /// The section (SI) for outer diameter `d_mm`.
    pub fn section(&self, d_mm: f64) -> Section {
        Section {
            outer: d_mm / 1000.0,
            wall: self.wall_mm(d_mm) / 1000.0,
        }
    }
}

/// Mechanical properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus, a range `[E_lo, E_hi]` (Pa); equal ends for one value.
    pub modulus: (f64, f64),
    /// Ultimate tensile strength `σ_uts` (Pa).
    pub strength: f64,
    /// Density `ρ` (kg/m³).
    pub density: f64,
}

/// A named material with its natural sizes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Species {
    pub id: &'static str,
    pub name_en: &'static str,
    pub name_zh: &'static str,
    pub material: Material,
    /// Outer diameters found (mm).
    pub diameter_mm: (f64, f64),
    pub wall: WallRule,
    pub sources: &'static str,
}

const BAMBOO: Material = Material {
    modulus: (20.6e9, 20.6e9),
    strength: 193e6,
    density: 900.0,
};

/// The catalogue.
pub const SPECIES: [Species; 3] = [
    Species {
        id: "kao_zhu",
        name_en: "Kao Zhu (Bambusa pervariabilis)",
        name_zh: "篙竹（撑篙竹）",
        material: BAMBOO,
        diameter_mm: (30.0, 46.0),
        // E4
        wall: WallRule::Linear { slope: 0.31, intercept_mm: -6.3 },
        sources: "Potwar (2013) Table 7.3 after Lakkad & Patel (1981); sizes and wall relation (Eq. 7.3, corrected) after Lo, Cui & Leung (2004)",
    },
    Species {
        id: "mao_zhu",
        name_en: "Mao Zhu (moso)",
        name_zh: "毛竹",
        material: BAMBOO,
        diameter_mm: (45.0, 86.0),
        // E4
        wall: WallRule::Linear { slope: 0.11, intercept_mm: -0.6 },
        sources: "Potwar (2013) Table 7.3 after Lakkad & Patel (1981); sizes and wall relation (Eq. 7.4, corrected) after Lo, Cui & Leung (2004); published moso E spans about 8.5–32.5 GPa",
    },
    Species {
        id: "pvc",
        name_en: "PVC pipe (Kram's poles)",
        name_zh: "PVC 管",
        material: Material { modulus: (2.9e9, 2.9e9), strength: 45e6, density: 1400.0 },
        diameter_mm: (20.0, 40.0),
        wall: WallRule::Fixed { thickness_mm: 2.0 },
        sources: "E = 2.9 GPa as in Potwar (2013) §7.5 for Kram (1991); strength and density: typical rigid PVC (40–50 MPa, 1.38–1.45 g/cm³); 2 mm wall assumed",
    },
];

/// Looks a species up by id.
pub fn species(id: &str) -> Option<&'static Species> {
    SPECIES.iter().find(|s| s.id == id)
}
