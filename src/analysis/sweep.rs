//! Parameter sweeps (thesis Figures 4.3–4.8, 5.3–5.7, 6.2–6.8, 7.15): metrics
//! over a 1-D or 2-D grid, measured after transients (`simulate`) or on the
//! periodic orbit (`orbit`, each point seeded from its neighbour's fixed point).
//! Parallel over independent points (rayon); results in grid order and
//! deterministic (every point's computation is fixed by its inputs and its
//! seed, and seeds run along the first axis in order).

use super::fixed_point::{find_fixed_point, FixedPointOptions};
use super::return_map::ReturnMap;
use super::{AnalysisError, Progress, Silent};
use crate::model::{
    stride, summarize, Failure, NoObserver, ParamError, Params, SimOptions, Simulation, Summary,
    Touchdown,
};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A swept quantity.
#[derive(Clone, Debug, PartialEq)]
pub enum Axis {
    /// A model field by API name.
    Model(String),
    /// `initial.speed` (m/s).
    InitialSpeed,
    /// `initial.angle_deg` (degrees).
    InitialAngleDeg,
}

impl Axis {
    /// Parses an API name.
    pub fn parse(name: &str) -> Option<Axis> {
        match name {
            "initial.speed" => Some(Axis::InitialSpeed),
            "initial.angle_deg" => Some(Axis::InitialAngleDeg),
            n if Params::FIELDS.contains(&n) => Some(Axis::Model(n.to_string())),
            _ => None,
        }
    }
}

/// How each point is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Simulate `transient` strides, then summarise `measure` strides.
    Simulate { transient: u32, measure: u32 },
    /// Find the period-1 orbit (settling up to `settle` strides) and summarise it.
    Orbit { settle: u32 },
}

/// What happened at a point.
#[derive(Clone, Debug, PartialEq)]
pub enum PointOutcome {
    Completed,
    Fell(Failure),
    /// Orbit mode: Newton did not converge.
    NoConvergence,
    /// The parameter value is outside its valid range.
    Invalid(ParamError),
}

/// One grid point.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    pub values: Vec<f64>,
    pub outcome: PointOutcome,
    pub summary: Option<Summary>,
    /// Orbit mode: the fixed point.
    pub fixed_point: Option<Vec<f64>>,
    pub max_modulus: Option<f64>,
    pub single_mass: bool,
}

fn apply(
    base: &Params,
    init: &Touchdown,
    axes: &[(Axis, f64)],
) -> Result<(Params, Touchdown), ParamError> {
    let mut p = *base;
    let mut td = *init;
    for (a, v) in axes {
        match a {
            Axis::Model(name) => p = p.with(name, *v)?,
            Axis::InitialSpeed => td.speed = *v,
            Axis::InitialAngleDeg => td.angle = v.to_radians(),
        }
    }
    td.validate()?;
    Ok((p, td))
}

fn simulate_point(
    p: &Params,
    td: &Touchdown,
    opts: SimOptions,
    transient: u32,
    measure: u32,
) -> SweepPoint {
    let mut sim = Simulation::from_section_unchecked(p, td.resolve(p), opts);
    let mut recent = Vec::with_capacity(measure as usize);
    let total = transient + measure;
    let mut i = 0;
    let fail = stride::run(&mut sim, total, &mut NoObserver, |r| {
        if i >= transient {
            recent.push(*r);
        }
        i += 1;
        true
    });
    SweepPoint {
        values: vec![],
        outcome: fail.map_or(PointOutcome::Completed, PointOutcome::Fell),
        summary: if fail.is_none() {
            summarize(&recent, p.single_mass())
        } else {
            None
        },
        fixed_point: None,
        max_modulus: None,
        single_mass: p.single_mass(),
    }
}

fn orbit_point(p: &Params, z0: &[f64], opts: SimOptions, settle: u32) -> SweepPoint {
    let map = ReturnMap::new(*p, opts);
    let fo = FixedPointOptions {
        period: Some(1),
        settle_strides: settle,
        ..FixedPointOptions::default()
    };
    let single = p.single_mass();
    match find_fixed_point(&map, z0, &fo, &Silent) {
        Ok(fp) if fp.converged => SweepPoint {
            values: vec![],
            outcome: PointOutcome::Completed,
            summary: fp.summary,
            max_modulus: fp.max_modulus.is_finite().then_some(fp.max_modulus),
            fixed_point: Some(fp.z),
            single_mass: single,
        },
        Ok(fp) => SweepPoint {
            values: vec![],
            outcome: fp
                .failure
                .map_or(PointOutcome::NoConvergence, PointOutcome::Fell),
            summary: None,
            fixed_point: None,
            max_modulus: None,
            single_mass: single,
        },
        Err(_) => SweepPoint {
            values: vec![],
            outcome: PointOutcome::NoConvergence,
            summary: None,
            fixed_point: None,
            max_modulus: None,
            single_mass: single,
        },
    }
}

