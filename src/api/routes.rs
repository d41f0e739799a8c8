//! The handlers.

use super::error::{ApiError, ApiJson, Problem};
use super::exec;
use super::model_dto::{ModelDto, PresetName};
use super::types::*;
use super::AppState;
use crate::jobs::{JobKind, JobRecord, ListFilter};
use crate::model::Preset;
use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use std::time::Duration;
use utoipa::IntoParams;

/// `Prefer: wait=N` (RFC 7240), N capped at 60 s.
fn prefer_wait(headers: &HeaderMap, max: Duration) -> Option<Duration> {
    for v in headers.get_all("prefer") {
        let Ok(s) = v.to_str() else { continue };
        for pref in s.split([',', ';']) {
            let pref = pref.trim();
            if let Some(n) = pref.strip_prefix("wait=") {
                if let Ok(n) = n.trim().parse::<u64>() {
                    return Some(Duration::from_secs(n.min(limits::MAX_WAIT_S)).min(max));
                }
            }
        }
    }
    None
}

/// Validates, enqueues, and answers 202 (or 201 after `Prefer: wait`).
async fn submit(
    state: &AppState,
    kind: JobKind,
    body: serde_json::Value,
    headers: &HeaderMap,
) -> Result<Response, ApiError> {
    let normalized = exec::normalize(kind, &body)?;
    let rec = state.jobs.submit(kind, &normalized).await?;
    let id = rec.id.clone();
    let mut rec = rec;
    let mut status = StatusCode::ACCEPTED;
    if let Some(wait) = prefer_wait(headers, state.max_wait) {
        if let Some(r) = state.jobs.wait(&id, wait).await? {
            if r.status.is_terminal() {
                status = StatusCode::CREATED;
            }
            rec = r;
        }
    }
    let location = format!("/v1/jobs/{id}");
    let mut resp = (status, Json(JobDto::from(rec))).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    if status == StatusCode::CREATED {
        resp.headers_mut()
            .insert("preference-applied", HeaderValue::from_static("wait"));
    }
    Ok(resp)
}

