//! Our integrator against an independent one on the real model: diffsol (dev-only),
//! its Tsitouras 5(4) pair with its own root finding on the same events, stride by
//! stride, against our DOP853 — the final touchdown state of a 20-stride run agrees
//! to 1e-7.

use biandan::integrate::OdeSystem;
use biandan::model::dynamics::{stance_forces, Dynamics, Phase, State, DIM, VY, Y};
use biandan::model::*;
use diffsol::{NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, Vector};

type M = NalgebraMat<f64>;

/// Both solvers at this tolerance.
const RTOL: f64 = 1e-10;
const ATOL: f64 = 1e-12;
/// The figure for the final state (max-norm, relative to max(|z|, 1)).
const AGREEMENT: f64 = 1e-7;

/// Integrates one phase with diffsol from `(t0, s0)` until `g` falls through zero.
fn diffsol_phase(sys: Dynamics, t0: f64, s0: State, g: impl Fn(&[f64]) -> f64) -> (f64, State) {
    let problem = OdeBuilder::<M>::new()
        .t0(t0)
        .h0(1e-4)
        .rtol(RTOL)
        .atol([ATOL; DIM])
        .rhs(move |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
            let mut s = [0.0; DIM];
            s.copy_from_slice(x);
            let mut ds = [0.0; DIM];
            sys.rhs(t, &s, &mut ds);
            y.copy_from_slice(&ds);
        })
        .init(
            move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&s0),
            DIM,
        )
        .root(
            move |x: &[f64], _p: &[f64], _t: f64, y: &mut [f64]| y[0] = g(x),
            1,
        )
        .build()
        .expect("the problem builds");
    let mut solver = problem.tsit45().expect("the solver starts");
    loop {
        match solver.step().expect("diffsol steps") {
            OdeSolverStopReason::RootFound(t, _) => {
                let v = solver.interpolate(t).expect("interpolates");
                let mut s = [0.0; DIM];
                s.copy_from_slice(&v.clone_as_vec());
                // a rising crossing (the body climbing back through the touchdown
                // height after lift-off below it) is not the event: go on
                let rising = s[VY] > 0.0 && matches!(sys.phase, Phase::Flight);
                if !rising {
                    return (t, s);
                }
            }
            _ => assert!(solver.state().t - t0 < 10.0, "no event within 10 s"),
        }
    }
}

/// 20 strides from the chapter 4.1 start with diffsol; the final section point.
fn diffsol_strides(p: &Params, n: u32) -> [f64; 4] {
    let foot_x = p.leg_length * p.touchdown_angle.cos();
    let y_td = p.touchdown_height();
    let mut z = Touchdown::chapter4().resolve(p);
    let mut t = 0.0;
    let pp = *p;
    for _ in 0..n {
        let s0 = Simulation::state_from_section(p, z);
        let stance = Dynamics::new(*p, Phase::Stance { foot_x });
        let (t_lo, s_lo) = diffsol_phase(stance, t, s0, move |x: &[f64]| {
            let mut s = [0.0; DIM];
            s.copy_from_slice(x);
            stance_forces(&pp, foot_x, &s).vertical_grf()
        });
        let flight = Dynamics::new(*p, Phase::Flight);
        let (t_td, s_td) = diffsol_phase(flight, t_lo, s_lo, move |x: &[f64]| x[Y] - y_td);
        z = Simulation::section_of(p, &s_td);
        t = t_td;
    }
    z
}

fn ours(p: &Params, n: u32) -> [f64; 4] {
    let mut opts = SimOptions::with_rtol(RTOL);
    opts.integrator.atol = ATOL;
    let mut sim = Simulation::new(p, &Touchdown::chapter4(), opts).unwrap();
    for _ in 0..n {
        assert!(matches!(
            sim.run_stride(&mut NoObserver),
            StrideOutcome::Completed(_)
        ));
    }
    sim.section()
}

#[test]
fn twenty_strides_agree_with_diffsol_to_1e_7() {
    for (label, p) in [
        ("kram-poles, B = 1.77", Preset::KramPoles.params()),
        ("ch4-energetics", Preset::Ch4Energetics.params()),
    ] {
        let a = ours(&p, 20);
        let b = diffsol_strides(&p, 20);
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
            .fold(0.0, f64::max);
        eprintln!("{label}: ours {a:?}, diffsol {b:?}, max rel diff {diff:e}");
        assert!(diff <= AGREEMENT, "{label}: {diff:e}");
    }
}
