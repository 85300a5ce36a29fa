"""The plant FMU in co-simulation engines nobody on this project wrote (issue 25): libcosim
(Open Simulation Platform, libcosimpy: a last-value observer attached before initialization,
so it reads every output in Initialization Mode) and ecos (ecospy) run the Co-Simulation FMUs
of two shipped vehicles with commands that move the pendula (full throttle with TVC pulses, a
suppression request and its end, a small "off" throttle); every output at every communication
point must equal FMPy's driving the same FMU, to the bit. Each engine runs in a child process
(libcosim aborts the process on an FMU error: that must fail the test, not pytest). Run
directly, this file is that child: `python tests/test_fmu_importers.py ENGINE FMU OUT.npz`.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
VEHICLES = ("alina_like", "methalox_stage")
H = 0.05  # s: communication step (a 20 Hz GNC)
N_STEPS = 40  # 2 s
G_MOON = -1.62  # m/s2 along x_N


# --- the command profile and what is compared -----------------------------------------
def outputs(md) -> list:
    """Every output of the FMU (states, plant outputs), in model-description order."""
    return [v for v in md.modelVariables if v.causality == "output"]


def kind(v) -> str:
    """Real, Integer or Boolean (FMI 3.0's Float64 and Int32 as FMI 2.0's)."""
    return {"Float64": "Real", "Int32": "Integer"}.get(v.type, v.type)


def commands(md, k: int) -> dict[str, float | bool]:
    """Inputs held over communication step k (from t = k H): the first engine at full
    throttle, its TVC pulsed +-3 deg every 0.25 s (the pendula swing), the first law tank
    suppressed from 0.5 s to 0.8 s (its end restarts the pendula), a throttle of 0.1 (below
    half the minimum: off) after 1.5 s, the first cluster's thrusters pulsed; lunar gravity."""
    names = {v.name for v in md.modelVariables if v.causality == "input"}
    t = k * H
    cmd: dict[str, float | bool] = {"g_N_x": G_MOON}
    engine = sorted(n for n in names if n.startswith("throttle_"))[0]
    e = engine[len("throttle_"):]
    cmd[engine] = 1.0 if t < 1.5 else 0.1
    if f"tvc_y_{e}" in names:
        cmd[f"tvc_y_{e}"] = np.radians(3.0) * (1.0 if int(t / 0.25) % 2 == 0 else -1.0)
        cmd[f"tvc_z_{e}"] = np.radians(1.0)
    sup = sorted(n for n in names if n.startswith("suppress_"))
    if sup:
        cmd[sup[0]] = 0.5 <= t < 0.8
    levels = sorted(n for n in names if n.startswith("level_"))
    for i, n in enumerate(levels):
        cmd[n] = 1.0 if (k + i) % 3 == 0 else 0.0
    return cmd


