"""CALLISTO-like return to launch site: environment, guidance, LQR control, actuator models.

Everything here lives outside the generated plant, in the scenario layer (the paper's
requirement 6); scenarios/callisto_rtls.yaml wires it in (docs/case-study-callisto.md).

Frame N: launch-site frame, origin at the pad, x_N up, z_N downrange (the flight is planar in
the x_N-z_N plane; y_N completes the right-handed triad). Non-rotating Earth.

* environment(model, spec, options): point-mass Earth gravity (centre at -R_E x_N), US 1976
  standard atmosphere (0-47 km, exponential above), axial + normal aerodynamic force with a
  centre of pressure that moves from the nose-first to the engine-first (fins deployed) value;
* controller(model, spec, options): phases ascent -> MECO -> coast (RCS flip) -> boostback ->
  coast (RCS flip to engine-first) -> aerodynamic descent -> landing burn -> terminal descent;
  LQR gains from slosh.runtime.apps.linearize on the RIGID variant (same gains in both runs);
  actuator models: throttle range and rate, TVC gimbal limit and rate, RCS on-time quantum;
* touchdown(t, x, y, model): the stop condition (base at the pad altitude, descending).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from slosh.runtime.core.frames import C_NS

ROOT = Path(__file__).resolve().parents[2]
G0 = 9.80665  # m/s^2
MU_EARTH = 3.986004418e14  # m^3/s^2
R_EARTH = 6.371e6  # m, mean radius (the pad sits on the sphere)

# US 1976 standard atmosphere, layers up to 47 km: base altitude [m], base temperature [K],
# lapse rate [K/m], base pressure [Pa]
_R_AIR = 287.053  # J/(kg K)
_LAYERS = ((0.0, 288.15, -0.0065, 101325.0), (11000.0, 216.65, 0.0, 22632.06),
           (20000.0, 216.65, 0.001, 5474.889), (32000.0, 228.65, 0.0028, 868.0187))
_H_TOP, _RHO_TOP, _H_SCALE = 47000.0, 1.4275e-3, 7200.0  # exponential above 47 km


def atmosphere(h: float) -> float:
    """Air density [kg/m^3] at geometric altitude h [m] (US 1976; h < 0 uses sea level)."""
    h = max(h, 0.0)
    if h >= _H_TOP:
        return _RHO_TOP * math.exp(-(h - _H_TOP) / _H_SCALE)
    # the highest layer whose base is below h (an if-chain: the landing-burn prediction calls
    # this ~1000 times per GNC update)
    layers = _LAYERS
    hb, tb, lapse, pb = (layers[3] if h >= layers[3][0] else layers[2] if h >= layers[2][0]
                         else layers[1] if h >= layers[1][0] else layers[0])
    dh = h - hb
    if lapse == 0.0:
        temp = tb
        p = pb * math.exp(-G0 * dh / (_R_AIR * tb))
    else:
        temp = tb + lapse * dh
        p = pb * (temp / tb) ** (-G0 / (_R_AIR * lapse))
    return p / (_R_AIR * temp)


@dataclass(frozen=True)
class Aero:
    """Axial + normal force model of the slender body (reference area pi 0.55^2 = 0.95 m^2).

    F_x = -1/2 rho |V| u CdA,  F_y,z = -1/2 rho |V| (v, w) CnA  (the normal force grows with
    sin(alpha); no compressibility), applied at x_cp on the axis. CdA, CnA and x_cp blend with
    w = (1 + u/|V|)/2 between the nose-first value (w = 1: ascent, fins stowed, x_cp near the
    CoM: about neutral, slightly unstable once the LOX has drained) and the engine-first value
    (w = 0: descent with the fins deployed, x_cp well above the CoM: weathercock-stable with
    the base windward). The air
    velocity at the CoP includes omega x r_cp (aerodynamic pitch damping). No wind.
    """

    cda_nose: float = 0.33  # m^2: Cd 0.35 (ogive nose, subsonic) x 0.95 m^2
    cda_base: float = 1.5  # m^2: blunt base with engine and legs (Cd ~1.2) + deployed fins
    cna_nose: float = 1.9  # m^2 per rad: slender-body C_N_alpha = 2 /rad x 0.95 m^2
    cna_base: float = 2.5  # m^2 per rad: body + four deployed fins
    xcp_nose: float = 5.2  # m above the base: stowed fins; CoM 5.4 m at lift-off, 4.9 m at MECO
    xcp_base: float = 7.5  # m above the base (fins in the upper part of the body)

    def force_torque(self, rho: float, v_S, omega_S) -> tuple[list[float], list[float]]:
        u, v, w = v_S
        speed = math.sqrt(u * u + v * v + w * w)
        if speed < 1e-9 or rho <= 0.0:
            return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        wn = 0.5 * (1.0 + u / speed)
        cda = wn * self.cda_nose + (1.0 - wn) * self.cda_base
        cna = wn * self.cna_nose + (1.0 - wn) * self.cna_base
        xcp = wn * self.xcp_nose + (1.0 - wn) * self.xcp_base
        # lateral air velocity at the CoP: v + omega x (xcp, 0, 0)
        vc, wc = v + omega_S[2] * xcp, w - omega_S[1] * xcp
        k = 0.5 * rho * speed
        fx, fy, fz = -k * cda * u, -k * cna * vc, -k * cna * wc
        return [fx, fy, fz], [0.0, -xcp * fz, xcp * fy]


def gravity_N(r_N) -> list[float]:
    """Point-mass gravity [m/s^2] in N at position r_N relative to the pad."""
    x, y, z = r_N[0] + R_EARTH, r_N[1], r_N[2]
    d = math.sqrt(x * x + y * y + z * z)
    k = -MU_EARTH / (d * d * d)
    return [k * x, k * y, k * z]


def environment(model, spec, options: dict):
    """The scenario's environment hook: gravity_N and aerodynamic force_S/torque_S at (t, x)."""
    aero = Aero(**{k: float(v) for k, v in (options.get("aero") or {}).items()})
    use_aero = bool(options.get("aero_enabled", True))

    def env(t: float, x: np.ndarray) -> dict:
        g = gravity_N(x[0:3])
        if not use_aero:
            return {"gravity_N": g}
        f, tq = aero.force_torque(atmosphere(float(x[0])), x[7:10], x[10:13])
        return {"gravity_N": g, "force_S": f, "torque_S": tq}

    # The same model in C (runtime/core/c/driver.c, sl_env_slender_aero): the C loop then
    # calls no Python at the integration stages. Checked against env at the start of a run.
    env.c_environment = ("slender_aero", [MU_EARTH, R_EARTH, float(use_aero), aero.cda_nose,
                                          aero.cda_base, aero.cna_nose, aero.cna_base,
                                          aero.xcp_nose, aero.xcp_base])
    return env


