//! Recommended pole regions and the verdict on a pole in hand (thesis §7.6,
//! §7.7.3–7.7.5, made numeric).

use super::beam::{
    angular_deflection, bending_stress, length_for_stiffness, static_sag, Pole, Section,
};
use super::species::{Material, WallRule};

/// The design constraints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constraints {
    /// Softest stiffness (N/m): sag at most half the carrier's height.
    pub k_min: f64,
    /// Stiffest (N/m): the model's peak shoulder force reaches the cap there.
    pub k_max: f64,
    /// Heaviest pole (kg). Default 2.
    pub max_pole_mass: f64,
    /// Smallest factor of safety against fracture. Default 2.
    pub min_safety_factor: f64,
    /// Load mass `M` (kg), split over both ends.
    pub load_mass: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Poles side by side (1 or 2): stiffness adds, each carries its share.
    pub poles: u32,
}

/// `K_min = M g / (H/2)` (N/m): the sag `M g / K` at most half the carrier's height `H` (m).
pub fn k_min_for_height(load_mass: f64, g: f64, height: f64) -> f64 {
    load_mass * g / (height / 2.0)
}

/// One diameter of the region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionRow {
    pub outer_diameter_mm: f64,
    pub wall_thickness_mm: f64,
    /// Shortest length (m) — the stiffness cap `k_max` at the stiffest modulus.
    pub length_min: f64,
    /// Longest length (m) — the tightest of `k_min` (at the softest modulus),
    /// pole mass and safety factor.
    pub length_max: f64,
    /// Which constraint sets `length_max`: `k_min`, `pole_mass`, `safety_factor`.
    pub limited_by_max: &'static str,
    /// Whether `length_min ≤ length_max`.
    pub feasible: bool,
    /// Length at exactly `k_min` (for the angular deflection there), m.
    pub length_at_k_min: f64,
}

fn poles(c: &Constraints) -> f64 {
    c.poles.max(1) as f64
}

/// The region row for one section.
pub fn region_row(section: Section, mat: &Material, c: &Constraints) -> RegionRow {
    let n = poles(c);
    let i = section.second_moment();
    // n poles in parallel: K = n·48EI/L³
    let l_min = length_for_stiffness(n * mat.modulus.1 * i, c.k_max);
    let l_kmin = length_for_stiffness(n * mat.modulus.0 * i, c.k_min);
    let l_mass = c.max_pole_mass / (n * mat.density * section.area());
    // σ_b = (M g / 2n)(L/2)(D/2)/I ≤ σ_uts / n_min
    let l_sf = 8.0 * i * mat.strength * n
        / (c.min_safety_factor * c.load_mass * c.gravity * section.outer);
    let (mut l_max, mut by) = (l_kmin, "k_min");
    if l_mass < l_max {
        l_max = l_mass;
        by = "pole_mass";
    }
    if l_sf < l_max {
        l_max = l_sf;
        by = "safety_factor";
    }
    RegionRow {
        outer_diameter_mm: section.outer * 1000.0,
        wall_thickness_mm: section.wall * 1000.0,
        length_min: l_min,
        length_max: l_max,
        limited_by_max: by,
        feasible: l_min <= l_max,
        length_at_k_min: l_kmin,
    }
}

/// The region over diameters `d_lo..=d_hi` (mm) in steps of `step_mm`.
pub fn design_region(
    mat: &Material,
    wall: &WallRule,
    d_range_mm: (f64, f64),
    step_mm: f64,
    c: &Constraints,
) -> Vec<RegionRow> {
    let n = ((d_range_mm.1 - d_range_mm.0) / step_mm).floor().max(0.0) as usize;
    (0..=n)
        .map(|k| d_range_mm.0 + k as f64 * step_mm)
        .filter(|d| {
            let t = wall.wall_mm(*d);
            t > 0.0 && 2.0 * t <= *d
        })
        .map(|d| region_row(wall.section(d), mat, c))
        .collect()
}

/// What to say about a pole.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Good,
    TooStiff,
    TooSoft,
    MayBreak,
    TooHeavy,
}

impl Verdict {
    pub fn code(self) -> &'static str {
        match self {
            Verdict::Good => "good",
            Verdict::TooStiff => "too_stiff",
            Verdict::TooSoft => "too_soft",
            Verdict::MayBreak => "may_break",
            Verdict::TooHeavy => "too_heavy",
        }
    }
}

/// The numbers of a pole in hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judgement {
    /// Effective stiffness with the loads where they hang now (N/m), all poles.
    pub k_eff: f64,
    pub static_sag: f64,
    pub angular_deflection: f64,
    /// Stress at the shoulder (Pa), at the stiffest modulus's geometry (stress does not depend on E).
    pub bending_stress: f64,
    pub safety_factor: f64,
    /// All poles (kg).
    pub mass: f64,
    /// Where the loads hang now (m from the shoulder).
    pub arm: f64,
    /// Where to tie them (m from the shoulder): the softest place whose sag stays
    /// within half the carrier's height — the ends if the pole is stiffer than that.
    pub tie_distance: Option<f64>,
    /// The stiffness aimed at by the tie distance (N/m).
    pub k_target: f64,
    pub verdict: Verdict,
}

/// Judges a pole of `section` and `length` with the loads at `arm` (m from the
/// shoulder; `L/2` = at the ends). `k_measured` replaces the beam stiffness when
/// the carrier measured the sag. The target of the tie distance is `k_min`
/// raised 5 % (the thesis's tuning: sag to about half the height, §7.7.3).
pub fn judge_pole(
    section: Section,
    length: f64,
    arm: f64,
    mat: &Material,
    c: &Constraints,
    k_measured: Option<f64>,
) -> Judgement {
    let n = poles(c);
    let soft = Pole {
        section,
        length,
        modulus: mat.modulus.0,
    };
    let stiff = Pole {
        section,
        length,
        modulus: mat.modulus.1,
    };
    let k_beam = |p: &Pole| n * p.k_at(arm);
    let (k_lo, k_hi) = match k_measured {
        Some(k) => (k, k),
        None => (k_beam(&soft), k_beam(&stiff)),
    };
    let k_eff = match k_measured {
        Some(k) => k,
        None => (k_lo * k_hi).sqrt(),
    };
    let sag = static_sag(c.load_mass, c.gravity, k_eff);
    let sigma = bending_stress(&section, c.load_mass / n, c.gravity, arm);
    let sf = mat.strength / sigma;
    let mass = n * soft.mass(mat.density);
    let k_target = (c.k_min * 1.05).min(c.k_max);
    // tie distance: from the measured or the geometric-mean modulus
    let ei_eff = match k_measured {
        Some(k) => k * arm.powi(3) / 6.0 / n,
        None => (soft.ei() * stiff.ei()).sqrt(),
    };
    let a = (6.0 * n * ei_eff / k_target).cbrt();
    // the softest place that keeps the sag within bounds: at the target, or at
    // the ends when even there the pole is stiffer than the target
    let tie = a.is_finite().then_some(a.min(length / 2.0));
    let verdict = if sf < c.min_safety_factor {
        Verdict::MayBreak
    } else if k_hi > c.k_max {
        Verdict::TooStiff
    } else if k_lo < c.k_min {
        Verdict::TooSoft
    } else if mass > c.max_pole_mass {
        Verdict::TooHeavy
    } else {
        Verdict::Good
    };
    Judgement {
        k_eff,
        static_sag: sag,
        angular_deflection: angular_deflection(sag, arm),
        bending_stress: sigma,
        safety_factor: sf,
        mass,
        arm,
        tie_distance: tie,
        k_target,
        verdict,
    }
}
