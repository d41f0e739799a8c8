//! Basin jobs.

use super::error::ApiError;
use super::exec::CtxProgress;
use super::exec::{analysis_failure, common_model};
use super::model_dto::{ModelDto, TouchdownDto};
use super::types::*;
use crate::analysis::basin::{basin, basin_ends, basin_from_ends, Basin, BasinOptions, End, Field};
use crate::analysis::ReturnMap;
use crate::jobs::{JobContext, JobFailure};
use crate::model::{Params, SimOptions, Touchdown};
use serde_json::{json, Value};

pub struct BasinPlan {
    pub params: Params,
    pub touchdown: Touchdown,
    pub x: (Field, Vec<f64>),
    pub y: (Field, Vec<f64>),
    pub opts: BasinOptions,
    pub tol: f64,
    pub normalized: BasinRequest,
}

fn axis(name: &str, a: &BasinAxisDto, n: u32, single: bool) -> Result<(Field, Vec<f64>), ApiError> {
    let f = Field::parse(&a.field).ok_or_else(|| {
        ApiError::field(
            format!("{name}.field"),
            "must be speed, angle_deg, load_height or load_velocity",
        )
    })?;
    if single && matches!(f, Field::LoadHeight | Field::LoadVelocity) {
        return Err(ApiError::field(
            format!("{name}.field"),
            "the single-mass model has no load coordinates",
        ));
    }
    let (s, e) = (a.range.start, a.range.stop);
    if !(s.is_finite() && e.is_finite() && s < e) {
        return Err(ApiError::field(
            format!("{name}.range"),
            "start and stop must be finite with start < stop",
        ));
    }
    Ok((f, super::sweep_exec::linspace(s, e, n as usize)))
}

pub fn plan_basin(req: &BasinRequest) -> Result<BasinPlan, ApiError> {
    let (model, params, initial, touchdown) = common_model(&req.model, &req.initial)?;
    let [nx, ny] = req.resolution;
    for (i, n) in [nx, ny].iter().enumerate() {
        if !(2..=500).contains(n) {
            return Err(ApiError::field(
                format!("resolution[{i}]"),
                "must be in [2, 500]",
            ));
        }
    }
    if nx as u64 * ny as u64 > 40_000 {
        return Err(ApiError::field("resolution", "at most 40000 cells"));
    }
    let single = params.single_mass();
    let x = axis("x", &req.x, nx, single)?;
    let y = axis("y", &req.y, ny, single)?;
    if x.0 == y.0 {
        return Err(ApiError::field("y.field", "must differ from x.field"));
    }
    let strides = req.strides.unwrap_or(60);
    if !(1..=2000).contains(&strides) {
        return Err(ApiError::field("strides", "must be in [1, 2000]"));
    }
    let tol = req.tolerance.unwrap_or(1e-9);
    if !(tol.is_finite() && (1e-12..=1e-5).contains(&tol)) {
        return Err(ApiError::field("tolerance", "must be in [1e-12, 1e-5]"));
    }
    let normalized = BasinRequest {
        model: Some(ModelDto::resolved(&model, &params)),
        initial: Some(initial.resolved(&params, &touchdown)),
        x: req.x.clone(),
        y: req.y.clone(),
        resolution: req.resolution,
        strides: Some(strides),
        tolerance: Some(tol),
    };
    Ok(BasinPlan {
        params,
        touchdown,
        x,
        y,
        opts: BasinOptions {
            strides,
            ..BasinOptions::default()
        },
        tol,
        normalized,
    })
}

fn cells(plan: &BasinPlan) -> usize {
    plan.x.1.len() * plan.y.1.len()
}

/// Into how many chunks of about `chunk_cells` cells to split the basin's
/// first pass (`None`: small enough to run whole).
pub fn split_basin(plan: &BasinPlan, chunk_cells: usize) -> Option<u32> {
    let n = cells(plan);
    let count = n.div_ceil(chunk_cells.max(1));
    (n > chunk_cells && count >= 2)
        .then(|| u32::try_from(count).ok())
        .flatten()
}

