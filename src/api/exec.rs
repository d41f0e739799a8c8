//! Validation and execution of each job kind: the bridge from API types to the
//! core. `normalize_*` runs at submission (errors → 422, nothing enqueued);
//! `run_*` runs on a worker.

use super::error::ApiError;
use super::model_dto::TouchdownDto;
use super::types::*;
use crate::integrate::Method;
use crate::jobs::{Executor, JobContext, JobFailure, JobKind};
use crate::model::{
    summarize, NoObserver, Params, SimOptions, Simulation, StrideOutcome, Touchdown,
    TrajectorySampler,
};
use serde::de::DeserializeOwned;
use serde_json::Value;

fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), ApiError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ApiError::field(
            field,
            format!("must be in [{lo}, {hi}], got {v}"),
        ))
    }
}

/// A simulation request with everything resolved.
pub struct SimulationPlan {
    pub params: Params,
    pub touchdown: Touchdown,
    pub strides: u32,
    pub measure: u32,
    pub sample_hz: f64,
    pub opts: SimOptions,
    pub normalized: SimulationRequest,
}

/// Validates a simulation request and fills in its defaults.
pub fn plan_simulation(req: &SimulationRequest) -> Result<SimulationPlan, ApiError> {
    let model = req.model.clone().unwrap_or_default();
    let params = model.to_params().map_err(|e| ApiError::param("model", e))?;
    let initial = req.initial.clone().unwrap_or_default();
    let touchdown = initial.to_touchdown().map_err(|e| ApiError::param("", e))?;
    let strides = req.strides.unwrap_or(20);
    if strides == 0 || strides > limits::MAX_STRIDES {
        return Err(ApiError::field(
            "strides",
            format!("must be in [1, {}], got {strides}", limits::MAX_STRIDES),
        ));
    }
    let measure = req.measure_strides.unwrap_or(strides.min(10));
    if measure == 0 || measure > strides {
        return Err(ApiError::field(
            "measure_strides",
            format!("must be in [1, strides = {strides}], got {measure}"),
        ));
    }
    let sample_hz = req.sample_hz.unwrap_or(0.0);
    check_range("sample_hz", sample_hz, 0.0, limits::MAX_SAMPLE_HZ)?;
    let tol = req.tolerance.unwrap_or(1e-9);
    check_range(
        "tolerance",
        tol,
        limits::MIN_TOLERANCE,
        limits::MAX_TOLERANCE,
    )?;
    let method = req.method.unwrap_or_default();
    let mut opts = SimOptions::with_rtol(tol);
    opts.integrator.method = match method {
        MethodDto::Dop853 => Method::Dop853,
        MethodDto::Dopri5 => Method::Dopri5,
    };
    let normalized = SimulationRequest {
        model: Some(model.resolved(&params)),
        initial: Some(initial.resolved(&params, &touchdown)),
        strides: Some(strides),
        measure_strides: Some(measure),
        sample_hz: Some(sample_hz),
        tolerance: Some(tol),
        method: Some(method),
    };
    Ok(SimulationPlan {
        params,
        touchdown,
        strides,
        measure,
        sample_hz,
        opts,
        normalized,
    })
}

fn stride_dto(r: &crate::model::StrideRecord, single: bool) -> StrideDto {
    StrideDto {
        index: r.index,
        touchdown: TouchdownDto::from_section(r.touchdown, single),
        t_touchdown: r.t_touchdown,
        t_liftoff: r.t_liftoff,
        duration: r.duration,
        stance_duration: r.stance_duration,
        length: r.length,
        avg_speed: r.avg_speed,
        peak_load_force: r.peak_load_force,
        min_load_force: r.min_load_force,
    }
}

/// Runs a planned simulation, checking for cancellation between strides.
pub fn run_simulation(
    plan: &SimulationPlan,
    ctx: &JobContext,
) -> Result<SimulationResult, JobFailure> {
    let p = &plan.params;
    let single = p.single_mass();
    let mut sim =
        Simulation::new(p, &plan.touchdown, plan.opts).map_err(|e| JobFailure::Failed {
            title: "Invalid model".into(),
            detail: e.to_string(),
        })?;
    let mut records = Vec::with_capacity(plan.strides as usize);
    let mut sampler = TrajectorySampler::new(plan.sample_hz, limits::MAX_SAMPLES);
    let mut failure = None;
    for i in 0..plan.strides {
        ctx.checkpoint()?;
        let out = if plan.sample_hz > 0.0 {
            sim.run_stride(&mut sampler)
        } else {
            sim.run_stride(&mut NoObserver)
        };
        match out {
            StrideOutcome::Completed(r) => records.push(r),
            StrideOutcome::Failed(f) => {
                failure = Some(f);
                break;
            }
        }
        ctx.set_progress((i + 1) as f64 / plan.strides as f64);
    }
    let measured = &records[records.len().saturating_sub(plan.measure as usize)..];
    let summary = summarize(measured, single).map(SummaryDto::from);
    let outcome = match failure {
        None => OutcomeDto {
            status: "completed".into(),
            reason: None,
            detail: None,
            time: sim.time(),
            stride: records.len() as u32,
        },
        Some(f) => OutcomeDto {
            status: "fell".into(),
            reason: Some(f.reason.code().into()),
            detail: Some(f.reason.describe().into()),
            time: f.time,
            stride: f.stride,
        },
    };
    let truncated = plan.sample_hz > 0.0 && sampler.out.len() >= limits::MAX_SAMPLES;
    Ok(SimulationResult {
        outcome,
        strides: records.iter().map(|r| stride_dto(r, single)).collect(),
        summary,
        trajectory: (plan.sample_hz > 0.0).then(|| sampler.out.into()),
        trajectory_truncated: truncated,
    })
}

/// Validates a request of `kind` and returns it normalized (as stored).
pub fn normalize(kind: JobKind, body: &Value) -> Result<Value, ApiError> {
    match kind {
        JobKind::Simulation => {
            let req: SimulationRequest = from_value(body)?;
            let plan = plan_simulation(&req)?;
            to_value(&plan.normalized)
        }
        other => Err(ApiError::NotFound(format!(
            "job kind {} is not available yet",
            other.as_str()
        ))),
    }
}

fn from_value<T: DeserializeOwned>(v: &Value) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let field = e.path().to_string();
        ApiError::field(
            if field == "." { "body".into() } else { field },
            e.into_inner().to_string(),
        )
    })
}

fn to_value<T: serde::Serialize>(v: &T) -> Result<Value, ApiError> {
    serde_json::to_value(v).map_err(|e| ApiError::Internal(e.to_string()))
}

/// The executor the job system runs.
pub struct CoreExecutor;

impl Executor for CoreExecutor {
    fn execute(
        &self,
        kind: JobKind,
        request: &Value,
        ctx: &JobContext,
    ) -> Result<Value, JobFailure> {
        let bad = |e: ApiError| JobFailure::Failed {
            title: "Invalid stored request".into(),
            detail: e.to_string(),
        };
        let out = match kind {
            JobKind::Simulation => {
                let req: SimulationRequest = from_value(request).map_err(bad)?;
                let plan = plan_simulation(&req).map_err(bad)?;
                serde_json::to_value(run_simulation(&plan, ctx)?)
            }
            other => {
                return Err(JobFailure::Failed {
                    title: "Unsupported job kind".into(),
                    detail: format!("{} jobs are not available in this version", other.as_str()),
                })
            }
        };
        out.map_err(|e| JobFailure::Failed {
            title: "Result encoding".into(),
            detail: e.to_string(),
        })
    }
}
