"""Nonlinear MPC in the loop: a receding-horizon controller built from the transcription of
runtime/apps/optimize.py (the same reduced model: hub, mode 1 of the tanks holding liquid,
liquid masses), tracking an optimal trajectory, flying a scenario in the runtime against the
full generated C plant (docs/optimal-control.md, "MPC").

Every `period` seconds the controller measures the plant state (the reduced state read off the
full one), solves a fixed-grid collocation problem over the next `horizon` seconds (shortened
to the reference's end near touchdown): minimize the squared deviation from the reference
(states scaled as in the optimizer, commands in units of their range) with a heavy terminal
weight on position and velocity, subject to the model, the command bounds and slew rates, the
body-rate bound and every kept pendulum within the bound. Warm-started from its previous
solution. Between solves the GNC plays its latest command profile at the scenario's rate.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from slosh.runtime.apps import optimize as opt

__all__ = ["MPC", "fly"]


class MPC:
    def __init__(self, setup: opt.Setup, ref: opt.Solution, horizon: float = 10.0,
                 intervals: int = 10, degree: int = 3, period: float = 1.0,
                 w_terminal: float = 100.0):
        self.setup, self.ref = setup, ref
        self.H, self.N, self.d, self.period = horizon, intervals, degree, period
        self.solve_times: list[float] = []
        self.iterations: list[int] = []
        self.failures = 0
        self._build(w_terminal)
        self._w = None
        self._plan_t0 = None
        self._plan_u = None

    def _build(self, w_terminal: float) -> None:
        st, pr = self.setup, self.setup.problem
        N, d, n = self.N, self.d, len(st.keep)
        tau, C, D = opt._collocation(d)
        S = ca.DM(st.scale)
        Zs = ca.MX.sym("Z", n, N + 1)
        Cs = [ca.MX.sym(f"C{j}", n, N) for j in range(1, d + 1)]
        U = ca.MX.sym("U", 3, N + 1)
        P_z0 = ca.MX.sym("z0", n)
        P_zr = ca.MX.sym("zr", n, N + 1)
        P_ur = ca.MX.sym("ur", 3, N + 1)
        P_h = ca.MX.sym("h")
        P_u0 = ca.MX.sym("u0", 3)
        rep = lambda A, k: ca.repmat(A, 1, k)  # noqa: E731
        Z = rep(S, N + 1) * Zs
        Xc = [rep(S, N) * c for c in Cs]
        Ucol = [(1 - tau[j]) * U[:, :-1] + tau[j] * U[:, 1:] for j in range(1, d + 1)]
        dX = st.fr.map(N * d)(ca.horzcat(*Xc), ca.horzcat(*Ucol))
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
            add((P_h * dX[:, (j - 1) * N: j * N] - xp) / rep(S, N), 0.0, 0.0)
        xe = D[0] * Xs[0]
        for r in range(1, d + 1):
            xe = xe + D[r] * Xs[r]
        add((Z[:, 1:] - xe) / rep(S, N), 0.0, 0.0)
        add((Z[:, 0] - P_z0) / S, 0.0, 0.0)
        add(U[:, 0] - P_u0, 0.0, 0.0)
        if pr.pendulum_deg is not None and st.modes:
            cb = math.cos(math.radians(pr.pendulum_deg))
            add(opt._psi_cos(st, Z[:, 1:]), cb, ca.inf)
            for c in Xc:
                add(opt._psi_cos(st, c), cb, ca.inf)
        du = U[:, 1:] - U[:, :-1]
        rates = ca.DM([pr.throttle_rate, math.radians(pr.tvc_rate_deg_s),
                       math.radians(pr.tvc_rate_deg_s)])
        add(du - rep(rates, N) * P_h, -ca.inf, 0.0)
        add(du + rep(rates, N) * P_h, 0.0, ca.inf)
        unit = ca.DM([1.0, st.tvc_max, st.tvc_max])
        e = (Z - P_zr) / rep(S, N + 1)
        eu = (U - P_ur) / rep(unit, N + 1)
        J = ca.sumsqr(e[:, 1:]) / N + ca.sumsqr(eu) / N
        J = J + w_terminal * ca.sumsqr(e[0:3, -1]) + w_terminal * ca.sumsqr(e[7:10, -1])
        w = ca.veccat(Zs, *Cs, U)
        p = ca.veccat(P_z0, P_zr, P_ur, P_h, P_u0)
        opts = {"ipopt.tol": 1e-5, "ipopt.max_iter": 50, "ipopt.print_level": 0,
                "print_time": False, "ipopt.sb": "yes", "expand": True,
                "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3}
        self.solver = ca.nlpsol("mpc", "ipopt", {"x": w, "f": J, "g": ca.vertcat(*g),
                                                   "p": p}, opts)
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        lbz = -np.inf * np.ones((n, N + 1))
        ubz = np.inf * np.ones((n, N + 1))
        idx = {nm: i for i, nm in enumerate(st.names)}
        w_max = math.radians(pr.rate_deg_s)
        for c in "xyz":
            i = idx[f"omega_SN_S_{c}"]
            lbz[i, 1:], ubz[i, 1:] = -w_max / st.scale[i], w_max / st.scale[i]
        lbu = np.tile(np.array([[st.throttle[0]], [-st.tvc_max], [-st.tvc_max]]), N + 1)
        ubu = np.tile(np.array([[st.throttle[1]], [st.tvc_max], [st.tvc_max]]), N + 1)
        self.lbw = np.concatenate([lbz.ravel("F"), np.tile(lbz[:, 1:], d).ravel("F"),
                                   lbu.ravel("F")])
        self.ubw = np.concatenate([ubz.ravel("F"), np.tile(ubz[:, 1:], d).ravel("F"),
                                   ubu.ravel("F")])
        self.tau = tau
        self.n = n

    def _ref(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        r = self.ref
        z = np.array([np.interp(t, r.t, r.z[:, i]) for i in range(self.n)])
        return z, r.command(t)

    def plan(self, t_rel: float, z_meas: np.ndarray, u_now: np.ndarray) -> None:
        """Solve from the measured reduced state at t_rel [s from the reference's start]."""
        N, d, n = self.N, self.d, self.n
        H = max(min(self.H, self.ref.T - t_rel), 2.0)
        h = H / N
        tn = t_rel + h * np.arange(N + 1)
        zr = np.column_stack([self._ref(t)[0] for t in tn])
        ur = np.column_stack([self._ref(t)[1] for t in tn])
        if self._w is None:
            zc = [np.column_stack([self._ref(tn[k] + self.tau[j] * h)[0] for k in range(N)])
                  for j in range(1, d + 1)]
            w0 = np.concatenate([(zr / self.setup.scale[:, None]).ravel("F"),
                                 *[(c / self.setup.scale[:, None]).ravel("F") for c in zc],
                                 ur.ravel("F")])
        else:
            w0 = self._w
        p = np.concatenate([z_meas, zr.ravel("F"), ur.ravel("F"), [h], u_now])
        t0 = time.perf_counter()
        res = self.solver(x0=w0, p=p, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg,
                          lam_x0=self._lam[0] if self._w is not None else 0,
                          lam_g0=self._lam[1] if self._w is not None else 0)
        self.solve_times.append(time.perf_counter() - t0)
        stats = self.solver.stats()
        self.iterations.append(int(stats["iter_count"]))
        if not stats["success"]:
            self.failures += 1
        w = np.array(res["x"]).ravel()
        self._w = w
        self._lam = (np.array(res["lam_x"]).ravel(), np.array(res["lam_g"]).ravel())
        k = n * (N + 1) + n * N * d
        self._plan_u = w[k:k + 3 * (N + 1)].reshape((3, N + 1), order="F").T
        self._plan_t = tn

    def command(self, t_rel: float) -> np.ndarray:
        return np.array([np.interp(t_rel, self._plan_t, self._plan_u[:, j]) for j in range(3)])


class _MPCGNC:
    """The runtime's GNC: re-plans every `period`, plays the plan at the scenario's rate."""

    def __init__(self, mpc: MPC, t0: float, engine: str):
        self.mpc, self.t0, self.engine = mpc, t0, engine
        self.next = -math.inf
        self.u = mpc.ref.u[0].copy()

    def __call__(self, t: float, view) -> dict:
        st = self.mpc.setup
        t_rel = t - self.t0
        if t_rel >= self.next - 1e-9:
            z_full = np.concatenate([view.x, view.masses])
            zr = z_full[st.keep].copy()
            zr[0:3] -= np.asarray(st.problem.site_N)
            self.mpc.plan(t_rel, zr, self.u)
            self.next = t_rel + self.mpc.period
        self.u = self.mpc.command(t_rel)
        return {"throttle": {self.engine: float(self.u[0])},
                "tvc": {self.engine: (float(self.u[1]), float(self.u[2]))}}


def fly(setup: opt.Setup, ref: opt.Solution, **mpc_options) -> dict:
    """Fly the problem's scenario with the MPC in the loop (engine "c", the full C plant, the
    scenario's GNC rate and stop condition) and return its figures."""
    from slosh.runtime.core.scenario import load_scenario, set_engine
    from slosh.runtime.core.simulate import Simulation

    mpc = MPC(setup, ref, **mpc_options)
    sc = load_scenario(setup.problem.scenario)
    set_engine(sc, "c")
    sc.duration = ref.T + 30.0
    gnc = _MPCGNC(mpc, float(sc.t0), setup.engine.name)
    sc.gnc = lambda model, spec, options: gnc
    sc.gnc_options = {}
    sim = Simulation(sc)
    res = sim.run()
    figs = opt.replay_figures(setup, ref, sim, res)
    ts = np.array(mpc.solve_times)
    figs.update({"updates": int(ts.size), "solve_time_median_s": float(np.median(ts)),
                 "solve_time_worst_s": float(np.max(ts)), "failed_solves": mpc.failures,
                 "iterations_median": float(np.median(mpc.iterations)),
                 "period_s": mpc.period, "horizon_s": mpc.H, "gnc_rate_hz": sc.gnc_rate})
    return figs
