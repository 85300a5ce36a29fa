"""GNC, environment and actuator models of the ALINA-like powered descent (issue 6).

Outside the generated plant, as the paper requires (its requirement 6): the scenario file
names these functions (`gnc.python`, `environment.python`, `stop.python`) and the runtime
calls them; nothing here is compiled into the model. Frames and signs: docs/conventions.md;
the inertial frame N is Moon-centred (MCI, non-rotating Moon), F_S the structural frame with
x_S along the main-engine thrust. The design is described in docs/case-studies.md.

- `moon_gravity`: point-mass lunar gravity at the F_S origin, fed to the plant as g_N.
- `plan_descent`: the planned trajectory (a 3-DOF point mass with the vehicle's thrust, Isp
  and mass): braking at a fixed fraction of full thrust with an altitude profile, then from a
  high gate an Apollo-style approach (quadratic acceleration, meeting position, velocity and
  a hover acceleration 30 m above the site), then a vertical descent at 1 m/s; the landing
  site is where the plan lands.
- `DescentGNC` (`controller`): tracks the plan at its own rate (zero-order hold). Translation:
  LQR on the translational block of the rigid variant's linear model (input: acceleration);
  the commanded specific force sets the throttle and the thrust direction. Attitude: LQR on
  the attitude block (input: torque about the CoM) of the same linear model, so the slosh
  model runs a controller that does not know about slosh, as in the paper. Actuators: TVC
  angles solved from the torque demand (gimbal limit and slew rate), throttle (range and rate
  limit), RCS on-times for roll (minimum on-time).
- `touchdown`: stop condition, F_S origin at the surface.
"""

from __future__ import annotations

import bisect
import hashlib
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.linalg import solve_discrete_are

from slosh.runtime.core.frames import C_NS, cross3

MU_MOON = 4.9048695e12  # m^3/s^2, lunar gravitational parameter
R_MOON = 1737.4e3  # m, mean lunar radius (the landing site is on this sphere)
G0 = 9.80665  # m/s^2, standard gravity (Isp)


# ------------------------------------------------------------------------------------------
# environment and stop condition
# ------------------------------------------------------------------------------------------
def moon_gravity(model, spec, options: dict):
    """Point-mass gravity g_N = -mu r / |r|^3 at the F_S origin r_SN_N [m/s^2]; the CoM is
    within a metre of it, a relative error of ~1e-6 in g."""
    mu = float(options.get("mu", MU_MOON))

    def env(t: float, x: np.ndarray) -> dict:
        r = x[0:3]
        return {"gravity_N": -mu * r / float(r @ r) ** 1.5}

    # The same field in C (runtime/core/c/driver.c, sl_env_point_mass: mu, centre): the C
    # loop then calls no Python at the integration stages. Checked against env at the start.
    env.c_environment = ("point_mass", [mu, 0.0, 0.0, 0.0])
    return env


def touchdown(t: float, x: np.ndarray, y: np.ndarray, model) -> bool:
    """The F_S origin (engine end of the lander) reaches the mean surface."""
    return float(np.linalg.norm(x[0:3])) <= R_MOON


touchdown.c_stop = ("sphere", [R_MOON])  # the same test in C, after every step (driver.c)


# ------------------------------------------------------------------------------------------
# planned trajectory
# ------------------------------------------------------------------------------------------
@dataclass
class Plan:
    """Planned trajectory: time [s], position and velocity in N [m, m/s], thrust (specific
    force) acceleration in N [m/s^2], mass [kg]; the landing site and the high-gate time."""

    t: np.ndarray
    r: np.ndarray
    v: np.ndarray
    a: np.ndarray
    m: np.ndarray
    site: np.ndarray
    t_gate: float
    v_touch: float

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and thrust acceleration at time t; after the planned
        touchdown: straight down at the touchdown speed, thrust balancing gravity."""
        return tuple(np.array(v) for v in self.at_floats(t))

    def at_floats(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """`at` as three lists of 3 floats: the GNC's per-update path (numpy costs more than
        the arithmetic on vectors this small); the plan's rows as lists, made once."""
        rows = self.__dict__.get("_rows")
        if rows is None:
            rows = self.__dict__["_rows"] = (self.t.tolist(), self.r.tolist(), self.v.tolist(),
                                             self.a.tolist(), self.site.tolist())
        ts, rs, vs, accs, site = rows
        if t >= ts[-1]:
            n = math.sqrt(site[0] * site[0] + site[1] * site[1] + site[2] * site[2])
            up = [c / n for c in site]
            dt = t - ts[-1]
            g = MU_MOON / (site[0] * site[0] + site[1] * site[1] + site[2] * site[2])
            vt = self.v_touch
            return ([rs[-1][i] - vt * up[i] * dt for i in range(3)], [-vt * c for c in up],
                    [g * c for c in up])
        k = bisect.bisect_right(ts, t) - 1
        k = min(max(k, 0), len(ts) - 2)
        w = (t - ts[k]) / (ts[k + 1] - ts[k])
        return tuple([(1.0 - w) * a[k][i] + w * a[k + 1][i] for i in range(3)]
                     for a in (rs, vs, accs))


