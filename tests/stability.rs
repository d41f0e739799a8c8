//! Periodic gaits and their stability against the thesis (chapters 5 and 6).

use biandan::analysis::continuation::{continue_branches, ContinuationOptions};
use biandan::analysis::fixed_point::{jacobian, multipliers};
use biandan::analysis::*;
use biandan::model::*;

/// See tests/model_reference.rs: Table 6.2 came from a loose MATLAB tolerance.
const TABLE_6_2_REL: f64 = 0.002;
const TABLE_6_2_YU: f64 = 0.015;
const TABLE_6_2_VYU: f64 = 0.005;

#[test]
fn table_6_2_fixed_points_are_found_and_stable() {
    let table = [
        (1.77, [3.069, 16.72, 0.62999, 0.05794]),
        (45.0, [3.067, 16.15, 0.634955, 0.027113]),
        (100.0, [3.063, 15.51, 0.652277, -0.04108]),
        (300.0, [3.048, 14.38, 0.62901, -0.31401]),
    ];
    for (b, want) in table {
        let p = Params {
            suspension_damping: b,
            ..Preset::KramPoles.params()
        };
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-11));
        let fp = find_fixed_point(
            &map,
            &Touchdown::chapter4().resolve(&p),
            &FixedPointOptions::default(),
            &Silent,
        )
        .unwrap();
        assert!(fp.converged && fp.period == 1, "B={b}: {fp:?}");
        let z = &fp.z;
        assert!(
            (z[0] / want[0] - 1.0).abs() < TABLE_6_2_REL,
            "B={b} v {}",
            z[0]
        );
        assert!(
            (z[1].to_degrees() / want[1] - 1.0).abs() < TABLE_6_2_REL,
            "B={b} δ {}",
            z[1].to_degrees()
        );
        assert!((z[2] - want[2]).abs() < TABLE_6_2_YU, "B={b} y_u {}", z[2]);
        assert!((z[3] - want[3]).abs() < TABLE_6_2_VYU, "B={b} ẏ_u {}", z[3]);
        assert_eq!(
            fp.stability,
            Stability::Stable,
            "B={b}: max|λ| {}",
            fp.max_modulus
        );
        assert_eq!(fp.multipliers.len(), 4);
    }
}

/// The nontrivial multiplier of the conservative SLIP against an independent
/// finite difference of the 1-D map δ → δ' (at fixed energy the speed at
/// touchdown is fixed, so `P(v, δ) = (v, f(v, δ))` and the multipliers are 1 and
/// ∂f/∂δ).
const CONSERVATIVE_MULTIPLIER_TOL: f64 = 1e-4;

#[test]
fn the_conservative_limit_converges_despite_the_unit_multiplier() {
    let p = Params {
        body_mass: 80.0,
        load_mass: 0.0,
        leg_stiffness: 20000.0,
        leg_damping: 0.0,
        touchdown_angle: 68f64.to_radians(),
        hip_torque: HipTorque::Constant { torque: 0.0 },
        ..Preset::KramPoles.params()
    };
    assert!(p.conservative());
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-12));
    let td = Touchdown {
        speed: 5.0,
        angle: 5f64.to_radians(),
        load_height: None,
        load_velocity: None,
    };
    let fp = find_fixed_point(
        &map,
        &td.resolve(&p),
        &FixedPointOptions {
            tol: 1e-10,
            ..Default::default()
        },
        &Silent,
    )
    .unwrap();
    assert!(fp.converged, "{fp:?}");
    assert_eq!(fp.stability, Stability::Neutral);
    let unit = fp
        .multipliers
        .iter()
        .map(|m| (m.re - 1.0).abs() + m.im.abs())
        .fold(f64::INFINITY, f64::min);
    assert!(unit < 1e-6, "a multiplier at 1: {:?}", fp.multipliers);
    let other = fp
        .multipliers
        .iter()
        .max_by(|a, b| (a.re - 1.0).abs().total_cmp(&(b.re - 1.0).abs()))
        .unwrap();

    // independent: δ → δ' at the fixed point's speed, central difference
    let (v, d) = (fp.z[0], fp.z[1]);
    let h = 1e-4;
    let f = |dd: f64| map.apply(&[v, dd]).unwrap()[1];
    let slope = (f(d + h) - f(d - h)) / (2.0 * h);
    assert!(
        (other.re - slope).abs() < CONSERVATIVE_MULTIPLIER_TOL,
        "multiplier {} vs dδ'/dδ {slope}",
        other.re
    );
}

