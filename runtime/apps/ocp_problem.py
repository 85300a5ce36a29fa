"""The optimal-control problem file of `slosh optimize` (docs/optimal-control.md): parsed and
validated into an `OcpProblem`; a bad entry is one InputError (file, field, value, expected)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from slosh.generator.schema import InputError, read_document, show

__all__ = ["OcpProblem", "load_problem", "problem_from_document"]

TOP = ("name", "description", "scenario", "gravity_mu", "model", "target", "objective",
       "constraints", "grid", "solver", "warm_start", "output")


@dataclass
class OcpProblem:
    source: Path
    name: str
    scenario: Path
    description: str = ""
    gravity_mu: float | None = None  # m^3/s^2: central gravity at the F_S origin; None: uniform
    gravity_N: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s^2 when gravity_mu is None
    slosh: bool = True  # False: every pendulum frozen (the rigid variant's mass distribution)
    modes_per_tank: int = 1  # modes kept per tank holding liquid
    site_N: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, target of the F_S origin
    touchdown_speed: float = 1.0  # m/s, downwards along the site's vertical
    max_tilt_deg: float = 2.0  # x_S from the site vertical at touchdown
    max_final_rate_deg_s: float = 1.0  # |omega_SN_S| components at touchdown
    w_propellant: float = 1.0  # per kg
    w_time: float = 0.0  # per s
    w_smooth: float = 1e-3  # per (command unit / s)^2 s
    pendulum_deg: float | None = 5.0  # bound of every kept pendulum's rod angle; None: free
    throttle: tuple[float, float] | None = None  # None: the engine's throttle range
    tvc_deg: float | None = None  # None: the engine's gimbal limit
    tvc_rate_deg_s: float = 10.0
    throttle_rate: float = 0.5  # per s
    rate_deg_s: float = 10.0  # |omega_SN_S| components along the path
    glide_slope_deg: float | None = None  # minimum elevation above the site's horizon
    intervals: int = 60
    degree: int = 3  # Gauss-Legendre collocation points per interval (order 2 degree)
    coarse_intervals: int | None = None  # solve on this coarse grid (degree 3) first
    duration: tuple[float, float] = (20.0, 400.0)  # s, bounds of the free final time
    fixed_duration: float | None = None
    tol: float = 1e-6
    max_iter: int = 1000
    hessian: str = "exact"
    # "scenario": its recorded closed-loop flight; "rigid": the rigid variant's solution from
    # that flight; "none": a straight line
    warm_start: str = "scenario"
    output: Path | None = None
    extra: dict = field(default_factory=dict)

    def with_bound(self, deg: float | None) -> OcpProblem:
        return replace(self, pendulum_deg=deg)


def load_problem(path: str | Path) -> OcpProblem:
    path = Path(path)
    return problem_from_document(read_document(path, str(path)), path)


class _Node:
    def __init__(self, file: str, where: str, data, allowed: tuple[str, ...]):
        self.file, self.where, self.data = file, where, data
        if not isinstance(data, dict):
            raise InputError(file, where or "(top)", show(data), "a mapping")
        for k in data:
            if k not in allowed:
                raise InputError(file, self.field(str(k)), show(k),
                                 f"one of: {', '.join(allowed)}")

    def field(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, value, expected: str):
        raise InputError(self.file, self.field(key), show(value), expected)

    def sub(self, key: str, allowed: tuple[str, ...]) -> _Node:
        return _Node(self.file, self.field(key), self.data.get(key) or {}, allowed)

    def number(self, key: str, default, lo=-math.inf, hi=math.inf, strict_lo=False):
        v = self.data.get(key, default)
        if v is None:
            return None
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if ok:
            ok = (v > lo if strict_lo else v >= lo) and v <= hi
        if not ok:
            rng = f"{'>' if strict_lo else '>='} {lo:g}" + (f" and <= {hi:g}" if hi < math.inf
                                                            else "")
            self.fail(key, v, f"a finite number {rng}")
        return float(v)

    def vec(self, key: str, n: int, default=None):
        v = self.data.get(key, default)
        if v is None:
            return None
        if (not isinstance(v, (list, tuple)) or len(v) != n or not all(
                isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
                for a in v)):
            self.fail(key, v, f"a list of {n} finite numbers")
        return tuple(float(a) for a in v)

    def choice(self, key: str, default: str, options: tuple[str, ...]) -> str:
        v = self.data.get(key, default)
        if v not in options:
            self.fail(key, v, f"one of: {', '.join(options)}")
        return str(v)


def problem_from_document(doc, path: str | Path) -> OcpProblem:
    path = Path(path)
    file = str(path)
    top = _Node(file, "", doc, TOP)
    base = path.parent
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
        top.fail("name", name, "a name of letters, digits, '_' and '-'")
    sc = doc.get("scenario")
    if not isinstance(sc, str):
        top.fail("scenario", sc, "the path of a scenario file (start state, vehicle, loads)")
    scenario = (base / sc).resolve()
    if not scenario.is_file():
        top.fail("scenario", sc, "an existing scenario file (relative to the problem file)")
    pr = OcpProblem(source=path, name=name, scenario=scenario,
                    description=str(doc.get("description", "")))
    pr.gravity_mu = top.number("gravity_mu", None, 0.0, strict_lo=True)
    m = top.sub("model", ("slosh", "modes_per_tank", "gravity_N"))
    sl = m.data.get("slosh", True)
    if not isinstance(sl, bool):
        m.fail("slosh", sl, "true or false")
    pr.slosh = sl
    pr.modes_per_tank = int(m.number("modes_per_tank", 1, 1, 3))
    if pr.gravity_mu is None:
        pr.gravity_N = m.vec("gravity_N", 3, (0.0, 0.0, 0.0))
    t = top.sub("target", ("site_N", "touchdown_speed", "max_tilt_deg", "max_rate_deg_s"))
    site = t.vec("site_N", 3)
    if site is None:
        t.fail("site_N", None, "the landing site [x, y, z] in N [m]")
    pr.site_N = site
    pr.touchdown_speed = t.number("touchdown_speed", 1.0, 0.0)
    pr.max_tilt_deg = t.number("max_tilt_deg", 2.0, 0.0, 90.0, strict_lo=True)
    pr.max_final_rate_deg_s = t.number("max_rate_deg_s", 1.0, 0.0, strict_lo=True)
    o = top.sub("objective", ("propellant", "time", "smoothness"))
    pr.w_propellant = o.number("propellant", 1.0, 0.0)
    pr.w_time = o.number("time", 0.0, 0.0)
    pr.w_smooth = o.number("smoothness", 1e-3, 0.0)
    if pr.w_propellant == 0.0 and pr.w_time == 0.0:
        o.fail("propellant", 0.0, "a positive weight on propellant or time")
    c = top.sub("constraints", ("pendulum_deg", "throttle", "tvc_deg", "tvc_rate_deg_s",
                                "throttle_rate", "rate_deg_s", "glide_slope_deg"))
    pr.pendulum_deg = c.number("pendulum_deg", 5.0, 0.0, 89.0, strict_lo=True)
    thr = c.vec("throttle", 2)
    if thr is not None and not (0.0 < thr[0] <= thr[1] <= 1.0):
        c.fail("throttle", list(thr), "[low, high] with 0 < low <= high <= 1")
    pr.throttle = thr
    pr.tvc_deg = c.number("tvc_deg", None, 0.0, 90.0)
    pr.tvc_rate_deg_s = c.number("tvc_rate_deg_s", 10.0, 0.0, strict_lo=True)
    pr.throttle_rate = c.number("throttle_rate", 0.5, 0.0, strict_lo=True)
    pr.rate_deg_s = c.number("rate_deg_s", 10.0, 0.0, strict_lo=True)
    pr.glide_slope_deg = c.number("glide_slope_deg", None, 0.0, 89.0)
    g = top.sub("grid", ("intervals", "degree", "coarse_intervals", "duration"))
    pr.intervals = int(g.number("intervals", 60, 2, 2000))
    pr.degree = int(g.number("degree", 3, 1, 9))
    ci = g.number("coarse_intervals", None, 2, 2000)
    pr.coarse_intervals = int(ci) if ci is not None else None
    dur = g.data.get("duration", [20.0, 400.0])
    if isinstance(dur, (int, float)) and not isinstance(dur, bool):
        pr.fixed_duration = g.number("duration", None, 0.0, strict_lo=True)
        pr.duration = (pr.fixed_duration, pr.fixed_duration)
    else:
        d = g.vec("duration", 2)
        if not (0.0 < d[0] < d[1]):
            g.fail("duration", list(d), "[shortest, longest] in s, 0 < shortest < longest, "
                   "or one number (a fixed final time)")
        pr.duration = d
    s = top.sub("solver", ("tol", "max_iter", "hessian"))
    pr.tol = s.number("tol", 1e-6, 0.0, 1.0, strict_lo=True)
    pr.max_iter = int(s.number("max_iter", 1000, 1, 100000))
    pr.hessian = s.choice("hessian", "exact", ("exact", "limited-memory"))
    pr.warm_start = top.choice("warm_start", "scenario", ("scenario", "rigid", "none"))
    out = doc.get("output")
    if out is not None:
        if not isinstance(out, str):
            top.fail("output", out, "a folder path")
        pr.output = Path(out)
    return pr
