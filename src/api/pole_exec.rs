//! Pole-design jobs: validation, the K_max cache, and the answer in words.

use super::error::{ApiError, FieldError};
use super::types::*;
use crate::jobs::{JobContext, JobFailure};
use crate::plot::{Band, Chart, Series};
use crate::pole::beam::{angular_deflection, Section};
use crate::pole::design::{design_region, judge_pole, k_min_for_height, Constraints, Verdict};
use crate::pole::kmax::{k_max, steady_peak_force, Carrier};
use crate::pole::species::{species, Material, Species, WallRule, SPECIES};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

const G: f64 = 9.81;
/// Diameter grid of the region (mm).
const GRID_MM: f64 = 0.5;

/// The species catalogue as the API shows it.
pub fn species_dto(s: &Species) -> SpeciesDto {
    let (slope, intercept) = match s.wall {
        WallRule::Linear {
            slope,
            intercept_mm,
        } => (slope, intercept_mm),
        WallRule::Fixed { thickness_mm } => (0.0, thickness_mm),
    };
    SpeciesDto {
        id: s.id.into(),
        name_en: s.name_en.into(),
        name_zh: s.name_zh.into(),
        elastic_modulus_range: [s.material.modulus.0, s.material.modulus.1],
        ultimate_strength: s.material.strength,
        density: s.material.density,
        diameter_range_mm: [s.diameter_mm.0, s.diameter_mm.1],
        wall_slope: slope,
        wall_intercept_mm: intercept,
        sources: s.sources.into(),
    }
}

/// All species.
pub fn catalogue() -> Vec<SpeciesDto> {
    SPECIES.iter().map(species_dto).collect()
}

/// A validated design request.
pub struct PolePlan {
    pub load_mass: f64,
    pub height: f64,
    pub body_mass: f64,
    pub species: SpeciesDto,
    pub material: Material,
    pub wall: WallRule,
    pub d_range: (f64, f64),
    pub ratio: f64,
    pub max_pole_mass: f64,
    pub min_sf: f64,
    pub k_max: Option<f64>,
    pub target_speed: f64,
    pub poles: u32,
    pub pole: Option<(Section, f64, f64, Option<f64>)>,
    pub normalized: PoleDesignRequest,
}

/// `v` (or `default`), checked to lie in `(lo, hi]`; a miss is pushed onto `errs`.
fn pos(
    errs: &mut Vec<FieldError>,
    field: &str,
    v: Option<f64>,
    default: f64,
    lo: f64,
    hi: f64,
) -> f64 {
    bounded(errs, field, v.unwrap_or(default), (lo, hi), true)
}

/// As [`pos`] on the closed interval `[lo, hi]`.
fn within(
    errs: &mut Vec<FieldError>,
    field: &str,
    v: Option<f64>,
    default: f64,
    lo: f64,
    hi: f64,
) -> f64 {
    bounded(errs, field, v.unwrap_or(default), (lo, hi), false)
}

fn bounded(
    errs: &mut Vec<FieldError>,
    field: &str,
    x: f64,
    (lo, hi): (f64, f64),
    open: bool,
) -> f64 {
    let above = if open { x > lo } else { x >= lo };
    if !(x.is_finite() && above && x <= hi) {
        let lb = if open { '(' } else { '[' };
        errs.push(FieldError {
            field: field.into(),
            message: format!("must be a number in {lb}{lo}, {hi}], got {x}"),
        });
    }
    x
}