#[test]
fn central_and_thesis_forward_jacobians_agree_to_the_forward_differences_accuracy() {
    let p = Preset::KramPoles.params();
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-11));
    let fp = find_fixed_point(
        &map,
        &Touchdown::chapter4().resolve(&p),
        &FixedPointOptions::default(),
        &Silent,
    )
    .unwrap();
    let a = jacobian(&map, &fp.z, 1, JacobianMethod::Central).unwrap();
    let b = jacobian(&map, &fp.z, 1, JacobianMethod::ThesisForward).unwrap();
    let ma = fixed_point::multipliers(&a)[0].modulus;
    let mb = fixed_point::multipliers(&b)[0].modulus;
    // forward differences with step 0.01 are first order: agreement to ~1e-2
    assert!((ma - mb).abs() < 2e-2, "{ma} vs {mb}");
}

/// §5.4.1's lumped runner: one 85 kg mass (body and load), the Table 4.1 leg,
/// constant hip torque `tau` (N·m).
fn lumped_runner(tau: f64) -> Params {
    Params {
        body_mass: 85.0,
        load_mass: 0.0,
        hip_torque: HipTorque::Constant { torque: tau },
        ..Preset::Ch4Energetics.params()
    }
}

fn single_mass_torque_continuation() -> continuation::Continuation {
    let p = lumped_runner(300.0);
    let c = ContinuationOptions {
        parameter: "hip_torque.torque".into(),
        start: 300.0,
        stop: 150.0,
        step: 2.0,
        tol: 1e-9,
        max_points: 2000,
        from_seed: false,
        period: 1,
    };
    continue_branches(
        &p,
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &c,
        &Silent,
    )
    .unwrap()
}

#[test]
fn chapter_5_4_1_the_lumped_runner_loses_its_period_one_gait_near_192_n_m() {
    let r = single_mass_torque_continuation();
    assert_eq!(r.branches.len(), 1);
    let b = &r.branches[0];
    // stable from 300 N·m down to about 200 N·m …
    for pt in b.iter().filter(|p| p.value >= 205.0) {
        assert!(pt.stable, "τ = {}: max|λ| {}", pt.value, pt.max_modulus);
    }
    // … where a multiplier leaves through −1 (a period doubling) …
    assert!(
        r.period_doublings
            .iter()
            .any(|pd| (190.0..=205.0).contains(&pd.value)),
        "{:?}",
        r.period_doublings
    );
    // … so the period-1 gait is unstable below 195 N·m (but for a sliver where the
    // multiplier comes back through −1 just before the branch ends at a grazing
    // of the touchdown height, near 183 N·m), and the branch ends before 180 N·m
    assert!(b
        .iter()
        .filter(|p| p.value < 195.0 && p.value > 185.0)
        .all(|p| !p.stable));
    let lowest = b.iter().map(|p| p.value).fold(f64::INFINITY, f64::min);
    assert!(lowest > 180.0 && lowest < 192.0, "branch ends at {lowest}");
    assert!(r.gaps.iter().all(|g| g.value < 192.0));
    // of the torques the thesis compared, 250 N·m is the most stable
    let at = |tau: f64| {
        b.iter()
            .min_by(|a, c| (a.value - tau).abs().total_cmp(&(c.value - tau).abs()))
            .unwrap()
            .max_modulus
    };
    assert!(
        at(250.0) < at(300.0) && at(250.0) < at(200.0),
        "{} {} {}",
        at(200.0),
        at(250.0),
        at(300.0)
    );
}

/// Half the continuation step (2 N·m): the located minimum is a branch point.
const TORQUE_STEP_TOL: f64 = 1.0;

