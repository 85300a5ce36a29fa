"""Scenario files and the runtime: loading, bad input, the command line, results, physics."""

from __future__ import annotations

import copy
import csv
import dataclasses
import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from scipy.integrate import quad

from slosh.generator.schema import InputError
from slosh.runtime.core import integrate
from slosh.runtime.core.results import load_npz
from slosh.runtime.core.scenario import Scenario, check_against_model, load_scenario
from slosh.runtime.core.simulate import run

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
VEHICLES = ROOT / "vehicles"
SHIPPED = ["alina_descent", "alina_like_coast", "alina_terminal", "callisto_rtls",
           "methalox_landing", "one_tank_python_input", "one_tank_thrust", "three_tank_tumble"]
PYTHON = sys.executable

# A valid scenario for one_tank (absolute vehicle path so it can live in tmp_path).
BASE: dict[str, Any] = {
    "vehicle": str(VEHICLES / "one_tank.yaml"),
    "backend": "c",
    "duration": 1.0,
    "step": 0.01,
    "force_S": [2000.0, 0.0, 0.0],
    "gravity_N": [0.0, 0.0, 0.0],
    "damping": {"default": 0.5, "modes": {"fuel_1": 0.6}},
    "initial": {"angular_rate_deg_s": [0.0, 1.0, 0.0], "angles_deg": {"fuel_1": [5.0, 0.0]}},
}


