//! A hollow round pole carried at mid-span with the load split over both ends
//! (thesis §7.5, Eqs. 7.5–7.10; MODEL.md).

use std::f64::consts::PI;

/// A hollow circular cross-section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Outer diameter `D` (m).
    pub outer: f64,
    /// Wall thickness `t` (m), `0 < t ≤ D/2`.
    pub wall: f64,
}

impl Section {
    /// Inner diameter `d = D − 2t` (m).
    pub fn inner(&self) -> f64 {
        (self.outer - 2.0 * self.wall).max(0.0)
    }
    /// Second moment of area `I = π (D⁴ − d⁴)/64` (m⁴).
    pub fn second_moment(&self) -> f64 {
        let d = self.inner();
        PI * (self.outer.powi(4) - d.powi(4)) / 64.0
    }
    /// Area `π (D² − d²)/4` (m²).
    pub fn area(&self) -> f64 {
        let d = self.inner();
        PI * (self.outer * self.outer - d * d) / 4.0
    }
}

/// A pole of length `L` and modulus `E`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pole {
    pub section: Section,
    /// Length `L` (m).
    pub length: f64,
    /// Young's modulus `E` (Pa).
    pub modulus: f64,
}

impl Pole {
    /// Bending stiffness `E I` (N·m²).
    pub fn ei(&self) -> f64 {
        self.modulus * self.section.second_moment()
    }
    /// `K_eff = 48 E I / L³` (N/m), loads at the ends, Eq. (7.7).
    pub fn k_eff(&self) -> f64 {
        48.0 * self.ei() / self.length.powi(3)
    }
    /// Stiffness with the loads tied at distance `a` from the shoulder: each half
    /// a cantilever, `K = 6 E I / a³` (equals Eq. 7.7 at `a = L/2`).
    pub fn k_at(&self, a: f64) -> f64 {
        6.0 * self.ei() / a.powi(3)
    }
    /// The tie distance giving stiffness `k`: `a = (6 E I / K)^(1/3)` (m).
    pub fn tie_distance_for(&self, k: f64) -> f64 {
        (6.0 * self.ei() / k).cbrt()
    }
    /// Mass `ρ A L` (kg).
    pub fn mass(&self, density: f64) -> f64 {
        density * self.section.area() * self.length
    }
}

/// Static sag of the ends `Δ = M g / K` (m).
pub fn static_sag(load_mass: f64, g: f64, k: f64) -> f64 {
    load_mass * g / k
}

/// Angular deflection `θ = atan(Δ / a)` (rad) with the load at arm `a` (Eq. 7.9 at `a = L/2`).
pub fn angular_deflection(sag: f64, arm: f64) -> f64 {
    (sag / arm).atan()
}

/// Bending stress at the shoulder `σ_b = M_b (D/2) / I`, `M_b = P a`, `P = M g / 2`
/// (Pa), Eq. (7.8) with the arm `a` (L/2 for loads at the ends).
pub fn bending_stress(section: &Section, load_mass: f64, g: f64, arm: f64) -> f64 {
    let p = load_mass * g / 2.0;
    p * arm * (section.outer / 2.0) / section.second_moment()
}

/// `L = (48 E I / K)^(1/3)`: the length at which a pole has stiffness `K`
/// (Eqs. 7.11, 7.12; erratum E5: no halving).
pub fn length_for_stiffness(ei: f64, k: f64) -> f64 {
    (48.0 * ei / k).cbrt()
}
