use biandan::pole::kmax::*;
fn main() {
    let c = Carrier {
        body_mass: 78.8,
        load_mass: 15.0,
        target_speed: 3.0,
        damping: 1.77,
    };
    let t = std::time::Instant::now();
    println!("kmax {:?} in {:?}", k_max(&c, 1.5, 9.81), t.elapsed());
    let mut g = None;
    for k in [25.0, 525.0, 1000.0, 1500.0, 1775.0, 2000.0] {
        println!("K={k}: peak {:?}", steady_peak_force(&c, k, 1.77, &mut g));
    }
}
