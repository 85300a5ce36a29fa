"""Engine "c": a prepared Simulation (runtime/core/simulate.py) run on the generated plant.

The step is the generated plant's (generated/<name>/<name>_plant.c, the same algorithm as the
Python loop, so the two agree to rounding: tests/test_fastloop.py); the stepping until the next
GNC update, suppression-window edge, sample or stop check is runtime/core/c/driver.c. Python
is entered only there, and through the plant's hook where the Python loop calls user code at
every stage (time signals given as functions, the environment) — unless the environment and
the stop condition declare a C form (`env.c_environment`, `stop.c_stop`: driver.c's built-in
models, checked against the Python functions at the start), as the shipped ones do; then the
loop runs in C from one GNC update or sample to the next.

The scenario maps onto the plant's vectors by name: commands and the GNC's extra force and
torque onto its inputs, damping, automatic suppression, CoM override and monitor onto its
settings; suppression windows become the plant's per-tank suppression requests, switched at
the windows' edges, with the ending window's restart values loaded as settings.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import math
import os
import time
from collections.abc import Iterator
from dataclasses import replace
from functools import lru_cache

import numpy as np

from slosh.generator.plant import DAMPING_LAWS, context_sha256, plant_context
from slosh.runtime.core.model import ModelError
from slosh.runtime.core.plant import Plant
from slosh.runtime.core.results import Results
from slosh.runtime.core.scenario import initial_state

RECORD, BREAK, DONE, EVENTS, STOP = 1, 2, 8, 16, 32
ERR_CALLBACK = -100
EVENT_CAPACITY = 256
STOP_CB = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double)


def plant_sha256(spec) -> str:
    """The plant data hash of a vehicle (generator.plant.context_sha256), computed once per
    vehicle without its dry block and liquid loads, which it does not depend on (0.1 s a
    call: a campaign's runs differ in those; tests/test_campaign.py checks the independence)."""
    return _plant_sha256(replace(spec, dry=None,
                                 tanks=tuple(replace(t, liquid_mass=0.0) for t in spec.tanks)))


@lru_cache(maxsize=16)
def _plant_sha256(spec) -> str:
    return context_sha256(plant_context(spec))



@lru_cache(maxsize=1)
def _blas_thread_setters() -> tuple:
    """OpenBLAS 'openblas_set_num_threads_local' of the libraries already loaded (numpy's and
    scipy's); empty where unavailable (other BLAS, other OS)."""
    setters = []
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower()}
        for path in sorted(p for p in paths if ".so" in os.path.basename(p)):
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
            setter = lib.openblas_set_num_threads_local
            setter.restype = ctypes.c_int
            setter.argtypes = [ctypes.c_int]
            setters.append(setter)
    except (OSError, AttributeError, ValueError):
        return ()
    return tuple(setters)


@contextlib.contextmanager
def serial_blas() -> Iterator[None]:
    """Run the calling thread's BLAS/LAPACK single-threaded (thread-local setting, restored).

    The GNC's numpy calls between plant steps are small: OpenBLAS threads would spin on the
    other core between them. No-op where not supported.
    """
    setters = _blas_thread_setters()
    previous = [setter(1) for setter in setters]
    try:
        yield
    finally:
        for setter, value in zip(setters, previous, strict=True):
            setter(value)


# Built-in C environments (runtime/core/c/driver.c): kind -> (function, number of parameters).
C_ENVIRONMENTS = {"point_mass": ("sl_env_point_mass", 4),
                  "slender_aero": ("sl_env_slender_aero", 9)}
# Built-in C stop conditions: kind -> (code in driver.c's builtin_stop, number of parameters).
C_STOPS = {"sphere": (1, 1), "plane_descending": (2, 2)}


