//! The job store: one trait, two implementations with one logic.
//!
//! - [`SqliteStore`], the embedded default: SQLite in WAL mode with
//!   `synchronous = NORMAL`, so a committed write survives a crash of the process
//!   (SIGKILL), which is what the restart guarantees need. One instance only.
//! - [`PgStore`], shared by several instances: PostgreSQL, claims with
//!   `FOR UPDATE SKIP LOCKED`.
//!
//! Both hold the same two tables. `jobs`: one row per job; a running job has an
//! `owner` (the instance id) and a lease (`lease_until`, ms since the epoch)
//! that the owner's heartbeat extends; a running job whose lease has run out is
//! claimed again by any instance. `chunks`: the parts of a job split across
//! workers ([`super::Executor::split`]), with the same lease scheme. The method
//! bodies are written once ([`store_impl!`]); only the SQL text differs by
//! dialect (`sqlite_sql`, `pg_sql`), with the same parameters in the same order.
//!
//! Leases use each instance's clock: the instances' clocks must agree to well
//! within the lease (NTP does).

use super::{now_rfc3339, JobKind, JobRecord, JobStatus};
use serde_json::Value;
use sqlx::postgres::{PgConnectOptions, PgPool, PgPoolOptions};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::SqlitePool;
use std::future::Future;
use std::path::Path;
use std::pin::Pin;
use std::str::FromStr;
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

/// Who holds a claim, and for how long after each heartbeat.
#[derive(Clone, Debug)]
pub struct Lease {
    /// The instance id.
    pub owner: String,
    pub duration: Duration,
}

impl Lease {
    fn until(&self) -> i64 {
        now_ms() + self.duration.as_millis() as i64
    }
}

/// What a heartbeat learnt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Beat {
    /// The claim is still ours (false: the lease ran out and someone else has it,
    /// or the job is finished).
    pub held: bool,
    /// Stop: a client cancelled the job (for a chunk: its job is cancelled or
    /// no longer running).
    pub stop: bool,
}

/// A claimed chunk.
#[derive(Clone, Debug, PartialEq)]
pub struct ChunkTask {
    /// The job it belongs to.
    pub parent: String,
    pub index: u32,
    /// How many chunks the job has.
    pub count: u32,
    pub kind: JobKind,
    /// The job's request.
    pub request: Value,
}

/// How far a split job's chunks are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChunkCounts {
    pub total: u64,
    pub done: u64,
    /// The problem of the first failed chunk, if any failed.
    pub failed: Option<Value>,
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
    /// Moves the oldest queued job (or a running one whose lease ran out) to
    /// running under `lease` and returns it.
    fn claim_next<'a>(
        &'a self,
        lease: &'a Lease,
    ) -> BoxFut<'a, Result<Option<JobRecord>, StoreError>>;
    /// Extends the lease of a running job and records its progress.
    fn heartbeat<'a>(
        &'a self,
        id: &'a str,
        lease: &'a Lease,
        progress: f64,
    ) -> BoxFut<'a, Result<Beat, StoreError>>;
    /// Finishes a running job held by `owner`. Returns whether it was.
    fn finish<'a>(
        &'a self,
        id: &'a str,
        owner: &'a str,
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
    /// Asks the owner of a running job to stop it (seen at its next heartbeat).
    fn request_cancel<'a>(&'a self, id: &'a str) -> BoxFut<'a, Result<bool, StoreError>>;
    /// At start: puts back in the queue the jobs and chunks a crash or a stop
    /// left running — the embedded store all of them (it has one instance), the
    /// shared store those of `owner` (the others wait for their leases).
    fn recover<'a>(&'a self, owner: &'a str) -> BoxFut<'a, Result<u64, StoreError>>;
    /// At stop: puts the jobs and chunks `owner` still runs back in the queue.
    fn release<'a>(&'a self, owner: &'a str) -> BoxFut<'a, Result<u64, StoreError>>;
    /// Deletes finished jobs that finished before `cutoff` (RFC 3339).
    fn prune<'a>(&'a self, cutoff: &'a str) -> BoxFut<'a, Result<u64, StoreError>>;
    /// Whether the store answers.
    fn ping(&self) -> BoxFut<'_, Result<(), StoreError>>;
    /// Whether several instances may share this store.
    fn shared(&self) -> bool;

    /// Creates chunks `0..count` of job `parent` (those not there yet).
    fn ensure_chunks<'a>(
        &'a self,
        parent: &'a str,
        count: u32,
    ) -> BoxFut<'a, Result<(), StoreError>>;
    /// Claims a queued chunk (or one whose lease ran out) of a running job —
    /// of `parent` only, when given — oldest job first, then by index.
    fn claim_chunk<'a>(
        &'a self,
        lease: &'a Lease,
        parent: Option<&'a str>,
    ) -> BoxFut<'a, Result<Option<ChunkTask>, StoreError>>;
    /// Extends a chunk's lease; `stop` when its job is no longer running or a
    /// client cancelled it.
    fn chunk_beat<'a>(
        &'a self,
        parent: &'a str,
        index: u32,
        lease: &'a Lease,
    ) -> BoxFut<'a, Result<Beat, StoreError>>;
    /// Stores a chunk's result (`failed`: the result is a problem object).
    /// Returns whether the chunk was still ours.
    fn finish_chunk<'a>(
        &'a self,
        parent: &'a str,
        index: u32,
        owner: &'a str,
        failed: bool,
        result: &'a Value,
    ) -> BoxFut<'a, Result<bool, StoreError>>;
    /// How far the chunks of `parent` are.
    fn chunk_counts<'a>(&'a self, parent: &'a str) -> BoxFut<'a, Result<ChunkCounts, StoreError>>;
    /// The results of the finished chunks of `parent`, by index.
    fn chunk_results<'a>(&'a self, parent: &'a str) -> BoxFut<'a, Result<Vec<Value>, StoreError>>;
    /// How many chunks of `parent` each instance computed (instance id, count).
    fn chunk_owners<'a>(
        &'a self,
        parent: &'a str,
    ) -> BoxFut<'a, Result<Vec<(String, u64)>, StoreError>>;
}

