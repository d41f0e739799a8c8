use biandan::integrate::*;
use biandan::model::dynamics::*;
use biandan::model::*;
fn main() {
    let p = Preset::KramPoles.params();
    let z = Touchdown::chapter4().resolve(&p);
    let s0 = Simulation::state_from_section(&p, z);
    let sys = Dynamics::new(
        p,
        Phase::Stance {
            foot_x: p.leg_length * p.touchdown_angle.cos(),
        },
    );
    let mut s = Solver::new(
        &sys,
        Options {
            rtol: 1e-9,
            atol: 1e-9,
            controlled: 6,
            ..Options::default()
        },
        0.0,
        s0,
    );
    println!("hinit {:e}", s.next_step_size());
    for _ in 0..25 {
        s.step(&sys).unwrap();
        print!("{:.2e} ", s.t() - s.t_prev());
        if s.t() > 0.25 {
            break;
        }
    }
    println!("\n{:?}", s.stats());
    let sysf = Dynamics::new(p, Phase::Flight);
    let y = *s.y();
    let mut f = Solver::new(
        &sysf,
        Options {
            rtol: 1e-9,
            atol: 1e-9,
            controlled: 6,
            ..Options::default()
        },
        0.25,
        y,
    );
    println!("flight hinit {:e}", f.next_step_size());
    for _ in 0..15 {
        f.step(&sysf).unwrap();
        print!("{:.2e} ", f.t() - f.t_prev());
        if f.t() > 0.3 {
            break;
        }
    }
    println!();
}