/// A job POST route: validate, enqueue, answer 202 (or 201 after `Prefer: wait`).
/// One definition for all six kinds, so their contract and documented error
/// responses cannot drift apart.
macro_rules! job_route {
    ($($doc:literal),*; $name:ident, $path:literal, $req:ident, $kind:expr) => {
        $(#[doc = $doc])*
        #[utoipa::path(
            post,
            path = $path,
            tag = "jobs",
            request_body = $req,
            params(("Prefer" = Option<String>, Header, description = "`wait=N`: wait up to N seconds (≤ 60) for the result")),
            responses(
                (status = 201, description = "Finished within the wait", body = JobDto),
                (status = 202, description = "Queued (or still running)", body = JobDto,
                    headers(("Location" = String, description = "/v1/jobs/{id}"))),
                (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
                (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
                (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
                (status = 408, description = "Body not sent within 20 s", body = Problem, content_type = "application/problem+json"),
                (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
                (status = 415, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
                (status = 422, description = "Invalid field", body = Problem, content_type = "application/problem+json"),
                (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
                    headers(("Retry-After" = u32, description = "seconds"))),
                (status = 503, description = "Queue full or shutting down", body = Problem, content_type = "application/problem+json",
                    headers(("Retry-After" = u32, description = "seconds"))),
            )
        )]
        pub async fn $name(
            State(state): State<AppState>,
            headers: HeaderMap,
            ApiJson(req): ApiJson<$req>,
        ) -> Result<Response, ApiError> {
            let body = serde_json::to_value(&req).map_err(|e| ApiError::Internal(e.to_string()))?;
            submit(&state, $kind, body, &headers).await
        }
    };
}

job_route!(
    "Simulate strides of the model.",
    "",
    "Validates the request (422 naming the field), queues a simulation job and",
    "answers 202 with `Location`. With `Prefer: wait=N` (N ≤ 60) waits and answers",
    "201 with the finished job, or 202 when N runs out.";
    post_simulation, "/v1/simulations", SimulationRequest, JobKind::Simulation
);

job_route!(
    "Find a periodic gait and its stability.",
    "",
    "Iterates the return map to settle, detects the period (≤ 16), refines by a",
    "damped least-squares Newton, and returns the multipliers. Same answers as",
    "`POST /v1/simulations` (202/201, `Prefer: wait`).";
    post_fixed_point, "/v1/fixed-points", FixedPointRequest, JobKind::FixedPoint
);

job_route!(
    "Follow branches of periodic gaits over a model parameter, through folds.",
    "",
    "Pseudo-arclength continuation; folds and period doublings are marked; every",
    "scanned value without a gait is reported with its reason.";
    post_continuation, "/v1/continuations", ContinuationRequest, JobKind::Continuation
);

job_route!(
    "Recommend bamboo poles for a load and a carrier, and judge the pole in hand.",
    "",
    "The region of diameters and lengths whose stiffness keeps the model's peak",
    "shoulder force under the cap (K ≤ K_max) while the sag stays under half the",
    "carrier's height (K ≥ K_min), the pole light and strong enough (thesis",
    "chapter 7). K_max comes from the model (cached) unless given.";
    post_pole_design, "/v1/pole-designs", PoleDesignRequest, JobKind::PoleDesign
);

job_route!(
    "Metrics over a 1-D or 2-D parameter grid.",
    "",
    "Any model field (or `initial.speed`, `initial.angle_deg`); `simulate` mode",
    "measures after transients, `orbit` mode on the periodic orbit. Each point",
    "has its own outcome; one failed point never fails the job.";
    post_sweep, "/v1/sweeps", SweepRequest, JobKind::Sweep
);

job_route!(
    "Basin of attraction on a 2-D grid of touchdown states.",
    "",
    "Each cell is iterated until it settles, falls, or `strides` run out;",
    "attractors are found by clustering settled end points and, for slowly",
    "converging gaits, by Newton from end points still moving. A cell belongs",
    "to an attractor when its end point lies near it or inside its estimated",
    "capture region (a sublevel set of the linearization's Lyapunov function on",
    "which sampled points move inward). Labels: attractor index, -1 fell, -2",
    "undecided.";
    post_basin, "/v1/basins", BasinRequest, JobKind::Basin
);

/// Pole materials: Kao Zhu and Mao Zhu bamboo, PVC.
#[utoipa::path(
    get,
    path = "/v1/species",
    tag = "reference",
    responses(
        (status = 200, body = Vec<SpeciesDto>),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
    )
)]
pub async fn list_species() -> Json<Vec<SpeciesDto>> {
    Json(super::pole_exec::catalogue())
}

/// The job named by the path, or 404.
async fn load_job(
    state: &AppState,
    id: Result<Path<String>, PathRejection>,
) -> Result<JobRecord, ApiError> {
    let id = parse_id(id)?;
    state
        .jobs
        .get(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job {id}")))
}

fn parse_id(p: Result<Path<String>, PathRejection>) -> Result<String, ApiError> {
    let Path(id) = p.map_err(|e| ApiError::BadRequest(e.body_text(), vec![]))?;
    if uuid::Uuid::parse_str(&id).is_err() {
        return Err(ApiError::NotFound(format!("no job {id}")));
    }
    Ok(id)
}

/// Renders a download off the async runtime's threads: a big result (a 200000-sample
/// trajectory, a 40000-point sweep) takes real CPU to parse and write.
async fn render(
    f: impl FnOnce() -> Result<String, ApiError> + Send + 'static,
) -> Result<String, ApiError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::Internal(format!("rendering task: {e}")))?
}

fn text(content_type: &'static str, body: String) -> Response {
    ([(header::CONTENT_TYPE, content_type)], body).into_response()
}

/// A finished job's result as CSV (a header row with units; basins: one row per
/// cell with its label and its attractor's period).
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/result.csv",
    tag = "jobs",
    params(("id" = String, Path, description = "Job id (UUID)")),
    responses(
        (status = 200, description = "CSV", content_type = "text/csv", body = String),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Not succeeded, or no CSV for this kind", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_result_csv(
    State(state): State<AppState>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let rec = load_job(&state, id).await?;
    Ok(text(
        "text/csv; charset=utf-8",
        render(move || super::downloads::csv(&rec)).await?,
    ))
}

/// The metric to plot.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct PlotQuery {
    /// Sweeps: a summary metric (default `peak_load_force`), `max_modulus` or a
    /// fixed-point field (orbit mode). Continuations: `max_modulus` (default),
    /// `multipliers` (every multiplier's modulus, ordered by real part) or a
    /// fixed-point field; a summary metric answers 409.
    #[param(value_type = Option<PlotMetric>)]
    pub y: Option<String>,
}

