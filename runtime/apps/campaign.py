"""Monte-Carlo campaigns: dispersed runs of one scenario, locally or on a Dask cluster.

    python -m runtime campaign scenarios/campaign_one_tank.yaml [--workers N]
        [--scheduler tls://HOST:PORT --tls-ca CA.pem --tls-cert CERT.pem --tls-key KEY.pem]
        [--out DIR]

A campaign file (docs/campaigns.md) names a base scenario, a number of runs, a seed and
dispersions of vehicle or scenario values addressed by path (`vehicle.dry.mass`,
`scenario.initial.angles_deg.fuel_1[0]`). Run i draws from SeedSequence(seed, spawn_key=(i,))
only, so its inputs and results do not depend on the executor, the worker count or the order
in which runs finish. Each finished run is one small JSON file (plus an NPZ of selected
channels) written atomically under OUT/runs/ by the coordinating process; re-running the same
command skips those runs (resume). The run files are merged into OUT/results.parquet, with
OUT/summary.json (percentiles) and OUT/plots/.
"""

from __future__ import annotations

import argparse
import copy
import difflib
import hashlib
import importlib.util
import json
import math
import re
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slosh.generator.schema import InputError, Map, number, read_document, show
from slosh.generator.vehicle import vehicle_from_document
from slosh.runtime.core.frames import C_NS
from slosh.runtime.core.results import save_figure, write_atomic, write_bytes, write_json

DISTRIBUTIONS = ("normal", "uniform", "truncated_normal")
APPLY = ("value", "add", "scale")
_TOP = ("scenario", "runs", "seed", "description", "set", "dispersions", "run_seed", "metrics",
        "series", "summary", "output")
_PARAMS = {"normal": ("mean", "std"), "uniform": ("low", "high"),
           "truncated_normal": ("mean", "std", "low", "high")}
_SERIES = ("channels", "every")
_SUMMARY = ("metric", "percentiles")
DEFAULT_PERCENTILES = (1.0, 5.0, 50.0, 95.0, 99.0)
RUN_FILE = "run_{:06d}"
_MAX_RUNS = 10**7
_RESERVED = ("run", "status", "error", "wall_s", "run_seed")  # columns the campaign writes


# --------------------------------------------------------------------------------------------
# Paths into the vehicle and scenario documents


_STEP = re.compile(r"\.([A-Za-z0-9_\-]+)|\[(\d+)\]")


@dataclass(frozen=True)
class ValuePath:
    """`vehicle.tanks[0].modes[0].mass`: the document, then mapping keys and list indices."""

    text: str
    doc: str  # "vehicle" or "scenario"
    steps: tuple[str | int, ...]


def parse_path(text: Any) -> ValuePath:
    if not isinstance(text, str):
        raise ValueError("a text path such as vehicle.dry.mass")
    head, sep, _ = text.partition(".")
    head = head.split("[", 1)[0]
    if head not in ("vehicle", "scenario"):
        raise ValueError("a path starting with 'vehicle.' or 'scenario.' (e.g. vehicle.dry.mass, "
                         "scenario.initial.angles_deg.fuel_1[0])")
    rest, steps, pos = text[len(head):], [], 0
    while pos < len(rest):
        m = _STEP.match(rest, pos)
        if m is None:
            raise ValueError(f"a path of .key and [index] steps (cannot read {rest[pos:]!r})")
        steps.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if not steps:
        raise ValueError("a path to one value inside the document, e.g. vehicle.dry.mass")
    return ValuePath(text, head, tuple(steps))


def _kind(node: Any) -> str:
    return {dict: "a mapping", list: "a list"}.get(type(node), f"the value {show(node)}")


def locate(docs: dict[str, Any], vp: ValuePath, create: bool = False) -> tuple[Any, str | int]:
    """(container, key) of the value at `vp`; LookupError says where the path breaks.
    `create` lets the last key be new in an existing mapping (the campaign's `set`)."""
    node, where = docs[vp.doc], vp.doc
    for n, step in enumerate(vp.steps):
        last = n == len(vp.steps) - 1
        if isinstance(step, str):
            if not isinstance(node, dict):
                raise LookupError(f"{where} is {_kind(node)}, not a mapping with key {step!r}")
            if step not in node and not (last and create):
                keys = [str(k) for k in node]
                hint = difflib.get_close_matches(step, keys, n=1, cutoff=0.6)
                raise LookupError(f"{where} has no key {step!r} (keys: {', '.join(keys)})"
                                  + (f"; did you mean {hint[0]!r}?" if hint else ""))
            where = f"{where}.{step}"
        else:
            if not isinstance(node, list):
                raise LookupError(f"{where} is {_kind(node)}, not a list with index [{step}]")
            if step >= len(node):
                raise LookupError(f"{where} has {len(node)} items, index [{step}] is out of "
                                  "range")
            where = f"{where}[{step}]"
        if last:
            return node, step
        node = node[step]
    raise AssertionError("unreachable: paths have at least one step")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# --------------------------------------------------------------------------------------------
# Dispersions


