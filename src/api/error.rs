//! The one error type that maps to HTTP: RFC 9457 problem details.

use axum::extract::rejection::BytesRejection;
use axum::extract::{FromRequest, Request};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::jobs::{StoreError, SubmitError};
use crate::model::ParamError;

/// One invalid field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FieldError {
    /// The field, dotted for nested fields (`model.body_mass`).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// An RFC 9457 problem (`application/problem+json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Problem {
    /// A URI naming the problem type.
    #[serde(rename = "type")]
    pub type_: String,
    /// Short summary.
    pub title: String,
    /// The HTTP status.
    pub status: u16,
    /// What happened, for a person.
    pub detail: String,
    /// Field-level errors (validation).
    #[serde(default)]
    pub errors: Vec<FieldError>,
}

/// Every error the API answers with.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// 422: well-formed JSON with invalid values.
    #[error("invalid request")]
    Invalid(Vec<FieldError>),
    /// 400: the body or a parameter is malformed.
    #[error("{0}")]
    BadRequest(String, Vec<FieldError>),
    /// 401: an API key is required.
    #[error("unauthorized")]
    Unauthorized,
    /// 404.
    #[error("{0}")]
    NotFound(String),
    /// 405.
    #[error("method not allowed")]
    MethodNotAllowed,
    /// 409.
    #[error("{0}")]
    Conflict(String),
    /// 408: the body did not arrive in time.
    #[error("request body too slow")]
    BodyTimeout,
    /// 413.
    #[error("request body too large")]
    TooLarge,
    /// 415.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// 429 with Retry-After: this client sent too many requests.
    #[error("too many requests")]
    TooManyRequests,
    /// 503 with Retry-After: the queue is full.
    #[error("queue full")]
    QueueFull,
    /// 503 with Retry-After: shutting down.
    #[error("shutting down")]
    ShuttingDown,
    /// 500: logged, never shown.
    #[error("internal: {0}")]
    Internal(String),
}

impl ApiError {
    /// A 422 naming one field.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        ApiError::Invalid(vec![FieldError {
            field: field.into(),
            message: message.into(),
        }])
    }
    /// A 422 from a core validation error, its field under `prefix`.
    pub fn param(prefix: &str, e: ParamError) -> Self {
        let field = if prefix.is_empty() || e.field.starts_with("initial.") {
            e.field.to_string()
        } else {
            format!("{prefix}.{}", e.field)
        };
        ApiError::field(field, e.message)
    }

    fn parts(&self) -> (StatusCode, &'static str, &'static str) {
        match self {
            ApiError::Invalid(_) => (
                StatusCode::UNPROCESSABLE_ENTITY,
                "validation",
                "Invalid request",
            ),
            ApiError::BadRequest(..) => {
                (StatusCode::BAD_REQUEST, "bad-request", "Malformed request")
            }
            ApiError::NotFound(_) => (StatusCode::NOT_FOUND, "not-found", "Not found"),
            ApiError::Unauthorized => (StatusCode::UNAUTHORIZED, "unauthorized", "Unauthorized"),
            ApiError::MethodNotAllowed => (
                StatusCode::METHOD_NOT_ALLOWED,
                "method-not-allowed",
                "Method not allowed",
            ),
            ApiError::Conflict(_) => (StatusCode::CONFLICT, "conflict", "Conflict"),
            ApiError::TooLarge => (
                StatusCode::PAYLOAD_TOO_LARGE,
                "too-large",
                "Request body too large",
            ),
            ApiError::BodyTimeout => (
                StatusCode::REQUEST_TIMEOUT,
                "body-timeout",
                "Request body too slow",
            ),
            ApiError::UnsupportedMediaType(_) => (
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported-media-type",
                "Unsupported media type",
            ),
            ApiError::TooManyRequests => (
                StatusCode::TOO_MANY_REQUESTS,
                "rate-limited",
                "Too many requests",
            ),
            ApiError::QueueFull => (StatusCode::SERVICE_UNAVAILABLE, "queue-full", "Queue full"),
            ApiError::ShuttingDown => (
                StatusCode::SERVICE_UNAVAILABLE,
                "shutting-down",
                "Shutting down",
            ),
            ApiError::Internal(_) => (
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                "Internal error",
            ),
        }
    }

    /// The problem body.
    pub fn problem(&self) -> Problem {
        let (status, kind, title) = self.parts();
        let (detail, errors) = match self {
            ApiError::Invalid(errs) => {
                let d = errs
                    .iter()
                    .map(|e| format!("{}: {}", e.field, e.message))
                    .collect::<Vec<_>>()
                    .join("; ");
                (d, errs.clone())
            }
            ApiError::BadRequest(d, errs) => (d.clone(), errs.clone()),
            ApiError::NotFound(d) | ApiError::Conflict(d) | ApiError::UnsupportedMediaType(d) => {
                (d.clone(), vec![])
            }
            ApiError::MethodNotAllowed => ("this route does not take that method".into(), vec![]),
            ApiError::Unauthorized => (
                "send an API key as `Authorization: Bearer KEY` or `X-API-Key: KEY`".into(),
                vec![],
            ),
            ApiError::TooLarge => ("the request body is over the server's limit".into(), vec![]),
            ApiError::BodyTimeout => (
                format!(
                    "the request body did not arrive within {} s",
                    BODY_READ_TIMEOUT.as_secs()
                ),
                vec![],
            ),
            ApiError::QueueFull => (
                "the job queue is full; retry after the number of seconds in Retry-After".into(),
                vec![],
            ),
            ApiError::ShuttingDown => ("the server is shutting down; retry shortly".into(), vec![]),
            ApiError::TooManyRequests => (
                "this client sent too many requests; retry after the seconds in Retry-After".into(),
                vec![],
            ),
            ApiError::Internal(_) => (
                "the server could not complete the request; the error was logged".into(),
                vec![],
            ),
        };
        Problem {
            type_: format!("https://biandan.dev/problems/{kind}"),
            title: title.into(),
            status: status.as_u16(),
            detail,
            errors,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(msg) = &self {
            tracing::error!(error = %msg, "internal error");
        }
        let (status, _, _) = self.parts();
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut resp = (status, body).into_response();
        resp.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if matches!(self, ApiError::Unauthorized) {
            resp.headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        if matches!(
            self,
            ApiError::QueueFull | ApiError::ShuttingDown | ApiError::TooManyRequests
        ) {
            resp.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from_static("5"));
        }
        resp
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        ApiError::Internal(e.to_string())
    }
}

