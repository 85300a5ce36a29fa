"""FMI 2.0 export of the whole vehicle (the generated plant: generator/fmu_plant.py,
templates/fmi/plant_*.j2, docs/fmu.md). Checked: FMPy's validator; a replay of the ALINA
terminal descent (the GNC commands recorded from a runtime run, fed to the FMU as input tables)
against the runtime, Co-Simulation to 1e-9 (its RK4 loop) and Model Exchange with CVode (rtol
1e-10) to 1e-6 of each channel's scale (its adaptive integrator at rtol 1e-12: measured 3.5e-9
over 1 s at the scenario's 0.01 s); the propellant used against thrust / (Isp g0) integrated
over the commands; tanks running dry and a flame-out as state events (Model Exchange) and
shortened steps (Co-Simulation) at the analytic times; the source FMU built by FMPy's CMake
project; bad parameters rejected with a message. FMUs are built from copies of the committed
generated models, so generated/ is never touched.
"""

from __future__ import annotations

import copy
import json
import math
import shutil
import subprocess
import sys
import zipfile
from ctypes import byref
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu

from slosh.generator.emit_fmu import build_fmu, cli_fmu
from slosh.generator.plant import G0
from slosh.generator.vehicle import load_vehicle
from slosh.runtime.core.plantloop import PlantLoop
from slosh.runtime.core.scenario import initial_state, load_scenario
from slosh.runtime.core.simulate import Simulation

ROOT = Path(__file__).resolve().parent.parent
TERMINAL = ROOT / "scenarios" / "alina_terminal.yaml"
MU_MOON = 4.9048695e12  # m^3/s^2, as scenarios/gnc/alina.py's moon_gravity
GNC_PERIOD = 0.05  # s, alina_terminal.yaml's GNC at 20 Hz
CS_TOL = 1e-9
ME_TOL = 1e-6
ME_RTOL = 1e-10
REF_RTOL, REF_ATOL = 1e-12, 1e-15  # the adaptive reference's DOP853


# --- helpers -----------------------------------------------------------------------------
def copy_model(root: Path, name: str) -> Path:
    folder = root / name
    shutil.copytree(ROOT / "generated" / name, folder, ignore=shutil.ignore_patterns("*.fmu"))
    return folder


@pytest.fixture(scope="module")
def alina(tmp_path_factory) -> tuple[Path, dict]:
    folder = copy_model(tmp_path_factory.mktemp("fmu"), "alina_like")
    return build_fmu(folder), json.loads((folder / "manifest.json").read_text())


def terminal_run(duration: float, step: float = 0.01, sample_every: int = 5,
                 commands: tuple | None = None) -> dict:
    """The runtime (engine c) on alina_terminal.yaml; its GNC's commands recorded at every
    update as the plant's whole input vector (t, u) and as the GNC's own command dictionaries
    ("cmd": (t, dict), what `adaptive_reference` replays). With `commands`, a replay of the
    input vectors instead of the GNC (at another step)."""
    sc = load_scenario(TERMINAL)
    sc.duration, sc.step, sc.sample_every = duration, step, sample_every
    sim = Simulation(sc)
    loop = PlantLoop(sim)
    ut: list[float] = []
    rows: list[np.ndarray] = []
    cmds: list[tuple[float, dict]] = []
    gnc, controller = loop._gnc, sim.controller

    def commanded(t: float, view) -> dict:
        cmd = controller(t, view) or {}
        cmds.append((t, copy.deepcopy(cmd)))
        return cmd

    def recorded(t: float) -> None:
        if commands is None:
            gnc(t)
        else:
            k = int(np.searchsorted(commands[0], t + 1e-9) - 1)
            loop.u[:] = commands[1][k]
            loop.plant.apply_inputs()
        ut.append(t)
        rows.append(loop.u.copy())

    sim.controller = commanded
    loop._gnc = recorded
    res = loop.run()
    z0 = np.concatenate([initial_state(sim.model, sc, sim.spec), sim.mci.initial_masses()])
    return {"t": np.array(res.t), "x": np.array(res.x), "y": np.array(res.y),
            "e": np.array(res.e), "extra": list(res.extra_names), "ut": np.array(ut),
            "u": np.array(rows), "z0": z0, "s": loop.settings(), "step": step, "cmd": cmds}


def adaptive_reference(gnc: dict, duration: float) -> dict:
    """The accurate reference of Model Exchange: the runtime's Python engine with its adaptive
    integrator (DOP853 between the law updates, the same discrete updates every `step` as the
    RK4 loops) at REF_RTOL / REF_ATOL, replaying the GNC's recorded command dictionaries at
    their update times; every step sampled."""
    sc = load_scenario(TERMINAL)
    sc.duration, sc.step, sc.sample_every = duration, gnc["step"], 1
    sc.engine, sc.integrator, sc.rtol, sc.atol = "python", "adaptive", REF_RTOL, REF_ATOL
    sim = Simulation(sc)
    replay = iter(gnc["cmd"])

    def replayed(t: float, view) -> dict:
        t_cmd, cmd = next(replay)
        assert abs(t_cmd - t) <= 1e-9, (t_cmd, t)  # the same update times
        return copy.deepcopy(cmd)

    sim.controller = replayed
    res = sim.run()
    return {**gnc, "t": np.array(res.t), "x": np.array(res.x), "y": np.array(res.y)}


