"""The plant's CasADi function (generator/emit_casadi_plant.py) against the generated C plant.

A C plant initialised at (z, u) and updated once (flame-out latches, suppression, damping from
the correlation, hold torques, flows) gives <name>_plant_derivatives at z: the CasADi function
must give the same to 1e-10 of each component's scale on every shipped vehicle, at random
states, inputs and fills (draining, nearly empty and empty tanks, suppression, TVC at and beyond
its limit, RCS, both damping laws, fixed and correlation damping, the CoM override), both with
the laws' live accelerations and with the C's held values as parameters. Its Jacobians (CasADi
AD) must agree with central differences of that C composite.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from slosh.generator import propellant as gp
from slosh.generator.vehicle import load_vehicle
from slosh.runtime.core.casadi_plant import load
from slosh.runtime.core.model import load_model
from slosh.runtime.core.plant import Plant, PlantError

ROOT = Path(__file__).resolve().parent.parent
VEHICLES = ["one_tank", "three_tank", "alina_like", "callisto_like", "methalox_stage"]
N_RANDOM = 40
VEC = ("_x", "_y", "_z")


class Case:
    """One vehicle: its C plant, its CasADi plant and the names that tie them."""

    def __init__(self, name: str):
        self.model = load_model(name, backend="c")
        self.plant = Plant(self.model)
        self.cp = load(name)
        man = self.model.manifest
        self.nx = len(man["states"])
        self.tanks = [t["name"] for t in man["tanks"]]
        self.tags = [f"{t['name']}_{i}" for t in man["tanks"] for i in range(1, t["n_modes"] + 1)]
        self.law_tanks = list(man["plant"]["law_tanks"])
        assert list(self.cp.u_names) == list(self.plant.names["u"])
        assert list(self.cp.z_names) == list(self.plant.names["z"])
        self.s0 = self.plant.default_settings()
        spec = load_vehicle(ROOT / "vehicles" / f"{name}.yaml")
        # draining tanks fill between empty and their capacity; the others keep their load
        self.caps = {t.name: gp.capacity(t) if t.drains else None for t in spec.tanks}

    def c_composite(self, z, u, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dz, outputs before the update, outputs after) of a fresh C plant at (z, u, s).

        A propulsor whose feed holds no liquid at z is off in the CasADi function; the C plant
        latches its flame-out at the update, after the evaluation its laws read: the same
        plant in continuous time is the C plant with that propulsor's commands at zero."""
        pl, yn = self.plant, list(self.plant.names["y"])
        u = np.array(u, dtype=float)
        for _ in range(2):
            self.init_within_limits(z, s)
            pl.set_inputs(u)
            y0 = pl.outputs().copy()
            pl.update()
            y1 = pl.outputs().copy()
            out = [n[len("flameout_"):] for n in yn
                   if n.startswith("flameout_") and y1[yn.index(n)] == 1.0]
            cmds = [i for i, n in enumerate(self.cp.u_names)
                    if any(n == f"throttle_{o}" or n.startswith(f"level_{o}_") for o in out)]
            if not np.any(u[cmds]):
                break
            u[cmds] = 0.0
        return pl.derivatives(0.0, z), y0, y1

    def init_within_limits(self, z, s) -> None:
        """init at (z, s); a hinge damping beyond what the plant integrates stably at this fill
        and step is refused with its limit (docs/plant.md): that setting is lowered, in s, to
        half its limit."""
        for _ in range(len(s)):
            try:
                self.plant.init(0.0, z, s)
                return
            except PlantError as e:
                i = self.plant.bad_index()
                if e.code != -2 or not self.plant.names["s"][i].startswith("c_theta_"):
                    raise
                s[i] = 0.5 * float(self.plant.lib.sl_limit(self.plant.ptr))
        raise AssertionError("settings still refused")

    def params(self, s, held: bool, y0=None, y1=None) -> np.ndarray:
        """The CasADi parameters matching the C settings s (and, held, the C's laws' values)."""
        cp, sn = self.cp, list(self.plant.names["s"])
        sv = dict(zip(sn, s, strict=True))
        p = cp.p_nominal.copy()
        p[cp.index("p", "step")] = sv["step"]
        p[cp.index("p", "damping_law")] = sv["damping_law"]
        for t in self.tags:
            r = sv[f"ratio_{t}"]
            p[cp.index("p", f"ratio_{t}")] = -1.0 if math.isnan(r) else r
            p[cp.index("p", f"c_theta_{t}")] = sv[f"c_theta_{t}"]
        for n in self.law_tanks:
            co = sv[f"com_override_{n}"]
            p[cp.index("p", f"com_override_on_{n}")] = 0.0 if math.isnan(co) else 1.0
            p[cp.index("p", f"com_override_{n}")] = 0.0 if math.isnan(co) else co
        yn = list(self.plant.names["y"])
        for name in cp.p_names:
            if name.startswith("flameout_") and y1 is not None:
                p[cp.index("p", name)] = y1[yn.index(name)]
        return p

    def held(self, p, z, u, y0) -> np.ndarray:
        """p with the C's step-start values as the laws' parameters: a_x from the C's
        outputs, the hold torques from the live function (which reads the same outputs)."""
        cp, yn = self.cp, list(self.plant.names["y"])
        y = np.array(cp.g(z, u, p)).ravel()
        p = p.copy()
        p[cp.index("p", "laws_held")] = 1.0
        for n in self.law_tanks:
            p[cp.index("p", f"a_axial_{n}")] = y0[yn.index(f"a_axial_{n}")]
        for t in self.tags:
            for c in "yz":
                p[cp.index("p", f"tau_hold_{c}_{t}")] = y[cp.index("y", f"tau_hold_{c}_{t}")]
        return p


