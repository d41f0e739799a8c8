//! The job store: one trait, an embedded SQLite implementation.
//!
//! SQLite in WAL mode with `synchronous = NORMAL`: a committed write survives a
//! crash of the process (SIGKILL), which is what the restart guarantees need.

use super::{now_rfc3339, JobKind, JobRecord, JobStatus};
use serde_json::Value;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, SqlitePool};
use std::future::Future;
use std::path::Path;
use std::pin::Pin;
use std::time::Duration;

/// A boxed future, so the trait is object-safe.
pub type BoxFut<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// A store failure (the database is unreachable or corrupt).
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("store: {0}")]
    Db(#[from] sqlx::Error),
    #[error("store: cannot create the data directory {0}: {1}")]
    Dir(String, std::io::Error),
    #[error("store: corrupt record: {0}")]
    Corrupt(String),
}

/// Filters for listing jobs.
#[derive(Clone, Debug, Default)]
pub struct ListFilter {
    pub kind: Option<JobKind>,
    pub status: Option<JobStatus>,
    /// Only jobs older (lower `seq`) than this.
    pub before_seq: Option<i64>,
    pub limit: u32,
}

/// Where jobs live. Every method is one atomic step.
pub trait JobStore: Send + Sync + 'static {
    /// Adds a queued job.
    fn insert<'a>(
        &'a self,
        id: &'a str,
        kind: JobKind,
        request: &'a Value,
    ) -> BoxFut<'a, Result<JobRecord, StoreError>>;
    /// One job.
    fn get<'a>(&'a self, id: &'a str) -> BoxFut<'a, Result<Option<JobRecord>, StoreError>>;
    /// Jobs, newest first, without their results (`result` is `None`).
    fn list<'a>(&'a self, filter: &'a ListFilter)
        -> BoxFut<'a, Result<Vec<JobRecord>, StoreError>>;
    /// How many jobs are queued.
    fn count_queued(&self) -> BoxFut<'_, Result<u64, StoreError>>;
    /// Moves the oldest queued job to running and returns it.
    fn claim_next(&self) -> BoxFut<'_, Result<Option<JobRecord>, StoreError>>;
    /// Records progress of a running job.
    fn set_progress<'a>(&'a self, id: &'a str, progress: f64)
        -> BoxFut<'a, Result<(), StoreError>>;
    /// Finishes a running job. Returns whether it was running.
    fn finish<'a>(
        &'a self,
        id: &'a str,
        status: JobStatus,
        result: Option<&'a Value>,
        error: Option<&'a Value>,
    ) -> BoxFut<'a, Result<bool, StoreError>>;
    /// Cancels a queued job. Returns whether it was queued.
    fn cancel_queued<'a>(
        &'a self,
        id: &'a str,
        error: &'a Value,
    ) -> BoxFut<'a, Result<bool, StoreError>>;
    /// Puts jobs left running (by a crash or a stop) back in the queue.
    fn requeue_running(&self) -> BoxFut<'_, Result<u64, StoreError>>;
    /// Deletes finished jobs that finished before `cutoff` (RFC 3339).
    fn prune<'a>(&'a self, cutoff: &'a str) -> BoxFut<'a, Result<u64, StoreError>>;
    /// Whether the store answers.
    fn ping(&self) -> BoxFut<'_, Result<(), StoreError>>;
}