def plan_descent(r0, v0, m0: float, thrust: float, isp: float, *, throttle: float = 0.92,
                 gate_altitude: float = 2000.0, gate_speed: float = 40.0,
                 approach_time: float = 100.0, blend_time: float = 20.0,
                 terminal_height: float = 30.0, v_touch: float = 1.0, omega_alt: float = 0.05,
                 dt: float = 0.05, mu: float = MU_MOON, radius: float = R_MOON) -> Plan:
    """Plan the descent of a point mass from (r0, v0) [m, m/s in N] and mass m0 [kg].

    Braking: thrust acceleration throttle*thrust/m; its vertical part flies the altitude
    profile h_des(v_h), linear from the initial altitude at the initial horizontal speed to
    gate_altitude at gate_speed, with a critically damped loop of natural frequency
    omega_alt [rad/s]; the rest brakes the horizontal velocity. High gate (v_h < gate_speed):
    the site is fixed on the surface below the gate position advanced by v_h*T/2, and the
    approach law (`_approach`: quadratic in time, meeting position, velocity and a hover
    acceleration) brings the vehicle to terminal_height [m] above it in T = approach_time
    [s] at v_touch [m/s] downwards; a vertical descent at v_touch follows. Over the
    first blend_time [s] after the gate the command passes smoothly (smoothstep weight) from
    the braking law to the approach law: a step in thrust and direction would shake the
    liquid; the approach law, a feedback law, absorbs the difference."""
    r, v, m = np.array(r0, dtype=float), np.array(v0, dtype=float), float(m0)
    h0 = float(np.linalg.norm(r)) - radius
    vh0 = float(np.linalg.norm(v - (v @ r) * r / (r @ r)))
    if vh0 <= gate_speed:
        raise ValueError(f"initial horizontal speed {vh0:.1f} m/s is below the gate speed")
    ts, rs, vs, accs, ms = [], [], [], [], []
    t, t_gate, site = 0.0, None, None
    flow = 1.0 / (isp * G0)
    while True:
        rn = float(np.linalg.norm(r))
        up = r / rn
        hd = float(v @ up)
        vh = v - hd * up
        vhn = float(np.linalg.norm(vh))
        g_vec = -mu * r / rn**3
        a_max = thrust / m
        if t_gate is None and vhn < gate_speed:
            t_gate = t
            site = _site(r, vh, approach_time, radius)
        w = 0.0 if t_gate is None else min((t - t_gate) / blend_time, 1.0)
        if w < 1.0:  # braking law (also during the blend)
            h_des = gate_altitude + (h0 - gate_altitude) * max(vhn - gate_speed, 0.0) / (
                vh0 - gate_speed)
            a_tot = throttle * a_max
            a_up = (mu / rn**2 - vhn**2 / rn - 2.0 * omega_alt * hd
                    - omega_alt**2 * (rn - radius - h_des))
            a_up = min(a_up, a_tot)
            a_hor = math.sqrt(max(a_tot**2 - a_up**2, 0.0))
            acc = a_up * up - a_hor * vh / max(vhn, 1e-9)
        if t_gate is not None:
            t_go = t_gate + approach_time - t
            up_site = site / radius
            if t_go >= 0.5 * dt:
                a_app = _approach(r, v, g_vec, site + terminal_height * up_site, t_go, v_touch)
                s_w = w * w * (3.0 - 2.0 * w)
                acc = a_app if w >= 1.0 else (1.0 - s_w) * acc + s_w * a_app
            elif rn - radius > 0.0:  # terminal descent: vertical, at v_touch (2 s loop)
                acc = -g_vec + (-v_touch * up_site - v) / 2.0
            else:
                break
        ts.append(t)
        rs.append(r.copy())
        vs.append(v.copy())
        accs.append(acc.copy())
        ms.append(m)
        # semi-implicit Euler at a step small against every time scale of the plan
        v = v + (g_vec + acc) * dt
        r = r + v * dt
        m -= m * float(np.linalg.norm(acc)) * flow * dt
        t += dt
        if t > 5000.0 or float(np.linalg.norm(r)) < radius - 100.0:
            raise ValueError("descent plan did not reach the gate and the site (check the "
                             "initial state, thrust and gate settings)")
    ts.append(t)
    rs.append(r.copy())
    vs.append(v.copy())
    accs.append(accs[-1])
    ms.append(m)
    return Plan(np.array(ts), np.array(rs), np.array(vs), np.array(accs), np.array(ms),
                site, float(t_gate), v_touch)


