//! An open-loop HTTP/1.1 load generator for the overload test (`tests/overload/run.sh`).
//!
//! Open loop: request `i` is *scheduled* at `start + i / rate`, whether or not earlier
//! requests have been answered, and its latency is measured from that scheduled time
//! (the latency correction that avoids coordinated omission: a stalled server is
//! charged for the requests it kept waiting, as oha's `--latency-correction` does).
//! Requests go out on a pool of keep-alive connections; when every connection is busy,
//! a new one is opened (up to `--max-conns`; beyond that the request waits, and the
//! wait counts in its latency).
//!
//! Why ours and not oha: oha is the tool the issue names, but building it from
//! crates.io takes minutes on this 2-core machine, which would put a cold CI run over
//! its budget; wrk (Debian) is closed-loop and cannot hold a fixed rate above what the
//! server sustains. This one builds with the project's own dependencies.
//!
//! ```text
//! cargo run --release --example loadgen -- --url http://127.0.0.1:8080/v1/jobs/ID \
//!     --rate 200 --duration 30 [--method POST --body '{…}'] [--max-conns 256]
//! ```
//! prints one JSON object: `{"sent", "rate", "status": {"202": n, …}, "errors", "error_kinds",
//! "p50_ms", "p90_ms", "p99_ms", "max_ms", "windows": [{"t", "p99_ms", "n"}…]}`
//! (`windows`: p99 per second of the run, by scheduled time).

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

struct Args {
    host: String,
    path: String,
    method: String,
    body: Option<String>,
    rate: f64,
    duration: f64,
    max_conns: usize,
    headers: Vec<String>,
}

fn parse_args() -> Result<Args, String> {
    let mut url = None;
    let mut a = Args {
        host: String::new(),
        path: String::new(),
        method: "GET".into(),
        body: None,
        rate: 100.0,
        duration: 10.0,
        max_conns: 256,
        headers: vec![],
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || it.next().ok_or(format!("{k} needs a value"));
        match k.as_str() {
            "--url" => url = Some(v()?),
            "--method" => a.method = v()?,
            "--body" => a.body = Some(v()?),
            "--rate" => a.rate = v()?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--duration" => a.duration = v()?.parse().map_err(|e| format!("--duration: {e}"))?,
            "--max-conns" => a.max_conns = v()?.parse().map_err(|e| format!("--max-conns: {e}"))?,
            "--header" => a.headers.push(v()?),
            _ => return Err(format!("unknown argument {k}")),
        }
    }
    let url = url.ok_or("--url is required")?;
    let rest = url
        .strip_prefix("http://")
        .ok_or("only http:// URLs are supported")?;
    let (host, path) = rest.split_at(rest.find('/').unwrap_or(rest.len()));
    a.host = host.to_string();
    a.path = if path.is_empty() {
        "/".into()
    } else {
        path.into()
    };
    if !(a.rate > 0.0 && a.duration > 0.0 && a.max_conns > 0) {
        return Err("rate, duration and max-conns must be positive".into());
    }
    Ok(a)
}

/// One keep-alive connection: sends a request, reads the status and the body.
struct Conn {
    stream: TcpStream,
    buf: Vec<u8>,
    /// When its last answer ended (for [`MAX_IDLE`]).
    idle_since: Instant,
}

/// A pooled keep-alive connection idle longer than this is dropped, not reused:
/// the server closes connections that send no request for 20 s (its header-read
/// timeout), and a request written into a connection the server is closing
/// fails with no answer — a client-side race, not an answer of the server.
const MAX_IDLE: Duration = Duration::from_secs(5);

impl Conn {
    async fn open(host: &str) -> std::io::Result<Conn> {
        let stream = TcpStream::connect(host).await?;
        stream.set_nodelay(true)?;
        Ok(Conn {
            stream,
            buf: Vec::with_capacity(16 * 1024),
            idle_since: Instant::now(),
        })
    }

    /// Sends `req` and returns the status code; `Err` if the connection broke.
    async fn round_trip(&mut self, req: &[u8]) -> std::io::Result<(u16, bool)> {
        self.stream.write_all(req).await?;
        self.buf.clear();
        let (head_end, status, len, close) = loop {
            let mut chunk = [0u8; 8192];
            let n = self.stream.read(&mut chunk).await?;
            if n == 0 {
                return Err(std::io::ErrorKind::UnexpectedEof.into());
            }
            self.buf.extend_from_slice(&chunk[..n]);
            if let Some(i) = find(&self.buf, b"\r\n\r\n") {
                let head = String::from_utf8_lossy(&self.buf[..i]).to_ascii_lowercase();
                let status = head
                    .split_whitespace()
                    .nth(1)
                    .and_then(|s| s.parse::<u16>().ok())
                    .ok_or_else(|| std::io::Error::other("bad status line"))?;
                if head.contains("transfer-encoding: chunked") {
                    return Err(std::io::Error::other("chunked bodies are not supported"));
                }
                let len = head
                    .lines()
                    .find_map(|l| l.strip_prefix("content-length:"))
                    .and_then(|v| v.trim().parse::<usize>().ok())
                    .unwrap_or(0);
                let close = head.lines().any(|l| l.trim() == "connection: close");
                break (i + 4, status, len, close);
            }
        };
        while self.buf.len() < head_end + len {
            let mut chunk = [0u8; 8192];
            let n = self.stream.read(&mut chunk).await?;
            if n == 0 {
                return Err(std::io::ErrorKind::UnexpectedEof.into());
            }
            self.buf.extend_from_slice(&chunk[..n]);
        }
        Ok((status, close))
    }
}