#[test]
fn chapter_5_4_1_the_multiplier_that_goes_unstable_at_low_torque_is_smallest_near_250_n_m() {
    // The lumped runner's 2-D map has one negative and one positive real
    // multiplier along the branch (between 200 and 300 N·m). The negative one is
    // what leaves through −1 at the low-torque end ("becomes unstable towards lower
    // torque values", §5.4.1); its modulus is smallest near τ = 250 N·m, where the
    // thesis says the system is "most stable". The largest modulus, set by the
    // other multiplier above ≈ 225 N·m, is smallest near 222 N·m instead.
    let r = single_mass_torque_continuation();
    let b = &r.branches[0];
    let mut negative = vec![];
    let mut largest = vec![];
    for pt in b.iter().filter(|p| (200.0..=300.0).contains(&p.value)) {
        assert_eq!(pt.multipliers.len(), 2, "τ = {}", pt.value);
        assert!(
            pt.multipliers.iter().all(|m| m.im == 0.0),
            "τ = {}",
            pt.value
        );
        let neg: Vec<f64> = pt
            .multipliers
            .iter()
            .filter(|m| m.re < 0.0)
            .map(|m| m.re)
            .collect();
        assert_eq!(neg.len(), 1, "τ = {}: {:?}", pt.value, pt.multipliers);
        negative.push((pt.value, neg[0].abs()));
        largest.push((pt.value, pt.max_modulus));
    }
    let argmin = |v: &[(f64, f64)]| {
        v.iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .copied()
            .unwrap()
    };
    let (tau_neg, m_neg) = argmin(&negative);
    let (tau_max, m_max) = argmin(&largest);
    assert!(
        (tau_neg - 249.0).abs() <= 3.0 + TORQUE_STEP_TOL,
        "the negative multiplier is smallest at τ = {tau_neg} (|λ| {m_neg})"
    );
    assert!(m_neg < 0.08, "{m_neg}");
    assert!(
        (tau_max - 222.0).abs() <= 3.0 + TORQUE_STEP_TOL,
        "max |λ| is smallest at τ = {tau_max} ({m_max})"
    );
    // the thesis's own Jacobian (forward differences, step 0.01) puts it there too
    let negative_at = |tau: f64| {
        let p = lumped_runner(tau);
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        let opts = FixedPointOptions {
            period: Some(1),
            jacobian: JacobianMethod::ThesisForward,
            ..FixedPointOptions::default()
        };
        let fp =
            find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).unwrap();
        fp.multipliers.iter().find(|m| m.re < 0.0).unwrap().modulus
    };
    let (below, at, above) = (negative_at(240.0), negative_at(249.0), negative_at(258.0));
    assert!(at < below && at < above, "{below} {at} {above}");
}

#[test]
fn chapter_5_4_1_a_period_two_continuation_follows_the_attracting_gait_to_its_grazing() {
    // the same gait as above, followed by pseudo-arclength continuation of P²
    let c = ContinuationOptions {
        parameter: "hip_torque.torque".into(),
        start: 197.0,
        stop: 190.0,
        step: 0.25,
        tol: 1e-9,
        max_points: 500,
        from_seed: false,
        period: 2,
    };
    let r = continue_branches(
        &lumped_runner(197.0),
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &c,
        &Silent,
    )
    .unwrap();
    assert_eq!(r.branches.len(), 1, "{:?}", r.gaps);
    let b = &r.branches[0];
    // a true period-2 orbit: P(z) ≠ z
    let z = &b[0].z;
    let map = ReturnMap::new(lumped_runner(b[0].value), SimOptions::with_rtol(1e-10));
    let pz = map.apply(z).unwrap();
    assert!((pz[0] - z[0]).abs() > 1e-3, "{z:?} {pz:?}");
    assert!(b.iter().all(|p| p.stable && p.max_modulus < 0.7));
    let lowest = b.iter().map(|p| p.value).fold(f64::INFINITY, f64::min);
    assert!((194.6..195.2).contains(&lowest), "ends at {lowest}");
    assert!(r.folds.is_empty());
    assert!(!r.gaps.is_empty());
    assert!(r
        .gaps
        .iter()
        .all(|g| g.value < lowest && g.reason == "fell:apex_below_touchdown"));
}