@dataclass(frozen=True)
class Dispersion:
    """One dispersed value. The drawn number replaces the nominal (`value`), is added to it
    (`add`) or multiplies it (`scale`)."""

    path: ValuePath
    distribution: str
    apply: str = "value"
    mean: float = 0.0
    std: float = 1.0
    low: float = -math.inf
    high: float = math.inf

    def sample(self, rng: np.random.Generator) -> float:
        if self.distribution == "normal":
            return float(rng.normal(self.mean, self.std))
        if self.distribution == "uniform":
            return float(rng.uniform(self.low, self.high))
        # Truncated normal by inverse CDF: one uniform per draw, no rejection loop, so the
        # number of generator calls per run is fixed.
        from scipy.stats import truncnorm

        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        x = float(truncnorm.ppf(rng.random(), a, b, loc=self.mean, scale=self.std))
        return min(max(x, self.low), self.high)

    def applied(self, nominal: float, drawn: float) -> float:
        if self.apply == "add":
            return nominal + drawn
        if self.apply == "scale":
            return nominal * drawn
        return drawn


def _dispersion(file: str, where: str, raw: Any, docs: dict[str, Any]) -> tuple[Dispersion, float]:
    """One entry of `dispersions`, checked against the base documents; with its nominal."""
    head = Map(file, where, raw, ("path", "distribution", "apply", "mean", "std", "low", "high"),
               ("path", "distribution"))
    dist = head.choice("distribution", DISTRIBUTIONS)
    params = _PARAMS[dist]
    node = Map(file, where, raw, ("path", "distribution", "apply", *params),
               ("path", "distribution", *(p for p in params if p != "mean")))
    text = node.get("path")
    try:
        vp = parse_path(text)
        parent, key = locate(docs, vp)
    except (ValueError, LookupError) as exc:
        node.fail("path", text, f"{exc}" if isinstance(exc, ValueError) else
                  f"a path to a value of the {str(text).split('.')[0]} file ({exc.args[0]})")
    nominal = parent[key]
    if not _is_number(nominal):
        node.fail("path", text, f"a path to a number (the value there is {show(nominal)})")
    apply = node.choice("apply", APPLY, "value")
    default_mean = {"value": float(nominal), "add": 0.0, "scale": 1.0}[apply]
    kw: dict[str, float] = {}
    if "mean" in params:
        kw["mean"] = node.number("mean", default_mean)
        kw["std"] = node.number("std", positive=True)
    if "low" in params:
        kw["low"] = node.number("low")
        kw["high"] = node.number("high")
        if not kw["high"] > kw["low"]:
            node.fail("high", kw["high"], f"a number > low = {kw['low']!r}")
    if dist == "truncated_normal":
        from scipy.stats import norm

        a, b = (kw["low"] - kw["mean"]) / kw["std"], (kw["high"] - kw["mean"]) / kw["std"]
        if not norm.cdf(b) - norm.cdf(a) > 1e-9 and not norm.sf(a) - norm.sf(b) > 1e-9:
            node.fail("low", [kw["low"], kw["high"]], "bounds that keep some probability of "
                      f"the normal(mean={kw['mean']!r}, std={kw['std']!r})")
    return Dispersion(vp, dist, apply, **kw), float(nominal)


# --------------------------------------------------------------------------------------------
# The campaign plan: plain, picklable data shipped to every worker


@dataclass
class Plan:
    file: str  # the campaign file, for messages
    scenario_path: Path
    vehicle_path: Path
    model_dir: Path
    backend: str
    docs: dict[str, Any]  # "vehicle", "scenario": the base documents after `set`
    dispersions: tuple[Dispersion, ...]
    nominal: tuple[float, ...]
    runs: int
    seed: int
    series: tuple[str, ...]
    series_every: int
    hook: tuple[str, str] | None  # (python file, function)
    metric: str
    percentiles: tuple[float, ...]
    output: Path | None
    description: str = ""
    fingerprint: str = ""
    columns: tuple[str, ...] = field(default_factory=tuple)  # input columns (paths)
    run_seed: ValuePath | None = None  # where run i's own integer seed goes (e.g. GNC noise)

    def draws(self, index: int) -> list[float]:
        """The dispersed values of run `index` (as they go into the documents)."""
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(index,)))
        return [d.applied(nom, d.sample(rng))
                for d, nom in zip(self.dispersions, self.nominal, strict=True)]

    def seed_of(self, index: int) -> int:
        """An integer seed of run `index` for the scenario's own random numbers (sensor noise),
        from a stream of its own (spawn key (i, 0)), so it does not shift the draws."""
        seq = np.random.SeedSequence(self.seed, spawn_key=(index, 0))
        return int(seq.generate_state(1, np.uint64)[0] >> np.uint64(1))

    def documents(self, index: int) -> tuple[dict[str, Any], list[float]]:
        docs = copy.deepcopy(self.docs)
        values = self.draws(index)
        for d, v in zip(self.dispersions, values, strict=True):
            parent, key = locate(docs, d.path)
            parent[key] = v
        if self.run_seed is not None:
            parent, key = locate(docs, self.run_seed, create=True)
            parent[key] = self.seed_of(index)
        return docs, values


