//! Several instances on one PostgreSQL database: a 10 000-cell sweep is split
//! into chunks that both instances claim; one instance is killed (SIGKILL)
//! midway and the other finishes the sweep, with the result of a one-instance
//! run. Needs PostgreSQL: `BIANDAN_TEST_PG_URL`, or Debian's `postgresql`
//! package for a throwaway server (see `common::pg_admin_url`).

mod common;

use biandan::jobs::{JobStore, PgStore};
use common::{get, pg_database, post, spawn_app_in, temp_dir, wait_terminal, App};
use serde_json::Value;
use std::time::{Duration, Instant};

/// 100 × 100 points, 5 strides each: 10 000 cells, 40 chunks of 256.
const SWEEP: &str = r#"{"model": {"preset": "ch4-energetics"}, "parameter": "suspension_stiffness",
    "range": {"start": 1000, "stop": 15000, "count": 100},
    "second": {"parameter": "suspension_damping", "range": {"start": 1, "stop": 200, "count": 100}},
    "transient_strides": 4, "measure_strides": 1}"#;

/// Longest a sweep may take here (debug build, 2 cores shared by every server).
const SWEEP_LIMIT: Duration = Duration::from_secs(240);

/// Lease of the instances under test: short, so a killed instance's work is
/// taken back within seconds.
const LEASE_SECONDS: &str = "2";

fn instance(url: &str, id: &str) -> App {
    spawn_app_in(
        &temp_dir(id),
        &[
            "--database-url",
            url,
            "--instance-id",
            id,
            "--workers",
            "1",
            "--lease-seconds",
            LEASE_SECONDS,
        ],
    )
}

fn submit(app: &App) -> String {
    let r = post(app.addr, "/v1/sweeps", SWEEP);
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    r.json()["id"].as_str().unwrap().to_string()
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}

/// Chunks computed per instance id.
fn owners(url: &str, id: &str) -> Vec<(String, u64)> {
    runtime().block_on(async {
        let store = PgStore::connect(url).await.unwrap();
        store.chunk_owners(id).await.unwrap()
    })
}

/// The instance that holds the job itself (its coordinator).
fn job_owner(url: &str, id: &str) -> Option<String> {
    runtime().block_on(async {
        use sqlx::Connection;
        let mut c = sqlx::PgConnection::connect(url).await.unwrap();
        sqlx::query_scalar("SELECT owner FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_one(&mut c)
            .await
            .unwrap()
    })
}

/// The sweep on one instance of the embedded store, the reference.
fn one_instance_result() -> Value {
    let app = spawn_app_in(&temp_dir("single"), &["--workers", "2"]);
    let id = submit(&app);
    let j = wait_terminal(app.addr, &id, SWEEP_LIMIT);
    assert_eq!(j["status"], "succeeded", "{j}");
    j["result"].clone()
}

/// A fresh database key.
fn unique(name: &str) -> String {
    temp_dir(name).display().to_string()
}

#[test]
fn two_instances_share_a_big_sweep_and_one_killed_midway_loses_nothing() {
    let reference = one_instance_result();
    assert_eq!(reference["points"].as_array().unwrap().len(), 10_000);

    // both instances claim chunks of one sweep
    let url = pg_database(&unique("cluster-share"));
    let a = instance(&url, "instance-a");
    let b = instance(&url, "instance-b");
    let id = submit(&a);
    let j = wait_terminal(b.addr, &id, SWEEP_LIMIT);
    assert_eq!(j["status"], "succeeded", "{j}");
    let by = owners(&url, &id);
    let total: u64 = by.iter().map(|(_, n)| n).sum();
    assert_eq!(total, 40, "{by:?}");
    assert_eq!(
        by.len(),
        2,
        "both instances must have computed chunks: {by:?}"
    );
    assert!(by.iter().all(|(_, n)| *n >= 5), "{by:?}");
    assert_eq!(
        j["result"], reference,
        "two instances must give the one-instance result"
    );
    eprintln!("chunks per instance: {by:?}");
    drop((a, b));

    // kill -9 the instance that coordinates the sweep, midway
    let url = pg_database(&unique("cluster-kill"));
    let a = instance(&url, "instance-a");
    let b = instance(&url, "instance-b");
    let id = submit(&b);
    let t = Instant::now();
    loop {
        let j = get(a.addr, &format!("/v1/jobs/{id}")).json();
        let p = j["progress"].as_f64().unwrap_or(0.0);
        if p >= 0.3 {
            break;
        }
        assert!(t.elapsed() < SWEEP_LIMIT, "no progress: {j}");
        std::thread::sleep(Duration::from_millis(100));
    }
    let coordinator = job_owner(&url, &id).expect("a running job has an owner");
    let (victim, survivor) = if coordinator == "instance-a" {
        (a, b)
    } else {
        (b, a)
    };
    victim.signal("KILL");
    let j = wait_terminal(survivor.addr, &id, SWEEP_LIMIT);
    assert_eq!(j["status"], "succeeded", "{j}");
    assert_eq!(
        j["result"], reference,
        "a sweep that lost an instance midway must give the one-instance result"
    );
    let by = owners(&url, &id);
    assert_eq!(by.iter().map(|(_, n)| n).sum::<u64>(), 40, "{by:?}");
    assert_eq!(by.len(), 2, "{by:?}");
    eprintln!("killed {coordinator} (the coordinator) at 30 %; chunks per instance: {by:?}");
}

#[test]
fn a_split_sweep_running_on_one_instance_is_cancelled_through_the_other() {
    let url = pg_database(&unique("cluster-cancel"));
    let a = instance(&url, "instance-a");
    let b = instance(&url, "instance-b");
    let id = submit(&a);
    let t = Instant::now();
    while get(b.addr, &format!("/v1/jobs/{id}")).json()["status"] != "running" {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the sweep never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let t = Instant::now();
    let r = common::request(b.addr, "DELETE", &format!("/v1/jobs/{id}"), &[], None).unwrap();
    assert!(
        r.status < 300,
        "{} {}",
        r.status,
        String::from_utf8_lossy(&r.body)
    );
    let j = wait_terminal(b.addr, &id, Duration::from_secs(10));
    let took = t.elapsed();
    assert_eq!(j["status"], "cancelled", "{j}");
    // a heartbeat (0.5 s) carries the request to the owner, a chunk's next
    // heartbeat stops it: well under 2 s
    assert!(took < Duration::from_secs(2), "cancelled after {took:?}");
    let done: u64 = owners(&url, &id).iter().map(|(_, n)| n).sum();
    assert!(
        done < 40,
        "the cancelled sweep ran to the end ({done} chunks)"
    );
    eprintln!("cancelled through the other instance in {took:?}; {done} of 40 chunks had finished");
}
