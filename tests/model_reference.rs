//! The dynamics core against the thesis's reference results (MODEL.md,
//! "Reference results") and against itself (energy, events, convergence).

use biandan::integrate::{Direction, Method, OdeSystem, Options, Solver};
use biandan::model::dynamics::{mechanical_energy, Phase, DIM, Y};
use biandan::model::*;

/// Table 6.2 was computed by MATLAB at loose tolerance (MODEL.md): v and δ are
/// compared within 0.2 %, y_u within 0.015 m and ẏ_u within 0.005 m/s.
const TABLE_6_2_REL: f64 = 0.002;
const TABLE_6_2_YU: f64 = 0.015;
const TABLE_6_2_VYU: f64 = 0.005;
/// The touchdown state is "steady" once a stride changes it by less than this
/// (m/s, rad, m, m/s): far below the table's precision.
const SETTLED: f64 = 1e-9;

fn settle(p: &Params, max_strides: u32) -> (Simulation, Vec<StrideRecord>) {
    let mut sim = Simulation::new(p, &Touchdown::chapter4(), SimOptions::with_rtol(1e-9)).unwrap();
    let mut recent: Vec<StrideRecord> = Vec::new();
    for _ in 0..max_strides {
        match sim.run_stride(&mut NoObserver) {
            StrideOutcome::Completed(r) => {
                let dz = r
                    .touchdown
                    .iter()
                    .zip(r.next_touchdown.iter())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                recent.push(r);
                if recent.len() > 20 {
                    recent.remove(0);
                }
                if dz < SETTLED && recent.len() == 20 {
                    return (sim, recent);
                }
            }
            StrideOutcome::Failed(f) => panic!("gait failed: {f:?}"),
        }
    }
    panic!(
        "did not settle in {max_strides} strides: {:?}",
        sim.section()
    );
}

#[test]
fn table_6_2_fixed_points_are_reached_by_simulation() {
    let table = [
        (1.77, [3.069, 16.72, 0.62999, 0.05794]),
        (45.0, [3.067, 16.15, 0.634955, 0.027113]),
        (100.0, [3.063, 15.51, 0.652277, -0.04108]),
        (300.0, [3.048, 14.38, 0.62901, -0.31401]),
    ];
    for (b, want) in table {
        let p = Params {
            suspension_damping: b,
            ..Preset::KramPoles.params()
        };
        let (sim, _) = settle(&p, 5000);
        let z = sim.section();
        let got = [z[0], z[1].to_degrees(), z[2], z[3]];
        assert!(
            (got[0] / want[0] - 1.0).abs() < TABLE_6_2_REL,
            "B={b}: v {} vs {}",
            got[0],
            want[0]
        );
        assert!(
            (got[1] / want[1] - 1.0).abs() < TABLE_6_2_REL,
            "B={b}: δ {} vs {}",
            got[1],
            want[1]
        );
        assert!(
            (got[2] - want[2]).abs() < TABLE_6_2_YU,
            "B={b}: y_u {} vs {}",
            got[2],
            want[2]
        );
        assert!(
            (got[3] - want[3]).abs() < TABLE_6_2_VYU,
            "B={b}: ẏ_u {} vs {}",
            got[3],
            want[3]
        );
    }
}

#[test]
fn chapter_7_compliant_poles_keep_the_shoulder_force_near_the_load_weight() {
    let p = Preset::KramPoles.params();
    let (_, recent) = settle(&p, 5000);
    let s = summarize(&recent, false).unwrap();
    assert!(
        s.min_load_force > 125.0 && s.peak_load_force < 175.0,
        "force band {}–{}",
        s.min_load_force,
        s.peak_load_force
    );
    assert!(
        (430.0..=445.0).contains(&s.hip_torque_max),
        "feedback torque peak {}",
        s.hip_torque_max
    );

    let rigid = Params {
        suspension_stiffness: 500_000.0,
        suspension_damping: 5450.0,
        ..p
    };
    let (_, rr) = settle(&rigid, 5000);
    let sr = summarize(&rr, false).unwrap();
    let ratio = sr.peak_load_force / s.peak_load_force;
    assert!(
        (1.8..=2.3).contains(&ratio),
        "rigid/compliant peak ratio {ratio}"
    );
}

/// Energy is conserved to this relative error at rtol 1e-12 over 100 strides.
const ENERGY_REL: f64 = 1e-9;

struct EnergyWatch {
    e0: Option<f64>,
    worst: f64,
}
impl Observer for EnergyWatch {
    fn start(&mut self, _t: f64, s: &State, phase: Phase, p: &Params) {
        self.e0 = Some(mechanical_energy(p, phase, s));
    }
    fn segment(&mut self, seg: &mut biandan::model::stride::Segment<'_>) {
        let p = *seg.params();
        let phase = seg.phase();
        let s = seg.local_state_at(seg.t1);
        let e = mechanical_energy(&p, phase, &s);
        let e0 = self.e0.unwrap();
        self.worst = self.worst.max(((e - e0) / e0).abs());
    }
}

