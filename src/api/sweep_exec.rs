//! Sweep jobs.

use super::error::ApiError;
use super::exec::{analysis_failure, common_model};
use super::exec::{check_parameter, CtxProgress};
use super::model_dto::{ModelDto, TouchdownDto};
use super::types::*;
use crate::analysis::sweep::{
    points_per_unit, run_sweep_part, sweep_units, Axis, Mode, PointOutcome, SweepPoint,
};
use crate::jobs::{JobContext, JobFailure};
use crate::model::{Params, SimOptions, Touchdown};

/// Limits.
pub const MAX_AXIS: usize = 10_000;
pub const MAX_POINTS: usize = 40_000;

pub struct SweepPlan {
    pub params: Params,
    pub touchdown: Touchdown,
    pub first: (String, Axis, Vec<f64>),
    pub second: Option<(String, Axis, Vec<f64>)>,
    pub mode: Mode,
    pub tol: f64,
    pub normalized: SweepRequest,
}

/// `n` evenly spaced values from `start` to `stop` (finite), all finite: where
/// `start + (stop − start)·i/(n − 1)` overflows (a range across most of the
/// doubles) the point is taken as `start·(1 − t) + stop·t` instead.
pub(crate) fn linspace(start: f64, stop: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if n == 1 {
                return start;
            }
            let v = start + (stop - start) * i as f64 / (n - 1) as f64;
            if v.is_finite() {
                v
            } else {
                let t = i as f64 / (n - 1) as f64;
                start * (1.0 - t) + stop * t
            }
        })
        .collect()
}

fn grid(
    field: &str,
    values: &Option<Vec<f64>>,
    range: &Option<RangeDto>,
) -> Result<Vec<f64>, ApiError> {
    match (values, range) {
        (Some(v), None) => {
            if v.is_empty() || v.len() > MAX_AXIS {
                return Err(ApiError::field(
                    format!("{field}values"),
                    format!("must have 1–{MAX_AXIS} values"),
                ));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(ApiError::field(
                    format!("{field}values[{i}]"),
                    "must be a finite number",
                ));
            }
            Ok(v.clone())
        }
        (None, Some(r)) => {
            if !(r.start.is_finite() && r.stop.is_finite()) {
                return Err(ApiError::field(
                    format!("{field}range"),
                    "start and stop must be finite",
                ));
            }
            if r.count == 0 || r.count as usize > MAX_AXIS {
                return Err(ApiError::field(
                    format!("{field}range.count"),
                    format!("must be in [1, {MAX_AXIS}]"),
                ));
            }
            Ok(linspace(r.start, r.stop, r.count as usize))
        }
        _ => Err(ApiError::field(
            format!("{field}values"),
            "give either values or range",
        )),
    }
}

fn axis(field: &str, name: &str, p: &Params) -> Result<Axis, ApiError> {
    let a = Axis::parse(name).ok_or_else(|| {
        ApiError::field(
            field,
            format!(
                "unknown parameter {name:?}; a model field, initial.speed or initial.angle_deg"
            ),
        )
    })?;
    if let Axis::Model(n) = &a {
        check_parameter(field, n, p)?;
    }
    Ok(a)
}

pub fn plan_sweep(req: &SweepRequest) -> Result<SweepPlan, ApiError> {
    let (model, params, initial, touchdown) = common_model(&req.model, &req.initial)?;
    let a1 = axis("parameter", &req.parameter, &params)?;
    let v1 = grid("", &req.values, &req.range)?;
    let second = match &req.second {
        None => None,
        Some(s) => {
            let a2 = axis("second.parameter", &s.parameter, &params)?;
            if s.parameter == req.parameter {
                return Err(ApiError::field(
                    "second.parameter",
                    "must differ from parameter",
                ));
            }
            let v2 = grid("second.", &s.values, &s.range)?;
            Some((s.parameter.clone(), a2, v2))
        }
    };
    let n = v1.len() * second.as_ref().map_or(1, |s| s.2.len());
    if n > MAX_POINTS {
        return Err(ApiError::field(
            "second",
            format!("{n} points; at most {MAX_POINTS}"),
        ));
    }
    let mode_dto = req.mode.unwrap_or_default();
    let transient = req.transient_strides.unwrap_or(60);
    let measure = req.measure_strides.unwrap_or(10);
    if transient > 2000 {
        return Err(ApiError::field("transient_strides", "must be in [0, 2000]"));
    }
    if measure == 0 || measure > 200 {
        return Err(ApiError::field("measure_strides", "must be in [1, 200]"));
    }
    let tol = req.tolerance.unwrap_or(1e-9);
    if !(tol.is_finite() && (1e-13..=1e-5).contains(&tol)) {
        return Err(ApiError::field("tolerance", "must be in [1e-13, 1e-5]"));
    }
    let mode = match mode_dto {
        SweepModeDto::Simulate => Mode::Simulate { transient, measure },
        SweepModeDto::Orbit => Mode::Orbit {
            settle: transient.max(1),
        },
    };
    let normalized = SweepRequest {
        model: Some(ModelDto::resolved(&model, &params)),
        initial: Some(initial.resolved(&params, &touchdown)),
        parameter: req.parameter.clone(),
        values: Some(v1.clone()),
        range: None,
        second: second.as_ref().map(|(n, _, v)| SecondAxisDto {
            parameter: n.clone(),
            values: Some(v.clone()),
            range: None,
        }),
        mode: Some(mode_dto),
        transient_strides: Some(transient),
        measure_strides: Some(measure),
        tolerance: Some(tol),
    };
    Ok(SweepPlan {
        params,
        touchdown,
        first: (req.parameter.clone(), a1, v1),
        second,
        mode,
        tol,
        normalized,
    })
}