/// Runs the sweep over `first × second` (grid order: the first axis varies
/// fastest). Progress counts points.
pub fn run_sweep(
    base: &Params,
    init: &Touchdown,
    first: (&Axis, &[f64]),
    second: Option<(&Axis, &[f64])>,
    mode: Mode,
    opts: SimOptions,
    progress: &dyn Progress,
) -> Result<Vec<SweepPoint>, AnalysisError> {
    let units = sweep_units(mode, first.1.len(), second.map_or(1, |s| s.1.len()));
    run_sweep_part(base, init, first, second, mode, opts, 0..units, progress)
}

/// The independent units of a sweep, the pieces it may be split into: its
/// points when simulating, its rows (one value of the second axis) when
/// following orbits, because an orbit sweep seeds each point's Newton iteration
/// with the previous point's fixed point along the row.
pub fn sweep_units(mode: Mode, first_len: usize, rows: usize) -> usize {
    match mode {
        Mode::Simulate { .. } => first_len * rows,
        Mode::Orbit { .. } => rows,
    }
}

/// Points of a sweep per unit (see [`sweep_units`]).
pub fn points_per_unit(mode: Mode, first_len: usize) -> usize {
    match mode {
        Mode::Simulate { .. } => 1,
        Mode::Orbit { .. } => first_len,
    }
}

/// Runs the units `part` of the sweep (see [`sweep_units`]), returning their
/// points in grid order. Running every part and joining them in order gives
/// exactly [`run_sweep`]'s points. Progress counts the part's points.
#[allow(clippy::too_many_arguments)]
pub fn run_sweep_part(
    base: &Params,
    init: &Touchdown,
    first: (&Axis, &[f64]),
    second: Option<(&Axis, &[f64])>,
    mode: Mode,
    opts: SimOptions,
    part: std::ops::Range<usize>,
    progress: &dyn Progress,
) -> Result<Vec<SweepPoint>, AnalysisError> {
    let rows: Vec<Option<f64>> = match second {
        None => vec![None],
        Some((_, v)) => v.iter().map(|x| Some(*x)).collect(),
    };
    let units = sweep_units(mode, first.1.len(), rows.len());
    let part = part.start.min(units)..part.end.min(units);
    let total = (part.len() * points_per_unit(mode, first.1.len())).max(1);
    let done = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let tick = || {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        if !progress.report(n as f64 / total as f64) {
            stop.store(true, Ordering::Relaxed);
        }
    };
    let point_at = |x: f64, y: Option<f64>, seed: Option<&Vec<f64>>| -> SweepPoint {
        let mut axes = vec![(first.0.clone(), x)];
        if let (Some((a, _)), Some(y)) = (second, y) {
            axes.push((a.clone(), y));
        }
        let values: Vec<f64> = axes.iter().map(|(_, v)| *v).collect();
        let mut pt = match apply(base, init, &axes) {
            Err(e) => SweepPoint {
                values: vec![],
                outcome: PointOutcome::Invalid(e),
                summary: None,
                fixed_point: None,
                max_modulus: None,
                single_mass: base.single_mass(),
            },
            Ok((p, td)) => match mode {
                Mode::Simulate { transient, measure } => {
                    simulate_point(&p, &td, opts, transient, measure)
                }
                Mode::Orbit { settle } => {
                    let z0 = td.resolve(&p);
                    let mut pt = match seed {
                        Some(s) => orbit_point(&p, s, opts, settle),
                        None => orbit_point(&p, &z0, opts, settle),
                    };
                    if pt.outcome != PointOutcome::Completed && seed.is_some() {
                        pt = orbit_point(&p, &z0, opts, settle);
                    }
                    pt
                }
            },
        };
        pt.values = values;
        pt
    };
    let nx = first.1.len();
    let out: Vec<Vec<SweepPoint>> = match mode {
        Mode::Simulate { .. } => vec![part
            .into_par_iter()
            .map(|k| {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                let p = point_at(first.1[k % nx], rows[k / nx], None);
                tick();
                Some(p)
            })
            .collect::<Option<Vec<_>>>()
            .unwrap_or_default()],
        Mode::Orbit { .. } => rows[part]
            .par_iter()
            .map(|y| {
                let mut row = Vec::with_capacity(first.1.len());
                let mut seed: Option<Vec<f64>> = None;
                for x in first.1 {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let p = point_at(*x, *y, seed.as_ref());
                    if let Some(z) = &p.fixed_point {
                        seed = Some(z.clone());
                    }
                    row.push(p);
                    tick();
                }
                row
            })
            .collect(),
    };
    if stop.load(Ordering::Relaxed) {
        return Err(AnalysisError::Stopped);
    }
    Ok(out.into_iter().flatten().collect())
}
