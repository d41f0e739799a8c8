#!/usr/bin/env bash
# One instance vs two on a shared PostgreSQL store: wall time of a
# 40 000-cell sweep (200 × 200, 25 strides a cell, 157 chunks of 256 cells).
#
#   bash benches/cluster.sh [BIN] [PG_ADMIN_URL]
#
# BIN defaults to target/release/biandan; PG_ADMIN_URL to $BIANDAN_TEST_PG_URL
# (bash .ci/run's throwaway server). Every configuration runs on this machine,
# so the instances share its cores: the figure is what splitting costs or gains
# for a fixed number of cores, not what a second machine would add.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/biandan}
ADMIN=${2:-${BIANDAN_TEST_PG_URL:?set BIANDAN_TEST_PG_URL or pass an admin URL}}
BASE=${ADMIN%/*}
SWEEP='{"model": {"preset": "ch4-energetics"}, "parameter": "suspension_stiffness",
  "range": {"start": 1000, "stop": 15000, "count": 200},
  "second": {"parameter": "suspension_damping", "range": {"start": 1, "stop": 200, "count": 200}},
  "transient_strides": 20, "measure_strides": 5}'
tmp=$(mktemp -d)
# servers are started inside $(…), a subshell: their pids go to a file
cleanup() { stop_all; rm -rf "$tmp"; }
trap cleanup EXIT

start() { # name args... → prints the address
  local name=$1; shift
  "$BIN" serve --listen 127.0.0.1:0 --data-dir "$tmp/$name" "$@" >"$tmp/$name.out" 2>"$tmp/$name.err" &
  echo $! >>"$tmp/pids"
  for _ in $(seq 200); do
    if grep -q "listening on" "$tmp/$name.out" 2>/dev/null; then
      sed -n 's/^listening on http:\/\///p' "$tmp/$name.out"; return
    fi
    sleep 0.05
  done
  echo "server $name did not start" >&2; cat "$tmp/$name.err" >&2; exit 1
}

fresh_db() { # → URL of a new database
  local db="biandan_bench_$(date +%s%N)"
  psql "$ADMIN" -qc "CREATE DATABASE $db" >/dev/null
  echo "$BASE/$db"
}

run() { # label addr → seconds from POST to succeeded
  python3 - "$1" "$2" "$SWEEP" <<'PY'
import json, sys, time, urllib.request
label, addr, body = sys.argv[1], sys.argv[2], sys.argv[3]
t0 = time.monotonic()
req = urllib.request.Request(f"http://{addr}/v1/sweeps", body.encode(), {"Content-Type": "application/json"})
job = json.load(urllib.request.urlopen(req))
while True:
    j = json.load(urllib.request.urlopen(f"http://{addr}/v1/jobs/{job['id']}"))
    if j["status"] in ("succeeded", "failed", "cancelled"):
        break
    time.sleep(0.05)
dt = time.monotonic() - t0
assert j["status"] == "succeeded", j
print(f"{label}: {dt:.2f} s ({len(j['result']['points'])} points)")
PY
}

stop_all() {
  [ -f "$tmp/pids" ] || return 0
  while read -r p; do
    kill "$p" 2>/dev/null || true
    while kill -0 "$p" 2>/dev/null; do sleep 0.05; done
  done <"$tmp/pids"
  rm -f "$tmp/pids"
}

echo "machine: $(nproc) cores; $("$BIN" --version)"
a=$(start whole --workers 2 --chunk-cells 40000); run "1 instance, SQLite, 2 workers, not split" "$a"; stop_all
a=$(start sqlite --workers 2); run "1 instance, SQLite, 2 workers" "$a"; stop_all
url=$(fresh_db); a=$(start pg1 --database-url "$url" --workers 2); run "1 instance, PostgreSQL, 2 workers" "$a"; stop_all
url=$(fresh_db)
a=$(start pga --database-url "$url" --workers 1 --instance-id a)
b=$(start pgb --database-url "$url" --workers 1 --instance-id b)
run "2 instances, PostgreSQL, 1 worker each" "$a"; stop_all
url=$(fresh_db)
a=$(start pgc --database-url "$url" --workers 2 --instance-id c)
b=$(start pgd --database-url "$url" --workers 2 --instance-id d)
run "2 instances, PostgreSQL, 2 workers each (4 on 2 cores)" "$a"; stop_all
