//! Parameter sweeps reproduce the shapes of the thesis's figures.

use biandan::analysis::sweep::*;
use biandan::analysis::Silent;
use biandan::model::*;

fn fig_4_3() -> Vec<SweepPoint> {
    let p = Params {
        suspension_damping: 100.0,
        ..Preset::Ch4Energetics.params()
    };
    let ks: Vec<f64> = (0..301).map(|i| i as f64 * 50.0).collect();
    let axis = Axis::parse("suspension_stiffness").unwrap();
    run_sweep(
        &p,
        &Touchdown::chapter4(),
        (&axis, &ks),
        None,
        Mode::Simulate {
            transient: 60,
            measure: 10,
        },
        SimOptions::default(),
        &Silent,
    )
    .unwrap()
}

fn rigid_summary() -> Summary {
    let p = Preset::Ch4Rigid.params();
    let mut sim = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::default()).unwrap();
    let mut rec = vec![];
    stride::run(&mut sim, 70, &mut NoObserver, |r| {
        rec.push(*r);
        true
    });
    summarize(&rec[60..], false).unwrap()
}

#[test]
fn figures_4_3_and_4_4_speed_and_frequency_peak_at_high_k_then_fall_toward_the_rigid_load() {
    let pts = fig_4_3();
    assert_eq!(pts.len(), 301);
    assert!(
        pts.iter().all(|p| p.outcome == PointOutcome::Completed),
        "every point runs"
    );
    let s: Vec<&Summary> = pts.iter().map(|p| p.summary.as_ref().unwrap()).collect();
    let (imax, vmax) = s
        .iter()
        .enumerate()
        .map(|(i, x)| (i, x.avg_speed))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let k_peak = pts[imax].values[0];
    assert!(
        (12000.0..=15000.0).contains(&k_peak),
        "speed peaks at K = {k_peak}"
    );
    // rising up to the peak
    for w in s[1..=imax].windows(2) {
        assert!(
            w[1].avg_speed >= w[0].avg_speed - 1e-3,
            "speed rises with K"
        );
    }
    assert!(
        vmax > s[1].avg_speed + 0.5,
        "a marked rise: {} → {vmax}",
        s[1].avg_speed
    );
    let (ifmax, _) = s
        .iter()
        .enumerate()
        .map(|(i, x)| (i, x.stride_frequency_hz))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(
        (pts[ifmax].values[0] - k_peak).abs() <= 1000.0,
        "frequency peaks with the speed"
    );
    // and beyond the peak both fall back toward the rigid load
    let rigid = rigid_summary();
    let last = s.last().unwrap();
    if imax < 300 {
        assert!(
            last.avg_speed < vmax
                && (last.avg_speed - rigid.avg_speed).abs() < (vmax - rigid.avg_speed).abs()
        );
    }
    assert!(rigid.avg_speed < vmax);
}

#[test]
fn figure_4_7_the_peak_force_is_lowest_at_low_k_and_largest_near_resonance() {
    let pts = fig_4_3();
    let f: Vec<f64> = pts
        .iter()
        .map(|p| p.summary.as_ref().unwrap().peak_load_force)
        .collect();
    let low = f[1];
    assert!((180.0..=230.0).contains(&low), "≈ 200 N at low K: {low}");
    let fmin = f.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        fmin > 190.0 && (low - fmin).abs() < 5.0,
        "the minimum is at low K"
    );
    let fmax = f.iter().copied().fold(0.0, f64::max);
    assert!(
        (700.0..=1000.0).contains(&fmax),
        "≈ 800 N near resonance: {fmax}"
    );
}

#[test]
fn figure_7_15_the_peak_shoulder_force_reaches_1_5_mg_near_1775_n_per_m() {
    let p = Preset::KramPoles.params();
    let ks: Vec<f64> = (0..=40).map(|i| 25.0 + i as f64 * 50.0).collect();
    let axis = Axis::parse("suspension_stiffness").unwrap();
    let pts = run_sweep(
        &p,
        &Touchdown::chapter4(),
        (&axis, &ks),
        None,
        Mode::Orbit { settle: 200 },
        SimOptions::with_rtol(1e-10),
        &Silent,
    )
    .unwrap();
    let mg = 15.0 * 9.81;
    let f: Vec<f64> = pts
        .iter()
        .map(|p| p.summary.as_ref().expect("orbit found").peak_load_force)
        .collect();
    assert!(f[0] > mg && f[0] < 1.02 * mg, "near M g at low K: {}", f[0]);
    for w in f.windows(2) {
        assert!(w[1] >= w[0] - 0.5, "rises with K");
    }
    let i = f.iter().position(|x| *x >= 1.5 * mg).unwrap();
    let (k0, k1, f0, f1) = (ks[i - 1], ks[i], f[i - 1], f[i]);
    let k = k0 + (1.5 * mg - f0) / (f1 - f0) * (k1 - k0);
    assert!((k / 1775.0 - 1.0).abs() < 0.03, "1.5 M g at K = {k}");
}

#[test]
fn two_dimensional_sweeps_are_in_grid_order_and_deterministic() {
    let p = Preset::KramPoles.params();
    let k = Axis::parse("suspension_stiffness").unwrap();
    let b = Axis::parse("suspension_damping").unwrap();
    let ks = [300.0, 600.0, 900.0];
    let bs = [1.77, 50.0];
    let run = || {
        run_sweep(
            &p,
            &Touchdown::chapter4(),
            (&k, &ks),
            Some((&b, &bs)),
            Mode::Simulate {
                transient: 20,
                measure: 5,
            },
            SimOptions::default(),
            &Silent,
        )
        .unwrap()
    };
    let a = run();
    assert_eq!(a.len(), 6);
    assert_eq!(a[1].values, vec![600.0, 1.77]);
    assert_eq!(a[3].values, vec![300.0, 50.0]);
    assert_eq!(a, run());
}

#[test]
fn a_failed_point_never_fails_the_sweep() {
    let p = Preset::Ch5Stability.params();
    let t = Axis::parse("hip_torque.torque").unwrap();
    let pts = run_sweep(
        &p,
        &Touchdown::chapter4(),
        (&t, &[-400.0, 250.0]),
        None,
        Mode::Simulate {
            transient: 30,
            measure: 5,
        },
        SimOptions::default(),
        &Silent,
    )
    .unwrap();
    assert!(matches!(pts[0].outcome, PointOutcome::Fell(_)));
    assert_eq!(pts[1].outcome, PointOutcome::Completed);
    let neg = Axis::parse("suspension_stiffness").unwrap();
    let pts = run_sweep(
        &p,
        &Touchdown::chapter4(),
        (&neg, &[-5.0]),
        None,
        Mode::Simulate {
            transient: 1,
            measure: 1,
        },
        SimOptions::default(),
        &Silent,
    )
    .unwrap();
    assert!(matches!(pts[0].outcome, PointOutcome::Invalid(_)));
}
