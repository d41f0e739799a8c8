//! Every route and every error shape, through `tower::ServiceExt::oneshot`.

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use axum::Router;
use biandan::api::{self, AppState, HttpSettings};
use biandan::jobs::{JobStore, JobSystem, PgStore, Settings, SqliteStore};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Duration;
use tower::ServiceExt;

mod common;

async fn app_with(settings: Settings, http: HttpSettings) -> (Router, JobSystem) {
    let dir = common::temp_dir("api");
    let store: Arc<dyn JobStore> = if common::store_is_postgres() {
        let url = common::pg_database(&dir.display().to_string());
        Arc::new(PgStore::connect(&url).await.unwrap())
    } else {
        Arc::new(SqliteStore::open(&dir).await.unwrap())
    };
    let jobs = JobSystem::start(store, Arc::new(api::exec::CoreExecutor), settings)
        .await
        .unwrap();
    (api::app(AppState::new(jobs.clone()), &http), jobs)
}

async fn app() -> Router {
    app_with(
        Settings {
            workers: 2,
            ..Settings::default()
        },
        HttpSettings::default(),
    )
    .await
    .0
}

struct Out {
    status: StatusCode,
    headers: axum::http::HeaderMap,
    body: Vec<u8>,
}

impl Out {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|_| panic!("not JSON: {}", String::from_utf8_lossy(&self.body)))
    }
    fn is_problem(&self) -> bool {
        self.headers
            .get(header::CONTENT_TYPE)
            .map(|v| v == "application/problem+json")
            .unwrap_or(false)
    }
}

async fn call(app: &Router, req: Request<Body>) -> Out {
    let resp = app.clone().oneshot(req).await.unwrap();
    let status = resp.status();
    let headers = resp.headers().clone();
    let body = resp
        .into_body()
        .collect()
        .await
        .unwrap()
        .to_bytes()
        .to_vec();
    Out {
        status,
        headers,
        body,
    }
}

fn post_json(path: &str, body: &str) -> Request<Body> {
    Request::post(path)
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body.to_string()))
        .unwrap()
}

fn get(path: &str) -> Request<Body> {
    Request::get(path).body(Body::empty()).unwrap()
}

