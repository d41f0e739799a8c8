//! The queue and the worker pool.

use super::store::{JobStore, StoreError};
use super::{JobKind, JobRecord, JobStatus};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{oneshot, watch, Notify, Semaphore};

/// Pool and queue settings.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Jobs run at once (and rayon threads).
    pub workers: usize,
    /// Most jobs waiting; a submission beyond answers 503.
    pub queue_capacity: u64,
    /// Longest a job may run before it fails.
    pub job_time_limit: Duration,
    /// How long finished jobs are kept.
    pub retention: Duration,
    /// How long running jobs get to finish at shutdown.
    pub shutdown_grace: Duration,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            workers: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2),
            queue_capacity: 1024,
            job_time_limit: Duration::from_secs(300),
            retention: Duration::from_secs(24 * 3600),
            shutdown_grace: Duration::from_secs(10),
        }
    }
}

/// Why a job stopped without a result.
#[derive(Clone, Debug, PartialEq)]
pub enum JobFailure {
    /// Cancelled by a client.
    Cancelled,
    /// Ran past the time limit.
    TimedOut,
    /// The request could not be carried out (a problem `detail`).
    Failed { title: String, detail: String },
}

/// What a running job may ask of its surroundings.
pub struct JobContext {
    progress: AtomicU64,
    cancel: AtomicBool,
    deadline: Instant,
    pool: Arc<rayon::ThreadPool>,
}

impl JobContext {
    fn new(limit: Duration, pool: Arc<rayon::ThreadPool>) -> Self {
        JobContext {
            progress: AtomicU64::new(0f64.to_bits()),
            cancel: AtomicBool::new(false),
            deadline: Instant::now() + limit,
            pool,
        }
    }
    /// A context not attached to a pool (for tests and the CLI).
    pub fn detached(limit: Duration) -> Self {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a one-thread pool");
        JobContext::new(limit, Arc::new(pool))
    }
    /// Records progress in [0, 1] (clamped; never decreases).
    pub fn set_progress(&self, p: f64) {
        let p = if p.is_finite() {
            p.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let _ = self
            .progress
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |old| {
                (p > f64::from_bits(old)).then_some(p.to_bits())
            });
    }
    /// Progress so far.
    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
    }
    /// Whether the job should stop now: cancelled, or past its time limit.
    pub fn interrupted(&self) -> Option<JobFailure> {
        if self.cancel.load(Ordering::Relaxed) {
            Some(JobFailure::Cancelled)
        } else if Instant::now() > self.deadline {
            Some(JobFailure::TimedOut)
        } else {
            None
        }
    }
    /// `Err` when the job should stop (call between strides).
    pub fn checkpoint(&self) -> Result<(), JobFailure> {
        match self.interrupted() {
            Some(f) => Err(f),
            None => Ok(()),
        }
    }
    /// Runs data-parallel work on the job pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }
}

/// Runs the CPU work of a job (implemented by the API layer, which knows the
/// request and result types). Runs on a rayon thread.
pub trait Executor: Send + Sync + 'static {
    fn execute(
        &self,
        kind: JobKind,
        request: &Value,
        ctx: &JobContext,
    ) -> Result<Value, JobFailure>;
}

/// Why a job was not accepted.
#[derive(Debug, thiserror::Error)]
pub enum SubmitError {
    #[error("the queue is full")]
    QueueFull,
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error(transparent)]
    Store(#[from] StoreError),
}

struct Shared {
    store: Arc<dyn JobStore>,
    exec: Arc<dyn Executor>,
    pool: Arc<rayon::ThreadPool>,
    settings: Settings,
    running: Mutex<HashMap<String, Arc<JobContext>>>,
    wake: Notify,
    done: watch::Sender<u64>,
    accepting: AtomicBool,
    dispatching: AtomicBool,
    slots: Arc<Semaphore>,
}

/// The queue and its workers. Cheap to clone.
#[derive(Clone)]
pub struct JobSystem {
    inner: Arc<Shared>,
}

/// A problem object for a job error.
pub fn problem(kind: &str, title: &str, status: u16, detail: &str) -> Value {
    json!({"type": format!("https://biandan.dev/problems/{kind}"), "title": title, "status": status, "detail": detail})
}

impl JobSystem {
    /// Starts the pool: re-queues jobs a crash left running, then dispatches.
    pub async fn start(
        store: Arc<dyn JobStore>,
        exec: Arc<dyn Executor>,
        settings: Settings,
    ) -> Result<Self, StoreError> {
        let requeued = store.requeue_running().await?;
        if requeued > 0 {
            tracing::warn!(
                requeued,
                "jobs left running by the last stop were queued again"
            );
        }
        let workers = settings.workers.max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .thread_name(|i| format!("biandan-worker-{i}"))
            .build()
            .map_err(|e| StoreError::Corrupt(format!("cannot start the worker pool: {e}")))?;
        let (done, _) = watch::channel(0u64);
        let inner = Arc::new(Shared {
            store,
            exec,
            pool: Arc::new(pool),
            settings,
            running: Mutex::new(HashMap::new()),
            wake: Notify::new(),
            done,
            accepting: AtomicBool::new(true),
            dispatching: AtomicBool::new(true),
            slots: Arc::new(Semaphore::new(workers)),
        });
        let sys = JobSystem { inner };
        tokio::spawn(sys.clone().dispatch());
        tokio::spawn(sys.clone().prune_loop());
        Ok(sys)
    }

