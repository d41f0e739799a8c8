//! Per-client rate limiting: a token bucket per peer address (the
//! `X-Forwarded-For` client only when the peer is a configured trusted proxy).

use super::error::ApiError;
use axum::extract::{ConnectInfo, Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The limiter's settings and buckets.
#[derive(Debug)]
pub struct Limiter {
    /// Sustained requests per second per client.
    pub per_second: f64,
    /// Bucket size.
    pub burst: f64,
    /// Peers whose `X-Forwarded-For` is believed.
    pub trusted_proxies: Vec<IpAddr>,
    buckets: Mutex<HashMap<IpAddr, (f64, Instant)>>,
}

impl Limiter {
    pub fn new(per_second: f64, trusted_proxies: Vec<IpAddr>) -> Self {
        Limiter {
            per_second,
            burst: (2.0 * per_second).max(1.0),
            trusted_proxies,
            buckets: Mutex::new(HashMap::new()),
        }
    }

    /// Takes a token for `client`; `false` when its bucket is empty.
    pub fn allow(&self, client: IpAddr) -> bool {
        let now = Instant::now();
        let Ok(mut b) = self.buckets.lock() else {
            return true;
        };
        if b.len() > 100_000 {
            // forget idle clients rather than grow without bound
            let per = self.per_second;
            let burst = self.burst;
            b.retain(|_, (tokens, t)| *tokens + now.duration_since(*t).as_secs_f64() * per < burst);
        }
        let e = b.entry(client).or_insert((self.burst, now));
        e.0 = (e.0 + now.duration_since(e.1).as_secs_f64() * self.per_second).min(self.burst);
        e.1 = now;
        if e.0 >= 1.0 {
            e.0 -= 1.0;
            true
        } else {
            false
        }
    }

    fn client(&self, req: &Request) -> IpAddr {
        let peer = req
            .extensions()
            .get::<ConnectInfo<SocketAddr>>()
            .map(|c| c.0.ip())
            .unwrap_or(IpAddr::from([0, 0, 0, 0]));
        if self.trusted_proxies.contains(&peer) {
            let fwd = req
                .headers()
                .get("x-forwarded-for")
                .and_then(|v| v.to_str().ok());
            if let Some(ip) = fwd
                .and_then(|f| f.rsplit(',').next())
                .and_then(|s| s.trim().parse().ok())
            {
                return ip;
            }
        }
        peer
    }
}

/// The middleware: `/v1/` routes only.
pub async fn rate_limit(State(l): State<Arc<Limiter>>, req: Request, next: Next) -> Response {
    if req.uri().path().starts_with("/v1/") && !l.allow(l.client(&req)) {
        return ApiError::TooManyRequests.into_response();
    }
    next.run(req).await
}