/// Pass 1 of chunk `index` of `count`: where each of its cells ended, as JSON
/// (`null`: fell; `{"settled": z}`, `{"periodic": [z₁, …, z_k]}` or
/// `{"moving": z}`, section coordinates).
pub fn run_basin_chunk(
    plan: &BasinPlan,
    index: u32,
    count: u32,
    ctx: &JobContext,
) -> Result<Value, JobFailure> {
    let map = ReturnMap::new(plan.params, SimOptions::with_rtol(plan.tol));
    let z = plan.touchdown.resolve(&plan.params);
    let progress = CtxProgress(ctx);
    let range = super::sweep_exec::part(cells(plan), index, count);
    let ends = ctx
        .install(|| {
            basin_ends(
                &map, &z, plan.x.0, &plan.x.1, plan.y.0, &plan.y.1, &plan.opts, range, &progress,
            )
        })
        .map_err(|e| analysis_failure(e, ctx))?;
    Ok(Value::Array(
        ends.into_iter()
            .map(|e| match e {
                End::Fell => Value::Null,
                End::Settled(z) => json!({ "settled": z }),
                End::Periodic(orbit) => json!({ "periodic": orbit }),
                End::Moving(z) => json!({ "moving": z }),
            })
            .collect(),
    ))
}

fn end_of(v: &Value) -> Option<End> {
    let vec =
        |z: &Value| -> Option<Vec<f64>> { z.as_array()?.iter().map(|x| x.as_f64()).collect() };
    match v {
        Value::Null => Some(End::Fell),
        Value::Object(m) => match (m.get("settled"), m.get("periodic"), m.get("moving")) {
            (Some(z), None, None) => vec(z).map(End::Settled),
            (None, Some(o), None) => {
                let orbit: Option<Vec<Vec<f64>>> = o.as_array()?.iter().map(vec).collect();
                orbit.filter(|o| o.len() >= 2).map(End::Periodic)
            }
            (None, None, Some(z)) => vec(z).map(End::Moving),
            _ => None,
        },
        _ => None,
    }
}

/// Joins the chunks' first passes (by index) and runs the second pass.
pub fn assemble_basin(
    plan: &BasinPlan,
    parts: &[Value],
    ctx: &JobContext,
) -> Result<BasinResult, JobFailure> {
    let corrupt = |d: String| JobFailure::Failed {
        title: "Incomplete basin".into(),
        detail: d,
    };
    let mut ends = Vec::with_capacity(cells(plan));
    for p in parts {
        let a = p
            .as_array()
            .ok_or_else(|| corrupt("a chunk's result is not a list".into()))?;
        for e in a {
            ends.push(end_of(e).ok_or_else(|| corrupt(format!("a cell's end is malformed: {e}")))?);
        }
    }
    if ends.len() != cells(plan) {
        return Err(corrupt(format!(
            "the chunks held {} of {} cells",
            ends.len(),
            cells(plan)
        )));
    }
    let map = ReturnMap::new(plan.params, SimOptions::with_rtol(plan.tol));
    let progress = CtxProgress(ctx);
    let b = basin_from_ends(&map, ends, &plan.x.1, &plan.y.1, &plan.opts, &progress)
        .map_err(|e| analysis_failure(e, ctx))?;
    Ok(result(plan, &map, b))
}

fn result(plan: &BasinPlan, map: &ReturnMap, b: Basin) -> BasinResult {
    let single = plan.params.single_mass();
    BasinResult {
        attractors: b
            .attractors
            .iter()
            .map(|a| TouchdownDto::from_section(map.full(a), single))
            .collect(),
        periods: b.periods,
        orbits: b
            .orbits
            .iter()
            .map(|o| {
                o.iter()
                    .map(|a| TouchdownDto::from_section(map.full(a), single))
                    .collect()
            })
            .collect(),
        labels: b.labels,
        arrived: b.arrived,
        x: b.x,
        y: b.y,
    }
}

pub fn run_basin(plan: &BasinPlan, ctx: &JobContext) -> Result<BasinResult, JobFailure> {
    let map = ReturnMap::new(plan.params, SimOptions::with_rtol(plan.tol));
    let z = plan.touchdown.resolve(&plan.params);
    let progress = CtxProgress(ctx);
    let b = ctx
        .install(|| {
            basin(
                &map, &z, plan.x.0, &plan.x.1, plan.y.0, &plan.y.1, &plan.opts, &progress,
            )
        })
        .map_err(|e| analysis_failure(e, ctx))?;
    Ok(result(plan, &map, b))
}