pub fn plan_pole_design(req: &PoleDesignRequest) -> Result<PolePlan, ApiError> {
    let mut e = Vec::new();
    let load_mass = within(&mut e, "load_mass", req.load_mass, 15.0, 0.1, 200.0);
    let height = within(&mut e, "carrier_height", req.carrier_height, 1.6, 0.5, 2.5);
    let body_mass = within(&mut e, "body_mass", req.body_mass, 78.8, 20.0, 200.0);
    let sp_id = req.species.clone().unwrap_or_else(|| "kao_zhu".into());
    let base = species(&sp_id);
    if base.is_none() && sp_id != "custom" {
        e.push(FieldError {
            field: "species".into(),
            message: format!("unknown species {sp_id:?}; kao_zhu, mao_zhu, pvc or custom"),
        });
    }
    let m = req.material.clone().unwrap_or_default();
    let bm = base.map(|s| s.material);
    let (mut e_lo, mut e_hi) = bm.map_or((f64::NAN, f64::NAN), |b| b.modulus);
    if let Some(v) = m.elastic_modulus {
        e_lo = v;
        e_hi = v;
    }
    if let Some([a, b]) = m.elastic_modulus_range {
        if m.elastic_modulus.is_some() {
            e.push(FieldError {
                field: "material.elastic_modulus_range".into(),
                message: "give elastic_modulus or the range, not both".into(),
            });
        }
        e_lo = a;
        e_hi = b;
    }
    let mod_field = if m.elastic_modulus_range.is_some() {
        "material.elastic_modulus_range"
    } else {
        "material.elastic_modulus"
    };
    if !(e_lo.is_finite() && e_hi.is_finite() && e_lo >= 1e6 && e_hi >= e_lo && e_hi <= 1e12) {
        e.push(FieldError {
            field: mod_field.into(),
            message: "must be in [1e6, 1e12] Pa, with lo ≤ hi".into(),
        });
    }
    let strength = m.ultimate_strength.or(bm.map(|b| b.strength));
    let density = m.density.or(bm.map(|b| b.density));
    let strength = within(
        &mut e,
        "material.ultimate_strength",
        strength,
        f64::NAN,
        1e5,
        1e11,
    );
    let density = within(&mut e, "material.density", density, f64::NAN, 1.0, 50_000.0);
    let w = req.wall.clone().unwrap_or_default();
    let wall = match (w.thickness_mm, w.slope, w.intercept_mm) {
        (Some(t), None, None) => {
            within(&mut e, "wall.thickness_mm", Some(t), t, 0.1, 500.0);
            Some(WallRule::Fixed { thickness_mm: t })
        }
        (None, Some(s), Some(i)) if s.is_finite() && i.is_finite() => Some(WallRule::Linear {
            slope: s,
            intercept_mm: i,
        }),
        (None, None, None) => base.map(|b| b.wall),
        _ => {
            e.push(FieldError {
                field: "wall".into(),
                message: "give thickness_mm, or slope and intercept_mm".into(),
            });
            None
        }
    };
    if wall.is_none() && !e.iter().any(|x| x.field == "wall") {
        e.push(FieldError {
            field: "wall".into(),
            message: "required for a custom material".into(),
        });
    }
    let d_range = match req
        .diameter_range_mm
        .or(base.map(|b| [b.diameter_mm.0, b.diameter_mm.1]))
    {
        Some([a, b])
            if a.is_finite()
                && b.is_finite()
                && a >= 1.0
                && b >= a
                && b <= 1000.0
                && (b - a) / GRID_MM <= 4000.0 =>
        {
            (a, b)
        }
        Some(_) => {
            e.push(FieldError {
                field: "diameter_range_mm".into(),
                message: "must be [lo, hi] mm with 1 ≤ lo ≤ hi ≤ 1000".into(),
            });
            (1.0, 1.0)
        }
        None => {
            e.push(FieldError {
                field: "diameter_range_mm".into(),
                message: "required for a custom material".into(),
            });
            (1.0, 1.0)
        }
    };
    let c = req.constraints.clone().unwrap_or_default();
    let ratio = pos(
        &mut e,
        "constraints.max_force_ratio",
        c.max_force_ratio,
        1.5,
        1.0,
        10.0,
    );
    let max_pole_mass = within(
        &mut e,
        "constraints.max_pole_mass",
        c.max_pole_mass,
        2.0,
        0.01,
        100.0,
    );
    let min_sf = within(
        &mut e,
        "constraints.min_safety_factor",
        c.min_safety_factor,
        2.0,
        0.01,
        100.0,
    );
    let k_max = req
        .k_max
        .map(|k| within(&mut e, "k_max", Some(k), 0.0, 1.0, 1e7));
    let target_speed = within(&mut e, "target_speed", req.target_speed, 3.0, 1.0, 6.0);
    let poles = req.poles.unwrap_or(1);
    if !(1..=2).contains(&poles) {
        e.push(FieldError {
            field: "poles".into(),
            message: "must be 1 or 2".into(),
        });
    }
    let mut pole = None;
    let mut pole_norm = None;
    if let Some(ph) = &req.pole {
        let d = within(
            &mut e,
            "pole.outer_diameter_mm",
            Some(ph.outer_diameter_mm),
            f64::NAN,
            1.0,
            1000.0,
        );
        let t = ph.wall_thickness_mm.or_else(|| wall.map(|w| w.wall_mm(d)));
        let t = within(&mut e, "pole.wall_thickness_mm", t, f64::NAN, 0.1, 500.0);
        if d.is_finite() && t.is_finite() && 2.0 * t > d {
            e.push(FieldError {
                field: "pole.wall_thickness_mm".into(),
                message: format!("must be at most half the diameter ({} mm)", d / 2.0),
            });
        }
        let l = within(&mut e, "pole.length", Some(ph.length), f64::NAN, 0.1, 20.0);
        let arm = within(
            &mut e,
            "pole.tie_distance",
            ph.tie_distance,
            l / 2.0,
            0.01,
            10.0,
        );
        if arm.is_finite() && l.is_finite() && arm > l / 2.0 + 1e-9 {
            e.push(FieldError {
                field: "pole.tie_distance".into(),
                message: "must be at most half the pole's length".into(),
            });
        }
        let sag = ph
            .measured_sag
            .map(|s| within(&mut e, "pole.measured_sag", Some(s), 0.0, 1e-4, 5.0));
        pole = Some((
            Section {
                outer: d / 1000.0,
                wall: t / 1000.0,
            },
            l,
            arm,
            sag,
        ));
        pole_norm = Some(PoleInHandDto {
            outer_diameter_mm: d,
            wall_thickness_mm: Some(t),
            length: l,
            tie_distance: Some(arm),
            measured_sag: sag,
        });
    }
    if !e.is_empty() {
        return Err(ApiError::Invalid(e));
    }
    let wall = wall.expect("checked");
    let material = Material {
        modulus: (e_lo, e_hi),
        strength,
        density,
    };
    let sp = match base {
        Some(b) => SpeciesDto {
            elastic_modulus_range: [e_lo, e_hi],
            ultimate_strength: strength,
            density,
            ..species_dto(b)
        },
        None => SpeciesDto {
            id: "custom".into(),
            name_en: "Custom material".into(),
            name_zh: "自定义材料".into(),
            elastic_modulus_range: [e_lo, e_hi],
            ultimate_strength: strength,
            density,
            diameter_range_mm: [d_range.0, d_range.1],
            wall_slope: match wall {
                WallRule::Linear { slope, .. } => slope,
                _ => 0.0,
            },
            wall_intercept_mm: match wall {
                WallRule::Linear { intercept_mm, .. } => intercept_mm,
                WallRule::Fixed { thickness_mm } => thickness_mm,
            },
            sources: "given in the request".into(),
        },
    };
    let normalized = PoleDesignRequest {
        load_mass: Some(load_mass),
        carrier_height: Some(height),
        body_mass: Some(body_mass),
        species: Some(sp_id),
        material: Some(MaterialDto {
            elastic_modulus: None,
            elastic_modulus_range: Some([e_lo, e_hi]),
            ultimate_strength: Some(strength),
            density: Some(density),
        }),
        diameter_range_mm: Some([d_range.0, d_range.1]),
        wall: Some(match wall {
            WallRule::Linear {
                slope,
                intercept_mm,
            } => WallDto {
                thickness_mm: None,
                slope: Some(slope),
                intercept_mm: Some(intercept_mm),
            },
            WallRule::Fixed { thickness_mm } => WallDto {
                thickness_mm: Some(thickness_mm),
                slope: None,
                intercept_mm: None,
            },
        }),
        constraints: Some(ConstraintsDto {
            max_force_ratio: Some(ratio),
            max_pole_mass: Some(max_pole_mass),
            min_safety_factor: Some(min_sf),
        }),
        k_max,
        target_speed: Some(target_speed),
        poles: Some(poles),
        pole: pole_norm,
    };
    Ok(PolePlan {
        load_mass,
        height,
        body_mass,
        species: sp,
        material,
        wall,
        d_range,
        ratio,
        max_pole_mass,
        min_sf,
        k_max,
        target_speed,
        poles,
        pole,
        normalized,
    })
}