#[test]
fn resonance_every_stiffness_has_a_gait_or_a_stated_reason() {
    let p = Preset::KramPoles.params();
    let c = ContinuationOptions {
        parameter: "suspension_stiffness".into(),
        start: 2000.0,
        stop: 8000.0,
        step: 50.0,
        tol: 1e-9,
        max_points: 1000,
        from_seed: false,
        period: 1,
    };
    let r = continue_branches(
        &p,
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &c,
        &Silent,
    )
    .unwrap();
    assert!(!r.branches.is_empty());
    // every 50 N/m step of the range is covered by a branch point or a gap
    let mut covered: Vec<f64> = r
        .branches
        .iter()
        .flatten()
        .map(|p| p.value)
        .chain(r.gaps.iter().map(|g| g.value))
        .collect();
    covered.sort_by(f64::total_cmp);
    for w in covered.windows(2) {
        assert!(
            w[1] - w[0] <= 4.0 * 50.0 + 1e-6,
            "hole between {} and {}",
            w[0],
            w[1]
        );
    }
    assert!(covered.first().unwrap() - 2000.0 < 1.0 && 8000.0 - covered.last().unwrap() < 250.0);
    assert!(r.gaps.iter().all(|g| !g.reason.is_empty()));
}

/// Central differences at rtol 1e-12 have error ≈ ∛rtol² ≈ 1e-8 (truncation and
/// integration balanced); the variational Jacobian is exact up to the integration
/// error. 1e-5 (the figure) leaves room, relative to max(|J|, 1).
const MONODROMY_AGREEMENT: f64 = 1e-5;

fn assert_jacobians_agree(label: &str, map: &ReturnMap, z: &[f64], k: u32) {
    let exact = monodromy(map, z, k).unwrap();
    let central = jacobian(map, z, k, JacobianMethod::Central).unwrap();
    let scale = central.amax().max(1.0);
    let diff = (&exact - &central).amax();
    eprintln!("{label}: max diff {diff:e}, scale {scale:e}");
    assert!(
        diff <= MONODROMY_AGREEMENT * scale,
        "{label}: |exact − central| = {diff:e} (scale {scale})\nexact {exact}\ncentral {central}"
    );
}

#[test]
fn the_variational_monodromy_agrees_with_central_differences_to_1e_5() {
    // the two-mass kram runner with velocity feedback (Table 6.2, B = 100), at its gait
    let p = Params {
        suspension_damping: 100.0,
        ..Preset::KramPoles.params()
    };
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-12));
    let fp = find_fixed_point(
        &map,
        &Touchdown::chapter4().resolve(&p),
        &FixedPointOptions::default(),
        &Silent,
    )
    .unwrap();
    assert_jacobians_agree("kram B=100 fixed point", &map, &fp.z, 1);
    // away from the gait, and over three strides
    let z = Touchdown::chapter4().resolve(&p);
    assert_jacobians_agree("kram, chapter 4.1 start, 3 strides", &map, &z, 3);
    // constant torque, a soft suspension (chapter 5)
    let p5 = Preset::Ch5Stability.params();
    let map5 = ReturnMap::new(p5, SimOptions::with_rtol(1e-12));
    assert_jacobians_agree("ch5 start", &map5, &Touchdown::chapter4().resolve(&p5), 1);
    // the lumped single-mass runner of §5.4.1 (2 × 2)
    let p1 = lumped_runner(250.0);
    let map1 = ReturnMap::new(p1, SimOptions::with_rtol(1e-12));
    let z1 = Touchdown::chapter4().resolve(&p1);
    assert_jacobians_agree("single mass", &map1, &z1[..2], 1);
}

#[test]
fn the_variational_monodromy_gives_the_same_multipliers_as_the_fixed_point_search() {
    let p = Params {
        suspension_damping: 45.0,
        ..Preset::KramPoles.params()
    };
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-11));
    let opts = FixedPointOptions::default();
    let fp = find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).unwrap();
    let exact = find_fixed_point(
        &map,
        &Touchdown::chapter4().resolve(&p),
        &FixedPointOptions {
            jacobian: JacobianMethod::Variational,
            ..opts
        },
        &Silent,
    )
    .unwrap();
    assert!((fp.max_modulus - exact.max_modulus).abs() < MONODROMY_AGREEMENT);
}

/// §5.4.1 the thesis's way: iterate the map from its start and see whether the
/// runner settles on a periodic gait. Above ≈ 195.1 N·m it does (period 1 down to
/// ≈ 201, then period 2 after the period doubling); below, it falls. The thesis:
/// "no periodic gait below τ ≈ 192 N·m".
#[test]
fn chapter_5_4_1_iterating_from_the_thesis_start_finds_no_gait_below_about_195_n_m() {
    let settle = |tau: f64| {
        let p = lumped_runner(tau);
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        let opts = FixedPointOptions {
            settle_strides: 2000,
            ..FixedPointOptions::default()
        };
        find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).unwrap()
    };
    for (tau, period) in [(250.0, 1), (204.0, 1), (198.0, 2), (195.5, 2)] {
        let fp = settle(tau);
        assert!(
            fp.converged && fp.period == period && fp.stability == Stability::Stable,
            "τ = {tau}: {:?} period {} {:?}",
            fp.converged,
            fp.period,
            fp.stability
        );
    }
    for tau in [194.5, 192.0, 185.0] {
        let fp = settle(tau);
        assert!(
            !fp.converged && fp.failure.is_some(),
            "τ = {tau}: a gait where the thesis has none"
        );
    }
}

