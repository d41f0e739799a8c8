//! HTTP: routes, request/response types (serde + utoipa), the one error type
//! that maps to HTTP, and the OpenAPI document.

pub mod basin_exec;
pub mod downloads;
pub mod error;
pub mod exec;
pub mod limit;
pub mod model_dto;
pub mod pole_exec;
pub mod routes;
pub mod server;
pub mod sweep_exec;
pub mod types;

use crate::jobs::JobSystem;
use axum::extract::DefaultBodyLimit;
use axum::http::{header, HeaderValue, Method, Request, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use std::sync::Arc;
use std::time::Duration;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{
    MakeRequestUuid, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use types::limits;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Shared handler state.
#[derive(Clone)]
pub struct AppState {
    pub jobs: JobSystem,
    /// Longest `Prefer: wait` honoured (set from [`HttpSettings::max_wait`] by [`app`]).
    pub max_wait: Duration,
}

impl AppState {
    pub fn new(jobs: JobSystem) -> Self {
        AppState {
            jobs,
            max_wait: Duration::from_secs(limits::MAX_WAIT_S),
        }
    }
}

/// HTTP settings.
#[derive(Clone, Debug)]
pub struct HttpSettings {
    /// Request body limit (bytes).
    pub body_limit: usize,
    /// Whole-request timeout.
    pub request_timeout: Duration,
    /// Origins allowed by CORS; empty: CORS off.
    pub cors_origins: Vec<String>,
    /// API keys; empty: no authentication. When set, every `/v1/` route needs
    /// `Authorization: Bearer KEY` or `X-API-Key: KEY`.
    pub api_keys: Vec<String>,
    /// Requests per second per client on `/v1/` (burst twice that); `None`: no limit.
    pub rate_limit: Option<f64>,
    /// Proxies whose `X-Forwarded-For` names the client for the rate limit.
    pub trusted_proxies: Vec<std::net::IpAddr>,
    /// Longest `Prefer: wait=N` honoured (at most 60 s).
    pub max_wait: Duration,
}

impl Default for HttpSettings {
    fn default() -> Self {
        HttpSettings {
            body_limit: 1 << 20,
            request_timeout: Duration::from_secs(75),
            cors_origins: vec![],
            api_keys: vec![],
            rate_limit: None,
            trusted_proxies: vec![],
            max_wait: Duration::from_secs(limits::MAX_WAIT_S),
        }
    }
}

/// Constant-time comparison (no early exit on the first differing byte).
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

async fn require_key(
    axum::extract::State(keys): axum::extract::State<Arc<Vec<String>>>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    if !req.uri().path().starts_with("/v1/") {
        return next.run(req).await;
    }
    let h = req.headers();
    let given = h
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .or_else(|| h.get("x-api-key").and_then(|v| v.to_str().ok()));
    match given {
        Some(k)
            if keys
                .iter()
                .any(|key| same(key.as_bytes(), k.trim().as_bytes())) =>
        {
            next.run(req).await
        }
        _ => error::ApiError::Unauthorized.into_response(),
    }
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "biandan",
        description = "Running with a suspended load (Potwar 2013): simulations, periodic gaits, sweeps and bamboo pole design, as jobs. SI units; angles in degrees where a name ends in `_deg`.",
        license(name = "MIT OR Apache-2.0")
    ),
    components(schemas(
        types::PlotMetric,
        types::SimulationResult,
        types::FixedPointResult,
        types::ContinuationResult,
        types::SweepResult,
        types::BasinResult,
        types::PoleDesignResult
    )),
    tags(
        (name = "jobs", description = "Queue a computation, then read or cancel it"),
        (name = "reference", description = "Presets and materials"),
        (name = "operations", description = "Health and readiness")
    )
)]
struct ApiDoc;

fn api_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(routes::post_simulation))
        .routes(routes!(routes::post_fixed_point))
        .routes(routes!(routes::post_continuation))
        .routes(routes!(routes::post_pole_design))
        .routes(routes!(routes::post_sweep))
        .routes(routes!(routes::post_basin))
        .routes(routes!(routes::list_species))
        .routes(routes!(routes::get_job, routes::delete_job))
        .routes(routes!(routes::list_jobs))
        .routes(routes!(routes::get_result_csv))
        .routes(routes!(routes::get_plot_svg))
        .routes(routes!(routes::list_presets))
        .routes(routes!(routes::healthz))
        .routes(routes!(routes::readyz))
}

/// The OpenAPI document the server serves (and `biandan spec` prints).
pub fn openapi() -> utoipa::openapi::OpenApi {
    api_router().split_for_parts().1
}

/// The spec as pretty JSON with a trailing newline.
pub fn openapi_json() -> String {
    let mut s = openapi().to_pretty_json().expect("the spec serializes");
    s.push('\n');
    s
}

async fn not_found() -> error::ApiError {
    error::ApiError::NotFound("no such route".into())
}

async fn method_not_allowed() -> error::ApiError {
    error::ApiError::MethodNotAllowed
}

async fn index() -> Response {
    let mut r = Html(include_str!("../../static/index.html")).into_response();
    r.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    r
}

/// The whole application.
pub fn app(state: AppState, http: &HttpSettings) -> Router {
    let state = AppState {
        max_wait: http.max_wait,
        ..state
    };
    let (api, spec) = api_router().split_for_parts();
    let spec_json = Arc::new(openapi_json());
    let swagger: Router<AppState> = Router::from(
        utoipa_swagger_ui::SwaggerUi::new("/docs").url("/openapi-docs.json", spec.clone()),
    );
    let mut router = api
        .route(
            "/openapi.json",
            get(move || {
                let s = spec_json.clone();
                async move {
                    (
                        [(header::CONTENT_TYPE, "application/json")],
                        s.as_str().to_owned(),
                    )
                }
            }),
        )
        .route("/", get(index))
        .merge(swagger)
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .with_state(state);
    if !http.api_keys.is_empty() {
        let keys = Arc::new(http.api_keys.clone());
        router = router.layer(axum::middleware::from_fn_with_state(keys, require_key));
    }
    if let Some(rps) = http.rate_limit {
        let l = Arc::new(limit::Limiter::new(rps, http.trusted_proxies.clone()));
        router = router.layer(axum::middleware::from_fn_with_state(l, limit::rate_limit));
    }
    let mut router = router
        .layer(DefaultBodyLimit::max(http.body_limit))
        .layer(CompressionLayer::new().gzip(true))
        .layer(TimeoutLayer::with_status_code(StatusCode::REQUEST_TIMEOUT, http.request_timeout))
        .layer(
            TraceLayer::new_for_http().make_span_with(|req: &Request<_>| {
                let id = req
                    .extensions()
                    .get::<RequestId>()
                    .and_then(|r| r.header_value().to_str().ok())
                    .unwrap_or("-")
                    .to_owned();
                tracing::info_span!("request", request_id = %id, method = %req.method(), uri = %req.uri())
            })
            .on_response(DefaultOnResponse::new().level(tracing::Level::INFO)),
        )
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid));
    if !http.cors_origins.is_empty() {
        let origins: Vec<HeaderValue> = http
            .cors_origins
            .iter()
            .filter_map(|o| HeaderValue::from_str(o).ok())
            .collect();
        router = router.layer(
            CorsLayer::new()
                .allow_origin(AllowOrigin::list(origins))
                .allow_methods([Method::GET, Method::POST, Method::DELETE])
                .allow_headers([
                    header::CONTENT_TYPE,
                    header::HeaderName::from_static("prefer"),
                ])
                .expose_headers([header::LOCATION, header::RETRY_AFTER]),
        );
    }
    router
}
