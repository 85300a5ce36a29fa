"""`slosh optimize` (runtime/apps/optimize.py, docs/optimal-control.md): the transcription
against a known answer, the solver's KKT conditions recomputed, the optimizer's trajectory
against its own fine integration and against the generated C plant's replay, the constraints in
the replay, and the problem file's errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import fsolve

from slosh.generator.schema import InputError
from slosh.runtime.apps import optimize
from slosh.runtime.apps.ocp_problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
G0 = 9.80665
G_MOON = 1.62  # m/s^2, uniform gravity of the 1-D test
H0, V0, V_TOUCH = 500.0, -10.0, 1.0  # m, m/s (up positive), m/s


def _phase(h, v, m, F, isp, t):
    """Vertical flight under a constant upward thrust F [N] for t [s] from height h [m],
    velocity v [m/s], mass m [kg], uniform gravity G_MOON: the rocket equation integrated in
    closed form (mass m - q t, q = F / (isp g0))."""
    c = isp * G0
    q = F / c
    if q == 0.0:
        return h + v * t - 0.5 * G_MOON * t * t, v - G_MOON * t, m
    mt = m - q * t
    ln = math.log(m / mt)
    return (h + v * t - 0.5 * G_MOON * t * t + c * (t - mt / q * ln),
            v + c * ln - G_MOON * t, mt)


def meditch_min_max(m0, F_min, F_max, isp):
    """Fuel-optimal vertical soft landing (Meditch 1964, IEEE TAC 9(4) 477-484): minimum
    thrust, then maximum thrust to touchdown; the two phase lengths from the touchdown
    conditions h = 0, v = -V_TOUCH. Returns (t_min, t_max, propellant [kg])."""

    def res(x):
        t1, t2 = x
        h, v, m = _phase(H0, V0, m0, F_min, isp, t1)
        h, v, m = _phase(h, v, m, F_max, isp, t2)
        return [h, v + V_TOUCH]

    t1, t2 = fsolve(res, [15.0, 20.0], xtol=1e-12)
    assert max(abs(r) for r in res([t1, t2])) < 1e-8
    return t1, t2, (F_min * t1 + F_max * t2) / (isp * G0)


def _hover_problem(tmp_path: Path) -> Path:
    """The ALINA-like vehicle, rigid (every pendulum frozen), upright over a flat landing site
    at H0 with V0, uniform gravity along -x_N: a 1-D landing."""
    sc = {"description": "1-D hover-to-land", "vehicle": str(ROOT / "vehicles/alina_like.yaml"),
          "backend": "c", "integrator": "rk4", "duration": 80.0, "step": 0.01,
          "initial": {"position": [H0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0],
                      "velocity": [V0, 0.0, 0.0],
                      "liquid_mass": {"UOT1": 0.0, "UOT2": 0.0, "UFT1": 0.0, "UFT2": 0.0,
                                      "BOT1": 79.25, "BOT2": 79.25, "BFT1": 48.03,
                                      "BFT2": 48.03}},
          "gravity_N": [-G_MOON, 0.0, 0.0]}
    (tmp_path / "hover.yaml").write_text(yaml.safe_dump(sc))
    pr = {"name": "hover_to_land", "scenario": "hover.yaml",
          "model": {"slosh": False, "gravity_N": [-G_MOON, 0.0, 0.0]},
          "target": {"site_N": [0.0, 0.0, 0.0], "touchdown_speed": V_TOUCH,
                     "max_tilt_deg": 2.0, "max_rate_deg_s": 1.0},
          "objective": {"propellant": 1.0, "smoothness": 0.0},
          "constraints": {"pendulum_deg": None, "throttle_rate": 100.0,
                          "tvc_rate_deg_s": 100.0},
          "grid": {"intervals": 60, "duration": [10.0, 80.0]},
          "solver": {"tol": 1e-8}, "warm_start": "none"}
    path = tmp_path / "hover_problem.yaml"
    path.write_text(yaml.safe_dump(pr))
    return path


@pytest.fixture(scope="module")
def hover(tmp_path_factory):
    problem = load_problem(_hover_problem(tmp_path_factory.mktemp("hover")))
    setup = optimize.prepare(problem)
    sol = optimize.solve(setup, None)
    return setup, sol


@pytest.mark.slow
def test_hover_to_land_matches_closed_form_fuel_optimum(hover):
    """The transcription reproduces Meditch's min-max thrust program: fuel to 0.5 %, the
    switch time to two intervals, and the final time to 1 %."""
    setup, sol = hover
    assert sol.converged, sol.status
    z0 = setup.z_start
    m0 = float(setup.plant.total_mass(z0, setup.plant.p_nominal))
    F = setup.engine.thrust
    t1, t2, fuel = meditch_min_max(m0, setup.throttle[0] * F, F, setup.engine.isp)
    assert sol.fuel_kg == pytest.approx(fuel, rel=5e-3)
    assert sol.T == pytest.approx(t1 + t2, rel=1e-2)
    h = sol.T / (sol.t.size - 1)
    on = sol.t[np.argmax(sol.u[:, 0] > 0.5 * (1.0 + setup.throttle[0]))]
    assert abs(on - t1) < 2 * h
    # the throttle really is min-max: at the bounds except around the one switch
    far = np.abs(sol.t - t1) > 2 * h
    at_bound = np.minimum(np.abs(sol.u[far, 0] - setup.throttle[0]),
                          np.abs(sol.u[far, 0] - 1.0))
    assert np.max(at_bound) < 1e-3


@pytest.mark.slow
def test_hover_kkt_residual_below_tolerance(hover):
    """KKT conditions recomputed from CasADi's derivatives at the returned point (not IPOPT's
    log): stationarity (relative to the multipliers' scale) and primal feasibility below the
    solver tolerance's order."""
    setup, sol = hover
    tol = setup.problem.tol
    assert sol.kkt["primal_infeasibility"] < 10 * tol
    assert sol.kkt["stationarity_scaled"] < 100 * tol


def test_problem_file_errors(tmp_path):
    """A bad entry: one InputError naming the file, field, value and expectation."""
    good = yaml.safe_load((ROOT / "scenarios/alina_terminal_optimal.yaml").read_text())
    good["scenario"] = str(ROOT / "scenarios/alina_terminal.yaml")
    for field, value, expect in (("grid", {"duration": [50, 10]}, "grid.duration"),
                                 ("constraints", {"pendulum_deg": -1}, "pendulum_deg"),
                                 ("solver", {"hessian": "bfgs"}, "solver.hessian"),
                                 ("bogus", 1, "bogus"),
                                 ("target", {"touchdown_speed": 1.0}, "target.site_N")):
        doc = dict(good)
        doc[field] = value
        p = tmp_path / "bad.yaml"
        p.write_text(yaml.safe_dump(doc))
        with pytest.raises(InputError) as err:
            load_problem(p)
        assert expect in str(err.value) and "bad.yaml" in str(err.value)


@pytest.fixture(scope="module")
def shipped():
    problem = load_problem(ROOT / "scenarios/alina_terminal_optimal.yaml")
    return optimize.run_problem(problem, rigid=False, log=lambda *a: None)


@pytest.mark.slow
@pytest.mark.skip(reason="issue 24 open: the shipped problem does not converge yet "
                  "(docs/optimal-control.md, Status)")
def test_shipped_problem_solves_and_replays(shipped):
    """The shipped minimum-propellant descent converges within its bound, and the replay on
    the generated C plant keeps every kept pendulum under it (the constraints hold in the
    truth, to the integration error stated in solution.json)."""
    sol, summ = shipped["sol"], shipped["summary"]
    bound = shipped["setup"].problem.pendulum_deg
    assert sol.converged, sol.status
    assert sol.max_pendulum_deg <= bound + 1e-3
    rep = summ["replay"]
    assert rep["max_pendulum_deg_kept_modes"] <= bound + summ["integration_error"][
        "pendulum_deg"] + 0.5


@pytest.mark.slow
@pytest.mark.skip(reason="issue 24 open: the shipped problem does not converge yet "
                  "(docs/optimal-control.md, Status)")
def test_shipped_trajectory_within_integration_error(shipped):
    """The optimizer's interval-end states against the same commands integrated finely (RK4
    at 0.01 s) on the transcription's model: the collocation's integration error, below 1 m
    in position and 0.2 deg in the pendulum angles."""
    err = shipped["summary"]["integration_error"]
    assert err["position_m"] < 1.0
    assert err["pendulum_deg"] < 0.2


def test_casadi_plant_adapter_matches_c_plant_derivatives():
    """The optimizer's CasADi vehicle (runtime/apps/ocp_plant.py) against the generated C
    plant's `derivatives` at the start of alina_terminal, perturbed (pendulum angles and rates,
    body rates, commands): every state of the tanks that hold liquid and of the hub, and the
    liquid masses, to 1e-6 of each entry's scale (the tank-table fits: <= 1e-5 of scale),
    without hinge damping."""
    from slosh.runtime.core.plantloop import PlantLoop
    from slosh.runtime.core.scenario import initial_state, load_scenario
    from slosh.runtime.core.simulate import Simulation

    problem = load_problem(ROOT / "scenarios/alina_terminal_optimal.yaml")
    setup = optimize.prepare(problem)
    ad = setup.plant
    assert max(ad.fit_error.values()) < 1e-5
    sc = load_scenario(ROOT / "scenarios/alina_terminal.yaml")
    sc.gnc = None
    sim = Simulation(sc)
    loop = PlantLoop(sim)
    pl = loop.plant
    m = sim.model
    z = np.concatenate([initial_state(m, sc, sim.spec), sim.mci.initial_masses()])
    rng = np.random.default_rng(1)
    moving = [i for i, n in enumerate(ad.z_names)
              if i < 13 or i >= m.nx or any(f"_{t}_" in n for t in ("BOT1", "BOT2", "BFT1",
                                                                        "BFT2"))]
    for i in moving:
        n = ad.z_names[i]
        if n.startswith(("theta", "dtheta")):
            z[i] += rng.normal(0.0, 0.05)
        elif n.startswith("omega"):
            z[i] += rng.normal(0.0, 0.02)
    u = pl.zeros("u")
    u[pl.index("u", "throttle_main")] = 0.8
    u[pl.index("u", "tvc_y_main")] = 0.03
    u[pl.index("u", "tvc_z_main")] = -0.02
    r = z[0:3]
    g = -4.9048695e12 * r / float(r @ r) ** 1.5
    i_g = pl.index("u", "g_N_x")
    u[i_g:i_g + 3] = g
    # undamped on both sides: the plant's damping law reads the full a_axial, the adapter's
    # the thrust's (documented in ocp_plant.py); the rest must agree to the table fits
    settings = loop.settings()
    for md in sim.modes:
        settings[pl.index("s", f"ratio_{md.tag}")] = 0.0
    pl.init(sc.t0, z, settings)
    pl.set_params(sim.mci.p_nominal)
    pl.set_inputs(u)
    pl.update()
    gam = {md.tag: 0.0 for md in sim.modes}
    from slosh.runtime.apps import ocp_plant
    from slosh.runtime.core.model import load_model

    loads = {t.name: float(mm) for t, mm in zip(sim.spec.tanks, z[m.nx:], strict=True)}
    ranges = {n: (0.3 * v, v) for n, v in loads.items() if v > 1.0}
    ad = ocp_plant.build(load_model("alina_like", backend="casadi"), sim.spec, pl.names["u"],
                         loads, ranges, gam)
    dz_c = pl.derivatives(sc.t0, z)
    dz_a = np.array(ad.f(z, u, ad.p_nominal)).ravel()
    scale = np.maximum(np.abs(dz_c), 1e-3)
    err = np.abs(dz_a - dz_c)[moving] / scale[moving]
    worst = np.argsort(-err)[:3]
    assert np.max(err) < 1e-6, [(ad.z_names[moving[k]], err[k]) for k in worst]