def touchdown(t: float, x: np.ndarray, y: np.ndarray, model) -> bool:
    """Stop: the base reaches the pad altitude while descending (after lift-off)."""
    return t > 5.0 and x[0] <= 0.0 and _v_N(x)[0] < 0.0


touchdown.c_stop = ("plane_descending", [5.0, 0.0])  # the same test in C (driver.c)


# ------------------------------------------------------------------------------------------
# attitude helpers (conventions.md: q_SN scalar first, C_NS maps F_S to N components)
# ------------------------------------------------------------------------------------------
def _v_N(x) -> np.ndarray:
    return C_NS(x[3:7]) @ np.asarray(x[7:10])


def _qmul(a, b) -> np.ndarray:
    """Quaternion product a b (scalar first), in floats (numpy costs ~20x the arithmetic)."""
    a0, a1, a2, a3 = (float(c) for c in a)
    b0, b1, b2, b3 = (float(c) for c in b)
    return np.array([a0 * b0 - (a1 * b1 + a2 * b2 + a3 * b3),
                     a0 * b1 + b0 * a1 + (a2 * b3 - a3 * b2),
                     a0 * b2 + b0 * a2 + (a3 * b1 - a1 * b3),
                     a0 * b3 + b0 * a3 + (a1 * b2 - a2 * b1)])