def _site(r: np.ndarray, vh: np.ndarray, T: float, radius: float) -> np.ndarray:
    aim = r + vh * T / 2.0
    return radius * aim / np.linalg.norm(aim)


def _approach(r, v, g_vec, target, t_go: float, v_touch: float) -> np.ndarray:
    """Thrust acceleration of the approach law: the total acceleration 12 (r_T - r)/t_go^2
    - 6 (v_T + v)/t_go + a_T meets the target position r_T, velocity v_T = -v_touch up and
    total acceleration a_T = 0 (thrust balancing gravity, so the vertical descent that
    follows starts without a step) at t_go = 0 (Apollo-style quadratic guidance)."""
    up = target / np.linalg.norm(target)
    a_total = 12.0 * (target - r) / t_go**2 - 6.0 * (-v_touch * up + v) / t_go
    return a_total - g_vec


# ------------------------------------------------------------------------------------------
# controller design on the rigid variant's linear model
# ------------------------------------------------------------------------------------------
def _lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    from slosh.runtime.apps.linearize import lqr_gain

    return lqr_gain(A, B, Q, R)


def design_gains(vehicle_file: Path, omega_att: float, omega_pos: float,
                 zeta: float = 0.8) -> dict:
    """design_gains_uncached, once per vehicle file content and settings (a campaign's runs
    share the nominal design: ~0.6 s each saved). The arrays are shared: do not modify."""
    digest = hashlib.sha256(Path(vehicle_file).read_bytes()).hexdigest()
    return _design_cached(str(vehicle_file), digest, float(omega_att), float(omega_pos),
                          float(zeta))


@lru_cache(maxsize=16)
def _design_cached(vehicle_file: str, _digest: str, omega_att: float, omega_pos: float,
                   zeta: float) -> dict:
    return design_gains_uncached(Path(vehicle_file), omega_att, omega_pos, zeta)


def design_gains_uncached(vehicle_file: Path, omega_att: float, omega_pos: float,
                          zeta: float = 0.8) -> dict:
    """LQR gains from the linear model of the rigid variant at hover (thrust balancing
    gravity along x_S, slosh.runtime.apps.linearize).

    Attitude block (dphi, omega_SN_S | T_S): Q = diag(q_phi, q_omega), R = I with, per axis,
    q_phi = (J w^2)^2 and q_omega = (J w c)^2, c^2 = 4 zeta^2 - 2, which for a decoupled axis
    gives the closed loop J s^2 + 2 zeta w J s + J w^2 (w = omega_att); the CARE solves the
    coupled problem. Translation block (r_SN_N, v_SN_S | acceleration = F_S/m) the same way
    with w = omega_pos and unit mass."""
    from slosh.runtime.apps.linearize import linearize, trim
    from slosh.runtime.apps.variants import rigid_model

    rigid = rigid_model(vehicle_file, backend="casadi")
    m = float(rigid.outputs_at(rigid.initial_state(), np.zeros(rigid.nu),
                               rigid.nominal_params())[rigid.index("y", "m_total")])
    op = trim(rigid, thrust=m * 1.62, hover=True, balance_torque=True)
    att_states = ["dphi_x", "dphi_y", "dphi_z", "omega_SN_S_x", "omega_SN_S_y", "omega_SN_S_z"]
    pos_states = ["r_SN_N_x", "r_SN_N_y", "r_SN_N_z", "v_SN_S_x", "v_SN_S_y", "v_SN_S_z"]
    lin = linearize(rigid, op, inputs=["F_S_x", "F_S_y", "F_S_z", "T_S_x", "T_S_y", "T_S_z"])
    ia = [lin.state_names.index(n) for n in att_states]
    ip = [lin.state_names.index(n) for n in pos_states]
    c2 = 4.0 * zeta**2 - 2.0
    A_att, B_att = lin.A[np.ix_(ia, ia)], lin.B[np.ix_(ia, [3, 4, 5])]
    J = np.diag(np.linalg.inv(B_att[3:, :]))  # B = J^-1 about the F_S origin (lever arms)
    q = np.concatenate([(J * omega_att**2) ** 2, (J * omega_att) ** 2 * c2])
    K_att = _lqr(A_att, B_att, np.diag(q), np.eye(3))
    A_pos, B_pos = lin.A[np.ix_(ip, ip)], lin.B[np.ix_(ip, [0, 1, 2])] * m
    q = np.concatenate([np.full(3, omega_pos**4), np.full(3, omega_pos**2 * c2)])
    K_pos = _lqr(A_pos, B_pos, np.diag(q), np.eye(3))
    return {"K_att": K_att, "K_pos": K_pos, "mass_design": m,
            "closed_loop_att": np.linalg.eigvals(A_att - B_att @ K_att),
            "closed_loop_pos": np.linalg.eigvals(A_pos - B_pos @ K_pos)}


