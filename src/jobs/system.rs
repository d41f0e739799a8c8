//! The queue and the worker pool.

use super::store::{ChunkTask, JobStore, Lease, StoreError};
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
    /// This instance's id: the owner of its claims in the store.
    pub instance_id: String,
    /// How long a claim lasts without a heartbeat (heartbeats come every
    /// [`HEARTBEAT`]); after it, any instance may claim the job or chunk again.
    pub lease: Duration,
    /// Cells per chunk when a big job is split ([`Executor::split`]).
    pub chunk_cells: usize,
}

/// How often running jobs and chunks renew their leases and record progress.
pub const HEARTBEAT: Duration = Duration::from_millis(500);

/// A fresh instance id: host name, process id and a random suffix.
pub fn default_instance_id() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into());
    let r = uuid::Uuid::new_v4().simple().to_string();
    format!("{host}-{}-{}", std::process::id(), &r[..8])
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
            instance_id: default_instance_id(),
            lease: Duration::from_secs(30),
            chunk_cells: 256,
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
///
/// A big job may be split into chunks that any worker of any instance sharing
/// the store computes: [`Executor::split`] says into how many, [`Executor::execute_chunk`]
/// computes one, [`Executor::assemble`] joins their results (in index order) into
/// the job's result. Splitting must not change the result: a split job's result
/// equals the unsplit one's.
pub trait Executor: Send + Sync + 'static {
    fn execute(
        &self,
        kind: JobKind,
        request: &Value,
        ctx: &JobContext,
    ) -> Result<Value, JobFailure>;
    /// Into how many chunks (≥ 2) to split the job, about `chunk_cells` cells
    /// each; `None`: run it whole.
    fn split(&self, _kind: JobKind, _request: &Value, _chunk_cells: usize) -> Option<u32> {
        None
    }
    /// Computes chunk `index` of `count`.
    fn execute_chunk(
        &self,
        _kind: JobKind,
        _request: &Value,
        _index: u32,
        _count: u32,
        _ctx: &JobContext,
    ) -> Result<Value, JobFailure> {
        Err(JobFailure::Failed {
            title: "Not splittable".into(),
            detail: "this kind of job is not split into chunks".into(),
        })
    }
    /// Joins the chunks' results (by index) into the job's result.
    fn assemble(
        &self,
        _kind: JobKind,
        _request: &Value,
        _parts: Vec<Value>,
        _ctx: &JobContext,
    ) -> Result<Value, JobFailure> {
        Err(JobFailure::Failed {
            title: "Not splittable".into(),
            detail: "this kind of job is not split into chunks".into(),
        })
    }
}

/// How a job's (or a chunk's) work ended.
enum Outcome {
    Done(Value),
    Failure(JobFailure),
    /// The computation panicked.
    Panicked,
    /// The worker went away without an answer.
    Vanished,
    /// A chunk failed with this problem.
    Problem(Value),
    /// Left for another claim: the lease was lost, or the instance is stopping.
    Abandoned,
}

