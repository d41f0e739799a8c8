//! Pole design against chapter 7 of the thesis.

use biandan::pole::beam::*;
use biandan::pole::design::*;
use biandan::pole::kmax::{k_max, Carrier};
use biandan::pole::species::{species, WallRule};
use proptest::prelude::*;

const G: f64 = 9.81;

fn constraints(k_max: f64) -> Constraints {
    Constraints {
        k_min: k_min_for_height(15.0, G, 1.6),
        k_max,
        max_pole_mass: 2.0,
        min_safety_factor: 2.0,
        load_mass: 15.0,
        gravity: G,
        poles: 1,
    }
}

#[test]
fn k_max_from_the_model_is_within_2_percent_of_1775_n_per_m() {
    let c = Carrier {
        body_mass: 78.8,
        load_mass: 15.0,
        target_speed: 3.0,
        damping: 1.77,
    };
    let k = k_max(&c, 1.5, G).unwrap();
    assert!((k / 1775.0 - 1.0).abs() < 0.02, "K_max = {k}");
}

#[test]
fn k_min_for_a_1_6_m_carrier_is_183_9_n_per_m() {
    assert!((k_min_for_height(15.0, G, 1.6) - 183.9375).abs() < 1e-9);
}

#[test]
fn kao_zhu_region_matches_figure_7_8() {
    let kz = species("kao_zhu").unwrap();
    let rows = design_region(
        &kz.material,
        &kz.wall,
        (30.0, 46.0),
        0.5,
        &constraints(1775.0),
    );
    let at = |d: f64| {
        rows.iter()
            .find(|r| (r.outer_diameter_mm - d).abs() < 1e-9)
            .unwrap()
    };
    let r30 = at(30.0);
    assert!(
        (r30.length_min - 2.36).abs() < 0.01,
        "L_min {}",
        r30.length_min
    );
    assert_eq!(r30.limited_by_max, "safety_factor");
    assert!(
        (r30.length_max - 4.1).abs() < 0.02,
        "L_max {}",
        r30.length_max
    );
    for r in &rows {
        if r.outer_diameter_mm <= 39.0 {
            assert!(r.feasible, "{} mm should work", r.outer_diameter_mm);
        }
        if r.outer_diameter_mm >= 39.5 {
            assert!(!r.feasible, "{} mm should not", r.outer_diameter_mm);
        }
    }
    assert_eq!(at(39.5).limited_by_max, "pole_mass");
    // the K_min boundary at 30 mm: sag 0.8 m over half of L(K_min)
    let theta = angular_deflection(0.8, r30.length_at_k_min / 2.0).to_degrees();
    assert!((theta - 18.0).abs() < 0.5, "{theta}°");
}

#[test]
fn mao_zhu_leaves_at_most_a_sliver_near_45_mm_and_4_m() {
    let mz = species("mao_zhu").unwrap();
    let rows = design_region(
        &mz.material,
        &mz.wall,
        (45.0, 86.0),
        0.5,
        &constraints(1775.0),
    );
    let ok: Vec<_> = rows.iter().filter(|r| r.feasible).collect();
    assert!(ok.len() <= 3, "{} feasible diameters", ok.len());
    for r in ok {
        assert!(r.outer_diameter_mm < 46.5);
        assert!(
            (r.length_min - 4.0).abs() < 0.3 && (r.length_max - 4.0).abs() < 0.3,
            "{r:?}"
        );
    }
}

#[test]
fn e4_wall_thickness_grows_with_diameter() {
    let kz = species("kao_zhu").unwrap().wall;
    assert!((kz.wall_mm(30.0) - 3.0).abs() < 1e-12);
    assert!(kz.wall_mm(46.0) > kz.wall_mm(30.0));
    let mz = species("mao_zhu").unwrap().wall;
    assert!((mz.wall_mm(45.0) - 4.35).abs() < 1e-12);
    // as printed, D = 0.31 t − 6.3, i.e. t = (D + 6.3)/0.31: 117 mm of wall on a
    // 30 mm pole — no section exists, so the region would be empty
    let printed = WallRule::Linear {
        slope: 1.0 / 0.31,
        intercept_mm: 6.3 / 0.31,
    };
    let kzm = species("kao_zhu").unwrap().material;
    assert!(design_region(&kzm, &printed, (30.0, 46.0), 0.5, &constraints(1775.0)).is_empty());
}

