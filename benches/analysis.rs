//! Analysis speed: a 300-point continuation of the kram preset in K, and a
//! 100 × 100 basin with at most 60 strides per cell, on a 2-thread pool.

use biandan::analysis::basin::{basin, BasinOptions, Field};
use biandan::analysis::continuation::{continue_branches, ContinuationOptions};
use biandan::analysis::{ReturnMap, Silent};
use biandan::model::*;
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn continuation_300(c: &mut Criterion) {
    let p = Preset::KramPoles.params();
    // 300 nominal steps over 25–3000 N/m (the stable branch below resonance)
    let opts = ContinuationOptions {
        parameter: "suspension_stiffness".into(),
        start: 25.0,
        stop: 3000.0,
        step: (3000.0 - 25.0) / 300.0,
        tol: 1e-9,
        max_points: 1300,
        from_seed: false,
        period: 1,
    };
    let mut g = c.benchmark_group("analysis");
    g.sample_size(10);
    g.bench_function("continuation/kram/K25-3000/300-steps", |b| {
        b.iter(|| {
            let r = continue_branches(
                &p,
                SimOptions::with_rtol(1e-10),
                &Touchdown::chapter4(),
                &opts,
                &Silent,
            )
            .unwrap();
            black_box(r.branches.iter().map(|b| b.len()).sum::<usize>())
        })
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let q = Params {
        suspension_damping: 100.0,
        ..p
    };
    let map = ReturnMap::new(q, SimOptions::with_rtol(1e-9));
    let z = Touchdown::chapter4().resolve(&q);
    let xs: Vec<f64> = (0..100).map(|i| 2.0 + i as f64 * 0.02).collect();
    let ys: Vec<f64> = (0..100).map(|i| 5.0 + i as f64 * 0.2).collect();
    g.bench_function("basin/100x100/60-strides/2-threads", |b| {
        b.iter(|| {
            pool.install(|| {
                black_box(
                    basin(
                        &map,
                        &z,
                        Field::Speed,
                        &xs,
                        Field::AngleDeg,
                        &ys,
                        &BasinOptions::default(),
                        &Silent,
                    )
                    .unwrap(),
                )
            })
        })
    });
    g.finish();
}

criterion_group!(benches, continuation_300);
criterion_main!(benches);
