"""The C step loop (engine "c": the generated plant, runtime/core/plantloop.py) against the
Python loop (simulate.py).

Both run the same algorithm, so on the same scenario they must give the same samples, runtime
channels, events, monitor figures and propellant use, to rounding: every test runs a scenario
with both engines and compares everything they report. The scenarios cover what the C loop
implements: draining with tanks running dry in series (shortened steps), flame-out, the
correlation damping (held), scheduled suppression with restart values, automatic suppression
with the CoM override, the hold torque, pendulum chart switches (events and monitor), thrust
with TVC and RCS commands from a 50 Hz Python GNC, time signals, environment hooks and stop
conditions called back from C.
"""

from __future__ import annotations

import importlib
import math
import sys

import numpy as np
import pytest
import yaml

from slosh.generator.schema import InputError
from slosh.runtime.apps.bench import bench_scenario
from slosh.runtime.core.scenario import load_scenario, scenario_from_document
from slosh.runtime.core.simulate import Simulation
from slosh.runtime.core.slosh_laws import AutoSuppression, SuppressionWindow

from .test_scenario import ROOT, SCENARIOS

RTOL = 1e-10  # of each channel's largest magnitude (measured: <= 8e-11, from rounding only)


def run_both(make):
    """Results of the Python and the C loop for the scenario built by make(engine)."""
    out = []
    for engine in ("python", "c"):
        sc = make()
        sc.engine = engine
        out.append(Simulation(sc).run())
    return out


