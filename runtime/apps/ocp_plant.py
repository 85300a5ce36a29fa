"""The whole vehicle as one CasADi function for optimal control: zdot = f(z, u, p).

A thin adapter over what the generator ships (the equations `generated/<v>/<v>_xdot.casadi`),
with the interface of the planned `slosh.runtime.core.casadi_plant` (issue 24 item 1), so the
transcription in runtime/apps/optimize.py does not care which one is underneath:

    plant = load("alina_like", loads={"BOT1": 79.25, ...}, mass_ranges={"BOT1": (20, 80)})
    plant.f(z, u, p) -> zdot      # casadi.Function, SX
    plant.z_names, plant.u_names, plant.p_names, plant.p_nominal, plant.z0

z is the plant's state (the model state x, then m_liq_<tank>), u the generated C plant's inputs
in its order (docs/plant.md), p the model's nominal parameter vector (dry mass properties; the
draining tanks' entries are overwritten by their tables, as in the C plant).

What this adapter approximates (the C plant is the truth; the replay measures the difference):
- tank tables: per draining tank that holds liquid, every table column as a Chebyshev
  polynomial in the liquid mass, least-squares fitted to the table over `mass_ranges`
  (`fit_error` gives the largest deviation on a fine grid, relative to each column's scale);
  empty tanks keep their (floored) values at the start, constant;
- feeds: the tank each branch drains is the one that drains at the start (a series switch
  inside the horizon is not modelled);
- hinge damping: the rod law tau = -C (cos^2 theta_z dtheta_y, dtheta_z) with
  C = 2 gamma m l^2 sqrt(a_x / l), gamma held at the value given (the plant's correlation at
  the start), a_x approximated by the thrust and external force along x_T over the total mass
  (the rotational terms of the true a_axial are left out);
- no flame-out, no suppression (the transcription freezes the pendula of empty tanks at
  neutral, where the plant holds them), commands not clipped (the NLP bounds them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from slosh.generator import propellant as gp
from slosh.generator.plant import EMPTY, G0
from slosh.generator.spec import VehicleSpec
from slosh.runtime.core.propellant import MCI

__all__ = ["CasadiPlant", "build"]

FIT_DEGREE = 9  # Chebyshev degree of the table fits
FIT_SAMPLES = 80


@dataclass
class CasadiPlant:
    """The vehicle as a CasADi function (see the module docstring)."""

    name: str
    f: ca.Function
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    p_names: tuple[str, ...]
    p_nominal: np.ndarray
    z0: np.ndarray
    nx: int
    mode_tags: tuple[str, ...]
    mode_tank: tuple[str, ...]
    total_mass: ca.Function  # (z, p) -> kg
    fit_error: dict[str, float] = field(default_factory=dict)
    fit_range: dict[str, tuple[float, float]] = field(default_factory=dict)  # kg per tank

    def index(self, kind: str, name: str) -> int:
        names = {"z": self.z_names, "u": self.u_names, "p": self.p_names}[kind]
        return names.index(name)


def _cheb_fit(m: np.ndarray, v: np.ndarray, lo: float, hi: float):
    s = 2.0 * (m - lo) / (hi - lo) - 1.0
    return np.polynomial.chebyshev.chebfit(s, v, FIT_DEGREE)


def _cheb_eval(c: np.ndarray, m, lo: float, hi: float):
    """Clenshaw's recurrence on a CasADi (or float) argument."""
    s = 2.0 * (m - lo) / (hi - lo) - 1.0
    b1, b2 = 0.0, 0.0
    for ck in c[:0:-1]:
        b1, b2 = 2.0 * s * b1 - b2 + float(ck), b1
    return s * b1 - b2 + float(c[0])


def rotate_direction_sx(d0, ay, az):
    """The nominal direction turned about F_S y by ay, then about F_S z by az
    (runtime/core/propulsion.rotate_direction)."""
    cy, sy, cz, sz = ca.cos(ay), ca.sin(ay), ca.cos(az), ca.sin(az)
    e0, e1, e2 = cy * d0[0] + sy * d0[2], d0[1], -sy * d0[0] + cy * d0[2]
    return ca.vertcat(cz * e0 - sz * e1, sz * e0 + cz * e1, e2)