type Key = (u64, u64, u64, u64);
fn cache() -> &'static Mutex<HashMap<Key, Option<f64>>> {
    static C: OnceLock<Mutex<HashMap<Key, Option<f64>>>> = OnceLock::new();
    C.get_or_init(|| Mutex::new(HashMap::new()))
}

/// `K_max` from the model, cached by its inputs.
pub fn cached_k_max(carrier: &Carrier, ratio: f64) -> Option<f64> {
    let key = (
        carrier.body_mass.to_bits(),
        carrier.load_mass.to_bits(),
        carrier.target_speed.to_bits(),
        ratio.to_bits(),
    );
    if let Some(v) = cache().lock().ok().and_then(|c| c.get(&key).copied()) {
        return v;
    }
    let v = k_max(carrier, ratio, G);
    if let Ok(mut c) = cache().lock() {
        c.insert(key, v);
    }
    v
}

type RigidCache = Mutex<HashMap<(u64, u64, u64), Option<f64>>>;

/// The rigid-load peak force for a carrier (K = 500000 N/m, B = 5450 N·s/m), cached.
pub fn cached_rigid_peak(carrier: &Carrier) -> Option<f64> {
    static C: OnceLock<RigidCache> = OnceLock::new();
    let c = C.get_or_init(|| Mutex::new(HashMap::new()));
    let key = (
        carrier.body_mass.to_bits(),
        carrier.load_mass.to_bits(),
        carrier.target_speed.to_bits(),
    );
    if let Some(v) = c.lock().ok().and_then(|m| m.get(&key).copied()) {
        return v;
    }
    let mut g = None;
    let v = steady_peak_force(carrier, 500_000.0, 5450.0, &mut g);
    if let Ok(mut m) = c.lock() {
        m.insert(key, v);
    }
    v
}

