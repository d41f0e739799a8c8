//! The Rust side of `benches/peer.sh`: the touchdown state after N strides of the
//! kram preset (rtol = atol = 1e-9, DOP853) and the time per stride (best of 20 runs).
use biandan::model::*;
fn main() {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20);
    let p = Preset::KramPoles.params();
    let mut best = f64::INFINITY;
    let mut z = [0.0; 4];
    let mut t_end = 0.0;
    for _ in 0..20 {
        let t = std::time::Instant::now();
        let mut sim =
            Simulation::new(&p, &Touchdown::chapter4(), SimOptions::with_rtol(1e-9)).unwrap();
        let f = stride::run(&mut sim, n, &mut NoObserver, |_| true);
        assert!(f.is_none());
        best = best.min(t.elapsed().as_secs_f64());
        z = sim.section();
        t_end = sim.time();
    }
    println!(
        r#"{{"strides": {n}, "section": [{}, {}, {}, {}], "time": {t_end}, "us_per_stride": {}}}"#,
        z[0],
        z[1],
        z[2],
        z[3],
        best * 1e6 / n as f64
    );
}
