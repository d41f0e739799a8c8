#!/usr/bin/env bash
# Overload: open-loop load at 150 % of the measured job capacity for 30 s on loopback.
#   usage: tests/overload/run.sh path/to/biandan path/to/loadgen
# Asserts: POSTs answer only 202 or 503 (and some 503: the queue did fill); GET
# /v1/jobs/{id} p99 < 50 ms during the overload; resident memory grows < 10 %;
# 5–10 s after the load the GET p99 (500 requests) is back to normal (≤ max(2 ×
# the idle p99 over as many requests, idle p99 + 5 ms)). Prints the figures; exits non-zero on a miss.
set -euo pipefail
bin="$1"
loadgen="$2"
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
base="http://127.0.0.1:$port"
data="$(mktemp -d)"
"$bin" serve --listen "127.0.0.1:$port" --data-dir "$data" --workers 2 \
  --queue-capacity 64 --log-format json >"$data/server.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; rm -rf "$data"' EXIT
for _ in $(seq 100); do
  curl -fsS "$base/healthz" >/dev/null 2>&1 && break
  sleep 0.1
done
# One job: 2010 strides of the kram preset (about 30 ms of one core here), as a
# one-point sweep so its result is small: the memory check is about the server, not
# about how glibc recycles 600 KB result strings.
job='{"model": {"preset": "kram-poles"}, "parameter": "suspension_stiffness", "values": [525], "transient_strides": 2000, "measure_strides": 10}'
rss() { awk '/VmRSS/ {print $2}' "/proc/$pid/status"; }
idle() {
  curl -fsS "$base/v1/jobs?status=queued&limit=1" | python3 -c 'import json,sys; sys.exit(0 if not json.load(sys.stdin)["jobs"] else 1)' &&
    curl -fsS "$base/v1/jobs?status=running&limit=1" | python3 -c 'import json,sys; sys.exit(0 if not json.load(sys.stdin)["jobs"] else 1)'
}
drain() { for _ in $(seq 600); do idle && return 0; sleep 0.1; done; echo "queue did not drain"; exit 1; }

# Jobs per second finished between two wall-clock times (s since the epoch).
finished_per_s() {
  python3 - "$base" "$1" "$2" <<'PY'
import json, sys, urllib.request
from datetime import datetime
t = lambda s: datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()
base, a, b = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
n, cursor = 0, None
while True:
    url = f"{base}/v1/jobs?kind=sweep&status=succeeded&limit=200" + (f"&cursor={cursor}" if cursor else "")
    page = json.load(urllib.request.urlopen(url))
    n += sum(a <= t(j["finished_at"]) <= b for j in page["jobs"])
    cursor = page["next_cursor"]
    if not cursor or all(t(j["finished_at"]) < a for j in page["jobs"]):
        break
print(f"{n / (b - a):.1f}")
PY
}