def _dcm(q) -> np.ndarray:
    """frames.C_NS of one quaternion (normalised here), its terms in floats."""
    n = math.sqrt(float(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2))
    q0, q1, q2, q3 = (float(c) / n for c in q)
    return np.array([
        [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)]])


def pitch_quaternion(theta: float) -> np.ndarray:
    """Attitude with x_S = (cos theta, 0, sin theta) in N (theta > 0 tilts downrange), no roll."""
    return np.array([math.cos(theta / 2), 0.0, -math.sin(theta / 2), 0.0])


def attitude_error(q, q_ref) -> np.ndarray:
    """dphi [rad], F_S components: the rotation from q_ref to q (the linearization's chart)."""
    dq = _qmul(np.array([q_ref[0], -q_ref[1], -q_ref[2], -q_ref[3]]), q)
    if dq[0] < 0:
        dq = -dq
    return 2.0 * dq[1:4] / max(dq[0], 1e-6)


def pitch_of(b_N) -> float:
    """Pitch angle theta of a direction in the x_N-z_N plane (see pitch_quaternion)."""
    return math.atan2(b_N[2], b_N[0])


# ------------------------------------------------------------------------------------------
# LQR design on the rigid variant (slosh.runtime.apps.linearize), scheduled by total mass
# ------------------------------------------------------------------------------------------
_DESIGN_CACHE: dict = {}


@dataclass
class Design:
    """LQR gains at a few total masses (interpolated linearly in between)."""

    masses: np.ndarray
    k_tvc: np.ndarray  # (n, 2, 4): [F_y, F_z] = -K [dphi_y, dphi_z, omega_y, omega_z]
    k_rcs: np.ndarray  # (n, 3, 6): T = -K [dphi, omega]
    k_tr: np.ndarray  # (n, 3, 6): F_N = -K [dr_N, dv_N]
    k_hover: np.ndarray  # (n, 2, 8): [F_y, F_z] = -K [r_y, r_z, v_y, v_z, dphi_y, dphi_z, w_y, w_z]
    poles: dict = field(default_factory=dict)  # closed-loop poles of the rigid blocks

    def gains(self, m: float) -> tuple[np.ndarray, ...]:
        sorted_ = self.__dict__.get("_sorted")
        if sorted_ is None:  # the tables in mass order, once (gains runs at every update)
            i = np.argsort(self.masses)
            sorted_ = self.__dict__["_sorted"] = (
                self.masses[i].tolist(),
                tuple(k[i] for k in (self.k_tvc, self.k_rcs, self.k_tr, self.k_hover)))
        ms, tables = sorted_
        w = min(max(float(m), ms[0]), ms[-1])
        j = min(max(bisect.bisect_left(ms, w) - 1, 0), len(ms) - 2)
        a = (w - ms[j]) / (ms[j + 1] - ms[j])
        return tuple((1 - a) * k[j] + a * k[j + 1] for k in tables)


def _lqr(A, B, Q, R) -> np.ndarray:
    from slosh.runtime.apps.linearize import lqr_gain

    return lqr_gain(A, B, Q, R)