def design_lqg(plant, omega_att: float, T: float, zeta: float = 0.8,
               slosh_weight: float = 0.1, mass_floor: float = 0.02,
               sigma_torque: float = 200.0, sigma_att: float = 1e-4,
               sigma_rate: float = 1e-4) -> dict:
    """Slosh-aware attitude control: discrete LQG at the GNC period T [s] on the linear
    attitude/slosh model `plant` (slosh.runtime.apps.study.FrozenPlant: dphi, omega and the
    pendulum angles and rates; input torque about the CoM).

    The design model keeps the pendula whose bob mass is above mass_floor times the largest
    (the others, e.g. those of empty tanks, barely act on the hub). LQR: the rigid design's
    attitude weights (q_phi = (J w^2)^2, q_omega = (J w)^2 (4 zeta^2 - 2), w = omega_att) plus
    slosh_weight * (J w^2)^2 on every kept pendulum angle (a swing of 1 rad costs like an
    attitude error of sqrt(slosh_weight) rad), R = I [1/(N m)^2], on the zero-order-hold
    model. Kalman filter (current estimate) for the unmeasured angles from the attitude error
    and body rate: torque disturbance sigma_torque [N m], measurement noise sigma_att [rad],
    sigma_rate [rad/s]. Returns Ad, Bd, C, K, L, the kept state names and the design's
    closed-loop poles (z)."""
    from slosh.runtime.apps.study import c2d

    names = plant.state_names
    angles = [n for n in names if n.startswith("theta_")]
    m_max = max((plant.mode_mass(n) for n in angles), default=0.0)
    kept = [n for n in angles if plant.mode_mass(n) > mass_floor * m_max]
    keep = list(range(6)) + [names.index(n) for n in kept] + [names.index("d" + n)
                                                            for n in kept]
    A = plant.A[np.ix_(keep, keep)]
    B = plant.B_torque[keep]
    C = plant.C[:, keep]
    Ad, Bd = c2d(A, B, T)
    # the inertia the rigid design sees: the liquid moving with the hub, i.e. the plant's
    # torque -> angular acceleration gain well below the slosh modes (B alone would give the
    # hub's inertia without the bobs: weaker weights, a slower loop than omega_att)
    s0 = 0.02j * omega_att
    H = C[3:6] @ np.linalg.solve(s0 * np.eye(A.shape[0]) - A, B)
    J = np.diag(np.linalg.inv(np.real(s0 * H)))
    c2 = 4.0 * zeta**2 - 2.0
    q = np.concatenate([(J * omega_att**2) ** 2, (J * omega_att) ** 2 * c2,
                        np.full(len(kept), slosh_weight * float(np.mean(J)) ** 2
                                * omega_att**4), np.zeros(len(kept))])
    Q, R = np.diag(q) * T, np.eye(3) * T  # the continuous cost over one period
    P = solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    W = Bd @ Bd.T * sigma_torque**2 + np.eye(len(keep)) * 1e-12
    V = np.diag([sigma_att**2] * 3 + [sigma_rate**2] * 3)
    S = solve_discrete_are(Ad.T, C.T, W, V)
    L = S @ C.T @ np.linalg.inv(C @ S @ C.T + V)
    # separation: the regulator's and the estimator's poles
    poles = np.concatenate([np.linalg.eigvals(Ad - Bd @ K),
                            np.linalg.eigvals((np.eye(len(keep)) - L @ C) @ Ad)])
    return {"Ad": Ad, "Bd": Bd, "C": C, "K": K, "L": L, "states": [names[i] for i in keep],
            "a_x": float(plant.a_x), "poles": poles}