echo "== capacity, first estimate: 60 jobs at once, 2 workers"
"$loadgen" --url "$base/v1/sweeps" --method POST --body "$job" --rate 2000 --duration 0.03 >"$data/cap.json"
drain
# Throughput while the workers were busy: jobs finished per second between the
# first and the last finish.
capacity=$(curl -fsS "$base/v1/jobs?kind=sweep&limit=200" | python3 -c '
import json, sys
from datetime import datetime
t = lambda s: datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()
done = sorted(t(j["finished_at"]) for j in json.load(sys.stdin)["jobs"] if j["status"] == "succeeded")
print(f"{(len(done) - 1) / (done[-1] - done[0]):.1f}")')
echo "first estimate $capacity jobs/s"

echo "== warm-up and capacity: POST at twice that for 10 s (the queue stays full; the"
echo "   allocator and SQLite's page cache reach their working size)"
t0=$(date +%s.%N)
"$loadgen" --url "$base/v1/sweeps" --method POST --body "$job" --rate "$(python3 -c "print(2 * $capacity)")" --duration 10 >"$data/warm.json"
t1=$(date +%s.%N)
rss_fresh_max=$(rss)
drain
# Saturated throughput, from 2 s in (the queue full) to the end of the warm-up.
capacity=$(finished_per_s "$(python3 -c "print($t0 + 2)")" "$t1")
rate=$(python3 -c "print(round(1.5 * $capacity, 1))")
# The job polled: a one-stride simulation (a small answer, as a client polling its job sees).
id=$(curl -fsS -X POST -H 'content-type: application/json' -H 'Prefer: wait=10' \
  -d '{"strides": 1}' "$base/v1/simulations" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
echo "capacity $capacity jobs/s; overload rate $rate POST/s"

echo "== idle GET /v1/jobs/{id}, 100/s for 5 s"
"$loadgen" --url "$base/v1/jobs/$id" --rate 100 --duration 5 >"$data/idle.json"
rss0=$(rss)

# The saturated throughput depends on the offered load (rejecting a POST costs
# less than the warm-up's 2× flood), so the capacity measured there can be low:
# when the jobs served during the overload show that the offered rate was under
# 145 % of them, the overload runs again (at most twice more) at 1.65 × that rate,
# and at least 1.15 × the last one: the jobs served rise with the load offered, so
# 1.5 × could land under 145 % again (seen: 141 %, then 136 %, then 164 %).
for attempt in 1 2 3; do
# the baseline of the attempt that counts: an earlier, under-loaded attempt is
# one more warm-up, and its growth is not this attempt's
[ "$attempt" = 1 ] || rss0=$(rss)
echo "== overload: POST at $rate/s and GET at 100/s for 30 s"
t2=$(date +%s.%N)
"$loadgen" --url "$base/v1/sweeps" --method POST --body "$job" --rate "$rate" --duration 30 >"$data/post.json" &
lp=$!
"$loadgen" --url "$base/v1/jobs/$id" --rate 100 --duration 30 >"$data/get.json" &
lg=$!
rssmax=$rss0
while kill -0 $lp 2>/dev/null || kill -0 $lg 2>/dev/null; do
  r=$(rss); [ "$r" -gt "$rssmax" ] && rssmax=$r
  sleep 0.5
done
wait $lp
wait $lg
t3=$(date +%s.%N)

echo "== after: GET at 100/s for 5 s, then 5 s more (the settled window)"
"$loadgen" --url "$base/v1/jobs/$id" --rate 100 --duration 5 >"$data/after.json"
"$loadgen" --url "$base/v1/jobs/$id" --rate 100 --duration 5 >"$data/settled.json"
r=$(rss); [ "$r" -gt "$rssmax" ] && rssmax=$r
rss1=$(rss)
drain
served=$(finished_per_s "$(python3 -c "print($t2 + 2)")" "$t3")
echo "served during the overload: $served jobs/s; offered $rate POST/s ($(python3 -c "print(round(100 * $rate / $served))") % of it)"
if python3 -c "import sys; sys.exit(0 if $rate >= 1.45 * $served else 1)" || [ "$attempt" = 3 ]; then
  break
fi
rate=$(python3 -c "print(round(max(1.65 * $served, 1.15 * $rate), 1))")
echo "   under 145 %: again at $rate POST/s"
done

python3 - "$data" "$served" "$rate" "$rss0" "$rssmax" "$rss1" "$rss_fresh_max" <<'PY'
import json, sys
d, served, rate, rss0, rssmax, rss1, rss_warm = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), *map(int, sys.argv[4:])
load = lambda n: json.load(open(f"{d}/{n}.json"))
idle, post, get, after, settled = (load(n) for n in ("idle", "post", "get", "after", "settled"))
normal = max(2 * idle["p99_ms"], idle["p99_ms"] + 5)
print(f"idle GET: p50 {idle['p50_ms']:.2f} ms, p99 {idle['p99_ms']:.2f} ms")
print(f"overload POST ({post['sent']} sent at {post['rate']}/s): status {post['status']}, errors {post['errors']}, p99 {post['p99_ms']:.2f} ms")
print(f"overload GET ({get['sent']} sent): status {get['status']}, errors {get['errors']}, p50 {get['p50_ms']:.2f} ms, p99 {get['p99_ms']:.2f} ms, max {get['max_ms']:.2f} ms")
print("after GET p99 per second, 0–5 s:", [w["p99_ms"] for w in after["windows"]], "5–10 s:", [w["p99_ms"] for w in settled["windows"]])
print(f"settled GET (5–10 s after, {settled['sent']} sent): p99 {settled['p99_ms']:.2f} ms (normal ≤ {normal:.2f} ms)")
growth = (rssmax - rss0) / rss0
print(f"RSS: {rss_warm} kB after the warm-up, {rss0} kB before the 30 s, {rssmax} kB at most, {rss1} kB after: growth {100 * growth:.1f} %")
fails = []
if rate < 1.45 * served:
    fails.append(f"offered {rate} POST/s, under 145 % of the {served} jobs/s served: not 150 % of capacity")
if set(post["status"]) - {"202", "503"} or post["errors"]:
    fails.append(f"POST answers other than 202/503: {post['status']}, errors {post['errors']} {post.get('error_kinds')}")
if "503" not in post["status"]:
    fails.append("the queue never filled (no 503): not an overload")
if set(get["status"]) - {"200"} or get["errors"]:
    fails.append(f"GET answers other than 200: {get['status']}, errors {get['errors']} {get.get('error_kinds')}")
if get["p99_ms"] >= 50:
    fails.append(f"GET p99 {get['p99_ms']:.2f} ms ≥ 50 ms")
if growth >= 0.10:
    fails.append(f"RSS grew {100 * growth:.1f} % ≥ 10 %")
# the p99 of the 500 requests 5–10 s after the load against that of the 500
# idle ones: the same statistic over the same count (a per-second p99 is the
# second-slowest of 100, and one scheduler hiccup failed it)
if settled["sent"] == 0 or set(settled["status"]) - {"200"} or settled["errors"] or settled["p99_ms"] > normal:
    fails.append(f"GET p99 not back to normal 5–10 s after the load: {settled['p99_ms']:.2f} ms > {normal:.2f} ms")
for f in fails:
    print("FAIL:", f)
print("overload:", "ok" if not fails else "FAILED")
sys.exit(1 if fails else 0)
PY