def design(options: dict) -> Design:
    """Linearise the rigid variant at hover (thrust = weight, upright) at several propellant
    loads and design the attitude (TVC and RCS) and translation LQRs. Cached per process."""
    key = repr(sorted((k, repr(v)) for k, v in options.items()))
    if key in _DESIGN_CACHE:
        return _DESIGN_CACHE[key]
    from slosh.generator.layout import nominal_parameters
    from slosh.generator.vehicle import load_vehicle
    from slosh.runtime.apps.linearize import linearize, trim
    from slosh.runtime.apps.variants import rigid_model, rigid_variant_path
    from slosh.runtime.core.propellant import MCI

    vehicle = (ROOT / options.get("vehicle", "vehicles/callisto_like.yaml")).resolve()
    model = rigid_model(vehicle, backend="casadi")
    spec = load_vehicle(rigid_variant_path(vehicle))
    mci = MCI(spec, model, np.array(nominal_parameters(spec)))
    m_full = mci.initial_masses()
    main = [n for n, t in enumerate(spec.tanks) if t.name in ("LOX", "LH2")]
    # weights (Bryson): TVC attitude 5 deg / 10 deg/s per 2 kN of lateral thrust, RCS 1 deg /
    # 1 deg/s per 1.5 kN m, translation 30 m / 5 m/s per 3 kN, hover 10 m / 2 m/s. They place
    # the rigid TVC attitude poles at -1.4 +- 1.0j rad/s, well below the 3.7-7.9 rad/s slosh
    # (faster designs pump the light LH2 mode beyond the 15 deg bound: docs).
    w = {"att_deg": 5.0, "rate_deg_s": 10.0, "f_lat": 2000.0, "rcs_deg": 1.0,
         "rcs_rate_deg_s": 1.0, "rcs_torque": 1500.0, "pos": 30.0, "vel": 5.0, "f_tr": 3000.0,
         "pos_h": 10.0, "vel_h": 2.0}
    w.update({k: float(v) for k, v in (options.get("lqr") or {}).items()})
    rows = []
    fractions = (1.0, 0.7, 0.45, 0.25, 0.1, 0.04)
    for frac in fractions:
        masses = m_full.copy()
        masses[main] *= frac
        p = mci.params(masses, np.zeros_like(masses))
        mass = float(model.outputs_at(model.initial_state(), np.zeros(model.nu), p)[
            model.index("y", "m_total")])
        op = trim(model, p=p, thrust=mass * G0, hover=True, balance_torque=True)
        lin = linearize(model, op, inputs=["F_S_x", "F_S_y", "F_S_z", "T_S_x", "T_S_y",
                                           "T_S_z"])
        A, B = lin.A, lin.B
        # reduced state: r(0:3) dphi(3:6) v(6:9) omega(9:12); inputs F(0:3) T(3:6)
        att, rcs_s, tr = [4, 5, 10, 11], [3, 4, 5, 9, 10, 11], [0, 1, 2, 6, 7, 8]
        d2r = math.pi / 180.0
        k_tvc = _lqr(A[np.ix_(att, att)], B[np.ix_(att, [1, 2])],
                     np.diag([1 / (w["att_deg"] * d2r) ** 2] * 2
                             + [1 / (w["rate_deg_s"] * d2r) ** 2] * 2),
                     np.eye(2) / w["f_lat"] ** 2)
        k_rcs = _lqr(A[np.ix_(rcs_s, rcs_s)], B[np.ix_(rcs_s, [3, 4, 5])],
                     np.diag([1 / (w["rcs_deg"] * d2r) ** 2] * 3
                             + [1 / (w["rcs_rate_deg_s"] * d2r) ** 2] * 3),
                     np.eye(3) / w["rcs_torque"] ** 2)
        k_tr = _lqr(A[np.ix_(tr, tr)], B[np.ix_(tr, [0, 1, 2])],
                    np.diag([1 / w["pos"] ** 2] * 3 + [1 / w["vel"] ** 2] * 3),
                    np.eye(3) / w["f_tr"] ** 2)
        # terminal descent: lateral translation and attitude in one LQR (the TVC's lateral
        # force at the base and the tilt of the thrust act together, as in the model)
        hv = [1, 2, 7, 8, 4, 5, 10, 11]
        q_h = np.diag([1 / w["pos_h"] ** 2] * 2 + [1 / w["vel_h"] ** 2] * 2
                      + [1 / (w["att_deg"] * d2r) ** 2] * 2
                      + [1 / (w["rate_deg_s"] * d2r) ** 2] * 2)
        k_hover = _lqr(A[np.ix_(hv, hv)], B[np.ix_(hv, [1, 2])], q_h,
                       np.eye(2) / w["f_lat"] ** 2)
        poles = {
            "hover": np.linalg.eigvals(A[np.ix_(hv, hv)] - B[np.ix_(hv, [1, 2])] @ k_hover),
            "tvc": np.linalg.eigvals(A[np.ix_(att, att)] - B[np.ix_(att, [1, 2])] @ k_tvc),
            "rcs": np.linalg.eigvals(A[np.ix_(rcs_s, rcs_s)]
                                     - B[np.ix_(rcs_s, [3, 4, 5])] @ k_rcs),
            "translation": np.linalg.eigvals(A[np.ix_(tr, tr)] - B[np.ix_(tr, [0, 1, 2])] @ k_tr),
        }
        rows.append((mass, k_tvc, k_rcs, k_tr, k_hover, poles))
    d = Design(masses=np.array([r[0] for r in rows]), k_tvc=np.array([r[1] for r in rows]),
               k_rcs=np.array([r[2] for r in rows]), k_tr=np.array([r[3] for r in rows]),
               k_hover=np.array([r[4] for r in rows]),
               poles={f"{r[0]:.0f} kg": r[5] for r in rows})
    _DESIGN_CACHE[key] = d
    return d


