//! Basins of attraction.

use biandan::analysis::basin::{basin, Basin, BasinOptions, Field, FELL, UNDECIDED};
use biandan::analysis::{ReturnMap, Silent};
use biandan::model::*;

/// The basin over touchdown speed `xs` (m/s) × angle `ys` (degrees), at most
/// `strides` strides per cell, the other settings their defaults.
fn speed_angle_basin(map: &ReturnMap, z: &[f64; 4], xs: &[f64], ys: &[f64], strides: u32) -> Basin {
    let opts = BasinOptions {
        strides,
        ..Default::default()
    };
    basin(
        map,
        z,
        Field::Speed,
        xs,
        Field::AngleDeg,
        ys,
        &opts,
        &Silent,
    )
    .unwrap()
}

#[test]
fn a_basin_finds_the_gait_and_labels_every_cell() {
    let p = Params {
        suspension_damping: 100.0,
        ..Preset::KramPoles.params()
    };
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-9));
    let z = Touchdown::chapter4().resolve(&p);
    let xs: Vec<f64> = (0..12).map(|i| 1.0 + i as f64 * 0.5).collect();
    let ys: Vec<f64> = (0..10).map(|i| -10.0 + i as f64 * 6.0).collect();
    let b = speed_angle_basin(&map, &z, &xs, &ys, 200);
    assert_eq!(b.labels.len(), 10);
    assert!(b.labels.iter().all(|r| r.len() == 12));
    assert_eq!(b.attractors.len(), 1, "{:?}", b.attractors);
    // the attractor is Table 6.2's B = 100 gait
    assert!((b.attractors[0][0] - 3.063).abs() < 0.01);
    let labels: Vec<i32> = b.labels.iter().flatten().copied().collect();
    assert!(labels.contains(&0), "some cells reach the gait");
    assert!(labels.contains(&FELL), "some fall (1 m/s at a steep angle)");
    assert!(labels
        .iter()
        .all(|l| *l == 0 || *l == FELL || *l == UNDECIDED));
    // the cell at the chapter-4 start (3 m/s, 10.6°) is in the basin: nearest cell 3.0 m/s, 8°
    assert_eq!(b.labels[3][4], 0);
    // deterministic
    let again = speed_angle_basin(&map, &z, &xs, &ys, 200);
    assert_eq!(b, again);
}

#[test]
fn a_period_two_gait_is_an_attractor_with_its_whole_orbit() {
    // §5.4.1's lumped runner at τ = 197 N·m: past the period doubling near 198,
    // iterating settles on a period-2 gait (two touchdown states in turn), which
    // a basin that knew only period 1 would call undecided everywhere
    let p = Params {
        body_mass: 85.0,
        load_mass: 0.0,
        hip_torque: HipTorque::Constant { torque: 197.0 },
        ..Preset::Ch4Energetics.params()
    };
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
    let z = Touchdown::chapter4().resolve(&p);
    let xs: Vec<f64> = (0..5).map(|i| 2.5 + i as f64 * 0.05).collect();
    let ys: Vec<f64> = (0..5).map(|i| 19.0 + i as f64 * 0.75).collect();
    let b = speed_angle_basin(&map, &z, &xs, &ys, 400);
    assert_eq!(b.periods, vec![2], "{:?}", b.orbits);
    let orbit = &b.orbits[0];
    assert_eq!(orbit.len(), 2);
    assert_eq!(orbit[0], b.attractors[0]);
    // the two points map onto each other and differ
    let p0 = map.apply(&orbit[0]).unwrap();
    let p1 = map.apply(&orbit[1]).unwrap();
    assert!(p0.iter().zip(&orbit[1]).all(|(a, b)| (a - b).abs() < 1e-7));
    assert!(p1.iter().zip(&orbit[0]).all(|(a, b)| (a - b).abs() < 1e-7));
    assert!((orbit[0][0] - orbit[1][0]).abs() > 1e-3);
    let labels: Vec<i32> = b.labels.iter().flatten().copied().collect();
    // every cell reaches the gait or falls (a steep, slow touchdown falls)
    assert!(
        labels.iter().filter(|l| **l == 0).count() >= 12,
        "{labels:?}"
    );
    assert!(labels.iter().all(|l| *l == 0 || *l == FELL), "{labels:?}");
}
