"""`slosh optimize PROBLEM.yaml`: optimal trajectories on the whole vehicle, replayed on the
generated C plant (docs/optimal-control.md).

Transcription: direct collocation (Gauss-Legendre, degree 3: order 6) on `intervals` equal
intervals of a free final time T, over the vehicle as one CasADi function
(runtime/apps/ocp_plant.py), solved by IPOPT through CasADi with the exact Hessian. The state
is the plant state reduced to what moves: the hub (position relative to the site, attitude,
velocities), the first `modes_per_tank` slosh modes of every tank that holds liquid (the other
pendula frozen at neutral: the modes of empty tanks, which the plant holds suppressed, and the
higher modes, which carry < 1 % of the liquid of the ALINA-like tanks) and the liquid masses of
the draining tanks. Commands: throttle and TVC angles of the gimballed engine, linear between
the interval ends (first-order hold; rates bounded). Constraints: start state; throttle range,
gimbal limit and slew; body rates; every kept pendulum's rod angle psi (cos psi =
cos theta_y cos theta_z, at the interval ends and collocation points) below the bound; above
the site's horizontal plane (optionally a glide slope); touchdown at the site at the
touchdown speed along its vertical, x_S within max_tilt_deg of the vertical, body rates below
a bound.

The replay flies the command profile open loop through the generated C plant (engine "c" of
the runtime, 100 Hz fixed-step RK4, the scenario's environment and stop condition): the C
plant is the truth; its figures go to solution.json next to the optimizer's own.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np

from slosh.generator.plant import EMPTY
from slosh.generator.schema import InputError
from slosh.runtime.apps import ocp_plant
from slosh.runtime.apps.ocp_problem import OcpProblem
from slosh.runtime.core.results import write_atomic

__all__ = ["Setup", "Solution", "load_solution", "prepare", "replay", "run_problem", "solve",
           "sweep"]

FIT_LOW = 0.25  # fraction of a tank's start load down to which its tables are fitted
EXPAND_POINTS = 240  # up to this many collocation points the NLP is expanded to SX (faster
# iterations; its set-up grows faster than linearly, so larger grids stay MX over an SX body)
REPLAY_STEP = 0.01  # s: 100 Hz


# ------------------------------------------------------------------------------------------
# set-up: the scenario's start, the reduced state, the CasADi function
# ------------------------------------------------------------------------------------------
@dataclass
class Setup:
    problem: OcpProblem
    sc: object  # the Scenario (start state, vehicle, environment, stop)
    sim: object  # its Simulation (spec with loads, MCI, laws)
    plant: ocp_plant.CasadiPlant
    keep: list[int]  # z indices of the reduced state
    names: list[str]  # their names
    z_start: np.ndarray  # full plant state at the start
    t0: float  # s, the scenario's start time
    engine: object  # PropulsorSpec of the gimballed engine
    throttle: tuple[float, float]
    tvc_max: float  # rad
    modes: list[str]  # kept mode tags
    scale: np.ndarray  # per reduced state
    fr: ca.Function  # (zr, u[3]) -> dzr/dt


def _c_ns(q):
    """C_NS of q (docs/conventions.md), from q/|q| as the generated code."""
    n = ca.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    q0, q1, q2, q3 = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    return ca.vertcat(
        ca.horzcat(1 - 2 * (q2 ** 2 + q3 ** 2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)),
        ca.horzcat(2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 ** 2 + q3 ** 2), 2 * (q2 * q3 - q0 * q1)),
        ca.horzcat(2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 ** 2 + q2 ** 2)))


def prepare(problem: OcpProblem, slosh: bool | None = None) -> Setup:
    """Everything the transcription needs; `slosh=False` freezes every pendulum (the rigid
    variant's mass distribution: the liquid rigidly at the pendulum bobs' rest positions)."""
    from slosh.runtime.core.model import load_model
    from slosh.runtime.core.scenario import initial_state as scenario_initial_state
    from slosh.runtime.core.scenario import load_scenario
    from slosh.runtime.core.simulate import Simulation

    slosh = problem.slosh if slosh is None else slosh
    sc = load_scenario(problem.scenario)
    sc.gnc = None
    sim = Simulation(sc)
    mc = load_model(sc.vehicle, backend="casadi")
    spec = sim.spec
    masses0 = sim.mci.initial_masses()
    z_start = np.concatenate([scenario_initial_state(sim.model, sc, spec), masses0])
    engines = [p for p in spec.propulsion if p.kind == "engine" and p.gimbal_max > 0.0]
    if len(engines) != 1:
        raise InputError(str(problem.source), "scenario", str(problem.scenario),
                         "a vehicle with exactly one gimballed engine (the commands the "
                         f"optimizer shapes); {spec.name} has {len(engines)}")
    eng = engines[0]
    thr = problem.throttle or tuple(eng.throttle_range)
    if thr[0] <= 0.0:
        thr = (max(thr[0], 1e-3), thr[1])
    tvc_max = math.radians(problem.tvc_deg) if problem.tvc_deg is not None else eng.gimbal_max
    # the tables are fitted from the start's load down to FIT_LOW of it; the NLP keeps the
    # masses inside
    loads, ranges = {}, {}
    for k, t in enumerate(spec.tanks):
        loads[t.name] = float(masses0[k])
        if t.drains and masses0[k] > 10 * EMPTY:
            ranges[t.name] = (FIT_LOW * float(masses0[k]), float(masses0[k]))
    gammas = _start_gammas(sim, z_start)
    plant = ocp_plant.build(mc, spec, tuple(sim_plant_inputs(sim)), loads, ranges, gammas)
    liquid = {t.name for k, t in enumerate(spec.tanks) if masses0[k] > 10 * EMPTY}
    modes = [tag for tag, tank in zip(plant.mode_tags, plant.mode_tank, strict=True)
             if slosh and tank in liquid and int(tag.rsplit("_", 1)[1]) <= problem.modes_per_tank]
    keep, names = [], []
    for i, n in enumerate(plant.z_names):
        if i < 13:
            ok = True
        elif i < plant.nx:
            ok = n.split("_", 2)[2] in modes
        else:
            k = i - plant.nx
            ok = spec.tanks[k].drains and masses0[k] > 10 * EMPTY
        if ok:
            keep.append(i)
            names.append(n)
    scale = np.array([_scale(n) for n in names])
    fr = _reduced_function(plant, keep, z_start, problem)
    return Setup(problem, sc, sim, plant, keep, names, z_start, float(sc.t0), eng, thr,
                 tvc_max, modes, scale, fr)


def sim_plant_inputs(sim) -> tuple[str, ...]:
    return tuple(sim.model.manifest["plant"]["inputs"])


def _start_gammas(sim, z_start: np.ndarray) -> dict[str, float]:
    """Damping ratio per mode at the start: fixed values of the vehicle/scenario, else the
    smooth-wall correlation at the start's liquid masses and a_x = full thrust / mass (the
    correlation varies like a^(-1/4): over the throttle range within ~35 %; the damping is
    ~0.5 % of critical, so this is small against the replay's other differences)."""
    m = sim.model
    masses = z_start[m.nx:]
    eng = next(p for p in sim.spec.propulsion if p.kind == "engine")
    mass = sim.mci.params(masses, np.zeros(len(masses)))
    total = float(mass[m.index("p", "m_dry")]) + sum(
        float(mass[i]) for i, n in enumerate(m.params) if n.startswith(("m0_", "m_")))
    a = eng.thrust * 0.7 / total
    out = {}
    for j, md in enumerate(sim.modes):
        g = sim._gamma_fixed[j]
        out[md.tag] = float(g) if g is not None else float(
            sim.mci.correlation_damping(md.tank, a, masses))
    return out