#[test]
fn e5_length_limits_use_k_eff_unhalved() {
    let s = WallRule::Linear {
        slope: 0.31,
        intercept_mm: -6.3,
    }
    .section(30.0);
    let pole = Pole {
        section: s,
        length: 1.0,
        modulus: 20.6e9,
    };
    let l = length_for_stiffness(pole.ei(), 1775.0);
    let back = Pole { length: l, ..pole }.k_eff();
    assert!((back - 1775.0).abs() < 1e-6);
    assert!(
        (l - 2.36).abs() < 0.01,
        "with halving it would be {}",
        length_for_stiffness(pole.ei(), 2.0 * 1775.0)
    );
}

#[test]
fn a_30_mm_kao_zhu_of_3_m_is_good_and_a_short_one_is_too_stiff() {
    let kz = species("kao_zhu").unwrap();
    let s = kz.wall.section(30.0);
    let c = constraints(1775.0);
    let j = judge_pole(s, 3.0, 1.5, &kz.material, &c, None);
    assert_eq!(j.verdict, Verdict::Good, "{j:?}");
    let short = judge_pole(s, 1.8, 0.9, &kz.material, &c, None);
    assert_eq!(short.verdict, Verdict::TooStiff);
    let long = judge_pole(s, 6.0, 3.0, &kz.material, &c, None);
    assert_eq!(long.verdict, Verdict::MayBreak, "σ grows with the arm");
    // a measured sag of 0.5 m: K = M g / 0.5
    let m = judge_pole(s, 3.0, 1.5, &kz.material, &c, Some(15.0 * G / 0.5));
    assert!((m.static_sag - 0.5).abs() < 1e-12);
    // stiffer than the target even at the ends: tie at the ends
    assert!((j.tie_distance.unwrap() - 1.5).abs() < 1e-12);
    // a pole too soft at its ends (a 4 m pole of a 5 GPa material): tie closer,
    // at the target stiffness
    let weak = biandan::pole::species::Material {
        modulus: (5e9, 5e9),
        ..kz.material
    };
    let soft = judge_pole(s, 4.0, 2.0, &weak, &c, None);
    assert_eq!(soft.verdict, Verdict::TooSoft, "{soft:?}");
    let a = soft.tie_distance.unwrap();
    assert!(a < 2.0);
    let k = Pole {
        section: s,
        length: 4.0,
        modulus: 5e9,
    }
    .k_at(a);
    assert!((k / soft.k_target - 1.0).abs() < 1e-9);
}

#[test]
fn two_poles_double_the_stiffness() {
    let kz = species("kao_zhu").unwrap();
    let s = kz.wall.section(32.0);
    let c1 = constraints(1775.0);
    let c2 = Constraints { poles: 2, ..c1 };
    let a = judge_pole(s, 3.0, 1.5, &kz.material, &c1, None);
    let b = judge_pole(s, 3.0, 1.5, &kz.material, &c2, None);
    assert!((b.k_eff / a.k_eff - 2.0).abs() < 1e-12);
    assert!((b.mass / a.mass - 2.0).abs() < 1e-12);
}

proptest! {
    #[test]
    fn k_eff_falls_with_length(d in 10.0..100.0f64, frac in 0.05..0.5f64, l in 0.5..8.0f64, dl in 0.01..2.0f64, e in 1e9..5e10f64) {
        let s = Section { outer: d / 1000.0, wall: frac * d / 1000.0 };
        let a = Pole { section: s, length: l, modulus: e }.k_eff();
        let b = Pole { section: s, length: l + dl, modulus: e }.k_eff();
        prop_assert!(b < a);
    }

    #[test]
    fn the_tie_distance_for_a_stiffness_gives_it_back(d in 10.0..100.0f64, frac in 0.05..0.5f64, k in 10.0..1e5f64, e in 1e9..5e10f64) {
        let p = Pole { section: Section { outer: d / 1000.0, wall: frac * d / 1000.0 }, length: 4.0, modulus: e };
        let a = p.tie_distance_for(k);
        prop_assert!((p.k_at(a) / k - 1.0).abs() < 1e-12);
    }
}