/// The units `part` of a split job: `index` of `count` nearly equal pieces of
/// `units`.
pub fn part(units: usize, index: u32, count: u32) -> std::ops::Range<usize> {
    let (i, n) = (index as usize, (count as usize).max(1));
    (i * units / n)..((i + 1) * units / n)
}

/// Into how many chunks of about `chunk_cells` points to split the sweep
/// (`None`: it is small enough to run whole, or cannot be split: an orbit
/// sweep splits only between rows).
pub fn split_sweep(plan: &SweepPlan, chunk_cells: usize) -> Option<u32> {
    let nx = plan.first.2.len();
    let rows = plan.second.as_ref().map_or(1, |s| s.2.len());
    let units = sweep_units(plan.mode, nx, rows);
    let per = points_per_unit(plan.mode, nx);
    if units * per <= chunk_cells {
        return None;
    }
    let units_per_chunk = (chunk_cells / per).max(1);
    let count = units.div_ceil(units_per_chunk);
    (count >= 2).then(|| u32::try_from(count).ok()).flatten()
}

fn names(plan: &SweepPlan) -> Vec<String> {
    let mut names = vec![plan.first.0.clone()];
    if let Some((n, _, _)) = &plan.second {
        names.push(n.clone());
    }
    names
}

/// Runs chunk `index` of `count`: its points, in grid order.
pub fn run_sweep_chunk(
    plan: &SweepPlan,
    index: u32,
    count: u32,
    ctx: &JobContext,
) -> Result<Vec<SweepPointDto>, JobFailure> {
    let progress = CtxProgress(ctx);
    let second = plan.second.as_ref().map(|(_, a, v)| (a, v.as_slice()));
    let nx = plan.first.2.len();
    let rows = plan.second.as_ref().map_or(1, |s| s.2.len());
    let range = part(sweep_units(plan.mode, nx, rows), index, count);
    let pts = ctx
        .install(|| {
            run_sweep_part(
                &plan.params,
                &plan.touchdown,
                (&plan.first.1, &plan.first.2),
                second,
                plan.mode,
                SimOptions::with_rtol(plan.tol),
                range,
                &progress,
            )
        })
        .map_err(|e| analysis_failure(e, ctx))?;
    let names = names(plan);
    Ok(pts.into_iter().map(|p| point_dto(&names, p)).collect())
}

/// Joins the chunks' points (by index) into the sweep's result.
pub fn assemble_sweep(
    plan: &SweepPlan,
    parts: Vec<Vec<SweepPointDto>>,
) -> Result<SweepResult, JobFailure> {
    let mut shape = vec![plan.first.2.len()];
    if let Some((_, _, v)) = &plan.second {
        shape.push(v.len());
    }
    let points: Vec<SweepPointDto> = parts.into_iter().flatten().collect();
    let want: usize = shape.iter().product();
    if points.len() != want {
        return Err(JobFailure::Failed {
            title: "Incomplete sweep".into(),
            detail: format!("the chunks held {} of {want} points", points.len()),
        });
    }
    Ok(SweepResult {
        parameters: names(plan),
        shape,
        points,
    })
}

fn point_dto(names: &[String], p: SweepPoint) -> SweepPointDto {
    let mut z = [0.0; 4];
    if let Some(f) = &p.fixed_point {
        z[..f.len()].copy_from_slice(f);
    }
    SweepPointDto {
        values: names
            .iter()
            .cloned()
            .zip(p.values.iter().copied())
            .collect(),
        outcome: match &p.outcome {
            PointOutcome::Completed => PointOutcomeDto {
                status: "completed".into(),
                reason: None,
            },
            PointOutcome::Fell(f) => PointOutcomeDto {
                status: "fell".into(),
                reason: Some(f.reason.code().into()),
            },
            PointOutcome::NoConvergence => PointOutcomeDto {
                status: "no_convergence".into(),
                reason: None,
            },
            PointOutcome::Invalid(e) => PointOutcomeDto {
                status: "invalid".into(),
                reason: Some(e.to_string()),
            },
        },
        summary: p.summary.map(SummaryDto::from),
        fixed_point: p
            .fixed_point
            .as_ref()
            .map(|_| TouchdownDto::from_section(z, p.single_mass)),
        max_modulus: p.max_modulus,
    }
}

/// The whole sweep: its one chunk of one.
pub fn run_sweep_job(plan: &SweepPlan, ctx: &JobContext) -> Result<SweepResult, JobFailure> {
    let points = run_sweep_chunk(plan, 0, 1, ctx)?;
    assemble_sweep(plan, vec![points])
}