def load_campaign(path: str | Path) -> Plan:
    """Read and check a campaign file; every mistake is an InputError naming file and field."""
    path = Path(path)
    file = str(path)
    top = Map(file, "", read_document(path, file), _TOP, ("scenario", "runs", "seed"))
    base = path.resolve().parent
    scenario_path = (base / top.string("scenario")).resolve()
    if not scenario_path.is_file():
        top.fail("scenario", top.get("scenario"), "an existing scenario file (relative to the "
                 "campaign file)")
    runs = top.integer("runs", 1, _MAX_RUNS)
    seed = top.integer("seed", 0, 2**63 - 1)
    docs: dict[str, Any] = {"scenario": read_document(scenario_path, str(scenario_path))}
    if not isinstance(docs["scenario"], dict) or not isinstance(docs["scenario"].get("vehicle"),
                                                                 str):
        from slosh.runtime.core.scenario import load_scenario

        load_scenario(scenario_path)  # raises the scenario loader's own message
    sets = top.get("set")
    if sets is not None and not isinstance(sets, dict):
        top.fail("set", sets, "a mapping of path (vehicle.… or scenario.…) to a fixed value")
    sets = sets or {}
    Map(file, "set", sets, tuple(k for k in sets if isinstance(k, str)))  # text keys only
    parsed = []
    for text, value in sets.items():
        try:
            parsed.append((parse_path(text), value))
        except ValueError as exc:
            raise InputError(file, f"set.{text}", show(text), str(exc)) from None
    for doc in ("scenario", "vehicle"):  # the scenario first: it may name another vehicle
        if doc == "vehicle":
            vpath = (scenario_path.parent / str(docs["scenario"].get("vehicle"))).resolve()
            docs["vehicle"] = read_document(vpath, str(vpath))
        for vp, value in parsed:
            if vp.doc != doc:
                continue
            try:
                parent, key = locate(docs, vp, create=True)
            except LookupError as exc:
                raise InputError(file, f"set.{vp.text}", show(vp.text),
                                 f"a path into the {doc} file ({exc.args[0]})") from None
            parent[key] = copy.deepcopy(value)

    dispersions, nominal, seen = [], [], set()
    for where, raw in top.items("dispersions"):
        d, nom = _dispersion(file, where, raw, docs)
        if d.path.text in seen:
            raise InputError(file, f"{where}.path", show(d.path.text), "each path dispersed once")
        seen.add(d.path.text)
        dispersions.append(d)
        nominal.append(nom)

    hook = None
    if top.get("metrics") is not None:
        hook = _hook_reference(top, base)
    series_node = top.mapping("series", _SERIES)
    every = series_node.integer("every", 1, 10**9, default=10) if series_node else 10
    channels = None
    if series_node is not None and series_node.get("channels") is not None:
        raw = series_node.get("channels")
        if not isinstance(raw, list) or not all(isinstance(c, str) for c in raw):
            series_node.fail("channels", raw, "a list of channel names")
        channels = tuple(raw)
    summ = top.mapping("summary", _SUMMARY)
    metric = summ.string("metric", "max_angle_deg") if summ else "max_angle_deg"
    pct = DEFAULT_PERCENTILES
    if summ is not None and summ.get("percentiles") is not None:
        raw = summ.get("percentiles")
        if not isinstance(raw, list) or not raw:
            summ.fail("percentiles", raw, "a list of numbers between 0 and 100")
        pct = tuple(number(file, f"summary.percentiles[{i}]", v) for i, v in enumerate(raw))
        if not all(0.0 <= p <= 100.0 for p in pct):
            summ.fail("percentiles", raw, "numbers between 0 and 100")
    output = (base / top.string("output")).resolve() if top.get("output") is not None else None
    run_seed = None
    if top.get("run_seed") is not None:
        text = top.get("run_seed")
        try:
            run_seed = parse_path(text)
            locate(docs, run_seed, create=True)
        except (ValueError, LookupError) as exc:
            top.fail("run_seed", text, f"a path where run i's seed goes ({exc.args[0]})")
        if text in seen:
            top.fail("run_seed", text, "a path that is not also dispersed")

    plan = Plan(file=file, scenario_path=scenario_path, vehicle_path=Path(), model_dir=Path(),
                backend="c", docs=docs, dispersions=tuple(dispersions), nominal=tuple(nominal),
                runs=runs, seed=seed, series=(), series_every=every, hook=hook, metric=metric,
                percentiles=pct, output=output, description=top.string("description", ""),
                columns=tuple(d.path.text for d in dispersions), run_seed=run_seed)
    _check_nominal(plan, channels)
    return plan


def _hook_reference(top: Map, base: Path) -> tuple[str, str]:
    ref = top.get("metrics")
    if not isinstance(ref, str) or ref.count(":") != 1 or not ref.split(":")[0].endswith(".py"):
        top.fail("metrics", ref, "'file.py:function' (file relative to the campaign file)")
    file_part, fn = ref.split(":")
    target = (base / file_part).resolve()
    if not target.is_file():
        top.fail("metrics", ref, "an existing Python file (relative to the campaign file)")
    try:
        _import_hook(str(target), fn)
    except Exception as exc:  # the user's module: any failure is their mistake
        top.fail("metrics", ref, f"an importable file with a function {fn!r} "
                 f"({type(exc).__name__}: {exc})")
    return str(target), fn


def _import_hook(file: str, fn: str) -> Callable[[Any], dict]:
    name = "slosh_campaign_hook_" + hashlib.sha256(file.encode()).hexdigest()[:12]
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.spec_from_file_location(name, file)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {file}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # before running it: dataclasses look their module up
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    func = getattr(module, fn, None)
    if not callable(func):
        raise AttributeError(f"no function {fn!r} in {file}")
    return func