/// §5.4.1: the attracting gait just above the thesis's threshold is the period-2
/// gait born at the period doubling near 198 N·m. Followed down in τ by Newton on
/// `P²` from the settled gait, it stays stable and ends near 194.9 N·m, where the
/// lower of its two flight apexes reaches the touchdown height (a grazing, not a
/// fold: its multipliers stay well inside the unit circle to the end).
#[test]
fn chapter_5_4_1_the_period_two_gait_stays_stable_until_its_apex_grazes_the_touchdown_height() {
    let map_at = |tau: f64| ReturnMap::new(lumped_runner(tau), SimOptions::with_rtol(1e-10));
    let start = map_at(197.0);
    let settled = find_fixed_point(
        &start,
        &Touchdown::chapter4().resolve(&start.params),
        &FixedPointOptions {
            settle_strides: 3000,
            ..FixedPointOptions::default()
        },
        &Silent,
    )
    .unwrap();
    assert!(settled.converged && settled.period == 2, "{settled:?}");
    let mut z = settled.z.clone();
    let newton = FixedPointOptions {
        settle_strides: 0,
        period: Some(2),
        max_newton: 60,
        ..FixedPointOptions::default()
    };
    for tau in [196.0, 195.5, 195.0] {
        let fp = find_fixed_point(&map_at(tau), &z, &newton, &Silent).unwrap();
        assert!(fp.converged, "τ = {tau}: {fp:?}");
        assert!(fp.max_modulus < 0.7, "τ = {tau}: {}", fp.max_modulus);
        z = fp.z.clone();
    }
    let below = find_fixed_point(&map_at(194.75), &z, &newton, &Silent).unwrap();
    assert!(!below.converged);
    assert_eq!(
        below.failure.map(|f| f.reason),
        Some(FailureReason::ApexBelowTouchdown)
    );
}

/// The chapter 5 preset at B = 25: a second, unstable period-1 gait, found by
/// Newton from a guess (iterating the map leaves it), continued in K both ways.
#[test]
fn chapter_5_has_a_second_branch_born_at_a_fold_near_k_3300_and_unstable_up_to_about_14000() {
    use biandan::analysis::continuation::{continue_with_seeds, ContinuationOptions, Seed};
    let base = Params {
        suspension_damping: 25.0,
        ..Preset::Ch5Stability.params()
    };
    let seed = Seed {
        value: 9000.0,
        touchdown: Touchdown::from_section([3.85, 6.7f64.to_radians(), 0.898, -1.84], false),
    };
    let c = ContinuationOptions {
        parameter: "suspension_stiffness".into(),
        start: 2500.0,
        stop: 15000.0,
        step: 100.0,
        tol: 1e-9,
        max_points: 2000,
        from_seed: false,
        period: 1,
    };
    let (r, seed_of) = continue_with_seeds(
        &base,
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &[seed],
        &c,
        &Silent,
    )
    .unwrap();
    let seeded: Vec<usize> = (0..r.branches.len())
        .filter(|&b| seed_of[b] == Some(0))
        .collect();
    assert_eq!(seeded.len(), 2, "one branch toward each end: {seed_of:?}");
    // toward K = 15000: unstable all the way, ending (no convergence) short of 15000
    let up = &r.branches[seeded[0]];
    let k_end = up.last().unwrap().value;
    assert!((13_800.0..14_800.0).contains(&k_end), "ends at {k_end}");
    assert!(up.iter().all(|p| !p.stable), "the upper part is unstable");
    // toward K = 2500: a fold near 3300, where it turns back and is stable for a while
    let down = &r.branches[seeded[1]];
    let folds: Vec<f64> = r
        .folds
        .iter()
        .filter(|f| f.branch == seeded[1])
        .map(|f| f.value)
        .collect();
    assert_eq!(folds.len(), 1, "{folds:?}");
    assert!((3200.0..3450.0).contains(&folds[0]), "fold at {}", folds[0]);
    assert!(down.iter().any(|p| p.stable), "stable beyond the fold");
    let pds: Vec<f64> = r
        .period_doublings
        .iter()
        .filter(|f| f.branch == seeded[1])
        .map(|f| f.value)
        .collect();
    assert!(
        pds.iter().any(|v| (4200.0..4700.0).contains(v)),
        "period doubling near 4450: {pds:?}"
    );
    eprintln!(
        "second branch: fold at K = {:.0}, period doubling at {pds:?}, upper end at K = {k_end:.0}",
        folds[0]
    );
    // the fold is located on the branch, where a real multiplier is +1 (not
    // reported at the next point after it). (The period doubling near 4410 is
    // located the same way, but there two real multipliers near −1 (−1.16 and
    // −0.99) are about to meet, where eigenvalues are so sensitive that the
    // central-difference and exact Jacobians disagree by 0.01–0.02 on them: no
    // check at 1e-3 is meaningful there; the lumped runner's is, below.)
    let fold = r.folds.iter().find(|f| f.branch == seeded[1]).unwrap();
    let p = base.with("suspension_stiffness", fold.value).unwrap();
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
    let j = jacobian(&map, &fold.z, 1, JacobianMethod::Central).unwrap();
    let at_fold = multipliers(&j)
        .iter()
        .filter(|m| m.im == 0.0)
        .map(|m| (m.re - 1.0).abs())
        .fold(f64::INFINITY, f64::min);
    assert!(at_fold < LOCATED_MULTIPLIER_TOL, "|λ − 1| = {at_fold:e}");
}

