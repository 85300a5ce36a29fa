"""Slosh laws of the runtime: hinge damping, per-tank suppression and release, validity monitor.

They act on the plant only through its hinge-torque inputs (and, for the CoM override, its
parameters), so the generated model stays a pure plant (the paper's requirement 6).

Damping (docs/physics.md §4.3): on both angles of mode i of tank k,
    tau = -C_theta * dtheta,   C_theta = 2 gamma m l^2 sqrt(a_x / l),
with a_x = max(a_axial_k, 0) the live specific force along the tank axis. a_x needs the
accelerations, which depend on tau; the loop is broken as Simulink does with a memory block:
C_theta is evaluated at the start of every integration step from the state there and held over
the step, while tau = -C_theta * dtheta is evaluated at every stage.

Suppression (paper §3.1.2): while a tank is suppressed its pendula are driven to neutral by a
hinge spring-damper tau = -k theta - c dtheta, critically damped, with
    omega_s = SUPPRESS_OMEGA_H / h   (h = integration step),  k = J omega_s^2, c = 2 J omega_s,
J = m l^2. omega_s h = 0.5 keeps classical RK4 well inside its stability region (the stiff
mode's step factor stays in (0, 1)), and critically damped the angle falls from 15 deg (at
rest, heavy hub) to 0.01 deg within 9.6/omega_s = 19.2 steps. SETTLE_STEPS = 30 steps (0.3 s at
h = 0.01 s) is the documented bound, with margin for hub coupling and initial rates. A
spring-damper is passive: it can only remove energy from the system (its stored energy
counted).

Charts (docs/conventions.md, "Pendulum charts"): every mode's angles are taken in chart 0 or 1,
re-based between steps by `chart_switch` (the rule the generated <name>_chart_switch runs in
C), so no motion meets a joint singularity. The laws act on the angles of the chart in use:
the damping law (`damping_law`) is "rod" (the default), tau = -C (cos^2 theta_z dtheta_y,
dtheta_z), the torque -C x_B x dx_B/dt against the rod's own angular velocity relative to the
tank, the same physical law in both charts (dissipation C |dx_B/dt|^2); or "joint", tau = -C
dtheta on both angles, i.e. the torque -C omega_J of the chart's universal joint, whose spin
about the rod (omega_J . x_B = dtheta_y sin theta_z) depends on the chart, so its dissipation
jumps at a switch. The two agree to first order about the hanging equilibrium (same
linearisation; tests/test_damping_law.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from slosh.generator import plant_laws as laws
from slosh.generator.layout import CHART_ENTER_DEG, CHART_LEAVE_DEG
from slosh.generator.plant import (
    DAMPING_LAWS,
    DEFAULT_ANGLE_BOUND_DEG,
    DEFAULT_DAMPING_LAW,
    SUPPRESS_OMEGA_H,  # noqa: F401  (the suppression's constant, with its law here)
)

SETTLE_STEPS = 30  # documented: suppressed angles below 0.01 deg within this many steps
CHART_ENTER_SIN = math.sin(math.radians(CHART_ENTER_DEG))  # as the generated header's macros
CHART_LEAVE_SIN = math.sin(math.radians(CHART_LEAVE_DEG))


def rod_direction(th_y: float, th_z: float, dth_y: float, dth_z: float, chart: int
                  ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The rod direction x_B of a mode and its rate relative to the tank, tank components,
    from its angles in `chart` (docs/conventions.md)."""
    cy, sy, cz, sz = math.cos(th_y), math.sin(th_y), math.cos(th_z), math.sin(th_z)
    b = (cz * cy, sz, -cz * sy)  # in the chart's base axes
    db = (-cz * sy * dth_y - sz * cy * dth_z, cz * dth_z, -cz * cy * dth_y + sz * sy * dth_z)
    if chart:  # base M = T turned by +90 deg about x_T: (a, b, c)_M -> (a, -c, b)_T
        return (b[0], -b[2], b[1]), (db[0], -db[2], db[1])
    return b, db


