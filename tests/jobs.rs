//! The worker pool on its own: panics, time limits, restart recovery.

use biandan::jobs::{
    Executor, JobContext, JobFailure, JobKind, JobStatus, JobStore, JobSystem, Settings,
    SqliteStore,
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

async fn system(dir: &std::path::Path, settings: Settings) -> JobSystem {
    let store = SqliteStore::open(dir).await.unwrap();
    JobSystem::start(Arc::new(store), Arc::new(TestExec), settings)
        .await
        .unwrap()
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
        let store = SqliteStore::open(&dir).await.unwrap();
        let rec = store
            .insert(
                "5d1e7c1e-0000-4000-8000-000000000001",
                JobKind::Simulation,
                &json!({"n": 7}),
            )
            .await
            .unwrap();
        assert_eq!(rec.status, JobStatus::Queued);
        let claimed = store.claim_next().await.unwrap().unwrap();
        assert_eq!(claimed.status, JobStatus::Running);
        // the process "dies" here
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
    let store = SqliteStore::open(&dir).await.unwrap();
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
    let c = store.claim_next().await.unwrap().unwrap();
    store
        .finish(&c.id, JobStatus::Succeeded, Some(&json!({})), None)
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