fn find(h: &[u8], n: &[u8]) -> Option<usize> {
    h.windows(n.len()).position(|w| w == n)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

#[derive(Default)]
struct Results {
    status: BTreeMap<u16, u64>,
    errors: u64,
    /// `io::ErrorKind` → count.
    error_kinds: BTreeMap<String, u64>,
    /// (scheduled offset s, latency ms)
    samples: Vec<(f64, f64)>,
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("loadgen: {e}");
            std::process::exit(2);
        }
    };
    let mut req = format!(
        "{} {} HTTP/1.1\r\nHost: {}\r\nUser-Agent: biandan-loadgen\r\n",
        args.method, args.path, args.host
    );
    for h in &args.headers {
        req.push_str(h);
        req.push_str("\r\n");
    }
    if let Some(b) = &args.body {
        req.push_str(&format!(
            "Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{b}",
            b.len()
        ));
    } else {
        req.push_str("\r\n");
    }
    let req: Arc<[u8]> = Arc::from(req.into_bytes());
    let host: Arc<str> = Arc::from(args.host.as_str());
    let idle: Arc<Mutex<Vec<Conn>>> = Arc::new(Mutex::new(Vec::new()));
    let open = Arc::new(tokio::sync::Semaphore::new(args.max_conns));
    let results = Arc::new(Mutex::new(Results::default()));
    let total = (args.rate * args.duration).round() as u64;
    let start = Instant::now() + Duration::from_millis(20);
    let mut tasks = tokio::task::JoinSet::new();
    for i in 0..total {
        let due = start + Duration::from_secs_f64(i as f64 / args.rate);
        tokio::time::sleep_until(due.into()).await;
        let (req, host, idle, open, results) = (
            req.clone(),
            host.clone(),
            idle.clone(),
            open.clone(),
            results.clone(),
        );
        tasks.spawn(async move {
            // a connection slot: held for the whole round trip
            let Ok(_slot) = open.acquire().await else {
                return;
            };
            let conn = {
                let mut pool = idle.lock().expect("idle");
                pool.retain(|c| c.idle_since.elapsed() < MAX_IDLE);
                pool.pop()
            };
            let conn = match conn {
                Some(c) => Ok(c),
                None => Conn::open(&host).await,
            };
            let outcome = match conn {
                Ok(mut c) => match c.round_trip(&req).await {
                    Ok((status, close)) => {
                        if !close {
                            c.idle_since = Instant::now();
                            idle.lock().expect("idle").push(c);
                        }
                        Ok(status)
                    }
                    Err(e) => Err(e),
                },
                Err(e) => Err(e),
            };
            let latency_ms = due.elapsed().as_secs_f64() * 1e3;
            let mut r = results.lock().expect("results");
            match outcome {
                Ok(s) => *r.status.entry(s).or_default() += 1,
                Err(e) => {
                    r.errors += 1;
                    *r.error_kinds.entry(format!("{:?}", e.kind())).or_default() += 1;
                }
            }
            r.samples.push(((due - start).as_secs_f64(), latency_ms));
        });
        // reap finished tasks so the set doesn't grow without bound
        while tasks.try_join_next().is_some() {}
    }
    while tasks.join_next().await.is_some() {}
    let elapsed = start.elapsed().as_secs_f64();
    let r = results.lock().expect("results");
    let mut all: Vec<f64> = r.samples.iter().map(|s| s.1).collect();
    all.sort_by(f64::total_cmp);
    let secs = args.duration.ceil() as usize;
    let mut windows = vec![Vec::new(); secs.max(1)];
    for (t, l) in &r.samples {
        let w = (*t as usize).min(windows.len() - 1);
        windows[w].push(*l);
    }
    let windows: Vec<String> = windows
        .iter_mut()
        .enumerate()
        .map(|(t, w)| {
            w.sort_by(f64::total_cmp);
            format!(
                "{{\"t\": {t}, \"n\": {}, \"p99_ms\": {:.3}}}",
                w.len(),
                percentile(w, 0.99)
            )
        })
        .collect();
    let status: Vec<String> = r
        .status
        .iter()
        .map(|(k, v)| format!("\"{k}\": {v}"))
        .collect();
    let kinds: Vec<String> = r
        .error_kinds
        .iter()
        .map(|(k, v)| format!("\"{k}\": {v}"))
        .collect();
    println!(
        "{{\"sent\": {total}, \"rate\": {:.1}, \"elapsed_s\": {elapsed:.3}, \"status\": {{{}}}, \"errors\": {}, \"error_kinds\": {{{}}}, \"p50_ms\": {:.3}, \"p90_ms\": {:.3}, \"p99_ms\": {:.3}, \"max_ms\": {:.3}, \"windows\": [{}]}}",
        total as f64 / args.duration,
        status.join(", "),
        r.errors,
        kinds.join(", "),
        percentile(&all, 0.5),
        percentile(&all, 0.9),
        percentile(&all, 0.99),
        all.last().copied().unwrap_or(0.0),
        windows.join(", ")
    );
}