def start_values(man: dict, run: dict, mu: float = MU_MOON) -> dict[str, float]:
    """FMU start values for a runtime run: initial state, liquid masses, settings (NaN, the
    plant's 'none': ratio -1, com_override_on 0), the point-mass gravity inside."""
    pl, nx = man["plant"], len(man["states"])
    start = {n: float(v) for n, v in zip(pl["states"][:nx], run["z0"][:nx], strict=True)}
    start.update({f"m0_liq_{n[6:]}": float(v)
                  for n, v in zip(pl["states"][nx:], run["z0"][nx:], strict=True)})
    for n, v in zip(pl["settings"], run["s"], strict=True):
        if n.startswith("ratio_") and math.isnan(v):
            v = -1.0
        if n.startswith("com_override_"):
            start[f"com_override_on_{n[len('com_override_'):]}"] = float(not math.isnan(v))
            v = 0.0 if math.isnan(v) else v
        start[n] = float(v)
    start["mu_gravity"] = mu
    return start


def input_table(man: dict, ut: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The plant input vectors as FMPy's input table of the FMU's inputs (the hinge torques,
    not exported, must be 0: the runtime's runs here have no outside slosh law)."""
    names = man["plant"]["inputs"]
    fmu_in = [n for n in names if not n.startswith("tau_")]
    assert not np.any(u[:, [names.index(n) for n in names if n.startswith("tau_")]])
    sig = np.zeros(len(ut), dtype=[("time", float)] + [(n, float) for n in fmu_in])
    sig["time"] = ut
    for n in fmu_in:
        sig[n] = u[:, names.index(n)]
    return sig


def group(name: str, tanks: list[str]) -> str:
    """The quantity a channel measures: its name without tank, mode and vector component
    ('dtheta_y_BOT1_3' -> 'dtheta', 'r_bob_S_BOT1_3_x' -> 'r_bob_S', 'q_SN_2' -> 'q_SN')."""
    out, skip = [], False
    for tok in name.split("_"):
        if skip and tok.isdigit():
            skip = False
            continue
        skip = tok in tanks
        if not skip and tok not in ("x", "y", "z") and not (out == ["q", "SN"] and tok.isdigit()):
            out.append(tok)
    return "_".join(out)


def worst_deviation(man: dict, run: dict, res, rows: np.ndarray, sel: np.ndarray) -> tuple:
    """Largest |FMU - runtime| / scale over the states and model outputs at the runtime's
    samples `sel` (FMU rows `rows`). Scale: the largest magnitude over the run of the
    quantity (group): of all components of a vector (a small component of a large angular
    momentum is not measured on its own), of all tanks or modes for per-tank and per-mode
    channels (an empty tank's pendulum, held by the suppression spring, moves by 1e-7 rad);
    at least 1e-12 (zero channels)."""
    tanks = [t["name"] for t in man["tanks"]]
    states = man["states"]
    fmi_out = [f"y_{n}" if n in states else n for n in man["outputs"]]
    refs = [(n, run["x"][sel, j]) for j, n in enumerate(states)]
    refs += [(f, run["y"][sel, j]) for j, f in enumerate(fmi_out)]
    scale: dict[str, float] = {}
    for n, ref in refs:
        g = group(n.removeprefix("y_"), tanks)
        scale[g] = max(scale.get(g, 1e-12), float(np.max(np.abs(ref))))
    worst = (0.0, "")
    for n, ref in refs:
        dev = float(np.max(np.abs(res[n][rows] - ref))) / scale[group(n.removeprefix("y_"),
                                                                       tanks)]
        worst = max(worst, (dev, n))
    return worst


# --- validation and archive --------------------------------------------------------------
def test_validates_and_declares_the_plant(alina):
    fmu, man = alina
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    pl = man["plant"]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    # commands, loads, gravity in plant order; the hinge torques only with --hinge-torques
    assert inputs == [n for n in pl["inputs"] if not n.startswith("tau_")]
    assert var["throttle_main"].variability == "discrete" and var["g_N_x"].unit == "m/s2"
    assert var["tvc_y_main"].unit == "rad" and var["F_ext_S_x"].unit == "N"
    assert var["y_m_liq_BOT1"].unit == "kg" and var["mdot_BOT1"].unit == "kg/s"
    assert md.numberOfContinuousStates == len(pl["states"])
    assert md.numberOfEventIndicators == len(man["tanks"])
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert set(pl["settings"]) <= params
    assert {f"m0_liq_{t['name']}" for t in man["tanks"]} <= params
    assert float(var["m0_liq_BOT1"].start) > 0.0 and var["step"].variability == "fixed"
    for n in ("m_total", "com_S_x", "thrust_total", "y_m_liq_BOT1", "r_bob_S_BOT1_1_x",
              "max_psi_BOT1_1", "flameout_main", "suppressed_BOT1"):
        assert var[n].causality == "output"
    with zipfile.ZipFile(fmu) as zf:
        names = set(zf.namelist())
    assert {"sources/fmu.c", "sources/alina_like_plant.c", "sources/alina_like_plant.h",
            "sources/alina_like_model.c", "sources/alina_like_model.h",
            "binaries/linux64/alina_like.so"} <= names


def test_cli_builds_both_kinds(tmp_path):
    folder = copy_model(tmp_path, "one_tank")
    plant, eqs = tmp_path / "plant.fmu", tmp_path / "eqs.fmu"
    assert cli_fmu([str(folder), "-o", str(plant), "--quiet"]) == 0
    assert cli_fmu([str(folder), "-o", str(eqs), "--quiet", "--equations"]) == 0
    ins = {p: [v.name for v in fmpy.read_model_description(str(p)).modelVariables
               if v.causality == "input"] for p in (plant, eqs)}
    assert "suppress_fuel" in ins[plant] and "m_dry" not in ins[plant]
    assert "m_dry" in ins[eqs]  # the bare equations: mass properties are inputs
    fmi3 = tmp_path / "plant3.fmu"
    assert cli_fmu([str(folder), "-o", str(fmi3), "--quiet", "--fmi", "3"]) == 0
    assert fmpy.read_model_description(str(fmi3)).fmiVersion == "3.0"
    torques = tmp_path / "torques.fmu"
    assert cli_fmu([str(folder), "-o", str(torques), "--quiet", "--hinge-torques"]) == 0
    ins_t = [v.name for v in fmpy.read_model_description(str(torques)).modelVariables
             if v.causality == "input"]
    assert ins_t == ins[plant] + ["tau_y_ext_fuel_1", "tau_z_ext_fuel_1"]
    again = build_fmu(folder, tmp_path / "again.fmu")
    assert again.read_bytes() == plant.read_bytes()  # reproducible


# --- the ALINA terminal descent replayed ---------------------------------------------------
def replay_cs(fmu: Path, man: dict, run: dict):
    return fmpy.simulate_fmu(
        str(fmu), fmi_type="CoSimulation", start_time=run["t"][0], stop_time=run["t"][-1],
        output_interval=GNC_PERIOD, start_values=start_values(man, run),
        input=input_table(man, run["ut"], run["u"]),
        output=man["plant"]["states"] + [f"y_{n}" if n in man["states"] else n
                                          for n in man["outputs"]]
        + ["thrust_total", "F_thrust_S_x"])


def check_cs_replay(fmu: Path, man: dict, run: dict) -> None:
    res = replay_cs(fmu, man, run)
    rows = np.searchsorted(res["time"], run["t"] - 1e-9)
    assert np.max(np.abs(res["time"][rows] - run["t"])) < 1e-9
    dev, name = worst_deviation(man, run, res, rows, np.ones(len(run["t"]), bool))
    assert dev <= CS_TOL, (name, dev)
    # liquid masses, thrust and the propellant they used
    e = run["e"]
    for n in ("m_liq_BOT1", "m_liq_BFT2", "m_liq_MONS", "thrust_total"):
        ref = e[:, run["extra"].index(n)]
        assert np.max(np.abs(res[n][rows] - ref)) <= CS_TOL * np.max(np.abs(ref)), n
    check_propellant(man, run, res)


def check_propellant(man: dict, run: dict, res) -> None:
    """Propellant used = sum over the held commands of thrust / (Isp g0) times their time,
    from the vehicle file's propulsion (levels clamped to each propulsor's range)."""
    spec = load_vehicle(ROOT / "vehicles" / "alina_like.yaml")
    names = man["plant"]["inputs"]
    t_end = run["t"][-1]
    expected = 0.0
    for k, t in enumerate(run["ut"]):
        dt = min(run["ut"][k + 1] if k + 1 < len(run["ut"]) else t_end, t_end) - t
        u = dict(zip(names, run["u"][k], strict=True))
        for p in spec.propulsion:
            lo, hi = p.throttle_range
            levels = ([u[f"throttle_{p.name}"]] if p.kind == "engine"
                      else [u[f"level_{p.name}_{i + 1}"] for i in range(len(p.units))])
            flow = sum(min(max(v, lo), hi) for v in levels
                       if v > 0.0 and v >= 0.5 * lo) * p.thrust / (p.isp * G0)
            expected += flow * dt
    tanks = [f"m_liq_{t['name']}" for t in man["tanks"]]
    used = sum(res[n][0] - res[n][-1] for n in tanks)
    assert expected > 1.0  # kg: the engine burned
    assert abs(used - expected) <= 1e-9 * expected, (used, expected)


def test_co_simulation_replays_the_terminal_descent(alina):
    """20 s of the descent (400 GNC updates): every state and model output at every
    communication point, liquid masses, thrust, propellant used."""
    fmu, man = alina
    check_cs_replay(fmu, man, terminal_run(20.0))


@pytest.mark.slow
def test_co_simulation_replays_the_whole_terminal_descent(alina):
    """To touchdown (~210 s, ~4200 GNC updates)."""
    fmu, man = alina
    run = terminal_run(400.0)
    assert run["t"][-1] - run["t"][0] > 150.0  # stopped at touchdown
    check_cs_replay(fmu, man, run)


def check_me_replay(fmu: Path, man: dict, duration: float) -> float:
    """Model Exchange with CVode against the runtime's adaptive integrator replaying the same
    GNC commands at the scenario's own step (0.01 s: the plant's law-update period, the FMU's
    time events); both integrate the same held laws between updates, the reference to
    REF_RTOL, so the deviation is the FMU's (the runtime's RK4 at 0.01 s differs from both
    by ~4e-5 on the third slosh modes). Returns the worst deviation."""
    gnc = terminal_run(duration, sample_every=1)
    run = adaptive_reference(gnc, duration)
    assert np.array_equal(run["t"], gnc["t"])
    step = run["step"]
    res = fmpy.simulate_fmu(
        str(fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=ME_RTOL,
        start_time=run["t"][0], stop_time=run["t"][-1], output_interval=step,
        start_values=start_values(man, run), input=input_table(man, run["ut"], run["u"]),
        output=man["plant"]["states"] + [f"y_{n}" if n in man["states"] else n
                                          for n in man["outputs"]], record_events=True)
    # samples between GNC updates (at an input event FMPy's CVode has already set the new
    # commands when it records the left limit; the runtime's update times are taken as they
    # fell: its running sum of steps may put one a step late); the first FMU row at each time
    at_update = np.min(np.abs(run["t"][:, None] - run["ut"][None, :]), axis=1) < 1e-9
    sel = ~at_update
    rows = np.searchsorted(res["time"], run["t"][sel] - 1e-9)
    assert np.max(np.abs(res["time"][rows] - run["t"][sel])) < 1e-9
    dev, name = worst_deviation(man, run, res, rows, sel)
    assert dev <= ME_TOL, (name, dev)
    return dev


def test_model_exchange_replays_the_terminal_descent(alina):
    fmu, man = alina
    check_me_replay(fmu, man, 1.0)


# --- FMI 3.0 ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def alina3(tmp_path_factory) -> tuple[Path, dict]:
    folder = copy_model(tmp_path_factory.mktemp("fmu3"), "alina_like")
    return build_fmu(folder, fmi_version=3), json.loads((folder / "manifest.json").read_text())


def test_fmi3_validates_and_replays_the_terminal_descent(alina3):
    """The FMI 3.0 FMU (`--fmi 3`): FMPy's validator; Co-Simulation replays 5 s of the
    descent against the runtime like the FMI 2.0 FMU (every state and model output at every
    communication point, liquid masses, thrust, propellant used)."""
    fmu, man = alina3
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.fmiVersion == "3.0" and md.modelExchange and md.coSimulation
    var = {v.name: v for v in md.modelVariables}
    assert var["suppress_BOT1"].type == "Boolean" and var["chart_BOT1_1"].type == "Int32"
    assert var["m_total"].type == "Float64" and var["time"].causality == "independent"
    assert len(md.eventIndicators) == len(man["tanks"])
    with zipfile.ZipFile(fmu) as zf:
        assert "binaries/x86_64-linux/alina_like.so" in zf.namelist()
        assert "sources/buildDescription.xml" in zf.namelist()
    check_cs_replay(fmu, man, terminal_run(5.0))


def test_fmi3_model_exchange_replays_the_terminal_descent(alina3):
    """FMI 3.0 Model Exchange with CVode against the runtime's adaptive integrator, as the
    FMI 2.0 FMU (1 s)."""
    fmu, man = alina3
    check_me_replay(fmu, man, 1.0)


def test_fmi3_equals_fmi2_to_the_bit(alina, alina3):
    """Both versions run one plant layer: the same run with a tank running dry gives every
    output identical to the bit in both kinds."""
    outs = ["m_total", "theta_y_BOT1_1", "dtheta_z_UFT1_2", "m_liq_UOT1", "thrust_total",
            "flameout_main", "chart_BOT1_1", "suppressed_BOT1", "f_S_x"]
    sig = np.array([(0.0, 1.0, 0.02, True), (0.6, 0.5, -0.02, False), (1.5, 0.5, -0.02, False)],
                   dtype=[("time", float), ("throttle_main", float), ("tvc_y_main", float),
                          ("suppress_BOT2", bool)])
    for kind in ("CoSimulation", "ModelExchange"):
        res = [fmpy.simulate_fmu(str(f), fmi_type=kind, stop_time=1.5, output_interval=0.05,
                                 relative_tolerance=ME_RTOL, input=sig, output=outs,
                                 start_values={"m0_liq_UOT1": 0.3, "g_N_x": -1.62})
               for f in (alina[0], alina3[0])]
        assert res[0]["m_liq_UOT1"][-1] == 0.0  # ran dry
        assert len(res[0]) == len(res[1])
        for n in ["time", *outs]:
            assert np.array_equal(res[0][n], res[1][n]), (kind, n)


@pytest.mark.slow
def test_model_exchange_replays_longer(alina):
    fmu, man = alina
    check_me_replay(fmu, man, 6.0)


# --- pendulum charts ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def one_tank(tmp_path_factory) -> tuple[Path, dict]:
    folder = copy_model(tmp_path_factory.mktemp("fmu"), "one_tank")
    return build_fmu(folder), json.loads((folder / "manifest.json").read_text())


def replay_chart_case(fmu: Path, man: dict, fmi_type: str, step: float, duration: float,
                      law: str = "rod", adaptive: bool = False):
    """one_tank under 2000 N with its rod started at 900 deg/s about z_T (issue 18's case,
    docs/conventions.md "Pendulum charts"): the runtime (engine c; `adaptive`: the Python
    engine's adaptive integrator at REF_RTOL, the same switches at the same law updates) and
    the FMU from the same start; the worst deviation over every state (the angles in the chart
    in use) and model output (the chart-0 output angles) at every sample of the runtime."""
    def scenario():
        sc = load_scenario(ROOT / "scenarios" / "one_tank_thrust.yaml")
        sc.initial = {**sc.initial, "dtheta_z_fuel_1": math.radians(900.0)}
        sc.duration, sc.step, sc.engine, sc.damping_law = duration, step, "c", law
        return sc

    sc = scenario()
    sim = Simulation(sc)
    loop = PlantLoop(sim)
    res = loop.run()
    if adaptive:
        ref = scenario()
        ref.engine, ref.integrator, ref.rtol, ref.atol = "python", "adaptive", REF_RTOL, REF_ATOL
        res = Simulation(ref).run()
    assert res.info["monitor"][0]["chart_switches"] >= 9  # every ~0.1 s
    t = np.array(res.t)
    run = {"t": t, "x": np.array(res.x), "y": np.array(res.y), "s": loop.settings(),
           "z0": np.concatenate([initial_state(sim.model, sc, sim.spec),
                                 sim.mci.initial_masses()])}
    out = fmpy.simulate_fmu(
        str(fmu), fmi_type=fmi_type, solver="CVode", relative_tolerance=ME_RTOL,
        start_time=t[0], stop_time=t[-1], output_interval=0.05 if fmi_type == "CoSimulation"
        else step, start_values=start_values(man, run, mu=0.0),
        input=input_table(man, np.array([t[0], t[-1]]), np.array([loop.u, loop.u])),
        output=man["plant"]["states"] + [f"y_{n}" if n in man["states"] else n
                                          for n in man["outputs"]])
    rows = np.searchsorted(out["time"], t - 1e-9)
    sel = np.abs(out["time"][np.minimum(rows, len(out) - 1)] - t) < 1e-9
    # every FMU time compared (ME: the first row at a time event, before its update)
    assert sel.sum() == len(np.unique(out["time"]))
    return worst_deviation(man, run, out, rows[sel], sel)


@pytest.mark.parametrize("law", ["rod", "joint"])
def test_co_simulation_follows_the_chart_switches(one_tank, law):
    """The switches inside the FMU (its own discrete state, between the plant's steps):
    Co-Simulation replays the runtime through them to rounding, under either damping law
    (the FMU parameter damping_law, from the runtime's settings)."""
    dev, name = replay_chart_case(*one_tank, "CoSimulation", 0.01, 2.0, law)
    assert dev <= CS_TOL, (name, dev)


def test_model_exchange_follows_the_chart_switches(one_tank):
    """Model Exchange: the switches at the law updates (time events every `step`, the
    pendulum states re-based there). CVode against the runtime's adaptive integrator at the
    scenario's step 0.01 s (the same switches at the same updates; measured: 6.6e-9 of the
    angles' scale over 1 s, 9 switches; the runtime's RK4 at 0.002 s is 2.9e-6 away)."""
    dev, name = replay_chart_case(*one_tank, "ModelExchange", 0.01, 1.0, adaptive=True)
    assert dev <= ME_TOL, (name, dev)


# --- tanks running dry, flame-out ----------------------------------------------------------
def test_tanks_run_dry_and_the_engine_flames_out_as_events(alina):
    """Full throttle with a little oxidizer: the upper tanks (in series before the bottom
    ones) run dry first, then the bottom ones, and the engine flames out. Both times follow
    from the oxidizer flow F / (Isp g0) mr / (1 + mr) shared by the two branches; Model
    Exchange lands on them as state events, Co-Simulation by shortening a step."""
    fmu, man = alina
    spec = load_vehicle(ROOT / "vehicles" / "alina_like.yaml")
    main = next(p for p in spec.propulsion if p.name == "main")
    q = main.thrust / (main.isp * G0) * main.mixture_ratio / (1 + main.mixture_ratio) / 2
    m_up, m_bottom = 0.3, 0.5  # kg per oxidizer tank
    start = {"m0_liq_UOT1": m_up, "m0_liq_UOT2": m_up, "m0_liq_BOT1": m_bottom,
             "m0_liq_BOT2": m_bottom}
    t_up, t_out = m_up / q, (m_up + m_bottom) / q
    stop = t_out + 0.5
    sig = np.array([(0.0, 1.0), (stop, 1.0)], dtype=[("time", float), ("throttle_main", float)])
    outs = ["m_liq_UOT1", "m_liq_BOT1", "flameout_main", "t_flameout_main", "thrust_total"]
    me = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                           relative_tolerance=ME_RTOL, stop_time=stop, output_interval=0.1,
                           start_values=start, input=sig, output=outs, record_events=True)
    cs = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=stop,
                           output_interval=0.1, start_values=start, input=sig, output=outs)
    for res, tol in ((me, 1e-9), (cs, 1e-12)):
        assert res["flameout_main"][-1] == 1.0 and res["thrust_total"][-1] == 0.0
        assert res["t_flameout_main"][-1] == pytest.approx(t_out, rel=tol)
        assert res["m_liq_UOT1"][-1] == 0.0 and res["m_liq_BOT1"][-1] == 0.0
    # the event times in Model Exchange (two rows at each: before and after)
    t = me["time"]
    events = t[1:][np.diff(t) == 0.0]
    for t_ev in (t_up, t_out):
        assert np.min(np.abs(events - t_ev)) <= 1e-9 * t_ev
    # the upper tank ran dry first: the bottom one full until then
    i = np.searchsorted(t, t_up - 1e-6)
    assert me["m_liq_BOT1"][i] == pytest.approx(m_bottom, rel=1e-12)


# --- the source FMU on another platform ----------------------------------------------------
def test_sources_build_with_fmpys_cmake_project(tmp_path):
    """The FMU's sources/ compiled by fmpy.build (CMake) as an importer would, the binary
    then gives what the shipped one gives."""
    pytest.importorskip("fmpy.build")
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed")
    from fmpy.build import build_platform_binary

    fmu = build_fmu(copy_model(tmp_path, "one_tank"))
    unzipped = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "build")
    assert (unzipped / "binaries" / "x86_64-linux" / "one_tank.so").is_file() or \
        (unzipped / "binaries" / "linux64" / "one_tank.so").is_file()
    cols = [("time", float), ("F_ext_S_x", float), ("g_N_z", float), ("T_ext_S_y", float)]
    sig = np.array([(0.0, 2000.0, -1.0, 0.2), (2.0, 2000.0, -1.0, 0.2)], dtype=cols)
    kw = dict(fmi_type="CoSimulation", stop_time=2.0, output_interval=0.01, input=sig,
              start_values={"theta_y_fuel_1": 0.1},
              output=["theta_y_fuel_1", "omega_SN_S_y", "m_liq_fuel", "a_axial_fuel"])
    a = fmpy.simulate_fmu(str(fmu), **kw)
    b = fmpy.simulate_fmu(str(unzipped), **kw)
    for n in kw["output"]:
        scale = max(float(np.max(np.abs(a[n]))), 1e-12)
        assert np.max(np.abs(a[n] - b[n])) <= 1e-12 * scale, n
    assert np.ptp(a["theta_y_fuel_1"]) > 0.05  # it sloshed