/// Milliseconds since the Unix epoch (this instance's clock).
pub fn now_ms() -> i64 {
    chrono::Utc::now().timestamp_millis()
}

type JobRow = (
    i64,
    String,
    String,
    String,
    f64,
    String,
    Option<String>,
    Option<String>,
    String,
    Option<String>,
    Option<String>,
);

fn record(r: JobRow) -> Result<JobRecord, StoreError> {
    let (
        seq,
        id,
        kind,
        status,
        progress,
        created_at,
        started_at,
        finished_at,
        request,
        result,
        error,
    ) = r;
    let parse = |s: Option<String>| -> Result<Option<Value>, StoreError> {
        s.map(|t| serde_json::from_str(&t).map_err(|e| StoreError::Corrupt(e.to_string())))
            .transpose()
    };
    Ok(JobRecord {
        seq,
        id,
        kind: JobKind::parse(&kind).ok_or_else(|| StoreError::Corrupt(format!("kind {kind}")))?,
        status: JobStatus::parse(&status)
            .ok_or_else(|| StoreError::Corrupt(format!("status {status}")))?,
        progress,
        created_at,
        started_at,
        finished_at,
        request: serde_json::from_str(&request).map_err(|e| StoreError::Corrupt(e.to_string()))?,
        result: parse(result)?,
        error: parse(error)?,
    })
}

fn json(s: &str) -> Result<Value, StoreError> {
    serde_json::from_str(s).map_err(|e| StoreError::Corrupt(e.to_string()))
}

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

