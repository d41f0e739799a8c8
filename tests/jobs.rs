//! The worker pool and the store on their own: panics, time limits, restart
//! recovery, leases, chunks. Against SQLite, or PostgreSQL with
//! `BIANDAN_TEST_STORE=postgres`.

use biandan::jobs::{
    Executor, JobContext, JobFailure, JobKind, JobStatus, JobStore, JobSystem, Lease, PgStore,
    Settings, SqliteStore,
};
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Duration;

mod common;

/// Panics on `{"panic": true}`, sleeps in checkpointed slices on `{"sleep_ms": n}`,
/// echoes otherwise.
struct TestExec;
impl Executor for TestExec {
    fn execute(&self, _kind: JobKind, req: &Value, ctx: &JobContext) -> Result<Value, JobFailure> {
        if req["panic"] == true {
            panic!("poison");
        }
        if let Some(ms) = req["sleep_ms"].as_u64() {
            for i in 0..ms / 10 {
                ctx.checkpoint()?;
                ctx.set_progress(i as f64 * 10.0 / ms as f64);
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        Ok(json!({"echo": req}))
    }
}

/// The store under test, in `dir` (SQLite) or a database named after it.
async fn open_store(dir: &std::path::Path) -> Arc<dyn JobStore> {
    if common::store_is_postgres() {
        let url = common::pg_database(&dir.display().to_string());
        Arc::new(PgStore::connect(&url).await.unwrap())
    } else {
        Arc::new(SqliteStore::open(dir).await.unwrap())
    }
}

async fn system(dir: &std::path::Path, settings: Settings) -> JobSystem {
    JobSystem::start(open_store(dir).await, Arc::new(TestExec), settings)
        .await
        .unwrap()
}

fn lease(owner: &str, ms: u64) -> Lease {
    Lease {
        owner: owner.into(),
        duration: Duration::from_millis(ms),
    }
}

#[tokio::test]
async fn a_panicking_job_fails_alone_and_the_pool_keeps_working() {
    let dir = common::temp_dir("jobs");
    let sys = system(
        &dir,
        Settings {
            workers: 1,
            ..Settings::default()
        },
    )
    .await;
    let bad = sys
        .submit(JobKind::Simulation, &json!({"panic": true}))
        .await
        .unwrap();
    let good = sys
        .submit(JobKind::Simulation, &json!({"n": 1}))
        .await
        .unwrap();
    let bad = sys
        .wait(&bad.id, Duration::from_secs(10))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(bad.status, JobStatus::Failed);
    let err = bad.error.unwrap();
    assert_eq!(err["status"], 500);
    assert!(
        !err["detail"].as_str().unwrap().contains("poison"),
        "no internals in error bodies"
    );
    let good = sys
        .wait(&good.id, Duration::from_secs(10))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(good.status, JobStatus::Succeeded);
    assert_eq!(good.result.unwrap()["echo"]["n"], 1);
}

#[tokio::test]
async fn a_job_over_its_time_limit_fails_with_a_problem_saying_so() {
    let dir = common::temp_dir("jobs");
    let sys = system(
        &dir,
        Settings {
            workers: 1,
            job_time_limit: Duration::from_millis(200),
            ..Settings::default()
        },
    )
    .await;
    let j = sys
        .submit(JobKind::Simulation, &json!({"sleep_ms": 5000}))
        .await
        .unwrap();
    let j = sys
        .wait(&j.id, Duration::from_secs(10))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(j.status, JobStatus::Failed);
    assert!(j.error.unwrap()["detail"]
        .as_str()
        .unwrap()
        .contains("limit"));
}

#[tokio::test]
async fn progress_is_visible_while_a_job_runs() {
    let dir = common::temp_dir("jobs");
    let sys = system(
        &dir,
        Settings {
            workers: 1,
            ..Settings::default()
        },
    )
    .await;
    let j = sys
        .submit(JobKind::Simulation, &json!({"sleep_ms": 1500}))
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(700)).await;
    let r = sys.get(&j.id).await.unwrap().unwrap();
    assert_eq!(r.status, JobStatus::Running);
    assert!(r.progress > 0.1 && r.progress < 1.0, "{}", r.progress);
    let r = sys
        .wait(&j.id, Duration::from_secs(10))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(r.progress, 1.0);
}

#[tokio::test]
async fn jobs_left_running_by_a_crash_are_queued_again_at_start() {
    let dir = common::temp_dir("jobs");
    {
        let store = open_store(&dir).await;
        let rec = store
            .insert(
                "5d1e7c1e-0000-4000-8000-000000000001",
                JobKind::Simulation,
                &json!({"n": 7}),
            )
            .await
            .unwrap();
        assert_eq!(rec.status, JobStatus::Queued);
        let claimed = store
            .claim_next(&lease("crashed-instance", 60_000))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(claimed.status, JobStatus::Running);
        // the process "dies" here; it comes back under the same instance id, so
        // it takes the job back at once (not after the 60 s lease)
    }
    let sys = system(
        &dir,
        Settings {
            workers: 1,
            instance_id: "crashed-instance".into(),
            ..Settings::default()
        },
    )
    .await;
    let r = sys
        .wait(
            "5d1e7c1e-0000-4000-8000-000000000001",
            Duration::from_secs(10),
        )
        .await
        .unwrap()
        .unwrap();
    assert_eq!(r.status, JobStatus::Succeeded);
    assert_eq!(r.result.unwrap()["echo"]["n"], 7);
}

#[tokio::test]
async fn finished_jobs_are_pruned_but_queued_ones_never() {
    let dir = common::temp_dir("jobs");
    let store = open_store(&dir).await;
    store
        .insert(
            "5d1e7c1e-0000-4000-8000-000000000002",
            JobKind::Simulation,
            &json!({}),
        )
        .await
        .unwrap();
    store
        .insert(
            "5d1e7c1e-0000-4000-8000-000000000003",
            JobKind::Simulation,
            &json!({}),
        )
        .await
        .unwrap();
    let c = store
        .claim_next(&lease("a", 60_000))
        .await
        .unwrap()
        .unwrap();
    store
        .finish(&c.id, "a", JobStatus::Succeeded, Some(&json!({})), None)
        .await
        .unwrap();
    let n = store.prune("9999-01-01T00:00:00.000Z").await.unwrap();
    assert_eq!(n, 1);
    assert!(store
        .get("5d1e7c1e-0000-4000-8000-000000000003")
        .await
        .unwrap()
        .is_some());
}

#[tokio::test]
async fn a_running_job_whose_lease_ran_out_is_claimed_by_another_instance_and_the_first_cannot_finish_it(
) {
    let dir = common::temp_dir("jobs");
    let store = open_store(&dir).await;
    store
        .insert(
            "5d1e7c1e-0000-4000-8000-000000000010",
            JobKind::Simulation,
            &json!({}),
        )
        .await
        .unwrap();
    let a = lease("instance-a", 300);
    let b = lease("instance-b", 60_000);
    assert!(store.claim_next(&a).await.unwrap().is_some());
    // a's lease is live: b finds nothing
    assert!(store.claim_next(&b).await.unwrap().is_none());
    let beat = store
        .heartbeat("5d1e7c1e-0000-4000-8000-000000000010", &a, 0.5)
        .await
        .unwrap();
    assert!(beat.held && !beat.stop);
    tokio::time::sleep(Duration::from_millis(450)).await;
    // a missed its heartbeats: b takes the job
    let taken = store.claim_next(&b).await.unwrap().unwrap();
    assert_eq!(taken.id, "5d1e7c1e-0000-4000-8000-000000000010");
    let beat = store.heartbeat(&taken.id, &a, 0.9).await.unwrap();
    assert!(!beat.held, "a's heartbeat must learn that it lost the job");
    assert!(!store
        .finish(
            &taken.id,
            "instance-a",
            JobStatus::Succeeded,
            Some(&json!({"by": "a"})),
            None
        )
        .await
        .unwrap());
    assert!(store
        .finish(
            &taken.id,
            "instance-b",
            JobStatus::Succeeded,
            Some(&json!({"by": "b"})),
            None
        )
        .await
        .unwrap());
    let r = store.get(&taken.id).await.unwrap().unwrap();
    assert_eq!(r.result.unwrap()["by"], "b");
}

#[tokio::test]
async fn chunks_are_claimed_once_each_again_after_their_lease_and_stop_with_their_job() {
    let dir = common::temp_dir("jobs");
    let store = open_store(&dir).await;
    let id = "5d1e7c1e-0000-4000-8000-000000000011";
    store
        .insert(id, JobKind::Sweep, &json!({"k": 1}))
        .await
        .unwrap();
    let a = lease("instance-a", 300);
    let b = lease("instance-b", 60_000);
    // chunks of a job that is not running are not handed out
    store.ensure_chunks(id, 3).await.unwrap();
    assert!(store.claim_chunk(&b, None).await.unwrap().is_none());
    store.claim_next(&b).await.unwrap().unwrap();
    store.ensure_chunks(id, 3).await.unwrap(); // idempotent
    let c0 = store.claim_chunk(&a, None).await.unwrap().unwrap();
    let c1 = store.claim_chunk(&b, Some(id)).await.unwrap().unwrap();
    let c2 = store.claim_chunk(&b, None).await.unwrap().unwrap();
    assert_eq!((c0.index, c1.index, c2.index), (0, 1, 2));
    assert_eq!((c0.count, c0.kind), (3, JobKind::Sweep));
    assert_eq!(c0.request, json!({"k": 1}));
    assert!(store.claim_chunk(&b, None).await.unwrap().is_none());
    for i in [1, 2] {
        assert!(store
            .finish_chunk(id, i, "instance-b", false, &json!([i]))
            .await
            .unwrap());
    }
    tokio::time::sleep(Duration::from_millis(450)).await;
    // a died holding chunk 0: b takes it again; a's late answer is refused
    let again = store.claim_chunk(&b, None).await.unwrap().unwrap();
    assert_eq!(again.index, 0);
    assert!(!store.chunk_beat(id, 0, &a).await.unwrap().held);
    assert!(!store
        .finish_chunk(id, 0, "instance-a", false, &json!(["late"]))
        .await
        .unwrap());
    assert!(store
        .finish_chunk(id, 0, "instance-b", false, &json!([0]))
        .await
        .unwrap());
    let counts = store.chunk_counts(id).await.unwrap();
    assert_eq!((counts.total, counts.done, counts.failed), (3, 3, None));
    assert_eq!(
        store.chunk_results(id).await.unwrap(),
        vec![json!([0]), json!([1]), json!([2])]
    );
    assert_eq!(
        store.chunk_owners(id).await.unwrap(),
        vec![("instance-b".to_string(), 3)]
    );
    // a cancelled job's chunks tell their workers to stop
    let id2 = "5d1e7c1e-0000-4000-8000-000000000012";
    store.insert(id2, JobKind::Basin, &json!({})).await.unwrap();
    store.claim_next(&b).await.unwrap().unwrap();
    store.ensure_chunks(id2, 2).await.unwrap();
    let c = store.claim_chunk(&a, Some(id2)).await.unwrap().unwrap();
    assert!(!store.chunk_beat(id2, c.index, &a).await.unwrap().stop);
    assert!(store.request_cancel(id2).await.unwrap());
    assert!(store.chunk_beat(id2, c.index, &a).await.unwrap().stop);
    assert!(store.heartbeat(id2, &b, 0.1).await.unwrap().stop);
    assert!(store.claim_chunk(&a, None).await.unwrap().is_none());
}

#[tokio::test]
async fn a_store_made_by_the_first_release_is_upgraded_in_place() {
    if common::store_is_postgres() {
        return; // the PostgreSQL store had the lease columns from its first release
    }
    let dir = common::temp_dir("jobs");
    {
        use sqlx::ConnectOptions;
        let mut c = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(dir.join("biandan.db"))
            .create_if_missing(true)
            .connect()
            .await
            .unwrap();
        sqlx::raw_sql(
            "CREATE TABLE jobs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, \
             kind TEXT NOT NULL, status TEXT NOT NULL, progress REAL NOT NULL DEFAULT 0, \
             created_at TEXT NOT NULL, started_at TEXT, finished_at TEXT, request TEXT NOT NULL, \
             result TEXT, error TEXT, attempts INTEGER NOT NULL DEFAULT 0); \
             INSERT INTO jobs (id, kind, status, created_at, request) VALUES \
             ('5d1e7c1e-0000-4000-8000-000000000013', 'simulation', 'queued', '2026-01-01T00:00:00.000Z', '{\"n\": 3}');",
        )
        .execute(&mut c)
        .await
        .unwrap();
    }
    let sys = system(
        &dir,
        Settings {
            workers: 1,
            ..Settings::default()
        },
    )
    .await;
    let r = sys
        .wait(
            "5d1e7c1e-0000-4000-8000-000000000013",
            Duration::from_secs(10),
        )
        .await
        .unwrap()
        .unwrap();
    assert_eq!(r.status, JobStatus::Succeeded);
    assert_eq!(r.result.unwrap()["echo"]["n"], 3);
}