def lqg_designs(model, spec, omega_att: float, T: float, a_grid=(1.5, 2.0, 2.6),
                **kwargs) -> list[dict]:
    """design_lqg at the vehicle's current loads (spec) for a few axial specific forces
    a_grid [m/s^2] (the GNC picks the nearest: the slosh frequencies move with a_x), hinge
    damping from the slosh laws' correlation."""
    from slosh.runtime.apps.study import attitude_plant
    from slosh.runtime.core.model import load_model
    from slosh.runtime.core.propellant import MCI

    cm = load_model(model.folder, backend="casadi")
    mci = MCI(spec, cm)
    masses = mci.initial_masses()
    tanks = [t.name for t in spec.tanks for _ in range(t.n_modes)]
    out = []
    for a in a_grid:
        gamma = [mci.correlation_damping(t, a, masses) for t in tanks]
        out.append(design_lqg(attitude_plant(cm, spec, masses, a, gamma), omega_att, T,
                              **kwargs))
    return out


# ------------------------------------------------------------------------------------------
# the controller
# ------------------------------------------------------------------------------------------
PLAN_DEFAULTS = {"throttle": 0.92, "gate_altitude": 2000.0, "gate_speed": 40.0,
                 "approach_time": 100.0, "blend_time": 20.0, "terminal_height": 30.0,
                 "v_touch": 1.0}
_PLANS: dict[tuple, Plan] = {}  # plans are read-only: runs from the same state share one