DEFAULT_SERIES = ("time", "r_SN_N_x", "r_SN_N_y", "r_SN_N_z", "v_SN_S_x", "v_SN_S_y",
                  "v_SN_S_z", "m_total")


def _check_nominal(plan: Plan, channels: tuple[str, ...] | None) -> None:
    """Load the nominal documents, the model (built if needed, once, here rather than racing in
    the workers) and run one step: the campaign is then known to be runnable, and the channel
    names for `series` are known."""
    from slosh.runtime.core.model import load_model
    from slosh.runtime.core.scenario import check_against_model, scenario_from_document
    from slosh.runtime.core.simulate import Simulation

    sc = scenario_from_document(copy.deepcopy(plan.docs["scenario"]), plan.scenario_path)
    spec = vehicle_from_document(copy.deepcopy(plan.docs["vehicle"]), sc.vehicle)
    model = load_model(sc.vehicle, backend=sc.backend)
    check_against_model(sc, model)
    plan.vehicle_path, plan.model_dir, plan.backend = sc.vehicle, model.folder, sc.backend
    _MODELS[(str(model.folder), sc.backend)] = model
    sc.duration = sc.step
    try:
        res = Simulation(sc, model, spec).run()
    except InputError:
        raise  # already names its file and field
    except Exception as exc:  # a nominal case that cannot run is a campaign-file problem
        raise InputError(plan.file, "scenario", show(str(plan.scenario_path)),
                         f"a scenario that runs ({type(exc).__name__}: {exc})") from None
    names = list(res.channels())
    if channels is None:
        modes = [n for n in model.states if n.startswith(("theta_y_", "theta_z_"))]
        channels = DEFAULT_SERIES + tuple(modes)
    for i, c in enumerate(channels):
        if c not in names:
            hint = difflib.get_close_matches(c, names, n=1)
            raise InputError(plan.file, f"series.channels[{i}]", show(c),
                             "a channel of the results" + (f" (did you mean {hint[0]!r}?)"
                                                           if hint else ""))
    plan.series = tuple(channels)
    plan.fingerprint = _fingerprint(plan, model)


def _fingerprint(plan: Plan, model) -> str:
    """What determines the results of run i. `runs`, `summary` and `output` are left out, so
    a campaign may be extended (more runs) and resumed in the same folder."""
    hook_sha = (hashlib.sha256(Path(plan.hook[0]).read_bytes()).hexdigest()
                if plan.hook else None)
    data = {
        "docs": plan.docs, "seed": plan.seed, "series": plan.series, "every": plan.series_every,
        "dispersions": [(d.path.text, d.distribution, d.apply, d.mean, d.std, d.low, d.high)
                        for d in plan.dispersions],
        "hook": [plan.hook, hook_sha], "scenario": str(plan.scenario_path),
        "run_seed": plan.run_seed.text if plan.run_seed else None,
        "model": model.manifest.get("input_sha256"), "backend": plan.backend,
    }
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


# --------------------------------------------------------------------------------------------
# Loading a dispersed vehicle


# --------------------------------------------------------------------------------------------
# One run (in a worker process)


@dataclass
class RunRecord:
    index: int
    row: dict[str, Any]
    series: dict[str, np.ndarray] | None = None


_MODELS: dict[tuple[str, str], Any] = {}  # loaded models, kept for every run of this process


def _model(plan: Plan):
    from slosh.runtime.core.model import load_model

    key = (str(plan.model_dir), plan.backend)
    if key not in _MODELS:
        # Load from the generated folder the coordinator resolved: no build in the workers.
        _MODELS[key] = load_model(plan.model_dir, backend=plan.backend)
    return _MODELS[key]


_SPECS: dict[str, Any] = {}  # vehicle document without `dry` -> its spec (a few, newest last)
_SPECS_KEPT = 4


def dispersed_vehicle(doc: dict[str, Any], path: Path):
    """vehicle_from_document(doc, path), the tanks (their Ritz solves: ~0.1 s each) computed
    once per process for documents that differ only in their `dry` block, the usual
    dispersion of a campaign: that block is validated and read on its own (the same checks
    and messages) and put into the spec of the rest."""
    from dataclasses import replace

    rest = {k: v for k, v in doc.items() if k != "dry"} if isinstance(doc, dict) else doc
    key = json.dumps([str(path), rest], sort_keys=True, default=repr)
    base = _SPECS.get(key)
    if base is None:
        spec = vehicle_from_document(doc, path)
        _SPECS[key] = spec
        while len(_SPECS) > _SPECS_KEPT:
            del _SPECS[next(iter(_SPECS))]
        return spec
    dry = vehicle_from_document({"name": base.name, "dry": doc.get("dry")}, path).dry
    return replace(base, dry=dry)


