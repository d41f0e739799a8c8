//! End to end against the real binary on port 0: crash and restart, graceful
//! shutdown, configuration errors.

use std::collections::HashMap;
use std::time::{Duration, Instant};

mod common;
use common::*;

const JOB: &str =
    r#"{"strides": 4000, "tolerance": 1e-11, "model": {"suspension_stiffness": 700}}"#;

#[test]
fn kill_9_with_jobs_in_flight_loses_none_and_results_match_an_uninterrupted_run() {
    let dir = temp_dir("crash");
    let app = spawn_app_in(&dir, &["--workers", "2"]);
    let mut ids = vec![];
    for i in 0..20 {
        let body = JOB.replace("700", &format!("{}", 600 + 10 * i));
        let r = post(app.addr, "/v1/simulations", &body);
        assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
        ids.push((r.json()["id"].as_str().unwrap().to_string(), body));
    }
    // let some run, then kill -9
    let t = Instant::now();
    loop {
        let running = ids
            .iter()
            .filter(|(id, _)| {
                get(app.addr, &format!("/v1/jobs/{id}")).json()["status"] == "running"
            })
            .count();
        if running > 0 || t.elapsed() > Duration::from_secs(10) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    app.signal("KILL");
    drop(app);

    let app = spawn_app_in(&dir, &["--workers", "2"]);
    let mut results = HashMap::new();
    for (id, body) in &ids {
        let j = wait_terminal(app.addr, id, Duration::from_secs(120));
        assert_eq!(j["status"], "succeeded", "{j}");
        results.insert(body.clone(), j["result"].clone());
    }
    // the same requests on a fresh, uninterrupted server give the same results
    let fresh = spawn_app(&["--workers", "2"]);
    for (_, body) in ids.iter().take(4) {
        let r = request(
            fresh.addr,
            "POST",
            "/v1/simulations",
            &[("Prefer", "wait=60")],
            Some(body),
        )
        .unwrap();
        assert_eq!(r.status, 201);
        assert_eq!(
            r.json()["result"],
            results[body],
            "deterministic across a crash"
        );
    }
}

#[test]
fn sigterm_refuses_new_jobs_exits_within_12_s_and_keeps_the_queue_for_the_next_start() {
    let dir = temp_dir("term");
    let mut app = spawn_app_in(&dir, &["--workers", "1", "--shutdown-grace", "2"]);
    let long = r#"{"strides": 20000, "tolerance": 1e-12}"#;
    let first = post(app.addr, "/v1/simulations", long).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let queued: Vec<String> = (0..3)
        .map(|_| {
            post(app.addr, "/v1/simulations", r#"{"strides": 3}"#).json()["id"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let t = Instant::now();
    app.signal("TERM");
    std::thread::sleep(Duration::from_millis(200));
    if let Ok(r) = request(
        app.addr,
        "POST",
        "/v1/simulations",
        &[],
        Some(r#"{"strides": 3}"#),
    ) {
        assert_eq!(r.status, 503, "new POSTs during shutdown");
        assert!(r.header("retry-after").is_some());
    }
    let status = app
        .wait_exit(Duration::from_secs(12))
        .expect("exit within 12 s");
    assert!(status.success(), "{status:?}");
    assert!(t.elapsed() < Duration::from_secs(12));

    let app = spawn_app_in(&dir, &["--workers", "2"]);
    for id in queued.iter().chain(std::iter::once(&first)) {
        let j = wait_terminal(app.addr, id, Duration::from_secs(120));
        assert_eq!(j["status"], "succeeded", "{j}");
    }
}

#[test]
fn configuration_errors_exit_non_zero_with_a_clear_message() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_biandan"))
        .args(["serve", "--workers", "0", "--data-dir"])
        .arg(temp_dir("cfg"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--workers"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_biandan"))
        .args(["serve", "--listen", "not-an-address"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("listen"));
}

#[test]
fn the_server_logs_json_with_request_ids_when_asked() {
    let dir = temp_dir("logs");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_biandan"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--log-format",
            "json",
            "--data-dir",
        ])
        .arg(&dir)
        .env("RUST_LOG", "info")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::BufRead;
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    let addr = loop {
        line.clear();
        out.read_line(&mut line).unwrap();
        if let Some(a) = line.trim().strip_prefix("listening on http://") {
            break a.parse().unwrap();
        }
        // log lines go to stdout too (tracing's default writer)
    };
    let r = get(addr, "/healthz");
    assert_eq!(r.status, 200);
    let rid = r.header("x-request-id").unwrap().to_string();
    let _ = child.kill();
    let mut rest = String::new();
    use std::io::Read;
    let _ = out.read_to_string(&mut rest);
    let _ = child.wait();
    let logged = rest.lines().any(|l| l.starts_with('{') && l.contains(&rid));
    assert!(logged, "a JSON log line with the request id {rid}:\n{rest}");
}

#[test]
fn the_health_subcommand_checks_a_running_server() {
    let app = spawn_app(&[]);
    let ok = std::process::Command::new(env!("CARGO_BIN_EXE_biandan"))
        .args(["health", "--url", &format!("http://{}/healthz", app.addr)])
        .status()
        .unwrap();
    assert!(ok.success());
    drop(app);
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_biandan"))
        .args(["health", "--url", "http://127.0.0.1:9/healthz"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

/// A client that sends its headers (or body) a byte at a time is cut off.
#[test]
fn slow_headers_and_bodies_are_cut_off_within_30_s() {
    use std::io::{Read, Write};
    let app = spawn_app(&[]);
    // headers, one byte a second, never finished
    let t = Instant::now();
    let mut s = std::net::TcpStream::connect(app.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(900)))
        .unwrap();
    let head = b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa";
    let mut closed = false;
    for b in head.iter().cycle().take(40) {
        if s.write_all(&[*b]).is_err() {
            closed = true;
            break;
        }
        let mut buf = [0u8; 64];
        if let Ok(0) = s.read(&mut buf) {
            closed = true;
            break;
        }
    }
    assert!(closed, "the server kept a slow-header connection open");
    assert!(t.elapsed() < Duration::from_secs(30), "{:?}", t.elapsed());

    // a body announced but sent a byte a second: 408 within 30 s
    let t = Instant::now();
    let mut s = std::net::TcpStream::connect(app.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(900)))
        .unwrap();
    s.write_all(b"POST /v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n").unwrap();
    let mut got = Vec::new();
    for _ in 0..40 {
        let _ = s.write_all(b" ");
        let mut buf = [0u8; 512];
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                got.extend_from_slice(&buf[..n]);
                break;
            }
            Err(_) => {}
        }
    }
    let text = String::from_utf8_lossy(&got);
    assert!(text.starts_with("HTTP/1.1 408"), "{text}");
    assert!(t.elapsed() < Duration::from_secs(30), "{:?}", t.elapsed());
}