impl From<SubmitError> for ApiError {
    fn from(e: SubmitError) -> Self {
        match e {
            SubmitError::QueueFull => ApiError::QueueFull,
            SubmitError::ShuttingDown => ApiError::ShuttingDown,
            SubmitError::Store(s) => s.into(),
        }
    }
}

/// Longest a client may take to send a request body.
pub const BODY_READ_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(20);

/// A JSON body, rejected as problem+json: 415 without a JSON content type, 413
/// over the limit, 400 for malformed JSON (nesting over 128 levels included), 422
/// for a wrong type or an unknown field, naming the field.
pub struct ApiJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let ct = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        let mime = ct
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase();
        if !(mime == "application/json"
            || (mime.starts_with("application/") && mime.ends_with("+json")))
        {
            return Err(ApiError::UnsupportedMediaType(
                "send the body as application/json".into(),
            ));
        }
        let read = tokio::time::timeout(
            BODY_READ_TIMEOUT,
            axum::body::Bytes::from_request(req, state),
        );
        let bytes =
            read.await
                .map_err(|_| ApiError::BodyTimeout)?
                .map_err(|e: BytesRejection| {
                    if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                        ApiError::TooLarge
                    } else {
                        ApiError::BadRequest(format!("cannot read the body: {e}"), vec![])
                    }
                })?;
        let de = &mut serde_json::Deserializer::from_slice(&bytes);
        match serde_path_to_error::deserialize::<_, T>(de) {
            Ok(v) => Ok(ApiJson(v)),
            Err(err) => {
                let path = err.path().to_string();
                let inner = err.into_inner();
                let field = if path == "." { String::new() } else { path };
                let msg = inner.to_string();
                use serde_json::error::Category;
                match inner.classify() {
                    Category::Data => Err(ApiError::Invalid(vec![FieldError {
                        field: if field.is_empty() {
                            "body".into()
                        } else {
                            field
                        },
                        message: msg,
                    }])),
                    _ => Err(ApiError::BadRequest(
                        format!("malformed JSON: {msg}"),
                        vec![],
                    )),
                }
            }
        }
    }
}
