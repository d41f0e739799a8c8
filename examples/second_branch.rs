//! Chapter 5's second branch, followed: the unstable period-1 gait that
//! `branch_search` finds at K = 9000 (ch5 preset, B = 25), continued in K both
//! ways; prints where it ends and why.
//!
//! `cargo run --release --example second_branch`
use biandan::analysis::continuation::{continue_branches, ContinuationOptions};
use biandan::analysis::*;
use biandan::model::*;
fn main() {
    let p = Params {
        suspension_stiffness: 9000.0,
        suspension_damping: 25.0,
        ..Preset::Ch5Stability.params()
    };
    let opts = SimOptions::with_rtol(1e-10);
    let map = ReturnMap::new(p, opts);
    let fo = FixedPointOptions {
        period: Some(1),
        settle_strides: 0,
        ..FixedPointOptions::default()
    };
    let guess = [3.85, 6.7f64.to_radians(), 0.898, -1.84];
    let fp = find_fixed_point(&map, &guess, &fo, &Silent).expect("Newton");
    assert!(fp.converged, "no gait near the guess");
    println!(
        "K = 9000: v {:.4} δ {:.3}° y_u {:.5} ẏ_u {:.5} max|λ| {:.3}",
        fp.z[0],
        fp.z[1].to_degrees(),
        fp.z[2],
        fp.z[3],
        fp.max_modulus
    );
    let td = Touchdown::from_section([fp.z[0], fp.z[1], fp.z[2], fp.z[3]], false);
    for (start, stop) in [(9000.0, 15000.0), (9000.0, 50.0)] {
        let c = ContinuationOptions {
            parameter: "suspension_stiffness".into(),
            start,
            stop,
            step: 50.0,
            tol: 1e-9,
            max_points: 2000,
            from_seed: false,
            period: 1,
        };
        let r = continue_branches(&p, opts, &td, &c, &Silent).expect("continuation");
        let b = &r.branches[0];
        let (first, last) = (&b[0], &b[b.len() - 1]);
        println!(
            "from {start} toward {stop}: {} points on the first branch, K {:.1} → {:.1}",
            b.len(),
            first.value,
            last.value
        );
        println!(
            "   last point: v {:.4} δ {:.3}° y_u {:.5} ẏ_u {:.5} max|λ| {:.3} stable {}",
            last.z[0],
            last.z[1].to_degrees(),
            last.z[2],
            last.z[3],
            last.max_modulus,
            last.stable
        );
        let stable_from = b.iter().find(|q| q.stable).map(|q| q.value);
        println!("   first stable point: {stable_from:?}");
        for f in &r.folds {
            println!("   fold at K {:.1} (branch {})", f.value, f.branch);
        }
        for f in &r.period_doublings {
            println!(
                "   period doubling at K {:.1} (branch {})",
                f.value, f.branch
            );
        }
        for g in r.gaps.iter().take(3) {
            println!("   gap at K {:.1}: {}", g.value, g.reason);
        }
        println!("   {} branches in all", r.branches.len());
    }
}
