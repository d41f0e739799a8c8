//! Basins of attraction on a 2-D grid of touchdown states (thesis §5.5,
//! Figures 5.8, 5.9).
//!
//! Pass 1 (parallel over cells): iterate the return map from each cell for at
//! most `strides` strides, stopping early when a stride changes the state by
//! less than `settle_tol` (settled) or the gait falls. Attractors are the
//! clusters of settled end points (greedy, in grid order, radius `radius`), each
//! refined by Newton. Pass 2 labels every cell: the attractor its end point lies
//! within `radius` of, `-1` if it fell, `-2` if undecided. Deterministic.
//!
//! Attractors may be periodic gaits of period up to [`super::fixed_point::MAX_PERIOD`]: a cell has
//! settled on period `k` when its last `2k` states repeat with period `k` to
//! `settle_tol` (and no smaller period does). Such an attractor is its whole
//! orbit, refined by Newton on `Pᵏ`; a cell belongs to it when its end point lies
//! within `radius` of any point of the orbit.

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

/// Longest period of an attractor recognized, as for fixed points.
const MAX_PERIOD: usize = super::fixed_point::MAX_PERIOD as usize;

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
    /// Attractors (section coordinates): for a period-k gait, the first point of
    /// its orbit.
    pub attractors: Vec<Vec<f64>>,
    /// Each attractor's whole orbit (`periods[i]` points, in stride order).
    pub orbits: Vec<Vec<Vec<f64>>>,
    /// Each attractor's period (strides).
    pub periods: Vec<u32>,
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
    /// The last `k ≥ 2` states (in stride order, the end state last) repeat
    /// with period `k`.
    Periodic(Vec<Vec<f64>>),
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

/// The smallest period `k ∈ [2, MAX_PERIOD]` with which the states `past`
/// followed by `z` repeat over their last `2k` entries to `tol`.
fn repeats(past: &[Vec<f64>], z: &[f64], tol: f64) -> Option<usize> {
    let n = past.len() + 1;
    let at = |i: usize| if i == n - 1 { z } else { &past[i][..] };
    (2..=MAX_PERIOD)
        .take_while(|k| 2 * k <= n)
        .find(|&k| (0..k).all(|i| dist(at(n - 1 - i), at(n - 1 - i - k)) < tol))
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
            // the states so far, the latest last (the last 2·MAX_PERIOD kept)
            let mut past: Vec<Vec<f64>> = Vec::with_capacity(2 * MAX_PERIOD + 1);
            if !map.admissible(&z) {
                end = End::Fell;
            } else {
                for _ in 0..opts.strides {
                    match map.apply(&z) {
                        Ok(next) => {
                            let d = dist(&next, &z);
                            if past.len() == 2 * MAX_PERIOD {
                                past.remove(0);
                            }
                            past.push(std::mem::replace(&mut z, next));
                            if d < opts.settle_tol {
                                end = End::Settled(z.clone());
                                break;
                            }
                            if let Some(k) = repeats(&past, &z, opts.settle_tol) {
                                let mut orbit = past[past.len() + 1 - k..].to_vec();
                                orbit.push(z.clone());
                                end = End::Periodic(orbit);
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
    // cluster the settled end points in grid order: an end joins the first
    // attractor with a point of its orbit within `radius` of the end point
    let near = |orbit: &[Vec<f64>], z: &[f64]| orbit.iter().any(|a| dist(a, z) < opts.radius);
    let mut orbits: Vec<Vec<Vec<f64>>> = Vec::new();
    for e in &ends {
        let orbit = match e {
            End::Settled(z) => vec![z.clone()],
            End::Periodic(o) => o.clone(),
            _ => continue,
        };
        let fresh = orbit
            .last()
            .is_some_and(|z| !orbits.iter().any(|o| near(o, z)));
        if fresh {
            orbits.push(orbit);
        }
    }
    // refine each by Newton on Pᵏ; a refined orbit of a smaller period (a
    // slowly converging period-1 gait can look like period 2) keeps that period
    for orbit in orbits.iter_mut() {
        let k = orbit.len() as u32;
        let fo = FixedPointOptions {
            period: Some(k),
            ..FixedPointOptions::default()
        };
        let Ok((z, res, _)) = newton(map, &orbit[0], k, &fo) else {
            continue;
        };
        if !(res < 1e-7 && dist(&z, &orbit[0]) < opts.radius) {
            continue;
        }
        let mut refined = vec![z];
        let mut whole = true;
        for _ in 1..k {
            match map.apply(&refined[refined.len() - 1]) {
                Ok(next) if dist(&next, &refined[0]) < 1e-7 => break,
                Ok(next) => refined.push(next),
                Err(_) => {
                    whole = false;
                    break;
                }
            }
        }
        if whole {
            *orbit = refined;
        }
    }
    // two clusters that refined onto one orbit are one attractor
    let mut kept: Vec<Vec<Vec<f64>>> = Vec::new();
    for o in orbits {
        if !kept.iter().any(|k| near(k, &o[0])) {
            kept.push(o);
        }
    }
    let orbits = kept;
    let label = |e: &End| -> i32 {
        let z = match e {
            End::Fell => return FELL,
            End::Settled(z) | End::Moving(z) => &z[..],
            End::Periodic(o) => match o.last() {
                Some(z) => &z[..],
                None => return UNDECIDED,
            },
        };
        orbits
            .iter()
            .enumerate()
            .filter_map(|(i, o)| {
                let d = o.iter().map(|a| dist(a, z)).fold(f64::INFINITY, f64::min);
                (d < opts.radius).then_some((i, d))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(UNDECIDED, |(i, _)| i as i32)
    };
    let labels = (0..ys.len())
        .map(|iy| {
            (0..xs.len())
                .map(|ix| ends.get(iy * xs.len() + ix).map_or(UNDECIDED, label))
                .collect()
        })
        .collect();
    Basin {
        attractors: orbits.iter().map(|o| o[0].clone()).collect(),
        periods: orbits.iter().map(|o| o.len() as u32).collect(),
        orbits,
        labels,
        x: xs.to_vec(),
        y: ys.to_vec(),
    }
}