def execute_run(plan: Plan, index: int) -> RunRecord:
    """Run `index` of the campaign. Anything the run raises is recorded, not propagated."""
    from slosh.runtime.core.scenario import check_against_model, scenario_from_document
    from slosh.runtime.core.simulate import Simulation

    wall = time.perf_counter()
    docs, values = plan.documents(index)
    row: dict[str, Any] = {"run": index, "status": "ok", "error": ""}
    row.update(zip(plan.columns, values, strict=True))
    if plan.run_seed is not None:
        row["run_seed"] = plan.seed_of(index)
    series = None
    try:
        sc = scenario_from_document(docs["scenario"], plan.scenario_path)
        spec = dispersed_vehicle(docs["vehicle"], plan.vehicle_path)
        model = _model(plan)
        check_against_model(sc, model)
        sim = Simulation(sc, model, spec)
        res = sim.run()
        metrics = generic_metrics(res, [t.name for t in spec.tanks])
        if plan.hook is not None:
            extra = _import_hook(*plan.hook)(res)
            metrics.update(_hook_values(extra, metrics))
        row.update(metrics)
        ch = res.channels()
        series = {c: np.asarray(ch[c][:: plan.series_every], dtype=float) for c in plan.series}
    except Exception as exc:  # a failing run is a result of the campaign, not its end
        row["status"] = "failed"
        row["error"] = str(exc) if isinstance(exc, InputError) else \
            f"{type(exc).__name__}: {exc}"
        series = None
    row["wall_s"] = time.perf_counter() - wall
    return RunRecord(index, row, series)


def _hook_values(extra: Any, generic: dict[str, Any]) -> dict[str, Any]:
    if not isinstance(extra, dict):
        raise TypeError(f"the metrics hook returned {show(extra)}, expected a dict")
    out = {}
    for k, v in extra.items():
        if not isinstance(k, str) or k in generic or k in _RESERVED:
            raise ValueError(f"the metrics hook returned the key {k!r}: expected new text keys")
        if isinstance(v, np.generic):
            v = v.item()
        if v is not None and not isinstance(v, (bool, int, float, str)):
            raise TypeError(f"the metrics hook returned {k!r}: {show(v)}, expected a number, "
                            "bool, text or None")
        out[k] = v
    return out


def generic_metrics(res, tank_names: Iterable[str]) -> dict[str, Any]:
    """Figures every campaign gets: final state in N, monitor flags, propellant, stop reason."""
    x, y = res.x[-1], res.y[-1]
    si = {n: i for i, n in enumerate(res.state_names)}
    r = x[[si["r_SN_N_x"], si["r_SN_N_y"], si["r_SN_N_z"]]]
    q = x[[si[f"q_SN_{i}"] for i in range(4)]]
    v_N = C_NS(q) @ x[[si["v_SN_S_x"], si["v_SN_S_y"], si["v_SN_S_z"]]]
    w = x[[si["omega_SN_S_x"], si["omega_SN_S_y"], si["omega_SN_S_z"]]]
    info = res.info
    out: dict[str, Any] = {
        "t_final": float(res.t[-1]),
        "stop_reason": info.get("stopped") or "end of duration",
        **{f"r_N_{c}": float(v) for c, v in zip("xyz", r, strict=True)},
        **{f"v_N_{c}": float(v) for c, v in zip("xyz", v_N, strict=True)},
        "speed_final": float(np.linalg.norm(v_N)),
        "rate_final_deg_s": math.degrees(float(np.linalg.norm(w))),
        "m_total_final": float(y[list(res.output_names).index("m_total")]),
    }
    used = [float(u) for u in info.get("propellant_used", [])]
    out["propellant_used_kg"] = float(sum(used))
    for name, u in zip(tank_names, used, strict=False):
        out[f"propellant_used_{name}_kg"] = u
    flameout = info.get("flameout", {})
    out["n_flameouts"] = len(flameout)
    out["first_flameout_t"] = float(min(flameout.values())) if flameout else None
    monitor = info.get("monitor", [])
    worst = max(monitor, key=lambda m: m["max_angle_deg"]) if monitor else None
    out["max_angle_deg"] = float(worst["max_angle_deg"]) if worst else None
    out["max_angle_mode"] = worst["mode"] if worst else ""
    out["t_max_angle"] = float(worst["t_max_angle"]) if worst else None
    out["time_beyond_bound_s"] = float(max((m["time_beyond_bound_s"] for m in monitor),
                                           default=0.0))
    out["unsuppressed_low_accel_s"] = float(max((m["unsuppressed_low_accel_s"] for m in monitor),
                                                default=0.0))
    out["max_abs_theta_z_deg"] = float(max((m["max_abs_theta_z_deg"] for m in monitor),
                                           default=0.0))
    # The monitor's three warnings, as flags one can count over a campaign.
    out["flag_angle_bound"] = out["time_beyond_bound_s"] > 0
    out["flag_low_accel"] = out["unsuppressed_low_accel_s"] > 0
    out["flag_near_singularity"] = out["max_abs_theta_z_deg"] > 80.0
    out["n_warnings"] = len(info.get("warnings", []))
    return out


# --------------------------------------------------------------------------------------------
# The output folder: run files (atomic), merge, summary, plots