def _scale(name: str) -> float:
    """Typical magnitude of a reduced state (variable scaling for IPOPT)."""
    if name.startswith("r_SN_N"):
        return 1000.0
    if name.startswith("q_SN"):
        return 1.0
    if name.startswith("v_SN_S"):
        return 30.0
    if name.startswith("omega"):
        return 0.05
    if name.startswith("theta"):
        return 0.05
    if name.startswith("dtheta"):
        return 0.1
    return 30.0  # liquid masses [kg]


def _reduced_function(plant, keep, z_start, problem: OcpProblem) -> ca.Function:
    """dzr/dt of the reduced state (position relative to the site) for the commands
    (throttle, tvc_y, tvc_z); frozen pendula at neutral, gravity from the position."""
    zr = ca.SX.sym("zr", len(keep))
    uc = ca.SX.sym("uc", 3)
    zf = [ca.SX(float(v)) for v in z_start]
    for i, n in enumerate(plant.z_names):
        if "theta" in n:
            zf[i] = ca.SX(0.0)
    for j, i in enumerate(keep):
        zf[i] = zr[j]
    site = ca.DM(problem.site_N)
    for c in range(3):
        zf[c] = zr[c] + site[c]
    zfull = ca.vertcat(*zf)
    uf = [ca.SX(0.0)] * len(plant.u_names)
    eng = None
    for n in plant.u_names:
        if n.startswith("tvc_y_"):
            eng = n[len("tvc_y_"):]
    uf[plant.index("u", f"throttle_{eng}")] = uc[0]
    uf[plant.index("u", f"tvc_y_{eng}")] = uc[1]
    uf[plant.index("u", f"tvc_z_{eng}")] = uc[2]
    r = zfull[0:3]
    if problem.gravity_mu is not None:
        g = -problem.gravity_mu * r / (ca.sumsqr(r) ** 1.5)
    else:
        g = ca.DM(problem.gravity_N)
    for j, c in enumerate("xyz"):
        uf[plant.index("u", f"g_N_{c}")] = g[j]
    dz = plant.f(zfull, ca.vertcat(*uf), ca.DM(plant.p_nominal))
    return ca.Function("fr", [zr, uc], [dz[keep]], ["zr", "u"], ["dzr"])


# ------------------------------------------------------------------------------------------
# transcription and solution
# ------------------------------------------------------------------------------------------
@dataclass
class Solution:
    t: np.ndarray  # s from the start, interval ends (N + 1)
    z: np.ndarray  # (N + 1, n) reduced state at the interval ends (position relative to site)
    u: np.ndarray  # (N + 1, 3) throttle, tvc_y, tvc_z [rad] at the interval ends (linear between)
    T: float
    tc: np.ndarray  # times of the collocation points
    zc: np.ndarray  # reduced state at the collocation points
    fuel_kg: float
    converged: bool
    status: str
    iterations: int
    kkt: dict
    wall_s: float
    objective: float
    max_pendulum_deg: float
    names: list[str] = field(default_factory=list)
    grid: dict = field(default_factory=dict)
    coarse: dict | None = None

    def command(self, t: float) -> np.ndarray:
        """The commands at time t [s from the start] (linear between interval ends, held
        after T)."""
        return np.array([np.interp(t, self.t, self.u[:, j]) for j in range(3)])


def _collocation(degree: int):
    tau = np.append(0.0, ca.collocation_points(degree, "legendre"))
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    for j in range(degree + 1):
        p = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        dp = np.polyder(p)
        for r in range(degree + 1):
            C[j, r] = dp(tau[r])
    return tau, C, D


