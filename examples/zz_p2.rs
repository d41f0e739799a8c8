use biandan::analysis::*;
use biandan::model::*;
fn main() {
    let mk = |tau: f64| Params {
        body_mass: 85.0,
        load_mass: 0.0,
        hip_torque: HipTorque::Constant { torque: tau },
        ..Preset::Ch4Energetics.params()
    };
    let p = mk(197.0);
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
    let opts = FixedPointOptions {
        settle_strides: 3000,
        ..FixedPointOptions::default()
    };
    let fp = find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).unwrap();
    println!(
        "197: period {} max {:.4} z {:?}",
        fp.period, fp.max_modulus, fp.z
    );
    let mut z = fp.z.clone();
    let mut tau = 197.0;
    while tau > 185.0 {
        tau -= 0.25;
        let p = mk(tau);
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        let opts = FixedPointOptions {
            settle_strides: 0,
            period: Some(2),
            max_newton: 60,
            ..FixedPointOptions::default()
        };
        match find_fixed_point(&map, &z, &opts, &Silent) {
            Ok(fp) => {
                let m: Vec<String> = fp
                    .multipliers
                    .iter()
                    .map(|m| format!("{:+.4}{:+.4}i", m.re, m.im))
                    .collect();
                println!(
                    "τ {tau:6.2} conv {} res {:.1e} z [{:.5},{:.4}] m {:?} fail {:?}",
                    fp.converged,
                    fp.residual,
                    fp.z[0],
                    fp.z[1].to_degrees(),
                    m,
                    fp.failure.map(|f| f.reason)
                );
                if !fp.converged {
                    break;
                }
                z = fp.z.clone();
            }
            Err(e) => {
                println!("τ {tau}: {e}");
                break;
            }
        }
    }
}