def build(model, spec: VehicleSpec, plant_u_names: tuple[str, ...], loads: dict[str, float],
          mass_ranges: dict[str, tuple[float, float]], gammas: dict[str, float]) -> CasadiPlant:
    """The adapter for a generated `model` (casadi backend) of `spec` (with the loads applied).

    loads: liquid mass per draining tank at the start [kg]; mass_ranges: the masses the
    horizon can reach per tank [kg] (the fit interval); gammas: damping ratio per mode tag."""
    xdot = model.function("xdot")
    nx, nu_m = model.nx, len(model.inputs)
    tanks = list(spec.tanks)
    tank_names = [t.name for t in tanks]
    z_names = tuple(model.states) + tuple(f"m_liq_{n}" for n in tank_names)
    nz, nuu = len(z_names), len(plant_u_names)
    z = ca.SX.sym("z", nz)
    u = ca.SX.sym("u", nuu)
    p = ca.SX.sym("p", len(model.params))
    ui = {n: i for i, n in enumerate(plant_u_names)}
    masses0 = np.array([float(loads.get(t.name, gp.liquid_mass(t))) for t in tanks])
    mci = MCI(spec, model)
    p_start = mci.params(masses0, np.zeros(len(tanks)))  # floored values of empty tanks

    # --- propulsion: force, torque, mass flow (the feed topology of the start) -------------
    F = ca.SX.zeros(3)
    T = ca.SX.zeros(3)
    mdot = [ca.SX(0.0) for _ in tanks]
    for prop in spec.propulsion:
        levels = []
        for k, unit in enumerate(prop.units):
            if prop.kind == "engine":
                lv = u[ui[f"throttle_{prop.name}"]]
                d = np.asarray(unit.direction, dtype=float)
                if prop.gimbal_max > 0.0:
                    dv = rotate_direction_sx(d, u[ui[f"tvc_y_{prop.name}"]],
                                             u[ui[f"tvc_z_{prop.name}"]])
                else:
                    dv = ca.DM(d)
            else:
                lv = u[ui[f"level_{prop.name}_{k + 1}"]]
                dv = ca.DM(np.asarray(unit.direction, dtype=float))
            levels.append(lv)
            f_unit = lv * prop.thrust * dv
            F += f_unit
            T += ca.cross(ca.DM(np.asarray(unit.position, dtype=float)), f_unit)
        total = sum(levels) * prop.thrust / (prop.isp * G0)
        for kind, branches in prop.feeds:
            share = (total if kind == "propellant" else
                     total * prop.mixture_ratio / (1.0 + prop.mixture_ratio)
                     if kind == "oxidizer" else total / (1.0 + prop.mixture_ratio))
            active = []
            for branch in branches:
                for tname in branch:
                    i = tank_names.index(tname)
                    if masses0[i] > EMPTY:
                        active.append(i)
                        break
            for i in active:
                mdot[i] = mdot[i] - share / len(active)
    F_ext = ca.vertcat(*[u[ui[f"F_ext_S_{c}"]] for c in "xyz"])
    T_ext = ca.vertcat(*[u[ui[f"T_ext_S_{c}"]] for c in "xyz"])
    g_N = ca.vertcat(*[u[ui[f"g_N_{c}"]] for c in "xyz"])

    # --- parameters from the liquid masses (tables as polynomials, rates by the chain rule) ---
    pv = [p[i] for i in range(p.shape[0])]
    pidx = {n: i for i, n in enumerate(model.params)}
    fit_error: dict[str, float] = {}
    for k, tank in enumerate(tanks):
        if not tank.drains:
            continue
        if masses0[k] <= 10 * EMPTY or tank.name not in mass_ranges:
            for i, n in enumerate(model.params):  # an empty tank: its start values, constant
                if n.endswith(f"_{tank.name}") or f"_{tank.name}_" in n:
                    pv[i] = float(p_start[i])
            continue
        lo, hi = mass_ranges[tank.name]
        table = gp.parameter_table(tank)
        ms = lo + (hi - lo) * 0.5 * (1 - np.cos(np.linspace(0, math.pi, FIT_SAMPLES)))
        vals = np.array([table.evaluate(float(mm))[0] for mm in ms])
        mk = z[nx + k]
        md = mdot[k]
        cols = ["m0", "h0", "I0_yy"]
        for i in range(1, tank.n_modes + 1):
            cols += [f"m_{tank.name}_{i}", f"l_{tank.name}_{i}", f"h_{tank.name}_{i}"]
        fine = np.linspace(lo, hi, 4 * FIT_SAMPLES)
        vfine = np.array([table.evaluate(float(mm))[0] for mm in fine])
        for j, col in enumerate(cols):
            c = _cheb_fit(ms, vals[:, j], lo, hi)
            scale = max(float(np.max(np.abs(vfine[:, j]))), 1e-12)
            err = float(np.max(np.abs(_cheb_eval(c, fine, lo, hi) - vfine[:, j]))) / scale
            key = col if j >= 3 else f"{col}_{tank.name}"
            fit_error[key] = err
            pv[pidx[key]] = _cheb_eval(c, mk, lo, hi)
            if j == 2:
                pv[pidx[f"I0_zz_{tank.name}"]] = pv[pidx[key]]
            rate = None
            if j == 1:
                rate = (f"dh0_{tank.name}", f"ddh0_{tank.name}")
            elif j >= 3 and j % 3 in (1, 2):
                base = key.split("_", 1)[1]
                rate = (f"d{col[0]}_{base}", f"dd{col[0]}_{base}")
            if rate is not None:  # d/dm by the derivative series (d s/d m = 2 / (hi - lo))
                c1 = np.polynomial.chebyshev.chebder(c) * (2.0 / (hi - lo))
                c2 = np.polynomial.chebyshev.chebder(c1) * (2.0 / (hi - lo))
                pv[pidx[rate[0]]] = _cheb_eval(c1, mk, lo, hi) * md
                pv[pidx[rate[1]]] = _cheb_eval(c2, mk, lo, hi) * md ** 2
    p_eff = ca.vertcat(*pv)

    # --- hinge damping (rod law) ------------------------------------------------------------
    m_total = p_eff[pidx["m_dry"]]
    for t in tanks:
        m_total += p_eff[pidx[f"m0_{t.name}"]]
        for i in range(1, t.n_modes + 1):
            m_total += p_eff[pidx[f"m_{t.name}_{i}"]]
    x = z[:nx]
    u_m = [ca.SX(0.0)] * nu_m
    mi = {n: i for i, n in enumerate(model.inputs)}
    for j, c in enumerate("xyz"):
        u_m[mi[f"F_S_{c}"]] = F[j] + F_ext[j]
        u_m[mi[f"T_S_{c}"]] = T[j] + T_ext[j]
        u_m[mi[f"g_N_{c}"]] = g_N[j]
    sidx = {n: i for i, n in enumerate(model.states)}
    tags, mode_tank = [], []
    for t in tanks:
        x_T = np.asarray(t.dcm_ST, dtype=float)[:, 0]
        a_x = ca.dot(ca.DM(x_T), F + F_ext) / m_total
        for i in range(1, t.n_modes + 1):
            tag = f"{t.name}_{i}"
            tags.append(tag)
            mode_tank.append(t.name)
            gam = float(gammas.get(tag, 0.0))
            tz = x[sidx[f"theta_z_{tag}"]]
            dy, dz = x[sidx[f"dtheta_y_{tag}"]], x[sidx[f"dtheta_z_{tag}"]]
            ty_ext = u[ui[f"tau_y_ext_{tag}"]]
            tz_ext = u[ui[f"tau_z_ext_{tag}"]]
            if gam > 0.0:
                m_b, l_b = p_eff[pidx[f"m_{tag}"]], p_eff[pidx[f"l_{tag}"]]
                C = 2.0 * gam * m_b * l_b ** 2 * ca.sqrt(ca.fmax(a_x, 0.0) / l_b)
                ty_ext = ty_ext - C * ca.cos(tz) ** 2 * dy
                tz_ext = tz_ext - C * dz
            u_m[mi[f"tau_y_{tag}"]] = ty_ext
            u_m[mi[f"tau_z_{tag}"]] = tz_ext
    dx = xdot(x, ca.vertcat(*u_m), p_eff)
    zdot = ca.vertcat(dx, *mdot)
    f = ca.Function("f", [z, u, p], [zdot], ["z", "u", "p"], ["zdot"])
    z0 = np.concatenate([model.initial_state(), masses0])
    mass_fn = ca.Function("m_total", [z, p], [m_total])
    return CasadiPlant(model.name, f, z_names, tuple(plant_u_names), tuple(model.params),
                       np.asarray(model.nominal_params(), dtype=float), z0, nx, tuple(tags),
                       tuple(mode_tank), mass_fn, fit_error, dict(mass_ranges))
