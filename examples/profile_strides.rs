//! Runs N strides of the kram preset (for profilers): `cargo run --release --example profile_strides -- 2000`.
use biandan::model::*;
fn main() {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let p = Preset::KramPoles.params();
    let mut sim = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::with_rtol(1e-9)).unwrap();
    let t = std::time::Instant::now();
    let f = stride::run(&mut sim, n, &mut NoObserver, |_| true);
    let dt = t.elapsed();
    let s = sim.solver_stats();
    println!(
        "{n} strides in {dt:?} ({:.2} µs/stride), {:.1} accepted + {:.1} rejected steps and {:.0} rhs evaluations per stride; failure: {f:?}",
        dt.as_secs_f64() * 1e6 / n as f64,
        s.accepted as f64 / n as f64,
        s.rejected as f64 / n as f64,
        s.rhs_evals as f64 / n as f64
    );
}