def assert_same(rp, rc) -> None:
    assert rc.info["engine"] == "c" and rp.info["engine"] == "python"
    assert len(rp.t) == len(rc.t) > 1
    np.testing.assert_allclose(rc.t, rp.t, rtol=0, atol=1e-9)
    for name in ("x", "y", "e"):
        a, b = np.array(getattr(rp, name)), np.array(getattr(rc, name))
        scale = np.maximum(np.abs(a).max(axis=0), 1e-6)
        err = np.abs(a - b) / scale
        worst = np.unravel_index(np.argmax(err), err.shape)
        assert err.max() <= RTOL, f"{name}[{worst}] differs by {err.max():.3g} of its scale"
    assert [(round(t, 9), w, e) for t, w, e in rc.events] == \
        [(round(t, 9), w, e) for t, w, e in rp.events]
    # monitor angles: relative to the run's largest angle (a suppressed bob's angle is
    # rounding noise); accumulated times: a step whose angle or a_x is at the threshold may
    # count in one loop and not in the other
    angle_scale = max([row["max_angle_deg"] for row in rp.info["monitor"]] + [1e-3])
    for a, b in zip(rp.info["monitor"], rc.info["monitor"], strict=True):
        for key in a:
            if key in ("t_max_angle", "time_beyond_bound_s", "unsuppressed_low_accel_s"):
                # t_max_angle: a tie of nearly equal angles on consecutive steps
                assert abs(b[key] - a[key]) <= rp.info["step"] * 1.001, (a["mode"], key)
            elif key == "t_chart_switches":  # step-start times: the same steps
                np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-9)
            elif key == "chart_switches":
                assert b[key] == a[key], a["mode"]
            elif key != "mode":
                assert abs(b[key] - a[key]) <= RTOL * angle_scale, (a["mode"], key)
    assert rc.info["stopped"] == rp.info["stopped"]
    assert rc.info["flameout"].keys() == rp.info["flameout"].keys()
    for k, t in rp.info["flameout"].items():
        assert rc.info["flameout"][k] == pytest.approx(t, abs=1e-9)
    np.testing.assert_allclose(rc.info["propellant_used"], rp.info["propellant_used"],
                               rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("name, duration", [
    ("one_tank_thrust", 5.0),  # constant signals, hinge damping
    ("one_tank_python_input", 10.0),  # a time signal from Python, called at the RK4 stages
    ("three_tank_tumble", 5.0),  # free tumble, several tanks
    ("alina_like_coast", 6.0),  # the ALINA-like vehicle, correlation damping
    ("methalox_landing", 3.0),  # domed and common-bulkhead tanks, ring-baffle damping
    ("alina_descent", 3.0),  # PDI: the 20 Hz GNC plans and flies, moon gravity (environment)
])
def test_shipped_scenarios_agree(name, duration):
    def make():
        sc = load_scenario(SCENARIOS / f"{name}.yaml")
        sc.duration = duration
        return sc

    assert_same(*run_both(make))


def test_gnc_environment_stop_agree():
    """ALINA terminal descent: the Python GNC at 20 Hz (TVC, throttle, RCS), the Moon's
    gravity from the environment hook at every stage and the touchdown stop condition."""
    def make():
        sc = load_scenario(SCENARIOS / "alina_terminal.yaml")
        sc.duration, sc.sample_every = 12.0, 10
        t_stop = sc.t0 + 7.255  # off the sample grid
        sc.stop = lambda t, x, y, model: t >= t_stop
        return sc

    rp, rc = run_both(make)
    assert_same(rp, rc)
    assert np.ptp(np.array(rc.e)[:, -1]) > 1.0  # the GNC throttled the engine
    assert rc.info["stopped"] and rc.t[-1] - rc.t[0] == pytest.approx(7.26)


@pytest.mark.parametrize("law", ["rod", "joint"])
def test_chart_switches_agree(law):
    """one_tank under 2000 N with a theta_z rate of 900 deg/s (the case of issue 18), with a
    theta_y rate too (the damping laws differ off the tank's x-y plane), under either damping
    law: the rod sweeps through the tank's x-y plane, so the mode switches charts every ~0.1 s; a
    suppression window (the hold torque in the chart in use) ends with restart values at
    theta_z = 1.2 rad, beyond the switch angle (chart 0 at the release, chart 1 at once).
    States, outputs (chart-independent angles), events and the monitor's switch counts and
    times agree."""
    def make():
        sc = load_scenario(SCENARIOS / "one_tank_thrust.yaml")
        sc.initial = {**sc.initial, "dtheta_z_fuel_1": math.radians(900.0),
                      "dtheta_y_fuel_1": math.radians(200.0)}
        sc.duration, sc.damping_law = 3.0, law
        sc.windows = [SuppressionWindow(("fuel",), sc.t0 + 1.0, sc.t0 + 1.5,
                                        {"fuel_1": (0.1, 1.2, 0.0, 4.0)})]
        return sc

    rp, rc = run_both(make)
    assert_same(rp, rc)
    switches = [(t, e) for t, what, e in rc.events if what == "fuel_1"]
    assert len(switches) >= 10 and {e for _t, e in switches} == {"chart 0", "chart 1"}
    t_release = next(t for t, what, e in rc.events if e == "release")
    assert (t_release, "chart 1") in switches  # the restart values' switch, at the release
    mon = rc.info["monitor"][0]
    assert mon["chart_switches"] == len(switches)
    assert mon["t_chart_switches"] == [t for t, _e in switches]


def test_drain_suppression_and_restart_agree():
    """Upper tanks loaded light run dry during the run (steps shortened to land on it, the
    empty tanks suppressed), a suppression window with restart values releases mid-run."""
    def make():
        sc = bench_scenario(14.0, window=(2.0, 5.0))
        sc.loads = {"UOT1": 3.0, "UOT2": 3.0, "UFT1": 2.0, "UFT2": 2.0}
        return sc

    rp, rc = run_both(make)
    assert_same(rp, rc)
    kinds = {(tank, what) for _t, tank, what in rc.events}
    assert ("UOT1", "release") in kinds and ("UFT1", "suppress") in kinds
    masses = np.array(rc.e)[:, :4]  # UOT1, BOT1, UOT2, BOT2
    assert masses[-1, 0] == 0.0 and masses[-1, 1] < masses[0, 1]  # series drain switched


def test_flameout_agrees():
    """Every tank nearly empty: the engine flames out, the thrust goes to zero."""
    def make():
        sc = bench_scenario(4.0, window=(50.0, 60.0))
        sc.loads = {n: 0.4 for n in ("UOT1", "UOT2", "UFT1", "UFT2", "BOT1", "BOT2", "BFT1",
                                     "BFT2")}
        return sc

    rp, rc = run_both(make)
    assert_same(rp, rc)
    assert "main" in rc.info["flameout"]
    assert np.array(rc.e)[-1, -1] == 0.0


def test_auto_suppression_and_com_override_agree():
    """Coast (auto suppression below 0.5 m/s^2 with a CoM override), then thrust: release
    above 0.8 m/s^2; the hold torque acts on the suppressed pendula under RCS torques."""
    def make():
        sc = bench_scenario(6.0, window=(50.0, 60.0))
        sc.auto = AutoSuppression(0.5, 0.8, ("BOT1", "BFT1"))
        sc.com_override = {"BOT1": 0.3}

        def gnc(_m, _s, _o):
            def controller(t, view):
                on = t >= 2.0
                return {"throttle": {"main": 0.8 if on else 0.0},
                        "thrusters": {"rcs": [0.0 if on else 1.0, 0.0, 0.0, 0.5, 0.0, 0.0,
                                              0.0, 0.0]}}
            return controller

        sc.gnc = gnc
        return sc

    rp, rc = run_both(make)
    assert_same(rp, rc)
    events = [(tank, what) for _t, tank, what in rc.events]
    assert ("BOT1", "suppress") in events and ("BOT1", "release") in events


def test_callisto_flight_agrees():
    """CALLISTO-like: aerodynamics from the environment hook, capsule tanks, fins."""
    def make():
        sc = load_scenario(SCENARIOS / "callisto_rtls.yaml")
        sc.duration = 8.0
        return sc

    assert_same(*run_both(make))


def _gnc(name: str):
    """The shipped GNC module `gnc.<name>` as the scenario files import it (their folder)."""
    if str(SCENARIOS) not in sys.path:
        sys.path.insert(0, str(SCENARIOS))
    return importlib.import_module(f"gnc.{name}")


def test_shipped_environments_and_stops_run_in_c():
    """The shipped scenarios' environments and stop conditions declare their C forms: the C
    loop calls no Python at the integration stages or after the steps."""
    from slosh.runtime.core.plantloop import PlantLoop

    for name in ("alina_terminal", "alina_descent", "callisto_rtls"):
        loop = PlantLoop(Simulation(load_scenario(SCENARIOS / f"{name}.yaml")))
        assert not loop._hooked and loop._c_env is not None and loop._c_stop is not None, name


def test_touchdown_in_c_agrees():
    """ALINA terminal descent started 3 m above the surface: the touchdown test in C (driver.c,
    kind "sphere") stops the C loop at the step where the Python one stops, and the Python
    stop function is called only once, for the initial check."""
    alina = _gnc("alina")
    calls = []

    def touchdown(t, x, y, model):
        calls.append(t)
        return alina.touchdown(t, x, y, model)

    touchdown.c_stop = alina.touchdown.c_stop

    def make():
        sc = load_scenario(SCENARIOS / "alina_terminal.yaml")
        sc.duration, sc.sample_every, sc.stop = 2.0, 1, touchdown
        r = np.array([sc.initial[f"r_SN_N_{c}"] for c in "xyz"])
        r *= (alina.R_MOON + 3.0) / np.linalg.norm(r)
        sc.initial.update({f"r_SN_N_{c}": float(v) for c, v in zip("xyz", r, strict=True)})
        return sc

    calls.clear()
    sc = make()
    sc.engine = "python"
    rp = Simulation(sc).run()
    n_python = len(calls)
    calls.clear()
    sc = make()
    sc.engine = "c"
    rc = Simulation(sc).run()
    assert_same(rp, rc)
    assert rc.info["stopped"].startswith("stop condition") and 0.05 < rc.t[-1] - rc.t[0] < 1.0
    assert n_python > 5 and len(calls) == 1


def test_pad_touchdown_in_c_agrees():
    """CALLISTO-like falling onto the pad 3 m below at 20 m/s, after the 5-s lift-off grace:
    the C form of gnc/callisto.py:touchdown (kind "plane_descending", driver.c) stops the C
    loop at the Python loop's step."""
    def make():
        sc = load_scenario(SCENARIOS / "callisto_rtls.yaml")
        sc.t0, sc.duration, sc.sample_every = 10.0, 2.0, 1
        sc.initial.update({"r_SN_N_x": 3.0, "v_SN_S_x": -20.0})
        return sc

    rp, rc = run_both(make)
    assert_same(rp, rc)
    assert rc.info["stopped"].startswith("stop condition") and 0.05 < rc.t[-1] - rc.t[0] < 0.5


@pytest.mark.parametrize("form, message", [
    (("point_mass", [4.9048695e12 * 1.001, 0.0, 0.0, 0.0]), "declared C form"),
    (("point_mass", [1.0, 2.0]), "expected one of"),
    (("no_such_model", [1.0]), "expected one of"),
])
def test_a_wrong_c_environment_is_refused(form, message):
    """A declared C form that does not match its Python function (a user's edited copy), or
    is malformed, stops the run with a clear message instead of flying the wrong model."""
    from slosh.runtime.core.model import ModelError

    alina = _gnc("alina")

    sc = load_scenario(SCENARIOS / "alina_terminal.yaml")
    sc.duration, sc.engine = 0.1, "c"

    def env(model, spec, options):
        f = alina.moon_gravity(model, spec, options)
        f.c_environment = form
        return f

    sc.environment = env
    with pytest.raises(ModelError, match=message):
        Simulation(sc).run()


def test_builtin_stops_match_the_shipped_python_ones():
    """plantloop._builtin_stop (the Python mirror of driver.c's builtin_stop) against the
    shipped stop functions, on states on both sides of their surfaces."""
    from slosh.runtime.core.plantloop import C_STOPS, _builtin_stop

    alina, callisto = _gnc("alina"), _gnc("callisto")

    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(400):
        x = rng.normal(size=30)
        x[3:7] /= np.linalg.norm(x[3:7])
        t = float(rng.uniform(0.0, 10.0))
        xa = x.copy()
        xa[0:3] *= (alina.R_MOON + rng.normal(0.0, 5.0)) / np.linalg.norm(xa[0:3])
        for fn, xs in ((alina.touchdown, xa), (callisto.touchdown, x)):
            kind, n = C_STOPS[fn.c_stop[0]]
            want = fn(t, xs, None, None)
            assert _builtin_stop(kind, np.array(fn.c_stop[1], dtype=float), t, xs) == want
            seen.add((fn.__module__, want))
    assert len(seen) == 4  # both outcomes of both


def test_callback_exception_propagates():
    sc = load_scenario(SCENARIOS / "alina_terminal.yaml")
    sc.duration, sc.engine = 1.0, "c"

    def env(_m, _s, _o):
        def f(t, x):
            if t > 0.5:
                raise RuntimeError("environment failed on purpose")
            return {}
        return f

    sc.environment = env
    with pytest.raises(RuntimeError, match="on purpose"):
        Simulation(sc).run()


@pytest.mark.parametrize("engine", ["python", "c"])
@pytest.mark.parametrize("command, message", [
    ({"throttle": {"mian": 0.5}}, "throttle 'mian': got 'mian': expected an engine of "
                                  "alina_like: main"),
    ({"thrusters": {"rcs": [1.0, 0.0]}}, r"got \[1.0, 0.0\]: expected 8 levels"),
])
def test_bad_gnc_commands(engine, command, message):
    sc = bench_scenario(0.1)
    sc.engine = engine
    sc.gnc = lambda _m, _s, _o: (lambda t, view: command)
    with pytest.raises(ValueError, match=message):
        Simulation(sc).run()


def test_scenario_file_engine(tmp_path):
    doc = yaml.safe_load((SCENARIOS / "one_tank_thrust.yaml").read_text())
    doc["vehicle"] = str(ROOT / "vehicles" / "one_tank.yaml")
    assert scenario_from_document({**doc, "engine": "c"}, tmp_path / "s.yaml").engine == "c"
    with pytest.raises(InputError, match="engine"):
        scenario_from_document({**doc, "engine": "fortran"}, tmp_path / "s.yaml")
    with pytest.raises(InputError, match="fixed-step RK4"):
        scenario_from_document({**doc, "engine": "c", "integrator": "adaptive"},
                               tmp_path / "s.yaml")


@pytest.mark.parametrize("name", ["one_tank", "three_tank", "alina_like", "callisto_like"])
def test_accelerations_equal_outputs(model_of, name):
    """<name>_accelerations (what the C loop evaluates where nobody reads y) gives the same
    f_S, domega_S and a_axial as <name>_outputs, to the bit (so the C loop keeps the Python
    loop's numbers), and leaves the rest of y alone."""
    import ctypes

    from .conftest import random_point

    model = model_of(name, "c")
    dp = ctypes.POINTER(ctypes.c_double)
    fn = model._lib[f"{model.name}_accelerations"]
    fn.argtypes = [dp, dp, dp, dp]
    rng = np.random.default_rng(7)
    lo, hi = model.index("y", "f_S_x"), 18 + len(model.tanks)
    for _ in range(20):
        x, u, p = random_point(model, rng)
        y_full = model.outputs_at(x, u, p)
        y = np.full(model.ny, 1234.5)
        args = [np.ascontiguousarray(v, dtype=float) for v in (x, u, p)]
        assert fn(*(a.ctypes.data_as(dp) for a in args), y.ctypes.data_as(dp)) == 0
        np.testing.assert_array_equal(y[lo:hi], y_full[lo:hi])  # the same code
        assert np.all(y[:lo] == 1234.5) and np.all(y[hi:] == 1234.5)


def test_cli_engine(tmp_path):
    from .test_scenario import cli

    rows = {}
    for engine in ("python", "c"):
        res = cli("simulate", str(SCENARIOS / "one_tank_thrust.yaml"), "--engine", engine,
                  "--out", str(tmp_path / engine))
        assert res.returncode == 0, res.stderr
        assert f"{engine} loop" in res.stdout
        rows[engine] = (tmp_path / engine / "one_tank_thrust.csv").read_text()
    assert rows["c"] == rows["python"] and rows["c"].count("\n") > 2000  # the same file
    res = cli("simulate", str(SCENARIOS / "one_tank_thrust.yaml"), "--engine", "rust")
    assert res.returncode == 2 and "invalid choice" in res.stderr


@pytest.mark.parametrize("tanks", [
    [],  # a bare hub: no tank arrays at all
    [{"name": "t1", "position": [0.5, 0.0, 0.0], "fluid": "water", "slosh_modes": 1,
      "fixed": {"mass": 50.0, "height": 0.1},
      "modes": [{"mass": 20.0, "length": 0.3, "hinge_height": 0.5}]}],  # constant tank
])
def test_small_vehicles_agree(make_sim, tanks):
    doc = {"name": f"small{len(tanks)}", "tanks": tanks,
           "dry": {"mass": 500.0, "com": [0.9, 0.0, 0.0], "inertia": [300.0, 400.0, 400.0]}}
    out = []
    for engine in ("python", "c"):
        sim = make_sim(doc, duration=2.0, engine=engine,
                       force_S=lambda t: np.array([100.0 + 10.0 * t, 0.0, 0.0]),
                       initial={"omega_SN_S_x": 0.02, "omega_SN_S_y": 0.03})
        out.append(sim.run())
    assert_same(*out)
