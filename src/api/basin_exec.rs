//! Basin jobs.

use super::error::ApiError;
use super::exec::CtxProgress;
use super::exec::{analysis_failure, common_model};
use super::model_dto::{ModelDto, TouchdownDto};
use super::types::*;
use crate::analysis::basin::{basin, BasinOptions, Field};
use crate::analysis::ReturnMap;
use crate::jobs::{JobContext, JobFailure};
use crate::model::{Params, SimOptions, Touchdown};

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
    let v = (0..n)
        .map(|i| s + (e - s) * i as f64 / (n - 1) as f64)
        .collect();
    Ok((f, v))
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
    let single = plan.params.single_mass();
    Ok(BasinResult {
        attractors: b
            .attractors
            .iter()
            .map(|a| TouchdownDto::from_section(map.full(a), single))
            .collect(),
        labels: b.labels,
        x: b.x,
        y: b.y,
    })
}