def _psi_cos(setup: Setup, Z):
    """cos psi = cos theta_y cos theta_z of every kept mode (rows), for columns of states."""
    rows = []
    for tag in setup.modes:
        iy = setup.names.index(f"theta_y_{tag}")
        iz = setup.names.index(f"theta_z_{tag}")
        rows.append(ca.cos(Z[iy, :]) * ca.cos(Z[iz, :]))
    return ca.vertcat(*rows) if rows else None


def solve(setup: Setup, guess: dict | None = None, verbose: bool = False) -> Solution:
    """Transcribe and solve the problem; `guess`: {"T": s, "t": times, "z": reduced states,
    "u": commands} (e.g. from a recorded flight or another solution). With
    grid.coarse_intervals, first on that coarse grid (degree 3), then on the problem's grid
    from the coarse solution (the iterations on the fine grid are the expensive ones)."""
    pr = setup.problem
    if pr.coarse_intervals:
        coarse = _solve_grid(setup, guess, verbose, pr.coarse_intervals, 3)
        print(f"  coarse grid ({pr.coarse_intervals} intervals): {coarse.status}, "
              f"{coarse.iterations} iterations, {coarse.wall_s:.0f} s, fuel "
              f"{coarse.fuel_kg:.2f} kg, T {coarse.T:.1f} s", flush=True)
        guess = {"T": coarse.T, "t": coarse.t, "z": coarse.z, "u": coarse.u}
        sol = _solve_grid(setup, guess, verbose, pr.intervals, pr.degree)
        sol.iterations += coarse.iterations
        sol.wall_s += coarse.wall_s
        sol.coarse = {"intervals": pr.coarse_intervals, "status": coarse.status,
                      "iterations": coarse.iterations, "fuel_kg": coarse.fuel_kg,
                      "solve_seconds": coarse.wall_s}
        return sol
    return _solve_grid(setup, guess, verbose, pr.intervals, pr.degree)