class Store:
    """OUT/campaign.json (fingerprint), OUT/runs/run_NNNNNN.json (+ OUT/series/….npz)."""

    def __init__(self, out: Path, plan: Plan):
        self.out, self.plan = out, plan
        self.runs_dir, self.series_dir = out / "runs", out / "series"
        stamp = out / "campaign.json"
        if stamp.is_file():
            try:
                old = json.loads(stamp.read_text()).get("fingerprint")
            except (OSError, ValueError, AttributeError):
                old = None
            if old != plan.fingerprint:
                raise InputError(plan.file, "output", show(str(out)),
                                 "an empty folder or one of this same campaign (it holds runs "
                                 "of a campaign with other settings: use another --out or "
                                 "remove it)")
        else:
            meta = {"fingerprint": plan.fingerprint, "campaign": plan.file,
                    "scenario": str(plan.scenario_path), "seed": plan.seed,
                    "dispersions": list(plan.columns)}
            write_json(stamp, meta)
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self.series_dir.mkdir(parents=True, exist_ok=True)

    def run_file(self, index: int) -> Path:
        return self.runs_dir / (RUN_FILE.format(index) + ".json")

    def done(self) -> set[int]:
        """Indices with a finished run file (temporary files of an interrupted write start with
        a dot and are ignored)."""
        out = set()
        for p in self.runs_dir.glob("run_*.json"):
            try:
                out.add(int(p.stem[4:]))
            except ValueError:
                continue
        return out

    def save(self, rec: RunRecord) -> None:
        # The series first: the run file marks the run finished, so it goes last.
        if rec.series is not None:
            write_atomic(self.series_dir / (RUN_FILE.format(rec.index) + ".npz"),
                         lambda f: np.savez(f, names=np.array(list(rec.series)), **rec.series))
        write_bytes(self.run_file(rec.index),
                      (json.dumps(rec.row, allow_nan=True) + "\n").encode())

    def rows(self) -> list[dict[str, Any]]:
        idx = sorted(i for i in self.done() if i < self.plan.runs)
        return [json.loads(self.run_file(i).read_text()) for i in idx]


def _column(values: list[Any]) -> Any:
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.bool_())
    if present and all(_is_number(v) for v in present):
        if all(isinstance(v, int) for v in present):
            return pa.array(values, type=pa.int64())
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    return pa.array([None if v is None else str(v) for v in values], type=pa.string())


def write_table(rows: list[dict[str, Any]], path: Path, plan: Plan) -> Path:
    """One row per run, columns: run, status, error, wall_s, the inputs, then the metrics."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = ["run", "status", "error", "wall_s", *plan.columns]
    names += ["run_seed"] if plan.run_seed is not None else []
    for r in rows:
        names += [k for k in r if k not in names]
    table = pa.table({n: _column([r.get(n) for r in rows]) for n in names})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    write_bytes(path, sink.getvalue().to_pybytes())
    return path


def summarize(rows: list[dict[str, Any]], plan: Plan) -> dict[str, Any]:
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] != "ok"]
    done = {r["run"] for r in rows}
    columns: dict[str, dict[str, Any]] = {}
    skip = set(_RESERVED)
    names = list(plan.columns) + [k for r in ok for k in r if k not in skip]
    for name in dict.fromkeys(names):
        vals = [r.get(name) for r in ok]
        nums = np.array([float(v) for v in vals if _is_number(v) or isinstance(v, bool)])
        if len(nums) == 0 or len(nums) != len([v for v in vals if v is not None]):
            continue  # text columns (modes, stop reasons) are not summarised
        stats = {"count": int(len(nums)), "mean": float(np.mean(nums)),
                 "std": float(np.std(nums, ddof=1)) if len(nums) > 1 else 0.0,
                 "min": float(np.min(nums)), "max": float(np.max(nums))}
        for p, v in zip(plan.percentiles, np.percentile(nums, plan.percentiles), strict=True):
            stats[f"p{p:g}"] = float(v)
        columns[name] = stats
    errors: dict[str, int] = {}
    for r in failed:
        errors[r["error"]] = errors.get(r["error"], 0) + 1
    return {
        "campaign": plan.file, "description": plan.description, "seed": plan.seed,
        "runs": plan.runs, "finished": len(rows), "ok": len(ok), "failed": len(failed),
        "missing": sorted(set(range(plan.runs)) - done)[:100],
        "metric": plan.metric, "percentiles": list(plan.percentiles),
        "wall_s_total": float(sum(r.get("wall_s") or 0.0 for r in rows)),
        "columns": columns,
        "errors": dict(sorted(errors.items(), key=lambda kv: -kv[1])[:20]),
    }


def format_summary(s: dict[str, Any]) -> str:
    pct = [f"p{p:g}" for p in s["percentiles"]]
    head = f"{'':<40}" + "".join(f"{k:>12}" for k in ["mean", *pct])
    lines = [f"{s['campaign']}: {s['finished']} of {s['runs']} runs finished, {s['ok']} ok, "
             f"{s['failed']} failed", head]
    for name, st in s["columns"].items():
        label = name if len(name) <= 39 else "…" + name[-38:]
        lines.append(f"{label:<40}" + "".join(f"{st[k]:>12.5g}" for k in ["mean", *pct]))
    for msg, n in list(s["errors"].items())[:5]:
        lines.append(f"failed x{n}: {msg}")
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], plan: Plan, folder: Path) -> list[Path]:
    """Scatter of every dispersed input against the chosen metric; histograms of the inputs
    and the metric (successful runs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "ok"]
    metric = plan.metric
    have_metric = bool(ok) and all(_is_number(r.get(metric)) for r in ok)
    written = []
    if have_metric and plan.columns:
        n = len(plan.columns)
        cols = min(n, 3)
        fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(4.2 * cols, 3.4 * (
            (n + cols - 1) // cols)), squeeze=False)
        y = [r[metric] for r in ok]
        for ax, name in zip(axes.flat, plan.columns, strict=False):
            ax.scatter([r[name] for r in ok], y, s=8)
            ax.set_xlabel(name, fontsize=8)
            ax.set_ylabel(metric, fontsize=8)
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        fig.suptitle(f"{Path(plan.file).name}: inputs vs {metric} ({len(ok)} runs)")
        fig.tight_layout()
        written.append(save_figure(fig, folder / f"scatter_{_safe(metric)}.png"))
    names = list(plan.columns) + ([metric] if have_metric else [])
    if ok and names:
        cols = min(len(names), 3)
        rows_n = (len(names) + cols - 1) // cols
        fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.2 * rows_n), squeeze=False)
        for ax, name in zip(axes.flat, names, strict=False):
            ax.hist([r[name] for r in ok], bins=max(5, min(50, int(math.sqrt(len(ok))) * 2)))
            ax.set_xlabel(name, fontsize=8)
        for ax in list(axes.flat)[len(names):]:
            ax.set_visible(False)
        fig.tight_layout()
        written.append(save_figure(fig, folder / "histograms.png"))
    return written


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