/// The embedded default: `biandan.db` in the data directory.
#[derive(Clone, Debug)]
pub struct SqliteStore {
    pool: SqlitePool,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL,
    status TEXT NOT NULL,
    progress REAL NOT NULL DEFAULT 0,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    request TEXT NOT NULL,
    result TEXT,
    error TEXT,
    attempts INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS jobs_status_seq ON jobs (status, seq);
CREATE INDEX IF NOT EXISTS jobs_kind_seq ON jobs (kind, seq);
";

macro_rules! columns {
    () => {
        "seq, id, kind, status, progress, created_at, started_at, finished_at, request, result, error"
    };
}

/// The columns of a listing: the result is left out (a page of big sweeps would be
/// hundreds of megabytes); `GET /v1/jobs/{id}` has it.
macro_rules! list_columns {
    () => {
        "seq, id, kind, status, progress, created_at, started_at, finished_at, request, NULL AS result, error"
    };
}

impl SqliteStore {
    /// Opens (creating) the store in `dir`.
    pub async fn open(dir: &Path) -> Result<Self, StoreError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError::Dir(dir.display().to_string(), e))?;
        let opts = SqliteConnectOptions::new()
            .filename(dir.join("biandan.db"))
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(5));
        let pool = SqlitePoolOptions::new()
            .max_connections(4)
            .connect_with(opts)
            .await?;
        sqlx::raw_sql(SCHEMA).execute(&pool).await?;
        Ok(SqliteStore { pool })
    }

    fn row(r: &sqlx::sqlite::SqliteRow) -> Result<JobRecord, StoreError> {
        let kind: String = r.try_get("kind")?;
        let status: String = r.try_get("status")?;
        let parse = |s: Option<String>| -> Result<Option<Value>, StoreError> {
            s.map(|t| serde_json::from_str(&t).map_err(|e| StoreError::Corrupt(e.to_string())))
                .transpose()
        };
        let request: String = r.try_get("request")?;
        Ok(JobRecord {
            seq: r.try_get("seq")?,
            id: r.try_get("id")?,
            kind: JobKind::parse(&kind)
                .ok_or_else(|| StoreError::Corrupt(format!("kind {kind}")))?,
            status: JobStatus::parse(&status)
                .ok_or_else(|| StoreError::Corrupt(format!("status {status}")))?,
            progress: r.try_get("progress")?,
            created_at: r.try_get("created_at")?,
            started_at: r.try_get("started_at")?,
            finished_at: r.try_get("finished_at")?,
            request: serde_json::from_str(&request)
                .map_err(|e| StoreError::Corrupt(e.to_string()))?,
            result: parse(r.try_get("result")?)?,
            error: parse(r.try_get("error")?)?,
        })
    }
}