def _solve_grid(setup: Setup, guess, verbose: bool, N: int, d: int) -> Solution:
    pr = setup.problem
    n = len(setup.keep)
    t_setup = time.perf_counter()
    tau, C, D = _collocation(d)
    S = ca.DM(setup.scale)
    Zs = ca.MX.sym("Z", n, N + 1)
    Cs = [ca.MX.sym(f"C{j}", n, N) for j in range(1, d + 1)]
    U = ca.MX.sym("U", 3, N + 1)
    Ts = ca.MX.sym("T")
    T = 100.0 * Ts
    h = T / N
    rep = lambda A, k: ca.repmat(A, 1, k)  # noqa: E731
    Z = rep(S, N + 1) * Zs
    Xc = [rep(S, N) * c for c in Cs]
    Ucol = [(1 - tau[j]) * U[:, :-1] + tau[j] * U[:, 1:] for j in range(1, d + 1)]
    F = setup.fr.map(N * d)
    dX = F(ca.horzcat(*Xc), ca.horzcat(*Ucol))
    g, lbg, ubg = [], [], []

    def add(expr, lo, hi):
        expr = ca.vec(expr)
        g.append(expr)
        lbg.append(np.full(expr.shape[0], lo))
        ubg.append(np.full(expr.shape[0], hi))

    Xs = [Z[:, :-1]] + Xc
    for j in range(1, d + 1):
        xp = C[0, j] * Xs[0]
        for r in range(1, d + 1):
            xp = xp + C[r, j] * Xs[r]
        fj = dX[:, (j - 1) * N: j * N]
        add((h * fj - xp) / rep(S, N), 0.0, 0.0)
    xe = D[0] * Xs[0]
    for r in range(1, d + 1):
        xe = xe + D[r] * Xs[r]
    add((Z[:, 1:] - xe) / rep(S, N), 0.0, 0.0)
    # path constraints
    idx = {nm: i for i, nm in enumerate(setup.names)}
    site = np.asarray(pr.site_N, dtype=float)
    up = _up(pr)
    r_rel = Z[0:3, :]
    alt = ca.mtimes(ca.DM(up).T, r_rel)
    add(alt[:, :-1], 0.0, ca.inf)
    if pr.glide_slope_deg is not None:
        horiz = r_rel - ca.mtimes(ca.DM(up), alt)
        hn = ca.sqrt(ca.sum1(horiz ** 2) + 1e-6)
        add(alt[:, :-1] - math.tan(math.radians(pr.glide_slope_deg)) * hn[:, :-1], 0.0, ca.inf)
    if pr.pendulum_deg is not None and setup.modes:
        cb = math.cos(math.radians(pr.pendulum_deg))
        add(_psi_cos(setup, Z), cb, ca.inf)
        for c in Xc:
            add(_psi_cos(setup, c), cb, ca.inf)
    du = U[:, 1:] - U[:, :-1]
    rates = ca.DM([pr.throttle_rate, math.radians(pr.tvc_rate_deg_s),
                   math.radians(pr.tvc_rate_deg_s)])
    add(du - rep(rates, N) * h, -ca.inf, 0.0)
    add(du + rep(rates, N) * h, 0.0, ca.inf)
    # touchdown
    zN = Z[:, -1]
    Cn = _c_ns(zN[3:7])
    add(zN[0:3], 0.0, 0.0)
    v_N = ca.mtimes(Cn, zN[7:10])
    add(v_N + pr.touchdown_speed * ca.DM(up), 0.0, 0.0)
    add(ca.mtimes(ca.DM(up).T, Cn[:, 0]), math.cos(math.radians(pr.max_tilt_deg)), ca.inf)
    # bounds
    nz_all = n * (N + 1)
    lbz = -np.inf * np.ones((n, N + 1))
    ubz = np.inf * np.ones((n, N + 1))
    zr0 = setup.z_start[setup.keep].copy()
    zr0[0:3] -= site
    lbz[:, 0] = ubz[:, 0] = zr0 / setup.scale
    w_max = math.radians(pr.rate_deg_s)
    wf = math.radians(pr.max_final_rate_deg_s)
    for c in range(3):
        i = idx[f"omega_SN_S_{'xyz'[c]}"]
        lbz[i, 1:] = -w_max / setup.scale[i]
        ubz[i, 1:] = w_max / setup.scale[i]
        lbz[i, -1] = -wf / setup.scale[i]
        ubz[i, -1] = wf / setup.scale[i]
    im = [i for i, nm in enumerate(setup.names) if nm.startswith("m_liq_")]
    for i in im:  # within the tables' fit
        lbz[i, 1:] = setup.plant.fit_range[setup.names[i][len("m_liq_"):]][0] / setup.scale[i]
    lbu = np.tile(np.array([[setup.throttle[0]], [-setup.tvc_max], [-setup.tvc_max]]), N + 1)
    ubu = np.tile(np.array([[setup.throttle[1]], [setup.tvc_max], [setup.tvc_max]]), N + 1)
    lbc = np.tile(lbz[:, 1:], d)
    ubc = np.tile(ubz[:, 1:], d)
    lbc[:, :] = np.where(np.isfinite(lbc), lbc, -np.inf)
    # objective
    fuel = ca.sum1(Z[im, 0] - Z[im, -1]) if im else ca.MX(0.0)
    J = pr.w_propellant * fuel + pr.w_time * T
    if pr.w_smooth > 0.0:
        unit = ca.DM([1.0, setup.tvc_max, setup.tvc_max])
        J = J + pr.w_smooth * ca.sumsqr(du / rep(unit, N)) / h * (1.0 / N) * T
    w = ca.veccat(Zs, *Cs, U, Ts)
    nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}
    opts = {"ipopt.tol": pr.tol, "ipopt.max_iter": pr.max_iter,
            "ipopt.print_level": 5 if verbose else 0, "print_time": False,
            "ipopt.hessian_approximation": pr.hessian, "expand": N * d <= EXPAND_POINTS,
            "ipopt.linear_solver": "mumps", "ipopt.sb": "yes",
            # stop on a plateau: 5 iterations below 100x the tolerance (status "Solved To
            # Acceptable Level", reported as such)
            "ipopt.acceptable_tol": 100.0 * pr.tol, "ipopt.acceptable_iter": 5}
    solver = ca.nlpsol("ocp", "ipopt", nlp, opts)
    T_lo, T_hi = pr.duration
    w0 = _initial_guess(setup, guess, N, tau, zr0, d)
    lbw = np.concatenate([lbz.ravel(order="F"), lbc.ravel(order="F"), lbu.ravel(order="F"),
                          [T_lo / 100.0]])
    ubw = np.concatenate([ubz.ravel(order="F"), ubc.ravel(order="F"), ubu.ravel(order="F"),
                          [T_hi / 100.0]])
    assert lbw.size == w.shape[0] == nz_all + n * N * d + 3 * (N + 1) + 1
    w0 = np.clip(w0, np.where(np.isfinite(lbw), lbw, -1e20), np.where(np.isfinite(ubw), ubw,
                                                                        1e20))
    setup_s = time.perf_counter() - t_setup
    t_wall = time.perf_counter()
    res = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    wall = time.perf_counter() - t_wall
    st = solver.stats()
    wv = np.array(res["x"]).ravel()
    k = 0
    Zv = wv[k:k + nz_all].reshape((n, N + 1), order="F") * setup.scale[:, None]
    k += nz_all
    Cv = wv[k:k + n * N * d].reshape((n, N * d), order="F")
    k += n * N * d
    Uv = wv[k:k + 3 * (N + 1)].reshape((3, N + 1), order="F")
    Tv = float(wv[-1] * 100.0)
    zc = np.concatenate([Cv[:, j * N:(j + 1) * N] * setup.scale[:, None] for j in range(d)],
                        axis=1)
    tnodes = np.linspace(0.0, Tv, N + 1)
    tc = np.concatenate([tnodes[:-1] + tau[j] * Tv / N for j in range(1, d + 1)])
    order = np.argsort(tc)
    fuel_v = float(np.sum(Zv[im, 0] - Zv[im, -1])) if im else 0.0
    psi = _max_psi_deg(setup, np.concatenate([Zv, zc], axis=1))
    kkt = _kkt(solver, res, st, lbw, ubw, np.concatenate(lbg), np.concatenate(ubg), nlp)
    return Solution(tnodes, Zv.T, Uv.T, Tv, tc[order], zc[:, order].T, fuel_v,
                    bool(st["success"]), str(st["return_status"]), int(st["iter_count"]), kkt,
                    wall + setup_s, float(res["f"]), psi, list(setup.names),
                    grid={"intervals": N, "degree": d, "setup_seconds": setup_s})


def _up(pr: OcpProblem) -> np.ndarray:
    """The site's vertical: radial for central gravity, against uniform gravity."""
    if pr.gravity_mu is not None:
        site = np.asarray(pr.site_N, dtype=float)
        return site / np.linalg.norm(site)
    g = np.asarray(pr.gravity_N, dtype=float)
    return -g / max(float(np.linalg.norm(g)), 1e-300)


def _max_psi_deg(setup: Setup, Z: np.ndarray) -> float:
    best = 0.0
    for tag in setup.modes:
        iy = setup.names.index(f"theta_y_{tag}")
        iz = setup.names.index(f"theta_z_{tag}")
        c = np.clip(np.cos(Z[iy]) * np.cos(Z[iz]), -1.0, 1.0)
        best = max(best, float(np.degrees(np.max(np.arccos(c)))))
    return best