fn region_svg(plan: &PolePlan, rows: &[RegionRowDto]) -> String {
    let x: Vec<f64> = rows.iter().map(|r| r.outer_diameter_mm).collect();
    let feasible: Vec<&RegionRowDto> = rows.iter().filter(|r| r.feasible).collect();
    let mut chart = Chart {
        title: format!(
            "Recommended poles: {} ({} kg load)",
            plan.species.name_en, plan.load_mass
        ),
        x_label: "outer diameter D (mm)".into(),
        y_label: "pole length L (m)".into(),
        ..Chart::default()
    };
    if !feasible.is_empty() {
        chart.bands.push(Band {
            label: "recommended".into(),
            x: feasible.iter().map(|r| r.outer_diameter_mm).collect(),
            lo: feasible.iter().map(|r| r.length_min).collect(),
            hi: feasible.iter().map(|r| r.length_max).collect(),
            color: "#f2c200",
        });
    }
    chart.series.push(Series {
        label: "L_min (K_max)".into(),
        x: x.clone(),
        y: rows.iter().map(|r| r.length_min).collect(),
        color: "#c0392b",
        dashed: false,
    });
    chart.series.push(Series {
        label: "L_max".into(),
        x,
        y: rows.iter().map(|r| r.length_max).collect(),
        color: "#2c3e50",
        dashed: true,
    });
    chart.svg()
}

