//! Raw parallel scaling of the core on this machine: the Figure 4.3 sweep on a
//! rayon pool of 1 and 2 threads, no HTTP, best of 5.
use biandan::analysis::sweep::*;
use biandan::analysis::Silent;
use biandan::model::*;
fn main() {
    let p = Params {
        suspension_damping: 100.0,
        ..Preset::Ch4Energetics.params()
    };
    let ks: Vec<f64> = (0..301).map(|i| i as f64 * 50.0).collect();
    let axis = Axis::parse("suspension_stiffness").unwrap();
    let mut best = [f64::INFINITY; 2];
    for (i, n) in [1usize, 2].iter().enumerate() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(*n)
            .build()
            .unwrap();
        for _ in 0..5 {
            let t = std::time::Instant::now();
            pool.install(|| {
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
            });
            best[i] = best[i].min(t.elapsed().as_secs_f64());
        }
    }
    println!(
        "1 thread {:.3} s, 2 threads {:.3} s, speed-up {:.2}x",
        best[0],
        best[1],
        best[0] / best[1]
    );
}