impl JobStore for SqliteStore {
    fn insert<'a>(
        &'a self,
        id: &'a str,
        kind: JobKind,
        request: &'a Value,
    ) -> BoxFut<'a, Result<JobRecord, StoreError>> {
        Box::pin(async move {
            let r = sqlx::query(concat!(
                "INSERT INTO jobs (id, kind, status, progress, created_at, request) VALUES (?, ?, 'queued', 0, ?, ?) RETURNING ",
                columns!()
            ))
            .bind(id)
            .bind(kind.as_str())
            .bind(now_rfc3339())
            .bind(request.to_string())
            .fetch_one(&self.pool)
            .await?;
            Self::row(&r)
        })
    }

    fn get<'a>(&'a self, id: &'a str) -> BoxFut<'a, Result<Option<JobRecord>, StoreError>> {
        Box::pin(async move {
            let r = sqlx::query(concat!("SELECT ", columns!(), " FROM jobs WHERE id = ?"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
            r.as_ref().map(Self::row).transpose()
        })
    }

    fn list<'a>(&'a self, f: &'a ListFilter) -> BoxFut<'a, Result<Vec<JobRecord>, StoreError>> {
        Box::pin(async move {
            let rows = sqlx::query(concat!(
                "SELECT ",
                list_columns!(),
                " FROM jobs WHERE (?1 IS NULL OR kind = ?1) AND (?2 IS NULL OR status = ?2) \
                 AND (?3 IS NULL OR seq < ?3) ORDER BY seq DESC LIMIT ?4"
            ))
            .bind(f.kind.map(|k| k.as_str()))
            .bind(f.status.map(|s| s.as_str()))
            .bind(f.before_seq)
            .bind(f.limit as i64)
            .fetch_all(&self.pool)
            .await?;
            rows.iter().map(Self::row).collect()
        })
    }

    fn count_queued(&self) -> BoxFut<'_, Result<u64, StoreError>> {
        Box::pin(async move {
            let n: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status = 'queued'")
                .fetch_one(&self.pool)
                .await?;
            Ok(n as u64)
        })
    }

    fn claim_next(&self) -> BoxFut<'_, Result<Option<JobRecord>, StoreError>> {
        Box::pin(async move {
            let r = sqlx::query(concat!(
                "UPDATE jobs SET status = 'running', started_at = ?, progress = 0, attempts = attempts + 1 \
                 WHERE seq = (SELECT seq FROM jobs WHERE status = 'queued' ORDER BY seq LIMIT 1) RETURNING ",
                columns!()
            ))
            .bind(now_rfc3339())
            .fetch_optional(&self.pool)
            .await?;
            r.as_ref().map(Self::row).transpose()
        })
    }

    fn set_progress<'a>(
        &'a self,
        id: &'a str,
        progress: f64,
    ) -> BoxFut<'a, Result<(), StoreError>> {
        Box::pin(async move {
            sqlx::query("UPDATE jobs SET progress = ? WHERE id = ? AND status = 'running'")
                .bind(progress)
                .bind(id)
                .execute(&self.pool)
                .await?;
            Ok(())
        })
    }

    fn finish<'a>(
        &'a self,
        id: &'a str,
        status: JobStatus,
        result: Option<&'a Value>,
        error: Option<&'a Value>,
    ) -> BoxFut<'a, Result<bool, StoreError>> {
        Box::pin(async move {
            let progress = if status == JobStatus::Succeeded {
                Some(1.0)
            } else {
                None
            };
            let done = sqlx::query(
                "UPDATE jobs SET status = ?, result = ?, error = ?, finished_at = ?, progress = COALESCE(?, progress) \
                 WHERE id = ? AND status = 'running'",
            )
            .bind(status.as_str())
            .bind(result.map(|v| v.to_string()))
            .bind(error.map(|v| v.to_string()))
            .bind(now_rfc3339())
            .bind(progress)
            .bind(id)
            .execute(&self.pool)
            .await?;
            Ok(done.rows_affected() == 1)
        })
    }

    fn cancel_queued<'a>(
        &'a self,
        id: &'a str,
        error: &'a Value,
    ) -> BoxFut<'a, Result<bool, StoreError>> {
        Box::pin(async move {
            let done = sqlx::query(
                "UPDATE jobs SET status = 'cancelled', error = ?, finished_at = ? WHERE id = ? AND status = 'queued'",
            )
            .bind(error.to_string())
            .bind(now_rfc3339())
            .bind(id)
            .execute(&self.pool)
            .await?;
            Ok(done.rows_affected() == 1)
        })
    }

    fn requeue_running(&self) -> BoxFut<'_, Result<u64, StoreError>> {
        Box::pin(async move {
            let done = sqlx::query("UPDATE jobs SET status = 'queued', started_at = NULL, progress = 0 WHERE status = 'running'")
                .execute(&self.pool)
                .await?;
            Ok(done.rows_affected())
        })
    }

    fn prune<'a>(&'a self, cutoff: &'a str) -> BoxFut<'a, Result<u64, StoreError>> {
        Box::pin(async move {
            let done = sqlx::query(
                "DELETE FROM jobs WHERE status IN ('succeeded', 'failed', 'cancelled') AND finished_at < ?",
            )
            .bind(cutoff)
            .execute(&self.pool)
            .await?;
            Ok(done.rows_affected())
        })
    }

    fn ping(&self) -> BoxFut<'_, Result<(), StoreError>> {
        Box::pin(async move {
            sqlx::query("SELECT 1").execute(&self.pool).await?;
            Ok(())
        })
    }
}
