//! The `biandan` program: configuration, telemetry, start.

use anyhow::{bail, Context};
use biandan::api::{self, AppState, HttpSettings};
use biandan::jobs::{open_store, JobSystem, Settings};
use clap::{Parser, Subcommand, ValueEnum};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "biandan",
    version,
    about = "扁担 — running with a suspended load, as a web service"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    serve: ServeArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Serve the API (the default).
    Serve(Box<ServeArgs>),
    /// Print the OpenAPI document (JSON) that the server serves.
    Spec,
    /// Check a running server's /healthz (exit 0 when healthy); for container health checks.
    Health {
        /// The URL to check (plain http on this host).
        #[arg(long, default_value = "http://127.0.0.1:8080/healthz")]
        url: String,
    },
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum LogFormat {
    Human,
    Json,
}

#[derive(clap::Args, Debug, Clone)]
struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "BIANDAN_LISTEN", default_value = "127.0.0.1:8080")]
    listen: SocketAddr,
    /// Directory of the embedded SQLite store.
    #[arg(long, env = "BIANDAN_DATA_DIR", default_value = "./data")]
    data_dir: PathBuf,
    /// Worker threads (jobs run at once). Default: the number of cores.
    #[arg(long, env = "BIANDAN_WORKERS")]
    workers: Option<usize>,
    /// A shared PostgreSQL store for several instances (postgres://user@host:port/db);
    /// unset: the embedded SQLite store in --data-dir (one instance).
    #[arg(long, env = "BIANDAN_DATABASE_URL", hide_env_values = true)]
    database_url: Option<String>,
    /// This instance's id in the shared store (default: host name, process id and a
    /// random suffix). Give a stable one (a replica name) and a restarted instance
    /// takes back its own running jobs at once instead of after their leases.
    #[arg(long, env = "BIANDAN_INSTANCE_ID")]
    instance_id: Option<String>,
    /// How long a claim on a job or chunk lasts without a heartbeat (s, 2–3600);
    /// a dead instance's work is claimed again after it.
    #[arg(long, env = "BIANDAN_LEASE_SECONDS", default_value_t = 30, value_parser = clap::value_parser!(u64).range(2..=3600))]
    lease_seconds: u64,
    /// Cells per chunk when a big sweep or basin is split across workers and
    /// instances (16–40000).
    #[arg(long, env = "BIANDAN_CHUNK_CELLS", default_value_t = 256, value_parser = clap::value_parser!(u64).range(16..=40000))]
    chunk_cells: u64,
    /// Most queued jobs; beyond it submissions answer 503.
    #[arg(long, env = "BIANDAN_QUEUE_CAPACITY", default_value_t = 1024)]
    queue_capacity: u64,
    /// Longest a job may run (s).
    #[arg(long, env = "BIANDAN_JOB_TIME_LIMIT", default_value_t = 300)]
    job_time_limit: u64,
    /// How long finished jobs are kept (hours).
    #[arg(long, env = "BIANDAN_RETENTION_HOURS", default_value_t = 24)]
    retention_hours: u64,
    /// Grace period for running jobs at shutdown (s).
    #[arg(long, env = "BIANDAN_SHUTDOWN_GRACE", default_value_t = 10)]
    shutdown_grace: u64,
    /// Request body limit (bytes).
    #[arg(long, env = "BIANDAN_BODY_LIMIT", default_value_t = 1 << 20)]
    body_limit: usize,
    /// Allowed CORS origin (repeat for several); none: CORS off.
    #[arg(
        long = "cors-origin",
        env = "BIANDAN_CORS_ORIGINS",
        value_delimiter = ','
    )]
    cors_origins: Vec<String>,
    /// An API key clients must send (repeat for several); none: no authentication.
    #[arg(
        long = "api-key",
        env = "BIANDAN_API_KEYS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    api_keys: Vec<String>,
    /// Serve a non-loopback address without API keys (off: refuse to start).
    #[arg(long, env = "BIANDAN_ALLOW_UNAUTHENTICATED")]
    allow_unauthenticated: bool,
    /// Requests per second per client on /v1/ (burst twice that); unset: no limit.
    #[arg(long, env = "BIANDAN_RATE_LIMIT")]
    rate_limit: Option<f64>,
    /// A reverse proxy whose X-Forwarded-For names the client (repeat for several).
    #[arg(
        long = "trusted-proxy",
        env = "BIANDAN_TRUSTED_PROXIES",
        value_delimiter = ','
    )]
    trusted_proxies: Vec<std::net::IpAddr>,
    /// Longest `Prefer: wait=N` honoured (s, 0–60).
    #[arg(long, env = "BIANDAN_MAX_WAIT", default_value_t = 60, value_parser = clap::value_parser!(u64).range(0..=60))]
    max_wait: u64,
    /// Log format.
    #[arg(long, env = "BIANDAN_LOG_FORMAT", value_enum, default_value = "human")]
    log_format: LogFormat,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Spec) => {
            print!("{}", api::openapi_json());
            Ok(())
        }
        Some(Command::Serve(args)) => serve(*args),
        Some(Command::Health { url }) => {
            api::server::check_health(&url).map_err(anyhow::Error::msg)
        }
        None => serve(cli.serve),
    }
}