/// How a chunk ended.
enum ChunkEnd {
    Done,
    Failed(Value),
    Stopped,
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
    lease: Lease,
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
        let requeued = store.recover(&settings.instance_id).await?;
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
            lease: Lease {
                owner: settings.instance_id.clone(),
                duration: settings.lease.max(HEARTBEAT * 2),
            },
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
            // wake at least every 250 ms (covers a missed notification, a job
            // finished by another instance, and shutdown)
            let step = deadline.min(tokio::time::Instant::now() + Duration::from_millis(250));
            if tokio::time::timeout_at(step, rx.changed()).await.is_err()
                && tokio::time::Instant::now() >= deadline
            {
                return self.get(id).await;
            }
        }
    }

    /// Cancels a job: a queued one at once, a running one at its next checkpoint
    /// (waiting up to `wait` for it), wherever it runs. `Ok(None)`: no such job.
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
                self.signal_cancel(id).await?;
                self.wait(id, wait).await
            }
            JobStatus::Running => {
                self.signal_cancel(id).await?;
                self.wait(id, wait).await
            }
            _ => Ok(Some(rec)),
        }
    }

    /// Tells the job's owner to stop it: at once when it runs here, at its next
    /// heartbeat when it runs elsewhere.
    async fn signal_cancel(&self, id: &str) -> Result<(), StoreError> {
        self.inner.store.request_cancel(id).await?;
        if let Some(ctx) = self.inner.running.lock().expect("running map").get(id) {
            ctx.cancel.store(true, Ordering::Relaxed);
        }
        Ok(())
    }

    /// Stops taking jobs; gives running ones the grace period; leaves the rest
    /// queued, and puts back in the queue the jobs and chunks still running here
    /// (for the next start, or another instance).
    pub async fn shutdown(&self) {
        self.inner.accepting.store(false, Ordering::Relaxed);
        self.inner.dispatching.store(false, Ordering::Relaxed);
        self.inner.wake.notify_waiters();
        self.inner.done.send_modify(|n| *n += 1);
        let deadline = Instant::now() + self.inner.settings.shutdown_grace;
        while Instant::now() < deadline {
            if self.inner.running.lock().expect("running map").is_empty()
                && self.inner.slots.available_permits() == self.inner.settings.workers.max(1)
            {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let left = self.inner.running.lock().expect("running map").len();
        match self.inner.store.release(&self.inner.lease.owner).await {
            Ok(n) if n > 0 || left > 0 => tracing::warn!(
                released = n,
                "running jobs did not finish within the grace period; they are queued again"
            ),
            Ok(_) => {}
            Err(e) => {
                tracing::error!(error = %e, "cannot release this instance's claims; they will be claimed again when their leases run out")
            }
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
            // chunks of jobs already running come first: they finish a started job
            match self.inner.store.claim_chunk(&self.inner.lease, None).await {
                Ok(Some(task)) => {
                    let sys = self.clone();
                    tokio::spawn(async move {
                        sys.run_chunk(task, None).await;
                        drop(permit);
                    });
                    continue;
                }
                Ok(None) => {}
                Err(e) => tracing::error!(error = %e, "cannot claim a chunk"),
            }
            match self.inner.store.claim_next(&self.inner.lease).await {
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

    /// Runs `f` on the worker pool, catching a panic.
    async fn on_pool<F>(&self, f: F) -> Outcome
    where
        F: FnOnce() -> Result<Value, JobFailure> + Send + 'static,
    {
        let (tx, rx) = oneshot::channel();
        self.inner.pool.spawn(move || {
            let _ = tx.send(std::panic::catch_unwind(AssertUnwindSafe(f)));
        });
        match rx.await {
            Ok(Ok(Ok(v))) => Outcome::Done(v),
            Ok(Ok(Err(f))) => Outcome::Failure(f),
            Ok(Err(_panic)) => Outcome::Panicked,
            Err(_) => Outcome::Vanished,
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
        let started = Instant::now();
        tracing::info!(job = %job.id, kind = job.kind.as_str(), "job started");
        let split = self.inner.exec.split(
            job.kind,
            &job.request,
            self.inner.settings.chunk_cells.max(1),
        );
        let work = async {
            match split {
                Some(n) if n >= 2 => self.coordinate(&job, n, &ctx).await,
                _ => {
                    let (exec, kind, request, c) = (
                        self.inner.exec.clone(),
                        job.kind,
                        job.request.clone(),
                        ctx.clone(),
                    );
                    self.on_pool(move || exec.execute(kind, &request, &c)).await
                }
            }
        };
        tokio::pin!(work);
        let limit = self.inner.settings.job_time_limit + Duration::from_secs(5);
        let mut tick = tokio::time::interval(HEARTBEAT);
        let mut lost = false;
        let outcome = loop {
            tokio::select! {
                out = &mut work => break out,
                _ = tick.tick() => {
                    match self.inner.store.heartbeat(&job.id, &self.inner.lease, ctx.progress()).await {
                        Ok(b) => {
                            if b.stop {
                                ctx.cancel.store(true, Ordering::Relaxed);
                            }
                            if !b.held {
                                lost = true;
                            }
                        }
                        Err(e) => tracing::warn!(job = %job.id, error = %e, "heartbeat failed"),
                    }
                    if started.elapsed() > limit {
                        break Outcome::Failure(JobFailure::TimedOut);
                    }
                }
            }
        };
        let outcome = if lost { Outcome::Abandoned } else { outcome };
        let settled = self.settle(outcome);
        if let Some((status, result, error)) = settled {
            if status == JobStatus::Failed && error.as_ref().is_some_and(|e| e["status"] == 500) {
                tracing::error!(job = %job.id, "job panicked or lost its worker");
            }
            // at shutdown past the grace period the process exits before this; the
            // job stays 'running' in the store and is claimed again (at the next
            // start, or by another instance when its lease runs out)
            match self
                .inner
                .store
                .finish(
                    &job.id,
                    &self.inner.lease.owner,
                    status,
                    result.as_ref(),
                    error.as_ref(),
                )
                .await
            {
                Ok(true) => {}
                Ok(false) => tracing::warn!(job = %job.id, "the job was no longer ours to finish"),
                Err(e) => {
                    tracing::error!(job = %job.id, error = %e, "cannot record a finished job")
                }
            }
            tracing::info!(job = %job.id, status = status.as_str(), ms = started.elapsed().as_millis() as u64, "job finished");
        } else {
            tracing::warn!(job = %job.id, "job left for another claim (lease lost or stopping)");
        }
        self.inner
            .running
            .lock()
            .expect("running map")
            .remove(&job.id);
        self.inner.done.send_modify(|n| *n += 1);
        self.inner.wake.notify_one();
    }

    /// The stored status, result and problem for an outcome; `None`: leave the
    /// job as it is (another claim will finish it).
    fn settle(&self, outcome: Outcome) -> Option<(JobStatus, Option<Value>, Option<Value>)> {
        Some(match outcome {
            Outcome::Done(v) => (JobStatus::Succeeded, Some(v), None),
            Outcome::Failure(JobFailure::Cancelled) => (
                JobStatus::Cancelled,
                None,
                Some(problem(
                    "cancelled",
                    "Cancelled",
                    409,
                    "the job was cancelled while running",
                )),
            ),
            Outcome::Failure(JobFailure::TimedOut) => (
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
            Outcome::Failure(JobFailure::Failed { title, detail }) => (
                JobStatus::Failed,
                None,
                Some(problem("job-failed", &title, 422, &detail)),
            ),
            Outcome::Panicked => (
                JobStatus::Failed,
                None,
                Some(problem(
                    "internal",
                    "Internal error",
                    500,
                    "the computation failed unexpectedly; the error was logged",
                )),
            ),
            Outcome::Vanished => (
                JobStatus::Failed,
                None,
                Some(problem(
                    "internal",
                    "Internal error",
                    500,
                    "the worker stopped without a result",
                )),
            ),
            Outcome::Problem(p) => (JobStatus::Failed, None, Some(p)),
            Outcome::Abandoned => return None,
        })
    }

    /// Runs a split job: creates its chunks, computes them here while any other
    /// worker (of any instance) computes others, then assembles the result.
    async fn coordinate(&self, job: &JobRecord, count: u32, ctx: &Arc<JobContext>) -> Outcome {
        loop {
            match self.inner.store.ensure_chunks(&job.id, count).await {
                Ok(()) => break,
                Err(e) => {
                    tracing::error!(job = %job.id, error = %e, "cannot create the chunks");
                    if let Some(f) = ctx.interrupted() {
                        return Outcome::Failure(f);
                    }
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
        // idle workers here may help at once
        self.inner.wake.notify_waiters();
        loop {
            if let Some(f) = ctx.interrupted() {
                return Outcome::Failure(f);
            }
            if !self.inner.dispatching.load(Ordering::Relaxed) {
                return Outcome::Abandoned;
            }
            // where the chunks are (also those of other workers): failed, done, progress
            match self.inner.store.chunk_counts(&job.id).await {
                Ok(c) => {
                    if let Some(p) = c.failed {
                        return Outcome::Problem(p);
                    }
                    if c.total > 0 && c.done >= c.total {
                        break;
                    }
                    if c.total > 0 {
                        ctx.set_progress(0.99 * c.done as f64 / c.total as f64);
                    }
                }
                Err(e) => {
                    tracing::warn!(job = %job.id, error = %e, "cannot count the chunks");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                    continue;
                }
            }
            match self
                .inner
                .store
                .claim_chunk(&self.inner.lease, Some(&job.id))
                .await
            {
                Ok(Some(task)) => {
                    if let ChunkEnd::Failed(p) = self.run_chunk(task, Some(ctx)).await {
                        return Outcome::Problem(p);
                    }
                }
                // the rest are being computed elsewhere
                Ok(None) => tokio::time::sleep(Duration::from_millis(100)).await,
                Err(e) => {
                    tracing::warn!(job = %job.id, error = %e, "cannot claim a chunk");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
        let parts = match self.inner.store.chunk_results(&job.id).await {
            Ok(p) if p.len() == count as usize => p,
            Ok(p) => {
                return Outcome::Problem(problem(
                    "internal",
                    "Internal error",
                    500,
                    &format!("{} of {count} chunk results found", p.len()),
                ))
            }
            Err(e) => {
                tracing::error!(job = %job.id, error = %e, "cannot read the chunk results");
                return Outcome::Abandoned;
            }
        };
        let (exec, kind, request, c) = (
            self.inner.exec.clone(),
            job.kind,
            job.request.clone(),
            ctx.clone(),
        );
        self.on_pool(move || exec.assemble(kind, &request, parts, &c))
            .await
    }

    /// Computes one chunk under its lease. `parent`: the context of its job when
    /// this instance runs that job (its cancellation and time limit apply).
    async fn run_chunk(&self, task: ChunkTask, parent: Option<&Arc<JobContext>>) -> ChunkEnd {
        let cctx = Arc::new(JobContext::new(
            self.inner.settings.job_time_limit,
            self.inner.pool.clone(),
        ));
        let (exec, c) = (self.inner.exec.clone(), cctx.clone());
        let (kind, request, index, count) =
            (task.kind, task.request.clone(), task.index, task.count);
        let work = self.on_pool(move || exec.execute_chunk(kind, &request, index, count, &c));
        tokio::pin!(work);
        let mut tick = tokio::time::interval(HEARTBEAT);
        let mut stopped = false;
        let outcome = loop {
            tokio::select! {
                out = &mut work => break out,
                _ = tick.tick() => {
                    match self.inner.store.chunk_beat(&task.parent, task.index, &self.inner.lease).await {
                        Ok(b) if b.stop => stopped = true,
                        Ok(_) => {}
                        Err(e) => tracing::warn!(job = %task.parent, chunk = task.index, error = %e, "chunk heartbeat failed"),
                    }
                    if parent.is_some_and(|p| p.interrupted().is_some()) {
                        stopped = true;
                    }
                    if stopped {
                        cctx.cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
        };
        let owner = &self.inner.lease.owner;
        let (failed, value) = match outcome {
            Outcome::Done(v) => (false, v),
            _ if stopped => return ChunkEnd::Stopped,
            Outcome::Failure(JobFailure::Cancelled) | Outcome::Abandoned => {
                return ChunkEnd::Stopped
            }
            other => match self.settle(other) {
                Some((_, _, Some(p))) => (true, p),
                _ => return ChunkEnd::Stopped,
            },
        };
        match self
            .inner
            .store
            .finish_chunk(&task.parent, task.index, owner, failed, &value)
            .await
        {
            Ok(true) if failed => ChunkEnd::Failed(value),
            Ok(true) => ChunkEnd::Done,
            Ok(false) => ChunkEnd::Stopped,
            Err(e) => {
                tracing::error!(job = %task.parent, chunk = task.index, error = %e, "cannot record a chunk; it will be claimed again");
                ChunkEnd::Stopped
            }
        }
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