# --- bad input ---------------------------------------------------------------------------
def bad_parameter_report(fmu_path: str) -> dict:
    """Bad parameters and inputs given to alina_like's FMU: for each case, did the call fail
    and what was logged? Run in a subprocess (a crash could not take pytest down)."""
    from fmpy import calloc, free
    from fmpy.logging import addLoggerProxy

    messages: list[str] = []

    def logger(_env, _instance, status, category, message):
        messages.append(message.decode())

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    md = fmpy.read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = fmpy.extract(fmu_path, str(Path(fmu_path).parent / "bad"))
    report: dict = {}

    def new() -> FMU2Slave:
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="alina_like",
                      instanceName="bad")
        s.instantiate(callbacks=callbacks)
        s.setupExperiment(startTime=0.0)
        return s

    def case(label: str, fn, *args) -> None:
        n0 = len(messages)
        try:
            fn(*args)
            failed = False
        except FMICallException:
            failed = True
        report[label] = {"failed": failed, "messages": messages[n0:]}

    s = new()
    case("negative_m0", s.setReal, [vr["m0_liq_BOT1"]], [-1.0])
    case("flag_as_real", s.setReal, [vr["com_override_on_BOT1"]], [1.0])  # a Boolean
    case("nan_throttle", s.setReal, [vr["throttle_main"]], [float("nan")])
    case("set_output", s.setReal, [vr["thrust_total"]], [1.0])
    case("mass_state", s.setReal, [vr["m_liq_BOT1"]], [1.0])
    s.setReal([vr["angle_bound"]], [0.0])
    s.enterInitializationMode()
    case("bad_setting_at_init", s.exitInitializationMode)
    s.freeInstance()
    s = new()
    s.setReal([vr["m0_liq_BOT1"]], [1e9])  # beyond the tank's capacity
    s.enterInitializationMode()
    case("overfull_tank", s.exitInitializationMode)
    s.freeInstance()
    s = new()
    s.enterInitializationMode()
    s.exitInitializationMode()
    case("step_fixed_after_init", s.setReal, [vr["step"]], [0.02])
    case("bad_tunable_setting", s.setInteger, [vr["damping_law"]], [2])
    case("good_tunable_setting", s.setReal, [vr["c_theta_BOT1_1"]], [0.1])
    case("step_after_good", s.doStep, 0.0, 0.05)
    s.terminate()
    s.freeInstance()
    return report