#[test]
fn stance_and_flight_conserve_energy_without_torque_or_damping() {
    // a conservative SLIP that keeps running: a steeper leg and a stiffer spring
    let p = Params {
        leg_damping: 0.0,
        suspension_damping: 0.0,
        hip_torque: HipTorque::Constant { torque: 0.0 },
        leg_stiffness: 20000.0,
        touchdown_angle: 65f64.to_radians(),
        ..Preset::KramPoles.params()
    };
    let td = Touchdown {
        speed: 6.0,
        angle: 5f64.to_radians(),
        load_height: None,
        load_velocity: None,
    };
    let mut opts = SimOptions::with_rtol(1e-12);
    opts.integrator.atol = 1e-14;
    let mut sim = Simulation::new(&p, &td, opts).unwrap();
    let mut w = EnergyWatch {
        e0: None,
        worst: 0.0,
    };
    let mut done = 0;
    let fail = stride::run(&mut sim, 100, &mut w, |_| {
        done += 1;
        true
    });
    assert_eq!(done, 100, "only {done} strides before {fail:?}");
    assert!(w.worst < ENERGY_REL, "relative energy drift {}", w.worst);
}

/// A cosine crosses zero at π/2: the located event must be this close (s).
const EVENT_TIME_TOL: f64 = 1e-10;

struct Oscillator;
impl OdeSystem<2> for Oscillator {
    fn rhs(&self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
}

#[test]
fn events_are_located_to_1e_10_seconds_at_rtol_1e_10() {
    for method in [Method::Dopri5, Method::Dop853] {
        let opts = Options {
            method,
            rtol: 1e-10,
            atol: 1e-12,
            ..Options::default()
        };
        let mut s = Solver::new(&Oscillator, opts, 0.0, [1.0, 0.0]);
        let mut found = None;
        for _ in 0..10_000 {
            let g0 = s.y_prev()[0];
            let before = s.y()[0];
            s.step(&Oscillator).unwrap();
            let after = s.y()[0];
            let _ = g0;
            if Direction::Falling.crossed(before, after) {
                found = Some(s.locate(&Oscillator, before, after, |_, y| y[0]).0);
                break;
            }
        }
        let t = found.expect("no crossing");
        assert!(
            (t - std::f64::consts::FRAC_PI_2).abs() < EVENT_TIME_TOL,
            "{method:?}: {t}"
        );
    }
}

/// Evaluations allowed for the event below: its step is 0.31 s, so bisection
/// needs 48 halvings to reach the tolerance (1.4e-15 s), and the safeguard halves
/// the bracket at least every 4 iterations: 192, plus the few it takes to start.
/// Regula falsi alone (Anderson–Björck included) runs into the 300-iteration cap.
const MULTIPLE_ROOT_EVALUATIONS: usize = 200;

#[test]
fn an_event_at_a_multiple_root_is_located_within_the_bisection_bound() {
    // y⁹ is flat at its root (a root of order 9): secant steps creep towards it
    let opts = Options {
        rtol: 1e-10,
        atol: 1e-12,
        ..Options::default()
    };
    let mut s = Solver::new(&Oscillator, opts, 0.0, [1.0, 0.0]);
    let g = |y: &[f64; 2]| y[0].powi(9);
    for _ in 0..10_000 {
        let before = g(s.y());
        s.step(&Oscillator).unwrap();
        let after = g(s.y());
        if Direction::Falling.crossed(before, after) {
            let mut evaluations = 0;
            let (t, _) = s.locate(&Oscillator, before, after, |_, y| {
                evaluations += 1;
                g(y)
            });
            assert!(
                (t - std::f64::consts::FRAC_PI_2).abs() < EVENT_TIME_TOL,
                "{t}"
            );
            assert!(evaluations <= MULTIPLE_ROOT_EVALUATIONS, "{evaluations}");
            return;
        }
    }
    panic!("no crossing");
}

/// |vertical ground reaction| at the located lift-off (N).
const LIFTOFF_GRF_TOL: f64 = 1e-8;

#[test]
fn liftoff_is_located_where_the_vertical_ground_reaction_vanishes() {
    let p = Preset::KramPoles.params();
    let mut sim =
        Simulation::new(&p, &Touchdown::chapter4(), SimOptions::with_rtol(1e-10)).unwrap();
    stride::run(&mut sim, 30, &mut NoObserver, |r| {
        assert!(
            r.liftoff_grf.abs() <= LIFTOFF_GRF_TOL,
            "GRF at lift-off {}",
            r.liftoff_grf
        );
        true
    });
    assert_eq!(sim.strides_done(), 30);
}

#[test]
fn tightening_the_tolerance_tenfold_changes_fifty_strides_by_less_than_100_rtol() {
    let p = Preset::KramPoles.params();
    for rtol in [1e-8, 1e-9, 1e-10] {
        let run = |r: f64| {
            let mut sim =
                Simulation::new(&p, &Touchdown::chapter4(), SimOptions::with_rtol(r)).unwrap();
            assert!(stride::run(&mut sim, 50, &mut NoObserver, |_| true).is_none());
            (sim.section(), sim.time())
        };
        let (a, ta) = run(rtol);
        let (b, tb) = run(rtol / 10.0);
        // relative in the max norm of the touchdown state
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rel = a
            .iter()
            .zip(b.iter())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / scale;
        assert!(
            rel < 100.0 * rtol,
            "rtol {rtol}: touchdown state differs by {rel} (relative)"
        );
        assert!(((ta - tb) / tb).abs() < 100.0 * rtol);
    }
}

#[test]
fn sampling_a_trajectory_does_not_change_the_solution() {
    let p = Preset::KramPoles.params();
    let mut plain = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::default()).unwrap();
    stride::run(&mut plain, 10, &mut NoObserver, |_| true);
    let mut sampled = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::default()).unwrap();
    let mut sampler = TrajectorySampler::new(1000.0, 100_000);
    stride::run(&mut sampled, 10, &mut sampler, |_| true);
    assert_eq!(plain.section(), sampled.section());
    assert_eq!(plain.time(), sampled.time());
    let n = sampler.out.len();
    let expect = (sampled.time() * 1000.0).floor() as usize + 1;
    assert_eq!(n, expect, "one sample per millisecond");
    assert!(sampler.out.y.iter().all(|y| *y > 0.0));
    assert!(sampler.out.phase.contains(&"flight") && sampler.out.phase.contains(&"stance"));
}