/// A finished job's result as an SVG chart (2-D sweeps: a heat map; simulations:
/// heights and load force over time; basins: the cells coloured by attractor).
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/plot.svg",
    tag = "jobs",
    params(("id" = String, Path, description = "Job id (UUID)"), PlotQuery),
    responses(
        (status = 200, description = "SVG", content_type = "image/svg+xml", body = String),
        (status = 400, description = "Unknown metric or query parameter", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Not succeeded, no plot for this kind, or no such metric in this kind's result", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_plot_svg(
    State(state): State<AppState>,
    id: Result<Path<String>, PathRejection>,
    q: Result<Query<PlotQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let id = parse_id(id)?;
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text(), vec![]))?;
    if let Some(y) = q.y.as_deref() {
        super::downloads::check_metric(y)?;
    }
    let rec = state
        .jobs
        .get(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job {id}")))?;
    Ok(text(
        "image/svg+xml",
        render(move || super::downloads::svg(&rec, q.y.as_deref())).await?,
    ))
}

/// One job. With `Accept: text/csv`, its result as CSV.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}",
    tag = "jobs",
    params(("id" = String, Path, description = "Job id (UUID)")),
    responses(
        (status = 200, description = "The job (or its CSV with `Accept: text/csv`)", body = JobDto),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "CSV asked of an unfinished job", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_job(
    State(state): State<AppState>,
    headers: HeaderMap,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let rec = load_job(&state, id).await?;
    let wants_csv = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|a| a.contains("text/csv") && !a.contains("application/json"));
    if wants_csv {
        return Ok(text(
            "text/csv; charset=utf-8",
            render(move || super::downloads::csv(&rec)).await?,
        ));
    }
    Ok(Json(JobDto::from(rec)).into_response())
}

/// Cancel a job.
///
/// A queued job is cancelled at once; a running one at its next checkpoint
/// (within 1 s). Cancelling a cancelled job again answers 200; a job that
/// succeeded or failed answers 409.
#[utoipa::path(
    delete,
    path = "/v1/jobs/{id}",
    tag = "jobs",
    params(("id" = String, Path, description = "Job id (UUID)")),
    responses(
        (status = 200, description = "Cancelled", body = JobDto),
        (status = 202, description = "Cancellation requested; still running", body = JobDto),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Already finished", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_job(
    State(state): State<AppState>,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let rec = load_job(&state, id).await?;
    let id = rec.id.clone();
    if matches!(
        rec.status,
        crate::jobs::JobStatus::Succeeded | crate::jobs::JobStatus::Failed
    ) {
        return Err(ApiError::Conflict(format!(
            "job {id} already {}",
            rec.status.as_str()
        )));
    }
    let rec = state
        .jobs
        .cancel(&id, Duration::from_millis(1500))
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job {id}")))?;
    let code = match rec.status {
        crate::jobs::JobStatus::Cancelled => StatusCode::OK,
        crate::jobs::JobStatus::Succeeded | crate::jobs::JobStatus::Failed => {
            return Err(ApiError::Conflict(format!(
                "job {id} finished before it could be cancelled"
            )))
        }
        _ => StatusCode::ACCEPTED,
    };
    Ok((code, Json(JobDto::from(rec))).into_response())
}

