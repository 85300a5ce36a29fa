"""Engines and thruster clusters: commands -> force and torque on F_S, mass flow per tank.

Mass flow of a unit is thrust / (isp * g0) (thrust at the commanded throttle). A bipropellant
propulsor splits it by the mixture ratio MR (O/F by mass): oxidizer MR/(1+MR), fuel 1/(1+MR).
Each propellant is shared equally by its parallel branches that still hold liquid; within a
branch the tanks are in series and drain first to last (upper before bottom, as ALINA's
pairs). A propulsor whose propellant is exhausted flames out: its thrust is zero from then on
and the time is reported. Nothing here ever makes a mass negative.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slosh.generator import plant_laws as laws
from slosh.generator.plant import EMPTY, G0
from slosh.generator.spec import PropulsorSpec

__all__ = ["EMPTY", "G0", "Commands", "Propulsion", "rotate_direction"]


def rotate_direction(d0: np.ndarray, tvc: tuple[float, float]) -> np.ndarray:
    """Nominal thrust direction turned by the TVC angles: first about F_S y, then F_S z
    (generator/plant_laws.py, the law the generated plant and its CasADi function run)."""
    return np.array(laws.rotate_direction(d0, tvc[0], tvc[1]))


@dataclass
class Commands:
    """Actuator commands held by the GNC between its updates.

    throttle: per engine, 0..1 (clipped to the engine's throttle range when > 0);
    tvc: per engine, (angle about y, angle about z) in rad (clipped to the gimbal limit);
    thrusters: per cluster, one level 0..1 per unit (on-time fraction for pulsed thrusters).
    """

    throttle: dict[str, float] = field(default_factory=dict)
    tvc: dict[str, tuple[float, float]] = field(default_factory=dict)
    thrusters: dict[str, list[float]] = field(default_factory=dict)


class Propulsion:
    def __init__(self, propulsors: tuple[PropulsorSpec, ...], tank_names: list[str],
                 vehicle: str = "the vehicle"):
        self.specs = propulsors
        self.vehicle = vehicle  # for messages
        self._engines = {p.name: p for p in propulsors if p.kind == "engine"}
        self._clusters = {p.name: p for p in propulsors if p.kind != "engine"}
        self.tank_index = {n: i for i, n in enumerate(tank_names)}
        self.flameout: dict[str, float] = {}  # propulsor -> time of flame-out

    def command_problem(self, key: str, commands: dict) -> tuple[str, str, str] | None:
        """(name, what was given, what was expected) of the first command that does not fit
        the vehicle, else None: 'throttle' and 'tvc' name engines, 'thrusters' name clusters
        with one level per unit. One rule for scenario files and GNC updates."""
        known = self._clusters if key == "thrusters" else self._engines
        for name, value in commands.items():
            spec = known.get(name)
            if spec is None:
                kind = "a thruster cluster" if key == "thrusters" else "an engine"
                return name, repr(name), f"{kind} of {self.vehicle}: {', '.join(known) or 'none'}"
            if key == "thrusters" and len(value) != len(spec.units):
                return name, repr(list(value)), f"{len(spec.units)} levels (one per thruster)"
        return None

    def levels(self, cmd: Commands, spec: PropulsorSpec) -> np.ndarray:
        """Throttle level of every unit of `spec` (0 when off or flamed out)."""
        out = spec.name in self.flameout
        lo, hi = spec.throttle_range
        if spec.kind == "engine":
            raw = [cmd.throttle.get(spec.name, 0.0)]
        else:
            raw = cmd.thrusters.get(spec.name, [0.0] * len(spec.units))
        return np.array([laws.unit_level(float(v), lo, hi, out) for v in raw])

    def force_torque(self, cmd: Commands) -> tuple[np.ndarray, np.ndarray]:
        """Total force on the structure and torque about the F_S origin, F_S components."""
        F, T = np.zeros(3), np.zeros(3)
        for spec in self.specs:
            lv = self.levels(cmd, spec)
            for level, unit in zip(lv, spec.units, strict=True):
                if level <= 0.0:
                    continue
                d = np.asarray(unit.direction)
                if spec.kind == "engine" and spec.gimbal_max > 0.0:
                    ay, az = cmd.tvc.get(spec.name, (0.0, 0.0))
                    lim = spec.gimbal_max
                    d = rotate_direction(d, (laws.clip_gimbal(ay, lim), laws.clip_gimbal(az, lim)))
                f = level * spec.thrust * d
                F += f
                T += np.cross(np.asarray(unit.position), f)
        return F, T

    def mass_flow(self, cmd: Commands, masses: np.ndarray) -> np.ndarray:
        """d(liquid mass)/dt of every tank [kg/s] (<= 0) for the current commands and loads."""
        mdot = np.zeros(len(masses))
        for spec in self.specs:
            total = laws.total_flow(float(np.sum(self.levels(cmd, spec))), spec.thrust,
                                    spec.isp)
            if total <= 0.0:
                continue
            for prop, branches in spec.feeds:
                share = laws.feed_share(prop, total, spec.mixture_ratio or 0.0)
                active = [self._draining_tank(b, masses) for b in branches]
                active = [i for i in active if i is not None]
                for i in active:
                    mdot[i] -= share / len(active)
        return mdot

    def _draining_tank(self, branch: tuple[str, ...], masses: np.ndarray) -> int | None:
        for name in branch:
            i = self.tank_index[name]
            if laws.holds_liquid(masses[i]):
                return i
        return None

    def check_flameout(self, t: float, masses: np.ndarray) -> list[str]:
        """Propulsors whose propellant ran out at this step (flame-out, reported once)."""
        out = []
        for spec in self.specs:
            if spec.name in self.flameout:
                continue
            for _prop, branches in spec.feeds:
                if all(self._draining_tank(b, masses) is None for b in branches):
                    self.flameout[spec.name] = t
                    out.append(spec.name)
                    break
        return out