#[tokio::test]
async fn posting_a_simulation_answers_202_with_location_and_the_normalized_request() {
    let app = app().await;
    let out = call(&app, post_json("/v1/simulations", r#"{"strides": 5}"#)).await;
    assert_eq!(out.status, StatusCode::ACCEPTED);
    let job = out.json();
    let loc = out.headers.get(header::LOCATION).unwrap().to_str().unwrap();
    assert_eq!(loc, format!("/v1/jobs/{}", job["id"].as_str().unwrap()));
    assert_eq!(job["kind"], "simulation");
    assert!(["queued", "running", "succeeded"].contains(&job["status"].as_str().unwrap()));
    // defaults filled in
    assert_eq!(job["request"]["model"]["body_mass"], 78.8);
    assert_eq!(job["request"]["model"]["preset"], "kram-poles");
    assert_eq!(job["request"]["measure_strides"], 5);
    assert_eq!(job["request"]["initial"]["angle_deg"], 10.6);
    assert!(out.headers.get("x-request-id").is_some());
}

#[tokio::test]
async fn prefer_wait_answers_201_with_the_finished_job() {
    let app = app().await;
    let req = Request::post("/v1/simulations")
        .header(header::CONTENT_TYPE, "application/json")
        .header("prefer", "wait=30")
        .body(Body::from(
            r#"{"strides": 12, "measure_strides": 4, "sample_hz": 200}"#,
        ))
        .unwrap();
    let out = call(&app, req).await;
    assert_eq!(out.status, StatusCode::CREATED);
    let job = out.json();
    assert_eq!(job["status"], "succeeded");
    assert_eq!(job["progress"], 1.0);
    let r = &job["result"];
    assert_eq!(r["outcome"]["status"], "completed");
    assert_eq!(r["strides"].as_array().unwrap().len(), 12);
    let f = r["summary"]["peak_load_force"].as_f64().unwrap();
    assert!(f > 140.0 && f < 260.0, "{f}");
    let t = r["trajectory"]["t"].as_array().unwrap();
    assert!(t.len() > 100);
    assert_eq!(r["trajectory"]["phase"][0], "stance");

    // and GET /v1/jobs/{id} gives the same job
    let id = job["id"].as_str().unwrap();
    let again = call(&app, get(&format!("/v1/jobs/{id}"))).await;
    assert_eq!(again.status, StatusCode::OK);
    assert_eq!(again.json()["result"], job["result"]);
}

#[tokio::test]
async fn identical_requests_give_identical_results() {
    let app = app().await;
    let mk = || {
        Request::post("/v1/simulations")
            .header(header::CONTENT_TYPE, "application/json")
            .header("prefer", "wait=30")
            .body(Body::from(
                r#"{"strides": 8, "model": {"suspension_stiffness": 900}}"#,
            ))
            .unwrap()
    };
    let a = call(&app, mk()).await.json();
    let b = call(&app, mk()).await.json();
    assert_ne!(a["id"], b["id"]);
    assert_eq!(a["result"], b["result"]);
}

#[tokio::test]
async fn a_gait_that_falls_is_a_succeeded_job_whose_result_says_so() {
    let app = app().await;
    let req = Request::post("/v1/simulations")
        .header(header::CONTENT_TYPE, "application/json")
        .header("prefer", "wait=30")
        .body(Body::from(r#"{"strides": 50, "model": {"preset": "ch5-stability", "hip_torque": {"law": "constant", "torque": -400}}}"#))
        .unwrap();
    let job = call(&app, req).await.json();
    assert_eq!(job["status"], "succeeded");
    assert_eq!(job["result"]["outcome"]["status"], "fell");
    assert!(job["result"]["outcome"]["reason"].is_string());
    assert!(job["result"]["outcome"]["time"].as_f64().unwrap() > 0.0);
}

#[tokio::test]
async fn invalid_values_answer_422_naming_the_field_and_enqueue_nothing() {
    let app = app().await;
    let cases = [
        (r#"{"model": {"body_mass": -1}}"#, "model.body_mass"),
        (r#"{"model": {"body_mass": 0}}"#, "model.body_mass"),
        (r#"{"model": {"load_mass": -0.5}}"#, "model.load_mass"),
        (r#"{"model": {"leg_length": 0}}"#, "model.leg_length"),
        (
            r#"{"model": {"touchdown_angle_deg": 90}}"#,
            "model.touchdown_angle_deg",
        ),
        (
            r#"{"model": {"touchdown_angle_deg": 0}}"#,
            "model.touchdown_angle_deg",
        ),
        (
            r#"{"model": {"suspension_stiffness": -5}}"#,
            "model.suspension_stiffness",
        ),
        (r#"{"model": {"leg_damping": -5}}"#, "model.leg_damping"),
        (r#"{"model": {"gravity": 0}}"#, "model.gravity"),
        (
            r#"{"model": {"hip_torque": {"law": "velocity_feedback", "target_speed": 0}}}"#,
            "model.hip_torque.target_speed",
        ),
        (r#"{"initial": {"speed": -3}}"#, "initial.speed"),
        (r#"{"initial": {"angle_deg": 95}}"#, "initial.angle_deg"),
        (r#"{"strides": 0}"#, "strides"),
        (r#"{"strides": 20001}"#, "strides"),
        (r#"{"strides": 5, "measure_strides": 6}"#, "measure_strides"),
        (r#"{"sample_hz": 20000}"#, "sample_hz"),
        (r#"{"tolerance": 0.1}"#, "tolerance"),
        (r#"{"model": {"body_mass": "heavy"}}"#, "model.body_mass"),
        (r#"{"model": {"bodymass": 70}}"#, "model.bodymass"),
        (r#"{"model": {"preset": "nope"}}"#, "model.preset"),
        (r#"{"strides": -1}"#, "strides"),
    ];
    for (body, field) in cases {
        let out = call(&app, post_json("/v1/simulations", body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert!(out.is_problem(), "{body}");
        let p = out.json();
        assert_eq!(p["status"], 422);
        assert_eq!(p["errors"][0]["field"], field, "{body}: {p}");
    }
    let list = call(&app, get("/v1/jobs")).await.json();
    assert_eq!(
        list["jobs"].as_array().unwrap().len(),
        0,
        "nothing enqueued"
    );
}

#[tokio::test]
async fn malformed_bodies_answer_problem_json() {
    let app = app_with(
        Settings {
            workers: 1,
            ..Settings::default()
        },
        HttpSettings {
            body_limit: 4096,
            ..HttpSettings::default()
        },
    )
    .await
    .0;
    // syntax error → 400
    let out = call(&app, post_json("/v1/simulations", r#"{"strides": "#)).await;
    assert_eq!(out.status, StatusCode::BAD_REQUEST);
    assert!(out.is_problem());
    // nested deeper than serde_json's 128 levels → 400
    let deep = format!("{}{}", "[".repeat(200), "]".repeat(200));
    let out = call(&app, post_json("/v1/simulations", &deep)).await;
    assert_eq!(
        out.status,
        StatusCode::BAD_REQUEST,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    // not JSON → 415
    let req = Request::post("/v1/simulations")
        .header(header::CONTENT_TYPE, "text/plain")
        .body(Body::from("{}"))
        .unwrap();
    let out = call(&app, req).await;
    assert_eq!(out.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert!(out.is_problem());
    // over the limit → 413
    let big = format!(r#"{{"model": {{}}, "pad": "{}"}}"#, "x".repeat(10_000));
    let out = call(&app, post_json("/v1/simulations", &big)).await;
    assert_eq!(out.status, StatusCode::PAYLOAD_TOO_LARGE);
    assert!(out.is_problem());
}

#[tokio::test]
async fn unknown_routes_methods_and_jobs_answer_problem_json() {
    let app = app().await;
    let out = call(&app, get("/v2/nothing")).await;
    assert_eq!(out.status, StatusCode::NOT_FOUND);
    assert!(out.is_problem());
    let out = call(
        &app,
        Request::put("/v1/simulations").body(Body::empty()).unwrap(),
    )
    .await;
    assert_eq!(out.status, StatusCode::METHOD_NOT_ALLOWED);
    assert!(out.is_problem());
    let out = call(&app, get("/v1/jobs/0b6f0f5e-7d43-4a3c-9a8e-000000000000")).await;
    assert_eq!(out.status, StatusCode::NOT_FOUND);
    assert!(out.is_problem());
    let out = call(&app, get("/v1/jobs/not-a-uuid")).await;
    assert_eq!(out.status, StatusCode::NOT_FOUND);
    let out = call(
        &app,
        Request::delete("/v1/jobs/not-a-uuid")
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(out.status, StatusCode::NOT_FOUND);
    let out = call(&app, get("/v1/jobs?limit=0")).await;
    assert_eq!(out.status, StatusCode::BAD_REQUEST);
    assert!(out.is_problem());
    let out = call(&app, get("/v1/jobs?status=sleeping")).await;
    assert_eq!(out.status, StatusCode::BAD_REQUEST);
    let out = call(&app, get("/v1/jobs?cursor=abc")).await;
    assert_eq!(out.status, StatusCode::BAD_REQUEST);
}

#[tokio::test]
async fn jobs_list_newest_first_with_filters_and_cursor_pagination() {
    let app = app().await;
    let mut ids = vec![];
    for n in 1..=5 {
        let out = call(
            &app,
            post_json("/v1/simulations", &format!(r#"{{"strides": {n}}}"#)),
        )
        .await;
        ids.push(out.json()["id"].as_str().unwrap().to_string());
    }
    let p1 = call(&app, get("/v1/jobs?limit=2&kind=simulation"))
        .await
        .json();
    let got: Vec<&str> = p1["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(got, vec![ids[4].as_str(), ids[3].as_str()]);
    let cursor = p1["next_cursor"].as_str().unwrap();
    let p2 = call(&app, get(&format!("/v1/jobs?limit=2&cursor={cursor}")))
        .await
        .json();
    let got: Vec<&str> = p2["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(got, vec![ids[2].as_str(), ids[1].as_str()]);
    let p3 = call(
        &app,
        get(&format!(
            "/v1/jobs?limit=2&cursor={}",
            p2["next_cursor"].as_str().unwrap()
        )),
    )
    .await
    .json();
    assert_eq!(p3["jobs"].as_array().unwrap().len(), 1);
    assert!(p3["next_cursor"].is_null());
    let none = call(&app, get("/v1/jobs?kind=basin")).await.json();
    assert_eq!(none["jobs"].as_array().unwrap().len(), 0);
}

async fn wait_status(app: &Router, id: &str, want: &str) -> Value {
    for _ in 0..600 {
        let j = call(app, get(&format!("/v1/jobs/{id}"))).await.json();
        if j["status"] == want {
            return j;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    panic!("job {id} never became {want}");
}

#[tokio::test]
async fn cancelling_queued_running_repeated_and_finished_jobs() {
    let (app, _jobs) = app_with(
        Settings {
            workers: 1,
            ..Settings::default()
        },
        HttpSettings::default(),
    )
    .await;
    // a long job occupies the only worker; the next one waits in the queue
    let long = call(
        &app,
        post_json(
            "/v1/simulations",
            r#"{"strides": 20000, "tolerance": 1e-12}"#,
        ),
    )
    .await
    .json();
    let queued = call(&app, post_json("/v1/simulations", r#"{"strides": 3}"#))
        .await
        .json();
    let long_id = long["id"].as_str().unwrap();
    let q_id = queued["id"].as_str().unwrap();
    wait_status(&app, long_id, "running").await;

    let out = call(
        &app,
        Request::delete(format!("/v1/jobs/{q_id}"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(out.status, StatusCode::OK);
    assert_eq!(out.json()["status"], "cancelled");
    // idempotent
    let out = call(
        &app,
        Request::delete(format!("/v1/jobs/{q_id}"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(out.status, StatusCode::OK);
    assert_eq!(out.json()["status"], "cancelled");

    // running: cancelled within 1 s
    let t = std::time::Instant::now();
    let out = call(
        &app,
        Request::delete(format!("/v1/jobs/{long_id}"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(
        out.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    assert_eq!(out.json()["status"], "cancelled");
    assert!(
        t.elapsed() < Duration::from_secs(1),
        "took {:?}",
        t.elapsed()
    );
    assert_eq!(out.json()["error"]["status"], 409);

    // finished: 409
    let req = Request::post("/v1/simulations")
        .header(header::CONTENT_TYPE, "application/json")
        .header("prefer", "wait=30")
        .body(Body::from(r#"{"strides": 2}"#))
        .unwrap();
    let done = call(&app, req).await.json();
    assert_eq!(done["status"], "succeeded");
    let out = call(
        &app,
        Request::delete(format!("/v1/jobs/{}", done["id"].as_str().unwrap()))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(out.status, StatusCode::CONFLICT);
    assert!(out.is_problem());
}

#[tokio::test]
async fn a_full_queue_answers_503_with_retry_after() {
    let (app, _jobs) = app_with(
        Settings {
            workers: 1,
            queue_capacity: 2,
            ..Settings::default()
        },
        HttpSettings::default(),
    )
    .await;
    let long = call(
        &app,
        post_json(
            "/v1/simulations",
            r#"{"strides": 20000, "tolerance": 1e-12}"#,
        ),
    )
    .await
    .json();
    wait_status(&app, long["id"].as_str().unwrap(), "running").await;
    for _ in 0..2 {
        assert_eq!(
            call(&app, post_json("/v1/simulations", r#"{"strides": 2}"#))
                .await
                .status,
            StatusCode::ACCEPTED
        );
    }
    let out = call(&app, post_json("/v1/simulations", r#"{"strides": 2}"#)).await;
    assert_eq!(out.status, StatusCode::SERVICE_UNAVAILABLE);
    assert!(out.is_problem());
    let ra: u64 = out
        .headers
        .get(header::RETRY_AFTER)
        .unwrap()
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(ra >= 1);
    let ready = call(&app, get("/readyz")).await;
    assert_eq!(ready.status, StatusCode::SERVICE_UNAVAILABLE);
    let _ = call(
        &app,
        Request::delete(format!("/v1/jobs/{}", long["id"].as_str().unwrap()))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
}

#[tokio::test]
async fn reference_routes_health_spec_and_docs() {
    let app = app().await;
    let presets = call(&app, get("/v1/presets")).await;
    assert_eq!(presets.status, StatusCode::OK);
    let names: Vec<String> = presets
        .json()
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        ["kram-poles", "ch4-energetics", "ch4-rigid", "ch5-stability"]
    );
    assert_eq!(presets.json()[2]["model"]["suspension_stiffness"], 500000.0);
    assert_eq!(
        call(&app, get("/healthz")).await.json(),
        json!({"status": "ok"})
    );
    assert_eq!(call(&app, get("/readyz")).await.status, StatusCode::OK);
    let spec = call(&app, get("/openapi.json")).await;
    assert_eq!(spec.status, StatusCode::OK);
    assert_eq!(String::from_utf8(spec.body).unwrap(), api::openapi_json());
    let docs = call(&app, get("/docs/")).await;
    assert_eq!(docs.status, StatusCode::OK);
    assert!(String::from_utf8_lossy(&docs.body).contains("swagger"));
    let index = call(&app, get("/")).await;
    assert_eq!(index.status, StatusCode::OK);
}

#[tokio::test]
async fn responses_are_gzipped_when_asked() {
    let app = app().await;
    let req = Request::get("/openapi.json")
        .header(header::ACCEPT_ENCODING, "gzip")
        .body(Body::empty())
        .unwrap();
    let out = call(&app, req).await;
    assert_eq!(out.headers.get(header::CONTENT_ENCODING).unwrap(), "gzip");
}

#[tokio::test]
async fn cors_is_off_unless_an_origin_is_allowed() {
    let app = app().await;
    let req = Request::get("/healthz")
        .header(header::ORIGIN, "https://evil.example")
        .body(Body::empty())
        .unwrap();
    let out = call(&app, req).await;
    assert!(out
        .headers
        .get(header::ACCESS_CONTROL_ALLOW_ORIGIN)
        .is_none());
    let app2 = app_with(
        Settings {
            workers: 1,
            ..Settings::default()
        },
        HttpSettings {
            cors_origins: vec!["https://lab.example".into()],
            ..HttpSettings::default()
        },
    )
    .await
    .0;
    let req = Request::get("/healthz")
        .header(header::ORIGIN, "https://lab.example")
        .body(Body::empty())
        .unwrap();
    let out = call(&app2, req).await;
    assert_eq!(
        out.headers
            .get(header::ACCESS_CONTROL_ALLOW_ORIGIN)
            .unwrap(),
        "https://lab.example"
    );
    let req = Request::get("/healthz")
        .header(header::ORIGIN, "https://evil.example")
        .body(Body::empty())
        .unwrap();
    let out = call(&app2, req).await;
    assert!(out
        .headers
        .get(header::ACCESS_CONTROL_ALLOW_ORIGIN)
        .is_none());
}

fn waiting(path: &str, body: &str) -> Request<Body> {
    Request::post(path)
        .header(header::CONTENT_TYPE, "application/json")
        .header("prefer", "wait=60")
        .body(Body::from(body.to_string()))
        .unwrap()
}

#[tokio::test]
async fn fixed_point_jobs_return_the_gait_and_its_multipliers() {
    let app = app().await;
    let out = call(
        &app,
        waiting(
            "/v1/fixed-points",
            r#"{"model": {"suspension_damping": 100}}"#,
        ),
    )
    .await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let r = &out.json()["result"];
    assert_eq!(r["converged"], true);
    assert_eq!(r["period"], 1);
    assert_eq!(r["stable"], true);
    assert_eq!(r["stability"], "stable");
    assert!((r["fixed_point"]["speed"].as_f64().unwrap() - 3.063).abs() < 0.01);
    assert!((r["fixed_point"]["angle_deg"].as_f64().unwrap() - 15.51).abs() < 0.05);
    assert_eq!(r["eigenvalues"].as_array().unwrap().len(), 4);
    assert_eq!(r["jacobian"].as_array().unwrap().len(), 4);
    assert!(r["max_modulus"].as_f64().unwrap() < 1.0);
    assert!(r["summary"]["peak_load_force"].as_f64().unwrap() > 147.0);
    // single-mass model: a 2-D map, load fields null
    let out = call(&app, waiting("/v1/fixed-points", r#"{"model": {"load_mass": 0, "body_mass": 85, "preset": "ch4-energetics", "hip_torque": {"law": "constant", "torque": 250}}}"#)).await;
    let r = &out.json()["result"];
    assert_eq!(r["converged"], true);
    assert!(r["fixed_point"]["load_height"].is_null());
    assert_eq!(r["eigenvalues"].as_array().unwrap().len(), 2);
    // invalid
    let out = call(&app, post_json("/v1/fixed-points", r#"{"period": 17}"#)).await;
    assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(out.json()["errors"][0]["field"], "period");
}

#[tokio::test]
async fn continuation_jobs_return_branches_folds_and_gaps() {
    let app = app().await;
    let body = r#"{"model": {"preset": "ch4-energetics", "load_mass": 0, "body_mass": 85, "hip_torque": {"law": "constant", "torque": 260}},
                   "parameter": "hip_torque.torque", "range": {"start": 260, "stop": 170}, "step": 5}"#;
    let out = call(&app, waiting("/v1/continuations", body)).await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let r = &out.json()["result"];
    assert_eq!(r["parameter"], "hip_torque.torque");
    assert_eq!(r["period"], 1);
    let pts = r["branches"][0]["points"].as_array().unwrap();
    assert!(pts.len() > 5);
    assert!(pts
        .iter()
        .all(|p| p["fixed_point"]["speed"].as_f64().unwrap() > 0.0));
    assert!(!r["period_doublings"].as_array().unwrap().is_empty());
    assert!(r["gaps"]
        .as_array()
        .unwrap()
        .iter()
        .all(|g| g["reason"].as_str().unwrap().starts_with("fell:")));
    for (body, field) in [
        (
            r#"{"parameter": "nope", "range": {"start": 1, "stop": 2}, "step": 0.1}"#,
            "parameter",
        ),
        (
            r#"{"parameter": "hip_torque.torque", "range": {"start": 1, "stop": 2}, "step": 0.1}"#,
            "parameter",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 100, "stop": 100}, "step": 1}"#,
            "range.stop",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": -100, "stop": 100}, "step": 1}"#,
            "range.start",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 100, "stop": 20000}, "step": 1}"#,
            "step",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 100, "stop": 200}, "step": 0}"#,
            "step",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 100, "stop": 200}, "step": 10, "period": 0}"#,
            "period",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 100, "stop": 200}, "step": 10, "period": 17}"#,
            "period",
        ),
    ] {
        let out = call(&app, post_json("/v1/continuations", body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(out.json()["errors"][0]["field"], field, "{body}");
    }
}

#[tokio::test]
async fn a_period_two_continuation_follows_a_period_two_gait() {
    let app = app().await;
    let body = r#"{"model": {"preset": "ch4-energetics", "load_mass": 0, "body_mass": 85, "hip_torque": {"law": "constant", "torque": 197}},
                   "parameter": "hip_torque.torque", "range": {"start": 197, "stop": 194}, "step": 0.5, "period": 2}"#;
    let out = call(&app, waiting("/v1/continuations", body)).await;
    assert_eq!(out.status, StatusCode::CREATED);
    let job = out.json();
    assert_eq!(job["request"]["period"], 2);
    let r = &job["result"];
    assert_eq!(r["period"], 2);
    let pts = r["branches"][0]["points"].as_array().unwrap();
    assert!(pts.len() >= 3);
    assert!(pts.iter().all(|p| p["stable"] == true));
    // below ≈ 194.9 N·m the period-2 gait's lower apex grazes the touchdown height
    assert!(r["gaps"]
        .as_array()
        .unwrap()
        .iter()
        .all(|g| g["reason"] == "fell:apex_below_touchdown"));
}

#[tokio::test]
async fn continuations_follow_seeds_and_say_which_branch_came_from_which() {
    let app = app().await;
    let body = r#"{"model": {"preset": "ch5-stability", "suspension_damping": 25},
                   "parameter": "suspension_stiffness", "range": {"start": 8000, "stop": 10000}, "step": 200,
                   "seeds": [{"value": 9000, "initial": {"speed": 3.85, "angle_deg": 6.7, "load_height": 0.898, "load_velocity": -1.84}}]}"#;
    let out = call(&app, waiting("/v1/continuations", body)).await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let job = out.json();
    assert_eq!(job["request"]["seeds"][0]["value"], 9000.0);
    let branches = job["result"]["branches"].as_array().unwrap();
    // branches found from `initial` (if any) come first, then the seeds'
    let first_seeded = branches.iter().position(|b| b["seed"] == 0).unwrap();
    assert!(branches[..first_seeded].iter().all(|b| b["seed"].is_null()));
    let seeded: Vec<&Value> = branches.iter().filter(|b| b["seed"] == 0).collect();
    assert_eq!(seeded.len(), 2, "one toward each end");
    for b in seeded {
        let pts = b["points"].as_array().unwrap();
        assert!(pts.len() > 3);
        // the seeded gait is the unstable one (δ ≈ 7°), not the stable main gait (δ ≈ 13°)
        assert!(
            pts.iter()
                .all(|p| p["stable"] == false
                    && p["fixed_point"]["angle_deg"].as_f64().unwrap() < 9.0)
        );
    }
    for (seeds, field) in [
        (r#"[{"value": 12000, "initial": {}}]"#, "seeds[0].value"),
        (
            r#"[{"value": 9000, "initial": {"speed": -1}}]"#,
            "seeds[0].initial.speed",
        ),
    ] {
        let body = format!(
            r#"{{"parameter": "suspension_stiffness", "range": {{"start": 8000, "stop": 10000}}, "step": 200, "seeds": {seeds}}}"#
        );
        let out = call(&app, post_json("/v1/continuations", &body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(out.json()["errors"][0]["field"], field, "{body}");
    }
}

#[tokio::test]
async fn pole_designs_give_the_region_the_verdict_and_a_plot() {
    let app = app().await;
    let body = r#"{"load_mass": 15, "carrier_height": 1.6, "species": "kao_zhu",
                   "pole": {"outer_diameter_mm": 32, "length": 3.2}}"#;
    let out = call(&app, waiting("/v1/pole-designs", body)).await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let r = &out.json()["result"];
    assert_eq!(r["k_max_source"], "model");
    assert!((r["k_max"].as_f64().unwrap() / 1775.0 - 1.0).abs() < 0.02);
    assert!((r["k_min"].as_f64().unwrap() - 183.9375).abs() < 1e-6);
    assert_eq!(r["feasible"], true);
    let fd = r["feasible_diameter_mm"].as_array().unwrap();
    assert_eq!(fd[0], 30.0);
    assert!((fd[1].as_f64().unwrap() - 39.0).abs() < 0.01);
    let rows = r["region"].as_array().unwrap();
    assert_eq!(rows.len(), 33, "30–46 mm every 0.5 mm");
    assert_eq!(rows[0]["limited_by"]["length_max"], "safety_factor");
    let pole = &r["pole"];
    assert_eq!(pole["verdict"], "good");
    let peak = pole["peak_load_force"].as_f64().unwrap();
    let rigid = pole["rigid_peak_load_force"].as_f64().unwrap();
    assert!(
        peak > 147.0 && peak < 225.0 && rigid > 1.5 * peak,
        "{peak} vs {rigid}"
    );
    let svg = r["region_svg"].as_str().unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("outer diameter D (mm)")
            && svg.contains("pole length L (m)")
    );
    assert!(
        !svg.contains("http://") || svg.matches("http://").count() == 1,
        "only the SVG namespace"
    );
    assert!(r["advice"].as_array().unwrap().len() >= 2);

    // given k_max, two poles, measured sag
    let body = r#"{"k_max": 1500, "poles": 2, "pole": {"outer_diameter_mm": 30, "length": 4, "measured_sag": 0.6}}"#;
    let r = call(&app, waiting("/v1/pole-designs", body)).await.json()["result"].clone();
    assert_eq!(r["k_max_source"], "given");
    assert!((r["pole"]["static_sag"].as_f64().unwrap() - 0.6).abs() < 1e-9);
}

#[tokio::test]
async fn non_physical_poles_answer_422_naming_the_field() {
    let app = app().await;
    for (body, field) in [
        (
            r#"{"pole": {"outer_diameter_mm": 30, "wall_thickness_mm": 16, "length": 3}}"#,
            "pole.wall_thickness_mm",
        ),
        (
            r#"{"pole": {"outer_diameter_mm": -30, "length": 3}}"#,
            "pole.outer_diameter_mm",
        ),
        (
            r#"{"pole": {"outer_diameter_mm": 30, "length": 0}}"#,
            "pole.length",
        ),
        (
            r#"{"material": {"elastic_modulus": 0}}"#,
            "material.elastic_modulus",
        ),
        (
            r#"{"material": {"elastic_modulus_range": [3e10, 1e10]}}"#,
            "material.elastic_modulus_range",
        ),
        (r#"{"load_mass": 0}"#, "load_mass"),
        (r#"{"carrier_height": 9}"#, "carrier_height"),
        (r#"{"species": "oak"}"#, "species"),
        (r#"{"species": "custom"}"#, "material.elastic_modulus"),
        (r#"{"poles": 3}"#, "poles"),
        (r#"{"k_max": -5}"#, "k_max"),
        (r#"{"diameter_range_mm": [40, 30]}"#, "diameter_range_mm"),
    ] {
        let out = call(&app, post_json("/v1/pole-designs", body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        let fields: Vec<String> = out.json()["errors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["field"].as_str().unwrap().to_string())
            .collect();
        assert!(fields.contains(&field.to_string()), "{body}: {fields:?}");
    }
}

#[tokio::test]
async fn species_lists_both_bamboos_in_both_scripts() {
    let app = app().await;
    let s = call(&app, get("/v1/species")).await.json();
    let ids: Vec<&str> = s
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["kao_zhu", "mao_zhu", "pvc"]);
    assert_eq!(s[1]["name_zh"], "毛竹");
    assert_eq!(s[0]["elastic_modulus_range"][0], 20.6e9);
    assert_eq!(s[2]["elastic_modulus_range"][0], 2.9e9);
}

/// The body of a `GET` that must answer 200, as text.
async fn ok_text(app: &Router, path: &str) -> String {
    let out = call(app, get(path)).await;
    assert_eq!(out.status, StatusCode::OK, "{path}");
    String::from_utf8(out.body).unwrap()
}

fn assert_svg(svg: &str, labels: &[&str]) {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("SVG is not XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    for l in labels {
        assert!(svg.contains(l), "axis label {l:?} missing");
    }
    assert!(
        !svg.contains("<script") && !svg.contains("@import") && !svg.contains("href="),
        "no scripts or external references"
    );
}

#[tokio::test]
async fn sweeps_return_points_in_grid_order_with_csv_and_svg() {
    let app = app().await;
    let body = r#"{"model": {"preset": "ch4-energetics"}, "parameter": "suspension_stiffness",
                   "range": {"start": 0, "stop": 15000, "count": 31}, "transient_strides": 40, "measure_strides": 5}"#;
    let out = call(&app, waiting("/v1/sweeps", body)).await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let job = out.json();
    let r = &job["result"];
    assert_eq!(r["shape"], json!([31]));
    let pts = r["points"].as_array().unwrap();
    assert_eq!(pts.len(), 31);
    assert_eq!(pts[2]["values"]["suspension_stiffness"], 1000.0);
    assert_eq!(pts[2]["outcome"]["status"], "completed");
    let id = job["id"].as_str().unwrap();

    // CSV: one header, one row per point, numbers parse back to the JSON's
    let csv = call(&app, get(&format!("/v1/jobs/{id}/result.csv"))).await;
    assert_eq!(csv.status, StatusCode::OK);
    assert!(csv
        .headers
        .get(header::CONTENT_TYPE)
        .unwrap()
        .to_str()
        .unwrap()
        .starts_with("text/csv"));
    let text = String::from_utf8(csv.body).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 32);
    let head: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(head[0], "suspension_stiffness (N/m)");
    let ipeak = head
        .iter()
        .position(|h| *h == "peak_load_force (N)")
        .unwrap();
    for (i, line) in lines[1..].iter().enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), head.len());
        let v: f64 = cells[ipeak].parse().unwrap();
        assert_eq!(v, pts[i]["summary"]["peak_load_force"].as_f64().unwrap());
    }
    // Accept: text/csv on the job itself
    let req = Request::get(format!("/v1/jobs/{id}"))
        .header(header::ACCEPT, "text/csv")
        .body(Body::empty())
        .unwrap();
    let same = call(&app, req).await;
    assert_eq!(String::from_utf8(same.body).unwrap(), text);

    // SVG
    let svg = call(&app, get(&format!("/v1/jobs/{id}/plot.svg?y=avg_speed"))).await;
    assert_eq!(svg.status, StatusCode::OK);
    assert_eq!(
        svg.headers.get(header::CONTENT_TYPE).unwrap(),
        "image/svg+xml"
    );
    assert_svg(
        &String::from_utf8(svg.body).unwrap(),
        &["suspension_stiffness (N/m)", "avg_speed (m/s)"],
    );
    let bad = call(&app, get(&format!("/v1/jobs/{id}/plot.svg?y=nonsense"))).await;
    assert_eq!(bad.status, StatusCode::BAD_REQUEST);

    // 2-D: a heat map
    let body = r#"{"parameter": "suspension_stiffness", "values": [300, 900, 1500],
                   "second": {"parameter": "suspension_damping", "range": {"start": 1, "stop": 100, "count": 3}},
                   "transient_strides": 10, "measure_strides": 3}"#;
    let job = call(&app, waiting("/v1/sweeps", body)).await.json();
    assert_eq!(job["result"]["shape"], json!([3, 3]));
    let id = job["id"].as_str().unwrap();
    let svg = call(&app, get(&format!("/v1/jobs/{id}/plot.svg"))).await;
    assert_svg(
        &String::from_utf8(svg.body).unwrap(),
        &[
            "suspension_stiffness (N/m)",
            "suspension_damping (N·s/m)",
            "peak_load_force (N)",
        ],
    );
}

#[tokio::test]
async fn continuation_csv_and_plot_carry_every_multiplier() {
    let app = app().await;
    // §5.4.1's lumped runner: a 2-D map, one positive and one negative multiplier
    let body = r#"{"model": {"preset": "ch4-energetics", "load_mass": 0, "body_mass": 85, "hip_torque": {"law": "constant", "torque": 270}},
                   "parameter": "hip_torque.torque", "range": {"start": 270, "stop": 230}, "step": 5}"#;
    let job = call(&app, waiting("/v1/continuations", body)).await.json();
    let id = job["id"].as_str().unwrap();
    let pts = job["result"]["branches"][0]["points"].as_array().unwrap();
    let csv = String::from_utf8(
        call(&app, get(&format!("/v1/jobs/{id}/result.csv")))
            .await
            .body,
    )
    .unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), pts.len() + 1);
    let head: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(&head[..2], ["branch", "hip_torque.torque (N·m)"]);
    assert_eq!(
        &head[head.len() - 6..],
        [
            "eigenvalue_1_re",
            "eigenvalue_1_im",
            "eigenvalue_1_modulus",
            "eigenvalue_2_re",
            "eigenvalue_2_im",
            "eigenvalue_2_modulus"
        ]
    );
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    for (line, p) in lines[1..].iter().zip(pts) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), head.len(), "{line}");
        for k in 0..2 {
            let e = &p["eigenvalues"][k];
            for part in ["re", "im", "modulus"] {
                let v: f64 = cells[col(&format!("eigenvalue_{}_{part}", k + 1))]
                    .parse()
                    .unwrap();
                assert_eq!(v, e[part].as_f64().unwrap());
            }
        }
    }
    let svg = ok_text(&app, &format!("/v1/jobs/{id}/plot.svg?y=multipliers")).await;
    assert_svg(
        &svg,
        &[
            "hip_torque.torque (N·m)",
            "|λ| (1)",
            "branch 0 · |λ1|",
            "branch 0 · |λ2|",
        ],
    );
    assert!(!svg.contains("|λ3|"));
    // a sweep keeps no multipliers per point
    let sweep = call(
        &app,
        waiting(
            "/v1/sweeps",
            r#"{"parameter": "suspension_stiffness", "values": [300, 900], "transient_strides": 5, "measure_strides": 2}"#,
        ),
    )
    .await
    .json();
    let sid = sweep["id"].as_str().unwrap();
    let out = call(&app, get(&format!("/v1/jobs/{sid}/plot.svg?y=multipliers"))).await;
    assert_eq!(out.status, StatusCode::CONFLICT);
}

#[tokio::test]
async fn a_simulation_that_becomes_non_finite_keeps_a_trajectory_of_numbers() {
    // found by schema fuzzing: a start so extreme that the feedback torque is
    // infinite at t = 0 — the run fails at once, and its sample there is left out
    let app = app().await;
    let body = r#"{"initial": {"speed": 8.015200756692295e+307}, "strides": 4, "sample_hz": 851.3,
                   "model": {"body_mass": 4.887173042567736e+306, "leg_stiffness": 1.1, "leg_length": 7.11696659404824e+307,
                             "load_mass": 7.834116002862303e-286, "suspension_damping": 2.276167240882765e-256}}"#;
    let job = call(&app, waiting("/v1/simulations", body)).await.json();
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["result"]["outcome"]["reason"], "non_finite_state");
    let t = &job["result"]["trajectory"];
    for k in [
        "t",
        "x",
        "y",
        "vx",
        "vy",
        "load_y",
        "load_vy",
        "load_force",
        "hip_torque",
    ] {
        assert!(
            t[k].as_array().unwrap().iter().all(|v| v.is_f64()),
            "{k}: {}",
            t[k]
        );
    }
    let id = job["id"].as_str().unwrap();
    ok_text(&app, &format!("/v1/jobs/{id}/result.csv")).await;
    ok_text(&app, &format!("/v1/jobs/{id}/plot.svg")).await;
}

#[tokio::test]
async fn simulation_csv_and_plot_cover_the_trajectory() {
    let app = app().await;
    let job = call(
        &app,
        waiting("/v1/simulations", r#"{"strides": 4, "sample_hz": 100}"#),
    )
    .await
    .json();
    let id = job["id"].as_str().unwrap();
    let n = job["result"]["trajectory"]["t"].as_array().unwrap().len();
    let csv = String::from_utf8(
        call(&app, get(&format!("/v1/jobs/{id}/result.csv")))
            .await
            .body,
    )
    .unwrap();
    assert_eq!(csv.lines().count(), n + 1);
    assert!(csv.starts_with("t (s),x (m),y (m)"));
    let svg = String::from_utf8(
        call(&app, get(&format!("/v1/jobs/{id}/plot.svg")))
            .await
            .body,
    )
    .unwrap();
    assert_svg(&svg, &["t (s)", "height (m)", "force (N)"]);
    // downloads of an unfinished or unknown job
    let out = call(
        &app,
        get("/v1/jobs/0b6f0f5e-7d43-4a3c-9a8e-000000000000/result.csv"),
    )
    .await;
    assert_eq!(out.status, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn sweep_requests_are_validated() {
    let app = app().await;
    for (body, field) in [
        (r#"{"parameter": "nope", "values": [1]}"#, "parameter"),
        (r#"{"parameter": "suspension_stiffness"}"#, "values"),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 0, "stop": 1, "count": 0}}"#,
            "range.count",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 0, "stop": 1, "count": 20000}}"#,
            "range.count",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "values": [1], "second": {"parameter": "suspension_stiffness", "values": [1]}}"#,
            "second.parameter",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "range": {"start": 0, "stop": 1, "count": 1000}, "second": {"parameter": "load_mass", "range": {"start": 1, "stop": 2, "count": 1000}}}"#,
            "second",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "values": [1], "measure_strides": 0}"#,
            "measure_strides",
        ),
        (
            r#"{"parameter": "suspension_stiffness", "values": [1], "transient_strides": 5000}"#,
            "transient_strides",
        ),
    ] {
        let out = call(&app, post_json("/v1/sweeps", body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(out.json()["errors"][0]["field"], field, "{body}");
    }
}

/// The cells of a basin result's grid (`labels`, `arrived`) in grid order.
fn grid_cells<T>(grid: &Value, cell: impl Fn(&Value) -> T) -> Vec<T> {
    grid.as_array()
        .unwrap()
        .iter()
        .flat_map(|row| row.as_array().unwrap().iter().map(&cell))
        .collect()
}

#[tokio::test]
async fn basin_jobs_label_the_grid() {
    let app = app().await;
    let body = r#"{"model": {"suspension_damping": 100}, "x": {"field": "speed", "range": {"start": 2, "stop": 4}},
                   "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [6, 5], "strides": 150}"#;
    let out = call(&app, waiting("/v1/basins", body)).await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let job = out.json();
    let r = &job["result"];
    assert_eq!(r["labels"].as_array().unwrap().len(), 5);
    assert_eq!(r["labels"][0].as_array().unwrap().len(), 6);
    assert_eq!(r["x"].as_array().unwrap().len(), 6);
    assert!(!r["attractors"].as_array().unwrap().is_empty());
    assert_eq!(r["periods"], json!([1]));
    // CSV: one row per cell, grid order, with the label and its attractor's period
    let id = job["id"].as_str().unwrap();
    let csv = ok_text(&app, &format!("/v1/jobs/{id}/result.csv")).await;
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "speed (m/s),angle_deg (deg),label,period,arrived");
    assert_eq!(lines.len(), 1 + 30);
    for (k, line) in lines[1..].iter().enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let (ix, iy) = (k % 6, k / 6);
        assert_eq!(
            cells[0].parse::<f64>().unwrap(),
            r["x"][ix].as_f64().unwrap()
        );
        assert_eq!(
            cells[1].parse::<f64>().unwrap(),
            r["y"][iy].as_f64().unwrap()
        );
        let label = r["labels"][iy][ix].as_i64().unwrap();
        assert_eq!(cells[2].parse::<i64>().unwrap(), label);
        assert_eq!(cells[3], if label >= 0 { "1" } else { "" }, "{line}");
        let arrived = r["arrived"][iy][ix].as_bool().unwrap();
        assert_eq!(cells[4], if arrived { "1" } else { "0" }, "{line}");
        // B = 100 (multipliers ≤ 0.38): every labelled cell arrives in 150 strides
        assert_eq!(arrived, label >= 0, "{line}");
    }
    // the map: a legend entry for the attractor and for the cells that fell
    let svg = ok_text(&app, &format!("/v1/jobs/{id}/plot.svg")).await;
    assert_svg(
        &svg,
        &[
            "speed (m/s)",
            "angle_deg (deg)",
            "attractor 0, period 1",
            "3.0",
        ],
    );
    let labels: Vec<i64> = grid_cells(&r["labels"], |v| v.as_i64().unwrap());
    assert_eq!(svg.contains(">fell<"), labels.contains(&-1));
    assert_eq!(svg.contains(">undecided<"), labels.contains(&-2));
    assert!(!svg.contains("on its way"), "every labelled cell arrived");
    // the default model (Kram's runner, multipliers of modulus 0.98): no cell
    // settles within the default 60 strides, yet its gait is found and the cells
    // on their way to it are labelled (the README's example)
    let body = r#"{"x": {"field": "speed", "range": {"start": 2, "stop": 4}},
                   "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [4, 3]}"#;
    let job = call(&app, waiting("/v1/basins", body)).await.json();
    let r = &job["result"];
    assert_eq!(r["periods"], json!([1]), "{r}");
    assert!((r["attractors"][0]["speed"].as_f64().unwrap() - 3.069).abs() < 0.01);
    let labels: Vec<i64> = grid_cells(&r["labels"], |v| v.as_i64().unwrap());
    assert!(labels.iter().all(|l| *l == 0 || *l == -1), "{labels:?}");
    assert!(labels.contains(&0));
    // … by its capture region: none has arrived yet
    let arrived = grid_cells(&r["arrived"], |v| v.as_bool().unwrap());
    assert!(arrived.iter().all(|a| !a), "{arrived:?}");
    // the map draws them paler, as on their way
    let id = job["id"].as_str().unwrap();
    let svg = ok_text(&app, &format!("/v1/jobs/{id}/plot.svg")).await;
    assert_svg(&svg, &["on its way to 0", "3.069 m/s"]);
    assert!(!svg.contains("attractor 0, period 1"), "no cell arrived");
    // a range across most of the doubles (found by schema fuzzing): every grid
    // value stays a number, so the result and its downloads stay well-formed
    let body = r#"{"x": {"field": "speed", "range": {"start": 2, "stop": 4}},
                   "y": {"field": "load_velocity", "range": {"start": 1.7778050728290488e56, "stop": 1.7976931348623157e308}},
                   "resolution": [3, 4], "strides": 2}"#;
    let job = call(&app, waiting("/v1/basins", body)).await.json();
    let ys = job["result"]["y"].as_array().unwrap();
    assert_eq!(ys.len(), 4);
    assert!(
        ys.iter().all(|v| v.as_f64().is_some_and(f64::is_finite)),
        "{ys:?}"
    );
    let id = job["id"].as_str().unwrap();
    assert_eq!(
        ok_text(&app, &format!("/v1/jobs/{id}/result.csv"))
            .await
            .lines()
            .count(),
        13
    );
    ok_text(&app, &format!("/v1/jobs/{id}/plot.svg")).await;
    for (body, field) in [
        (
            r#"{"x": {"field": "height", "range": {"start": 2, "stop": 4}}, "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [6, 5]}"#,
            "x.field",
        ),
        (
            r#"{"x": {"field": "speed", "range": {"start": 4, "stop": 2}}, "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [6, 5]}"#,
            "x.range",
        ),
        (
            r#"{"x": {"field": "speed", "range": {"start": 2, "stop": 4}}, "y": {"field": "speed", "range": {"start": 5, "stop": 25}}, "resolution": [6, 5]}"#,
            "y.field",
        ),
        (
            r#"{"x": {"field": "speed", "range": {"start": 2, "stop": 4}}, "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [1000, 5]}"#,
            "resolution[0]",
        ),
        (
            r#"{"x": {"field": "speed", "range": {"start": 2, "stop": 4}}, "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [6, 5], "strides": 0}"#,
            "strides",
        ),
    ] {
        let out = call(&app, post_json("/v1/basins", body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(out.json()["errors"][0]["field"], field, "{body}");
    }
}

#[tokio::test]
async fn every_figure_request_in_the_catalogue_is_accepted() {
    let (app, _jobs) = app_with(
        Settings {
            workers: 1,
            queue_capacity: 100,
            ..Settings::default()
        },
        HttpSettings::default(),
    )
    .await;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/figures");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "json") {
            let spec: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            let out = call(
                &app,
                post_json(spec["route"].as_str().unwrap(), &spec["body"].to_string()),
            )
            .await;
            assert_eq!(
                out.status,
                StatusCode::ACCEPTED,
                "{}: {}",
                p.display(),
                String::from_utf8_lossy(&out.body)
            );
            let id = out.json()["id"].as_str().unwrap().to_string();
            let _ = call(
                &app,
                Request::delete(format!("/v1/jobs/{id}"))
                    .body(Body::empty())
                    .unwrap(),
            )
            .await;
            n += 1;
        }
    }
    assert!(n >= 20, "{n} figure requests");
}

#[tokio::test]
async fn a_trajectory_can_cover_only_the_measured_strides() {
    let app = app().await;
    let all = call(
        &app,
        waiting(
            "/v1/simulations",
            r#"{"strides": 10, "measure_strides": 2, "sample_hz": 200}"#,
        ),
    )
    .await
    .json();
    let some = call(
        &app,
        waiting(
            "/v1/simulations",
            r#"{"strides": 10, "measure_strides": 2, "sample_hz": 200, "trajectory": "measured"}"#,
        ),
    )
    .await
    .json();
    let t_all = all["result"]["trajectory"]["t"].as_array().unwrap();
    let t_some = some["result"]["trajectory"]["t"].as_array().unwrap();
    let start = some["result"]["strides"][8]["t_touchdown"]
        .as_f64()
        .unwrap();
    assert!(t_some.len() < t_all.len() / 3);
    assert!(t_some[0].as_f64().unwrap() >= start);
    // the same samples, and the same solution
    let first = t_some[0].as_f64().unwrap();
    let i = t_all
        .iter()
        .position(|t| t.as_f64().unwrap() == first)
        .unwrap();
    assert_eq!(
        all["result"]["trajectory"]["y"][i],
        some["result"]["trajectory"]["y"][0]
    );
    assert_eq!(all["result"]["strides"], some["result"]["strides"]);
}

#[tokio::test]
async fn static_paths_with_dot_segments_answer_404() {
    let app = app().await;
    for p in [
        "/../Cargo.toml",
        "/%2e%2e%2fCargo.toml",
        "/..%5cCargo.toml",
        "/static/../Cargo.toml",
        "/%2e%2e/%2e%2e/etc/passwd",
    ] {
        let out = call(&app, get(p)).await;
        assert_eq!(out.status, StatusCode::NOT_FOUND, "{p}");
        assert!(out.is_problem(), "{p}");
    }
}

fn assert_all_finite(v: &Value, path: &str, allow_null: &[&str]) {
    match v {
        Value::Number(n) => assert!(n.as_f64().is_some_and(f64::is_finite), "{path}"),
        Value::Null => assert!(
            allow_null.iter().any(|a| path.ends_with(a)),
            "null at {path}: a non-finite number?"
        ),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| assert_all_finite(x, &format!("{path}[{i}]"), allow_null)),
        Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| assert_all_finite(x, &format!("{path}.{k}"), allow_null)),
        _ => {}
    }
}

/// serde_json writes NaN and ±∞ as `null`: a result's nulls must all be fields
/// that are legitimately absent.
#[tokio::test]
async fn no_result_of_any_job_kind_contains_a_non_finite_number() {
    let app = app().await;
    let legit = [
        ".reason",
        ".detail",
        ".trajectory",
        ".fixed_point",
        ".max_modulus",
        ".summary",
        ".load_height",
        ".load_velocity",
        ".tie_distance",
        ".pole",
        ".feasible_diameter_mm",
        ".peak_load_force",
        ".rigid_peak_load_force",
        ".residual",
    ];
    let jobs = [
        (
            "/v1/simulations",
            r#"{"strides": 30, "sample_hz": 100, "model": {"suspension_stiffness": 0}}"#,
        ),
        (
            "/v1/simulations",
            r#"{"strides": 30, "model": {"load_mass": 0, "body_mass": 85, "preset": "ch4-energetics"}}"#,
        ),
        (
            "/v1/simulations",
            r#"{"strides": 30, "model": {"preset": "ch5-stability", "hip_torque": {"law": "constant", "torque": -400}}}"#,
        ),
        (
            "/v1/fixed-points",
            r#"{"model": {"suspension_stiffness": 5000}}"#,
        ),
        (
            "/v1/fixed-points",
            r#"{"model": {"preset": "ch5-stability", "hip_torque": {"law": "constant", "torque": -400}}}"#,
        ),
        (
            "/v1/continuations",
            r#"{"parameter": "suspension_stiffness", "range": {"start": 3500, "stop": 5000}, "step": 100}"#,
        ),
        (
            "/v1/sweeps",
            r#"{"parameter": "hip_torque.gain", "values": [-3000, 0, 1100, 5000], "mode": "orbit"}"#,
        ),
        (
            "/v1/basins",
            r#"{"x": {"field": "speed", "range": {"start": 0.5, "stop": 8}}, "y": {"field": "angle_deg", "range": {"start": -40, "stop": 60}}, "resolution": [6, 6], "strides": 40}"#,
        ),
        (
            "/v1/pole-designs",
            r#"{"species": "mao_zhu", "pole": {"outer_diameter_mm": 80, "length": 1.0}}"#,
        ),
    ];
    for (route, body) in jobs {
        let j = call(&app, waiting(route, body)).await.json();
        assert_eq!(j["status"], "succeeded", "{route} {body}: {j}");
        assert_all_finite(&j["result"], "result", &legit);
    }
    // found by schema fuzzing: continuations whose range reaches the largest
    // doubles, where `value + step` overflows. They stepped on at +∞ (then
    // "inside" the range, whose end plus a tolerance was +∞ too) and stored
    // 4998 gaps of value null, whose CSV and plot answered 500.
    let extreme = [
        r#"{"parameter": "body_mass", "range": {"start": 1.1642356178755109e-263, "stop": 1.7976931348623155e308}, "step": 1.2323999699595934e308}"#,
        r#"{"parameter": "hip_torque.gain", "range": {"start": -2.4326072044514464e219, "stop": 1.7976931348623155e308}, "step": 1.2049212852099466e308, "period": 4, "tolerance": 6.862694903021557e-7}"#,
    ];
    for body in extreme {
        let j = call(&app, waiting("/v1/continuations", body)).await.json();
        assert_eq!(j["status"], "succeeded", "{body}: {j}");
        assert_all_finite(&j["result"], "result", &legit);
        let gaps = j["result"]["gaps"].as_array().unwrap();
        assert!(gaps.len() <= 3, "{body}: {} gaps", gaps.len());
        let id = j["id"].as_str().unwrap();
        for tail in ["result.csv", "plot.svg", "plot.svg?y=multipliers"] {
            let out = call(&app, get(&format!("/v1/jobs/{id}/{tail}"))).await;
            assert_eq!(out.status, StatusCode::OK, "{body} {tail}");
        }
    }
}

#[tokio::test]
async fn api_keys_guard_the_v1_routes_when_set() {
    let http = HttpSettings {
        api_keys: vec!["s3cret".into(), "other".into()],
        ..HttpSettings::default()
    };
    let app = app_with(
        Settings {
            workers: 1,
            ..Settings::default()
        },
        http,
    )
    .await
    .0;
    let out = call(&app, get("/v1/presets")).await;
    assert_eq!(out.status, StatusCode::UNAUTHORIZED);
    assert!(out.is_problem());
    assert_eq!(out.headers.get(header::WWW_AUTHENTICATE).unwrap(), "Bearer");
    let wrong = Request::get("/v1/presets")
        .header(header::AUTHORIZATION, "Bearer s3cre")
        .body(Body::empty())
        .unwrap();
    assert_eq!(call(&app, wrong).await.status, StatusCode::UNAUTHORIZED);
    let bearer = Request::get("/v1/presets")
        .header(header::AUTHORIZATION, "Bearer s3cret")
        .body(Body::empty())
        .unwrap();
    assert_eq!(call(&app, bearer).await.status, StatusCode::OK);
    let x = Request::get("/v1/species")
        .header("x-api-key", "other")
        .body(Body::empty())
        .unwrap();
    assert_eq!(call(&app, x).await.status, StatusCode::OK);
    // health, the spec and the page stay open
    assert_eq!(call(&app, get("/healthz")).await.status, StatusCode::OK);
    assert_eq!(
        call(&app, get("/openapi.json")).await.status,
        StatusCode::OK
    );
    assert_eq!(call(&app, get("/")).await.status, StatusCode::OK);
}

fn from_peer(path: &str, ip: [u8; 4], fwd: Option<&str>) -> Request<Body> {
    let mut r = Request::get(path);
    if let Some(f) = fwd {
        r = r.header("x-forwarded-for", f);
    }
    let mut req = r.body(Body::empty()).unwrap();
    req.extensions_mut()
        .insert(axum::extract::ConnectInfo(std::net::SocketAddr::from((
            ip, 4000,
        ))));
    req
}

#[tokio::test]
async fn the_rate_limit_is_per_client_and_answers_429_with_retry_after() {
    let http = HttpSettings {
        rate_limit: Some(2.0),
        trusted_proxies: vec!["10.0.0.9".parse().unwrap()],
        ..HttpSettings::default()
    };
    let app = app_with(
        Settings {
            workers: 1,
            ..Settings::default()
        },
        http,
    )
    .await
    .0;
    // burst of 4 for client A, then 429
    for _ in 0..4 {
        assert_eq!(
            call(&app, from_peer("/v1/presets", [127, 0, 0, 2], None))
                .await
                .status,
            StatusCode::OK
        );
    }
    let out = call(&app, from_peer("/v1/presets", [127, 0, 0, 2], None)).await;
    assert_eq!(out.status, StatusCode::TOO_MANY_REQUESTS);
    assert!(out.is_problem());
    assert!(out.headers.get(header::RETRY_AFTER).is_some());
    // another client is not affected; health is never limited
    assert_eq!(
        call(&app, from_peer("/v1/presets", [127, 0, 0, 3], None))
            .await
            .status,
        StatusCode::OK
    );
    assert_eq!(
        call(&app, from_peer("/healthz", [127, 0, 0, 2], None))
            .await
            .status,
        StatusCode::OK
    );
    // X-Forwarded-For counts only from the trusted proxy
    for _ in 0..4 {
        assert_eq!(
            call(
                &app,
                from_peer("/v1/presets", [10, 0, 0, 9], Some("127.0.0.2"))
            )
            .await
            .status,
            StatusCode::TOO_MANY_REQUESTS
        );
    }
    assert_eq!(
        call(
            &app,
            from_peer("/v1/presets", [10, 0, 0, 9], Some("127.0.0.77"))
        )
        .await
        .status,
        StatusCode::OK
    );
    // an untrusted peer cannot pose as someone else
    for _ in 0..4 {
        let _ = call(
            &app,
            from_peer("/v1/presets", [127, 0, 0, 5], Some("127.0.0.99")),
        )
        .await;
    }
    assert_eq!(
        call(
            &app,
            from_peer("/v1/presets", [127, 0, 0, 5], Some("127.0.0.100"))
        )
        .await
        .status,
        StatusCode::TOO_MANY_REQUESTS
    );
}

#[tokio::test]
async fn integral_numbers_with_a_fraction_are_integers_as_json_schema_says() {
    let app = app().await;
    let out = call(
        &app,
        post_json(
            "/v1/simulations",
            r#"{"strides": 3.0, "measure_strides": 2.0}"#,
        ),
    )
    .await;
    assert_eq!(out.status, StatusCode::ACCEPTED, "{}", out.json());
    assert_eq!(out.json()["request"]["strides"], 3);
    let out = call(&app, post_json("/v1/simulations", r#"{"strides": 2.5}"#)).await;
    assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(out.json()["errors"][0]["field"], "strides");
    let out = call(
        &app,
        post_json(
            "/v1/basins",
            r#"{"x": {"field": "speed", "range": {"start": 2, "stop": 4}},
                "y": {"field": "angle_deg", "range": {"start": 5, "stop": 15}},
                "resolution": [3.0, 2], "strides": 2}"#,
        ),
    )
    .await;
    assert_eq!(out.status, StatusCode::ACCEPTED, "{}", out.json());
}

#[tokio::test]
async fn a_touchdown_angle_inside_the_open_interval_is_never_rounded_out_of_it() {
    let app = app().await;
    for deg in ["5e-324", "89.99999999999999"] {
        let body = format!(r#"{{"model": {{"touchdown_angle_deg": {deg}}}, "strides": 1}}"#);
        let out = call(&app, post_json("/v1/simulations", &body)).await;
        assert_eq!(out.status, StatusCode::ACCEPTED, "{deg}: {}", out.json());
    }
    for deg in ["0", "90", "-1e-300"] {
        let body = format!(r#"{{"model": {{"touchdown_angle_deg": {deg}}}, "strides": 1}}"#);
        let out = call(&app, post_json("/v1/simulations", &body)).await;
        assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY, "{deg}");
        assert_eq!(
            out.json()["errors"][0]["field"],
            "model.touchdown_angle_deg"
        );
    }
}

#[tokio::test]
async fn a_cursor_is_a_positive_integer_as_its_pattern_says() {
    let app = app().await;
    for c in ["", "0", "01", "+5", "-3", "1e3", "9999999999999999999"] {
        let out = call(&app, get(&format!("/v1/jobs?cursor={c}"))).await;
        assert_eq!(out.status, StatusCode::BAD_REQUEST, "cursor {c:?}");
    }
    let out = call(&app, get("/v1/jobs?cursor=42")).await;
    assert_eq!(out.status, StatusCode::OK);
}

#[tokio::test]
async fn hip_torque_laws_reject_the_other_laws_fields() {
    let app = app().await;
    let out = call(
        &app,
        post_json(
            "/v1/simulations",
            r#"{"model": {"hip_torque": {"law": "constant", "gain": 3}}}"#,
        ),
    )
    .await;
    assert_eq!(out.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(out.json()["errors"][0]["field"], "model.hip_torque");
}

/// Runs `body` on `path` with chunks of `chunk_cells` cells; returns the result
/// and how many chunks were computed.
async fn result_with_chunks(path: &str, body: &str, chunk_cells: usize) -> (Value, u64) {
    let (app, jobs) = app_with(
        Settings {
            workers: 2,
            chunk_cells,
            ..Settings::default()
        },
        HttpSettings::default(),
    )
    .await;
    let out = call(&app, waiting(path, body)).await;
    assert_eq!(
        out.status,
        StatusCode::CREATED,
        "{}",
        String::from_utf8_lossy(&out.body)
    );
    let job = out.json();
    let chunks = jobs
        .store()
        .chunk_owners(job["id"].as_str().unwrap())
        .await
        .unwrap()
        .iter()
        .map(|(_, n)| n)
        .sum();
    (job["result"].clone(), chunks)
}

#[tokio::test]
async fn a_sweep_or_basin_split_into_chunks_gives_exactly_the_unsplit_result() {
    let cases = [
        (
            "/v1/sweeps",
            r#"{"model": {"preset": "ch4-energetics"}, "parameter": "suspension_stiffness",
                "range": {"start": 1000, "stop": 15000, "count": 9},
                "second": {"parameter": "suspension_damping", "range": {"start": 1, "stop": 200, "count": 7}},
                "transient_strides": 6, "measure_strides": 2}"#,
        ),
        (
            "/v1/sweeps",
            r#"{"model": {"preset": "ch4-energetics"}, "parameter": "suspension_stiffness",
                "range": {"start": 2000, "stop": 9000, "count": 6},
                "second": {"parameter": "suspension_damping", "range": {"start": 50, "stop": 150, "count": 5}},
                "mode": "orbit", "transient_strides": 20}"#,
        ),
        (
            "/v1/basins",
            r#"{"model": {"suspension_damping": 100}, "x": {"field": "speed", "range": {"start": 2, "stop": 4}},
                "y": {"field": "angle_deg", "range": {"start": 5, "stop": 25}}, "resolution": [9, 7], "strides": 80}"#,
        ),
        (
            // a period-2 attractor: its cells' ends travel between chunks as orbits
            "/v1/basins",
            r#"{"model": {"preset": "ch4-energetics", "load_mass": 0, "body_mass": 85, "hip_torque": {"law": "constant", "torque": 197}},
                "x": {"field": "speed", "range": {"start": 2.5, "stop": 2.7}},
                "y": {"field": "angle_deg", "range": {"start": 19, "stop": 22}}, "resolution": [6, 6], "strides": 400}"#,
        ),
    ];
    // 16 cells a chunk: 4 chunks of points, 3 of orbit rows (two rows of 6 each), 4 and 3 of basin cells
    for ((path, body), want) in cases.into_iter().zip([4, 3, 4, 3]) {
        let (whole, none) = result_with_chunks(path, body, 40_000).await;
        let (split, chunks) = result_with_chunks(path, body, 16).await;
        assert_eq!((none, chunks), (0, want), "{path} {body}");
        assert!(whole.is_object(), "{whole}");
        assert_eq!(split, whole, "{path} {body}");
        if body.contains("\"torque\": 197") {
            assert_eq!(whole["periods"], json!([2]), "{whole}");
            assert_eq!(whole["orbits"][0].as_array().map(Vec::len), Some(2));
        }
    }
}