# --------------------------------------------------------------------------------------------
# Executors


@dataclass
class Outcome:
    out: Path
    table: Path
    summary: dict[str, Any]
    computed: list[int]  # runs computed by this call (in completion order)
    skipped: int  # finished runs found in the folder and kept
    incomplete: list[int]  # runs neither finished before nor now (interrupted, lost workers)
    files: list[Path] = field(default_factory=list)


class _Progress:
    """A tqdm bar on a terminal (rate and ETA), else a line per tenth of the runs with the
    elapsed time and the ETA from this session's pace; the last line says 100 %."""

    def __init__(self, total: int, initial: int, enabled: bool):
        self.total, self.n, self.failed, self.enabled = total, initial, 0, enabled
        self.initial, self.t0 = initial, time.perf_counter()
        self.bar = None
        self.last = 10 * initial // max(total, 1)
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="run", file=sys.stderr,
                            dynamic_ncols=True)

    def update(self, status: str) -> None:
        self.n += 1
        self.failed += status != "ok"
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed, refresh=False)
        elif self.enabled:
            tenth = 10 * self.n // max(self.total, 1)
            if tenth != self.last:
                self.last = tenth
                print(self.line(), file=sys.stderr, flush=True)

    def line(self) -> str:
        elapsed = time.perf_counter() - self.t0
        done = self.n - self.initial
        left = self.total - self.n
        eta = f", ETA {_clock(elapsed / done * left)}" if done and left else ""
        return (f"campaign: {self.n}/{self.total} runs ({100 * self.n // max(self.total, 1)} %, "
                f"{self.failed} failed), {_clock(elapsed)} elapsed{eta}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


@dataclass
class Lost:
    """A run whose worker did not return (process died, cluster lost it): not recorded, so a
    resume computes it again."""

    index: int
    message: str


def _serial(plan: Plan, todo: list[int]):
    for i in todo:
        yield execute_run(plan, i)


def _ignore_sigint() -> None:
    """Ctrl-C is for the coordinator: it cancels the queue and lets running runs finish and be
    saved, instead of every worker dying with a traceback."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool(plan: Plan, todo: list[int], workers: int):
    import multiprocessing as mp
    import signal
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # spawn: a clean interpreter per worker (no forked C library or thread state); each
    # worker loads the model once (_MODELS) and keeps it for all its runs.
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                             initializer=_ignore_sigint) as ex:
        # Workers start at submit: SIGINT ignored meanwhile, so they inherit the ignored
        # disposition through exec and a Ctrl-C during their start-up prints no traceback.
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            futures = {ex.submit(execute_run, plan, i): i for i in todo}
        finally:
            signal.signal(signal.SIGINT, handler)
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # the worker process, not the run, failed
                    yield Lost(futures[fut], f"{type(exc).__name__}: {exc}")
        finally:
            for fut in futures:
                fut.cancel()


@dataclass(frozen=True)
class TLS:
    """Certificates of a TLS connection to a Dask scheduler (PEM files): the certificate
    authority that signed the scheduler's and workers' certificates, and this client's own
    certificate and key, which the scheduler checks in turn (mutual TLS)."""

    ca: Path
    cert: Path
    key: Path

    def security(self):
        from distributed.security import Security

        for option, path in (("--tls-ca", self.ca), ("--tls-cert", self.cert),
                             ("--tls-key", self.key)):
            if not Path(path).is_file():
                raise InputError("(command line)", option, show(str(path)),
                                 "an existing PEM file")
        return Security(tls_ca_file=str(self.ca), tls_client_cert=str(self.cert),
                        tls_client_key=str(self.key), require_encryption=True)


def _connect(address: str, tls: TLS | None):
    """A distributed Client: over TLS with the given certificates (a tls:// address), or over
    plain TCP with a warning (anyone who reaches such a scheduler runs code on its workers)."""
    from distributed import Client

    scheme = address.split("://", 1)[0] if "://" in address else "tcp"
    if tls is not None and scheme != "tls":
        raise InputError("(command line)", "--scheduler", show(address),
                         "a tls://host:port address (TLS certificates were given)")
    if tls is None and scheme == "tls":
        raise InputError("(command line)", "--scheduler", show(address),
                         "--tls-ca, --tls-cert and --tls-key with a tls:// address")
    security = tls.security() if tls is not None else None
    if tls is None:
        print(f"campaign: {address} is plain TCP: neither encrypted nor authenticated, so "
              "anyone who reaches the scheduler can run code on its workers; use tls:// with "
              "--tls-ca/--tls-cert/--tls-key (docs/campaigns.md)", file=sys.stderr)
    try:
        return Client(address, timeout="20s", security=security)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("(command line)", "--scheduler", show(address),
                         f"the address of a running Dask scheduler that accepts this "
                         f"client ({type(exc).__name__}: {exc})") from None


def _dask(plan: Plan, todo: list[int], address: str, tls: TLS | None = None):
    from distributed import as_completed

    client = _connect(address, tls)
    try:
        [shared] = client.scatter([plan], broadcast=True)
        futures = {client.submit(execute_run, shared, i, pure=False): i for i in todo}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:  # e.g. KilledWorker: the cluster lost the task
                yield Lost(futures[fut], f"{type(exc).__name__}: {exc}")
    finally:
        client.close()


def run_campaign(campaign: str | Path | Plan, out: str | Path | None = None, workers: int = 1,
                 scheduler: str | None = None, progress: bool = True,
                 plots: bool = True, tls: TLS | None = None) -> Outcome:
    """Run (or resume) a campaign; finished runs in `out` are kept, the others computed.
    scheduler: a Dask scheduler's address instead of local workers, tls:// with `tls`."""
    plan = campaign if isinstance(campaign, Plan) else load_campaign(campaign)
    if out is not None:
        out_dir = Path(out)
    elif plan.output is not None:
        out_dir = plan.output
    else:
        out_dir = Path("results") / Path(plan.file).stem
    store = Store(out_dir, plan)
    done = store.done()
    todo = [i for i in range(plan.runs) if i not in done]
    bar = _Progress(plan.runs, plan.runs - len(todo), progress)
    computed: list[int] = []
    if scheduler:
        source = _dask(plan, todo, scheduler, tls)
    elif workers > 1 and len(todo) > 1:
        source = _pool(plan, todo, workers)
    else:
        source = _serial(plan, todo)
    try:
        for rec in source:
            if isinstance(rec, Lost):
                print(f"campaign: run {rec.index} lost ({rec.message}); a resume will redo it",
                      file=sys.stderr)
                continue
            store.save(rec)
            computed.append(rec.index)
            bar.update(rec.row["status"])
    finally:
        source.close()  # cancels what is still queued and shuts the pool or client down
        bar.close()
        # Also on an interruption: merge what is finished, so nothing is lost from view.
        rows = store.rows()
        table = write_table(rows, out_dir / "results.parquet", plan)
        summary = summarize(rows, plan)
        write_json(out_dir / "summary.json", summary)
    files = [table, out_dir / "summary.json"]
    if plots:
        files += plot(rows, plan, out_dir / "plots")
    incomplete = sorted(set(range(plan.runs)) - store.done())
    return Outcome(out_dir, table, summary, computed, len(done & set(range(plan.runs))),
                   incomplete, files)


# --------------------------------------------------------------------------------------------
# Command line


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}: expected an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"got {text!r}: expected an integer >= 1")
    return value


