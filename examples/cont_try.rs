use biandan::analysis::continuation::*;
use biandan::analysis::Silent;
use biandan::model::*;
fn show(name: &str, r: &Continuation, t: std::time::Duration) {
    println!(
        "== {name}: {} branches, {} folds, {} PD, {} gaps in {:?}",
        r.branches.len(),
        r.folds.len(),
        r.period_doublings.len(),
        r.gaps.len(),
        t
    );
    for (i, b) in r.branches.iter().enumerate() {
        let best = b
            .iter()
            .min_by(|a, c| a.max_modulus.total_cmp(&c.max_modulus))
            .unwrap();
        println!(
            "  branch {i}: {} pts, {:.1} → {:.1}, min|λ| {:.3} at {:.1}",
            b.len(),
            b[0].value,
            b.last().unwrap().value,
            best.max_modulus,
            best.value
        );
    }
    for f in &r.folds {
        println!("  fold at {:.2} (branch {})", f.value, f.branch);
    }
    for f in &r.period_doublings {
        println!("  PD at {:.2} (branch {})", f.value, f.branch);
    }
    for g in r.gaps.iter().take(6) {
        println!("  gap {:.1}: {}", g.value, g.reason);
    }
}
fn main() {
    let p = Params {
        body_mass: 85.0,
        load_mass: 0.0,
        hip_torque: HipTorque::Constant { torque: 300.0 },
        ..Preset::Ch4Energetics.params()
    };
    let t = std::time::Instant::now();
    let r = continue_branches(
        &p,
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &ContinuationOptions {
            parameter: "hip_torque.torque".into(),
            start: 300.0,
            stop: 150.0,
            step: 2.0,
            tol: 1e-9,
            max_points: 2000,
        },
        &Silent,
    )
    .unwrap();
    show("tau 300→150 single mass", &r, t.elapsed());
    for pt in &r.branches[0] {
        println!(
            "    tau {:.1}: |λ| {:.3} mults {:?} z {:.4} {:.3}",
            pt.value,
            pt.max_modulus,
            pt.multipliers
                .iter()
                .map(|m| (
                    (m.re * 1000.0).round() / 1000.0,
                    (m.im * 1000.0).round() / 1000.0
                ))
                .collect::<Vec<_>>(),
            pt.z[0],
            pt.z[1].to_degrees()
        );
    }
    let p = Preset::KramPoles.params();
    let t = std::time::Instant::now();
    let r = continue_branches(
        &p,
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &ContinuationOptions {
            parameter: "suspension_stiffness".into(),
            start: 100.0,
            stop: 8000.0,
            step: 25.0,
            tol: 1e-9,
            max_points: 2000,
        },
        &Silent,
    )
    .unwrap();
    show("kram K 100→8000", &r, t.elapsed());
    let p = Params {
        suspension_damping: 25.0,
        ..Preset::Ch5Stability.params()
    };
    let t = std::time::Instant::now();
    let r = continue_branches(
        &p,
        SimOptions::with_rtol(1e-10),
        &Touchdown::chapter4(),
        &ContinuationOptions {
            parameter: "suspension_stiffness".into(),
            start: 50.0,
            stop: 15000.0,
            step: 50.0,
            tol: 1e-9,
            max_points: 3000,
        },
        &Silent,
    )
    .unwrap();
    show("ch5 K 50→15000 B=25", &r, t.elapsed());
}
#[allow(dead_code)]
fn detail() {}