/// SQLite's statements (`?N` parameters).
mod sqlite_sql {
    pub const SCHEMA: &str = "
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
CREATE TABLE IF NOT EXISTS chunks (
    parent TEXT NOT NULL,
    idx INTEGER NOT NULL,
    count INTEGER NOT NULL,
    status TEXT NOT NULL,
    owner TEXT,
    lease_until INTEGER,
    done_by TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    result TEXT,
    PRIMARY KEY (parent, idx)
);
CREATE INDEX IF NOT EXISTS chunks_status ON chunks (status);
";
    /// Columns added to `jobs` after the first release (added when missing).
    pub const JOB_COLUMNS_V2: [(&str, &str); 3] = [
        ("owner", "ALTER TABLE jobs ADD COLUMN owner TEXT"),
        (
            "lease_until",
            "ALTER TABLE jobs ADD COLUMN lease_until INTEGER",
        ),
        (
            "cancel_requested",
            "ALTER TABLE jobs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0",
        ),
    ];
    pub const INSERT: &str = concat!(
        "INSERT INTO jobs (id, kind, status, progress, created_at, request) VALUES (?1, ?2, 'queued', 0, ?3, ?4) RETURNING ",
        columns!()
    );
    pub const GET: &str = concat!("SELECT ", columns!(), " FROM jobs WHERE id = ?1");
    pub const LIST: &str = concat!(
        "SELECT ",
        list_columns!(),
        " FROM jobs WHERE (?1 IS NULL OR kind = ?1) AND (?2 IS NULL OR status = ?2) \
         AND (?3 IS NULL OR seq < ?3) ORDER BY seq DESC LIMIT ?4"
    );
    pub const COUNT_QUEUED: &str = "SELECT COUNT(*) FROM jobs WHERE status = 'queued'";
    pub const CLAIM_NEXT: &str = concat!(
        "UPDATE jobs SET status = 'running', started_at = ?1, progress = 0, attempts = attempts + 1, \
         owner = ?2, lease_until = ?3 \
         WHERE seq = (SELECT seq FROM jobs WHERE status = 'queued' OR (status = 'running' AND lease_until < ?4) \
         ORDER BY seq LIMIT 1) RETURNING ",
        columns!()
    );
    pub const HEARTBEAT: &str = "UPDATE jobs SET progress = MAX(progress, ?1), lease_until = ?2 \
         WHERE id = ?3 AND status = 'running' AND owner = ?4 RETURNING cancel_requested";
    pub const FINISH: &str =
        "UPDATE jobs SET status = ?1, result = ?2, error = ?3, finished_at = ?4, \
         progress = COALESCE(?5, progress), owner = NULL, lease_until = NULL \
         WHERE id = ?6 AND status = 'running' AND owner = ?7";
    pub const CLEAR_CHUNK_RESULTS: &str = "UPDATE chunks SET result = NULL WHERE parent = ?1";
    pub const CANCEL_QUEUED: &str =
        "UPDATE jobs SET status = 'cancelled', error = ?1, finished_at = ?2 \
         WHERE id = ?3 AND status = 'queued'";
    pub const REQUEST_CANCEL: &str =
        "UPDATE jobs SET cancel_requested = 1 WHERE id = ?1 AND status = 'running'";
    /// One instance: everything left running was ours (`?1` unused).
    pub const RECOVER_JOBS: &str =
        "UPDATE jobs SET status = 'queued', started_at = NULL, progress = 0, \
         owner = NULL, lease_until = NULL WHERE status = 'running' AND (?1 IS NOT NULL)";
    pub const RECOVER_CHUNKS: &str =
        "UPDATE chunks SET status = 'queued', owner = NULL, lease_until = NULL \
         WHERE status = 'running' AND (?1 IS NOT NULL)";
    pub const RELEASE_JOBS: &str =
        "UPDATE jobs SET status = 'queued', started_at = NULL, progress = 0, \
         owner = NULL, lease_until = NULL WHERE status = 'running' AND owner = ?1";
    pub const RELEASE_CHUNKS: &str =
        "UPDATE chunks SET status = 'queued', owner = NULL, lease_until = NULL \
         WHERE status = 'running' AND owner = ?1";
    pub const PRUNE_CHUNKS: &str = "DELETE FROM chunks WHERE parent IN (SELECT id FROM jobs \
         WHERE status IN ('succeeded', 'failed', 'cancelled') AND finished_at < ?1)";
    pub const PRUNE: &str =
        "DELETE FROM jobs WHERE status IN ('succeeded', 'failed', 'cancelled') \
         AND finished_at < ?1";
    pub const PING: &str = "SELECT 1";
    pub const ENSURE_CHUNKS: &str = "WITH RECURSIVE s(i) AS (SELECT 0 UNION ALL SELECT i + 1 FROM s WHERE i + 1 < ?2) \
         INSERT OR IGNORE INTO chunks (parent, idx, count, status) SELECT ?1, i, ?2, 'queued' FROM s";
    pub const CLAIM_CHUNK: &str = "UPDATE chunks SET status = 'running', owner = ?1, lease_until = ?2, \
         attempts = attempts + 1 WHERE rowid = (SELECT c.rowid FROM chunks c JOIN jobs j ON j.id = c.parent \
         WHERE j.status = 'running' AND j.cancel_requested = 0 AND (?4 IS NULL OR c.parent = ?4) \
         AND (c.status = 'queued' OR (c.status = 'running' AND c.lease_until < ?3)) \
         ORDER BY j.seq, c.idx LIMIT 1) RETURNING parent, idx, count";
    pub const JOB_REQUEST: &str = "SELECT kind, request FROM jobs WHERE id = ?1";
    pub const CHUNK_BEAT: &str = "UPDATE chunks SET lease_until = ?1 \
         WHERE parent = ?2 AND idx = ?3 AND owner = ?4 AND status = 'running'";
    pub const JOB_LIVE: &str =
        "SELECT COUNT(*) FROM jobs WHERE id = ?1 AND status = 'running' AND cancel_requested = 0";
    pub const FINISH_CHUNK: &str =
        "UPDATE chunks SET status = ?1, result = ?2, done_by = ?3, owner = NULL, \
         lease_until = NULL WHERE parent = ?4 AND idx = ?5 AND owner = ?3 AND status = 'running'";
    pub const CHUNK_COUNTS: &str =
        "SELECT COUNT(*), COALESCE(SUM(CASE WHEN status = 'done' THEN 1 ELSE 0 END), 0) \
         FROM chunks WHERE parent = ?1";
    pub const CHUNK_FAILED: &str =
        "SELECT result FROM chunks WHERE parent = ?1 AND status = 'failed' ORDER BY idx LIMIT 1";
    pub const CHUNK_RESULTS: &str =
        "SELECT result FROM chunks WHERE parent = ?1 AND status = 'done' ORDER BY idx";
    pub const CHUNK_OWNERS: &str =
        "SELECT done_by, COUNT(*) FROM chunks WHERE parent = ?1 AND done_by IS NOT NULL \
         GROUP BY done_by ORDER BY done_by";
}

