"""Run a scenario on a generated model: the plant, with everything the paper keeps outside it.

One step of length h (fixed-step RK4, or an adaptive DOP853 segment), in this order:
1. discrete updates at the step start: GNC at its own rate (zero-order hold of its commands),
   slosh laws (damping coefficients from the live axial specific force, suppression flags,
   release with restart values), flame-out checks;
2. continuous integration of the plant state together with the tank liquid masses; at every
   stage the MCI block maps the masses to the slosh parameters and their rates, the engines map
   commands to force and torque at F_S, and the laws give the hinge torques.
A step is shortened so that a tank that runs dry does so exactly at a step end (masses never go
negative, the consumed propellant equals the integral of the mass flow).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from slosh.generator.layout import build_layout, nominal_parameters
from slosh.generator.plant import GAMMA_REFRESH
from slosh.generator.spec import VehicleSpec
from slosh.generator.vehicle import load_vehicle
from slosh.runtime.core.integrate import normalize_quaternion, rk4_step
from slosh.runtime.core.model import Model, load_model
from slosh.runtime.core.plantloop import PlantLoop
from slosh.runtime.core.propellant import MCI
from slosh.runtime.core.propulsion import Commands, Propulsion
from slosh.runtime.core.results import Results
from slosh.runtime.core.scenario import Scenario, apply_loads, check_propulsion, initial_state
from slosh.runtime.core.slosh_laws import SloshLaws, mode_indices

__all__ = ["GAMMA_REFRESH", "Simulation", "View", "damping_vector", "initial_state", "run"]


def damping_vector(model: Model, sc: Scenario) -> np.ndarray:
    """Constant hinge damping coefficient C_theta [N m s/rad] per mode (scenario values)."""
    modes = mode_indices(model)
    return np.array([sc.damping.get(m.tag, sc.damping_default) for m in modes])


@dataclass(slots=True)
class View:
    """What a GNC callback sees at its update: read-only copies, named access."""

    t: float
    x: np.ndarray
    y: np.ndarray
    masses: np.ndarray
    model: Model
    spec: VehicleSpec

    def state(self, name: str) -> float:
        return float(self.x[self.model.index("x", name)])

    def output(self, name: str) -> float:
        return float(self.y[self.model.index("y", name)])


class Simulation:
    """The assembled plant + runtime for one scenario (reusable by campaigns)."""

    def __init__(self, sc: Scenario, model: Model | None = None, spec: VehicleSpec | None = None):
        self.sc = sc
        self.model = model or load_model(sc.vehicle, backend=sc.backend)
        self.spec = apply_loads(sc, spec or load_vehicle(sc.vehicle))
        check_propulsion(sc, self.spec)
        m = self.model
        # The spec may differ from the one the model was built from in values only (a
        # dispersed campaign run): same layout, its own nominal parameters and initial state.
        lay = build_layout(self.spec)
        if lay.states != m.states or lay.params != m.params:
            raise ValueError(f"vehicle {self.spec.name}: its structure differs from the "
                             f"generated model {m.name} (regenerate it)")
        self.modes = mode_indices(m)
        self.mci = MCI(self.spec, m, np.array(nominal_parameters(self.spec)))
        self.prop = Propulsion(self.spec.propulsion, [t.name for t in self.spec.tanks],
                               self.spec.name)
        tank_of_mode = [self.spec.tanks[[t.name for t in self.spec.tanks].index(md.tank)]
                        for md in self.modes]
        self._gamma_fixed = np.array([
            self._fixed_gamma(md.tag, tank, md.tag.rsplit("_", 1)[1])
            for md, tank in zip(self.modes, tank_of_mode, strict=True)
        ], dtype=object)
        self.laws = SloshLaws(
            modes=self.modes,
            tank_accel_index={t["name"]: m.index("y", f"a_axial_{t['name']}") for t in m.tanks
                              if t["n_modes"] > 0},
            gamma=np.zeros(len(self.modes)),
            c_fixed=damping_vector(m, sc),
            step=sc.step,
            windows=sc.windows,
            auto=sc.auto,
            com_override=sc.com_override,
            angle_bound_deg=sc.angle_bound_deg,
            a_low=sc.low_accel,
            tank_frames={t.name: (np.array(t.position, dtype=float),
                                  np.array(t.dcm_ST, dtype=float)) for t in self.spec.tanks},
            i_specific_force=tuple(m.index("y", f"f_S_{c}") for c in "xyz"),
            i_angular_accel=tuple(m.index("y", f"domega_S_{c}") for c in "xyz"),
            damping_law=sc.damping_law,
        )
        self.laws.bind_params(m)
        self.commands = Commands(dict(sc.throttle), dict(sc.tvc),
                                 {k: list(v) for k, v in sc.thrusters.items()})
        self.extra_force = np.zeros(3)
        self._step_params = None  # parameters over the current step (MCI.step_params)
        self._commands_version = 0  # bumped by every GNC update
        self._thrust_key: tuple | None = None  # (commands version, flame-outs) of _thrust
        self._thrust = (np.zeros(3), np.zeros(3))
        self._gamma_held: dict[str, tuple[float, float, float]] = {}
        self.extra_torque = np.zeros(3)
        self.controller = (sc.gnc(m, self.spec, sc.gnc_options) if sc.gnc is not None else None)
        self.environment = (sc.environment(m, self.spec, sc.environment_options)
                            if sc.environment is not None else None)

    def _fixed_gamma(self, tag: str, tank, number: str):
        """Damping ratio of a mode: scenario, then vehicle file; None = correlation/zero."""
        if tag in self.sc.ratio:
            return self.sc.ratio[tag]
        if self.sc.ratio_default is not None:
            return self.sc.ratio_default
        if tank.damping_ratio is not None:
            return tank.damping_ratio[int(number) - 1]
        return None

    def gammas(self, a_x: dict[str, float], masses: np.ndarray) -> np.ndarray:
        out = np.zeros(len(self.modes))
        for j, md in enumerate(self.modes):
            g = self._gamma_fixed[j]
            out[j] = g if g is not None else self._correlation(md.tank, a_x.get(md.tank, 0.0),
                                                               masses)
        return out

    def _correlation(self, tank: str, a: float, masses: np.ndarray) -> float:
        """Correlation damping ratio of a tank (the same for all its modes), re-evaluated when
        a_x moved by more than 1 % or the tank's liquid mass by more than 0.1 % since the
        last evaluation (GAMMA_REFRESH): gamma varies like a^(-1/4) and smoothly with depth,
        so the held value is within ~0.3 % of the exact one, at a fraction of the cost."""
        m = float(masses[self.mci.names.index(tank)])
        held = self._gamma_held.get(tank)
        if held is not None:
            a0, m0, g0 = held
            if abs(a - a0) <= GAMMA_REFRESH[0] * a0 and abs(m - m0) <= GAMMA_REFRESH[1] * m0:
                return g0
        g = self.mci.correlation_damping(tank, a, masses)
        self._gamma_held[tank] = (a, m, g)
        return g

    # --- the right-hand side ---------------------------------------------------------------
    def inputs(self, t: float, x: np.ndarray, masses: np.ndarray, mdot: np.ndarray):
        m = self.model
        pk = self._step_params
        p = self.laws.adjust_params(pk(masses) if pk is not None else
                                    self.mci.step_params(masses, mdot)(masses))
        u = np.zeros(m.nu)
        F, T = self._propulsion()
        ext_F, ext_T, g = self.external(t, x)
        u[0:3] = F + ext_F
        u[3:6] = T + ext_T
        u[6:9] = g
        self.laws.torques(x, u)
        return u, p

    def external(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Force and torque at F_S besides the thrust, and gravity: the GNC's extra loads plus
        the scenario's signals, plus the environment's at (t, x). Summed in this order in both
        engines (the C plant adds the thrust to the result, as above)."""
        sc = self.sc
        ext_F = self.extra_force + sc.force_S(t)
        ext_T = self.extra_torque + sc.torque_S(t)
        g = sc.gravity_N(t)
        if self.environment is not None:
            env = self.environment(t, x)
            ext_F = ext_F + env.get("force_S", 0.0)
            ext_T = ext_T + env.get("torque_S", 0.0)
            g = g + env.get("gravity_N", 0.0)
        return ext_F, ext_T, g

    def rhs(self, t: float, z: np.ndarray) -> np.ndarray:
        """Plant and tank masses. The mass flows are those fixed at the step start: commands
        are held over a step and the step ends where a tank runs dry, so they are exact."""
        nx = self.model.nx
        x, masses = z[:nx], np.maximum(z[nx:], 0.0)
        mdot = self._mdot
        u, p = self.inputs(t, x, masses, mdot)
        return np.concatenate([self.model.xdot(x, u, p, self.laws.chart), mdot])

    # --- the loop --------------------------------------------------------------------------
    def run(self, progress=None) -> Results:
        sc, m = self.sc, self.model
        x = initial_state(m, sc, self.spec)
        masses = self.mci.initial_masses()
        if sc.engine == "c":
            return PlantLoop(self).run(progress)
        res = Results(m.name, m.states, m.outputs, extra_names=self.extra_names())
        say = progress or (lambda frac: None)
        t, t_end, h = sc.t0, sc.t0 + sc.duration, sc.step
        next_gnc = t
        k = 0
        wall = time.perf_counter()
        y = self._outputs(t, x, masses)
        if self.controller is not None:  # the first sample already flies the GNC's commands
            self._gnc_update(t, x, y, masses)
            next_gnc += 1.0 / sc.gnc_rate
            y = self._outputs(t, x, masses)
        self._record(res, t, x, y, masses)
        stopped = ""
        while t < t_end - 1e-12 * max(1.0, abs(t_end)):
            # 1. discrete updates
            if self.controller is not None and t >= next_gnc - 1e-9 / sc.gnc_rate:
                self._gnc_update(t, x, y, masses)
                next_gnc += 1.0 / sc.gnc_rate
                y = self._outputs(t, x, masses)  # the slosh laws see the new commands' a_x
            for name in self.prop.check_flameout(t, masses):
                res.events.append((t, name, "flame-out"))
            a_x = {n: max(float(y[i]), 0.0) for n, i in self.laws.tank_accel_index.items()}
            self.laws.gamma = self.gammas(a_x, masses)
            p_now = self.mci.step_params(masses, np.zeros_like(masses))(masses)
            x = self.laws.update(t, x, p_now, y, self.mci.empty_tanks(masses))
            # 2. continuous step, shortened to land on a tank running dry
            hk = min(h, t_end - t)
            mdot = self._mdot = self.prop.mass_flow(self.commands, masses)
            # parameters from the table only when a mass moved by more than the refresh
            # tolerance (a Taylor expansion at the stages otherwise)
            self._step_params = self.mci.step_params(masses, mdot)
            with np.errstate(divide="ignore", invalid="ignore"):
                t_dry = np.where(mdot < 0, masses / -mdot, np.inf)
            hk = max(min(hk, float(np.min(t_dry, initial=np.inf))), 1e-12)
            z = np.concatenate([x, masses])
            x_start = x
            if sc.integrator == "rk4":
                z = rk4_step(self.rhs, t, z, hk)
            else:
                sol = solve_ivp(self.rhs, (t, t + hk), z, method="DOP853", rtol=sc.rtol,
                                atol=sc.atol)
                if not sol.success:
                    raise FloatingPointError(f"adaptive integration failed at t = {t:.6g} s: "
                                             f"{sol.message}")
                z = sol.y[:, -1]
            t += hk
            self._step_params = None
            x, masses = z[: m.nx], z[m.nx:]
            masses[np.abs(masses) < 1e-9 * max(1.0, float(np.max(masses, initial=1.0)))] = 0.0
            masses = np.maximum(masses, 0.0)
            x = normalize_quaternion(x)
            if not np.all(np.isfinite(x)):
                raise FloatingPointError(f"state became non-finite at t = {t:.6g} s"
                                         + _step_hint(m, x_start, hk))
            y = self._outputs(t, x, masses)
            k += 1
            if k % sc.sample_every == 0 or t >= t_end - 1e-12:
                self._record(res, t, x, y, masses)
                say((t - sc.t0) / sc.duration)
            if sc.stop is not None and sc.stop(t, x, y, m):
                stopped = f"stop condition at t = {t:.6g} s"
                if res.t[-1] != t:
                    self._record(res, t, x, y, masses)
                break
        say(1.0)  # finished (a stop condition ends a run before its duration)
        res.events += [(t_, tank, what) for t_, tank, what in self.laws.events]
        res.events.sort(key=lambda e: e[0])
        res.info = self.info(wall, t, stopped, masses)
        return res

    def extra_names(self) -> tuple[str, ...]:
        """Runtime channels recorded with every sample, after the outputs."""
        tank_names = [t.name for t in self.spec.tanks]
        return tuple([f"m_liq_{n}" for n in tank_names] + [f"fill_{n}" for n in tank_names]
                     + [f"suppressed_{n}" for n in self.laws.suppressed]
                     + [f"omega_slosh_{md.tag}" for md in self.modes]
                     + [f"c_theta_{md.tag}" for md in self.modes]
                     + ["thrust_total"])

    def info(self, wall: float, t: float, stopped: str, masses: np.ndarray) -> dict:
        """Results.info of a finished run (wall: perf_counter at its start)."""
        sc = self.sc
        out = {
            "wall_seconds": time.perf_counter() - wall,
            "backend": self.model.backend,
            "engine": sc.engine,
            "integrator": sc.integrator,
            "step": sc.step,
            "damping_law": self.laws.damping_law,
            "duration": (t - sc.t0),
            "stopped": stopped,
            "monitor": self.laws.monitor.summary(),
            "warnings": self.laws.monitor.warnings(),
            "flameout": dict(self.prop.flameout),
            "propellant_used": (self.mci.initial_masses() - masses).tolist(),
        }
        if hasattr(self.controller, "report"):  # the GNC's own figures (e.g. a landing site)
            out["gnc"] = self.controller.report()
        return out

    def _outputs(self, t, x, masses):
        mdot = self.prop.mass_flow(self.commands, masses)
        u, p = self.inputs(t, x, masses, mdot)
        self._last_u, self._last_p = u, p
        return self.model.outputs_at(x, u, p, self.laws.chart)

    def _record(self, res: Results, t, x, y, masses) -> None:
        caps = self.mci.capacities()
        fills = np.divide(masses, caps, out=np.zeros_like(masses), where=caps > 0)
        a_x = {n: max(float(y[i]), 0.0) for n, i in self.laws.tank_accel_index.items()}
        p = self._last_p
        omega = [np.sqrt(a_x.get(md.tank, 0.0) / p[md.i_l]) for md in self.modes]
        F, _T = self._propulsion()
        extra = np.concatenate([
            masses, fills, [float(v) for v in self.laws.suppressed.values()], omega,
            self.laws.c_theta + self.laws.c_sup, [np.linalg.norm(F)],
        ])
        res.append(t, x, y, extra)

    def _propulsion(self) -> tuple[np.ndarray, np.ndarray]:
        """Thrust force and torque (F_S, T_S) of the held commands, recomputed only when a
        GNC update or a flame-out changed them (not at every stage)."""
        key = (self._commands_version, len(self.prop.flameout))
        if key != self._thrust_key:
            self._thrust_key, self._thrust = key, self.prop.force_torque(self.commands)
        return self._thrust

    def _gnc_update(self, t, x, y, masses) -> dict:
        """One GNC update: its commands are held from now on. Returns what it commanded."""
        view = View(t, x.copy(), y.copy(), masses.copy(), self.model, self.spec)
        cmd = self.controller(t, view) or {}
        self._commands_version += 1
        for key in ("throttle", "tvc", "thrusters"):
            if key in cmd:
                bad = self.prop.command_problem(key, cmd[key])
                if bad is not None:
                    raise ValueError(f"GNC update at t = {t:.6g} s: {key} {bad[0]!r}: got "
                                     f"{bad[1]}: expected {bad[2]}")
                getattr(self.commands, key).update(cmd[key])
        if "force_S" in cmd:
            self.extra_force = np.asarray(cmd["force_S"], dtype=float)
        if "torque_S" in cmd:
            self.extra_torque = np.asarray(cmd["torque_S"], dtype=float)
        return cmd

def _step_hint(model: Model, x: np.ndarray, h: float) -> str:
    """Why a fixed step may have blown up: rates times step well beyond RK4's comfort."""
    _angles, rates = model.slice_modes()
    fast = float(np.max(np.abs(np.r_[x[rates], x[10:13]]), initial=0.0))
    if fast * h > 0.5:
        return (f" (rates had grown to {fast:.3g} rad/s before the last step of {h:.3g} s: "
                "the fixed step is likely too long for the motion; RK4 is stable for "
                "rate x step below ~2.8)")
    return ""


def run(sc: Scenario, model: Model | None = None, progress=None) -> Results:
    return Simulation(sc, model).run(progress)
