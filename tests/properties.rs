//! Property tests: random valid parameters never panic and never give a
//! non-finite output; invalid ones always give the typed error naming the field.

use biandan::model::*;
use proptest::prelude::*;

fn valid_params() -> impl Strategy<Value = Params> {
    (
        (
            20.0..150.0f64,
            prop_oneof![Just(0.0), 0.5..40.0f64],
            1000.0..40000.0f64,
            0.0..2000.0f64,
            0.5..1.5f64,
        ),
        (40.0..85.0f64, 0.0..20000.0f64, 0.0..500.0f64, 1.0..20.0f64),
        prop_oneof![
            (-500.0..800.0f64).prop_map(|t| HipTorque::Constant { torque: t }),
            (0.0..3000.0f64, 0.5..8.0f64).prop_map(|(g, v)| HipTorque::VelocityFeedback {
                gain: g,
                target_speed: v
            }),
        ],
    )
        .prop_map(|((m, big_m, k, c, l0), (beta, kk, b, g), hip)| Params {
            body_mass: m,
            load_mass: big_m,
            leg_stiffness: k,
            leg_damping: c,
            leg_length: l0,
            touchdown_angle: beta.to_radians(),
            suspension_stiffness: kk,
            suspension_damping: b,
            gravity: g,
            hip_torque: hip,
        })
}

fn touchdowns() -> impl Strategy<Value = Touchdown> {
    (0.2..10.0f64, -30.0..60.0f64).prop_map(|(v, d)| Touchdown {
        speed: v,
        angle: d.to_radians(),
        load_height: None,
        load_velocity: None,
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_valid_parameters_never_panic_or_give_non_finite_output(p in valid_params(), td in touchdowns()) {
        let mut sim = Simulation::new(&p, &td, SimOptions::with_rtol(1e-7)).unwrap();
        for _ in 0..8 {
            match sim.run_stride(&mut NoObserver) {
                StrideOutcome::Completed(r) => {
                    let vals = [r.duration, r.stance_duration, r.length, r.avg_speed, r.peak_load_force, r.min_load_force,
                        r.hip_work, r.torque_max, r.y_min, r.y_max];
                    prop_assert!(vals.iter().all(|v| v.is_finite()), "{r:?}");
                    prop_assert!(r.next_touchdown.iter().all(|v| v.is_finite()));
                    prop_assert!(r.duration > 0.0 && r.stance_duration > 0.0);
                }
                StrideOutcome::Failed(f) => {
                    prop_assert!(f.time.is_finite());
                    break;
                }
            }
        }
    }

    #[test]
    fn invalid_parameters_always_name_their_field(
        p in valid_params(),
        which in 0usize..9,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), -1e6..-1e-9f64],
    ) {
        let mut q = p;
        let field = match which {
            0 => { q.body_mass = bad; "body_mass" }
            1 => { q.load_mass = bad; "load_mass" }
            2 => { q.leg_stiffness = bad; "leg_stiffness" }
            3 => { q.leg_damping = bad; "leg_damping" }
            4 => { q.leg_length = bad; "leg_length" }
            5 => { q.touchdown_angle = bad; "touchdown_angle_deg" }
            6 => { q.suspension_stiffness = bad; "suspension_stiffness" }
            7 => { q.suspension_damping = bad; "suspension_damping" }
            _ => { q.gravity = bad; "gravity" }
        };
        let err = Simulation::new(&q, &Touchdown::chapter4(), SimOptions::default()).unwrap_err();
        prop_assert_eq!(err.field, field);
    }

    #[test]
    fn torque_laws_reject_non_finite_numbers(which in 0usize..3, bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY)]) {
        let mut p = Preset::KramPoles.params();
        let field = match which {
            0 => { p.hip_torque = HipTorque::Constant { torque: bad }; "hip_torque.torque" }
            1 => { p.hip_torque = HipTorque::VelocityFeedback { gain: bad, target_speed: 3.0 }; "hip_torque.gain" }
            _ => { p.hip_torque = HipTorque::VelocityFeedback { gain: 1.0, target_speed: bad }; "hip_torque.target_speed" }
        };
        prop_assert_eq!(p.validate().unwrap_err().field, field);
    }
}

#[test]
fn zero_masses_and_angles_at_the_bounds_are_rejected() {
    let base = Preset::KramPoles.params();
    assert_eq!(
        Params {
            body_mass: 0.0,
            ..base
        }
        .validate()
        .unwrap_err()
        .field,
        "body_mass"
    );
    assert_eq!(
        Params {
            touchdown_angle: 0.0,
            ..base
        }
        .validate()
        .unwrap_err()
        .field,
        "touchdown_angle_deg"
    );
    assert_eq!(
        Params {
            touchdown_angle: std::f64::consts::FRAC_PI_2,
            ..base
        }
        .validate()
        .unwrap_err()
        .field,
        "touchdown_angle_deg"
    );
    assert_eq!(
        Params {
            leg_length: 0.0,
            ..base
        }
        .validate()
        .unwrap_err()
        .field,
        "leg_length"
    );
    assert!(
        Params {
            load_mass: 0.0,
            ..base
        }
        .validate()
        .is_ok(),
        "load mass 0 is the single-mass model"
    );
    let td = Touchdown {
        speed: 0.0,
        ..Touchdown::chapter4()
    };
    assert_eq!(td.validate().unwrap_err().field, "initial.speed");
}