def test_bad_parameters_are_rejected_with_a_message(alina):
    fmu, _man = alina
    code = ("import json, sys; from tests.test_fmu import bad_parameter_report; "
            "print(json.dumps(bad_parameter_report(sys.argv[1])))")
    proc = subprocess.run([sys.executable, "-c", code, str(fmu)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rep = json.loads(proc.stdout.strip().splitlines()[-1])
    expect = {"negative_m0": "m0_liq_BOT1", "flag_as_real": "com_override_on_BOT1 is Boolean",
              "nan_throttle": "throttle_main", "set_output": "thrust_total",
              "mass_state": "m0_liq_BOT1", "bad_setting_at_init": "angle_bound",
              "overfull_tank": "m_liq_BOT1", "step_fixed_after_init": "step",
              "bad_tunable_setting": "damping_law"}
    for label, name in expect.items():
        assert rep[label]["failed"], label
        assert any(name in m for m in rep[label]["messages"]), (label, rep[label])
    assert not rep["good_tunable_setting"]["failed"] and not rep["step_after_good"]["failed"]


# --- FMU state ------------------------------------------------------------------------------
def _state_case(fmu: Path, kind: str) -> None:
    """alina_like with little oxidizer in the upper tanks (their branches switch to the bottom
    tanks after the state is taken), a slosh disturbance and throttle changes: get the FMU state,
    run 2 s with a command sequence, set the state, run the same again: every output and
    state identical to the bit; the state serialized and deserialized into a second instance
    runs the same bits too. `kind`: CoSimulation (the plant's steps) or ModelExchange (explicit
    Euler through the time events, as an importer's solver)."""
    from ctypes import POINTER, c_double

    from fmpy.fmi2 import FMU2Model

    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.valueReference for v in md.modelVariables
            if v.causality == "output" and v.type == "Real"]
    unzipped = fmpy.extract(str(fmu))
    cls = FMU2Slave if kind == "CoSimulation" else FMU2Model
    nz, ni = md.numberOfContinuousStates, md.numberOfEventIndicators

    def new():
        f = cls(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="alina_like",
                instanceName=f"state{len(fmus)}")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setReal([vr["m0_liq_UOT1"], vr["m0_liq_UOT2"], vr["theta_y_BOT1_1"], vr["g_N_x"],
                   vr["throttle_main"], vr["mu_gravity"]], [0.05, 0.05, 0.05, 0.0, 0.6, 0.0])
        f.exitInitializationMode()
        f.z, f.dz = np.zeros(nz), np.zeros(nz)
        f.t = 0.0
        if kind == "ModelExchange":
            f.ev = f.newDiscreteStates()
            f.enterContinuousTimeMode()
            f.getContinuousStates(f.z.ctypes.data_as(POINTER(c_double)), nz)
        fmus.append(f)
        return f

    def run(f, t_end: float, throttle: float) -> np.ndarray:
        """Throttle set, then to t_end: CS in steps of 0.05 s; ME Euler at 1 ms"""
        if kind == "ModelExchange":
            f.enterEventMode()  # an input event: discrete inputs are set in event mode
        f.setReal([vr["throttle_main"], vr["tvc_y_main"]], [throttle, 0.02 * throttle])
        if kind == "CoSimulation":
            while f.t < t_end - 1e-9:
                f.doStep(f.t, 0.05)
                f.t = round(f.t + 0.05, 9)
        else:
            f.ev = f.newDiscreteStates()
            f.enterContinuousTimeMode()
            f.getContinuousStates(f.z.ctypes.data_as(POINTER(c_double)), nz)
            ind = np.zeros(ni)
            while f.t < t_end - 1e-9:
                f.getDerivatives(f.dz.ctypes.data_as(POINTER(c_double)), nz)
                f.z += 1e-3 * f.dz
                f.t = round(f.t + 1e-3, 9)
                f.setTime(f.t)
                f.setContinuousStates(f.z.ctypes.data_as(POINTER(c_double)), nz)
                f.getEventIndicators(ind.ctypes.data_as(POINTER(c_double)), ni)
                f.completedIntegratorStep()
                if f.t >= f.ev[5] - 1e-12 or np.any(ind <= 0.0):  # time or state event
                    f.enterEventMode()
                    f.ev = f.newDiscreteStates()
                    f.enterContinuousTimeMode()
                    f.getContinuousStates(f.z.ctypes.data_as(POINTER(c_double)), nz)
        return np.array(f.getReal(outs))

    def sequence(f) -> np.ndarray:
        return np.concatenate([run(f, f.t + 1.0, 1.0), run(f, f.t + 1.0, 0.4)])

    fmus: list = []
    a = new()
    run(a, 0.5, 0.6)
    state = a.getFMUstate()
    t0 = a.t
    ev0 = getattr(a, "ev", None)
    z0 = a.z.copy()
    first = sequence(a)
    a.setFMUstate(state)
    a.t, a.ev, a.z = t0, ev0, z0.copy()
    again = sequence(a)
    assert np.array_equal(first, again)
    i_up = outs.index(vr["y_m_liq_UOT1"])
    assert first[i_up] == 0.0  # the upper tank ran dry after the state (a discrete change)
    # serialized, into another instance
    blob = a.serializeFMUstate(state)
    b = new()
    run(b, 0.2, 0.9)  # elsewhere
    restored = b.deSerializeFMUstate(blob)
    b.setFMUstate(restored)
    b.t, b.ev, b.z = t0, ev0, z0.copy()
    assert np.array_equal(sequence(b), first)
    assert len(blob) == len(a.serializeFMUstate(state))
    for f, st in ((a, state), (b, restored)):
        f.freeFMUstate(st)
        f.terminate()
        f.freeInstance()


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_fmu_state_returns_to_the_bit(alina, kind):
    fmu, _man = alina
    md = fmpy.read_model_description(str(fmu))
    for part in (md.coSimulation, md.modelExchange):
        assert part.canGetAndSetFMUstate and part.canSerializeFMUstate
    _state_case(fmu, kind)


def test_bad_serialized_states_are_refused(alina):
    """A truncated or altered byte string, or a Model Exchange state given to a Co-Simulation
    instance: refused with a message, the instance unchanged."""
    fmu, _man = alina
    md = fmpy.read_model_description(str(fmu))
    unzipped = fmpy.extract(str(fmu))
    from fmpy.fmi2 import FMU2Model

    cs = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="alina_like",
                   instanceName="cs")
    me = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="alina_like",
                   instanceName="me")
    for f in (cs, me):
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
    blob = cs.serializeFMUstate(cs.getFMUstate())
    me_blob = me.serializeFMUstate(me.getFMUstate())
    bad = bytearray(blob)
    bad[len(b"slosh-fmu-state") + 3] ^= 0x01  # in the GUID
    for data in (blob[:-1], bytes(bad), me_blob):
        with pytest.raises(FMICallException):
            cs.setFMUstate(cs.deSerializeFMUstate(data))
    cs.doStep(0.0, 0.05)  # still usable
    for f in (cs, me):
        f.terminate()
        f.freeInstance()


