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
    // B = 100 (multipliers ≤ 0.38): every labelled cell has arrived in 200 strides
    for (row, arrived) in b.labels.iter().zip(&b.arrived) {
        for (l, a) in row.iter().zip(arrived) {
            assert_eq!(*a, *l >= 0);
        }
    }
    // the cell at the chapter-4 start (3 m/s, 10.6°) is in the basin: nearest cell 3.0 m/s, 8°
    assert_eq!(b.labels[3][4], 0);
    // deterministic
    let again = speed_angle_basin(&map, &z, &xs, &ys, 200);
    assert_eq!(b, again);
}

#[test]
fn a_period_two_gait_is_an_attractor_with_its_whole_orbit() {
    // §5.4.1's lumped runner at τ = 197 N·m: past the period doubling near 201,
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

/// Distance within which an iterated cell counts as having arrived: 1000 ×
/// the basin's settle tolerance is still far inside any capture region.
const ARRIVED: f64 = 1e-6;

/// Iterates the map `n` strides from `z`; `None` if the gait falls.
fn iterate(map: &ReturnMap, z: &[f64], n: u32) -> Option<Vec<f64>> {
    let mut z = z.to_vec();
    for _ in 0..n {
        z = map.apply(&z).ok()?;
    }
    Some(z)
}

fn max_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Every labelled cell of `b` (speed × angle grid over `z`), iterated `n`
/// strides, ends within [`ARRIVED`] of the attractor it is labelled with.
fn every_labelled_cell_arrives(map: &ReturnMap, z: &[f64; 4], b: &Basin, n: u32) {
    for (iy, row) in b.labels.iter().enumerate() {
        for (ix, &l) in row.iter().enumerate() {
            if l < 0 {
                continue;
            }
            let mut start = z.to_vec();
            start[0] = b.x[ix];
            start[1] = b.y[iy].to_radians();
            let end = iterate(map, &start, n).expect("a labelled cell does not fall");
            let d = max_dist(&end, &b.attractors[l as usize]);
            assert!(
                d < ARRIVED,
                "cell ({ix}, {iy}) labelled {l}: {d:e} away after {n} strides"
            );
        }
    }
}

#[test]
fn a_slowly_converging_gait_is_found_and_the_cells_on_their_way_to_it_are_labelled() {
    // the kram preset (B = 1.77): a complex pair of multipliers of modulus 0.98,
    // so in 60 strides no cell settles or comes within the attraction radius …
    let p = Preset::KramPoles.params();
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-9));
    let z = Touchdown::chapter4().resolve(&p);
    let start = [3.0, 10.6f64.to_radians(), z[2], z[3]];
    let fixed = iterate(&map, &start, 2000).unwrap();
    let after_60 = iterate(&map, &start, 60).unwrap();
    assert!(max_dist(&after_60, &fixed) > 10.0 * BasinOptions::default().radius);
    let xs: Vec<f64> = (0..6).map(|i| 2.0 + i as f64 * 0.4).collect();
    let ys: Vec<f64> = (0..5).map(|i| 5.0 + i as f64 * 5.0).collect();
    let b = speed_angle_basin(&map, &z, &xs, &ys, 60);
    // … yet the gait is found (Newton from a moving end: Table 6.2's B = 1.77 gait) …
    assert_eq!(b.periods, vec![1], "{:?}", b.attractors);
    assert!(max_dist(&b.attractors[0], &fixed) < ARRIVED);
    assert!((b.attractors[0][0] - 3.069).abs() < 0.002 * 3.069);
    assert!((b.attractors[0][1].to_degrees() - 16.72).abs() < 0.002 * 16.72);
    // … every cell that does not fall is labelled with it (none undecided) …
    let labels: Vec<i32> = b.labels.iter().flatten().copied().collect();
    assert!(labels.iter().all(|l| *l == 0 || *l == FELL), "{labels:?}");
    assert!(
        labels.iter().filter(|l| **l == 0).count() >= 25,
        "{labels:?}"
    );
    // none has come within the radius yet: the labels are the capture regions'
    assert_eq!(b.arrived.len(), b.labels.len());
    assert!(b.arrived.iter().flatten().all(|a| !a));
    // … and rightly: iterated long enough, each one arrives there
    every_labelled_cell_arrives(&map, &z, &b, 1500);
}