pub fn run_pole_design(plan: &PolePlan, ctx: &JobContext) -> Result<PoleDesignResult, JobFailure> {
    let carrier = Carrier {
        body_mass: plan.body_mass,
        load_mass: plan.load_mass,
        target_speed: plan.target_speed,
        damping: 1.77,
    };
    ctx.checkpoint()?;
    let (k_max, source) = match plan.k_max {
        Some(k) => (k, "given"),
        None => match cached_k_max(&carrier, plan.ratio) {
            Some(k) => (k, "model"),
            None => return Err(JobFailure::Failed {
                title: "No running gait".into(),
                detail:
                    "the model finds no steady running gait for this carrier and load; give k_max"
                        .into(),
            }),
        },
    };
    ctx.set_progress(0.5);
    let k_min = k_min_for_height(plan.load_mass, G, plan.height);
    let c = Constraints {
        k_min,
        k_max,
        max_pole_mass: plan.max_pole_mass,
        min_safety_factor: plan.min_sf,
        load_mass: plan.load_mass,
        gravity: G,
        poles: plan.poles,
    };
    let rows = design_region(&plan.material, &plan.wall, plan.d_range, GRID_MM, &c);
    let region: Vec<RegionRowDto> = rows
        .iter()
        .map(|r| RegionRowDto {
            outer_diameter_mm: r.outer_diameter_mm,
            wall_thickness_mm: r.wall_thickness_mm,
            length_min: r.length_min,
            length_max: r.length_max,
            limited_by: LimitedByDto {
                length_min: "k_max".into(),
                length_max: r.limited_by_max.into(),
            },
            feasible: r.feasible,
            angular_deflection_at_k_min_deg: angular_deflection(
                plan.height / 2.0,
                r.length_at_k_min / 2.0,
            )
            .to_degrees(),
        })
        .collect();
    let ok: Vec<&RegionRowDto> = region.iter().filter(|r| r.feasible).collect();
    let feasible_d =
        (!ok.is_empty()).then(|| [ok[0].outer_diameter_mm, ok[ok.len() - 1].outer_diameter_mm]);
    let mut advice = Vec::new();
    match feasible_d {
        Some([a, b]) => advice.push(format!(
            "{} poles from {a} to {b} mm across work for {} kg; the length range for each diameter is in `region`.",
            plan.species.name_en, plan.load_mass
        )),
        None => advice.push(format!("No {} pole in {}–{} mm meets all the limits for {} kg.", plan.species.name_en, plan.d_range.0, plan.d_range.1, plan.load_mass)),
    }
    if plan.target_speed < 2.5 {
        advice.push("The model is a running model (it has a flight phase); at walking speeds its K_max is only indicative — prefer the soft end of the range (thesis §7.7.2).".into());
    }
    if plan.poles == 2 {
        advice.push("Two poles side by side: their stiffnesses add, so each may be longer or thinner than a single pole (thesis §7.7.5).".into());
    }
    let mut verdict = None;
    if let Some((section, length, arm, sag)) = plan.pole {
        ctx.checkpoint()?;
        let k_measured = sag.map(|s| plan.load_mass * G / s);
        let j = judge_pole(section, length, arm, &plan.material, &c, k_measured);
        let mut guess = None;
        let peak = steady_peak_force(&carrier, j.k_eff, 1.77, &mut guess);
        let rigid = cached_rigid_peak(&carrier);
        advice.push(match j.verdict {
            Verdict::Good => format!("Your pole is good: it sags {:.0} cm with the load.", j.static_sag * 100.0),
            Verdict::TooStiff => "Your pole is too stiff: it will pass more of the load's bounce to your shoulder. Use a longer or thinner pole, or tie the loads at its very ends.".into(),
            Verdict::TooSoft => "Your pole is too soft: the load would sag too low. Tie the loads closer to your shoulder.".into(),
            Verdict::MayBreak => format!("Your pole may break: its safety factor is {:.1}, below {}. Use a thicker pole or a lighter load.", j.safety_factor, plan.min_sf),
            Verdict::TooHeavy => format!("Your pole weighs {:.1} kg, more than {} kg.", j.mass, plan.max_pole_mass),
        });
        if let Some(a) = j.tie_distance {
            advice.push(format!(
                "Tie each load {:.2} m from your shoulder for a sag of about half your height.",
                a
            ));
        }
        if let (Some(p), Some(r)) = (peak, rigid) {
            advice.push(format!(
                "Expected peak force on the shoulder: {:.0} N, against {:.0} N for a rigid load.",
                p, r
            ));
        }
        verdict = Some(PoleVerdictDto {
            k_eff: j.k_eff,
            static_sag: j.static_sag,
            angular_deflection_deg: j.angular_deflection.to_degrees(),
            bending_stress: j.bending_stress,
            safety_factor: j.safety_factor,
            mass: j.mass,
            tie_distance: j.tie_distance,
            peak_load_force: peak,
            rigid_peak_load_force: rigid,
            verdict: j.verdict.code().into(),
        });
    }
    let svg = region_svg(plan, &region);
    Ok(PoleDesignResult {
        k_min,
        k_max,
        k_max_source: source.into(),
        species: plan.species.clone(),
        feasible: feasible_d.is_some(),
        feasible_diameter_mm: feasible_d,
        region,
        pole: verdict,
        advice,
        region_svg: svg,
    })
}