def _kkt(solver, res, st, lbw, ubw, lbg, ubg, nlp) -> dict:
    """KKT residuals at the returned point, recomputed from CasADi's gradients (not taken on
    trust from IPOPT's log): stationarity |grad f + J^T lam_g + lam_x|_inf, primal
    infeasibility (constraints and bounds), complementarity; and IPOPT's own final figures."""
    x = np.array(res["x"]).ravel()
    lam_g = np.array(res["lam_g"]).ravel()
    lam_x = np.array(res["lam_x"]).ravel()
    xs, gs = nlp["x"], nlp["g"]
    fj = ca.Function("kkt", [xs], [nlp["f"], ca.gradient(nlp["f"], xs), gs,
                                   ca.jacobian(gs, xs)])
    f, gf, gv, Jg = fj(x)
    gf = np.array(gf).ravel()
    gv = np.array(gv).ravel()
    stat = gf + np.array(Jg.T @ ca.DM(lam_g)).ravel() + lam_x
    viol_g = np.maximum(np.maximum(lbg - gv, gv - ubg), 0.0)
    viol_x = np.maximum(np.maximum(lbw - x, x - ubw), 0.0)
    scale = max(1.0, float(np.max(np.abs(lam_g), initial=0.0)))
    out = {"stationarity": float(np.max(np.abs(stat))),
           "stationarity_scaled": float(np.max(np.abs(stat))) / scale,
           "primal_infeasibility": float(max(np.max(viol_g, initial=0.0),
                                             np.max(viol_x, initial=0.0))),
           "lambda_max": float(np.max(np.abs(lam_g), initial=0.0))}
    it = st.get("iterations") or {}
    for key in ("inf_pr", "inf_du"):
        if it.get(key):
            out[f"ipopt_{key}"] = float(it[key][-1])
    return out


def _initial_guess(setup: Setup, guess, N: int, tau, zr0, d: int) -> np.ndarray:
    pr = setup.problem
    n = len(setup.keep)
    if guess is None:  # straight line to the site, hover throttle
        T = 0.5 * (pr.duration[0] + pr.duration[1])
        tt = np.linspace(0.0, 1.0, N + 1)
        Zg = np.outer(1.0 - tt, zr0) + np.outer(tt, zr0 * np.array(
            [0.0 if nm.startswith("r_SN_N") else 1.0 for nm in setup.names]))
        Ug = np.tile([0.6, 0.0, 0.0], (N + 1, 1))
        tg = tt * T
    else:
        T = float(guess["T"])
        tg = np.asarray(guess["t"], dtype=float)
        Zg = np.asarray(guess["z"], dtype=float)
        Ug = np.asarray(guess["u"], dtype=float)
    tn = np.linspace(0.0, T, N + 1)

    def at(times):
        return np.array([[np.interp(t, tg * (T / tg[-1]), Zg[:, i]) for i in range(n)]
                         for t in times])

    zn = at(tn) / setup.scale
    zc = [at(tn[:-1] + tau[j] * T / N) / setup.scale for j in range(1, d + 1)]
    un = np.array([[np.interp(t, tg * (T / tg[-1]), Ug[:, i]) for i in range(3)] for t in tn])
    return np.concatenate([zn.ravel(), *[c.ravel() for c in zc], un.ravel(), [T / 100.0]])


def guess_from_flight(setup: Setup, res) -> dict:
    """Initial guess from a recorded flight (runtime Results): states at its samples,
    throttle from the total thrust (the results hold no gimbal angles: TVC 0)."""
    t = res.time - res.time[0]
    X = res.X
    ch = res.channels()
    nx = setup.plant.nx
    z = np.zeros((t.size, len(setup.keep)))
    for j, i in enumerate(setup.keep):
        if i < nx:
            z[:, j] = X[:, i]
        else:
            z[:, j] = ch[setup.plant.z_names[i]]
    z[:, 0:3] -= np.asarray(setup.problem.site_N)
    thr = np.clip(ch["thrust_total"] / setup.engine.thrust, *setup.throttle)
    u = np.column_stack([thr, np.zeros_like(thr), np.zeros_like(thr)])  # TVC: left to IPOPT
    return {"T": float(t[-1]), "t": t, "z": z, "u": u}


def guess_from_scenario(setup: Setup):
    """The scenario flown with its own GNC (the recorded flight of the warm start)."""
    from slosh.runtime.core.scenario import load_scenario
    from slosh.runtime.core.simulate import run

    sc = load_scenario(setup.problem.scenario)
    return guess_from_flight(setup, run(sc))


# ------------------------------------------------------------------------------------------
# replay on the generated C plant
# ------------------------------------------------------------------------------------------
class _Playback:
    """A 'GNC' that plays the command profile back (updates every REPLAY_STEP; the value at
    the middle of the step, which the plant then holds over it)."""

    def __init__(self, sol: Solution, t0: float, engine: str):
        self.sol, self.t0, self.engine = sol, t0, engine

    def __call__(self, t: float, view) -> dict:
        u = self.sol.command(t - self.t0 + 0.5 * REPLAY_STEP)
        return {"throttle": {self.engine: float(u[0])},
                "tvc": {self.engine: (float(u[1]), float(u[2]))}}


def replay(setup: Setup, sol: Solution, scenario_path: Path | None = None) -> tuple[dict, object]:
    """Fly the commands open loop through the generated C plant (the runtime's engine "c",
    100 Hz, the scenario's environment and stop condition; after T the last command held,
    for at most 10 s). Returns (figures, Results)."""
    from slosh.runtime.core.scenario import load_scenario, set_engine
    from slosh.runtime.core.simulate import Simulation

    pr = setup.problem
    sc = load_scenario(scenario_path or pr.scenario)
    set_engine(sc, "c")
    sc.step = REPLAY_STEP
    sc.sample_every = 1
    sc.duration = sol.T + 10.0
    sc.gnc_rate = 1.0 / REPLAY_STEP
    play = _Playback(sol, float(sc.t0), setup.engine.name)
    sc.gnc = lambda model, spec, options: play
    sc.gnc_options = {}
    sim = Simulation(sc)
    res = sim.run()
    return replay_figures(setup, sol, sim, res), res


