#!/usr/bin/env bash
# Runs the SciPy peer and the Rust core on the same model in one run and prints
# the per-stride ratio; checks that both agree on the state after 20 strides.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x benches/.venv/bin/python ]; then
  python3 -m venv benches/.venv
  benches/.venv/bin/pip install --quiet --disable-pip-version-check 'numpy==2.2.6' 'scipy==1.15.3'
fi
cargo build --release --quiet --example peer_strides
rust=$(./target/release/examples/peer_strides 20)
py=$(benches/.venv/bin/python benches/scipy_peer.py 20)
echo "rust:  $rust"
echo "scipy: $py"
benches/.venv/bin/python - "$rust" "$py" <<'PY'
import json, sys
r, p = json.loads(sys.argv[1]), json.loads(sys.argv[2])
diff = max(abs(a - b) for a, b in zip(r["section"], p["section"]))
print(f"state after 20 strides differs by {diff:.2e} (max abs over [v, δ, y_u, ẏ_u])")
print(f"per stride: rust {r['us_per_stride']:.2f} µs, scipy {p['us_per_stride']:.0f} µs, ratio {p['us_per_stride'] / r['us_per_stride']:.0f}x")
assert diff < 1e-6, "the two disagree"
PY