def add_campaign_parser(sub) -> None:
    c = sub.add_parser("campaign", help="Monte-Carlo campaign of a scenario (docs/campaigns.md)")
    c.add_argument("campaign", type=Path)
    c.add_argument("--workers", type=_positive_int, default=1,
                   help="local worker processes (default 1: in this process)")
    c.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. "
                   "tls://host:8786 with the three --tls options (tcp:// is unencrypted "
                   "and unauthenticated); its workers need slosh and the scenario's files "
                   "at the same paths")
    c.add_argument("--tls-ca", type=Path, help="PEM file of the certificate authority of the "
                   "scheduler's and workers' certificates")
    c.add_argument("--tls-cert", type=Path, help="PEM file of this client's certificate")
    c.add_argument("--tls-key", type=Path, help="PEM file of this client's private key")
    c.add_argument("--out", type=Path, help="output folder (default: the campaign's output, "
                   "or results/<campaign stem>)")
    c.add_argument("--no-plots", action="store_true", help="skip the plots")
    c.set_defaults(func=cmd_campaign)


def cmd_campaign(args) -> int:
    import signal

    # Ctrl-C must reach us even when the parent left SIGINT ignored (inherited disposition)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    wall = time.perf_counter()
    try:
        given = [a for a in (args.tls_ca, args.tls_cert, args.tls_key) if a is not None]
        if given and len(given) != 3:
            raise InputError("(command line)", "--tls-ca/--tls-cert/--tls-key",
                             show([str(a) for a in given]), "all three files, or none")
        tls = TLS(args.tls_ca, args.tls_cert, args.tls_key) if given else None
        oc = run_campaign(args.campaign, args.out, args.workers, args.scheduler,
                          progress=True, plots=not args.no_plots, tls=tls)
    except KeyboardInterrupt:
        print("\ninterrupted: finished runs are kept; run the same command again to resume",
              file=sys.stderr)
        return 130
    print(format_summary(oc.summary))
    wall = time.perf_counter() - wall
    n = len(oc.computed)
    print(f"{n} runs computed in {wall:.1f} s ({n / wall:.2f} runs/s), {oc.skipped} kept "
          f"from before")
    for p in oc.files:
        print(f"  wrote {p}")
    if oc.incomplete:
        print(f"error: {len(oc.incomplete)} runs did not finish (first: {oc.incomplete[:5]}); "
              "run the same command again to resume", file=sys.stderr)
        return 1
    return 0