def replay_figures(setup: Setup, sol: Solution, sim, res) -> dict:
    pr = setup.problem
    t = res.time - res.time[0]
    X = res.X
    site = np.asarray(pr.site_N, dtype=float)
    r = X[-1, 0:3]
    q = X[-1, 3:7] / np.linalg.norm(X[-1, 3:7])
    C = np.array(ca.DM(_c_ns(ca.DM(q))))
    v_N = C @ X[-1, 7:10]
    up = _up(pr)
    monitor = sim.laws.monitor
    tags = [md.tag for md in sim.modes]
    psi_all = {tag: math.degrees(float(v)) for tag, v in zip(tags, monitor.max_psi,
                                                               strict=True)}
    psi_kept = max((psi_all[t_] for t_ in setup.modes), default=0.0)
    psi_max = max(psi_all.values(), default=0.0)
    stopped = bool(res.info.get("stopped"))
    tilt = math.degrees(math.acos(min(1.0, float(C[:, 0] @ up))))
    w = X[:, 10:13]
    violations = {
        "pendulum_deg": (max(0.0, psi_max - pr.pendulum_deg)
                         if pr.pendulum_deg is not None else 0.0),
        "body_rate_deg_s": max(0.0, math.degrees(float(np.max(np.abs(w)))) - pr.rate_deg_s),
        "touchdown_tilt_deg": max(0.0, tilt - pr.max_tilt_deg),
        "touchdown_rate_deg_s": max(0.0, math.degrees(float(np.max(np.abs(w[-1]))))
                                    - pr.max_final_rate_deg_s),
    }
    # trajectory agreement at the optimizer's interval ends before touchdown
    idx = {nm: i for i, nm in enumerate(setup.names)}
    ok = sol.t <= t[-1]
    rep_r = np.column_stack([np.interp(sol.t[ok], t, X[:, c]) for c in range(3)]) - site
    pos_dev = float(np.max(np.linalg.norm(rep_r - sol.z[ok, 0:3], axis=1)))
    ang_dev = 0.0
    for tag in setup.modes:
        for a in ("y", "z"):
            i_m = setup.plant.z_names.index(f"theta_{a}_{tag}")
            rep_a = np.interp(sol.t[ok], t, X[:, i_m])
            dev = np.abs(rep_a - sol.z[ok, idx[f"theta_{a}_{tag}"]])
            ang_dev = max(ang_dev, float(np.max(dev)))
    return {
        "touched_down": stopped,
        "touchdown_time_s": float(t[-1]),
        "touchdown_position_error_m": float(np.linalg.norm(r - site)),
        "touchdown_speed_m_s": float(np.linalg.norm(v_N)),
        "touchdown_tilt_deg": tilt,
        "max_pendulum_deg": psi_max,
        "max_pendulum_deg_kept_modes": psi_kept,
        "max_pendulum_deg_per_mode": psi_all,
        "max_constraint_violation": max(violations.values()),
        "constraint_violation": violations,
        "fuel_kg": float(np.sum(res.e[0][:len(sim.spec.tanks)]) -
                         np.sum(res.e[-1][:len(sim.spec.tanks)])) if res.extra_names else None,
        "max_position_deviation_m": pos_dev,
        "max_pendulum_angle_deviation_deg": math.degrees(ang_dev),
    }


# ------------------------------------------------------------------------------------------
# integration error of the transcription (for the verification tests and solution.json)
# ------------------------------------------------------------------------------------------
def integration_check(setup: Setup, sol: Solution, step: float = 0.01) -> dict:
    """The commands integrated on the transcription's own model with RK4 at `step` (fine
    against the collocation): the largest deviation of the optimizer's interval-end states
    from it, i.e. the transcription's integration error (position [m], pendulum angle
    [deg])."""
    fr = setup.fr
    nsteps = int(math.ceil(sol.T / step))
    h = sol.T / nsteps
    z = sol.z[0].copy()
    idx = {nm: i for i, nm in enumerate(setup.names)}
    ang = [idx[f"theta_{a}_{tag}"] for tag in setup.modes for a in ("y", "z")]
    F = fr.map(1)
    out_t, out_z = [0.0], [z.copy()]
    for k in range(nsteps):
        t = k * h
        u0, um, u1 = sol.command(t), sol.command(t + 0.5 * h), sol.command(t + h)
        k1 = np.array(F(z, u0)).ravel()
        k2 = np.array(F(z + 0.5 * h * k1, um)).ravel()
        k3 = np.array(F(z + 0.5 * h * k2, um)).ravel()
        k4 = np.array(F(z + h * k3, u1)).ravel()
        z = z + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out_t.append(t + h)
        out_z.append(z.copy())
    tt, zz = np.array(out_t), np.array(out_z)
    ref = np.column_stack([np.interp(sol.t, tt, zz[:, i]) for i in range(zz.shape[1])])
    dz = ref - sol.z
    return {"position_m": float(np.max(np.linalg.norm(dz[:, 0:3], axis=1))),
            "velocity_m_s": float(np.max(np.abs(dz[:, 7:10]))),
            "pendulum_deg": float(np.degrees(np.max(np.abs(dz[:, ang])))) if ang else 0.0,
            "step_s": h}


# ------------------------------------------------------------------------------------------
# outputs and the command line
# ------------------------------------------------------------------------------------------
def _solution_figures(sol: Solution) -> dict:
    return {"converged": sol.converged, "status": sol.status, "iterations": sol.iterations,
            "solve_seconds": sol.wall_s, "grid": sol.grid, "coarse": sol.coarse,
            "duration_s": sol.T, "fuel_kg": sol.fuel_kg,
            "objective": sol.objective, "max_pendulum_deg": sol.max_pendulum_deg,
            "kkt": sol.kkt}