def _declared(obj, attr: str, table: dict, name: str) -> tuple[str, np.ndarray] | None:
    """(kind, parameters) of a Python hook's declared C form (attribute `attr`), checked."""
    form = getattr(obj, attr, None)
    if form is None:
        return None
    try:
        kind, params = form
        values = np.array(params, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ModelError(f"{name}: {attr} of {obj!r}: got {form!r}: expected (kind, "
                         "[parameters])") from None
    if kind not in table or values.size != table[kind][1] or not np.all(np.isfinite(values)):
        raise ModelError(f"{name}: {attr} of {obj!r}: got {form!r}: expected one of "
                         + ", ".join(f"({k!r}, {n} finite numbers)" for k, (_, n)
                                     in table.items()))
    return str(kind), np.ascontiguousarray(values)


def c_environment(pl: Plant, env, name: str) -> tuple[int, np.ndarray] | None:
    """(C function address, parameters) of an environment hook that declares its C form as
    `env.c_environment = (kind, [parameters])` (C_ENVIRONMENTS), else None."""
    form = _declared(env, "c_environment", C_ENVIRONMENTS, name)
    if form is None:
        return None
    kind, params = form
    fn = getattr(pl.lib, C_ENVIRONMENTS[kind][0])
    fn.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = ctypes.c_int
    return ctypes.cast(fn, ctypes.c_void_p).value, params


def c_stop(stop, name: str) -> tuple[int, np.ndarray] | None:
    """(builtin_stop kind, parameters) of a stop condition declaring `stop.c_stop`, else None."""
    form = _declared(stop, "c_stop", C_STOPS, name)
    return None if form is None else (C_STOPS[form[0]][0], form[1])


def _builtin_stop(kind: int, p: np.ndarray, t: float, x: np.ndarray) -> bool:
    """driver.c's builtin_stop in Python (the initial check of a declared C stop)."""
    if kind == 1:
        return bool(math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2) <= p[0])
    q0, q1, q2, q3 = x[3:7] / math.sqrt(float(x[3:7] @ x[3:7]))
    vx = ((1.0 - 2.0 * (q2 * q2 + q3 * q3)) * x[7] + 2.0 * (q1 * q2 - q0 * q3) * x[8]
          + 2.0 * (q1 * q3 + q0 * q2) * x[9])
    return bool(t > p[0] and x[0] <= p[1] and vx < 0.0)


