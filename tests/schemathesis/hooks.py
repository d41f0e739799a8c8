"""Schemathesis hooks for biandan.

JSON Schema cannot say "measure_strides ≤ strides" or "wall ≤ D/2". The spec states
each such cross-field rule in words, and the server answers 422 naming the field.
Schemathesis, generating from the schema alone, will send requests that break one,
and its positive-data check would call the 422 a failure.

This hook drops such a failure only when (1) the answer is a 422 problem whose every
`errors[].field` is one of the rules listed below for that operation, and (2) the
request really breaks that rule, checked here again independently of the server.
Every other failure stands.
"""

import json
import re

import schemathesis

TORQUE_FIELDS = {"hip_torque.torque", "hip_torque.gain", "hip_torque.target_speed"}
# The torque law of each preset when the request gives none (MODEL.md, "Presets").
PRESET_LAW = {
    "kram-poles": "velocity_feedback",
    "ch4-energetics": "constant",
    "ch4-rigid": "constant",
    "ch5-stability": "constant",
}
LAW_FIELDS = {
    "constant": {"hip_torque.torque"},
    "velocity_feedback": {"hip_torque.gain", "hip_torque.target_speed"},
}
# Single-field rules of the model fields, for "is this value valid for the parameter".
FIELD_OK = {
    "body_mass": lambda v: v > 0,
    "load_mass": lambda v: v >= 0,
    "leg_stiffness": lambda v: v >= 0,
    "leg_damping": lambda v: v >= 0,
    "leg_length": lambda v: v > 0,
    "touchdown_angle_deg": lambda v: 0 < v < 90,
    "suspension_stiffness": lambda v: v >= 0,
    "suspension_damping": lambda v: v >= 0,
    "gravity": lambda v: v > 0,
    "hip_torque.torque": lambda v: True,
    "hip_torque.gain": lambda v: True,
    "hip_torque.target_speed": lambda v: v > 0,
    "initial.speed": lambda v: v > 0,
    "initial.angle_deg": lambda v: -90 < v < 90,
}


def obj(x):
    return x if isinstance(x, dict) else {}


def law(body):
    model = obj(body.get("model"))
    ht = obj(model.get("hip_torque"))
    return ht.get("law") or PRESET_LAW[model.get("preset") or "kram-poles"]


def wrong_law(body, name):
    return name in TORQUE_FIELDS and name not in LAW_FIELDS[law(body)]


def load_mass(body):
    model = obj(body.get("model"))
    if model.get("load_mass") is not None:
        return model["load_mass"]
    return 15.0  # every preset carries 15 kg


def grid_len(axis):
    if axis.get("values") is not None:
        return len(axis["values"])
    if axis.get("range") is not None:
        return axis["range"]["count"]
    return None


def simulations(b, f):
    if f == "measure_strides":
        strides = b.get("strides") or 20
        m = b.get("measure_strides")
        return m is not None and m > strides
    return False


def continuations(b, f):
    p, r = b["parameter"], b["range"]
    if f == "parameter":
        return wrong_law(b, p)
    if f == "range.stop" and r["start"] == r["stop"]:
        return True
    if f in ("range.start", "range.stop"):
        return not FIELD_OK[p](r[f.split(".")[1]])
    if f == "step":
        return abs(r["stop"] - r["start"]) / b["step"] > 5000
    m = re.fullmatch(r"seeds\[(\d+)\]\.value", f)
    if m:
        v = b["seeds"][int(m.group(1))]["value"]
        lo, hi = min(r["start"], r["stop"]), max(r["start"], r["stop"])
        return not (lo <= v <= hi) or not FIELD_OK.get(p, lambda _: True)(v)
    return False


def sweeps(b, f):
    second = obj(b.get("second"))
    if f == "parameter":
        return wrong_law(b, b["parameter"])
    if f == "second.parameter":
        return second.get("parameter") == b["parameter"] or wrong_law(b, second["parameter"])
    if f == "values":
        return (b.get("values") is None) == (b.get("range") is None)
    if f == "second.values":
        return (second.get("values") is None) == (second.get("range") is None)
    if f == "second":
        n1, n2 = grid_len(b), grid_len(second)
        return n1 is not None and n2 is not None and n1 * n2 > 40000
    return False


def basins(b, f):
    nx, ny = b["resolution"]
    if f == "resolution":
        return nx * ny > 40000
    if f in ("x.field", "y.field"):
        axis = b[f[0]]["field"]
        if axis in ("load_height", "load_velocity") and load_mass(b) == 0:
            return True
        return f == "y.field" and b["x"]["field"] == b["y"]["field"]
    if f in ("x.range", "y.range"):
        r = b[f[0]]["range"]
        return not r["start"] < r["stop"]
    return False


def pole_designs(b, f):
    species = b.get("species") or "kao_zhu"
    custom = species == "custom"
    m = obj(b.get("material"))
    wall = obj(b.get("wall"))
    pole = obj(b.get("pole"))
    if f == "material.elastic_modulus_range":
        rng = m.get("elastic_modulus_range")
        return rng is not None and (m.get("elastic_modulus") is not None or rng[0] > rng[1])
    if f == "material.elastic_modulus":
        return custom and m.get("elastic_modulus") is None and m.get("elastic_modulus_range") is None
    if f in ("material.ultimate_strength", "material.density"):
        return custom and m.get(f.split(".")[1]) is None
    if f == "wall":
        given = tuple(wall.get(k) is not None for k in ("thickness_mm", "slope", "intercept_mm"))
        return given not in ((True, False, False), (False, True, True), (False, False, False)) or (
            custom and given == (False, False, False)
        )
    if f == "diameter_range_mm":
        rng = b.get("diameter_range_mm")
        return (rng is None and custom) or (rng is not None and rng[0] > rng[1])
    if f == "pole.wall_thickness_mm":
        t = pole.get("wall_thickness_mm")
        # Unset: the species' or the request's wall rule, which may not fit this D.
        return t is None or 2 * t > pole["outer_diameter_mm"]
    if f == "pole.tie_distance":
        a = pole.get("tie_distance")
        return a is not None and a > pole["length"] / 2
    return False


RULES = {
    "/v1/simulations": simulations,
    "/v1/continuations": continuations,
    "/v1/sweeps": sweeps,
    "/v1/basins": basins,
    "/v1/pole-designs": pole_designs,
}


@schemathesis.hook
def filter_failure(context, failure, case, response):
    """Keep the failure unless it is a 422 for a documented cross-field rule the request breaks."""
    if getattr(failure, "code", None) != "ST202" or response.status_code != 422:
        return True
    rule = RULES.get(case.path)
    if rule is None or not isinstance(case.body, dict):
        return True
    try:
        fields = [e["field"] for e in json.loads(response.content)["errors"]]
    except (ValueError, KeyError, TypeError):
        return True
    try:
        broken = bool(fields) and all(rule(case.body, f) for f in fields)
    except (KeyError, TypeError, ZeroDivisionError, IndexError):
        broken = False
    return not broken
