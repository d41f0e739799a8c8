//! §5.4.1 by simulation: the lumped 85 kg runner (Table 4.1 leg) from the chapter
//! 4.1 start at each constant torque — does it settle on a periodic gait (and of
//! which period), or fall? The thesis found gaits by iterating the map this way.
//!
//! `cargo run --release --example torque_scan -- [from] [to] [step]`
use biandan::analysis::*;
use biandan::model::*;
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let (from, to, step) = (
        a.first().copied().unwrap_or(210.0),
        a.get(1).copied().unwrap_or(170.0),
        a.get(2).copied().unwrap_or(1.0),
    );
    let mut tau = from;
    while (step > 0.0 && tau >= to) || (step < 0.0 && tau <= to) {
        let p = Params {
            body_mass: 85.0,
            load_mass: 0.0,
            hip_torque: HipTorque::Constant { torque: tau },
            ..Preset::Ch4Energetics.params()
        };
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        let opts = FixedPointOptions {
            settle_strides: 2000,
            ..FixedPointOptions::default()
        };
        match find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent) {
            Ok(fp) => println!(
                "τ = {tau:6.1}: converged {} period {} max|λ| {:.4} {:?} outcome {:?}",
                fp.converged, fp.period, fp.max_modulus, fp.stability, fp.failure
            ),
            Err(e) => println!("τ = {tau:6.1}: {e}"),
        }
        tau -= step;
    }
}