def write_outputs(out: Path, setup: Setup, sol: Solution, summary: dict, rep_res=None) -> list:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    arrays = {"t": sol.t, "z": sol.z, "u": sol.u, "tc": sol.tc, "zc": sol.zc,
              "names": np.array(setup.names), "u_names": np.array(
                  ["throttle", "tvc_y_rad", "tvc_z_rad"])}
    if rep_res is not None:
        arrays["replay_t"] = rep_res.time - rep_res.time[0]
        arrays["replay_x"] = rep_res.X
        arrays["replay_x_names"] = np.array(rep_res.state_names)
    write_atomic(out / "trajectory.npz", lambda f: np.savez_compressed(f, **arrays))
    written.append(out / "trajectory.npz")
    rows = [["t_s", *setup.names, "throttle", "tvc_y_rad", "tvc_z_rad"]]
    for k in range(sol.t.size):
        z = sol.z[k].copy()
        z[0:3] += np.asarray(setup.problem.site_N)
        rows.append([f"{sol.t[k]:.6f}", *(f"{v:.10g}" for v in z),
                     *(f"{v:.10g}" for v in sol.u[k])])
    write_atomic(out / "trajectory.csv",
                 lambda f: csv.writer(f, lineterminator="\n").writerows(rows), text=True)
    written.append(out / "trajectory.csv")
    write_atomic(out / "solution.json",
                 lambda f: f.write(json.dumps(summary, indent=2) + "\n"), text=True)
    written.append(out / "solution.json")
    return written


def figure(path: Path, setup: Setup, sol: Solution, rep_res, rigid=None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    site = np.asarray(setup.problem.site_N)
    up = _up(setup.problem)
    alt = sol.z[:, 0:3] @ up
    down = np.linalg.norm(sol.z[:, 0:3] - np.outer(alt, up), axis=1)
    ax[0, 0].plot(down, alt, label="optimizer")
    if rep_res is not None:
        X = rep_res.X
        rr = X[:, 0:3] - site
        ra = rr @ up
        ax[0, 0].plot(np.linalg.norm(rr - np.outer(ra, up), axis=1), ra, "--",
                      label="C plant replay")
    ax[0, 0].set_xlabel("distance to site [m]")
    ax[0, 0].set_ylabel("altitude above site [m]")
    ax[0, 0].legend()
    ax[0, 1].plot(sol.t, sol.u[:, 0], label="throttle")
    ax2 = ax[0, 1].twinx()
    ax2.plot(sol.t, np.degrees(sol.u[:, 1]), "C1", label="tvc_y")
    ax2.plot(sol.t, np.degrees(sol.u[:, 2]), "C2", label="tvc_z")
    ax2.set_ylabel("TVC [deg]")
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("throttle")
    ax[0, 1].legend(loc="upper left")
    ax2.legend(loc="upper right")
    idx = {nm: i for i, nm in enumerate(setup.names)}
    for tag in setup.modes:
        psi = np.degrees(np.arccos(np.clip(np.cos(sol.z[:, idx[f"theta_y_{tag}"]]) * np.cos(
            sol.z[:, idx[f"theta_z_{tag}"]]), -1, 1)))
        ax[1, 0].plot(sol.t, psi, label=f"{tag} optimizer")
    if rep_res is not None:
        t = rep_res.time - rep_res.time[0]
        for tag in setup.modes:
            ty = rep_res.channels()[f"theta_y_{tag}"]
            tz = rep_res.channels()[f"theta_z_{tag}"]
            ax[1, 0].plot(t, np.degrees(np.arccos(np.clip(np.cos(ty) * np.cos(tz), -1, 1))),
                          ":", lw=0.8, label=f"{tag} replay")
    if setup.problem.pendulum_deg is not None:
        ax[1, 0].axhline(setup.problem.pendulum_deg, color="k", lw=0.8)
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].set_ylabel("pendulum angle psi [deg]")
    ax[1, 0].legend(fontsize=6, ncol=2)
    im = [i for i, nm in enumerate(setup.names) if nm.startswith("m_liq_")]
    ax[1, 1].plot(sol.t, np.sum(sol.z[:, im], axis=1), label="slosh-aware")
    if rigid is not None:
        ax[1, 1].plot(rigid.t, np.sum(rigid.z[:, im], axis=1) if rigid.z.shape[1] == len(
            setup.names) else np.sum(rigid.z[:, -len(im):], axis=1), "--", label="rigid")
    ax[1, 1].set_xlabel("t [s]")
    ax[1, 1].set_ylabel("liquid left [kg]")
    ax[1, 1].legend()
    fig.suptitle(f"{setup.problem.name}: fuel {sol.fuel_kg:.1f} kg, T = {sol.T:.1f} s")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_problem(problem: OcpProblem, verbose: bool = False, rigid: bool = True,
                guess=None, log=print) -> dict:
    """Solve, replay, (rigid: solve the rigid variant and replay it on the slosh plant);
    returns the solution.json content and the pieces."""
    setup = prepare(problem)
    rsetup = rsol = None
    if rigid or problem.warm_start == "rigid":
        rsetup = prepare(problem, slosh=False)
    if guess is None and problem.warm_start in ("scenario", "rigid"):
        log("warm start: flying the scenario with its own GNC")
        guess = guess_from_scenario(setup)
    if problem.warm_start == "rigid":  # the rigid variant from the flight, then from it
        rsol = solve(rsetup, {**guess, "z": _project_flight(guess, setup, rsetup)}, verbose)
        log(f"  rigid: {rsol.status}, fuel {rsol.fuel_kg:.2f} kg, T {rsol.T:.1f} s")
        guess = {"T": rsol.T, "t": rsol.t, "z": _project(rsol, rsetup, setup), "u": rsol.u}
    log(f"solving: {len(setup.names)} states, {problem.intervals} intervals, modes "
        f"{', '.join(setup.modes) or 'none'}")
    sol = solve(setup, guess, verbose)
    log(f"  {sol.status} in {sol.iterations} iterations, {sol.wall_s:.1f} s: fuel "
        f"{sol.fuel_kg:.2f} kg, T {sol.T:.1f} s, max pendulum {sol.max_pendulum_deg:.2f} deg")
    rep, rep_res = replay(setup, sol)
    summary = {"problem": problem.name, **_solution_figures(sol),
               "warm_start": problem.warm_start,
               "integration_error": integration_check(setup, sol),
               "model": {"states": setup.names, "modes": setup.modes,
                         "table_fit_error_max": max(setup.plant.fit_error.values(),
                                                    default=0.0)},
               "replay": rep}
    log(f"  replay: touchdown error {rep['touchdown_position_error_m']:.2f} m, speed "
        f"{rep['touchdown_speed_m_s']:.2f} m/s, max pendulum {rep['max_pendulum_deg']:.2f} deg")
    pieces = {"setup": setup, "sol": sol, "replay_res": rep_res}
    if rigid:
        if rsol is None:
            rguess = {"T": sol.T, "t": sol.t, "z": _project(sol, setup, rsetup), "u": sol.u}
            rsol = solve(rsetup, rguess, verbose)
            log(f"  rigid: {rsol.status}, fuel {rsol.fuel_kg:.2f} kg, T {rsol.T:.1f} s")
        rrep, _ = replay(setup, _lift(rsol, rsetup, setup))
        summary["rigid"] = {**_solution_figures(rsol), "replay": rrep}
        pieces["rigid"] = rsol
        log(f"  rigid replayed on the slosh plant: touchdown error "
            f"{rrep['touchdown_position_error_m']:.2f} m, max pendulum "
            f"{rrep['max_pendulum_deg']:.2f} deg")
    pieces["summary"] = summary
    return pieces