/// Filters of `GET /v1/jobs`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ListQuery {
    /// Only this kind.
    pub kind: Option<KindDto>,
    /// Only this status.
    pub status: Option<StatusDto>,
    /// Page size, 1–200. Default 50.
    #[param(minimum = 1, maximum = 200)]
    pub limit: Option<u32>,
    /// From a previous page's `next_cursor` (a positive integer).
    #[param(pattern = "^[1-9][0-9]{0,17}$")]
    pub cursor: Option<String>,
}

/// Jobs, newest first, without their results (get a job for its result).
#[utoipa::path(
    get,
    path = "/v1/jobs",
    tag = "jobs",
    params(ListQuery),
    responses(
        (status = 200, description = "A page of jobs", body = JobPage),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 400, description = "Bad filter or cursor", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_jobs(
    State(state): State<AppState>,
    q: Result<Query<ListQuery>, QueryRejection>,
) -> Result<Json<JobPage>, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text(), vec![]))?;
    let limit = q.limit.unwrap_or(50);
    if !(1..=200).contains(&limit) {
        return Err(ApiError::BadRequest(
            format!("limit must be in [1, 200], got {limit}"),
            vec![],
        ));
    }
    let before_seq = match q.cursor.as_deref() {
        None => None,
        Some(c) => Some(
            Some(c)
                .filter(|c| {
                    (1..=18).contains(&c.len())
                        && !c.starts_with('0')
                        && c.bytes().all(|b| b.is_ascii_digit())
                })
                .and_then(|c| c.parse::<i64>().ok())
                .ok_or_else(|| ApiError::BadRequest("invalid cursor".into(), vec![]))?,
        ),
    };
    let filter = ListFilter {
        kind: q.kind.map(Into::into),
        status: q.status.map(Into::into),
        before_seq,
        limit: limit + 1,
    };
    let mut recs = state.jobs.store().list(&filter).await?;
    let next_cursor = if recs.len() > limit as usize {
        recs.truncate(limit as usize);
        recs.last().map(|r| r.seq.to_string())
    } else {
        None
    };
    let jobs = recs
        .into_iter()
        .map(|mut r| {
            state.jobs.live(&mut r);
            r.into()
        })
        .collect();
    Ok(Json(JobPage { jobs, next_cursor }))
}

/// The parameter presets (the thesis's tables).
#[utoipa::path(
    get,
    path = "/v1/presets",
    tag = "reference",
    responses(
        (status = 200, body = Vec<PresetDto>),
        (status = 401, description = "API key missing or wrong (when keys are configured)", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "Internal error (the store failed); details are logged, never shown", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Rate limit (when configured)", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u32, description = "seconds"))),
    )
)]
pub async fn list_presets() -> Json<Vec<PresetDto>> {
    Json(
        Preset::ALL
            .into_iter()
            .map(|p| {
                let m = ModelDto {
                    preset: Some(PresetName::from_preset(p)),
                    ..ModelDto::default()
                };
                let params = p.params();
                PresetDto {
                    name: p.name().into(),
                    source: p.source().into(),
                    model: m.resolved(&params),
                }
            })
            .collect(),
    )
}

/// Liveness.
#[utoipa::path(get, path = "/healthz", tag = "operations", responses((status = 200, body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
    })
}

/// Readiness: the store answers and the queue is not full.
#[utoipa::path(
    get,
    path = "/readyz",
    tag = "operations",
    responses((status = 200, body = Health), (status = 503, body = Health))
)]
pub async fn readyz(State(state): State<AppState>) -> Response {
    let status = if !state.jobs.accepting() {
        Err("shutting down")
    } else {
        match state.jobs.queue_full().await {
            Ok(false) => Ok(()),
            Ok(true) => Err("queue full"),
            Err(_) => Err("store unreachable"),
        }
    };
    match status {
        Ok(()) => (
            StatusCode::OK,
            Json(Health {
                status: "ok".into(),
            }),
        )
            .into_response(),
        Err(why) => (
            StatusCode::SERVICE_UNAVAILABLE,
            Json(Health { status: why.into() }),
        )
            .into_response(),
    }
}
