//! Basins of attraction on a 2-D grid of touchdown states (thesis §5.5,
//! Figures 5.8, 5.9).
//!
//! Pass 1 (parallel over cells): iterate the return map from each cell for at
//! most `strides` strides, stopping early when a stride changes the state by
//! less than `settle_tol` (settled) or the gait falls. Attractors are the
//! clusters of settled end points (greedy, in grid order, radius `radius`), each
//! refined by Newton. Pass 2 labels every cell: the attractor its end point lies
//! within `radius` of (or in the capture region of, below), `-1` if it fell, `-2`
//! if undecided. Deterministic.
//!
//! Attractors may be periodic gaits of period up to [`super::fixed_point::MAX_PERIOD`]: a cell has
//! settled on period `k` when its last `2k` states repeat with period `k` to
//! `settle_tol` (and no smaller period does). Such an attractor is its whole
//! orbit, refined by Newton on `Pᵏ`; a cell belongs to it when its end point lies
//! within `radius` of any point of the orbit.
//!
//! Slowly converging gaits. A stable gait whose multipliers lie near the unit
//! circle (the kram preset at B = 1.77: a complex pair of modulus 0.98, Table 6.2)
//! is approached by ~2 % per stride, so within `strides` no cell settles or comes
//! within `radius`. Two additions make such a basin answer:
//! - *discovery*: from end points still moving and not yet accounted for, in grid
//!   order, Newton on `P(z) − z` (at most [`MAX_DISCOVERY`] tries); a converged
//!   point whose multipliers are all inside the unit circle is an attractor;
//! - *capture*: each stable period-1 attractor `z*` (the first [`MAX_CAPTURES`])
//!   with Jacobian `J` gets quadratic Lyapunov functions `V(e) = eᵀPe` of its
//!   linearization (`JᵀPJ − P = −Q`, so `V(Je) = V(e) − eᵀQe`; `Q = I` and each
//!   coordinate weighted 100×, see [`capture_regions`]) and estimated capture
//!   regions `V(z − z*) < c`: the largest level `c` (a ladder refined by
//!   bisection, see [`capture_region`]) at which every sampled point of that
//!   level and of all smaller ones tried moved inward under one stride of the
//!   real map, by at least half the share the linearization guarantees. V
//!   decreases along orbits inside such a set, so an orbit that enters one stays
//!   and converges: a cell whose end point lies in any of them is labelled with
//!   the attractor (`arrived` false: on its way). This is an estimate from
//!   samples (as regions of attraction are in practice), not a proof; the tests
//!   check it by iterating the labelled cells to convergence.

use super::fixed_point::{jacobian, multipliers, newton, FixedPointOptions, JacobianMethod};
use super::return_map::{MapError, ReturnMap};
use super::{AnalysisError, Progress};
use nalgebra::{DMatrix, DVector};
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

/// Newton tries at most from end points still moving (discovery of slowly
/// converging attractors): bounds pass 2 at a few thousand strides.
pub const MAX_DISCOVERY: usize = 8;
/// Attractors (in order) that get capture regions: each costs up to
/// `(n + 1) · (CAPTURE_DOUBLINGS + 1 + CAPTURE_BISECTIONS) · 2 (2n + 16)` strides
/// (≈ 4800 for n = 4), so a grid with many distinct attractors stays bounded.
pub const MAX_CAPTURES: usize = 16;
/// A Newton-refined point is a gait when `|Pᵏ(z) − z|∞` is below this
/// (100 × the Newton tolerance: a refinement that stalled above it is not one).
const REFINED_TOL: f64 = 1e-7;
/// The smallest capture level tried, as `√V`: small enough that the
/// linearization holds (relative remainder ~1e-4), large enough that
/// integration error (~rtol) is a negligible part of the step.
const CAPTURE_R0: f64 = 1e-4;
/// Doublings of the capture level tried above [`CAPTURE_R0`] (up to `√V` ≈ 6.6).
const CAPTURE_DOUBLINGS: u32 = 16;
/// A sampled point counts as moving inward when one stride takes at least this
/// share of the decrease the linearization guarantees (`|e|²` of `V(e)`, at
/// least `V(e)/λ_max(P)`).
const DECREASE_SHARE: f64 = 0.5;
/// Bisections of the capture level between the last ladder level that passed
/// and the first that failed (each halves the gap in `log r`: 3 leave a factor
/// 2^(1/8) in `r`).
const CAPTURE_BISECTIONS: u32 = 3;
/// Pseudo-random sample directions per level, besides the coordinate axes and
/// the principal axes of `P` (both signs).
const RANDOM_DIRECTIONS: usize = 16;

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
    /// `arrived[iy][ix]`: the cell's end point lies within `radius` of its
    /// attractor's orbit; `false` where the label comes from a capture region
    /// (the cell is on its way), and for cells that fell or are undecided.
    pub arrived: Vec<Vec<bool>>,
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

