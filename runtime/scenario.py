"""Scenario files: what to simulate, with which inputs, for how long (docs/scenario-file.md)."""

from __future__ import annotations

import importlib
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from generator.schema import InputError, Map, read_document

Signal = Callable[[float], np.ndarray]

_TOP = ("vehicle", "backend", "integrator", "duration", "start_time", "step", "sample_every",
        "rtol", "atol", "gravity_N", "force_S", "torque_S", "damping", "initial", "output",
        "description")
_INITIAL = ("position", "quaternion", "velocity", "angular_rate_deg_s", "angles_deg",
            "rates_deg_s")
_DAMPING = ("default", "modes")
_OUTPUT = ("csv", "npz")


@dataclass
class Scenario:
    source: Path
    vehicle: Path
    backend: str = "c"
    integrator: str = "rk4"
    duration: float = 10.0
    t0: float = 0.0
    step: float = 0.01
    sample_every: int = 1
    rtol: float = 1e-9
    atol: float = 1e-12
    gravity_N: Signal = field(default=lambda t: np.zeros(3))
    force_S: Signal = field(default=lambda t: np.zeros(3))
    torque_S: Signal = field(default=lambda t: np.zeros(3))
    damping_default: float = 0.0  # C_theta [N m s/rad] for every mode not listed
    damping: dict[str, float] = field(default_factory=dict)  # per mode tag "<tank>_<i>"
    initial: dict[str, float] = field(default_factory=dict)  # state name -> value (SI)
    csv: Path | None = None
    npz: Path | None = None
    description: str = ""


def constant(v) -> Signal:
    arr = np.array(v, dtype=float)
    return lambda t: arr


def _signal(node: Map, key: str, base: Path) -> Signal:
    """A 3-vector input: a constant list, or {python: "module:function"} of time."""
    raw = node.get(key)
    if raw is None:
        return constant([0.0, 0.0, 0.0])
    if isinstance(raw, dict):
        sub = node.mapping(key, ("python",), ("python",))
        ref = sub.string("python")
        fn = _python_callable(sub, "python", ref, base)
        return lambda t: np.asarray(fn(t), dtype=float).reshape(3)
    return constant(node.vec3(key))


def _python_callable(node: Map, key: str, ref: str, base: Path) -> Callable:
    mod_name, _, fn_name = ref.partition(":")
    if not mod_name or not fn_name:
        node.fail(key, ref, "'module:function' (module relative to the scenario folder)")
    if str(base) not in sys.path:
        sys.path.insert(0, str(base))
    try:
        module = importlib.import_module(mod_name)
    except Exception as exc:  # any import failure is the user's module
        node.fail(key, ref, f"an importable module ({type(exc).__name__}: {exc})")
    fn = getattr(module, fn_name, None)
    if not callable(fn):
        node.fail(key, ref, f"a function {fn_name!r} in module {mod_name!r}")
    return fn


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    file = str(path)
    doc = Map(file, "", read_document(path, file), _TOP, ("vehicle",))
    base = path.resolve().parent
    vehicle = (base / doc.string("vehicle")).resolve()
    if not vehicle.is_file():
        doc.fail("vehicle", doc.get("vehicle"), "an existing vehicle file (relative to the "
                 "scenario file)")
    sc = Scenario(source=path, vehicle=vehicle)
    sc.description = doc.string("description", "")
    sc.backend = doc.choice("backend", ("c", "casadi"), "c")
    sc.integrator = doc.choice("integrator", ("rk4", "adaptive"), "rk4")
    sc.duration = doc.number("duration", 10.0, positive=True)
    sc.t0 = doc.number("start_time", 0.0)
    sc.step = doc.number("step", 0.01, positive=True)
    sc.sample_every = doc.integer("sample_every", 1, 10**9, default=1)
    sc.rtol = doc.number("rtol", 1e-9, positive=True)
    sc.atol = doc.number("atol", 1e-12, positive=True)
    sc.gravity_N = _signal(doc, "gravity_N", base)
    sc.force_S = _signal(doc, "force_S", base)
    sc.torque_S = _signal(doc, "torque_S", base)

    damp = doc.mapping("damping", _DAMPING)
    if damp is not None:
        sc.damping_default = damp.number("default", 0.0, nonnegative=True)
        modes = damp.get("modes")
        if modes is not None:
            if not isinstance(modes, dict):
                damp.fail("modes", modes, "a mapping of mode tag (<tank>_<i>) to C_theta")
            mm = Map(file, damp.field("modes"), modes, tuple(modes))
            sc.damping = {k: mm.number(k, nonnegative=True) for k in modes}

    ini = doc.mapping("initial", _INITIAL)
    if ini is not None:
        sc.initial = _initial(ini)
    out = doc.mapping("output", _OUTPUT)
    if out is not None:
        for key in _OUTPUT:
            if out.get(key) is not None:
                setattr(sc, key, (base / out.string(key)).resolve())
    return sc


def _initial(ini: Map) -> dict[str, float]:
    vals: dict[str, float] = {}
    for key, prefix in (("position", "r_SN_N"), ("velocity", "v_SN_S")):
        if ini.get(key) is not None:
            for c, v in zip("xyz", ini.vec3(key), strict=True):
                vals[f"{prefix}_{c}"] = v
    if ini.get("angular_rate_deg_s") is not None:
        for c, v in zip("xyz", ini.vec3("angular_rate_deg_s"), strict=True):
            vals[f"omega_SN_S_{c}"] = math.radians(v)
    if ini.get("quaternion") is not None:
        q = ini.numbers("quaternion", 4)
        n = math.sqrt(sum(v * v for v in q))
        if abs(n - 1.0) > 1e-6:
            ini.fail("quaternion", list(q), "a unit quaternion (|q| = 1 within 1e-6)")
        for i, v in enumerate(q):
            vals[f"q_SN_{i}"] = v / n
    for key, prefix, limit in (("angles_deg", "theta", 90.0), ("rates_deg_s", "dtheta", None)):
        raw = ini.get(key)
        if raw is None:
            continue
        if not isinstance(raw, dict):
            ini.fail(key, raw, "a mapping of mode tag (<tank>_<i>) to [y, z]")
        node = Map(ini.file, ini.field(key), raw, tuple(raw))
        for tag in raw:
            ay, az = node.numbers(tag, 2)
            if limit is not None and abs(az) >= limit:
                node.fail(tag, [ay, az], "|theta_z| < 90 deg (joint singularity)")
            vals[f"{prefix}_y_{tag}"] = math.radians(ay)
            vals[f"{prefix}_z_{tag}"] = math.radians(az)
    return vals


def check_against_model(sc: Scenario, model) -> None:
    """Names in the scenario must exist in the model (mode tags, state names)."""
    tags = {n[len("theta_y_"):] for n in model.states if n.startswith("theta_y_")}
    for tag in sc.damping:
        if tag not in tags:
            raise InputError(str(sc.source), f"damping.modes.{tag}", repr(tag),
                             f"a mode tag of {model.name}: {', '.join(sorted(tags)) or 'none'}")
    for name in sc.initial:
        if name not in model.states:
            tag = name.split("_", 2)[-1]
            key = "rates_deg_s" if name.startswith("dtheta_") else "angles_deg"
            raise InputError(str(sc.source), f"initial.{key}.{tag}", repr(tag),
                             f"a mode tag of {model.name}: {', '.join(sorted(tags)) or 'none'}")