class DescentGNC:
    """Guidance (plan), navigation (true state, optional noise) and control, at the scenario's
    GNC rate. The LQR is designed on the rigid variant of the vehicle file (`spec.source`).
    Options (scenario `gnc.options`; defaults in brackets): omega_att [0.6 rad/s],
    omega_pos [0.1 rad/s], throttle (planned braking fraction) [0.92],
    gate_altitude [2000 m], gate_speed [40 m/s], approach_time [100 s], blend_time [20 s],
    terminal_height [30 m], v_touch [1 m/s], plan_state [none: plan from the first update's state],
    tvc_rate_deg_s [10], throttle_rate [0.5 /s], rcs_min_on [0.05] (fraction of the GNC
    period), attitude_noise_deg [0], rate_noise_deg_s [0], seed [0]; design ["rigid"] or
    "lqg" (slosh-aware: `design_lqg`, scheduled with a_x) with gnc_rate [20 Hz] and the
    design_lqg settings as lqg_<name> (lqg_slosh_weight, lqg_sigma_torque, ...), or the
    designs themselves as lqg_designs (from Python, e.g. runtime/apps/study.py)."""

    def __init__(self, model, spec, options: dict):
        self.model, self.spec, self.opt = model, spec, dict(options)
        self.gains = design_gains(Path(spec.source), float(self.opt.get("omega_att", 0.6)),
                                  float(self.opt.get("omega_pos", 0.1)))
        # attitude law: "rigid" (LQR of the rigid variant, static) or "lqg" (slosh-aware,
        # scheduled with the axial specific force; designs from `lqg_designs`, or given)
        self.design = str(self.opt.get("design", "rigid"))
        if self.design not in ("rigid", "lqg"):
            raise ValueError(f"gnc.options.design: got {self.design!r}: expected 'rigid' or "
                             "'lqg'")
        self.lqg = None
        if self.design == "lqg":
            self.lqg = self.opt.get("lqg_designs") or lqg_designs(
                model, spec, float(self.opt.get("omega_att", 0.6)),
                1.0 / float(self.opt.get("gnc_rate", 20.0)),
                **{k[4:]: float(v) for k, v in self.opt.items()
                   if k.startswith("lqg_") and k != "lqg_designs"})
            self._xp = np.zeros(self.lqg[0]["Ad"].shape[0])  # predicted estimator state
            self._u_prev = None
        self.engine = next(p for p in spec.propulsion if p.kind == "engine")
        self.rcs = next((p for p in spec.propulsion if p.kind != "engine"), None)
        self._t_last: float | None = None  # GNC period from successive calls (rate limits)
        self.plan: Plan | None = None
        self.t0 = 0.0  # simulation time of the plan's start [s]
        self.tvc = [0.0, 0.0]  # gimbal angles held [rad]
        self.throttle = float(self.opt.get("throttle", PLAN_DEFAULTS["throttle"]))
        self.rng = np.random.default_rng(int(self.opt.get("seed", 0)))
        self.log: list[tuple] = []  # (t, |r - r_ref| [m], throttle, tvc_y, tvc_z [rad])
        i = model.index
        self._iy = {k: i("y", k) for k in ("m_total", "com_S_x", "com_S_y", "com_S_z")}
        # what every update uses, as plain floats (the per-update path does no numpy)
        self._K_pos = np.asarray(self.gains["K_pos"], dtype=float).tolist()
        self._K_att = np.asarray(self.gains["K_att"], dtype=float).tolist()
        unit = self.engine.units[0]
        self._unit_geometry = ([float(c) for c in unit.position],
                               [float(c) for c in unit.direction])
        self._rcs_geometry = ([([float(c) for c in u.position], [float(c) for c in u.direction])
                               for u in self.rcs.units] if self.rcs is not None else [])
        o = self.opt
        self._sig_a = math.radians(float(o.get("attitude_noise_deg", 0.0)))
        self._sig_w = math.radians(float(o.get("rate_noise_deg_s", 0.0)))
        self._throttle_rate = float(o.get("throttle_rate", 0.5))
        self._tvc_rate = math.radians(float(o.get("tvc_rate_deg_s", 10.0)))
        self._rcs_min_on = float(o.get("rcs_min_on", 0.05))
        self._normal: list[float] = []  # unit normal of the plan's plane (first update)

    # --- the pieces -------------------------------------------------------------------------
    def _make_plan(self, view) -> Plan:
        """The plan from the state at the first update, or from `plan_state` (position and
        velocity in N [m, m/s], mass [kg], time [s] on the simulation clock): a run that
        starts part-way can track the very plan of a longer one."""
        o = self.opt
        given = o.get("plan_state")
        if given is not None:
            r, v = np.asarray(given["position"], float), np.asarray(given["velocity"], float)
            m, self.t0 = float(given["mass"]), float(given["time"])
        else:
            x = view.x
            r, v = x[0:3], C_NS(x[3:7]) @ x[7:10]
            m, self.t0 = float(view.y[self._iy["m_total"]]), view.t
        settings = {k: float(o.get(k, d)) for k, d in PLAN_DEFAULTS.items()}
        key = (tuple(map(float, r)), tuple(map(float, v)), m, self.engine.thrust,
               self.engine.isp, tuple(sorted(settings.items())))
        if key not in _PLANS:  # a campaign's runs from one plan_state plan only once
            _PLANS[key] = plan_descent(r, v, m, self.engine.thrust, self.engine.isp, **settings)
        return _PLANS[key]

    def _attitude_reference(self, d: list[float]) -> list[list[float]]:
        """C_NS of the desired attitude (rows): x_S along the thrust direction d, z_S as close
        as possible to the orbit normal (the plan's plane), so roll stays put."""
        n = self._normal
        y = _unit(_cross(n, d))
        z = _cross(d, y)
        return [[d[i], y[i], z[i]] for i in range(3)]

    def _tvc_for(self, torque: list[float], level: float, com: list[float]) -> list[float]:
        """Gimbal angles (about y_S, z_S) whose engine torque about the CoM gives the demanded
        pitch and yaw torque (small-angle solve, exact lever arm)."""
        pos, direction = self._unit_geometry
        lever = [pos[i] - com[i] for i in range(3)]
        f = [level * self.engine.thrust * c for c in direction]
        base = _cross(lever, f)
        # rotating f by a about y_S adds a (y x f), about z_S adds a (z x f): the 2 x 2 system
        # of the pitch and yaw rows
        jy = _cross(lever, [f[2], 0.0, -f[0]])  # lever x (e_y x f)
        jz = _cross(lever, [-f[1], f[0], 0.0])  # lever x (e_z x f)
        b1, b2 = torque[1] - base[1], torque[2] - base[2]
        det = jy[1] * jz[2] - jz[1] * jy[2]
        if det == 0.0:  # no thrust: no gimbal torque to solve for
            sol, *_ = np.linalg.lstsq(np.array([[jy[1], jz[1]], [jy[2], jz[2]]]),
                                      np.array([b1, b2]), rcond=None)
            return [float(sol[0]), float(sol[1])]
        return [(b1 * jz[2] - jz[1] * b2) / det, (jy[1] * b2 - b1 * jy[2]) / det]

    # --- one update -----------------------------------------------------------------------
    def __call__(self, t: float, view) -> dict:
        # Plain float arithmetic on 3-vectors: numpy's per-call overhead is ~20x the work here
        # (docs/scenario-file.md, "A fast GNC").
        if self.plan is None:
            self.plan = self._make_plan(view)
            self._normal = _unit(_cross(self.plan.r[0].tolist(), self.plan.v[0].tolist()))
        x = view.x[0:13].tolist()
        r = x[0:3]
        C = _dcm(x[3:7])
        vs = x[7:10]
        v = [C[i][0] * vs[0] + C[i][1] * vs[1] + C[i][2] * vs[2] for i in range(3)]
        w = x[10:13]
        if self._sig_a > 0.0:  # navigation error: a small random rotation of the estimate
            e = self.rng.normal(0.0, self._sig_a, 3).tolist()
            D = [[1.0, -e[2], e[1]], [e[2], 1.0, -e[0]], [-e[1], e[0], 1.0]]
            C = [[C[i][0] * D[0][j] + C[i][1] * D[1][j] + C[i][2] * D[2][j] for j in range(3)]
                 for i in range(3)]
        if self._sig_w > 0.0:
            noise = self.rng.normal(0.0, self._sig_w, 3).tolist()
            w = [w[i] + noise[i] for i in range(3)]
        yv = view.y
        m = float(yv[self._iy["m_total"]])
        com = [float(yv[self._iy[k]]) for k in ("com_S_x", "com_S_y", "com_S_z")]
        r_ref, v_ref, a_ref = self.plan.at_floats(t - self.t0)
        # translation: LQR on position and velocity errors (N components; the design
        # model's velocity was in F_S at the identity attitude, the same numbers)
        err = [r[i] - r_ref[i] for i in range(3)] + [v[i] - v_ref[i] for i in range(3)]
        a_cmd = [a_ref[i] - _dot(self._K_pos[i], err) for i in range(3)]
        # throttle from the commanded specific force, rate-limited and within range
        lo, hi = self.engine.throttle_range
        want = m * (a_cmd[0] * C[0][0] + a_cmd[1] * C[1][0] + a_cmd[2] * C[2][0]) \
            / self.engine.thrust  # the part the engine can give now
        dt = 0.05 if self._t_last is None else max(t - self._t_last, 1e-6)
        self._t_last = t
        step = self._throttle_rate * dt
        self.throttle = _clip(_clip(want, lo, hi), self.throttle - step, self.throttle + step)
        # attitude: thrust axis along the commanded acceleration
        d = _unit(a_cmd)
        C_des = self._attitude_reference(d)
        C_err = [[C_des[0][i] * C[0][j] + C_des[1][i] * C[1][j] + C_des[2][i] * C[2][j]
                  for j in range(3)] for i in range(3)]  # C_des^T C: body relative to desired
        if self.lqg is not None and getattr(self, "_C_des", None) is not None:
            # the reference turned since the last update: the predicted error turns with it
            # (the estimator's model holds the reference fixed)
            D = np.array(C_des).T @ np.array(self._C_des)
            self._xp[0:3] += 0.5 * np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0],
                                             D[1, 0] - D[0, 1]])
        self._C_des = C_des
        e = [0.5 * (C_err[2][1] - C_err[1][2]), 0.5 * (C_err[0][2] - C_err[2][0]),
             0.5 * (C_err[1][0] - C_err[0][1])]
        if self.lqg is None:
            ew = e + w
            torque = [-_dot(self._K_att[i], ew) for i in range(3)]
        else:
            torque = self._lqg_torque(np.array(e + w), m).tolist()
        tvc = self._tvc_for(torque, self.throttle, com)
        lim = self.engine.gimbal_max
        slew = self._tvc_rate * dt
        self.tvc = [_clip(_clip(tvc[k], -lim, lim), self.tvc[k] - slew, self.tvc[k] + slew)
                    for k in (0, 1)]
        if self.lqg is not None:  # the estimator propagates the torque the TVC can give
            self._lqg_propagate(np.array(torque), np.array(tvc), com)
        cmd = {"throttle": {self.engine.name: self.throttle},
               "tvc": {self.engine.name: (self.tvc[0], self.tvc[1])}}
        if self.rcs is not None:
            cmd["thrusters"] = {self.rcs.name: self._rcs_roll(torque[0], com)}
        dr = [r[i] - r_ref[i] for i in range(3)]
        self.log.append((t, _norm(dr), self.throttle, self.tvc[0], self.tvc[1], _norm(e)))
        return cmd

    def _lqg_torque(self, y: np.ndarray, m: float) -> np.ndarray:
        """Current-estimate Kalman update with the measured attitude error and rate y, then
        the LQR torque; the design is the one nearest the present a_x = thrust / mass."""
        a_x = self.throttle * self.engine.thrust / m
        self._d = min(self.lqg, key=lambda d: abs(d["a_x"] - a_x))
        d = self._d
        self._xe = self._xp + d["L"] @ (y - d["C"] @ self._xp)
        return -d["K"] @ self._xe

    def _lqg_propagate(self, torque: np.ndarray, tvc_wanted: np.ndarray, com) -> None:
        """Next prediction with the torque actually applied: the pitch/yaw part scaled where
        the gimbal limit or slew cut the TVC angle (the estimator must not believe in a
        torque the engine did not give)."""
        applied = torque.copy()
        for k in (0, 1):
            if abs(tvc_wanted[k]) > 1e-12:
                applied[k + 1] = torque[k + 1] * float(self.tvc[k] / tvc_wanted[k])
        d = self._d
        self._xp = d["Ad"] @ self._xe + d["Bd"] @ applied

    def report(self) -> dict:
        """Figures for the results (`Results.info["gnc"]`): the landing site and the
        position error against the plan."""
        if self.plan is None:
            return {}
        err = [row[1] for row in self.log]
        return {"site_N": self.plan.site.tolist(), "plan_end_s": float(self.plan.t[-1]) +
                self.t0, "max_position_error_m": float(max(err, default=0.0))}

    def _rcs_roll(self, torque_x: float, com: list[float]) -> list[float]:
        """On-time fractions of the thrusters whose torque about x_S has the demanded sign,
        sized by their combined roll torque; below the minimum on-time nothing fires."""
        thrust = self.rcs.thrust
        # roll torque of each unit at full on [N m]: x component of (p - com) x (thrust d)
        arms = [(p[1] - com[1]) * (thrust * d[2]) - (p[2] - com[2]) * (thrust * d[1])
                for p, d in self._rcs_geometry]
        sign = _sign(torque_x)
        use = [_sign(a) == sign and abs(a) > 1e-9 for a in arms]
        cap = 0.0
        for a, ok in zip(arms, use, strict=True):
            if ok:
                cap += abs(a)
        duty = abs(torque_x) / cap if cap > 0.0 else 0.0
        duty = 0.0 if duty < self._rcs_min_on else min(duty, 1.0)
        return [duty if ok else 0.0 for ok in use]


