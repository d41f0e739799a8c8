#!/usr/bin/env bash
# HTTP figures on loopback, against a release server started here:
#  1. job submission and GET /v1/jobs/{id} latency (wrk, p50/p99);
#  2. the 301-point Figure 4.3 sweep end to end (Prefer: wait), 1 vs 2 workers;
#  3. a pole design, K_max uncached (first request) and cached.
# Needs wrk (Debian package) and python3. Prints the figures quoted in the README.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
BIN=./target/release/biandan
PORT=${PORT:-18181}
tmp=$(mktemp -d)
pid=
stop() { [ -n "$pid" ] && kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null || true; pid=; }
trap 'stop; rm -rf "$tmp"' EXIT
start() { # workers
  rm -rf "$tmp/data"
  $BIN serve --listen 127.0.0.1:$PORT --data-dir "$tmp/data" --workers "$1" --queue-capacity 100000 >"$tmp/log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do curl -sf http://127.0.0.1:$PORT/healthz >/dev/null && return; sleep 0.1; done
  echo "server did not start"; exit 1
}
post() { curl -s -X POST "http://127.0.0.1:$PORT$1" -H 'content-type: application/json' -H 'prefer: wait=60' -d "$2"; }

echo "== latency (wrk -t2 -c16 -d10s --latency)"
start 2
id=$(post /v1/simulations '{"strides": 5}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
wrk -t2 -c16 -d10s --latency "http://127.0.0.1:$PORT/v1/jobs/$id" | grep -E 'Requests/sec|50%|99%'
cat > "$tmp/post.lua" <<'LUA'
wrk.method = "POST"
wrk.body = '{"strides": 1, "measure_strides": 1}'
wrk.headers["Content-Type"] = "application/json"
LUA
echo "-- POST /v1/simulations (submission only, 1-stride jobs)"
wrk -t2 -c16 -d10s --latency -s "$tmp/post.lua" "http://127.0.0.1:$PORT/v1/simulations" | grep -E 'Requests/sec|50%|99%|Non-2xx'
stop

SWEEP='{"model": {"preset": "ch4-energetics", "suspension_damping": 100}, "parameter": "suspension_stiffness", "range": {"start": 0, "stop": 15000, "count": 301}, "mode": "simulate", "transient_strides": 60, "measure_strides": 10}'
for w in 1 2; do
  start $w
  post /v1/sweeps "$SWEEP" >/dev/null   # warm up
  best=999
  for _ in 1 2 3 4 5; do
    t0=$(date +%s.%N); post /v1/sweeps "$SWEEP" >/dev/null; t1=$(date +%s.%N)
    best=$(python3 -c "print(min($best, $t1 - $t0))")
  done
  echo "== Figure 4.3 sweep (301 points x 70 strides) over HTTP, $w worker(s): best of 5 = ${best} s"
  eval "sweep_$w=$best"
  stop
done
python3 -c "print(f'speed-up 2 vs 1 workers: {$sweep_1 / $sweep_2:.2f}x')"

start 2
POLE='{"load_mass": 15, "carrier_height": 1.6, "species": "kao_zhu", "pole": {"outer_diameter_mm": 32, "length": 3.2}}'
for label in uncached cached cached; do
  out=$(post /v1/pole-designs "$POLE")
  python3 - "$out" "$label" <<'PY'
import json, sys
from datetime import datetime
j = json.loads(sys.argv[1])
f = lambda s: datetime.fromisoformat(s.replace("Z", "+00:00"))
print(f"== pole design ({sys.argv[2]} K_max): {(f(j['finished_at']) - f(j['started_at'])).total_seconds() * 1000:.0f} ms of server time (job start to finish, ms resolution)")
PY
done
stop
