//! Basins of attraction.

use biandan::analysis::basin::{basin, BasinOptions, Field, FELL, UNDECIDED};
use biandan::analysis::{ReturnMap, Silent};
use biandan::model::*;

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
    let b = basin(
        &map,
        &z,
        Field::Speed,
        &xs,
        Field::AngleDeg,
        &ys,
        &BasinOptions {
            strides: 200,
            ..Default::default()
        },
        &Silent,
    )
    .unwrap();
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
    let again = basin(
        &map,
        &z,
        Field::Speed,
        &xs,
        Field::AngleDeg,
        &ys,
        &BasinOptions {
            strides: 200,
            ..Default::default()
        },
        &Silent,
    )
    .unwrap();
    assert_eq!(b, again);
}
