//! Basins of attraction on a 2-D grid of touchdown states (thesis §5.5,
//! Figures 5.8, 5.9).
//!
//! Pass 1 (parallel over cells): iterate the return map from each cell for at
//! most `strides` strides, stopping early when a stride changes the state by
//! less than `settle_tol` (settled) or the gait falls. Attractors are the
//! clusters of settled end points (greedy, in grid order, radius `radius`), each
//! refined by Newton. Pass 2 labels every cell: the attractor its end point lies
//! within `radius` of, `-1` if it fell, `-2` if undecided. Deterministic.

use super::fixed_point::{newton, FixedPointOptions};
use super::return_map::{MapError, ReturnMap};
use super::{AnalysisError, Progress};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A touchdown coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Speed,
    AngleDeg,
    LoadHeight,
    LoadVelocity,
}

impl Field {
    pub fn parse(s: &str) -> Option<Field> {
        Some(match s {
            "speed" => Field::Speed,
            "angle_deg" => Field::AngleDeg,
            "load_height" => Field::LoadHeight,
            "load_velocity" => Field::LoadVelocity,
            _ => return None,
        })
    }
    fn index(self) -> usize {
        match self {
            Field::Speed => 0,
            Field::AngleDeg => 1,
            Field::LoadHeight => 2,
            Field::LoadVelocity => 3,
        }
    }
    fn to_section(self, v: f64) -> f64 {
        if self == Field::AngleDeg {
            v.to_radians()
        } else {
            v
        }
    }
}

/// Label of a cell that fell.
pub const FELL: i32 = -1;
/// Label of a cell that neither fell nor reached an attractor.
pub const UNDECIDED: i32 = -2;

/// Settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasinOptions {
    pub strides: u32,
    /// Settled when a stride moves the state less than this (max norm).
    pub settle_tol: f64,
    /// Cluster and attraction radius (max norm over `[v, δ, y_u, ẏ_u]`).
    pub radius: f64,
}

impl Default for BasinOptions {
    fn default() -> Self {
        BasinOptions {
            strides: 60,
            settle_tol: 1e-6,
            radius: 1e-3,
        }
    }
}

/// The answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Basin {
    /// Attractors (section coordinates).
    pub attractors: Vec<Vec<f64>>,
    /// `labels[iy][ix]`.
    pub labels: Vec<Vec<i32>>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// Where a cell's iteration ended (pass 1).
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// A stride moved the state less than `settle_tol`; the end state.
    Settled(Vec<f64>),
    /// Still moving after `strides` strides; the end state.
    Moving(Vec<f64>),
    /// The gait fell (or the cell was not admissible).
    Fell,
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Computes the basin over `x × y` around the base touchdown `z_base`.
#[allow(clippy::too_many_arguments)]
pub fn basin(
    map: &ReturnMap,
    z_base: &[f64; 4],
    xf: Field,
    xs: &[f64],
    yf: Field,
    ys: &[f64],
    opts: &BasinOptions,
    progress: &dyn Progress,
) -> Result<Basin, AnalysisError> {
    let n = xs.len() * ys.len();
    let ends = basin_ends(map, z_base, xf, xs, yf, ys, opts, 0..n, progress)?;
    let b = basin_from_ends(map, ends, xs, ys, opts);
    progress.report(1.0);
    Ok(b)
}

/// Pass 1 for the cells `part` (index `iy * xs.len() + ix`): where each cell's
/// iteration ends. Every part joined in order, then [`basin_from_ends`], gives
/// exactly [`basin`]. Progress counts the part's cells (to 0.95).
#[allow(clippy::too_many_arguments)]
pub fn basin_ends(
    map: &ReturnMap,
    z_base: &[f64; 4],
    xf: Field,
    xs: &[f64],
    yf: Field,
    ys: &[f64],
    opts: &BasinOptions,
    part: std::ops::Range<usize>,
    progress: &dyn Progress,
) -> Result<Vec<End>, AnalysisError> {
    let cells = xs.len() * ys.len();
    let part = part.start.min(cells)..part.end.min(cells);
    let n = part.len().max(1);
    let done = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let dim = map.dim();
    let ends: Vec<End> = part
        .into_par_iter()
        .map(|k| {
            if stop.load(Ordering::Relaxed) {
                return End::Fell;
            }
            let (ix, iy) = (k % xs.len(), k / xs.len());
            let mut z = *z_base;
            z[xf.index()] = xf.to_section(xs[ix]);
            z[yf.index()] = yf.to_section(ys[iy]);
            let mut z: Vec<f64> = z[..dim].to_vec();
            let mut end = End::Moving(z.clone());
            if !map.admissible(&z) {
                end = End::Fell;
            } else {
                for _ in 0..opts.strides {
                    match map.apply(&z) {
                        Ok(next) => {
                            let d = dist(&next, &z);
                            z = next;
                            if d < opts.settle_tol {
                                end = End::Settled(z.clone());
                                break;
                            }
                            end = End::Moving(z.clone());
                        }
                        Err(MapError::Fell(_)) => {
                            end = End::Fell;
                            break;
                        }
                    }
                }
            }
            let c = done.fetch_add(1, Ordering::Relaxed) + 1;
            if c.is_multiple_of(64) && !progress.report(0.95 * c as f64 / n as f64) {
                stop.store(true, Ordering::Relaxed);
            }
            end
        })
        .collect();
    if stop.load(Ordering::Relaxed) {
        return Err(AnalysisError::Stopped);
    }
    Ok(ends)
}

/// Pass 2: attractors from the settled ends (greedy clustering in grid order,
/// each refined by Newton) and every cell's label. `ends` covers the whole grid.
pub fn basin_from_ends(
    map: &ReturnMap,
    ends: Vec<End>,
    xs: &[f64],
    ys: &[f64],
    opts: &BasinOptions,
) -> Basin {
    // cluster the settled end points in grid order, refine each by Newton
    let mut attractors: Vec<Vec<f64>> = Vec::new();
    for e in &ends {
        if let End::Settled(z) = e {
            if !attractors.iter().any(|a| dist(a, z) < opts.radius) {
                attractors.push(z.clone());
            }
        }
    }
    let fo = FixedPointOptions {
        period: Some(1),
        ..FixedPointOptions::default()
    };
    for a in attractors.iter_mut() {
        if let Ok((z, res, _)) = newton(map, a, 1, &fo) {
            if res < 1e-7 && dist(&z, a) < opts.radius {
                *a = z;
            }
        }
    }
    let label = |e: &End| -> i32 {
        match e {
            End::Fell => FELL,
            End::Settled(z) | End::Moving(z) => attractors
                .iter()
                .enumerate()
                .map(|(i, a)| (i, dist(a, z)))
                .filter(|(_, d)| *d < opts.radius)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(UNDECIDED, |(i, _)| i as i32),
        }
    };
    let labels = (0..ys.len())
        .map(|iy| {
            (0..xs.len())
                .map(|ix| ends.get(iy * xs.len() + ix).map_or(UNDECIDED, label))
                .collect()
        })
        .collect();
    Basin {
        attractors,
        labels,
        x: xs.to_vec(),
        y: ys.to_vec(),
    }
}