#[test]
fn dopri5_and_dop853_agree_on_twenty_strides() {
    let p = Preset::KramPoles.params();
    let run = |m: Method| {
        let mut o = SimOptions::with_rtol(1e-11);
        o.integrator.method = m;
        let mut sim = Simulation::new(&p, &Touchdown::chapter4(), o).unwrap();
        stride::run(&mut sim, 20, &mut NoObserver, |_| true);
        sim.section()
    };
    let a = run(Method::Dopri5);
    let b = run(Method::Dop853);
    for i in 0..4 {
        assert!((a[i] - b[i]).abs() < 1e-7, "{i}: {} vs {}", a[i], b[i]);
    }
}

#[test]
fn a_gait_that_cannot_run_fails_as_an_outcome_with_reason_time_and_stride() {
    // far too slow and steep: the runner cannot vault over the leg
    let p = Params {
        hip_torque: HipTorque::Constant { torque: -400.0 },
        ..Preset::Ch5Stability.params()
    };
    let mut sim = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::default()).unwrap();
    let fail = stride::run(&mut sim, 50, &mut NoObserver, |_| true).expect("should fail");
    assert!(fail.time > 0.0);
    assert!(fail.stride < 50);
    // asking again repeats the failure, never panics
    assert!(matches!(
        sim.run_stride(&mut NoObserver),
        StrideOutcome::Failed(_)
    ));
    let _ = Y;
    let _ = DIM;
}

#[test]
fn e1_load_acceleration_divides_by_load_mass() {
    use biandan::model::dynamics::{Dynamics, VYU, YU};
    let p = Preset::KramPoles.params();
    let sys = Dynamics::new(p, Phase::Flight);
    // load displaced 0.1 m above its equilibrium: ÿ_u = −F_V/M − g with F_V = K·(Mg/K − 0.1)…
    let mut s = Simulation::state_from_section(&p, Touchdown::chapter4().resolve(&p));
    s[YU] += 0.1;
    s[VYU] = s[3];
    let mut ds = [0.0; DIM];
    sys.rhs(0.0, &s, &mut ds);
    let fv = p.suspension_stiffness * (s[YU] - s[Y]);
    assert!((ds[VYU] - (-fv / p.load_mass - p.gravity)).abs() < 1e-12);
    assert!(
        (ds[VYU] + 0.1 * p.suspension_stiffness / p.load_mass).abs() < 1e-9,
        "restoring accel K·0.1/M"
    );
}

#[test]
fn e2_hip_power_divides_by_leg_length() {
    use biandan::model::dynamics::stance_forces;
    let p = Params {
        hip_torque: HipTorque::Constant { torque: 100.0 },
        ..Preset::KramPoles.params()
    };
    // body straight above the foot at height 0.8, moving forward at 2 m/s
    let s = [0.0, 0.8, 2.0, 0.0, 0.5, 0.0, 0.0, 0.0];
    let f = stance_forces(&p, 0.0, &s);
    assert!(
        (f.theta_dot - 2.0 / 0.8).abs() < 1e-12,
        "θ̇ = ẋ/l at mid-stance"
    );
    assert!((f.hip_power() - 100.0 * 2.5).abs() < 1e-9);
}

#[test]
fn e3_leg_angle_is_beta_at_touchdown() {
    use biandan::model::dynamics::stance_forces;
    let p = Preset::KramPoles.params();
    let s = Simulation::state_from_section(&p, Touchdown::chapter4().resolve(&p));
    let f = stance_forces(&p, p.leg_length * p.touchdown_angle.cos(), &s);
    assert!((f.sin.atan2(f.cos) - p.touchdown_angle).abs() < 1e-12);
    assert!((f.l - p.leg_length).abs() < 1e-12);
}