def chart_switch(th_y: float, th_z: float, dth_y: float, dth_z: float, chart: int
                 ) -> tuple[float, float, float, float, int] | None:
    """The switch rule, applied between steps: a mode in chart 0 whose rod direction x_B has
    |x_B . y_T| > sin(CHART_ENTER_DEG) goes to chart 1, a mode in chart 1 with |x_B . y_T| <
    sin(CHART_LEAVE_DEG) back to chart 0. The new angles and rates give the same x_B and
    dx_B/dt (bob position and velocity), to rounding. Returns (theta_y, theta_z, dtheta_y,
    dtheta_z, chart) in the new chart, or None when the mode stays. The generated C function
    <name>_chart_switch does the same arithmetic in the same order."""
    cy, sy, cz, sz = math.cos(th_y), math.sin(th_y), math.cos(th_z), math.sin(th_z)
    b = (cz * cy, sz, -cz * sy)
    db = (-cz * sy * dth_y - sz * cy * dth_z, cz * dth_z, -cz * cy * dth_y + sz * sy * dth_z)
    if chart == 0 and abs(b[1]) > CHART_ENTER_SIN:
        a, da = (b[0], b[2], -b[1]), (db[0], db[2], -db[1])  # T -> M: (a, b, c) -> (a, c, -b)
    elif chart != 0 and abs(b[2]) < CHART_LEAVE_SIN:
        a, da = (b[0], -b[2], b[1]), (db[0], -db[2], db[1])  # M -> T
    else:
        return None
    ty = math.atan2(-a[2], a[0])
    tz = math.atan2(a[1], math.sqrt(a[0] * a[0] + a[2] * a[2]))
    cy, sy, cz, sz = math.cos(ty), math.sin(ty), math.cos(tz), math.sin(tz)
    # dx_B = cz e_y dtheta_y + e_z dtheta_z with orthonormal e_y = (-sy, 0, -cy),
    # e_z = (-sz cy, cz, sz sy)
    dty = (-sy * da[0] - cy * da[2]) / cz
    dtz = -sz * cy * da[0] + cz * da[1] + sz * sy * da[2]
    return ty, tz, dty, dtz, 0 if chart else 1


@dataclass(frozen=True)
class ModeIndex:
    """Where one pendulum's quantities sit in the model vectors."""

    tag: str
    tank: str
    i_theta: tuple[int, int]  # x indices of theta_y, theta_z
    i_rate: tuple[int, int]  # x indices of dtheta_y, dtheta_z
    i_tau: tuple[int, int]  # u indices of tau_y, tau_z
    i_m: int  # p indices
    i_l: int
    i_h: int


def mode_indices(model) -> list[ModeIndex]:
    out = []
    for tank in model.tanks:
        for i in range(1, tank["n_modes"] + 1):
            tag = f"{tank['name']}_{i}"
            out.append(ModeIndex(
                tag=tag,
                tank=tank["name"],
                i_theta=(model.index("x", f"theta_y_{tag}"), model.index("x", f"theta_z_{tag}")),
                i_rate=(model.index("x", f"dtheta_y_{tag}"), model.index("x", f"dtheta_z_{tag}")),
                i_tau=(model.index("u", f"tau_y_{tag}"), model.index("u", f"tau_z_{tag}")),
                i_m=model.index("p", f"m_{tag}"),
                i_l=model.index("p", f"l_{tag}"),
                i_h=model.index("p", f"h_{tag}"),
            ))
    return out


def hinge_damping_coefficient(gamma: float, m: float, length: float, a: float) -> float:
    """C_theta = 2 gamma m l^2 sqrt(a/l) [N m s/rad]; zero without a settling acceleration
    (generator/plant_laws.py: the law the generated plant and its CasADi function run)."""
    return laws.damping_coefficient(gamma, m, length, a)


@dataclass
class SuppressionWindow:
    """Scheduled suppression of some tanks over [start, stop) (s), e.g. a mission phase."""

    tanks: tuple[str, ...]
    start: float
    stop: float
    # mode tag -> (theta_y, theta_z, dtheta_y, dtheta_z) [rad, rad/s] at release; else neutral
    restart: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    phase: str = ""

    def covers(self, tank: str) -> bool:
        return tank in self.tanks or "*" in self.tanks


@dataclass
class AutoSuppression:
    """Suppress a tank when a_x < below, release when a_x > above (hysteresis, m/s^2)."""

    below: float
    above: float
    tanks: tuple[str, ...] | None = None  # None: every tank with modes


