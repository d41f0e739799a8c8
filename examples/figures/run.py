#!/usr/bin/env python3
"""Posts every request in examples/figures/ to a running biandan server and saves
the JSON result, the CSV and the SVG plot(s) of each in an output folder.

    python3 examples/figures/run.py [--server http://127.0.0.1:8080] [--out figures-out]

Uses only the standard library."""
import argparse
import json
import pathlib
import time
import urllib.error
import urllib.request

PLOTS = {
    "fig-4.3-4.8-ch4-sweep-k": ["avg_speed", "stride_frequency_rad_s", "load_amplitude", "body_amplitude", "peak_load_force", "stance_power_mean"],
    "fig-6.2-6.3-velocity-control-vs-constant": ["avg_speed", "stride_frequency_rad_s"],
    "fig-6.2-constant": ["avg_speed"],
    "fig-6.4-6.5-damping": ["stride_frequency_rad_s", "peak_load_force"],
    "fig-7.15-peak-force-vs-k": ["peak_load_force"],
    "fig-5.4-single-mass-torque": [None, "multipliers"],
    "beyond-peak-force-k-b": ["peak_load_force"],
    "beyond-peak-force-k-m": ["peak_load_force"],
}


def call(url, data=None, headers=None):
    req = urllib.request.Request(url, data=data, headers=headers or {})
    with urllib.request.urlopen(req, timeout=120) as r:
        return r.status, r.read()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", default="http://127.0.0.1:8080")
    ap.add_argument("--out", default="figures-out")
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    here = pathlib.Path(__file__).parent
    for spec_file in sorted(here.glob("*.json")):
        name = spec_file.stem
        spec = json.loads(spec_file.read_text())
        t0 = time.time()
        _, body = call(args.server + spec["route"], json.dumps(spec["body"]).encode(),
                       {"content-type": "application/json", "prefer": "wait=60"})
        job = json.loads(body)
        while job["status"] in ("queued", "running"):
            time.sleep(0.5)
            job = json.loads(call(f"{args.server}/v1/jobs/{job['id']}")[1])
        (out / f"{name}.json").write_text(json.dumps(job, indent=1))
        if job["status"] != "succeeded":
            print(f"{name}: {job['status']} {job.get('error')}")
            continue
        for ys in PLOTS.get(name, [None]):
            q = f"?y={ys}" if ys else ""
            try:
                _, svg = call(f"{args.server}/v1/jobs/{job['id']}/plot.svg{q}")
                (out / f"{name}{'-' + ys if ys else ''}.svg").write_bytes(svg)
            except urllib.error.HTTPError:
                pass
        try:
            _, csv = call(f"{args.server}/v1/jobs/{job['id']}/result.csv")
            (out / f"{name}.csv").write_bytes(csv)
        except urllib.error.HTTPError:
            pass
        print(f"{name}: {time.time() - t0:.2f} s")


if __name__ == "__main__":
    main()