@functools.cache
def case_of(name: str) -> Case:
    return Case(name)


@pytest.fixture(scope="module", params=VEHICLES)
def case(request) -> Case:
    return case_of(request.param)


# the largest vehicle's Jacobians and tables take most of the time: `make test-slow`
SPLIT = [pytest.param(v, marks=pytest.mark.slow) if v == "alina_like" else v for v in VEHICLES]


def random_point(case: Case, rng: np.random.Generator, k: int):
    """A random state, inputs and settings; k selects the corner cases it includes."""
    nx, cp = case.nx, case.cp
    z = cp.z0.copy()
    z[0:3] = rng.normal(0, 100, 3)
    q = rng.normal(size=4)
    z[3:7] = q / np.linalg.norm(q)
    z[7:10] = rng.normal(0, 5, 3)
    z[10:13] = rng.normal(0, 0.3, 3)
    nm = len(case.tags)
    z[13:13 + 2 * nm] = rng.uniform(-0.6, 0.6, 2 * nm)  # below the chart switch (60 deg)
    z[13 + 2 * nm:nx] = rng.normal(0, 0.5, 2 * nm)
    for i, n in enumerate(case.tanks):
        cap = case.caps[n]
        if cap is None:
            continue
        fill = rng.uniform(0.0, 1.0)
        if k % 4 == 1 and i % 2 == 0:
            fill = rng.choice([0.0, 1e-12, 5e-9, 1e-6, 1.0])  # empty, (almost) empty, full
        z[nx + i] = fill * cap
    u = np.zeros(len(cp.u_names))
    for j, n in enumerate(cp.u_names):
        if n.startswith("throttle_"):
            u[j] = rng.choice([0.0, -0.1, rng.uniform(0, 1.2)])
        elif n.startswith("tvc_"):
            u[j] = rng.uniform(-0.3, 0.3)  # beyond some limits
        elif n.startswith("level_"):
            u[j] = rng.choice([0.0, rng.uniform(-0.2, 1.2)])
        elif n.startswith("suppress_"):
            u[j] = 1.0 if rng.uniform() < 0.3 else 0.0
        elif n.startswith(("F_ext", "T_ext")):
            u[j] = rng.normal(0, 50)
        elif n.startswith("g_N"):
            u[j] = rng.normal(0, 3) - (9.81 if n.endswith("_x") else 0.0)
        else:
            u[j] = rng.normal(0, 1)
    s = case.s0.copy()
    sn = list(case.plant.names["s"])
    s[sn.index("damping_law")] = float(k % 2)
    s[sn.index("step")] = rng.choice([0.01, 0.002])
    for t in case.tags:
        if k % 3 == 2:
            s[sn.index(f"ratio_{t}")] = rng.uniform(0, 0.05)
        elif k % 3 == 1:
            s[sn.index(f"ratio_{t}")] = math.nan  # the correlation
        s[sn.index(f"c_theta_{t}")] = rng.choice([0.0, rng.uniform(0, 10)])
    if k % 5 == 3:
        for n in case.law_tanks:
            s[sn.index(f"com_override_{n}")] = rng.uniform(0.0, 1.0)
    return z, u, s


