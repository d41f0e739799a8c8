//! Helpers shared by the integration tests: a tiny HTTP/1.1 client over
//! `std::net` (no extra dependency) and a `spawn_app` that runs the real binary
//! on port 0.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A response.
#[derive(Debug)]
pub struct Resp {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Resp {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }
}

/// One request with `Connection: close`.
pub fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&str>,
) -> std::io::Result<Resp> {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5))?;
    s.set_read_timeout(Some(Duration::from_secs(90)))?;
    let mut req = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    if let Some(b) = body {
        req.push_str(&format!(
            "Content-Type: application/json\r\nContent-Length: {}\r\n",
            b.len()
        ));
    }
    req.push_str("\r\n");
    if let Some(b) = body {
        req.push_str(b);
    }
    s.write_all(req.as_bytes())?;
    let mut r = BufReader::new(s);
    let mut line = String::new();
    r.read_line(&mut line)?;
    let status: u16 = line
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let mut headers = Vec::new();
    loop {
        line.clear();
        r.read_line(&mut line)?;
        let l = line.trim_end();
        if l.is_empty() {
            break;
        }
        if let Some((k, v)) = l.split_once(':') {
            headers.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    let mut raw = Vec::new();
    r.read_to_end(&mut raw)?;
    let chunked = headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"));
    let body = if chunked { dechunk(&raw) } else { raw };
    Ok(Resp {
        status,
        headers,
        body,
    })
}

fn dechunk(mut raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(pos) = raw.windows(2).position(|w| w == b"\r\n") {
        let size =
            usize::from_str_radix(std::str::from_utf8(&raw[..pos]).unwrap_or("0").trim(), 16)
                .unwrap_or(0);
        if size == 0 {
            break;
        }
        let start = pos + 2;
        out.extend_from_slice(&raw[start..start + size]);
        raw = &raw[start + size + 2..];
    }
    out
}

pub fn get(addr: SocketAddr, path: &str) -> Resp {
    request(addr, "GET", path, &[], None).expect("GET")
}
pub fn post(addr: SocketAddr, path: &str, body: &str) -> Resp {
    request(addr, "POST", path, &[], Some(body)).expect("POST")
}

/// The real server, on port 0, with its own data directory.
pub struct App {
    pub addr: SocketAddr,
    pub child: Child,
    pub data_dir: PathBuf,
}

impl App {
    /// Sends a signal (`KILL`, `TERM`).
    pub fn signal(&self, sig: &str) {
        let _ = Command::new("kill")
            .arg(format!("-{sig}"))
            .arg(self.child.id().to_string())
            .status();
    }
    /// Waits for the process to exit, up to `limit`.
    pub fn wait_exit(&mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        let t = Instant::now();
        while t.elapsed() < limit {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for App {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A fresh temporary directory under the target dir.
pub fn temp_dir(name: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "{name}-{}-{}-{nanos}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Starts the binary with `args` on `data_dir`; waits until it listens.
pub fn spawn_app_in(data_dir: &Path, args: &[&str]) -> App {
    let mut child = Command::new(env!("CARGO_BIN_EXE_biandan"))
        .arg("serve")
        .arg("--listen")
        .arg("127.0.0.1:0")
        .arg("--data-dir")
        .arg(data_dir)
        .args(if args.contains(&"--database-url") {
            vec![]
        } else {
            store_args(data_dir)
        })
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start biandan");
    let out = child.stdout.take().unwrap();
    let mut r = BufReader::new(out);
    let mut line = String::new();
    let t = Instant::now();
    let addr = loop {
        line.clear();
        if r.read_line(&mut line).unwrap_or(0) == 0 || t.elapsed() > Duration::from_secs(30) {
            panic!("server did not start");
        }
        if let Some(a) = line.trim().strip_prefix("listening on http://") {
            break a.parse().unwrap();
        }
    };
    // keep draining stdout so the child never blocks on a full pipe
    std::thread::spawn(move || {
        let mut sink = String::new();
        while r.read_line(&mut sink).unwrap_or(0) > 0 {
            sink.clear();
        }
    });
    App {
        addr,
        child,
        data_dir: data_dir.to_path_buf(),
    }
}

/// Starts the binary on a fresh data directory.
pub fn spawn_app(args: &[&str]) -> App {
    let d = temp_dir("app");
    spawn_app_in(&d, args)
}

/// Polls a job until it is finished.
pub fn wait_terminal(addr: SocketAddr, id: &str, limit: Duration) -> serde_json::Value {
    let t = Instant::now();
    loop {
        let j = get(addr, &format!("/v1/jobs/{id}")).json();
        let s = j["status"].as_str().unwrap_or("").to_string();
        if ["succeeded", "failed", "cancelled"].contains(&s.as_str()) {
            return j;
        }
        if t.elapsed() > limit {
            panic!("job {id} not finished after {limit:?}: {j}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Whether the store-backed tests run against PostgreSQL
/// (`BIANDAN_TEST_STORE=postgres`; `.ci/run` runs the API suites both ways).
pub fn store_is_postgres() -> bool {
    std::env::var("BIANDAN_TEST_STORE").is_ok_and(|s| s == "postgres")
}

/// A PostgreSQL server for the tests: `BIANDAN_TEST_PG_URL` (an admin URL, as
/// `.ci/run` sets), or else a throwaway server started here from Debian's
/// `postgresql` package (data under the target dir, port 54331, left running
/// for the next test binary).
pub fn pg_admin_url() -> String {
    static URL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    URL.get_or_init(|| {
        if let Ok(u) = std::env::var("BIANDAN_TEST_PG_URL") {
            return u;
        }
        let bin = std::fs::read_dir("/usr/lib/postgresql")
            .ok()
            .and_then(|d| d.filter_map(|e| e.ok()).map(|e| e.path().join("bin")).find(|b| b.join("initdb").exists()))
            .unwrap_or_else(|| panic!("no PostgreSQL: set BIANDAN_TEST_PG_URL, or install Debian's postgresql package (bash .ci/run does)"));
        let data = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pg");
        let port = 54331;
        let root = Command::new("id").arg("-u").output().map(|o| o.stdout.starts_with(b"0")).unwrap_or(false);
        let run = |prog: &str, args: &[&str]| {
            let mut c = if root {
                let mut c = Command::new("runuser");
                c.args(["-u", "postgres", "--"]).arg(bin.join(prog));
                c
            } else {
                Command::new(bin.join(prog))
            };
            c.args(args).stdout(Stdio::null()).stderr(Stdio::null()).status()
        };
        let d = data.to_str().unwrap();
        if !data.join("PG_VERSION").exists() {
            std::fs::create_dir_all(&data).unwrap();
            if root {
                let _ = Command::new("chown").args(["-R", "postgres", d]).status();
            }
            run("initdb", &["-D", d, "-A", "trust", "-U", "postgres"]).unwrap();
        }
        let up = run("pg_ctl", &["-D", d, "status"]).map(|s| s.success()).unwrap_or(false);
        if !up {
            let opts = format!("-p {port} -k {d} -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=400");
            let log = format!("{d}/log");
            let ok = run("pg_ctl", &["-D", d, "-l", &log, "-w", "-o", &opts, "start"]).map(|s| s.success()).unwrap_or(false);
            assert!(ok, "cannot start the throwaway PostgreSQL in {d} (see {log})");
        }
        format!("postgres://postgres@127.0.0.1:{port}/postgres")
    })
    .clone()
}

/// The URL of a database named after `key` (created when missing): the same key
/// gives the same database, so a restarted server finds its jobs.
pub fn pg_database(key: &str) -> String {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    key.hash(&mut h);
    let name = format!("biandan_test_{:016x}", h.finish());
    let admin = pg_admin_url();
    let n = name.clone();
    let a = admin.clone();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            use sqlx::Connection;
            let mut c = sqlx::PgConnection::connect(&a)
                .await
                .expect("connect to the test PostgreSQL");
            let exists: Option<i32> =
                sqlx::query_scalar("SELECT 1 FROM pg_database WHERE datname = $1")
                    .bind(&n)
                    .fetch_optional(&mut c)
                    .await
                    .unwrap();
            if exists.is_none() {
                sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE DATABASE {n}")))
                    .execute(&mut c)
                    .await
                    .unwrap();
            }
        })
    })
    .join()
    .unwrap();
    let base = admin.rsplit_once('/').map(|(b, _)| b).unwrap_or(&admin);
    format!("{base}/{name}")
}

/// Extra server arguments for the chosen store: with PostgreSQL a database
/// named after the data directory, and 3 s leases (a killed server's jobs are
/// taken back by its successor, which has a new instance id, after the lease).
pub fn store_args(data_dir: &Path) -> Vec<String> {
    if store_is_postgres() {
        vec![
            "--database-url".into(),
            pg_database(&data_dir.display().to_string()),
            "--lease-seconds".into(),
            "3".into(),
        ]
    } else {
        vec![]
    }
}
