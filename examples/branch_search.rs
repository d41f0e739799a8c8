//! Chapter 5's second branch: Newton from many starting guesses (no settling, so
//! unstable gaits are found too) at each K of the ch5 preset (B = 25), listing
//! every distinct period-1 gait.
//!
//! `cargo run --release --example branch_search -- [K …]`
use biandan::analysis::*;
use biandan::model::*;
fn main() {
    let ks: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let ks = if ks.is_empty() {
        vec![12000.0, 13000.0, 13500.0, 13650.0, 14000.0, 15000.0]
    } else {
        ks
    };
    for k in ks {
        let p = Params {
            suspension_stiffness: k,
            suspension_damping: 25.0,
            ..Preset::Ch5Stability.params()
        };
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        let base = Touchdown::chapter4().resolve(&p);
        let opts = FixedPointOptions {
            period: Some(1),
            settle_strides: 0,
            ..FixedPointOptions::default()
        };
        let mut found: Vec<(Vec<f64>, f64)> = Vec::new();
        for iv in 0..8 {
            for id in 0..7 {
                for iy in 0..5 {
                    for iw in 0..3 {
                        let z0 = [
                            1.5 + 0.6 * iv as f64,
                            (6.0 + 4.0 * id as f64).to_radians(),
                            base[2] - 0.08 + 0.04 * iy as f64,
                            -0.4 + 0.4 * iw as f64,
                        ];
                        if let Ok(fp) = find_fixed_point(&map, &z0, &opts, &Silent) {
                            if fp.converged
                                && !found.iter().any(|(z, _)| {
                                    z.iter().zip(&fp.z).all(|(a, b)| (a - b).abs() < 1e-5)
                                })
                            {
                                found.push((fp.z.clone(), fp.max_modulus));
                            }
                        }
                    }
                }
            }
        }
        println!("K = {k}: {} distinct period-1 gaits", found.len());
        for (z, m) in &found {
            println!(
                "   v {:.4} δ {:.3}° y_u {:.5} ẏ_u {:.5}  max|λ| {:.4}",
                z[0],
                z[1].to_degrees(),
                z[2],
                z[3],
                m
            );
        }
    }
}