def scale(case: Case, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per component, the largest magnitude of its block (position, attitude, velocity, angular
    velocity, pendulum angles, their rates, liquid masses) in either vector, floored."""
    nx, nm = case.nx, len(case.tags)
    bounds = [0, 3, 7, 10, 13, 13 + 2 * nm, nx, nx + len(case.tanks)]
    out = np.empty_like(a)
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        if hi > lo:
            out[lo:hi] = max(np.abs(a[lo:hi]).max(), np.abs(b[lo:hi]).max(), 1e-6)
    return out


@pytest.mark.parametrize("held", [False, True])
def test_derivatives_equal_c_plant(case: Case, held: bool):
    rng = np.random.default_rng(24 + held)
    worst = 0.0
    for k in range(N_RANDOM):
        z, u, s = random_point(case, rng, k)
        dz_c, y0, y1 = case.c_composite(z, u, s)
        p = case.params(s, held, y0, y1)
        if held:
            p = case.held(p, z, u, y0)
        dz = np.array(case.cp.f(z, u, p)).ravel()
        err = np.abs(dz - dz_c) / scale(case, dz, dz_c)
        worst = max(worst, float(err.max()))
        bad = np.argmax(err)
        assert err.max() <= 1e-10, (k, case.cp.z_names[bad], dz[bad], dz_c[bad])
    print(f"{case.cp.name} held={held}: worst relative difference {worst:.2e}")


def test_outputs_equal_c_plant(case: Case):
    """Thrust, flows, suppression, damping ratios and coefficients, and the model's outputs with
    the laws' torques, against the C plant's outputs after its update."""
    rng = np.random.default_rng(7)
    cp, yn = case.cp, list(case.plant.names["y"])
    shared = [n for n in cp.y_names if n in yn]
    assert len(shared) >= len(cp.y_names) - 3 * len(case.tags) - len(case.law_tanks)
    for k in range(N_RANDOM):
        z, u, s = random_point(case, rng, k)
        _, y0, y1 = case.c_composite(z, u, s)
        case.plant.set_state(0.0, z)  # re-evaluated with the laws' torques
        y_c = case.plant.outputs().copy()
        y_c[yn.index("thrust_total")] = y1[yn.index("thrust_total")]
        p = case.params(s, False, y0, y1)
        y = np.array(cp.g(z, u, p)).ravel()
        for n in shared:  # vectors: relative to their largest component
            a, b = y[cp.index("y", n)], y_c[yn.index(n)]
            group = [m for m in shared if m[:-2] == n[:-2]] if n[-2:] in VEC else [n]
            sc = max(max(abs(y[cp.index("y", m)]), abs(y_c[yn.index(m)])) for m in group)
            assert abs(a - b) <= 1e-10 * max(sc, 1e-6), (k, n, a, b)
        for n in case.law_tanks:  # the laws' a_x: the C's model output before the update
            a, b = y[cp.index("y", f"a_law_{n}")], max(y0[yn.index(f"a_axial_{n}")], 0.0)
            assert abs(a - b) <= 1e-10 * max(abs(a), abs(b), 1e-6), (k, n, a, b)


def smooth_point(case: Case, rng: np.random.Generator):
    """A random point away from every switch of the laws (fills inside the table, commands
    inside their ranges, no flame-out), where the derivatives are defined."""
    z, u, s = random_point(case, rng, 0)
    nx = case.nx
    for i, n in enumerate(case.tanks):
        if case.caps[n] is not None:
            z[nx + i] = rng.uniform(0.1, 0.9) * case.caps[n]
    for j, n in enumerate(case.cp.u_names):
        if n.startswith(("throttle_", "level_")):
            u[j] = rng.uniform(0.5, 0.9)
        elif n.startswith("tvc_"):
            u[j] = rng.uniform(-0.02, 0.02)
    sn = list(case.plant.names["s"])
    for t in case.tags:
        s[sn.index(f"ratio_{t}")] = math.nan  # the correlation, a function of a_x and m
    return z, u, s


def jacobian_difference(case: Case, wrt: str, z, u, s, p) -> tuple[float, str]:
    """Worst difference between CasADi's d(dz/dt)/d(wrt) at (z, u, p) and central differences
    of the C composite at (z, u, s) (a fresh plant at every point: the laws re-evaluated), per
    column relative to its block scale, less the differences' rounding (1e-13 of dz/dt's
    block scale over the step). Steps: 1e-4 of each variable's scale; the attitude moves along
    the unit sphere (the C plant normalises the quaternion)."""
    import casadi as ca

    cp, nx = case.cp, case.nx
    zs, us = ca.SX.sym("z", len(z)), ca.SX.sym("u", len(u))
    J = ca.Function("J", [zs, us], [ca.jacobian(cp.f(zs, us, p), zs if wrt == "z" else us)])
    Jv = np.array(J(z, u))
    base = z if wrt == "z" else u
    names = cp.z_names if wrt == "z" else cp.u_names
    directions = []
    for j in range(len(base)):
        if wrt == "z" and 3 <= j < 7:
            continue
        e = np.zeros(len(base))
        e[j] = 1.0
        h = 1e-4 * max(abs(base[j]), 1.0)
        if wrt == "z" and j >= nx and case.caps[case.tanks[j - nx]]:
            h = 1e-4 * case.caps[case.tanks[j - nx]]
        directions.append((names[j], e, h))
    if wrt == "z":  # three tangent directions of the unit quaternion
        q = z[3:7]
        for k, t in enumerate(np.eye(4)[:3]):
            e = np.zeros(len(z))
            e[3:7] = t - q * (q @ t)
            directions.append((f"q tangent {k}", e / np.linalg.norm(e), 1e-4))
    f0 = case.c_composite(z, u, s)[0]
    worst, where = 0.0, ""
    for label, e, h in directions:
        args = [(z + h * e, u), (z - h * e, u)] if wrt == "z" else [(z, u + h * e), (z, u - h * e)]
        fp, fm = (case.c_composite(a, b, s)[0] for a, b in args)
        fd = (fp - fm) / (2 * h)
        ad = Jv @ e
        noise = 1e-13 * scale(case, f0, f0) / h
        err = np.maximum(np.abs(fd - ad) - noise, 0.0) / scale(case, fd, ad)
        if err.max() > worst:
            worst, where = float(err.max()), f"{label} -> {cp.z_names[int(np.argmax(err))]}"
    return worst, where


@pytest.mark.parametrize("wrt", ["z", "u"])
@pytest.mark.parametrize("name", SPLIT)
def test_jacobian_against_c_differences(name: str, wrt: str):
    """The Jacobians agree with the C plant's central differences to 1e-5 of their scale; the
    same check rejects the Jacobian of a slightly wrong vehicle."""
    case = case_of(name)
    rng = np.random.default_rng(5)
    z, u, s = smooth_point(case, rng)
    case.init_within_limits(z, s)  # s as the plant takes it, before p is made from it
    p = case.params(s, False)
    worst, where = jacobian_difference(case, wrt, z, u, s, p)
    print(f"{case.cp.name} d/d{wrt}: worst {worst:.2e} at {where}")
    assert worst <= 1e-5, where
    if wrt == "u":  # the check sees a Jacobian 1e-3 off: the dry mass 0.1 % off
        wrong = p.copy()
        wrong[case.cp.index("p", "m_dry")] *= 1.001
        assert jacobian_difference(case, wrt, z, u, s, wrong)[0] > 1e-4


@pytest.mark.parametrize("name", [pytest.param("alina_like", marks=pytest.mark.slow),
                                  pytest.param("callisto_like", marks=pytest.mark.slow),
                                  "methalox_stage"])
def test_tables_symbolic_equal_numeric(name: str):
    """generator/table_eval.py on the packed tables: for numbers it is ParameterTable.evaluate
    (the Python the C port mirrors) to the bit; as CasADi expressions, its numbers to 1e-12
    (values, first and second mass derivatives, the smooth-wall correlation), from empty to
    full, at the edges of the tables' pieces and near empty."""
    import casadi as ca

    from slosh.generator.plant import plant_context
    from slosh.generator.plant_laws import CASADI
    from slosh.generator.table_eval import Table, correlation_damping, table_eval

    spec = load_vehicle(ROOT / "vehicles" / f"{name}.yaml")
    pctx = plant_context(spec)
    m, a = ca.SX.sym("m"), ca.SX.sym("a")
    rng = np.random.default_rng(3)
    for k, tank in enumerate(spec.tanks):
        ti = pctx["tank_table"][k]["table"]
        if ti < 0:
            continue
        tb = Table(pctx["tables"][ti]["ti"], [float(v) for v in pctx["tables"][ti]["td"]])
        v, d1, d2 = table_eval(tb, m, CASADI)
        f = ca.Function("f", [m], [ca.vertcat(*v, *d1, *d2)])
        g = ca.Function("g", [a, m], [correlation_damping(tb, a, m, CASADI)])
        table = gp.parameter_table(tank)
        cap = gp.capacity(tank)
        edges = [x for piece in tb.pieces for x in piece[0]]
        masses = [0.0, 1e-9 * cap, 1e-6 * cap, cap, *edges, *rng.uniform(0, cap, 40)]
        for mm in masses:
            num = table_eval(tb, float(mm))
            ref = table.evaluate(float(mm))
            for got, want in zip(num, ref, strict=True):
                assert np.array_equal(np.asarray(got), np.asarray(want)), (tank.name, mm)
            flat = np.concatenate([np.asarray(q) for q in num])
            sym = np.array(f(mm)).ravel()
            assert np.allclose(sym, flat, rtol=1e-12, atol=1e-12 * np.abs(flat).max()), mm
            for acc in (0.05, 3.0, 30.0):
                want = correlation_damping(tb, acc, float(mm))
                assert abs(float(g(acc, mm)) - want) <= 1e-12 * abs(want), (tank.name, mm, acc)


def test_loader_names_and_errors(tmp_path):
    """The loader's vectors have the manifest's names and the function's sizes; a folder
    without the function gives a one-line ModelError."""
    from slosh.runtime.core.model import ModelError

    cp = load(ROOT / "generated" / "three_tank")
    assert cp.f.size1_in(0) == len(cp.z_names) == cp.z0.size
    assert cp.f.size1_in(1) == len(cp.u_names)
    assert cp.f.size1_in(2) == len(cp.p_names) == cp.p_nominal.size
    assert cp.g.size1_out(0) == len(cp.y_names)
    assert cp.params(laws_held=1.0)[cp.index("p", "laws_held")] == 1.0
    with pytest.raises(ModelError, match="no p named"):
        cp.index("p", "nonsense")
    with pytest.raises(ModelError, match="no generated model"):
        load(tmp_path)
    (tmp_path / "manifest.json").write_text('{"name": "old"}')
    with pytest.raises(ModelError, match="regenerate"):
        load(tmp_path)