/// How close to ±1 the critical multiplier is at a located fold or period
/// doubling: the located point is within 1e-4 of a step of the root of the
/// branch's test function, whose forward-difference Jacobian (step √rtol) is
/// itself accurate to ~1e-5; the independent central-difference check adds
/// ~1e-6. (Reported at the next point instead, as before, the error was ~0.03–0.1.)
const LOCATED_MULTIPLIER_TOL: f64 = 1e-3;

#[test]
fn a_period_doubling_is_located_where_a_multiplier_passes_minus_one() {
    // §5.4.1's lumped runner, continued down in τ with steps of 2 N·m (the
    // step grows to 8 N·m on the flat branch): the period-1 gait's negative
    // multiplier is −1.0093 at 201 N·m and −0.9785 at 202 N·m (Newton and
    // central differences, point by point), so the period doubling is at
    // ≈ 201.3 N·m
    let r = single_mass_torque_continuation();
    let pd = r
        .period_doublings
        .iter()
        .find(|pd| (195.0..=210.0).contains(&pd.value))
        .expect("a period doubling near 201 N·m");
    assert!((pd.value - 201.3).abs() < 0.1, "located at {}", pd.value);
    let map = ReturnMap::new(lumped_runner(pd.value), SimOptions::with_rtol(1e-10));
    let j = jacobian(&map, &pd.z, 1, JacobianMethod::Central).unwrap();
    let near = multipliers(&j)
        .iter()
        .filter(|m| m.im == 0.0)
        .map(|m| (m.re + 1.0).abs())
        .fold(f64::INFINITY, f64::min);
    assert!(near < LOCATED_MULTIPLIER_TOL, "|λ + 1| = {near:e}");
}

/// At τ = 195 N·m the period-2 gait of §5.4.1 is so close to falling that a
/// central-difference perturbation of it falls; its multipliers then come from
/// the exact Jacobian instead of being lost.
#[test]
fn a_gait_close_to_falling_still_gets_its_multipliers() {
    let p = lumped_runner(195.0);
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
    let run = |jacobian| {
        let opts = FixedPointOptions {
            settle_strides: 2000,
            jacobian,
            ..FixedPointOptions::default()
        };
        find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).unwrap()
    };
    let central = run(JacobianMethod::Central);
    let exact = run(JacobianMethod::Variational);
    assert!(central.converged && central.period == 2);
    assert!(
        central.max_modulus.is_finite() && central.max_modulus < 1.0,
        "max |λ| = {}",
        central.max_modulus
    );
    assert!((central.max_modulus - exact.max_modulus).abs() < 1e-9);
}