/// PostgreSQL's statements (`$N` parameters, typed where PostgreSQL cannot infer).
mod pg_sql {
    pub const SCHEMA: &str = "
BEGIN;
SELECT pg_advisory_xact_lock(7262013);
CREATE TABLE IF NOT EXISTS jobs (
    seq BIGSERIAL PRIMARY KEY,
    id TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL,
    status TEXT NOT NULL,
    progress DOUBLE PRECISION NOT NULL DEFAULT 0,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    request TEXT NOT NULL,
    result TEXT,
    error TEXT,
    attempts BIGINT NOT NULL DEFAULT 0,
    owner TEXT,
    lease_until BIGINT,
    cancel_requested BIGINT NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS jobs_status_seq ON jobs (status, seq);
CREATE INDEX IF NOT EXISTS jobs_kind_seq ON jobs (kind, seq);
CREATE TABLE IF NOT EXISTS chunks (
    parent TEXT NOT NULL,
    idx BIGINT NOT NULL,
    count BIGINT NOT NULL,
    status TEXT NOT NULL,
    owner TEXT,
    lease_until BIGINT,
    done_by TEXT,
    attempts BIGINT NOT NULL DEFAULT 0,
    result TEXT,
    PRIMARY KEY (parent, idx)
);
CREATE INDEX IF NOT EXISTS chunks_status ON chunks (status);
COMMIT;
";
    pub const INSERT: &str = concat!(
        "INSERT INTO jobs (id, kind, status, progress, created_at, request) VALUES ($1, $2, 'queued', 0, $3, $4) RETURNING ",
        columns!()
    );
    pub const GET: &str = concat!("SELECT ", columns!(), " FROM jobs WHERE id = $1");
    pub const LIST: &str = concat!(
        "SELECT ",
        list_columns!(),
        " FROM jobs WHERE ($1::text IS NULL OR kind = $1::text) AND ($2::text IS NULL OR status = $2::text) \
         AND ($3::bigint IS NULL OR seq < $3::bigint) ORDER BY seq DESC LIMIT $4"
    );
    pub const COUNT_QUEUED: &str = "SELECT COUNT(*) FROM jobs WHERE status = 'queued'";
    pub const CLAIM_NEXT: &str = concat!(
        "UPDATE jobs SET status = 'running', started_at = $1, progress = 0, attempts = attempts + 1, \
         owner = $2, lease_until = $3 \
         WHERE seq = (SELECT seq FROM jobs WHERE status = 'queued' OR (status = 'running' AND lease_until < $4) \
         ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED) RETURNING ",
        columns!()
    );
    pub const HEARTBEAT: &str =
        "UPDATE jobs SET progress = GREATEST(progress, $1), lease_until = $2 \
         WHERE id = $3 AND status = 'running' AND owner = $4 RETURNING cancel_requested";
    pub const FINISH: &str =
        "UPDATE jobs SET status = $1, result = $2, error = $3, finished_at = $4, \
         progress = COALESCE($5, progress), owner = NULL, lease_until = NULL \
         WHERE id = $6 AND status = 'running' AND owner = $7";
    pub const CLEAR_CHUNK_RESULTS: &str = "UPDATE chunks SET result = NULL WHERE parent = $1";
    pub const CANCEL_QUEUED: &str =
        "UPDATE jobs SET status = 'cancelled', error = $1, finished_at = $2 \
         WHERE id = $3 AND status = 'queued'";
    pub const REQUEST_CANCEL: &str =
        "UPDATE jobs SET cancel_requested = 1 WHERE id = $1 AND status = 'running'";
    /// Several instances: only this instance's own (a restart under the same id).
    pub const RECOVER_JOBS: &str =
        "UPDATE jobs SET status = 'queued', started_at = NULL, progress = 0, \
         owner = NULL, lease_until = NULL WHERE status = 'running' AND owner = $1";
    pub const RECOVER_CHUNKS: &str =
        "UPDATE chunks SET status = 'queued', owner = NULL, lease_until = NULL \
         WHERE status = 'running' AND owner = $1";
    pub const RELEASE_JOBS: &str = RECOVER_JOBS;
    pub const RELEASE_CHUNKS: &str = RECOVER_CHUNKS;
    pub const PRUNE_CHUNKS: &str = "DELETE FROM chunks WHERE parent IN (SELECT id FROM jobs \
         WHERE status IN ('succeeded', 'failed', 'cancelled') AND finished_at < $1)";
    pub const PRUNE: &str =
        "DELETE FROM jobs WHERE status IN ('succeeded', 'failed', 'cancelled') \
         AND finished_at < $1";
    pub const PING: &str = "SELECT 1";
    pub const ENSURE_CHUNKS: &str = "INSERT INTO chunks (parent, idx, count, status) \
         SELECT $1, i, $2, 'queued' FROM generate_series(0::bigint, $2 - 1) AS i ON CONFLICT DO NOTHING";
    pub const CLAIM_CHUNK: &str = "UPDATE chunks SET status = 'running', owner = $1, lease_until = $2, \
         attempts = attempts + 1 WHERE (parent, idx) = (SELECT c.parent, c.idx FROM chunks c JOIN jobs j ON j.id = c.parent \
         WHERE j.status = 'running' AND j.cancel_requested = 0 AND ($4::text IS NULL OR c.parent = $4::text) \
         AND (c.status = 'queued' OR (c.status = 'running' AND c.lease_until < $3)) \
         ORDER BY j.seq, c.idx LIMIT 1 FOR UPDATE OF c SKIP LOCKED) RETURNING parent, idx, count";
    pub const JOB_REQUEST: &str = "SELECT kind, request FROM jobs WHERE id = $1";
    pub const CHUNK_BEAT: &str = "UPDATE chunks SET lease_until = $1 \
         WHERE parent = $2 AND idx = $3 AND owner = $4 AND status = 'running'";
    pub const JOB_LIVE: &str =
        "SELECT COUNT(*) FROM jobs WHERE id = $1 AND status = 'running' AND cancel_requested = 0";
    pub const FINISH_CHUNK: &str =
        "UPDATE chunks SET status = $1, result = $2, done_by = $3, owner = NULL, \
         lease_until = NULL WHERE parent = $4 AND idx = $5 AND owner = $3 AND status = 'running'";
    pub const CHUNK_COUNTS: &str =
        "SELECT COUNT(*), COALESCE(SUM(CASE WHEN status = 'done' THEN 1 ELSE 0 END), 0)::bigint \
         FROM chunks WHERE parent = $1";
    pub const CHUNK_FAILED: &str =
        "SELECT result FROM chunks WHERE parent = $1 AND status = 'failed' ORDER BY idx LIMIT 1";
    pub const CHUNK_RESULTS: &str =
        "SELECT result FROM chunks WHERE parent = $1 AND status = 'done' ORDER BY idx";
    pub const CHUNK_OWNERS: &str =
        "SELECT done_by, COUNT(*) FROM chunks WHERE parent = $1 AND done_by IS NOT NULL \
         GROUP BY done_by ORDER BY done_by";
}

/// The embedded default: `biandan.db` in the data directory. One instance only.
#[derive(Clone, Debug)]
pub struct SqliteStore {
    pool: SqlitePool,
}

impl SqliteStore {
    /// Opens (creating or upgrading) the store in `dir`.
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
        sqlx::raw_sql(sqlite_sql::SCHEMA).execute(&pool).await?;
        let have: Vec<String> = sqlx::query_scalar("SELECT name FROM pragma_table_info('jobs')")
            .fetch_all(&pool)
            .await?;
        for (col, ddl) in sqlite_sql::JOB_COLUMNS_V2 {
            if !have.iter().any(|c| c == col) {
                sqlx::raw_sql(ddl).execute(&pool).await?;
            }
        }
        Ok(SqliteStore { pool })
    }
}

