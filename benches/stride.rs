//! The core's speed: one stride and a 1000-stride run of the kram preset at
//! rtol 1e-9 (DOP853). The SciPy peer is `benches/scipy_peer.py`
//! (`bash benches/peer.sh` runs both and prints the ratio).

use biandan::model::*;
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn settled_sim() -> Simulation {
    let p = Preset::KramPoles.params();
    let mut sim = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::with_rtol(1e-9)).unwrap();
    for _ in 0..50 {
        sim.run_stride(&mut NoObserver);
    }
    sim
}

fn one_stride(c: &mut Criterion) {
    let base = settled_sim();
    c.bench_function("stride/kram/rtol1e-9", |b| {
        b.iter_batched_ref(
            || base.clone(),
            |sim| black_box(sim.run_stride(&mut NoObserver)),
            criterion::BatchSize::SmallInput,
        )
    });
}

fn thousand_strides(c: &mut Criterion) {
    let p = Preset::KramPoles.params();
    let mut g = c.benchmark_group("run");
    g.sample_size(20);
    g.bench_function("1000-strides/kram/rtol1e-9", |b| {
        b.iter(|| {
            let mut sim =
                Simulation::new(&p, &Touchdown::chapter4(), SimOptions::with_rtol(1e-9)).unwrap();
            let f = stride::run(&mut sim, 1000, &mut NoObserver, |_| true);
            black_box((f, sim.section()))
        })
    });
    g.finish();
}

criterion_group!(benches, one_stride, thousand_strides);
criterion_main!(benches);