    /// The store.
    pub fn store(&self) -> &Arc<dyn JobStore> {
        &self.inner.store
    }
    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.inner.settings
    }
    /// Whether new jobs are accepted.
    pub fn accepting(&self) -> bool {
        self.inner.accepting.load(Ordering::Relaxed)
    }

    /// Queues a job.
    pub async fn submit(&self, kind: JobKind, request: &Value) -> Result<JobRecord, SubmitError> {
        if !self.accepting() {
            return Err(SubmitError::ShuttingDown);
        }
        if self.inner.store.count_queued().await? >= self.inner.settings.queue_capacity {
            return Err(SubmitError::QueueFull);
        }
        let id = uuid::Uuid::new_v4().to_string();
        let rec = self.inner.store.insert(&id, kind, request).await?;
        self.inner.wake.notify_one();
        Ok(rec)
    }

    /// Whether the queue is full.
    pub async fn queue_full(&self) -> Result<bool, StoreError> {
        Ok(self.inner.store.count_queued().await? >= self.inner.settings.queue_capacity)
    }

    /// A job, with live progress for running ones.
    pub async fn get(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let mut rec = self.inner.store.get(id).await?;
        if let Some(r) = rec.as_mut() {
            self.live(r);
        }
        Ok(rec)
    }

    /// Overlays the in-memory progress of a running job.
    pub fn live(&self, r: &mut JobRecord) {
        if r.status == JobStatus::Running {
            if let Some(ctx) = self.inner.running.lock().expect("running map").get(&r.id) {
                r.progress = r.progress.max(ctx.progress());
            }
        }
    }

    /// Waits until the job is finished or `timeout` passes; returns its latest state.
    pub async fn wait(&self, id: &str, timeout: Duration) -> Result<Option<JobRecord>, StoreError> {
        let deadline = tokio::time::Instant::now() + timeout;
        let mut rx = self.inner.done.subscribe();
        loop {
            let rec = self.get(id).await?;
            match &rec {
                Some(r) if !r.status.is_terminal() && self.accepting() => {}
                _ => return Ok(rec),
            }
            // wake at least every 250 ms (covers a missed notification and shutdown)
            let step = deadline.min(tokio::time::Instant::now() + Duration::from_millis(250));
            if tokio::time::timeout_at(step, rx.changed()).await.is_err()
                && tokio::time::Instant::now() >= deadline
            {
                return self.get(id).await;
            }
        }
    }

    /// Cancels a job: a queued one at once, a running one at its next checkpoint
    /// (waiting up to `wait` for it). `Ok(None)`: no such job.
    pub async fn cancel(&self, id: &str, wait: Duration) -> Result<Option<JobRecord>, StoreError> {
        let Some(rec) = self.get(id).await? else {
            return Ok(None);
        };
        match rec.status {
            JobStatus::Queued => {
                let err = problem(
                    "cancelled",
                    "Cancelled",
                    409,
                    "the job was cancelled before it started",
                );
                if self.inner.store.cancel_queued(id, &err).await? {
                    self.inner.done.send_modify(|n| *n += 1);
                    return self.get(id).await;
                }
                // claimed meanwhile: cancel the running job
                self.signal_cancel(id);
                self.wait(id, wait).await
            }
            JobStatus::Running => {
                self.signal_cancel(id);
                self.wait(id, wait).await
            }
            _ => Ok(Some(rec)),
        }
    }

    fn signal_cancel(&self, id: &str) {
        if let Some(ctx) = self.inner.running.lock().expect("running map").get(id) {
            ctx.cancel.store(true, Ordering::Relaxed);
        }
    }

    /// Stops taking jobs; gives running ones the grace period; leaves the rest
    /// queued (and any still running re-queued at the next start).
    pub async fn shutdown(&self) {
        self.inner.accepting.store(false, Ordering::Relaxed);
        self.inner.dispatching.store(false, Ordering::Relaxed);
        self.inner.wake.notify_waiters();
        self.inner.done.send_modify(|n| *n += 1);
        let deadline = Instant::now() + self.inner.settings.shutdown_grace;
        while Instant::now() < deadline {
            if self.inner.running.lock().expect("running map").is_empty() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let left = self.inner.running.lock().expect("running map").len();
        if left > 0 {
            tracing::warn!(left, "running jobs did not finish within the grace period; they will run again at the next start");
        }
    }

    async fn dispatch(self) {
        loop {
            let permit = match self.inner.slots.clone().acquire_owned().await {
                Ok(p) => p,
                Err(_) => return,
            };
            if !self.inner.dispatching.load(Ordering::Relaxed) {
                return;
            }
            match self.inner.store.claim_next().await {
                Ok(Some(job)) => {
                    let sys = self.clone();
                    tokio::spawn(async move {
                        sys.run(job).await;
                        drop(permit);
                    });
                }
                Ok(None) => {
                    drop(permit);
                    let _ = tokio::time::timeout(
                        Duration::from_millis(500),
                        self.inner.wake.notified(),
                    )
                    .await;
                }
                Err(e) => {
                    drop(permit);
                    tracing::error!(error = %e, "cannot claim a job");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
    }

    async fn run(&self, job: JobRecord) {
        let ctx = Arc::new(JobContext::new(
            self.inner.settings.job_time_limit,
            self.inner.pool.clone(),
        ));
        self.inner
            .running
            .lock()
            .expect("running map")
            .insert(job.id.clone(), ctx.clone());
        let (tx, mut rx) = oneshot::channel();
        let exec = self.inner.exec.clone();
        let (kind, request) = (job.kind, job.request.clone());
        let c = ctx.clone();
        let started = Instant::now();
        tracing::info!(job = %job.id, kind = kind.as_str(), "job started");
        self.inner.pool.spawn(move || {
            let out =
                std::panic::catch_unwind(AssertUnwindSafe(|| exec.execute(kind, &request, &c)));
            let _ = tx.send(out);
        });
        let limit = self.inner.settings.job_time_limit + Duration::from_secs(5);
        let mut tick = tokio::time::interval(Duration::from_millis(500));
        let outcome = loop {
            tokio::select! {
                out = &mut rx => break out.ok(),
                _ = tick.tick() => {
                    if !self.inner.dispatching.load(Ordering::Relaxed) && !self.accepting() {
                        // shutting down: keep waiting within the grace period (shutdown() bounds it)
                    }
                    let _ = self.inner.store.set_progress(&job.id, ctx.progress()).await;
                    if started.elapsed() > limit {
                        break Some(Ok(Err(JobFailure::TimedOut)));
                    }
                }
            }
        };
        let (status, result, error) = match outcome {
            Some(Ok(Ok(v))) => (JobStatus::Succeeded, Some(v), None),
            Some(Ok(Err(JobFailure::Cancelled))) => (
                JobStatus::Cancelled,
                None,
                Some(problem(
                    "cancelled",
                    "Cancelled",
                    409,
                    "the job was cancelled while running",
                )),
            ),
            Some(Ok(Err(JobFailure::TimedOut))) => (
                JobStatus::Failed,
                None,
                Some(problem(
                    "time-limit",
                    "Time limit exceeded",
                    422,
                    &format!(
                        "the job ran longer than its limit of {} s",
                        self.inner.settings.job_time_limit.as_secs()
                    ),
                )),
            ),
            Some(Ok(Err(JobFailure::Failed { title, detail }))) => (
                JobStatus::Failed,
                None,
                Some(problem("job-failed", &title, 422, &detail)),
            ),
            Some(Err(_panic)) => (
                JobStatus::Failed,
                None,
                Some(problem(
                    "internal",
                    "Internal error",
                    500,
                    "the computation failed unexpectedly; the error was logged",
                )),
            ),
            None => (
                JobStatus::Failed,
                None,
                Some(problem(
                    "internal",
                    "Internal error",
                    500,
                    "the worker stopped without a result",
                )),
            ),
        };
        if status == JobStatus::Failed && error.as_ref().is_some_and(|e| e["status"] == 500) {
            tracing::error!(job = %job.id, "job panicked or lost its worker");
        }
        // at shutdown past the grace period the process exits before this; the job
        // stays 'running' in the store and is re-queued at the next start
        match self
            .inner
            .store
            .finish(&job.id, status, result.as_ref(), error.as_ref())
            .await
        {
            Ok(_) => {}
            Err(e) => tracing::error!(job = %job.id, error = %e, "cannot record a finished job"),
        }
        self.inner
            .running
            .lock()
            .expect("running map")
            .remove(&job.id);
        tracing::info!(job = %job.id, status = status.as_str(), ms = started.elapsed().as_millis() as u64, "job finished");
        self.inner.done.send_modify(|n| *n += 1);
        self.inner.wake.notify_one();
    }

    async fn prune_loop(self) {
        let mut tick = tokio::time::interval(Duration::from_secs(600));
        loop {
            tick.tick().await;
            let cutoff = chrono::Utc::now()
                - chrono::Duration::from_std(self.inner.settings.retention)
                    .unwrap_or(chrono::Duration::days(1));
            let cutoff = cutoff.to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
            match self.inner.store.prune(&cutoff).await {
                Ok(0) => {}
                Ok(n) => tracing::info!(pruned = n, "finished jobs pruned"),
                Err(e) => tracing::error!(error = %e, "pruning failed"),
            }
        }
    }
}
