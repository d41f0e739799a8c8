"""The SciPy peer of the biandan core: the same model (MODEL.md), the same events,
solve_ivp with DOP853 at rtol = atol = 1e-9, phase by phase.

Prints JSON: the touchdown state after N strides and the time per stride."""
import json
import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

m, M, k, c, l0 = 78.8, 15.0, 14500.0, 950.0, 1.0
beta = math.radians(65.0)
K, B, g = 525.0, 1.77, 9.81
gain, vt = 1100.0, 3.0
y_td = l0 * math.sin(beta)
foot = l0 * math.cos(beta)
RTOL = ATOL = 1e-9


def stance(t, s):
    x, y, vx, vy, yu, vyu = s
    dx = x - foot
    l = math.sqrt(dx * dx + y * y)
    sin, cos = y / l, -dx / l
    ldot = (dx * vx + y * vy) / l
    tau = gain * (vt - vx)
    ft = tau / l
    fl = k * (l0 - l) - c * ldot
    fv = K * (yu - y) + B * (vyu - vy)
    return [vx, vy, (ft * sin - fl * cos) / m, (fl * sin + ft * cos + fv) / m - g, vyu, -fv / M - g]


def flight(t, s):
    x, y, vx, vy, yu, vyu = s
    fv = K * (yu - y) + B * (vyu - vy)
    return [vx, vy, 0.0, fv / m - g, vyu, -fv / M - g]


def liftoff(t, s):
    x, y, vx, vy, yu, vyu = s
    dx = x - foot
    l = math.sqrt(dx * dx + y * y)
    sin, cos = y / l, -dx / l
    ldot = (dx * vx + y * vy) / l
    tau = gain * (vt - vx)
    return (k * (l0 - l) - c * ldot) * sin + tau / l * cos


liftoff.terminal = True
liftoff.direction = -1


def touchdown(t, s):
    return s[1] - y_td


touchdown.terminal = True
touchdown.direction = -1


def section(s):
    v = math.hypot(s[2], s[3])
    return [v, math.atan2(-s[3], s[2]), s[4], s[5]]


def run(strides):
    v0, d0 = 3.0, math.radians(10.6)
    s = [0.0, y_td, v0 * math.cos(d0), -v0 * math.sin(d0), y_td - M * g / K, -v0 * math.sin(d0)]
    t = 0.0
    for _ in range(strides):
        r = solve_ivp(stance, (t, t + 5.0), s, method="DOP853", rtol=RTOL, atol=ATOL, events=liftoff)
        t, s = r.t_events[0][0], r.y_events[0][0]
        r = solve_ivp(flight, (t, t + 5.0), s, method="DOP853", rtol=RTOL, atol=ATOL, events=touchdown)
        t, s = r.t_events[0][0], list(r.y_events[0][0])
        z = section(s)
        # re-centre as the Rust core does, and snap to the section
        s = [0.0, y_td, z[0] * math.cos(z[1]), -z[0] * math.sin(z[1]), z[2], z[3]]
    return section(s), t


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    run(1)  # warm up
    t0 = time.perf_counter()
    z, t = run(n)
    dt = time.perf_counter() - t0
    print(json.dumps({"strides": n, "section": z, "time": t, "us_per_stride": dt * 1e6 / n, "numpy": np.__version__}))