@dataclass
class SloshLaws:
    """Per-step hinge-torque law for all pendula, with suppression state and a monitor."""

    modes: list[ModeIndex]
    tank_accel_index: dict[str, int]  # y index of a_axial_<tank>
    gamma: np.ndarray  # damping ratio per mode
    c_fixed: np.ndarray  # constant C_theta per mode (added; N m s/rad)
    step: float
    windows: list[SuppressionWindow] = field(default_factory=list)
    auto: AutoSuppression | None = None
    com_override: dict[str, float] = field(default_factory=dict)  # tank -> liquid CoM height
    angle_bound_deg: float = DEFAULT_ANGLE_BOUND_DEG
    a_low: float = 0.05  # m/s^2: below this, unsuppressed slosh is outside the model's validity
    # tank -> (r_TS_S, C_ST) and the y indices of f_S and domega_S: with them, a suppressed
    # pendulum also gets the hinge torque that holds it at neutral against the tank's lateral
    # specific force (else only the spring does, off neutral by ~a_lat/(l omega_s^2))
    tank_frames: dict = field(default_factory=dict)
    i_specific_force: tuple[int, int, int] | None = None
    i_angular_accel: tuple[int, int, int] | None = None
    damping_law: str = DEFAULT_DAMPING_LAW  # "rod" or "joint" (module docstring)

    def __post_init__(self) -> None:
        if self.damping_law not in DAMPING_LAWS:
            raise ValueError(f"damping_law: got {self.damping_law!r}: expected one of "
                             f"{', '.join(DAMPING_LAWS)}")
        n = len(self.modes)
        self.chart = np.zeros(n, dtype=int)  # per mode, the chart of its angles in x
        self.c_theta = np.zeros(n)
        self.k_sup = np.zeros(n)
        self.c_sup = np.zeros(n)
        self.tau_hold = np.zeros(2 * n)  # per angle, N m, held over the step
        tanks = sorted({m.tank for m in self.modes})
        self.suppressed: dict[str, bool] = dict.fromkeys(tanks, False)
        self.events: list[tuple[float, str, str]] = []  # (t, tank, "suppress"|"release")
        self.monitor = Monitor([m.tag for m in self.modes], self.angle_bound_deg)
        # both angles of every mode, as flat index arrays (theta, rate, tau)
        self._angle_idx = tuple(np.array([i for m in self.modes for i in getattr(m, name)],
                                         dtype=int) for name in ("i_theta", "i_rate", "i_tau"))

    # --- the per-step update -----------------------------------------------------------------
    def update(self, t: float, x: np.ndarray, p: np.ndarray, y: np.ndarray,
               empty: set[str] = frozenset()) -> np.ndarray:
        """Start of a step: new coefficients and suppression flags from the state there.

        Returns the state, with restart values applied to tanks released at this step.
        """
        a_x = {k: max(float(y[i]), 0.0) for k, i in self.tank_accel_index.items()}
        x = self._suppression(t, x, a_x, empty)
        x = self.switch_charts(t, x)
        self.monitor.record_step(t, self.step, x, self.modes, self.suppressed, a_x, self.a_low)
        self.tau_hold[:] = 0.0
        for j, m in enumerate(self.modes):
            mass, length = p[m.i_m], p[m.i_l]
            if self.suppressed.get(m.tank, False):
                self.c_theta[j] = 0.0
                self.k_sup[j], self.c_sup[j] = laws.suppression_coefficients(mass, length,
                                                                             self.step)
                self.tau_hold[2 * j: 2 * j + 2] = self._hold(m, mass, length, p[m.i_h], x, y)
            else:
                self.k_sup[j] = 0.0
                self.c_sup[j] = 0.0
                self.c_theta[j] = (
                    hinge_damping_coefficient(self.gamma[j], mass, length, a_x[m.tank])
                    + self.c_fixed[j]
                )
        return x

    def switch_charts(self, t: float, x: np.ndarray) -> np.ndarray:
        """Re-base the modes that crossed their chart's hysteresis band (`chart_switch`);
        each switch is an event (t, mode, "chart 0" | "chart 1") and counted by the monitor."""
        out = x
        for j, m in enumerate(self.modes):
            new = chart_switch(x[m.i_theta[0]], x[m.i_theta[1]], x[m.i_rate[0]],
                               x[m.i_rate[1]], int(self.chart[j]))
            if new is None:
                continue
            if out is x:
                out = x.copy()
            out[[*m.i_theta, *m.i_rate]] = new[:4]
            self.chart[j] = new[4]
            self.events.append((t, m.tag, f"chart {new[4]}"))
            self.monitor.record_switch(j, t)
        return out

    def _hold(self, m: ModeIndex, mass: float, length: float, hinge: float, x: np.ndarray,
              y: np.ndarray) -> tuple[float, float]:
        """Hinge torques that keep a bob at neutral (rod along -x_T) moving with the tank:
        tau = m f_b . dr/dtheta with f_b the specific force at the neutral bob point (rigid
        with F_S: f_S + domega x r + omega x (omega x r)), dr/dtheta_y = l z_T and
        dr/dtheta_z = -l y_T in chart 0, -l y_T and -l z_T in chart 1 (docs/conventions.md).
        From the step start, held over the step."""
        frame = self.tank_frames.get(m.tank)
        if frame is None or self.i_specific_force is None or self.i_angular_accel is None:
            return 0.0, 0.0
        r_T, C_ST = frame
        tau = laws.hold_torques(float(mass), float(length), float(hinge),
                                [float(v) for v in r_T], [float(v) for v in C_ST.ravel()],
                                [float(v) for v in x[10:13]],
                                [float(y[i]) for i in self.i_specific_force],
                                [float(y[i]) for i in self.i_angular_accel],
                                bool(self.chart[self.modes.index(m)]))
        return float(tau[0]), float(tau[1])

    def torques(self, x: np.ndarray, u: np.ndarray) -> None:
        """Write the hinge torques for state x into u (every stage)."""
        if not self.modes:
            return
        i_th, i_rate, i_tau = self._angle_idx
        # "rod": -C x_B x dx_B/dt, i.e. cos^2(theta_z) on theta_y's rate (plant_laws)
        ty, tz = x[i_th[0::2]], x[i_th[1::2]]
        tau_y, tau_z = laws.hinge_torques(self.c_theta + self.c_sup, self.k_sup, ty, tz,
                                          x[i_rate[0::2]], x[i_rate[1::2]],
                                          self.tau_hold[0::2], self.tau_hold[1::2], 0.0, 0.0,
                                          self.damping_law == "rod", laws.NUMPY)
        u[i_tau[0::2]], u[i_tau[1::2]] = tau_y, tau_z

    def adjust_params(self, p: np.ndarray, tank_liquid: dict[str, float] | None = None
                      ) -> np.ndarray:
        """CoM override while suppressed: translate the tank's whole EMM along its axis so that
        the liquid CoM sits at the given height (eqs. (1) and (2) keep holding, shifted)."""
        if not self.com_override:
            return p
        p = p.copy()
        for tank, height in self.com_override.items():
            if not self.suppressed.get(tank, False):
                continue
            ms = [m for m in self.modes if m.tank == tank]
            i_m0, i_h0 = self._tank_param_index[tank]
            m_liq, shift = laws.com_shift(p[i_m0], p[i_h0],
                                          [(p[m.i_m], p[m.i_l], p[m.i_h]) for m in ms], height)
            if m_liq <= 0:
                continue
            p[i_h0] += shift
            for m in ms:
                p[m.i_h] += shift
        return p

    def bind_params(self, model) -> None:
        self._tank_param_index = {
            t["name"]: (model.index("p", f"m0_{t['name']}"), model.index("p", f"h0_{t['name']}"))
            for t in model.tanks
        }

    def _suppression(self, t: float, x: np.ndarray, a_x: dict[str, float], empty: set[str]
                     ) -> np.ndarray:
        """New suppression flags (schedule, automatic, empty tanks); a tank released now
        restarts from neutral or from the restart values of the window that just ended."""
        x = x.copy()
        eps = 1e-6 * self.step  # step times are sums of steps: 300 x 0.01 s = 2.99999...
        for tank, was in self.suppressed.items():
            on = tank in empty
            on = on or any(w.covers(tank) and w.start - eps <= t < w.stop - eps
                           for w in self.windows)
            if self.auto is not None and (self.auto.tanks is None or tank in self.auto.tanks):
                threshold = self.auto.above if was else self.auto.below
                on = on or a_x.get(tank, 0.0) < threshold
            if on and not was:
                self.events.append((t, tank, "suppress"))
            elif was and not on:
                self.events.append((t, tank, "release"))
                # restart values belong to a window whose end is this release (not to an
                # older window, when automatic suppression releases later)
                ended = [w for w in self.windows
                         if w.covers(tank) and w.stop - eps <= t < w.stop + self.step - eps]
                restart = max(ended, key=lambda w: w.stop).restart if ended else {}
                for j, m in enumerate(self.modes):
                    if m.tank == tank:
                        self.chart[j] = 0  # restart values are chart-0 angles
                        values = restart.get(m.tag, (0.0, 0.0, 0.0, 0.0))
                        for i, v in zip((*m.i_theta, *m.i_rate), values, strict=True):
                            x[i] = v
            self.suppressed[tank] = on
        return x


