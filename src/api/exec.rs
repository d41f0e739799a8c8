//! Validation and execution of each job kind: the bridge from API types to the
//! core. `normalize_*` runs at submission (errors → 422, nothing enqueued);
//! `run_*` runs on a worker.

use super::error::ApiError;
use super::model_dto::{InitialDto, ModelDto, TouchdownDto};
use super::types::*;
use crate::analysis::continuation::{continue_with_seeds, ContinuationOptions, Seed};
use crate::analysis::fixed_point::MAX_PERIOD;
use crate::analysis::{
    find_fixed_point, AnalysisError, FixedPointOptions, JacobianMethod, Progress, ReturnMap,
    Stability,
};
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
    let (model, params, initial, touchdown) = common_model(&req.model, &req.initial)?;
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
        trajectory: Some(req.trajectory.unwrap_or_default()),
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
    let window = match plan.normalized.trajectory.unwrap_or_default() {
        TrajectoryWindow::All => 0,
        TrajectoryWindow::Measured => plan.strides - plan.measure,
    };
    for i in 0..plan.strides {
        ctx.checkpoint()?;
        if i == window && window > 0 {
            sampler.set_from(sim.time());
        }
        let out = if plan.sample_hz > 0.0 && i >= window {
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

/// Reports to the job context; stops when the job is cancelled or timed out.
pub(crate) struct CtxProgress<'a>(pub(crate) &'a JobContext);
impl Progress for CtxProgress<'_> {
    fn report(&self, f: f64) -> bool {
        self.0.set_progress(f);
        self.0.interrupted().is_none()
    }
}

pub(crate) fn analysis_failure(e: AnalysisError, ctx: &JobContext) -> JobFailure {
    match e {
        AnalysisError::Stopped => ctx.interrupted().unwrap_or(JobFailure::Cancelled),
        AnalysisError::Param(p) => JobFailure::Failed {
            title: "Invalid parameter".into(),
            detail: p.to_string(),
        },
    }
}

pub(crate) fn common_model(
    model: &Option<ModelDto>,
    initial: &Option<InitialDto>,
) -> Result<(ModelDto, Params, InitialDto, Touchdown), ApiError> {
    let model = model.clone().unwrap_or_default();
    let params = model.to_params().map_err(|e| ApiError::param("model", e))?;
    let initial = initial.clone().unwrap_or_default();
    let touchdown = initial.to_touchdown().map_err(|e| ApiError::param("", e))?;
    Ok((model, params, initial, touchdown))
}

fn analysis_opts(tol: f64) -> SimOptions {
    SimOptions::with_rtol(tol)
}

/// A fixed-point request, validated and resolved.
pub struct FixedPointPlan {
    pub params: Params,
    pub touchdown: Touchdown,
    pub tol: f64,
    pub opts: FixedPointOptions,
    pub normalized: FixedPointRequest,
}

/// A requested `period` (strides): 1 to the analysis's longest.
fn check_period(k: u32) -> Result<(), ApiError> {
    if (1..=MAX_PERIOD).contains(&k) {
        Ok(())
    } else {
        Err(ApiError::field(
            "period",
            format!("must be in [1, {MAX_PERIOD}], got {k}"),
        ))
    }
}

pub fn plan_fixed_point(req: &FixedPointRequest) -> Result<FixedPointPlan, ApiError> {
    let (model, params, initial, touchdown) = common_model(&req.model, &req.initial)?;
    if let Some(k) = req.period {
        check_period(k)?;
    }
    let tol = req.tolerance.unwrap_or(1e-10);
    check_range("tolerance", tol, limits::MIN_TOLERANCE, 1e-6)?;
    let settle = req.settle_strides.unwrap_or(200);
    if settle > 5000 {
        return Err(ApiError::field(
            "settle_strides",
            format!("must be in [0, 5000], got {settle}"),
        ));
    }
    let jac = req.jacobian.unwrap_or_default();
    let opts = FixedPointOptions {
        period: req.period,
        settle_strides: settle,
        tol: (tol * 10.0).max(1e-12),
        jacobian: match jac {
            JacobianDto::Central => JacobianMethod::Central,
            JacobianDto::ThesisForward => JacobianMethod::ThesisForward,
            JacobianDto::Variational => JacobianMethod::Variational,
        },
        ..FixedPointOptions::default()
    };
    let normalized = FixedPointRequest {
        model: Some(model.resolved(&params)),
        initial: Some(initial.resolved(&params, &touchdown)),
        period: req.period,
        tolerance: Some(tol),
        settle_strides: Some(settle),
        jacobian: Some(jac),
    };
    Ok(FixedPointPlan {
        params,
        touchdown,
        tol,
        opts,
        normalized,
    })
}

