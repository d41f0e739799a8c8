use biandan::analysis::*;
use biandan::model::*;
fn main() {
    for tau in [196.0, 198.0, 199.0, 200.0, 201.0, 202.0, 203.0, 204.0] {
        let p = Params {
            body_mass: 85.0,
            load_mass: 0.0,
            hip_torque: HipTorque::Constant { torque: tau },
            ..Preset::Ch4Energetics.params()
        };
        let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
        for k in [1u32, 2] {
            let opts = FixedPointOptions {
                period: Some(k),
                settle_strides: 2000,
                ..FixedPointOptions::default()
            };
            let fp =
                find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).unwrap();
            let pz = map.apply(&fp.z).unwrap();
            let moved = (pz[0] - fp.z[0]).abs().max((pz[1] - fp.z[1]).abs());
            println!(
                "τ {tau} period {k}: conv {} z {:?} |P(z)-z| {moved:.2e} mults {:?}",
                fp.converged,
                fp.z,
                fp.multipliers
                    .iter()
                    .map(|m| (m.re, m.im))
                    .collect::<Vec<_>>()
            );
        }
    }
}
