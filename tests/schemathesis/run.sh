#!/usr/bin/env bash
# Schema fuzzing: schemathesis (pinned 4.x, in a venv) against a live debug server
# started from the given binary, from the committed openapi/openapi.json, all checks,
# every operation, at least 200 examples each. Exits non-zero on any failure.
#   usage: tests/schemathesis/run.sh path/to/biandan [max-examples]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
examples="${2:-200}"
venv="$root/.ci/.venv-st"
if [ ! -x "$venv/bin/schemathesis" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check 'schemathesis==4.32.5'
fi
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
data="$(mktemp -d)"
# A big queue so that a thousand accepted jobs never answer 503; short job limit so
# that the fuzzed jobs don't hold the CPU; one worker for the same reason.
"$bin" serve --listen "127.0.0.1:$port" --data-dir "$data" --workers 1 \
  --queue-capacity 100000 --job-time-limit 5 --max-wait 1 >"$data/server.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; rm -rf "$data"' EXIT
for _ in $(seq 100); do
  curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break
  sleep 0.1
done
cd "$here"
# All checks but one: `use_after_free` expects 404 after a DELETE, but DELETE
# /v1/jobs/{id} cancels the job (API.md) and the cancelled job stays readable with
# status "cancelled" — by contract, not a leak.
PYTHONPATH="$here" SCHEMATHESIS_HOOKS=hooks "$venv/bin/schemathesis" --no-color run \
  "$root/openapi/openapi.json" --url "http://127.0.0.1:$port" \
  --checks all --exclude-checks use_after_free --max-examples "$examples" --seed 20261213