def _cross(a, b) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a, b) -> float:
    out = 0.0
    for p, q in zip(a, b, strict=True):
        out += p * q
    return out


def _norm(a) -> float:
    return math.sqrt(_dot(a, a))


def _unit(a) -> list[float]:
    n = _norm(a)
    return [c / n for c in a]


def _clip(v: float, lo: float, hi: float) -> float:
    """np.clip of one value: max with lo first, then min with hi."""
    return min(max(v, lo), hi)


def _sign(v: float) -> float:
    return (v > 0.0) - (v < 0.0)


def _dcm(q) -> list[list[float]]:
    """C_NS of the scalar-first quaternion q_SN (normalised here), rows; frames.C_NS."""
    n = _norm(q)
    q0, q1, q2, q3 = (c / n for c in q)
    return [[1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
            [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
            [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)]]


def controller(model, spec, options: dict) -> DescentGNC:
    """Scenario `gnc.python` entry: the GNC of the ALINA-like descent."""
    return DescentGNC(model, spec, options)


def touchdown_figures(x: np.ndarray, site: np.ndarray) -> dict:
    """Landing figures of a final state x: distance to the site along the surface [m],
    altitude [m], vertical and horizontal speed [m/s], tilt of x_S from the local vertical
    [deg], body rate [deg/s]."""
    r = x[0:3]
    up = r / np.linalg.norm(r)
    C = C_NS(x[3:7])
    v = C @ x[7:10]
    s = site / np.linalg.norm(site)
    return {  # the angle by atan2: acos loses all digits of an angle of ~1e-7 rad (0.2 m)
        "position_error_m": R_MOON * math.atan2(float(np.linalg.norm(cross3(up, s))),
                                                float(up @ s)),
        "altitude_m": float(np.linalg.norm(r)) - R_MOON,
        "vertical_speed_m_s": float(v @ up),
        "horizontal_speed_m_s": float(np.linalg.norm(v - (v @ up) * up)),
        "tilt_deg": math.degrees(math.acos(min(1.0, float(C[:, 0] @ up)))),
        "rate_deg_s": math.degrees(float(np.linalg.norm(x[10:13]))),
    }


def touchdown_metrics(results) -> dict:
    """Campaign metrics hook (docs/campaigns.md): touchdown figures of a descent run, the site
    from the GNC's report in results.info."""
    gnc = results.info.get("gnc", {})
    x = results.x[-1]
    site = np.asarray(gnc.get("site_N", x[0:3]), dtype=float)
    out = {f"touchdown_{k}": v for k, v in touchdown_figures(x, site).items()}
    out["max_plan_error_m"] = float(gnc.get("max_position_error_m", float("nan")))
    out["landed"] = out["touchdown_altitude_m"] <= 1e-6
    return out