class PlantLoop:
    """Runs a prepared Simulation with the generated plant."""

    def __init__(self, sim):
        self.sim = sim
        sc, m = sim.sc, sim.model
        if sc.integrator != "rk4":
            raise ModelError("engine 'c' integrates with fixed-step RK4 only")
        self.plant = pl = Plant(m)
        if m.manifest["plant"]["sha256"] != plant_sha256(sim.spec):
            raise ModelError(f"{m.name}: the vehicle's tables or propulsion differ from its "
                             "generated plant (regenerate it with `python -m generator build`)")
        lib = pl.lib
        lib.sl_run.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                               ctypes.c_double, ctypes.c_int, ctypes.POINTER(ctypes.c_long),
                               STOP_CB, ctypes.c_int, ctypes.c_void_p,
                               *[ctypes.c_void_p] * 3, ctypes.c_int,
                               ctypes.POINTER(ctypes.c_int)]
        self.u = pl.u  # the plant's input buffer (apply_inputs)
        idx = pl.index
        tanks = [t.name for t in sim.spec.tanks]
        self.law_tanks = list(pl.law_tanks)
        if self.law_tanks != list(sim.laws.suppressed):
            raise ModelError(f"{m.name}: the plant's law tanks differ from the runtime's")
        self._rec_idx = np.array(
            [idx("y", f"m_liq_{n}") for n in tanks] + [idx("y", f"fill_{n}") for n in tanks]
            + [idx("y", f"suppressed_{n}") for n in self.law_tanks]
            + [idx("y", f"omega_slosh_{md.tag}") for md in sim.modes]
            + [idx("y", f"c_theta_{md.tag}") for md in sim.modes] + [idx("y", "thrust_total")])
        self._req_idx = [idx("u", f"suppress_{n}") for n in self.law_tanks]
        # where each held command goes in u: (index, engine) throttles, (index, engine, axis)
        # TVC angles, (first index, cluster, units) thruster levels
        props = sim.spec.propulsion
        self._u_throttle = [(idx("u", f"throttle_{p.name}"), p.name) for p in props
                            if p.kind == "engine"]
        self._u_tvc = [(idx("u", f"tvc_y_{p.name}"), p.name) for p in props
                       if p.kind == "engine" and p.gimbal_max > 0.0]
        self._u_level = [(idx("u", f"level_{p.name}_1"), p.name, len(p.units)) for p in props
                         if p.kind != "engine"]
        self._u_ext = idx("u", "F_ext_S_x")
        # the environment in C when it declares its C form (and the signals are constant);
        # otherwise all of Simulation.external in Python at every stage
        constant = all(hasattr(f, "constant_value") for f in (sc.force_S, sc.torque_S,
                                                                sc.gravity_N))
        self._c_env = (c_environment(pl, sim.environment, m.name)
                       if constant and sim.environment is not None else None)
        self._hooked = not constant or (sim.environment is not None and self._c_env is None)
        self._c_stop = c_stop(sc.stop, m.name) if sc.stop is not None else None
        self._error: BaseException | None = None
        self._ev = (np.zeros(EVENT_CAPACITY), np.zeros(EVENT_CAPACITY, dtype=np.int32),
                    np.zeros(EVENT_CAPACITY, dtype=np.int32))
        self._ev_n = ctypes.c_int(0)
        self._k = ctypes.c_long(0)
        self._run_args = (ctypes.byref(self._k), *(a.ctypes.data for a in self._ev),
                          EVENT_CAPACITY, ctypes.byref(self._ev_n))  # addresses, once
        self._eps = 1e-6 * sc.step  # the windows' tolerance (slosh_laws._suppression)
        edges = sorted({w.start - self._eps for w in sc.windows}
                       | {w.stop - self._eps for w in sc.windows})
        self._edges = edges

    # --- scenario -> plant vectors -------------------------------------------------------------
    def settings(self) -> np.ndarray:
        sim, pl = self.sim, self.plant
        laws, sc = sim.laws, sim.sc
        s = pl.default_settings()
        s[pl.index("s", "step")] = sc.step
        for j, md in enumerate(sim.modes):
            g = sim._gamma_fixed[j]
            s[pl.index("s", f"ratio_{md.tag}")] = math.nan if g is None else float(g)
            s[pl.index("s", f"c_theta_{md.tag}")] = laws.c_fixed[j]
        auto = laws.auto
        for n in self.law_tanks:
            on = auto is not None and (auto.tanks is None or n in auto.tanks)
            s[pl.index("s", f"auto_{n}")] = float(on)
            s[pl.index("s", f"com_override_{n}")] = laws.com_override.get(n, math.nan)
        if auto is not None:
            s[pl.index("s", "auto_below")] = auto.below
            s[pl.index("s", "auto_above")] = auto.above
        s[pl.index("s", "angle_bound")] = laws.monitor.bound
        s[pl.index("s", "low_accel")] = laws.a_low
        s[pl.index("s", "damping_law")] = float(DAMPING_LAWS.index(laws.damping_law))
        return s

    def inputs(self, t: float, window_edge: bool = False) -> np.ndarray:
        """The held commands, the GNC's extra loads, the constant signals (unless the hook
        adds them) and the suppression windows' requests (evaluated at t at a window edge or
        the start)."""
        sim, u = self.sim, self.u
        sc, cmd = sim.sc, sim.commands
        requests = u[self._req_idx] if self._req_idx else None
        u[:] = 0.0
        for i, name in self._u_throttle:
            u[i] = float(cmd.throttle.get(name, 0.0))
        for i, name in self._u_tvc:
            u[i: i + 2] = cmd.tvc.get(name, (0.0, 0.0))
        for i, name, n in self._u_level:
            if name in cmd.thrusters:
                u[i: i + n] = cmd.thrusters[name]
        if window_edge:
            for i, n in zip(self._req_idx, self.law_tanks, strict=True):
                u[i] = float(any(w.covers(n) and w.start - self._eps <= t < w.stop - self._eps
                                 for w in sc.windows))
        elif requests is not None:  # requests change only at window edges
            u[self._req_idx] = requests
        if not self._hooked:  # constant signals: the same sums as Simulation.inputs
            i0 = self._u_ext
            u[i0: i0 + 3] = sim.extra_force + sc.force_S.constant_value
            u[i0 + 3: i0 + 6] = sim.extra_torque + sc.torque_S.constant_value
            u[i0 + 6: i0 + 9] = sc.gravity_N.constant_value
        return u

    def _external(self, t: float, x: np.ndarray) -> np.ndarray:
        """The hook: Simulation.external, all of it (the plant's own external inputs are 0)."""
        F, T, g = self.sim.external(t, x)
        return np.concatenate([F, T, g])

    def _check_c_environment(self, t: float, x: np.ndarray) -> None:
        """The declared C form must give what the Python environment gives (to 1e-9 of each
        value), at the initial position and a displaced one, both with some speed and rate: a
        user who edits a copy of the Python function and keeps its declaration is told, not
        run on the old model. (The Python env is called twice here.)"""
        fn, params = self._c_env
        call = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                                ctypes.c_void_p, ctypes.c_void_p)(fn)
        rng = np.random.default_rng(0)
        for dx in (np.zeros_like(x), np.r_[rng.normal(0.0, 10.0, 3), np.zeros(x.size - 3)]):
            xs = np.ascontiguousarray(x + dx)
            xs[7:13] += 0.1 * np.abs(xs[7:13]) + 0.01  # some speed and rate
            ext = np.zeros(9)
            rc = call(params.ctypes.data, t, xs.ctypes.data, ext.ctypes.data)
            env = self.sim.environment(t, xs.copy())
            want = np.concatenate([np.broadcast_to(np.asarray(env.get(k, 0.0), dtype=float),
                                                   (3,)) for k in
                                   ("force_S", "torque_S", "gravity_N")])
            scale = np.maximum(np.abs(want), 1e-9 * max(float(np.max(np.abs(want))), 1e-300))
            if rc != 0 or not np.all(np.abs(ext - want) <= 1e-9 * scale + 1e-12):
                raise ModelError(
                    f"{self.sim.model.name}: the environment's declared C form "
                    f"{self.sim.environment.c_environment!r} gives {ext.tolist()} at t = {t:g} s,"
                    f" its Python function {want.tolist()}: fix or remove c_environment")

    def _check_c_stop(self, t: float, x: np.ndarray) -> None:
        """The declared C stop condition against the Python one at the initial state."""
        pl, m = self.plant, self.sim.model
        y = pl.outputs()
        want = bool(self.sim.sc.stop(t, x.copy(), y[: m.ny].copy(), m))
        kind, p = self._c_stop
        got = _builtin_stop(kind, p, t, x)
        if got != want:
            raise ModelError(f"{m.name}: the stop condition's declared C form "
                             f"{self.sim.sc.stop.c_stop!r} gives {got} at the initial state, "
                             f"its Python function {want}: fix or remove c_stop")

    def _restart_settings(self, t: float, s: np.ndarray, before: np.ndarray) -> bool:
        """Restart values of the windows ending now, for the tanks whose request falls."""
        sim, pl, sc = self.sim, self.plant, self.sim.sc
        changed = False
        for lt, n in enumerate(self.law_tanks):
            if not (before[lt] and not self.u[self._req_idx[lt]]):
                continue
            ended = [w for w in sc.windows
                     if w.covers(n) and w.stop - self._eps <= t < w.stop + sc.step - self._eps]
            restart = max(ended, key=lambda w: w.stop).restart if ended else {}
            for md in sim.modes:
                if md.tank != n:
                    continue
                values = restart.get(md.tag, (0.0, 0.0, 0.0, 0.0))
                for key, v in zip(("theta_y", "theta_z", "dtheta_y", "dtheta_z"), values,
                                  strict=True):
                    s[pl.index("s", f"restart_{key}_{md.tag}")] = v
                changed = True
        return changed

    # --- Python <-> C -------------------------------------------------------------------------
    def _stop(self, t: float) -> int:
        try:
            pl = self.plant
            z = pl.state()
            y = pl.outputs()
            return int(bool(self.sim.sc.stop(t, z[: self.sim.model.nx], y[: self.sim.model.ny],
                                             self.sim.model)))
        except BaseException as exc:  # re-raised once the C has returned
            self._error = exc
            return -1

    def _check(self, rc: int) -> int:
        if rc == ERR_CALLBACK and self._error is not None:
            err, self._error = self._error, None
            raise err
        if rc in (-3, -9) and self.plant.bad_index() < self.sim.model.nx:  # -9: non-finite
            raise FloatingPointError(f"state became non-finite at t = {self.plant.time():.6g} s")
        return self.plant.check(rc, "step")

    def _drain_events(self, res: Results) -> None:
        n = self._ev_n.value
        if not n:
            return
        sim = self.sim
        t_ev, kind, index = self._ev
        for i in range(n):
            t = float(t_ev[i])
            if kind[i] == 2:
                name = sim.spec.propulsion[index[i]].name
                if name not in sim.prop.flameout:
                    sim.prop.flameout[name] = t
                    res.events.append((t, name, "flame-out"))
            elif kind[i] >= 3:  # a chart switch of mode index[i] (SloshLaws.switch_charts)
                j, chart = int(index[i]), int(kind[i]) - 3
                sim.laws.chart[j] = chart
                sim.laws.events.append((t, sim.modes[j].tag, f"chart {chart}"))
                sim.laws.monitor.record_switch(j, t)
            else:
                tank = self.law_tanks[index[i]]
                if not kind[i]:  # a release: its modes in chart 0 (SloshLaws._suppression)
                    sim.laws.chart[[md.tank == tank for md in sim.modes]] = 0
                sim.laws.events.append((t, tank, "suppress" if kind[i] else "release"))
        self._ev_n.value = 0

    def _record(self, res: Results) -> None:
        pl, m = self.plant, self.sim.model
        z = pl.state()
        y = pl.outputs()
        res.append(pl.time(), z[: m.nx], y[: m.ny], y[self._rec_idx])

    def _gnc(self, t: float) -> None:
        pl, m = self.plant, self.sim.model
        z = pl.state()
        y = pl.outputs()
        self.sim._gnc_update(t, z[: m.nx], y[: m.ny], z[m.nx:])
        self.inputs(t)
        pl.apply_inputs()

    # --- the loop -----------------------------------------------------------------------------
    def run(self, progress=None) -> Results:
        # numpy's BLAS threads would spin on the other core between the GNC's small calls;
        # the cyclic garbage collector would rescan the growing sample lists (no cycles made)
        enabled = gc.isenabled()
        gc.disable()
        try:
            with serial_blas():
                return self._run(progress)
        finally:
            if enabled:
                gc.enable()

    def _run(self, progress) -> Results:
        sim, sc, m, pl = self.sim, self.sim.sc, self.sim.model, self.plant
        z0 = np.concatenate([initial_state(m, sc, sim.spec), sim.mci.initial_masses()])
        settings = self.settings()
        pl.init(sc.t0, z0, settings)
        pl.set_params(sim.mci.p_nominal)
        if self._hooked:
            pl.set_hook(self._external)
        elif self._c_env is not None:
            self._check_c_environment(sc.t0, z0[: m.nx])
            fn, params = self._c_env
            pl.set_hook(None)
            pl._fn("set_hook")(pl.ptr, fn, params.ctypes.data)
        if self._c_stop is not None:
            self._check_c_stop(sc.t0, z0[: m.nx])
        res = Results(m.name, m.states, m.outputs, extra_names=sim.extra_names())
        say = progress or (lambda frac: None)
        t, t_end = sc.t0, sc.t0 + sc.duration
        wall = time.perf_counter()
        self.inputs(t, window_edge=True)
        pl.apply_inputs()
        pl.outputs()
        next_gnc = math.inf
        gnc_tol = 1e-9 / sc.gnc_rate if sc.gnc_rate > 0 else 0.0
        if sim.controller is not None:
            next_gnc = t
            self._gnc(t)
            next_gnc += 1.0 / sc.gnc_rate
        self._record(res)
        stop_cb = (STOP_CB(self._stop) if sc.stop is not None and self._c_stop is None
                   else STOP_CB())
        stop_kind, stop_p = self._c_stop if self._c_stop is not None else (0, None)
        stop_ptr = stop_p.ctypes.data if stop_p is not None else None
        edges = [e for e in self._edges if e > t]
        k_ptr, ev_t, ev_kind, ev_index, ev_cap, ev_n = self._run_args
        sl_run = pl.lib.sl_run
        stopped = ""
        while True:
            t_break = min(next_gnc - gnc_tol, edges[0] if edges else math.inf)
            rc = self._check(sl_run(pl.ptr, t_end, sc.step, t_break, sc.sample_every, k_ptr,
                                    stop_cb, stop_kind, stop_ptr, ev_t, ev_kind, ev_index,
                                    ev_cap, ev_n))
            self._drain_events(res)
            t = pl.time()
            if rc & RECORD:
                self._record(res)
                say((t - sc.t0) / sc.duration)
            if rc & STOP:
                stopped = f"stop condition at t = {t:.6g} s"
                if res.t[-1] != t:
                    self._record(res)
                break
            if rc & DONE:
                break
            if rc & BREAK:
                if edges and t >= edges[0]:  # a window edge: requests, restart values
                    while edges and t >= edges[0]:
                        edges.pop(0)
                    before = self.u[self._req_idx].copy()
                    self.inputs(t, window_edge=True)
                    pl.apply_inputs()
                    if self._restart_settings(t, settings, before):
                        pl.set_settings(settings)
                if t >= next_gnc - gnc_tol:
                    self._gnc(t)
                    next_gnc += 1.0 / sc.gnc_rate
        say(1.0)  # finished (a stop condition ends a run before its duration)
        y = pl.outputs()
        monitor = sim.laws.monitor
        for attr, key in (("max_psi", "max_psi"), ("t_max_psi", "t_max_psi"),
                          ("time_beyond", "time_beyond"), ("low_accel_time", "low_accel_time"),
                          ("max_theta_z", "max_theta_z")):
            getattr(monitor, attr)[:] = [y[pl.index("y", f"{key}_{md.tag}")] for md in sim.modes]
        for n in self.law_tanks:
            sim.laws.suppressed[n] = bool(y[pl.index("y", f"suppressed_{n}")])
        for j, md in enumerate(sim.modes):
            sim.laws.chart[j] = int(y[pl.index("y", f"chart_{md.tag}")])
            if y[pl.index("y", f"chart_switches_{md.tag}")] != len(monitor.switch_times[j]):
                raise ModelError(f"{m.name}: the plant's chart switches of {md.tag} differ "
                                 "from its events")
        res.events += [(t_, tank, what) for t_, tank, what in sim.laws.events]
        res.events.sort(key=lambda e: e[0])
        masses = pl.state()[m.nx:].copy()
        res.info = sim.info(wall, pl.time(), stopped, masses)
        return res
