//! The core's speed: one stride and a 1000-stride run of the kram preset at
//! rtol 1e-9 (DOP853). The SciPy peer is `benches/scipy_peer.py`
//! (`bash benches/peer.sh` runs both and prints the ratio).
//!
//! The `floor` group measures what no event handling or bookkeeping can go below,
//! in the same run as the stride: `floor/steps-only` takes the stride's own DOP853
//! steps (the same states, tolerances and step-size control: 8 in stance, 2 in
//! flight) with no dense output, no events and no metrics; `floor/rhs-chain` makes
//! the 120 right-hand-side evaluations of those 10 steps (12 per step) one after
//! another, each input depending on the last output, as the stages of a
//! Runge–Kutta step do. Their ratio to `stride/kram/rtol1e-9` is what integration
//! alone costs of a stride.

use biandan::integrate::{OdeSystem, Solver};
use biandan::model::dynamics::{Dynamics, DIM};
use biandan::model::stride::Segment;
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

/// The states at touchdown and lift-off of one settled stride, and its phase ends.
struct StrideEnds {
    touchdown: State,
    liftoff: State,
    t_liftoff: f64,
    t_next: f64,
}

#[derive(Default)]
struct Ends {
    first: Option<(f64, State)>,
    liftoff: Option<(f64, State)>,
    last: f64,
}

impl Observer for Ends {
    fn segment(&mut self, seg: &mut Segment<'_>) {
        let t0 = seg.t0;
        if self.first.is_none() {
            self.first = Some((t0, seg.local_state_at(t0)));
        }
        if seg.phase() == Phase::Flight && self.liftoff.is_none() {
            self.liftoff = Some((t0, seg.local_state_at(t0)));
        }
        self.last = seg.t1;
    }
}

fn stride_ends() -> StrideEnds {
    let mut sim = settled_sim();
    let mut e = Ends::default();
    sim.run_stride(&mut e);
    let (t_td, touchdown) = e.first.expect("a stance segment");
    let (t_lo, liftoff) = e.liftoff.expect("a flight segment");
    StrideEnds {
        touchdown,
        liftoff,
        t_liftoff: t_lo - t_td,
        t_next: e.last - t_td,
    }
}

fn floor(c: &mut Criterion) {
    let p = Preset::KramPoles.params();
    let opts = SimOptions::with_rtol(1e-9).integrator;
    let ends = stride_ends();
    let stance = Dynamics::new(
        p,
        Phase::Stance {
            foot_x: p.leg_length * p.touchdown_angle.cos(),
        },
    );
    let flight = Dynamics::new(p, Phase::Flight);
    let mut g = c.benchmark_group("floor");
    g.bench_function("steps-only", |b| {
        b.iter(|| {
            let mut s = Solver::new(&stance, opts, 0.0, black_box(ends.touchdown));
            let mut n = 0;
            while s.t() < ends.t_liftoff && s.step(&stance).is_ok() {
                n += 1;
            }
            let mut f = Solver::new(&flight, opts, ends.t_liftoff, ends.liftoff);
            while f.t() < ends.t_next && f.step(&flight).is_ok() {
                n += 1;
            }
            black_box((n, *f.y()))
        })
    });
    g.bench_function("rhs-chain", |b| {
        b.iter(|| {
            let y0 = black_box(ends.touchdown);
            let mut y = y0;
            let mut dy = [0.0; DIM];
            for _ in 0..120 {
                stance.rhs(0.0, &y, &mut dy);
                for i in 0..DIM {
                    y[i] = y0[i] + 1e-3 * dy[i];
                }
            }
            black_box(y)
        })
    });
    g.finish();
}

criterion_group!(benches, one_stride, thousand_strides, floor);
criterion_main!(benches);
