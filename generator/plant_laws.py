"""The vehicle's continuous-time laws, written once for numbers and for CasADi expressions.

The generated C plant (templates/c/plant.c.j2) runs these laws in C; the runtime's Python
engine (runtime/core/propulsion.py, slosh_laws.py, propellant.py) and the plant's CasADi
function (generator/emit_casadi_plant.py) call the functions here, so there is one Python copy.
Every function takes an `Ops` (FLOAT: Python floats, `a if c else b`; NUMPY: arrays of
modes, where the law has no branch on them; CASADI: SX/MX, `casadi.if_else`) and keeps the
C's arithmetic order, so that the float results equal the C's to rounding. Conditions are
written as comparisons that both backends evaluate.

Laws (docs/plant.md, docs/physics.md §4.3):
  unit level      0 when off (<= 0) or flamed out, else clipped to the throttle range
  TVC             nominal direction turned about F_S y, then F_S z, angles clipped to the limit
  feeds           total flow = sum(levels) F / (Isp g0), split O/F by the mixture ratio, shared
                  by the parallel branches that still hold liquid (first tank in series > EMPTY)
  MCI rates       dq/dt = q'(m) mdot, d2q/dt2 = q''(m) mdot^2; mode masses floored
  damping         C_theta = 2 gamma m l^2 sqrt(a/l) (+ constant); law "rod" puts cos^2 theta_z
                  on theta_y's rate, "joint" damps both rates alike
  suppression     k = J omega_s^2, c = 2 J omega_s, J = m l^2, omega_s = SUPPRESS_OMEGA_H / h;
                  hold torque m f . dr/dtheta at the neutral bob point
  CoM override    a suppressed tank's EMM shifted along its axis to put the liquid CoM at a height
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from slosh.generator.plant import EMPTY, G0, SUPPRESS_OMEGA_H

__all__ = ["CASADI", "FLOAT", "NUMPY", "Ops", "com_shift", "cross", "damping_coefficient",
           "feed_share", "hinge_torques", "hold_torques", "rate_terms", "rotate_direction",
           "suppression_coefficients", "unit_level"]


@dataclass(frozen=True)
class Ops:
    """The functions a law needs, for one kind of number."""

    sin: Callable
    cos: Callable
    sqrt: Callable
    fmin: Callable
    fmax: Callable
    if_else: Callable  # (condition, value if true, value if false)
    symbolic: bool


def _py_if(c, a, b):
    return a if c else b


FLOAT = Ops(math.sin, math.cos, math.sqrt, min, max, _py_if, False)
NUMPY = Ops(np.sin, np.cos, np.sqrt, np.minimum, np.maximum, np.where, False)  # arrays


def _casadi_ops() -> Ops:
    import casadi as ca

    return Ops(ca.sin, ca.cos, ca.sqrt, ca.fmin, ca.fmax, ca.if_else, True)


class _Lazy:
    """CASADI resolved on first use, so that numeric users need not import casadi."""

    _ops: Ops | None = None

    def __getattr__(self, key: str) -> Any:
        if _Lazy._ops is None:
            _Lazy._ops = _casadi_ops()
        return getattr(_Lazy._ops, key)


CASADI: Any = _Lazy()


def unit_level(v, lo: float, hi: float, flamed_out, ops: Ops = FLOAT):
    """Throttle level of one unit: 0 when the command is <= 0, below half the minimum throttle
    `lo` (a small command for "off" does not ignite the engine) or the propulsor flamed out,
    else the command clipped to [lo, hi] (runtime Propulsion.levels, C unit_level)."""
    on = ops.if_else(v < 0.5 * lo, 0.0, ops.fmin(ops.fmax(v, lo), hi))
    on = ops.if_else(v <= 0.0, 0.0, on)
    return ops.if_else(flamed_out, 0.0, on) if ops.symbolic else (0.0 if flamed_out else on)


def rotate_direction(d0: Sequence, ay, az, ops: Ops = FLOAT) -> tuple:
    """Nominal thrust direction d0 turned by the TVC angles: first about F_S y by ay, then about
    F_S z by az (Rz(az) Ry(ay) d0 written out, in the C's order)."""
    cy, sy, cz, sz = ops.cos(ay), ops.sin(ay), ops.cos(az), ops.sin(az)
    e0, e1, e2 = cy * d0[0] + sy * d0[2], d0[1], -sy * d0[0] + cy * d0[2]
    return (cz * e0 - sz * e1, sz * e0 + cz * e1, e2)


def clip_gimbal(a, limit: float, ops: Ops = FLOAT):
    """A TVC angle clipped to +-limit."""
    return ops.fmin(ops.fmax(a, -limit), limit)


def cross(a: Sequence, b: Sequence) -> tuple:
    """a x b of 3-sequences, component by component (the C's order)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def total_flow(levels_sum, thrust: float, isp: float):
    """Mass flow [kg/s] of a propulsor whose units' levels sum to levels_sum."""
    return levels_sum * thrust / (isp * G0)


def feed_share(kind: str, total, mixture_ratio: float):
    """The part of a propulsor's flow one feed carries: 'propellant' all, 'oxidizer' MR/(1+MR),
    'fuel' 1/(1+MR)."""
    if kind == "propellant":
        return total
    if kind == "oxidizer":
        return total * mixture_ratio / (1.0 + mixture_ratio)
    return total / (1.0 + mixture_ratio)


def holds_liquid(m):
    """The condition a tank in a feed branch drains on (and a feed stays lit on)."""
    return m > EMPTY


def rate_terms(d1, d2, mdot) -> tuple:
    """First and second time rates of a table value q(m) at constant flow: (q' mdot, q'' mdot^2)."""
    return d1 * mdot, d2 * (mdot * mdot)


def damping_coefficient(gamma, m, length, a, ops: Ops = FLOAT):
    """C_theta = 2 gamma m l^2 sqrt(a/l) [N m s/rad]; zero without a settling acceleration a."""
    if not ops.symbolic:
        return 2.0 * gamma * m * (length * length) * math.sqrt(a / length) if a > 0.0 else 0.0
    return ops.if_else(a > 0.0,
                       2.0 * gamma * m * (length * length) * ops.sqrt(ops.fmax(a, 0.0) / length),
                       0.0)


def suppression_coefficients(m, length, step) -> tuple:
    """(k, c) of the critically damped hinge spring-damper of a suppressed mode: J omega_s^2,
    2 J omega_s with J = m l^2 and omega_s = SUPPRESS_OMEGA_H / step."""
    omega_s = SUPPRESS_OMEGA_H / step
    J = m * length * length
    return J * (omega_s * omega_s), 2.0 * J * omega_s


def hinge_torques(c, k, theta_y, theta_z, rate_y, rate_z, hold_y, hold_z, ext_y, ext_z,
                  rod, ops: Ops = FLOAT) -> tuple:
    """Hinge torques of one mode: -C_r dtheta - k theta + hold + external, with C_r =
    C cos^2(theta_z) on theta_y's rate for the law "rod" (rod true), C otherwise."""
    cz = ops.cos(theta_z)
    if ops.symbolic:
        cy = ops.if_else(rod, c * (cz * cz), c)
    else:
        cy = c * (cz * cz) if rod else c
    return ((-cy * rate_y - k * theta_y + hold_y) + ext_y,
            (-c * rate_z - k * theta_z + hold_z) + ext_z)


def hold_torques(mass, length, hinge, r_T: Sequence, C_ST: Sequence, omega: Sequence,
                 f_S: Sequence, domega: Sequence, chart, ops: Ops = FLOAT) -> tuple:
    """Hinge torques that hold a bob at neutral (rod along -x_T) moving with the tank:
    m f . dr/dtheta with f the specific force at the neutral bob point, f_S + domega x r +
    omega x (omega x r), r = r_T + (h - l) x_T; dr/dtheta = (l z_T, -l y_T) in chart 0,
    (-l y_T, -l z_T) in chart 1. C_ST row major (9 numbers)."""
    r = [r_T[c] + (hinge - length) * C_ST[3 * c] for c in range(3)]
    wr = cross(omega, r)
    a1, a2 = cross(domega, r), cross(omega, wr)
    f = [f_S[c] + a1[c] + a2[c] for c in range(3)]
    fy = f[0] * C_ST[1] + f[1] * C_ST[4] + f[2] * C_ST[7]
    fz = f[0] * C_ST[2] + f[1] * C_ST[5] + f[2] * C_ST[8]
    c0 = (mass * length * fz, -mass * length * fy)
    c1 = (-mass * length * fy, -mass * length * fz)
    if ops.symbolic:
        return (ops.if_else(chart, c1[0], c0[0]), ops.if_else(chart, c1[1], c0[1]))
    return c1 if chart else c0


def com_shift(m0, h0, modes: Sequence[tuple], height) -> tuple:
    """(liquid mass, shift) of the CoM override: modes as (m_i, l_i, h_i); the shift moves the
    liquid CoM (m0 h0 + sum m_i (h_i - l_i)) / m_liq to `height`."""
    m_liq = m0
    for mi, _, _ in modes:
        m_liq = m_liq + mi
    if isinstance(m_liq, float) and not m_liq > 0.0:  # numbers: no liquid, no shift
        return m_liq, 0.0
    moment = m0 * h0
    for mi, li, hi in modes:
        moment = moment + mi * (hi - li)
    return m_liq, height - moment / m_liq