# ------------------------------------------------------------------------------------------
# guidance helpers
# ------------------------------------------------------------------------------------------
def predict_impact(r, v, m: float, aero: Aero, dt: float = 0.5) -> float:
    """Downrange z_N [m] where a ballistic engine-first point mass from (r, v) meets the ground
    (uniform gravity, the engine-first drag CdA_base of the aero model)."""
    x, z, vx, vz = float(r[0]), float(r[2]), float(v[0]), float(v[2])
    for _ in range(4000):
        sp = math.hypot(vx, vz)
        k = 0.5 * atmosphere(x) * aero.cda_base * sp / m
        ax, az = -G0 - k * vx, -k * vz
        xn = x + dt * vx + 0.5 * dt * dt * ax
        if xn <= 0.0:
            frac = x / max(x - xn, 1e-9)
            return z + frac * dt * vz
        x, z, vx, vz = xn, z + dt * vz + 0.5 * dt * dt * az, vx + dt * ax, vz + dt * az
    return z


def predict_stop(h: float, vx: float, m: float, aero: Aero, thrust: float, mdot: float,
                 dt: float = 0.1) -> tuple[float, float]:
    """Vertical fall braked by a constant thrust [N] (mass flow mdot [kg/s]) and the
    engine-first drag: altitude [m] and time [s] at which the descent rate reaches zero (the
    landing-burn trigger)."""
    t = 0.0
    cda, rho = aero.cda_base, atmosphere
    while vx < 0.0 and t < 120.0:
        a = thrust / m - G0 + 0.5 * rho(h) * cda * vx * vx / m
        h += vx * dt + 0.5 * a * dt * dt
        vx += a * dt
        m -= mdot * dt
        t += dt
    return h, t


