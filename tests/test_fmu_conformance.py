"""FMI 2.0 conformance of the plant FMU across its life cycle (issue 25; docs/fmu.md):
every InitialUnknown readable in Initialization Mode with the value the first step starts
from (bit-identical to what is read after fmi2ExitInitializationMode); a non-finite evaluation
answered with fmi2Discard (Model Exchange) and never fmi2OK; flags typed Boolean/Integer,
event-only outputs discrete (constant in continuous time), state nominals; the declared
output dependencies (outputs of the state alone) hold when every input changes; the throttle
rule (off below half the minimum throttle) in the FMU and the runtime; units and descriptions
against the plant's own names and the vehicle file.
"""

from __future__ import annotations

import math
import re
import shutil
from ctypes import POINTER, c_double
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave

from slosh.generator.emit_fmu import _UNITS, build_fmu
from slosh.generator.plant import G0
from slosh.generator.plant_laws import unit_level
from slosh.generator.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def alina(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("conf")
    shutil.copytree(ROOT / "generated" / "alina_like", root / "alina_like",
                    ignore=shutil.ignore_patterns("*.fmu"))
    return build_fmu(root / "alina_like")


class Fmu:
    """One instance of the FMU, read and written by name whatever the variable's type."""

    def __init__(self, path: Path, kind: str, name: str = "conf"):
        self.md = fmpy.read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.dir = fmpy.extract(str(path))
        cls = FMU2Slave if kind == "CoSimulation" else FMU2Model
        self.f = cls(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier="alina_like",
                     instanceName=name)
        self.f.instantiate()
        self.f.setupExperiment(startTime=0.0)
        self.nz = self.md.numberOfContinuousStates

    def get(self, names: list[str]) -> np.ndarray:
        out = []
        for n in names:
            v = self.var[n]
            fn = {"Real": self.f.getReal, "Integer": self.f.getInteger,
                  "Boolean": self.f.getBoolean}[v.type]
            out.append(float(fn([v.valueReference])[0]))
        return np.array(out)

    def set(self, values: dict) -> None:
        for n, x in values.items():
            v = self.var[n]
            if v.type == "Boolean":
                self.f.setBoolean([v.valueReference], [bool(x)])
            elif v.type == "Integer":
                self.f.setInteger([v.valueReference], [int(x)])
            else:
                self.f.setReal([v.valueReference], [float(x)])

    def states(self) -> np.ndarray:
        z = np.zeros(self.nz)
        self.f.getContinuousStates(z.ctypes.data_as(POINTER(c_double)), self.nz)
        return z

    def set_states(self, z: np.ndarray) -> None:
        z = np.ascontiguousarray(z, dtype=float)
        self.f.setContinuousStates(z.ctypes.data_as(POINTER(c_double)), self.nz)

    def derivatives(self) -> np.ndarray:
        dz = np.zeros(self.nz)
        self.f.getDerivatives(dz.ctypes.data_as(POINTER(c_double)), self.nz)
        return dz

    def close(self) -> None:
        self.f.terminate()
        self.f.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


START = {"m0_liq_UOT1": 3.0, "theta_y_BOT1_1": 0.05, "dtheta_z_UFT1_1": 0.2,
         "throttle_main": 0.8, "tvc_y_main": 0.02, "level_rcs_3": 1.0, "g_N_x": -1.62,
         "suppress_BOT2": True, "F_ext_S_y": 50.0, "omega_SN_S_x": 0.01}


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_initial_unknowns_are_readable_in_initialization_mode(alina, kind):
    """libcosim reads every InitialUnknown in Initialization Mode (its observers): each is
    readable there, finite, and bit-identical to the value after fmi2ExitInitializationMode
    (the state and outputs the first step starts from)."""
    fmu = Fmu(alina, kind)
    md = fmu.md
    unknowns = [u.variable.name for u in md.initialUnknowns]
    assert len(unknowns) > 600 and "der(r_SN_N_x)" in unknowns and "m_total" in unknowns
    fmu.f.enterInitializationMode()
    fmu.set(START)
    in_init = fmu.get(unknowns)
    fmu.set({"theta_y_BOT1_1": 0.06})  # a change in Initialization Mode is seen there
    changed = fmu.get(unknowns)
    fmu.set({"theta_y_BOT1_1": 0.05})
    again = fmu.get(unknowns)
    fmu.f.exitInitializationMode()
    after = fmu.get(unknowns)
    assert np.all(np.isfinite(in_init))
    assert np.array_equal(in_init, after) and np.array_equal(again, after)
    i = unknowns.index("m_liq_UOT1")
    assert in_init[i] == 3.0  # the liquid mass starts at m0_liq
    i = unknowns.index("r_bob_S_BOT1_1_z")
    assert changed[i] != in_init[i]
    fmu.close()


def test_absurd_state_is_discarded_not_ok(alina):
    """Model Exchange: a finite but absurd state (|omega| = 1e160) gives non-finite
    derivatives and outputs: fmi2GetDerivatives and fmi2GetReal answer fmi2Discard (FMI 2.0
    section 2.1.3: the solver may retry with a smaller step), never fmi2OK; back at a sane
    state the instance computes again."""
    fmu = Fmu(alina, "ModelExchange")
    fmu.f.enterInitializationMode()
    fmu.f.exitInitializationMode()
    fmu.f.newDiscreteStates()
    fmu.f.enterContinuousTimeMode()
    z = fmu.states()
    dz_ok = fmu.derivatives()
    names = [v.name for v in fmu.md.modelVariables][:fmu.nz]
    bad = z.copy()
    bad[names.index("omega_SN_S_x")] = 1e160
    fmu.set_states(bad)
    for call in (fmu.derivatives, lambda: fmu.get(["KE"])):
        with pytest.raises(FMICallException) as err:
            call()
        assert err.value.status == 2  # fmi2Discard
    fmu.set_states(z)
    assert np.array_equal(fmu.derivatives(), dz_ok)
    assert math.isfinite(fmu.get(["KE"])[0])
    fmu.close()


def test_flags_and_event_outputs_are_typed_and_discrete(alina):
    """Boolean flags, Integer charts and law selector, discrete event-only outputs; and in
    Model Exchange every discrete output stays constant in continuous time (new time and
    states, no event), while a continuous one (the accelerometer) does not."""
    md = fmpy.read_model_description(str(alina))
    var = {v.name: v for v in md.modelVariables}
    for n in ("suppress_BOT1", "flameout_main", "suppressed_BOT1", "auto_BOT1",
              "com_override_on_BOT1"):
        assert var[n].type == "Boolean", n
    for n in ("chart_BOT1_1", "chart_switches_BOT1_1", "damping_law"):
        assert var[n].type == "Integer", n
    for n in ("t_flameout_main", "gamma_BOT1_1", "max_psi_BOT1_1", "y_c_theta_BOT1_1",
              "throttle_main", "suppress_BOT1"):
        assert var[n].variability == "discrete", n
    assert float(var["theta_y_BOT1_1"].nominal) == 1e-3
    assert float(var["r_SN_N_x"].nominal) == 1.0
    assert var["auto_below"].type == "Real"
    discrete = [v.name for v in md.modelVariables
                if v.causality == "output" and v.variability == "discrete"]
    assert len(discrete) > 200
    fmu = Fmu(alina, "ModelExchange")
    fmu.f.enterInitializationMode()
    fmu.set(START)
    fmu.f.exitInitializationMode()
    fmu.f.newDiscreteStates()
    fmu.f.enterContinuousTimeMode()
    before = fmu.get(discrete + ["f_S_x"])
    z = fmu.states()
    fmu.f.setTime(0.004)
    fmu.set_states(z + 0.004 * fmu.derivatives() + 1e-3 * (np.arange(fmu.nz) % 3 == 0))
    after = fmu.get(discrete + ["f_S_x"])
    assert np.array_equal(before[:-1], after[:-1])
    assert before[-1] != after[-1]
    fmu.close()


def test_state_only_outputs_do_not_feed_through(alina):
    """The outputs declared in ModelStructure as depending on states only (no input) do not
    change when every input changes at once (Co-Simulation after a step, no step taken),
    while an undeclared one (f_S_x) does."""
    md = fmpy.read_model_description(str(alina))
    state_only, other = [], []
    for u in md.outputs:  # FMPy: dependencies None when not declared (all knowns)
        if u.dependencies is not None and all(d.causality != "input" for d in u.dependencies):
            state_only.append(u.variable.name)
        else:
            other.append(u.variable.name)
    assert "m_total" in state_only and "r_bob_S_BOT1_1_x" in state_only
    assert "f_S_x" in other and "thrust_total" in other
    fmu = Fmu(alina, "CoSimulation")
    fmu.f.enterInitializationMode()
    fmu.set(START)
    fmu.f.exitInitializationMode()
    fmu.f.doStep(0.0, 0.05)
    before = fmu.get(state_only + ["f_S_x"])
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    fmu.set({v.name: (not fmu.get([v.name])[0]) if v.type == "Boolean" else 0.37
             for v in inputs})
    after = fmu.get(state_only + ["f_S_x"])
    moved = [n for n, a, b in zip(state_only, before, after, strict=False) if a != b]
    assert not moved, " ".join(moved)
    assert before[-1] != after[-1]
    fmu.close()


@pytest.mark.parametrize("command, expected", [(0.1, 0.0), (0.149, 0.0), (0.15, 0.3),
                                                (0.29, 0.3), (0.5, 0.5), (1.2, 1.0)])
def test_throttle_below_half_the_minimum_is_off(alina, command, expected):
    """alina_like's main engine (throttle range [0.3, 1]): a command below 0.15 is off (a
    small "off" no longer ignites it), from 0.15 to 0.3 it is raised to the minimum, above 1
    clamped; the thrust and mass flow after one Co-Simulation step, and the runtime's rule
    (generator/plant_laws.unit_level), the same."""
    spec = next(p for p in load_vehicle(ROOT / "vehicles" / "alina_like.yaml").propulsion
                if p.name == "main")
    assert unit_level(command, *spec.throttle_range, False) == expected
    fmu = Fmu(alina, "CoSimulation")
    fmu.f.enterInitializationMode()
    fmu.set({"throttle_main": command})
    fmu.f.exitInitializationMode()
    m0 = fmu.get(["m_total"])[0]
    fmu.f.doStep(0.0, 0.05)
    thrust, m1 = fmu.get(["thrust_total", "m_total"])
    assert thrust == pytest.approx(expected * spec.thrust, rel=1e-12, abs=1e-12)
    assert m0 - m1 == pytest.approx(expected * spec.thrust / (spec.isp * G0) * 0.05,
                                    rel=1e-9, abs=1e-12)
    fmu.close()


def _base(unit: str) -> dict[str, int]:
    return {k: v for k, v in _UNITS[unit].items() if v}


def test_units_and_descriptions_follow_the_plant(alina):
    """Every Real variable has a unit; der(x)'s is x's per second (base units); inputs and
    outputs by the plant's names: TVC in rad, forces in N, torques in N.m, masses in kg,
    flows in kg/s; each per-tank/mode/propulsor name's description names what it is of;
    throttle descriptions state the vehicle file's range and the off rule; each RCS level
    names its thruster's mounting point and direction in F_S as the vehicle file has them;
    mdot is dm/dt; the helium tank's mass is a gas mass."""
    md = fmpy.read_model_description(str(alina))
    var = {v.name: v for v in md.modelVariables}
    spec = load_vehicle(ROOT / "vehicles" / "alina_like.yaml")
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit, v.name
        else:
            assert v.unit is None, v.name
        if v.name.startswith("der("):
            x = var[v.name[4:-1]]
            want = _base(x.unit)
            want["s"] = want.get("s", 0) - 1
            assert _base(v.unit) == {k: e for k, e in want.items() if e}, v.name
    by_prefix = {"tvc_": "rad", "F_ext_S_": "N", "T_ext_S_": "N.m", "F_thrust_S_": "N",
                 "T_thrust_S_": "N.m", "m_liq_": "kg", "m0_liq_": "kg", "mdot_": "kg/s",
                 "theta_": "rad", "dtheta_": "rad/s", "g_N_": "m/s2", "throttle_": "1"}
    for v in md.modelVariables:
        for prefix, unit in by_prefix.items():
            if v.name.startswith(prefix) and v.causality != "local":
                assert v.unit == unit, (v.name, v.unit)
    for t in spec.tanks:
        assert "dm/dt" in var[f"mdot_{t.name}"].description
        word = "gas" if t.name == "HE" else "liquid"
        assert var[f"m_liq_{t.name}"].description.startswith(f"{word} mass"), t.name
        assert var[f"y_m_liq_{t.name}"].description.startswith(f"{word} mass"), t.name
    for p in spec.propulsion:
        lo, hi = p.throttle_range
        if p.kind == "engine":
            d = var[f"throttle_{p.name}"].description
            assert f"off below {0.5 * lo:g}" in d and f"{p.thrust:g} N" in d, d
            assert f"clamped to {hi:g}" in d
            continue
        for i, u in enumerate(p.units):
            d = var[f"level_{p.name}_{i + 1}"].description
            nums = [float(x) for x in re.findall(r"\(([^)]*)\)", d)[0].split(",")]
            dirs = [float(x) for x in re.findall(r"\(([^)]*)\)", d)[1].split(",")]
            assert nums == list(u.position) and dirs == list(u.direction), (d, u)
    descs = [var[f"level_rcs_{i + 1}"].description for i in range(8)]
    assert len(set(descs)) == 8  # each thruster its own
    # each variable of a tank, mode or propulsor names it (the plant's names, longest first)
    owners = [f"{t.name}_{i + 1}" for t in spec.tanks for i in range(t.n_modes)]
    owners += [t.name for t in spec.tanks] + [p.name for p in spec.propulsion]
    owners.sort(key=len, reverse=True)
    n_owned = 0
    for v in md.modelVariables:
        tag = next((o for o in owners if v.name.endswith(f"_{o}") or f"_{o}_" in v.name), None)
        if tag is not None and not v.name.startswith("der("):
            assert re.search(rf"\b{re.escape(tag)}\b", v.description), (v.name, v.description)
            n_owned += 1
    assert n_owned > 500