# --- the engines (child process) ------------------------------------------------------
def run_fmpy(fmu: str) -> np.ndarray:
    """FMPy's FMU2Slave driven by hand: the reference."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(fmu)
    outs = outputs(md)
    by_type = {t: [v.valueReference for v in outs if v.type == t]
               for t in ("Real", "Integer", "Boolean")}
    var = {v.name: v for v in md.modelVariables}
    unzipped = fmpy.extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()

    def sample() -> np.ndarray:
        vals = {}
        for vr, x in zip(by_type["Real"], s.getReal(by_type["Real"]), strict=True):
            vals[vr] = x
        for vr, x in zip(by_type["Integer"], s.getInteger(by_type["Integer"]), strict=True):
            vals[vr] = float(x)
        for vr, x in zip(by_type["Boolean"], s.getBoolean(by_type["Boolean"]), strict=True):
            vals[vr] = float(x)
        return np.array([vals[v.valueReference] for v in outs])

    rows = [sample()]
    t = 0.0
    for k in range(N_STEPS):
        for n, x in commands(md, k).items():
            v = var[n]
            if v.type == "Boolean":
                s.setBoolean([v.valueReference], [bool(x)])
            else:
                s.setReal([v.valueReference], [float(x)])
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        t += H
        rows.append(sample())
    s.terminate()
    s.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return np.array(rows)


def run_libcosim(fmu: str) -> np.ndarray:
    """libcosim: an execution of one local slave, a last-value observer attached before the
    start (libcosim reads every variable in Initialization Mode), the commands through an
    override manipulator before each step."""
    import fmpy
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    md = fmpy.read_model_description(fmu)
    outs = outputs(md)
    var = {v.name: v for v in md.modelVariables}
    ex = CosimExecution.from_step_size(step_size=round(H * 1e9))  # ns
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="plant"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    by_type = {t: [v.valueReference for v in outs if v.type == t]
               for t in ("Real", "Integer", "Boolean")}

    def sample() -> np.ndarray:
        vals = {}
        for vr, x in zip(by_type["Real"], obs.last_real_values(idx, by_type["Real"]),
                         strict=True):
            vals[vr] = x
        for vr, x in zip(by_type["Integer"], obs.last_integer_values(idx, by_type["Integer"]),
                         strict=True):
            vals[vr] = float(x)
        for vr, x in zip(by_type["Boolean"], obs.last_boolean_values(idx, by_type["Boolean"]),
                         strict=True):
            vals[vr] = float(x)
        return np.array([vals[v.valueReference] for v in outs])

    rows = []
    for k in range(N_STEPS):
        for n, x in commands(md, k).items():
            v = var[n]
            if v.type == "Boolean":
                man.slave_boolean_values(idx, [v.valueReference], [bool(x)])
            else:
                man.slave_real_values(idx, [v.valueReference], [float(x)])
        assert ex.step(1), "libcosim: step failed"
        rows.append(sample())
    return np.array(rows)


def run_ecos(fmu: str) -> np.ndarray:
    """ecos: a simulation structure of one model, the commands set before each step."""
    import fmpy
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure

    md = fmpy.read_model_description(fmu)
    outs = outputs(md)
    var = {v.name: v for v in md.modelVariables}
    with EcosSimulationStructure() as ss:
        ss.add_model("plant", fmu)
        with EcosSimulation(structure=ss, step_size=H) as sim:
            sim.init()

            def sample() -> np.ndarray:
                get = {"Real": sim.get_real, "Integer": sim.get_integer,
                       "Boolean": sim.get_bool}
                return np.array([float(get[kind(v)](f"plant::{v.name}")) for v in outs])

            rows = [sample()]
            for k in range(N_STEPS):
                for n, x in commands(md, k).items():
                    if kind(var[n]) == "Boolean":
                        sim.set_bool(f"plant::{n}", bool(x))
                    else:
                        sim.set_real(f"plant::{n}", float(x))
                sim.step(1)
                rows.append(sample())
            sim.terminate()
    return np.array(rows)


ENGINES = {"fmpy": run_fmpy, "libcosim": run_libcosim, "ecos": run_ecos}


# --- the tests --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    from slosh.generator.emit_fmu import build_fmu

    root = tmp_path_factory.mktemp("importers")
    out = {}
    for name in VEHICLES:
        shutil.copytree(ROOT / "generated" / name, root / name,
                        ignore=shutil.ignore_patterns("*.fmu"))
        out[name] = build_fmu(root / name)
        out[f"{name}_fmi3"] = build_fmu(root / name, fmi_version=3)
    return out


def run_child(engine: str, fmu: Path, tmp: Path) -> np.ndarray:
    out = tmp / f"{engine}.npy"
    res = subprocess.run([sys.executable, __file__, engine, str(fmu), str(out)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"{engine} exit {res.returncode}:\n{res.stderr[-3000:]}"
    return np.load(out)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["libcosim", "ecos", "ecos_fmi3"])
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_engine_equals_fmpy_to_the_bit(fmus, tmp_path, engine, vehicle):
    """ecos_fmi3: ecos running the FMI 3.0 FMU, against FMPy running the FMI 2.0 one (libcosim
    0.0.6 does not load FMI 3.0 FMUs: the process dies with SIGSEGV)."""
    import fmpy

    fmu = fmus[vehicle]
    ref = run_child("fmpy", fmu, tmp_path)
    if engine == "ecos_fmi3":
        engine, fmu = "ecos", fmus[f"{vehicle}_fmi3"]
    got = run_child(engine, fmu, tmp_path)
    names = [v.name for v in outputs(fmpy.read_model_description(str(fmu)))]
    # the commands moved the pendula and burned propellant
    swing = max(np.ptp(ref[:, i]) for i, n in enumerate(names) if n.startswith("theta_"))
    assert swing > 1e-4, swing  # rad
    assert ref[-1, names.index("m_total")] < ref[0, names.index("m_total")]
    assert np.all(np.isfinite(ref))
    if engine == "libcosim":  # its last-value observer has no initial sample
        ref = ref[1:]
    assert got.shape == ref.shape, (got.shape, ref.shape)
    bad = np.argwhere(got != ref)
    assert bad.size == 0, [(int(k), names[j], got[k, j], ref[k, j]) for k, j in bad[:5]]


if __name__ == "__main__":
    eng, path, dest = sys.argv[1:4]
    np.save(dest, ENGINES[eng](path))