# ------------------------------------------------------------------------------------------
# the controller
# ------------------------------------------------------------------------------------------
class Controller:
    """Phase logic, guidance, LQR control and actuator models, called at the GNC rate."""

    def __init__(self, model, spec, options: dict):
        o = dict(options)
        self.o = o
        self.dt = 1.0 / float(o.get("rate", 25.0))
        self.design = design({k: o[k] for k in ("vehicle", "lqr") if k in o})
        self.aero = Aero(**{k: float(v) for k, v in (o.get("aero") or {}).items()})
        eng = next(p for p in spec.propulsion if p.kind == "engine")
        rcs = next(p for p in spec.propulsion if p.kind == "thrusters")
        self.eng, self.rcs = eng, rcs
        self.mdot_max = eng.thrust / (eng.isp * G0)
        self.t_meco = float(o.get("t_meco", 75.0))
        self.t_boostback = float(o.get("t_boostback", 94.0))
        self.ascent_tilt = math.radians(float(o.get("ascent_tilt_deg", 3.0)))
        self.bb_pitch = math.radians(float(o.get("boostback_pitch_deg", -60.0)))
        self.bb_throttle = float(o.get("boostback_throttle", 0.8))
        self.z_target = float(o.get("boostback_target_m", 0.0))
        self.h_f, self.v_f = float(o.get("h_terminal", 5.0)), float(o.get("v_terminal", 1.0))
        self.landing_margin = float(o.get("landing_throttle", 0.8))
        self.slew = math.radians(float(o.get("slew_deg_s", 6.0)))
        self.slew_bb = math.radians(float(o.get("boostback_slew_deg_s", 10.0)))
        self.slew_pw = math.radians(float(o.get("powered_slew_deg_s", 5.0)))
        self.slew_land = math.radians(float(o.get("landing_slew_deg_s", 10.0)))
        self.a_lat_max = float(o.get("landing_lateral_accel", 1.0))  # m/s^2
        self.hover_r = float(o.get("hover_error_m", 5.0))
        # fin torque authority per dynamic pressure [m^3]: 0.6 m^2 of normal-force area at
        # full deflection x 3 m arm to the CoM
        self.fin_volume = float(o.get("fin_volume", 1.8))
        self.q_hold = float(o.get("q_prograde", 3000.0))  # Pa
        self.tvc_rate = math.radians(float(o.get("tvc_rate_deg_s", 20.0)))
        self.throttle_rate = float(o.get("throttle_rate", 0.5))  # per s
        self.rcs_quantum = float(o.get("rcs_quantum", 0.1))  # minimum on-time / GNC period
        self.tilt_max = math.radians(float(o.get("landing_tilt_max_deg", 12.0)))
        # start_phase "descent": the landing-burn-only case (case_callisto.LANDING)
        self.phase = str(o.get("start_phase", "ascent"))
        self.events: list[tuple[float, str]] = [(0.0, self.phase)]
        self.theta_ref = 0.0
        self.throttle = 0.0
        self.tvc = [0.0, 0.0]  # gimbal angles held [rad]
        self.t_ign = self.tgo0 = self.t_term = self.h_term = 0.0
        self.tgo_switch = float(o.get("tgo_terminal", 6.0))
        self.log: list[tuple] = []

    def report(self) -> dict:
        """The phase log (time, phase) for Results.info["gnc"]."""
        return {"events": [(float(t), p) for t, p in self.events]}

    # --- actuator models -------------------------------------------------------------------
    def _engine(self, throttle: float, tvc: np.ndarray) -> dict:
        lo, hi = self.eng.throttle_range
        if throttle <= 0.0:
            self.throttle = 0.0
        else:
            cmd = min(max(throttle, lo), hi)
            start = self.throttle if self.throttle > 0.0 else cmd  # ignition: no ramp
            step = self.throttle_rate * self.dt
            self.throttle = min(max(cmd, start - step), start + step)
        lim = self.eng.gimbal_max
        step = self.tvc_rate * self.dt
        # np.clip of two values, in floats: (min(max(v, lo), hi))
        self.tvc = [min(max(min(max(float(tvc[k]), -lim), lim), self.tvc[k] - step),
                        self.tvc[k] + step) for k in (0, 1)]
        return {"throttle": {self.eng.name: self.throttle},
                "tvc": {self.eng.name: (self.tvc[0], self.tvc[1])}}

    def _thrusters(self, torque: np.ndarray, x_com: float, pitch_yaw: bool) -> list[float]:
        """Torque about the CoM [N m, F_S] -> on-time fractions of the 8 units (quantised)."""
        f = self.rcs.thrust
        arm = max(9.0 - x_com, 0.5)
        lv = [0.0] * 8
        if pitch_yaw:
            lv[1 if torque[1] > 0 else 0] = abs(torque[1]) / (f * arm)
            lv[2 if torque[2] > 0 else 3] = abs(torque[2]) / (f * arm)
        roll = abs(torque[0]) / (f * 1.1)
        for i in ((4, 5) if torque[0] > 0 else (6, 7)):
            lv[i] = roll
        q = self.rcs_quantum
        return [min(1.0, round(v / q) * q) for v in lv]

    def _fins(self, ph: str, r, v, torque: np.ndarray) -> list[float]:
        """Fins (deployed after the boostback, used in the unpowered descent; the TVC takes
        over in the landing burn): pitch/yaw torque [N m] up to q * fin_volume."""
        if ph != "descent":
            return [0.0, 0.0, 0.0]
        t_max = 0.5 * atmosphere(r[0]) * float(v @ v) * self.fin_volume
        return [0.0, min(max(float(torque[1]), -t_max), t_max),
                min(max(float(torque[2]), -t_max), t_max)]

    def _stop_far_above(self, h: float, vx: float, m: float) -> bool:
        """True when predict_stop's altitude is surely above the ignition threshold, so the
        prediction (~1000 steps) need not run: its deceleration never falls below a0 =
        thrust/m - g (drag and the falling mass only add to it), so it stops within
        vx^2 / (2 a0) (1 m of margin for rounding). The same decisions, at a fraction of the
        cost."""
        a0 = self.landing_margin * self.eng.thrust / m - G0
        return a0 > 0.0 and h - vx * vx / (2.0 * a0) - 1.0 > self.h_f + 10.0

    # --- the update --------------------------------------------------------------------------
    def __call__(self, t: float, view) -> dict:
        x = view.x
        r, q, w = x[0:3], x[3:7], x[10:13]
        C = _dcm(q)
        v = C @ x[7:10]
        m = view.output("m_total")
        x_com = view.output("com_S_x")
        k_tvc, k_rcs, k_tr, k_hover = self.design.gains(m)
        if not self.log:  # first call: the reference starts at the present attitude
            self.theta_ref = pitch_of(C[:, 0])
        ph = self.phase
        # phase transitions
        if ph == "ascent" and t >= self.t_meco:
            ph = "coast"
        elif ph == "coast" and t >= self.t_boostback:
            ph = "boostback"
        elif ph == "boostback":
            aligned = abs(self.theta_ref - self.bb_pitch) < 1e-6
            if aligned and predict_impact(r, v, m, self.aero) <= self.z_target:
                ph = "descent"
        elif ph == "descent" and v[0] < 0.0 and not self._stop_far_above(r[0], v[0], m):
            h_stop, t_stop = predict_stop(r[0], v[0], m, self.aero,
                                          self.landing_margin * self.eng.thrust,
                                          self.landing_margin * self.mdot_max)
            if h_stop <= self.h_f + 10.0:
                ph = "landing"
                self.t_ign = t
                self.tgo0 = t_stop
        if ph != self.phase:
            self.phase = ph
            self.events.append((t, ph))

        # guidance: thrust-axis pitch target (or a full thrust vector) and throttle
        throttle, thrust_dir = 0.0, None
        if ph == "ascent":
            # vertical rise, then a constant tilt downrange (a gravity turn diverges at this
            # low thrust-to-weight ratio)
            throttle = 1.0
            target = self.ascent_tilt * min(1.0, max(0.0, (t - 4.0) / 6.0))
        elif ph == "coast":
            # prograde (zero angle of attack) while the dynamic pressure is high, then the RCS
            # flip to the boostback attitude
            q_dyn = 0.5 * atmosphere(r[0]) * float(v @ v)
            target = pitch_of(v) if q_dyn > self.q_hold else self.bb_pitch
        elif ph == "boostback":
            target, throttle = self.bb_pitch, self.bb_throttle
        elif ph == "descent":
            # engine first: x_S against the velocity when falling, upright before
            target = 0.0 if v[0] >= 0.0 else min(max(pitch_of(-v), -0.5), 0.5)
        else:
            f_N = self._translation(t, r, v, m, k_tr)
            throttle = float(np.linalg.norm(f_N)) / self.eng.thrust
            thrust_dir = f_N / max(float(np.linalg.norm(f_N)), 1e-9)
            target = min(max(pitch_of(thrust_dir), -self.tilt_max), self.tilt_max)

        # reference attitude: slew-rate limited per phase; falling engine first, directly
        # along -v (fins; the aerodynamics turn the vehicle there anyway)
        powered = throttle > 0.0
        if ph == "descent" and v[0] < 0.0:
            rate_ref = (target - self.theta_ref) / self.dt  # fins: follow -v directly
            self.theta_ref = target
        else:
            slew = {"boostback": self.slew_bb, "landing": self.slew_land,
                    "terminal": self.slew_land, "ascent": self.slew_pw}.get(ph, self.slew)
            step = slew * self.dt
            new = self.theta_ref + min(max(target - self.theta_ref, -step), step)
            rate_ref = (new - self.theta_ref) / self.dt
            self.theta_ref = new
        q_ref = pitch_quaternion(self.theta_ref)
        dphi = attitude_error(q, q_ref)
        # reference rate about y_S is -d(theta)/dt (pitch_quaternion rotates about -y)
        dw = w - np.array([0.0, -rate_ref, 0.0])
        # roll (and pitch/yaw when unpowered) by RCS
        torque = -k_rcs @ np.concatenate([dphi, dw])
        cmd = {"thrusters": {self.rcs.name: self._thrusters(torque, x_com, not powered)},
               "torque_S": self._fins(ph, r, v, torque)}
        if powered and self.phase == "terminal":
            # hover LQR about the upright attitude above the pad
            dphi = attitude_error(q, pitch_quaternion(0.0))
            # position error limited (5 m): the switch from ZEM/ZEV must not ask for a tilt
            # step, which would slosh the light LH2 mode
            e_r = np.clip(r[1:3], -self.hover_r, self.hover_r)
            f_lat = -k_hover @ np.concatenate([e_r, x[8:10], dphi[1:3], w[1:3]])
        elif powered:
            f_lat = -k_tvc @ np.array([dphi[1], dphi[2], dw[1], dw[2]])
        if powered:
            thrust = max(throttle, self.eng.throttle_range[0]) * self.eng.thrust
            # tvc_y > 0 turns the thrust towards -z_S, tvc_z > 0 towards +y_S
            tvc = np.array([-f_lat[1] / thrust, f_lat[0] / thrust])
            cmd.update(self._engine(throttle, tvc))
        else:
            cmd.update(self._engine(0.0, np.zeros(2)))
        self.log.append((t, ph, self.theta_ref, float(np.degrees(np.linalg.norm(dphi)))))
        return cmd

    def _translation(self, t, r, v, m, k_tr) -> np.ndarray:
        """Landing burn: thrust force [N, N frame]. ZEM/ZEV guidance with the time to go of
        the ignition estimate (non-gravitational acceleration 6 ZEM/tgo^2 - 2 ZEV/tgo, minus
        the drag the onboard aero model predicts). From tgo_switch on ("terminal") the lateral
        axes and the attitude belong to the hover LQR (controller), the vertical axis keeps
        ZEM/ZEV until tgo = 0.5 s, then the translation LQR tracks a v_terminal descent."""
        tgo = self.tgo0 - (t - self.t_ign)
        g = np.array([-G0, 0.0, 0.0])
        a_drag = self._drag_accel(r, v, m)
        if tgo <= self.tgo_switch and self.phase == "landing":
            self.phase = "terminal"
            self.events.append((t, "terminal"))
        if tgo > 0.5:
            zem = np.array([self.h_f, 0.0, 0.0]) - (r + v * tgo + 0.5 * g * tgo * tgo)
            zev = np.array([-self.v_f, 0.0, 0.0]) - (v + g * tgo)
            f_N = m * (6.0 * zem / tgo**2 - 2.0 * zev / tgo - a_drag)
        else:
            if self.t_term == 0.0:
                self.t_term, self.h_term = t, float(r[0])
            r_ref = np.array([self.h_term - self.v_f * (t - self.t_term), 0.0, 0.0])
            v_ref = np.array([-self.v_f, 0.0, 0.0])
            dev = np.concatenate([r - r_ref, v - v_ref])
            f_N = m * (-g - a_drag) - k_tr @ dev
        if self.phase == "terminal":
            f_N = np.array([f_N[0], 0.0, 0.0])
        return self._limit_lateral(f_N, m)

    def _limit_lateral(self, f_N: np.ndarray, m: float) -> np.ndarray:
        """Lateral thrust acceleration below a_lat_max: the tilt it asks for must stay within
        what the TVC attitude loop can follow (ZEM/ZEV's lateral gains grow as tgo -> 0)."""
        lat = float(np.hypot(f_N[1], f_N[2]))
        cap = self.a_lat_max * m
        if lat > cap:
            f_N = f_N.copy()
            f_N[1:] *= cap / lat
        return f_N

    def _drag_accel(self, r, v, m) -> np.ndarray:
        sp = float(np.linalg.norm(v))
        return -0.5 * atmosphere(r[0]) * self.aero.cda_base * sp * v / m


def controller(model, spec, options: dict) -> Controller:
    """The scenario's GNC factory (slosh.runtime.core.simulate calls it once per run)."""
    return Controller(model, spec, options)