def write(tmp_path: Path, doc: Any, name: str = "scn.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def model_name(sc: Scenario) -> str:
    """The generated model of a scenario's vehicle (shipped vehicles: name = file stem)."""
    return sc.vehicle.stem


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([PYTHON, "-m", "runtime", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


# --------------------------------------------------------------------------------------------
# shipped scenarios
# --------------------------------------------------------------------------------------------


def test_shipped_scenario_set():
    # campaign files (campaign_*.yaml, tests/test_campaign.py) and optimal-control problems
    # (*_optimal.yaml, tests/test_optimize.py) live beside the scenarios
    stems = [p.stem for p in SCENARIOS.glob("*.yaml")
             if not p.stem.startswith("campaign_") and not p.stem.endswith("_optimal")]
    assert sorted(stems) == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_loads_and_matches_model(name, model_of):
    path = SCENARIOS / f"{name}.yaml"
    assert path.read_text().startswith("#"), "scenario files start with a comment header"
    sc = load_scenario(path)
    assert sc.vehicle.is_file() and sc.vehicle.parent == VEHICLES
    assert sc.duration > 0 and sc.step > 0
    outputs = [p for p in (sc.csv, sc.npz) if p is not None]
    assert outputs and all(p.is_relative_to(ROOT / "results") for p in outputs)
    model = model_of(model_name(sc), "casadi")
    check_against_model(sc, model)  # raises on tags/names the model does not have
    for t in (sc.t0, sc.t0 + 0.5 * sc.duration):
        for sig in (sc.force_S, sc.torque_S, sc.gravity_N):
            v = np.asarray(sig(t), dtype=float)
            assert v.shape == (3,) and np.all(np.isfinite(v))


def test_shipped_scenario_contents():
    thrust = load_scenario(SCENARIOS / "one_tank_thrust.yaml")
    assert thrust.backend == "c" and thrust.integrator == "rk4"
    assert (thrust.duration, thrust.step) == (20.0, 0.01)
    np.testing.assert_array_equal(thrust.force_S(3.0), [2000.0, 0.0, 0.0])
    np.testing.assert_array_equal(thrust.gravity_N(3.0), [0.0, 0.0, 0.0])
    assert thrust.damping_default > 0 and thrust.initial == {}  # vehicle file's 5 deg angle

    coast = load_scenario(SCENARIOS / "alina_like_coast.yaml")
    assert (coast.duration, coast.step, coast.sample_every) == (60.0, 0.01, 5)
    np.testing.assert_array_equal(coast.force_S(10.0), [4000.0, 0.0, 0.0])
    np.testing.assert_array_equal(coast.gravity_N(10.0), [-1.62, 0.0, 0.0])
    assert coast.initial["theta_y_BOT1_1"] == pytest.approx(np.radians(5.0))
    assert coast.initial["theta_z_BFT2_1"] == pytest.approx(np.radians(3.0))
    assert coast.initial["omega_SN_S_y"] == pytest.approx(np.radians(2.0))
    # gamma = 0.005 for MON-3 mode 1: C = 2*gamma*m*l^2*sqrt(a/l), a = 4000 N / 2130 kg
    mass, length, accel = 108.4455, 0.3423947, 4000.0 / 2130.0
    c_theta = 2 * 0.005 * mass * length**2 * np.sqrt(accel / length)
    assert coast.damping_default == pytest.approx(c_theta, rel=1e-3)

    tumble = load_scenario(SCENARIOS / "three_tank_tumble.yaml")
    assert tumble.damping_default == 0.0 and not tumble.damping
    for sig in (tumble.force_S, tumble.torque_S, tumble.gravity_N):
        np.testing.assert_array_equal(sig(1.0), [0.0, 0.0, 0.0])
    assert any(tumble.initial[f"omega_SN_S_{c}"] != 0.0 for c in "xyz")


# --------------------------------------------------------------------------------------------
# bad scenario files: InputError naming file, field and value
# --------------------------------------------------------------------------------------------


def _set(doc: dict, dotted: str, value: Any) -> dict:
    doc = copy.deepcopy(doc)
    *parents, last = dotted.split(".")
    node = doc
    for key in parents:
        node = node.setdefault(key, {})
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return doc


_DELETE = object()

BAD_LOAD = [
    # (dotted key, new value, field in the message, value in the message, expected contains)
    ("durration", 5.0, "durration", "'durration'", "did you mean 'duration'"),
    ("damping.defualt", 1.0, "damping.defualt", "'defualt'", "did you mean 'default'"),
    ("vehicle", _DELETE, "vehicle", "(missing)", "required"),
    ("vehicle", "../vehicles/nothere.yaml", "vehicle", "'../vehicles/nothere.yaml'",
     "existing vehicle file"),
    ("duration", -5.0, "duration", "-5.0", "> 0"),
    ("backend", "fortran", "backend", "'fortran'", "'casadi'"),
    ("damping.law", "viscous", "damping.law", "'viscous'", "one of 'joint', 'rod'"),
    ("force_S", {"python": "nomodule:f"}, "force_S.python", "'nomodule:f'", "importable"),
    ("force_S", {"python": "inputs_example:nothere"}, "force_S.python",
     "'inputs_example:nothere'", "'nothere'"),
    ("torque_S", {"python": "no_colon"}, "torque_S.python", "'no_colon'", "module:function"),
    ("initial.angles_deg", {"fuel_1": [0.0, 90.0]}, "initial.angles_deg.fuel_1", "[0.0, 90.0]",
     "90"),
    ("initial.angles_deg", {"fuel_1": [10.0, -95.0]}, "initial.angles_deg.fuel_1",
     "[10.0, -95.0]", "90"),
]


@pytest.mark.parametrize("key, value, field, shown, expected", BAD_LOAD,
                         ids=[f"{b[0]}={b[1]!r}" for b in BAD_LOAD])
def test_bad_scenario_load(tmp_path, key, value, field, shown, expected):
    # the python references are resolved next to the scenario file
    (tmp_path / "inputs_example.py").write_text((SCENARIOS / "inputs_example.py").read_text())
    path = write(tmp_path, _set(BASE, key, value))
    with pytest.raises(InputError) as info:
        load_scenario(path)
    err = info.value
    assert (err.file, err.field, err.value) == (str(path), field, shown)
    assert expected in err.expected
    text = str(err)
    assert str(path) in text and field in text and shown in text and "\n" not in text


BAD_TAGS = [
    ("damping.modes", {"fuel_1": 0.6, "oxidizer_1": 1.0}, "damping.modes.oxidizer_1",
     "'oxidizer_1'"),
    ("initial.angles_deg", {"fuel_2": [1.0, 0.0]}, "initial.angles_deg.fuel_2", "'fuel_2'"),
    ("initial.rates_deg_s", {"hyd_1": [1.0, 0.0]}, "initial.rates_deg_s.hyd_1", "'hyd_1'"),
]


@pytest.mark.parametrize("key, value, field, shown", BAD_TAGS, ids=[b[2] for b in BAD_TAGS])
def test_bad_mode_tag_against_model(tmp_path, model_of, key, value, field, shown):
    path = write(tmp_path, _set(BASE, key, value))
    sc = load_scenario(path)  # tags are only known to the model
    with pytest.raises(InputError) as info:
        check_against_model(sc, model_of("one_tank", "casadi"))
    err = info.value
    assert (err.file, err.field, err.value) == (str(path), field, shown)
    assert "fuel_1" in err.expected  # lists the valid tags
    check_against_model(load_scenario(write(tmp_path, BASE, "good.yaml")),
                        model_of("one_tank", "casadi"))


def test_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, {"vehicle": str(VEHICLES / "one_tank.yaml")}))
    assert (sc.backend, sc.integrator, sc.duration, sc.t0, sc.step, sc.sample_every) == (
        "c", "rk4", 10.0, 0.0, 0.01, 1)
    assert (sc.rtol, sc.atol, sc.damping_default, sc.damping, sc.initial) == (
        1e-9, 1e-12, 0.0, {}, {})
    assert sc.csv is None and sc.npz is None
    for sig in (sc.force_S, sc.torque_S, sc.gravity_N):
        np.testing.assert_array_equal(sig(0.0), [0.0, 0.0, 0.0])


@pytest.mark.parametrize("doc, field", [
    (_set(BASE, "damping.modes", {"oxidizer_1": 1.0}), "damping.modes.oxidizer_1"),
    (_set(BASE, "durration", 5.0), "durration"),
])
def test_cli_bad_file(tmp_path, doc, field):
    path = write(tmp_path, doc)
    res = cli("simulate", str(path), "--out", str(tmp_path / "out"))
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert str(path) in lines[0] and field in lines[0]
    assert "Traceback" not in res.stderr + res.stdout
    assert not (tmp_path / "out").exists()


def test_cli_missing_file(tmp_path):
    res = cli("simulate", str(tmp_path / "nothere.yaml"))
    assert res.returncode == 2
    assert res.stderr.startswith("error: ") and len(res.stderr.strip().splitlines()) == 1
    assert "nothere.yaml" in res.stderr and "Traceback" not in res.stderr


def test_cli_run_that_blows_up(tmp_path):
    # C/(m l^2) = 2e4 / 11.6 ~ 1700 1/s: far beyond RK4's stability limit at h = 0.01 s
    path = write(tmp_path, {**BASE, "damping": {"default": 2.0e4}})
    res = cli("simulate", str(path), "--out", str(tmp_path / "out"))
    assert res.returncode == 2
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1, res.stderr
    # the integrator's check, or the model's Cholesky factorisation, sees the blow-up first
    assert (f"{path}: simulation failed: state became non-finite" in errors[0]
            or "not positive definite" in errors[0])
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------------------------
# end to end through the command line
# --------------------------------------------------------------------------------------------


def test_cli_end_to_end(tmp_path, model_of):
    res = cli("simulate", "scenarios/one_tank_thrust.yaml", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    assert "one_tank: 20 s simulated in" in res.stdout and "c backend, rk4" in res.stdout
    npz_path, csv_path = tmp_path / "one_tank_thrust.npz", tmp_path / "one_tank_thrust.csv"
    assert npz_path.is_file() and csv_path.is_file()

    npz = load_npz(npz_path)
    with csv_path.open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header == list(npz)
    for i, name in enumerate(header):
        np.testing.assert_array_equal(body[:, i], npz[name], err_msg=name)

    model = model_of("one_tank", "c")
    plant = ["time", *model.states, *[n for n in model.outputs if n not in model.states]]
    assert header[: len(plant)] == plant
    # then the runtime's own channels: tank loads, fills, suppression flags, slosh laws
    assert {"m_liq_fuel", "fill_fuel", "suppressed_fuel", "omega_slosh_fuel_1",
            "c_theta_fuel_1", "thrust_total"} == set(header[len(plant):])
    for name in ("time", "r_SN_N_x", "q_SN_0", "omega_SN_S_x", "theta_y_fuel_1",
                 "dtheta_y_fuel_1", "r_bob_S_fuel_1_x", "v_bob_S_fuel_1_x", "m_total",
                 "com_S_x", "KE", "p_N_x", "H_N_x"):
        assert name in npz, name
    t = npz["time"]
    assert len(t) == 2001 and t[0] == 0.0 and t[-1] == pytest.approx(20.0, abs=1e-9)
    assert np.all(np.diff(t) > 0)
    assert npz["theta_y_fuel_1"][0] == pytest.approx(np.radians(5.0))  # vehicle file's angle
    assert npz["m_total"] == pytest.approx(1052.7946433)
    # the thrust accelerates the vehicle along +x_N (at most a little rotation)
    assert npz["r_SN_N_x"][-1] == pytest.approx(0.5 * 2000.0 / 1052.7946433 * 20.0**2, rel=1e-2)


# --------------------------------------------------------------------------------------------
# physics through the runtime
# --------------------------------------------------------------------------------------------


def _free_one_tank(tmp_path: Path, c_theta: float) -> Scenario:
    """one_tank with no force and no gravity, swinging pendulum, tumbling hub."""
    doc = {
        "vehicle": str(VEHICLES / "one_tank.yaml"),
        "duration": 10.0,
        "step": 0.01,
        "damping": {"default": c_theta},
        "initial": {"angular_rate_deg_s": [1.0, 2.0, -0.5],
                    "angles_deg": {"fuel_1": [5.0, -3.0]},
                    "rates_deg_s": {"fuel_1": [15.0, -10.0]}},
    }
    return load_scenario(write(tmp_path, doc, f"free_{c_theta}.yaml"))


def _energy(res) -> np.ndarray:
    pe = res.channel("PE")
    assert np.all(pe == 0.0)  # zero gravity
    return res.channel("KE") + pe


def test_energy_decays_with_damping(tmp_path, model_of):
    res = run(_free_one_tank(tmp_path, 0.614), model_of("one_tank", "c"))
    e = _energy(res)
    assert np.all(np.diff(e) <= 1e-9 * e[0])
    assert e[-1] < 0.9 * e[0]  # the damper does dissipate


@pytest.mark.parametrize("where", ["one_tank", "three_tank_tumble"])
def test_energy_constant_without_damping(tmp_path, model_of, where):
    if where == "one_tank":
        sc = _free_one_tank(tmp_path, 0.0)
    else:
        sc = load_scenario(SCENARIOS / "three_tank_tumble.yaml")
    res = run(sc, model_of(model_name(sc), "c"))
    e = _energy(res)
    assert e[0] > 0.1
    np.testing.assert_allclose(e, e[0], rtol=1e-9, atol=0.0)
    # energy is exchanged between hub and pendula, not frozen in one of them
    omega = res.X[:, 10:13]
    assert np.abs(omega - omega[0]).max() > 1e-4


def test_rk4_agrees_with_adaptive(model_of):
    sc = load_scenario(SCENARIOS / "one_tank_thrust.yaml")
    model = model_of("one_tank", "c")
    fine = run(dataclasses.replace(sc, step=0.005), model)
    ref = run(dataclasses.replace(sc, integrator="adaptive", rtol=1e-11, atol=1e-12), model)
    assert fine.time[-1] == pytest.approx(sc.duration) and ref.time[-1] == pytest.approx(
        sc.duration)
    x_rk4, x_ref = fine.X[-1], ref.X[-1]
    assert np.abs(x_ref[13:15]).max() > 1e-3  # the pendulum still swings at the end
    np.testing.assert_allclose(x_rk4, x_ref, rtol=1e-6, atol=1e-6)


def test_python_input_impulse(model_of):
    sc = load_scenario(SCENARIOS / "one_tank_python_input.yaml")
    res = run(sc, model_of("one_tank", "c"))
    # the thrust profile, imported on its own (not through the scenario)
    spec = importlib.util.spec_from_file_location("_profile", SCENARIOS / "inputs_example.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    t0, t1 = sc.t0, sc.t0 + sc.duration
    impulse, _ = quad(lambda t: mod.thrust_profile(t)[0], t0, t1, points=[2.0, 6.0, 7.0],
                      limit=200, epsabs=1e-10, epsrel=1e-13)
    assert impulse > 1000.0
    for t in (1.0, 3.0, 6.5, 9.0):  # the profile pushes along x only
        np.testing.assert_array_equal(mod.thrust_profile(t)[1:], [0.0, 0.0])
    mass = res.channel("m_total")
    assert np.ptp(mass) == 0.0
    v_expected = impulse / mass[-1]
    assert res.channel("time")[-1] == pytest.approx(t1)
    assert res.channel("v_SN_S_x")[-1] == pytest.approx(v_expected, rel=1e-6)
    assert res.channel("p_N_x")[-1] / mass[-1] == pytest.approx(v_expected, rel=1e-6)
    # the force really came from the function: halfway through the ramp the speed is partial
    i = int(np.argmin(np.abs(res.time - 1.0)))
    assert 0.0 < res.channel("v_SN_S_x")[i] < 0.2 * v_expected


@pytest.mark.parametrize("scenario, duration", [("one_tank_thrust", 2.0),
                                                ("three_tank_tumble", 2.0)])
def test_backends_agree(model_of, scenario, duration):
    sc = dataclasses.replace(load_scenario(SCENARIOS / f"{scenario}.yaml"), duration=duration)
    name = model_name(sc)
    res_c = run(sc, model_of(name, "c"))
    res_ca = run(sc, model_of(name, "casadi"))
    assert res_c.info["backend"] == "c" and res_ca.info["backend"] == "casadi"
    ch_c, ch_ca = res_c.channels(), res_ca.channels()
    assert list(ch_c) == list(ch_ca)
    for n in ch_c:
        np.testing.assert_allclose(ch_ca[n], ch_c[n], rtol=1e-9, atol=1e-9, err_msg=n)


# --------------------------------------------------------------------------------------------
# integrator and results details the scenario contract relies on
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["rk4", "adaptive"])
@pytest.mark.parametrize("t0, t_end, dt", [(0.0, 1.0, 0.3), (0.5, 2.0, 0.25), (0.0, 1.0, 0.6)])
def test_samples_end_at_the_end_time(method, t0, t_end, dt):
    times: list[float] = []
    x0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])

    def rhs(t, x):
        xd = np.zeros_like(x)
        xd[7] = -x[7]
        return xd

    if method == "rk4":
        x = integrate.rk4(rhs, x0, t0, t_end, dt, lambda t, x: times.append(t))
    else:
        x = integrate.adaptive(rhs, x0, t0, t_end, dt, lambda t, x: times.append(t))
    assert times[0] == t0 and times[-1] == pytest.approx(t_end, abs=1e-12)
    assert np.all(np.diff(times) > 0)
    assert x[7] == pytest.approx(np.exp(-(t_end - t0)), rel=1e-2)


def test_results_files_follow_umask(tmp_path, model_of):
    sc = dataclasses.replace(load_scenario(SCENARIOS / "one_tank_thrust.yaml"), duration=0.05)
    res = run(sc, model_of("one_tank", "c"))
    umask = os.umask(0)
    os.umask(umask)
    for path in (res.write_csv(tmp_path / "r.csv"), res.write_npz(tmp_path / "r.npz")):
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("engine", ["python", "c"])
def test_progress_reaches_100_percent_when_a_stop_condition_ends_the_run(engine):
    """A run that a stop condition ends at 30 % of its duration still reports 1.0 last (the
    case study's progress line stopped at 84 % at touchdown); the fractions never decrease."""
    sc = load_scenario(SCENARIOS / "one_tank_thrust.yaml")
    sc.duration, sc.engine = 2.0, engine
    sc.stop = lambda t, x, y, model: t >= sc.t0 + 0.6
    seen: list[float] = []
    res = run(sc, progress=seen.append)
    assert res.info["stopped"] and res.t[-1] - res.t[0] < 0.7
    assert seen[-1] == 1.0 and max(seen[:-1]) < 0.4
    assert all(b >= a for a, b in zip(seen, seen[1:], strict=False))