# --- the FMI layer in C, under the sanitizers ----------------------------------------------
@pytest.mark.parametrize("name", ["one_tank", "callisto_like"])
def test_fmi_layer_is_sanitizer_clean(tmp_path, name):
    """tests/c/fmu_harness.c drives the FMU's sources through the FMI functions alone (two
    CS instances identical to the bit, ME through its events, bad calls), compiled strictly
    with ASan and UBSan."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    from slosh.generator.emit_fmu import fmi2_headers

    fmu = build_fmu(copy_model(tmp_path, name))
    src = tmp_path / "src"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(src)
    md = fmpy.read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.name == "m_total" or
               (v.causality == "output" and v.initial == "calculated" and "m_liq" not in v.name
                and v.valueReference > var["cs_step"].valueReference and v.type == "Real")]
    sets = []
    for v in inputs:  # a little of everything
        if v.name.startswith(("throttle_", "level_")):
            sets.append(f"{v.valueReference}=0.8")
        elif v.name.startswith(("tvc_y_", "T_ext_S_")):
            sets.append(f"{v.valueReference}=0.01")
        elif v.name == "g_N_x":
            sets.append(f"{v.valueReference}=-1.6")
    theta = next(v for v in md.modelVariables if v.name.startswith("theta_y_"))
    sets.append(f"{theta.valueReference}=0.1")
    exe = tmp_path / "harness"
    files = sorted(str(p) for p in (src / "sources").glob("*.c"))
    res = subprocess.run([cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O1", "-g",
                          "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                          "-fno-omit-frame-pointer", f"-I{fmi2_headers()}",
                          f"-I{src / 'sources'}", "-o", str(exe),
                          str(ROOT / "tests" / "c" / "fmu_harness.c"), *files, "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    nz = md.numberOfContinuousStates
    args = [str(exe), md.guid, str(nz), str(inputs[0].valueReference), str(len(inputs)),
            ",".join(str(v.valueReference) for v in outputs), str(len(outputs)),
            str(md.numberOfEventIndicators), *sets]
    out = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stdout + out.stderr
    assert "runtime error" not in out.stderr and "AddressSanitizer" not in out.stderr