#[test]
fn with_two_attractors_each_cell_arrives_at_the_one_it_is_labelled_with() {
    // chapter 5 (B = 25) at K = 3513 N/m: the primary gait and the stable piece of
    // the second branch past its fold (about 2.21 m/s, 28.7°) attract side by side
    let p = Params {
        suspension_stiffness: 3513.0,
        suspension_damping: 25.0,
        ..Preset::Ch5Stability.params()
    };
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-9));
    let mut z = Touchdown::chapter4().resolve(&p);
    (z[2], z[3]) = (0.878, -1.71);
    let xs: Vec<f64> = (0..8).map(|i| 2.0 + i as f64 * 0.2).collect();
    let ys: Vec<f64> = (0..6).map(|i| 15.0 + i as f64 * 3.0).collect();
    let b = speed_angle_basin(&map, &z, &xs, &ys, 60);
    assert_eq!(b.periods, vec![1, 1], "{:?}", b.attractors);
    let speeds: Vec<f64> = b.attractors.iter().map(|a| a[0]).collect();
    assert!(speeds.iter().any(|v| (v - 3.32).abs() < 0.01), "{speeds:?}");
    assert!(speeds.iter().any(|v| (v - 2.21).abs() < 0.01), "{speeds:?}");
    let labels: Vec<i32> = b.labels.iter().flatten().copied().collect();
    assert!(labels.contains(&0) && labels.contains(&1), "{labels:?}");
    every_labelled_cell_arrives(&map, &z, &b, 400);
}

#[test]
fn the_lyapunov_matrix_solves_its_equation_and_exists_only_for_a_stable_map() {
    use biandan::analysis::basin::lyapunov;
    use nalgebra::DMatrix;
    // a rotation scaled by 0.9 coupled to a fast mode: stable, not normal
    let j = DMatrix::from_row_slice(3, 3, &[0.0, -0.9, 0.5, 0.9, 0.0, 0.3, 0.0, 0.0, 0.2]);
    let q = [1.0, 2.0, 100.0];
    let p = lyapunov(&j, &q).expect("stable");
    let r = j.transpose() * &p * &j - &p + DMatrix::from_diagonal(&q.to_vec().into());
    assert!(r.amax() < 1e-10 * p.amax(), "residual {r}");
    assert!((&p - p.transpose()).amax() < 1e-12 * p.amax());
    assert!(p.clone().cholesky().is_some(), "positive definite");
    // a multiplier outside the unit circle: no quadratic Lyapunov function
    let unstable = DMatrix::from_row_slice(2, 2, &[1.2, 0.0, 0.3, 0.5]);
    assert!(lyapunov(&unstable, &[1.0, 1.0]).is_none());
}

#[test]
fn a_basin_stops_in_its_second_pass_when_asked() {
    use biandan::analysis::basin::{basin_ends, basin_from_ends};
    use biandan::analysis::{AnalysisError, Progress};
    struct Stop;
    impl Progress for Stop {
        fn report(&self, _: f64) -> bool {
            false
        }
    }
    // the default model: pass 2 has a gait to discover and a capture region to
    // estimate (a few thousand strides), and asks before each
    let p = Preset::KramPoles.params();
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-9));
    let z = Touchdown::chapter4().resolve(&p);
    let (xs, ys) = ([2.5, 3.0, 3.5], [10.0, 15.0]);
    let opts = BasinOptions::default();
    let ends = basin_ends(
        &map,
        &z,
        Field::Speed,
        &xs,
        Field::AngleDeg,
        &ys,
        &opts,
        0..6,
        &Silent,
    )
    .unwrap();
    let stopped = basin_from_ends(&map, ends.clone(), &xs, &ys, &opts, &Stop);
    assert_eq!(stopped, Err(AnalysisError::Stopped));
    let done = basin_from_ends(&map, ends, &xs, &ys, &opts, &Silent).unwrap();
    assert_eq!(done.periods, vec![1]);
}
