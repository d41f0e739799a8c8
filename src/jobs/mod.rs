//! Jobs: the queue, the worker pool and the store.
//!
//! A job is a JSON request of one [`JobKind`], stored with its status, progress,
//! timestamps, result and error. The [`JobSystem`] claims queued jobs from the
//! [`JobStore`] and runs them on a rayon pool through an [`Executor`] (supplied
//! by the API layer, which knows the request types), never on the async runtime's
//! threads.

mod store;
mod system;

pub use store::{
    now_ms, Beat, ChunkCounts, ChunkTask, JobStore, Lease, ListFilter, PgStore, SqliteStore,
    StoreError,
};
pub use system::{
    default_instance_id, Executor, JobContext, JobFailure, JobSystem, Settings, SubmitError,
    HEARTBEAT,
};

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// The shared PostgreSQL store at `database_url` when given, else the embedded
/// SQLite store in `data_dir`; with a description for the logs.
pub async fn open_store(
    database_url: Option<&str>,
    data_dir: &Path,
) -> Result<(Arc<dyn JobStore>, String), StoreError> {
    Ok(match database_url {
        Some(url) => (Arc::new(PgStore::connect(url).await?), "postgresql".into()),
        None => (
            Arc::new(SqliteStore::open(data_dir).await?),
            data_dir.display().to_string(),
        ),
    })
}
use serde_json::Value;

/// The kinds of job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Simulation,
    FixedPoint,
    Sweep,
    Continuation,
    Basin,
    PoleDesign,
}

impl JobKind {
    /// Every kind.
    pub const ALL: [JobKind; 6] = [
        JobKind::Simulation,
        JobKind::FixedPoint,
        JobKind::Sweep,
        JobKind::Continuation,
        JobKind::Basin,
        JobKind::PoleDesign,
    ];
    /// The stored and API name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobKind::Simulation => "simulation",
            JobKind::FixedPoint => "fixed_point",
            JobKind::Sweep => "sweep",
            JobKind::Continuation => "continuation",
            JobKind::Basin => "basin",
            JobKind::PoleDesign => "pole_design",
        }
    }
    /// Parses a stored name.
    pub fn parse(s: &str) -> Option<JobKind> {
        JobKind::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

/// Where a job is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    /// Every status.
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];
    /// The stored and API name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }
    /// Parses a stored name.
    pub fn parse(s: &str) -> Option<JobStatus> {
        JobStatus::ALL.into_iter().find(|k| k.as_str() == s)
    }
    /// Whether the job is finished (succeeded, failed or cancelled).
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

/// A stored job.
#[derive(Clone, Debug, PartialEq)]
pub struct JobRecord {
    /// Random UUID v4.
    pub id: String,
    /// Insertion order (for pagination).
    pub seq: i64,
    pub kind: JobKind,
    pub status: JobStatus,
    /// In [0, 1].
    pub progress: f64,
    /// RFC 3339 timestamps.
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// The request as understood, defaults filled in.
    pub request: Value,
    pub result: Option<Value>,
    /// A problem object (RFC 9457) when failed or cancelled.
    pub error: Option<Value>,
}

/// Current time as RFC 3339 (UTC, milliseconds).
pub fn now_rfc3339() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true)
}