fn eig(m: &[crate::analysis::Multiplier]) -> Vec<EigenvalueDto> {
    m.iter()
        .map(|m| EigenvalueDto {
            re: m.re,
            im: m.im,
            modulus: m.modulus,
        })
        .collect()
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

pub fn run_fixed_point(
    plan: &FixedPointPlan,
    ctx: &JobContext,
) -> Result<FixedPointResult, JobFailure> {
    let map = ReturnMap::new(plan.params, analysis_opts(plan.tol));
    let z0 = plan.touchdown.resolve(&plan.params);
    let fp = find_fixed_point(&map, &z0, &plan.opts, &CtxProgress(ctx))
        .map_err(|e| analysis_failure(e, ctx))?;
    let single = plan.params.single_mass();
    let outcome = match fp.failure {
        None => OutcomeDto {
            status: "completed".into(),
            reason: None,
            detail: None,
            time: 0.0,
            stride: fp.iterations,
        },
        Some(f) => OutcomeDto {
            status: "fell".into(),
            reason: Some(f.reason.code().into()),
            detail: Some(f.reason.describe().into()),
            time: f.time,
            stride: f.stride,
        },
    };
    Ok(FixedPointResult {
        converged: fp.converged,
        period: fp.period,
        fixed_point: TouchdownDto::from_section(map.full(&fp.z), single),
        residual: finite(fp.residual),
        iterations: fp.iterations,
        jacobian: fp.jacobian.clone(),
        eigenvalues: eig(&fp.multipliers),
        max_modulus: finite(fp.max_modulus),
        stable: fp.stability == Stability::Stable && fp.converged,
        stability: match fp.stability {
            Stability::Stable => "stable",
            Stability::Unstable => "unstable",
            Stability::Neutral => "neutral",
        }
        .into(),
        outcome,
        summary: fp.summary.map(SummaryDto::from),
    })
}

/// A continuation request, validated and resolved.
pub struct ContinuationPlan {
    pub params: Params,
    pub touchdown: Touchdown,
    pub seeds: Vec<Seed>,
    pub tol: f64,
    pub opts: ContinuationOptions,
    pub normalized: ContinuationRequest,
}

/// Checks a parameter name against the model (and its torque law).
pub fn check_parameter(field: &str, name: &str, p: &Params) -> Result<(), ApiError> {
    if !Params::FIELDS.contains(&name) {
        return Err(ApiError::field(
            field,
            format!(
                "unknown model field {name:?}; one of {}",
                Params::FIELDS.join(", ")
            ),
        ));
    }
    if p.get(name).is_none() {
        return Err(ApiError::field(
            field,
            format!("{name} does not belong to the model's hip-torque law"),
        ));
    }
    Ok(())
}

pub fn plan_continuation(req: &ContinuationRequest) -> Result<ContinuationPlan, ApiError> {
    let (model, params, initial, touchdown) = common_model(&req.model, &req.initial)?;
    check_parameter("parameter", &req.parameter, &params)?;
    let period = req.period.unwrap_or(1);
    check_period(period)?;
    let (a, b) = (req.range.start, req.range.stop);
    if !a.is_finite() {
        return Err(ApiError::field("range.start", "must be a finite number"));
    }
    if !b.is_finite() || a == b {
        return Err(ApiError::field(
            "range.stop",
            "must be a finite number different from start",
        ));
    }
    for (f, v) in [("range.start", a), ("range.stop", b)] {
        params
            .with(&req.parameter, v)
            .map_err(|e| ApiError::field(f, e.message))?;
    }
    if !(req.step.is_finite() && req.step > 0.0) {
        return Err(ApiError::field("step", "must be a positive number"));
    }
    let steps = ((b - a).abs() / req.step).ceil();
    if steps > 5000.0 {
        return Err(ApiError::field(
            "step",
            format!("gives {steps} steps; at most 5000"),
        ));
    }
    let tol = req.tolerance.unwrap_or(1e-10);
    check_range("tolerance", tol, limits::MIN_TOLERANCE, 1e-6)?;
    let given = req.seeds.as_deref().unwrap_or_default();
    if given.len() > 8 {
        return Err(ApiError::field("seeds", "at most 8 seeds"));
    }
    let mut seeds = Vec::with_capacity(given.len());
    for (i, sd) in given.iter().enumerate() {
        let v = sd.value;
        if !(v.is_finite() && v >= a.min(b) && v <= a.max(b)) {
            return Err(ApiError::field(
                format!("seeds[{i}].value"),
                "must lie in the range",
            ));
        }
        params
            .with(&req.parameter, v)
            .map_err(|e| ApiError::field(format!("seeds[{i}].value"), e.message))?;
        let touchdown = sd
            .initial
            .to_touchdown()
            .map_err(|e| ApiError::field(format!("seeds[{i}].{}", e.field), e.message))?;
        seeds.push(Seed {
            value: v,
            touchdown,
        });
    }
    let opts = ContinuationOptions {
        parameter: req.parameter.clone(),
        start: a,
        stop: b,
        step: req.step,
        tol: (tol * 10.0).max(1e-12),
        max_points: (4.0 * steps) as usize + 100,
        from_seed: false,
        period,
    };
    let normalized = ContinuationRequest {
        model: Some(model.resolved(&params)),
        initial: Some(initial.resolved(&params, &touchdown)),
        parameter: req.parameter.clone(),
        range: req.range,
        step: req.step,
        tolerance: Some(tol),
        seeds: req.seeds.clone().filter(|s| !s.is_empty()),
        period: Some(period),
    };
    Ok(ContinuationPlan {
        params,
        touchdown,
        seeds,
        tol,
        opts,
        normalized,
    })
}

pub fn run_continuation(
    plan: &ContinuationPlan,
    ctx: &JobContext,
) -> Result<ContinuationResult, JobFailure> {
    let single = plan.params.single_mass();
    let (r, seed_of) = continue_with_seeds(
        &plan.params,
        analysis_opts(plan.tol),
        &plan.touchdown,
        &plan.seeds,
        &plan.opts,
        &CtxProgress(ctx),
    )
    .map_err(|e| analysis_failure(e, ctx))?;
    let td = |z: &[f64]| {
        let mut f = [0.0; 4];
        f[..z.len()].copy_from_slice(z);
        TouchdownDto::from_section(f, single)
    };
    let bif = |b: &crate::analysis::continuation::Bifurcation| BifurcationDto {
        value: b.value,
        fixed_point: td(&b.z),
        branch: b.branch,
    };
    Ok(ContinuationResult {
        parameter: plan.opts.parameter.clone(),
        period: plan.opts.period,
        branches: r
            .branches
            .iter()
            .zip(&seed_of)
            .map(|(b, seed)| BranchDto {
                seed: seed.map(|k| k as u32),
                points: b
                    .iter()
                    .map(|p| BranchPointDto {
                        value: p.value,
                        fixed_point: td(&p.z),
                        max_modulus: finite(p.max_modulus),
                        stable: p.stable,
                        eigenvalues: eig(&p.multipliers),
                    })
                    .collect(),
            })
            .collect(),
        folds: r.folds.iter().map(bif).collect(),
        period_doublings: r.period_doublings.iter().map(bif).collect(),
        gaps: r
            .gaps
            .iter()
            .map(|g| GapDto {
                value: g.value,
                reason: g.reason.clone(),
            })
            .collect(),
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
        JobKind::FixedPoint => to_value(&plan_fixed_point(&from_value(body)?)?.normalized),
        JobKind::Continuation => to_value(&plan_continuation(&from_value(body)?)?.normalized),
        JobKind::PoleDesign => {
            to_value(&super::pole_exec::plan_pole_design(&from_value(body)?)?.normalized)
        }
        JobKind::Sweep => to_value(&super::sweep_exec::plan_sweep(&from_value(body)?)?.normalized),
        JobKind::Basin => to_value(&super::basin_exec::plan_basin(&from_value(body)?)?.normalized),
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

/// A stored request that no longer validates (a job from another version).
fn stored(e: ApiError) -> JobFailure {
    JobFailure::Failed {
        title: "Invalid stored request".into(),
        detail: e.to_string(),
    }
}

/// A result that could not be turned into JSON (or a chunk's back from it).
fn encoding(e: serde_json::Error) -> JobFailure {
    JobFailure::Failed {
        title: "Result encoding".into(),
        detail: e.to_string(),
    }
}

fn not_split(kind: JobKind) -> JobFailure {
    JobFailure::Failed {
        title: "Not splittable".into(),
        detail: format!("{} jobs are not split into chunks", kind.as_str()),
    }
}

fn sweep_plan(request: &Value) -> Result<super::sweep_exec::SweepPlan, ApiError> {
    super::sweep_exec::plan_sweep(&from_value(request)?)
}

fn basin_plan(request: &Value) -> Result<super::basin_exec::BasinPlan, ApiError> {
    super::basin_exec::plan_basin(&from_value(request)?)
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
        let out = match kind {
            JobKind::Simulation => {
                let req: SimulationRequest = from_value(request).map_err(stored)?;
                let plan = plan_simulation(&req).map_err(stored)?;
                serde_json::to_value(run_simulation(&plan, ctx)?)
            }
            JobKind::FixedPoint => {
                let plan =
                    plan_fixed_point(&from_value(request).map_err(stored)?).map_err(stored)?;
                serde_json::to_value(run_fixed_point(&plan, ctx)?)
            }
            JobKind::Continuation => {
                let plan =
                    plan_continuation(&from_value(request).map_err(stored)?).map_err(stored)?;
                serde_json::to_value(run_continuation(&plan, ctx)?)
            }
            JobKind::Basin => {
                let plan = basin_plan(request).map_err(stored)?;
                serde_json::to_value(super::basin_exec::run_basin(&plan, ctx)?)
            }
            JobKind::Sweep => {
                let plan = sweep_plan(request).map_err(stored)?;
                serde_json::to_value(super::sweep_exec::run_sweep_job(&plan, ctx)?)
            }
            JobKind::PoleDesign => {
                let plan =
                    super::pole_exec::plan_pole_design(&from_value(request).map_err(stored)?)
                        .map_err(stored)?;
                serde_json::to_value(super::pole_exec::run_pole_design(&plan, ctx)?)
            }
        };
        out.map_err(encoding)
    }

    fn split(&self, kind: JobKind, request: &Value, chunk_cells: usize) -> Option<u32> {
        match kind {
            JobKind::Sweep => {
                super::sweep_exec::split_sweep(&sweep_plan(request).ok()?, chunk_cells)
            }
            JobKind::Basin => {
                super::basin_exec::split_basin(&basin_plan(request).ok()?, chunk_cells)
            }
            _ => None,
        }
    }

    fn execute_chunk(
        &self,
        kind: JobKind,
        request: &Value,
        index: u32,
        count: u32,
        ctx: &JobContext,
    ) -> Result<Value, JobFailure> {
        match kind {
            JobKind::Sweep => {
                let plan = sweep_plan(request).map_err(stored)?;
                serde_json::to_value(super::sweep_exec::run_sweep_chunk(
                    &plan, index, count, ctx,
                )?)
                .map_err(encoding)
            }
            JobKind::Basin => {
                let plan = basin_plan(request).map_err(stored)?;
                super::basin_exec::run_basin_chunk(&plan, index, count, ctx)
            }
            other => Err(not_split(other)),
        }
    }

    fn assemble(
        &self,
        kind: JobKind,
        request: &Value,
        parts: Vec<Value>,
        ctx: &JobContext,
    ) -> Result<Value, JobFailure> {
        match kind {
            JobKind::Sweep => {
                let plan = sweep_plan(request).map_err(stored)?;
                let parts = parts
                    .into_iter()
                    .map(serde_json::from_value)
                    .collect::<Result<Vec<Vec<SweepPointDto>>, _>>()
                    .map_err(encoding)?;
                serde_json::to_value(super::sweep_exec::assemble_sweep(&plan, parts)?)
                    .map_err(encoding)
            }
            JobKind::Basin => {
                let plan = basin_plan(request).map_err(stored)?;
                serde_json::to_value(super::basin_exec::assemble_basin(&plan, &parts, ctx)?)
                    .map_err(encoding)
            }
            other => Err(not_split(other)),
        }
    }
}