impl End {
    /// Where the cell's iteration ended (the last state of a periodic end);
    /// `None` if it fell (or a periodic end holds no state).
    fn point(&self) -> Option<&[f64]> {
        match self {
            End::Fell => None,
            End::Settled(z) | End::Moving(z) => Some(z),
            End::Periodic(o) => o.last().map(|z| &z[..]),
        }
    }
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
    let b = basin_from_ends(map, ends, xs, ys, opts, progress)?;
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
/// each refined by Newton), slowly converging ones by discovery, capture
/// regions, and every cell's label. `ends` covers the whole grid. `progress` is
/// asked (at 0.95) before each capture estimate and each discovery try.
pub fn basin_from_ends(
    map: &ReturnMap,
    ends: Vec<End>,
    xs: &[f64],
    ys: &[f64],
    opts: &BasinOptions,
    progress: &dyn Progress,
) -> Result<Basin, AnalysisError> {
    // asked between the (bounded, but with slow strides long) steps below
    let go_on = || {
        if progress.report(0.95) {
            Ok(())
        } else {
            Err(AnalysisError::Stopped)
        }
    };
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
    let mut orbits = kept;
    // capture regions of the stable period-1 attractors that refined to a gait
    // (the first MAX_CAPTURES of them) — needed only when some cell that did not
    // fall ended away from every orbit (none do in a basin whose cells all
    // settled: then the labels are the radius's alone and this pass is cheap)
    let unaccounted = ends
        .iter()
        .filter_map(End::point)
        .any(|z| !orbits.iter().any(|o| near(o, z)));
    let mut captures: Vec<Vec<Capture>> = Vec::with_capacity(orbits.len());
    for (i, o) in orbits.iter().enumerate() {
        captures.push(match o.as_slice() {
            [z] if unaccounted && i < MAX_CAPTURES && residual_below(map, z, REFINED_TOL) => {
                go_on()?;
                stable_jacobian(map, z).map_or_else(Vec::new, |j| capture_regions(map, z, &j))
            }
            _ => Vec::new(),
        });
    }
    // discovery: slowly converging attractors from end points still moving
    let mut tries = 0;
    for e in &ends {
        let End::Moving(z) = e else { continue };
        if tries >= MAX_DISCOVERY {
            break;
        }
        if orbits.iter().any(|o| near(o, z)) || captures.iter().flatten().any(|c| c.depth(z) < 1.0)
        {
            continue;
        }
        tries += 1;
        go_on()?;
        let Ok((zs, res, _)) = newton(map, z, 1, &FixedPointOptions::default()) else {
            continue;
        };
        if res >= REFINED_TOL || orbits.iter().any(|o| near(o, &zs)) {
            continue;
        }
        if let Some(j) = stable_jacobian(map, &zs) {
            captures.push(if orbits.len() < MAX_CAPTURES {
                capture_regions(map, &zs, &j)
            } else {
                Vec::new()
            });
            orbits.push(vec![zs]);
        }
    }
    // (label, arrived)
    let label = |e: &End| -> (i32, bool) {
        let Some(z) = e.point() else {
            return (if *e == End::Fell { FELL } else { UNDECIDED }, false);
        };
        let within_radius = orbits
            .iter()
            .enumerate()
            .filter_map(|(i, o)| {
                let d = o.iter().map(|a| dist(a, z)).fold(f64::INFINITY, f64::min);
                (d < opts.radius).then_some((i, d))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        // else the capture region it lies deepest in (V / c smallest)
        let captured = || {
            captures
                .iter()
                .enumerate()
                .map(|(i, cs)| {
                    (
                        i,
                        cs.iter().map(|c| c.depth(z)).fold(f64::INFINITY, f64::min),
                    )
                })
                .filter(|(_, d)| *d < 1.0)
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        match within_radius {
            Some((i, _)) => (i as i32, true),
            None => captured().map_or((UNDECIDED, false), |(i, _)| (i as i32, false)),
        }
    };
    let cells: Vec<Vec<(i32, bool)>> = (0..ys.len())
        .map(|iy| {
            (0..xs.len())
                .map(|ix| {
                    ends.get(iy * xs.len() + ix)
                        .map_or((UNDECIDED, false), label)
                })
                .collect()
        })
        .collect();
    let labels = cells
        .iter()
        .map(|r| r.iter().map(|c| c.0).collect())
        .collect();
    let arrived = cells
        .iter()
        .map(|r| r.iter().map(|c| c.1).collect())
        .collect();
    Ok(Basin {
        attractors: orbits.iter().map(|o| o[0].clone()).collect(),
        periods: orbits.iter().map(|o| o.len() as u32).collect(),
        orbits,
        labels,
        arrived,
        x: xs.to_vec(),
        y: ys.to_vec(),
    })
}

/// `|P(z) − z|∞ < tol`.
fn residual_below(map: &ReturnMap, z: &[f64], tol: f64) -> bool {
    map.apply(z).is_ok_and(|pz| dist(&pz, z) < tol)
}

/// The Jacobian of `P` at the gait `z` when all its multipliers lie inside the
/// unit circle (and the model is not conservative: there one multiplier is 1).
fn stable_jacobian(map: &ReturnMap, z: &[f64]) -> Option<DMatrix<f64>> {
    if map.params.conservative() {
        return None;
    }
    let j = jacobian(map, z, 1, JacobianMethod::Central).ok()?;
    let m = multipliers(&j);
    (!m.is_empty() && m.iter().all(|m| m.modulus < 1.0)).then_some(j)
}

/// The solution `P` of the discrete Lyapunov equation `JᵀPJ − P = −Q`,
/// `Q = diag(q)` (Kronecker form `(Jᵀ ⊗ Jᵀ − I) vec P = −vec Q`), symmetric
/// positive definite when every eigenvalue of `J` lies inside the unit circle
/// (and `q > 0`); `None` otherwise.
pub fn lyapunov(j: &DMatrix<f64>, q: &[f64]) -> Option<DMatrix<f64>> {
    let n = j.nrows();
    let jt = j.transpose();
    let a = jt.kronecker(&jt) - DMatrix::<f64>::identity(n * n, n * n);
    let rhs = -DVector::from_column_slice(
        DMatrix::<f64>::from_diagonal(&DVector::from_column_slice(q)).as_slice(),
    );
    let x = a.lu().solve(&rhs)?;
    let p = DMatrix::from_column_slice(n, n, x.as_slice());
    let p = (&p + p.transpose()) * 0.5;
    (p.iter().all(|v| v.is_finite()) && p.clone().cholesky().is_some()).then_some(p)
}

/// A stable period-1 attractor's estimated capture region `V(z − z*) < level`.
#[derive(Clone, Debug, PartialEq)]
pub struct Capture {
    /// The attractor.
    pub z: Vec<f64>,
    /// The Lyapunov matrix of its linearization.
    pub p: DMatrix<f64>,
    /// The level `c` (units of `V`: those of `|e|²`, mixed as the section's).
    pub level: f64,
}

impl Capture {
    fn v(&self, z: &[f64]) -> f64 {
        let e = DVector::from_iterator(self.z.len(), z.iter().zip(&self.z).map(|(a, b)| a - b));
        (e.transpose() * &self.p * &e)[(0, 0)]
    }
    /// `V(z − z*) / c`: below 1 inside the region.
    pub fn depth(&self, z: &[f64]) -> f64 {
        self.v(z) / self.level
    }
}

/// Sample directions (unit vectors) for the capture test in `n` dimensions: the
/// coordinate axes, the principal axes of `p`, and [`RANDOM_DIRECTIONS`]
/// fixed pseudo-random ones, each with both signs. Deterministic.
fn directions(p: &DMatrix<f64>) -> Vec<DVector<f64>> {
    let n = p.nrows();
    let mut out: Vec<DVector<f64>> = Vec::new();
    for i in 0..n {
        let mut d = DVector::zeros(n);
        d[i] = 1.0;
        out.push(d);
    }
    let eig = p.clone().symmetric_eigen();
    out.extend(eig.eigenvectors.column_iter().map(|c| c.into_owned()));
    // xorshift64*, fixed seed: the same directions every run
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..RANDOM_DIRECTIONS {
        out.push(DVector::from_iterator(n, (0..n).map(|_| next())));
    }
    let mut both = Vec::with_capacity(2 * out.len());
    for d in out {
        let norm = d.norm();
        if norm > 0.0 && norm.is_finite() {
            let d = d / norm;
            both.push(-&d);
            both.push(d);
        }
    }
    both
}

/// The estimated capture regions of the stable gait `z` with Jacobian `j`: one
/// per weighting `Q` of the Lyapunov equation — `Q = I`, and `Q = I + 99 eᵢeᵢᵀ`
/// for each coordinate `i` (a heavier weight on `i` shortens the ellipsoid
/// along `i` and so lets it reach further along the others). Each sublevel set
/// on which `V` decreases is forward invariant, so their union is too: a cell in
/// any of them converges to `z`.
pub fn capture_regions(map: &ReturnMap, z: &[f64], j: &DMatrix<f64>) -> Vec<Capture> {
    let n = z.len();
    (0..=n)
        .filter_map(|i| {
            let q: Vec<f64> = (0..n)
                .map(|k| if k + 1 == i { 100.0 } else { 1.0 })
                .collect();
            capture_region(map, z, j, &q)
        })
        .collect()
}

/// The estimated capture region of the stable gait `z` with Jacobian `j` for
/// the weighting `q` (the diagonal of `Q`): the largest level `c = r²` such that
/// at it and at every smaller level tried — the ladder `r = CAPTURE_R0 · 2ʲ`
/// (`j ≤ CAPTURE_DOUBLINGS`), then `CAPTURE_BISECTIONS` (3) bisections (in `log r`)
/// between the last level that passed and the first that failed — each sampled
/// point `z + e` with `V(e) = r²` is admissible, does not fall in one stride, and
/// lands at `e'` with `V(e') ≤ V(e) − DECREASE_SHARE · q_min V(e)/λ_max(P)` (the
/// linearization guarantees `V(Je) = V(e) − eᵀQe ≤ V(e) − q_min V(e)/λ_max(P)`). `None` when even the
/// smallest level fails (or `P` does not exist).
pub fn capture_region(map: &ReturnMap, z: &[f64], j: &DMatrix<f64>, q: &[f64]) -> Option<Capture> {
    let p = lyapunov(j, q)?;
    let lmax = p.clone().symmetric_eigen().eigenvalues.max();
    let keep = 1.0 - DECREASE_SHARE * q.iter().fold(f64::INFINITY, |m, v| m.min(*v)) / lmax;
    let dirs = directions(&p);
    let cap = |level: f64| Capture {
        z: z.to_vec(),
        p: p.clone(),
        level,
    };
    let inward = |r: f64| {
        let c = cap(r * r);
        // one stride per direction, in parallel (`all` answers the same either way)
        dirs.par_iter().all(|d| {
            let scale = r / (d.transpose() * &p * d)[(0, 0)].sqrt();
            let zt: Vec<f64> = z.iter().zip(d.iter()).map(|(a, b)| a + scale * b).collect();
            map.admissible(&zt)
                && map.apply(&zt).is_ok_and(|next| {
                    next.iter().all(|v| v.is_finite()) && c.v(&next) <= keep * c.v(&zt)
                })
        })
    };
    let mut passed: Option<f64> = None;
    let mut failed: Option<f64> = None;
    for step in 0..=CAPTURE_DOUBLINGS {
        let r = CAPTURE_R0 * 2f64.powi(step as i32);
        if !inward(r) {
            failed = Some(r);
            break;
        }
        passed = Some(r);
    }
    let mut lo = passed?;
    let Some(mut hi) = failed else {
        return Some(cap(lo * lo));
    };
    for _ in 0..CAPTURE_BISECTIONS {
        let mid = (lo * hi).sqrt();
        if inward(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(cap(lo * lo))
}
