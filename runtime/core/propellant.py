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

from slosh.generator import plant_laws as laws
from slosh.generator import propellant as gp
from slosh.generator.plant import MODE_MASS_FLOOR, TAYLOR_REFRESH
from slosh.generator.spec import VehicleSpec
from slosh.generator.tank_damping import tank_damping_ratio

__all__ = ["MCI", "MODE_MASS_FLOOR", "TAYLOR_REFRESH"]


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
        # Flat "slots": every table value of every draining tank, with where it goes in p.
        value, slot_tank, is_mass, r1, r2, izz_src, izz_dst = [], [], [], [], [], [], []
        for k, entry in enumerate(self.index):
            if entry is None:
                continue
            value_idx, rate_idx, i_zz = entry
            base = len(value)
            for j, (vi, ri) in enumerate(zip(value_idx, rate_idx, strict=True)):
                value.append(vi)
                slot_tank.append(k)
                is_mass.append(j >= 3 and j % 3 == 0)  # m_i of every mode
                if ri is not None:
                    r1.append((base + j, ri[0]))
                    r2.append((base + j, ri[1]))
            izz_src.append(base + 2)
            izz_dst.append(i_zz)
        self._value_idx = np.array(value, dtype=int)
        self._slot_tank = np.array(slot_tank, dtype=int)
        self._mass_slot = np.array(is_mass, dtype=bool)
        self._rate_src = np.array([a for a, _ in r1], dtype=int)
        self._rate1_dst = np.array([b for _, b in r1], dtype=int)
        self._rate2_dst = np.array([b for _, b in r2], dtype=int)
        self._izz_src = np.array(izz_src, dtype=int)
        self._izz_dst = np.array(izz_dst, dtype=int)
        self._floor = MODE_MASS_FLOOR * self._caps[self._slot_tank] if value else np.zeros(0)
        self._taylor_base: np.ndarray | None = None
        self._taylor: tuple = ()

    def initial_masses(self) -> np.ndarray:
        return np.array([gp.liquid_mass(t) for t in self.spec.tanks])

    def capacities(self) -> np.ndarray:
        return self._caps

    def expand(self, masses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Table values and their first and second derivatives with respect to the liquid
        mass, for every slot (the expensive part: one table evaluation per draining tank)."""
        vals, d1s, d2s = [], [], []
        for k, table in self.tables.items():
            v, d1, d2 = table.evaluate(float(masses[k]))
            vals.append(v)
            d1s.append(d1)
            d2s.append(d2)
        if not vals:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        return np.concatenate(vals), np.concatenate(d1s), np.concatenate(d2s)

    def assemble(self, v: np.ndarray, d1: np.ndarray, d2: np.ndarray,
                 mdot: np.ndarray) -> np.ndarray:
        """The parameter vector from slot values and mass derivatives (chain rule with mdot)."""
        p = self.p_nominal.copy()
        if v.size == 0:
            return p
        low = self._mass_slot & (v < self._floor)
        if np.any(low):  # an (almost) empty tank keeps vanishing pendula, frozen
            v, d1, d2 = v.copy(), d1.copy(), d2.copy()
            v[low], d1[low], d2[low] = self._floor[low], 0.0, 0.0
        p[self._value_idx] = v
        p[self._izz_dst] = v[self._izz_src]  # axisymmetric: pitch = yaw inertia, roll zero
        md = np.asarray(mdot, dtype=float)[self._slot_tank]
        src = self._rate_src
        p[self._rate1_dst], p[self._rate2_dst] = laws.rate_terms(d1[src], d2[src], md[src])
        return p

    def params(self, masses: np.ndarray, mdot: np.ndarray) -> np.ndarray:
        """Exact parameters at these liquid masses [kg] and mass flows [kg/s]."""
        return self.assemble(*self.expand(masses), mdot)

    def step_params(self, masses: np.ndarray, mdot: np.ndarray):
        """Parameters at the stages of one integration step, without a table evaluation per
        stage: a second-order Taylor expansion in the liquid masses about the last table
        evaluation, renewed when a tank's mass has moved by more than TAYLOR_REFRESH of its
        value since then (or it is within a floor of empty). Flows are held over a step, so
        at the largest distance (dm = TAYLOR_REFRESH m) the values are exact to ~1e-9 of
        their scale, the first rates to ~1e-5 and the second rates (d2q/dm2 held) to ~5e-3
        (tests/test_draining.py); eq. (1) stays exact (linear in the expansion), eq. (2) to
        the values' order. `params()` is always exact."""
        m_now = np.asarray(masses, dtype=float)
        base = self._taylor_base
        if base is None or np.any(np.abs(m_now - base) > TAYLOR_REFRESH * base) or (
                np.any((m_now != base) & (base <= 1e3 * MODE_MASS_FLOOR * self._caps))):
            self._taylor_base = base = m_now.copy()
            self._taylor = self.expand(base)
        v, d1, d2 = self._taylor
        mdot = np.asarray(mdot, dtype=float)

        def at(stage_masses: np.ndarray) -> np.ndarray:
            dm = (stage_masses - base)[self._slot_tank]
            if not np.any(dm):
                return self.assemble(v, d1, d2, mdot)
            return self.assemble(v + dm * (d1 + 0.5 * dm * d2), d1 + dm * d2, d2, mdot)

        return at

    def empty_tanks(self, masses: np.ndarray) -> set[str]:
        """Draining tanks that hold (almost) nothing."""
        return {self.names[k] for k in self.tables
                if masses[k] <= MODE_MASS_FLOOR * 10 * self._caps[k]}

    def correlation_damping(self, tank_name: str, a: float, masses: np.ndarray) -> float:
        """Damping ratio from the geometry (smooth-wall correlation, docs/physics.md §4, plus ring
        baffles: generator/tank_damping.py), used for every mode (the conservative choice); 0
        without geometry, fluid or settling acceleration. Above the parameter table's highest
        fill the liquid mass is held there, as the slosh parameters are (a full sphere has no
        free surface: the correlation diverges)."""
        k = [t.name for t in self.spec.tanks].index(tank_name)
        tank = self.spec.tanks[k]
        if tank.geometry is None or tank.fluid_props is None or a <= 0.0 or masses[k] <= 0.0:
            return 0.0
        m = min(float(masses[k]), self.tables[k].mass_range[1])
        return tank_damping_ratio(tank, a, m)