def rod_angle(theta_y: float, theta_z: float) -> float:
    """Angle psi [rad] of the pendulum rod from the tank axis: cos psi = cos ty cos tz, taken
    as atan2(sin psi, cos psi) with sin^2 psi = sin^2 ty + cos^2 ty sin^2 tz, accurate to
    rounding at every angle (acos(cos ty cos tz) has an error ~1e-16/psi: 2e-10 rad, 4e-4
    relative, for a suppressed bob at 5e-7 rad). The C loop uses the same formula."""
    sy, cy, sz = math.sin(theta_y), math.cos(theta_y), math.sin(theta_z)
    return math.atan2(math.sqrt(sy * sy + cy * cy * sz * sz), cy * math.cos(theta_z))


class Monitor:
    """Validity of the pendulum model, per mode: largest rod angle psi from the tank axis
    (time, value), time beyond the bound, unsuppressed time with a_x below a_low (no restoring
    force), the closest approach to the singularity of the chart in use (largest |theta_z|),
    and the chart switches (times): each is a passage of the rod beyond CHART_ENTER_DEG from
    the tank's x-z plane (or back within CHART_LEAVE_DEG of it)."""

    def __init__(self, tags: list[str], bound_deg: float):
        self.tags = tags
        self.bound = math.radians(bound_deg)
        n = len(tags)
        self.max_psi = np.zeros(n)
        self.t_max_psi = np.zeros(n)
        self.time_beyond = np.zeros(n)
        self.low_accel_time = np.zeros(n)
        self.max_theta_z = np.zeros(n)
        self.switch_times: list[list[float]] = [[] for _ in range(n)]

    def record_switch(self, j: int, t: float) -> None:
        self.switch_times[j].append(float(t))

    def record_step(self, t, h, x, modes, suppressed, a_x, a_low) -> None:
        for j, m in enumerate(modes):
            ty, tz = x[m.i_theta[0]], x[m.i_theta[1]]
            psi = rod_angle(ty, tz)
            if psi > self.max_psi[j]:
                self.max_psi[j], self.t_max_psi[j] = psi, t
            if psi > self.bound:
                self.time_beyond[j] += h
            if not suppressed.get(m.tank, False) and a_x.get(m.tank, 0.0) < a_low:
                self.low_accel_time[j] += h
            self.max_theta_z[j] = max(self.max_theta_z[j], abs(tz))

    def summary(self) -> list[dict]:
        return [
            {
                "mode": tag,
                "max_angle_deg": math.degrees(self.max_psi[j]),
                "t_max_angle": float(self.t_max_psi[j]),
                "time_beyond_bound_s": float(self.time_beyond[j]),
                "unsuppressed_low_accel_s": float(self.low_accel_time[j]),
                "max_abs_theta_z_deg": math.degrees(self.max_theta_z[j]),
                "chart_switches": len(self.switch_times[j]),
                "t_chart_switches": list(self.switch_times[j]),
            }
            for j, tag in enumerate(self.tags)
        ]

    def warnings(self) -> list[str]:
        out = []
        for row in self.summary():
            if row["time_beyond_bound_s"] > 0:
                out.append(f"{row['mode']}: angle beyond {math.degrees(self.bound):g} deg for "
                           f"{row['time_beyond_bound_s']:.3g} s (max {row['max_angle_deg']:.3g} "
                           f"deg at t = {row['t_max_angle']:.6g} s)")
            if row["unsuppressed_low_accel_s"] > 0:
                out.append(f"{row['mode']}: {row['unsuppressed_low_accel_s']:.3g} s unsuppressed "
                           "with almost no settling acceleration")
            if row["chart_switches"]:
                out.append(f"{row['mode']}: {row['chart_switches']} chart switches (rod beyond "
                           f"{CHART_ENTER_DEG:g} deg from the tank's x-z plane), first at "
                           f"t = {row['t_chart_switches'][0]:.6g} s")
            if row["max_abs_theta_z_deg"] > 80:
                out.append(f"{row['mode']}: |theta_z| reached {row['max_abs_theta_z_deg']:.3g} "
                           "deg, near the joint singularity at 90 deg")
        return out