fn init_logs(format: LogFormat) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,sqlx=warn,tower_http=info"));
    let b = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_target(false);
    match format {
        LogFormat::Human => b.init(),
        LogFormat::Json => b.json().flatten_event(true).with_current_span(true).init(),
    }
}

fn serve(args: ServeArgs) -> anyhow::Result<()> {
    init_logs(args.log_format);
    let workers = args.workers.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2)
    });
    if workers == 0 || workers > 1024 {
        bail!("--workers must be in [1, 1024], got {workers}");
    }
    let keys: Vec<String> = args
        .api_keys
        .iter()
        .map(|k| k.trim().to_string())
        .filter(|k| !k.is_empty())
        .collect();
    if !args.listen.ip().is_loopback() && keys.is_empty() && !args.allow_unauthenticated {
        bail!(
            "--listen {} is not a loopback address: set --api-key (BIANDAN_API_KEYS), or --allow-unauthenticated behind a trusted proxy",
            args.listen
        );
    }
    if args.rate_limit.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
        bail!("--rate-limit must be a positive number of requests per second");
    }
    if args.queue_capacity == 0 {
        bail!("--queue-capacity must be at least 1");
    }
    let settings = Settings {
        workers,
        queue_capacity: args.queue_capacity,
        job_time_limit: Duration::from_secs(args.job_time_limit.max(1)),
        retention: Duration::from_secs(args.retention_hours * 3600),
        shutdown_grace: Duration::from_secs(args.shutdown_grace),
        instance_id: match &args.instance_id {
            Some(id) if !id.trim().is_empty() && id.len() <= 200 => id.trim().to_string(),
            Some(_) => bail!("--instance-id must be 1–200 characters"),
            None => biandan::jobs::default_instance_id(),
        },
        lease: Duration::from_secs(args.lease_seconds),
        chunk_cells: args.chunk_cells as usize,
    };
    let http = HttpSettings {
        body_limit: args.body_limit,
        cors_origins: args.cors_origins.clone(),
        api_keys: keys,
        rate_limit: args.rate_limit,
        trusted_proxies: args.trusted_proxies.clone(),
        max_wait: Duration::from_secs(args.max_wait),
        ..HttpSettings::default()
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the runtime")?;
    rt.block_on(async move {
        let (store, where_) = open_store(args.database_url.as_deref(), &args.data_dir)
            .await
            .context("cannot open the store")?;
        let jobs = JobSystem::start(store, Arc::new(api::exec::CoreExecutor), settings.clone()).await?;
        let app = api::app(AppState::new(jobs.clone()), &http);
        let listener = tokio::net::TcpListener::bind(args.listen)
            .await
            .with_context(|| format!("cannot listen on {}", args.listen))?;
        let local = listener.local_addr()?;
        tracing::info!(addr = %local, workers, store = %where_, instance = %settings.instance_id, "biandan listening");
        // for scripts that start us on port 0
        println!("listening on http://{local}");
        let grace = settings.shutdown_grace;
        let j = jobs.clone();
        api::server::serve(listener, app, async move {
            api::server::shutdown_signal().await;
            tracing::info!("shutting down: new jobs are refused, running jobs get {} s", grace.as_secs());
            tokio::spawn(async move {
                tokio::time::sleep(grace + Duration::from_secs(2)).await;
                tracing::warn!("connections still open after the grace period; exiting");
                std::process::exit(0);
            });
            j.shutdown().await;
        })
        .await
            .context("server error")?;
        tracing::info!("stopped");
        Ok(())
    })
}
