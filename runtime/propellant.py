"""MCI block (mass, centre of mass, inertia): tank liquid masses -> slosh parameters and rates.

For every tank that drains (geometry or table in the vehicle file), the parameters
m0, h0, I0, m_i, l_i, h_i come from its parameter table as smooth functions of the liquid
mass m, and their time rates from the chain rule with the mass flow mdot (constant over a
step for constant commands, so d2m/dt2 = 0):

    dq/dt = q'(m) mdot,     d2q/dt2 = q''(m) mdot^2.

Tanks with constant values keep the vehicle file's numbers. Equations (1) and (2) hold at every
evaluation (the table enforces them), except that an empty tank keeps vanishing pendula of
MODE_MASS_FLOOR x capacity each so that the mass matrix stays regular (the runtime suppresses
the pendula of an empty tank).
"""

from __future__ import annotations

import numpy as np

from generator import propellant as gp
from generator.spec import VehicleSpec
from generator.tank_physics import damping_ratio_cylinder, damping_ratio_sphere

MODE_MASS_FLOOR = 1e-9  # fraction of the tank capacity


class MCI:
    def __init__(self, spec: VehicleSpec, model, p_nominal: np.ndarray | None = None):
        self.spec = spec
        self.p_nominal = model.nominal_params() if p_nominal is None else p_nominal
        self.tables = {}
        self.index = []  # per tank: (draining, p indices in table order, rate indices)
        for k, tank in enumerate(spec.tanks):
            if not tank.drains:
                self.index.append(None)
                continue
            self.tables[k] = gp.parameter_table(tank)
            n = tank.name
            value_idx = [model.index("p", f"m0_{n}"), model.index("p", f"h0_{n}"),
                         model.index("p", f"I0_yy_{n}")]
            rate_idx = [None, (model.index("p", f"dh0_{n}"), model.index("p", f"ddh0_{n}")),
                        None]
            for i in range(1, tank.n_modes + 1):
                tag = f"{n}_{i}"
                value_idx += [model.index("p", f"{c}_{tag}") for c in ("m", "l", "h")]
                rate_idx += [None,
                             (model.index("p", f"dl_{tag}"), model.index("p", f"ddl_{tag}")),
                             (model.index("p", f"dh_{tag}"), model.index("p", f"ddh_{tag}"))]
            self.index.append((value_idx, rate_idx, model.index("p", f"I0_zz_{n}")))
        self._caps = np.array([gp.capacity(t) for t in spec.tanks])
        self.names = [t.name for t in spec.tanks]

    def initial_masses(self) -> np.ndarray:
        return np.array([gp.liquid_mass(t) for t in self.spec.tanks])

    def capacities(self) -> np.ndarray:
        return self._caps

    def params(self, masses: np.ndarray, mdot: np.ndarray) -> np.ndarray:
        p = self.p_nominal.copy()
        for k, table in self.tables.items():
            values, d1, d2 = table.evaluate(float(masses[k]))
            value_idx, rate_idx, i_zz = self.index[k]
            floor = MODE_MASS_FLOOR * self._caps[k]
            for i in range(3, len(values), 3):
                if values[i] < floor:
                    values[i], d1[i], d2[i] = floor, 0.0, 0.0
            p[value_idx] = values
            p[i_zz] = values[2]  # axisymmetric: pitch and yaw inertia equal, roll zero
            md = float(mdot[k])
            for j, ri in enumerate(rate_idx):
                if ri is not None:
                    p[ri[0]] = d1[j] * md
                    p[ri[1]] = d2[j] * md * md
        return p

    def empty_tanks(self, masses: np.ndarray) -> set[str]:
        """Draining tanks that hold (almost) nothing."""
        return {self.names[k] for k in self.tables
                if masses[k] <= MODE_MASS_FLOOR * 10 * self._caps[k]}

    def correlation_damping(self, tank_name: str, a: float, masses: np.ndarray) -> float:
        """Smooth-wall damping ratio of mode 1 from the geometry (reference §3), used for every
        mode (the conservative choice); 0 without geometry, fluid or settling acceleration."""
        k = [t.name for t in self.spec.tanks].index(tank_name)
        tank = self.spec.tanks[k]
        g = tank.geometry
        if g is None or tank.fluid_props is None or a <= 0.0 or masses[k] <= 0.0:
            return 0.0
        h = gp.depth(tank, float(masses[k]))
        nu = tank.fluid_props.viscosity
        if g.shape == "sphere":
            return float(damping_ratio_sphere(nu, a, g.radius, h))
        if g.shape == "capsule" and h < g.radius:
            return float(damping_ratio_sphere(nu, a, g.radius, h))
        if g.shape == "capsule":
            h = gp.equivalent_cylinder_depth(tank, float(masses[k]))
        return float(damping_ratio_cylinder(nu, a, g.radius, h))