/// The shared store: PostgreSQL, for several instances.
#[derive(Clone, Debug)]
pub struct PgStore {
    pool: PgPool,
}

impl PgStore {
    /// Connects to `url` (`postgres://user@host:port/db`) and creates the tables
    /// when missing (under an advisory lock, so instances may start together).
    pub async fn connect(url: &str) -> Result<Self, StoreError> {
        let opts = PgConnectOptions::from_str(url)?;
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(opts)
            .await?;
        sqlx::raw_sql(pg_sql::SCHEMA).execute(&pool).await?;
        Ok(PgStore { pool })
    }
}

/// The one implementation of [`JobStore`], over a pool and a dialect module.
macro_rules! store_impl {
    ($store:ty, $sql:ident, $shared:expr) => {
        impl $store {
            /// Puts running jobs and chunks back in the queue (`jobs`, `chunks`:
            /// statements taking the owner); returns how many jobs.
            async fn requeue(
                &self,
                jobs: &'static str,
                chunks: &'static str,
                owner: &str,
            ) -> Result<u64, StoreError> {
                let n = sqlx::query(jobs).bind(owner).execute(&self.pool).await?;
                sqlx::query(chunks).bind(owner).execute(&self.pool).await?;
                Ok(n.rows_affected())
            }
        }

        impl JobStore for $store {
            fn insert<'a>(
                &'a self,
                id: &'a str,
                kind: JobKind,
                request: &'a Value,
            ) -> BoxFut<'a, Result<JobRecord, StoreError>> {
                Box::pin(async move {
                    let r: JobRow = sqlx::query_as($sql::INSERT)
                        .bind(id)
                        .bind(kind.as_str())
                        .bind(now_rfc3339())
                        .bind(request.to_string())
                        .fetch_one(&self.pool)
                        .await?;
                    record(r)
                })
            }

            fn get<'a>(&'a self, id: &'a str) -> BoxFut<'a, Result<Option<JobRecord>, StoreError>> {
                Box::pin(async move {
                    let r: Option<JobRow> = sqlx::query_as($sql::GET)
                        .bind(id)
                        .fetch_optional(&self.pool)
                        .await?;
                    r.map(record).transpose()
                })
            }

            fn list<'a>(
                &'a self,
                f: &'a ListFilter,
            ) -> BoxFut<'a, Result<Vec<JobRecord>, StoreError>> {
                Box::pin(async move {
                    let rows: Vec<JobRow> = sqlx::query_as($sql::LIST)
                        .bind(f.kind.map(|k| k.as_str()))
                        .bind(f.status.map(|s| s.as_str()))
                        .bind(f.before_seq)
                        .bind(f.limit as i64)
                        .fetch_all(&self.pool)
                        .await?;
                    rows.into_iter().map(record).collect()
                })
            }

            fn count_queued(&self) -> BoxFut<'_, Result<u64, StoreError>> {
                Box::pin(async move {
                    let n: i64 = sqlx::query_scalar($sql::COUNT_QUEUED)
                        .fetch_one(&self.pool)
                        .await?;
                    Ok(n as u64)
                })
            }

            fn claim_next<'a>(
                &'a self,
                lease: &'a Lease,
            ) -> BoxFut<'a, Result<Option<JobRecord>, StoreError>> {
                Box::pin(async move {
                    let r: Option<JobRow> = sqlx::query_as($sql::CLAIM_NEXT)
                        .bind(now_rfc3339())
                        .bind(&lease.owner)
                        .bind(lease.until())
                        .bind(now_ms())
                        .fetch_optional(&self.pool)
                        .await?;
                    r.map(record).transpose()
                })
            }

            fn heartbeat<'a>(
                &'a self,
                id: &'a str,
                lease: &'a Lease,
                progress: f64,
            ) -> BoxFut<'a, Result<Beat, StoreError>> {
                Box::pin(async move {
                    let r: Option<i64> = sqlx::query_scalar($sql::HEARTBEAT)
                        .bind(progress)
                        .bind(lease.until())
                        .bind(id)
                        .bind(&lease.owner)
                        .fetch_optional(&self.pool)
                        .await?;
                    Ok(match r {
                        Some(c) => Beat {
                            held: true,
                            stop: c != 0,
                        },
                        None => Beat {
                            held: false,
                            stop: true,
                        },
                    })
                })
            }

            fn finish<'a>(
                &'a self,
                id: &'a str,
                owner: &'a str,
                status: JobStatus,
                result: Option<&'a Value>,
                error: Option<&'a Value>,
            ) -> BoxFut<'a, Result<bool, StoreError>> {
                Box::pin(async move {
                    let progress = (status == JobStatus::Succeeded).then_some(1.0f64);
                    let done = sqlx::query($sql::FINISH)
                        .bind(status.as_str())
                        .bind(result.map(|v| v.to_string()))
                        .bind(error.map(|v| v.to_string()))
                        .bind(now_rfc3339())
                        .bind(progress)
                        .bind(id)
                        .bind(owner)
                        .execute(&self.pool)
                        .await?;
                    // the chunks' results are in the job's result now; keep the
                    // rows (who computed what) until the job is pruned
                    sqlx::query($sql::CLEAR_CHUNK_RESULTS)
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
                    let done = sqlx::query($sql::CANCEL_QUEUED)
                        .bind(error.to_string())
                        .bind(now_rfc3339())
                        .bind(id)
                        .execute(&self.pool)
                        .await?;
                    Ok(done.rows_affected() == 1)
                })
            }

            fn request_cancel<'a>(&'a self, id: &'a str) -> BoxFut<'a, Result<bool, StoreError>> {
                Box::pin(async move {
                    let done = sqlx::query($sql::REQUEST_CANCEL)
                        .bind(id)
                        .execute(&self.pool)
                        .await?;
                    Ok(done.rows_affected() == 1)
                })
            }

            fn recover<'a>(&'a self, owner: &'a str) -> BoxFut<'a, Result<u64, StoreError>> {
                Box::pin(self.requeue($sql::RECOVER_JOBS, $sql::RECOVER_CHUNKS, owner))
            }

            fn release<'a>(&'a self, owner: &'a str) -> BoxFut<'a, Result<u64, StoreError>> {
                Box::pin(self.requeue($sql::RELEASE_JOBS, $sql::RELEASE_CHUNKS, owner))
            }

            fn prune<'a>(&'a self, cutoff: &'a str) -> BoxFut<'a, Result<u64, StoreError>> {
                Box::pin(async move {
                    sqlx::query($sql::PRUNE_CHUNKS)
                        .bind(cutoff)
                        .execute(&self.pool)
                        .await?;
                    let done = sqlx::query($sql::PRUNE)
                        .bind(cutoff)
                        .execute(&self.pool)
                        .await?;
                    Ok(done.rows_affected())
                })
            }

            fn ping(&self) -> BoxFut<'_, Result<(), StoreError>> {
                Box::pin(async move {
                    sqlx::query($sql::PING).execute(&self.pool).await?;
                    Ok(())
                })
            }

            fn shared(&self) -> bool {
                $shared
            }

            fn ensure_chunks<'a>(
                &'a self,
                parent: &'a str,
                count: u32,
            ) -> BoxFut<'a, Result<(), StoreError>> {
                Box::pin(async move {
                    sqlx::query($sql::ENSURE_CHUNKS)
                        .bind(parent)
                        .bind(count as i64)
                        .execute(&self.pool)
                        .await?;
                    Ok(())
                })
            }

            fn claim_chunk<'a>(
                &'a self,
                lease: &'a Lease,
                parent: Option<&'a str>,
            ) -> BoxFut<'a, Result<Option<ChunkTask>, StoreError>> {
                Box::pin(async move {
                    let r: Option<(String, i64, i64)> = sqlx::query_as($sql::CLAIM_CHUNK)
                        .bind(&lease.owner)
                        .bind(lease.until())
                        .bind(now_ms())
                        .bind(parent)
                        .fetch_optional(&self.pool)
                        .await?;
                    let Some((parent, idx, count)) = r else {
                        return Ok(None);
                    };
                    let job: Option<(String, String)> = sqlx::query_as($sql::JOB_REQUEST)
                        .bind(&parent)
                        .fetch_optional(&self.pool)
                        .await?;
                    let (kind, request) = job.ok_or_else(|| {
                        StoreError::Corrupt(format!("chunk of a missing job {parent}"))
                    })?;
                    Ok(Some(ChunkTask {
                        kind: JobKind::parse(&kind)
                            .ok_or_else(|| StoreError::Corrupt(format!("kind {kind}")))?,
                        request: json(&request)?,
                        parent,
                        index: u32::try_from(idx)
                            .map_err(|_| StoreError::Corrupt(format!("chunk index {idx}")))?,
                        count: u32::try_from(count)
                            .map_err(|_| StoreError::Corrupt(format!("chunk count {count}")))?,
                    }))
                })
            }

            fn chunk_beat<'a>(
                &'a self,
                parent: &'a str,
                index: u32,
                lease: &'a Lease,
            ) -> BoxFut<'a, Result<Beat, StoreError>> {
                Box::pin(async move {
                    let held = sqlx::query($sql::CHUNK_BEAT)
                        .bind(lease.until())
                        .bind(parent)
                        .bind(index as i64)
                        .bind(&lease.owner)
                        .execute(&self.pool)
                        .await?
                        .rows_affected()
                        == 1;
                    let live: i64 = sqlx::query_scalar($sql::JOB_LIVE)
                        .bind(parent)
                        .fetch_one(&self.pool)
                        .await?;
                    Ok(Beat {
                        held,
                        stop: !held || live == 0,
                    })
                })
            }

            fn finish_chunk<'a>(
                &'a self,
                parent: &'a str,
                index: u32,
                owner: &'a str,
                failed: bool,
                result: &'a Value,
            ) -> BoxFut<'a, Result<bool, StoreError>> {
                Box::pin(async move {
                    let done = sqlx::query($sql::FINISH_CHUNK)
                        .bind(if failed { "failed" } else { "done" })
                        .bind(result.to_string())
                        .bind(owner)
                        .bind(parent)
                        .bind(index as i64)
                        .execute(&self.pool)
                        .await?;
                    Ok(done.rows_affected() == 1)
                })
            }

            fn chunk_counts<'a>(
                &'a self,
                parent: &'a str,
            ) -> BoxFut<'a, Result<ChunkCounts, StoreError>> {
                Box::pin(async move {
                    let (total, done): (i64, i64) = sqlx::query_as($sql::CHUNK_COUNTS)
                        .bind(parent)
                        .fetch_one(&self.pool)
                        .await?;
                    let failed: Option<Option<String>> = sqlx::query_scalar($sql::CHUNK_FAILED)
                        .bind(parent)
                        .fetch_optional(&self.pool)
                        .await?;
                    Ok(ChunkCounts {
                        total: total as u64,
                        done: done as u64,
                        failed: failed.flatten().map(|s| json(&s)).transpose()?,
                    })
                })
            }

            fn chunk_results<'a>(
                &'a self,
                parent: &'a str,
            ) -> BoxFut<'a, Result<Vec<Value>, StoreError>> {
                Box::pin(async move {
                    let rows: Vec<Option<String>> = sqlx::query_scalar($sql::CHUNK_RESULTS)
                        .bind(parent)
                        .fetch_all(&self.pool)
                        .await?;
                    rows.into_iter()
                        .map(|r| {
                            r.ok_or_else(|| {
                                StoreError::Corrupt("a finished chunk without its result".into())
                            })
                            .and_then(|s| json(&s))
                        })
                        .collect()
                })
            }

            fn chunk_owners<'a>(
                &'a self,
                parent: &'a str,
            ) -> BoxFut<'a, Result<Vec<(String, u64)>, StoreError>> {
                Box::pin(async move {
                    let rows: Vec<(String, i64)> = sqlx::query_as($sql::CHUNK_OWNERS)
                        .bind(parent)
                        .fetch_all(&self.pool)
                        .await?;
                    Ok(rows.into_iter().map(|(o, n)| (o, n as u64)).collect())
                })
            }
        }
    };
}

store_impl!(SqliteStore, sqlite_sql, false);
store_impl!(PgStore, pg_sql, true);