def _project_flight(guess: dict, src: Setup, dst: Setup) -> np.ndarray:
    """A guess's states (over src's names) on dst's names."""
    return np.column_stack([guess["z"][:, src.names.index(nm)] for nm in dst.names])


def _project(sol: Solution, src: Setup, dst: Setup) -> np.ndarray:
    """States of `sol` (over src's names) on dst's names (missing ones: 0)."""
    out = np.zeros((sol.z.shape[0], len(dst.names)))
    for j, nm in enumerate(dst.names):
        if nm in src.names:
            out[:, j] = sol.z[:, src.names.index(nm)]
    return out


def _lift(sol: Solution, src: Setup, dst: Setup) -> Solution:
    """`sol` expressed on dst's names (frozen pendula at 0), for the replay's comparison."""
    z = _project(sol, src, dst)
    zc = np.zeros((sol.zc.shape[0], len(dst.names)))
    for j, nm in enumerate(dst.names):
        if nm in src.names:
            zc[:, j] = sol.zc[:, src.names.index(nm)]
    return replace(sol, z=z, zc=zc, names=list(dst.names))


def load_solution(path: Path) -> Solution:
    """The optimizer's trajectory back from its trajectory.npz (for the MPC's reference)."""
    d = np.load(path)
    t, z, u = d["t"], d["z"], d["u"]
    return Solution(t, z, u, float(t[-1]), d["tc"], d["zc"], float("nan"), True, "loaded", 0,
                    {}, 0.0, float("nan"), float("nan"), [str(n) for n in d["names"]])


def sweep(problem: OcpProblem, args, out: Path) -> int:
    """The fuel price of a pendulum bound: one solve per bound (each warm-started from the
    previous), replayed; a table (sweep.json, sweep.csv) and a Pareto figure."""
    bounds = [float(b) for b in args.sweep.split(",")]
    rows = []
    guess = None
    setup0 = prepare(problem)
    if problem.warm_start == "scenario":
        guess = guess_from_scenario(setup0)
    for b in bounds:
        pr = problem.with_bound(b)
        setup = prepare(pr)
        sol = solve(setup, guess, args.verbose)
        rep, _ = replay(setup, sol)
        rows.append({"bound_deg": b, "converged": sol.converged, "fuel_kg": sol.fuel_kg,
                     "duration_s": sol.T, "max_pendulum_deg": sol.max_pendulum_deg,
                     "solve_seconds": sol.wall_s,
                     "replay_max_pendulum_deg": rep["max_pendulum_deg"],
                     "replay_touchdown_position_error_m": rep["touchdown_position_error_m"],
                     "replay_touchdown_speed_m_s": rep["touchdown_speed_m_s"]})
        print(f"  bound {b:g} deg: {sol.status}, fuel {sol.fuel_kg:.2f} kg, T {sol.T:.1f} s, "
              f"replay max pendulum {rep['max_pendulum_deg']:.2f} deg")
        if sol.converged:
            guess = {"T": sol.T, "t": sol.t, "z": sol.z, "u": sol.u}
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(rows, indent=2) + "\n")
    with open(out / "sweep.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r["bound_deg"] for r in rows], [r["fuel_kg"] for r in rows], "o-")
    ax.set_xlabel("pendulum bound [deg]")
    ax.set_ylabel("minimum propellant [kg]")
    ax.set_title(f"{problem.name}: the fuel price of a pendulum bound")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "pareto.png", dpi=110)
    plt.close(fig)
    for p in ("sweep.json", "sweep.csv", "pareto.png"):
        print(f"  wrote {out / p}")
    return 0 if all(r["converged"] for r in rows) else 1
