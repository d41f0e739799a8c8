use biandan::analysis::*;
use biandan::model::*;
fn main() {
    let mut tau = 236.0;
    while tau <= 264.0 {
        let p = Params {
            body_mass: 85.0,
            load_mass: 0.0,
            hip_torque: HipTorque::Constant { torque: tau },
            ..Preset::Ch4Energetics.params()
        };
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        for jm in [JacobianMethod::Central, JacobianMethod::ThesisForward] {
            let opts = FixedPointOptions {
                settle_strides: 2000,
                period: Some(1),
                jacobian: jm,
                ..FixedPointOptions::default()
            };
            if let Ok(fp) =
                find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent)
            {
                let m: Vec<String> = fp
                    .multipliers
                    .iter()
                    .map(|m| format!("{:+.4}{:+.4}i", m.re, m.im))
                    .collect();
                print!("τ {tau:5.1} {jm:?} {:?}   ", m);
            }
        }
        println!();
        tau += 2.0;
    }
}
