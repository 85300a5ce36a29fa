"""Fill-dependent slosh parameters of one tank, from its spec (geometry or user table).

The bridge between the vehicle description (generator/spec.py) and the tank physics
(generator/tank_physics.py): the vehicle parser takes the nominal values at the initial load
from here, and the runtime's MCI block takes the parameter tables.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from slosh.generator import deterministic as det
from slosh.generator import tank_physics as tp
from slosh.generator import tank_shapes as ts
from slosh.generator.paths import cache_dir
from slosh.generator.spec import GeometrySpec, TankSpec


@dataclass(frozen=True)
class Nominal:
    m0: float
    h0: float
    I0: float  # pitch/yaw inertia of the fixed liquid about its point [kg m^2]
    modes: tuple[tuple[float, float, float], ...]  # (m_i, l_i, h_i)


@lru_cache(maxsize=256)
def geometry_object(g: GeometrySpec):
    """The tank_physics / tank_shapes object of a geometry spec (ValueError if unbuildable);
    cached: the objects are immutable, and a contour's slices are built once."""
    if g.shape == "cylinder":
        return tp.Cylinder(g.radius, g.length)
    if g.shape == "sphere":
        return tp.Sphere(g.radius)
    if g.shape == "capsule":
        return tp.Capsule(g.radius, g.length)
    if g.shape == "domed_cylinder":
        return ts.DomedCylinder(g.radius, g.length, g.bottom, g.top)
    if g.shape == "ellipsoid":
        return ts.Ellipsoid(g.radius, 0.5 * g.length)
    if g.shape == "cone_cylinder":
        return ts.ConeCylinder(g.radius, g.length, g.bottom, g.top)
    if g.shape == "common_bulkhead":
        return ts.BulkheadCylinder(g.radius, g.length, g.bulkhead, g.top)
    if g.shape == "contour":
        return ts.ContourTank(tuple(p[0] for p in g.contour), tuple(p[1] for p in g.contour),
                              g.interpolation)
    raise ValueError(f"unknown tank shape {g.shape!r}")


def capacity(tank: TankSpec) -> float:
    """Liquid capacity [kg]; for a constant-parameter tank, its (constant) liquid mass."""
    if tank.geometry is not None:
        return geometry_object(tank.geometry).volume_total * tank.fluid_props.density
    if tank.table is not None:
        if tank.table.capacity is not None:
            return tank.table.capacity
        return max(tank.table.abscissa)
    return tank.fixed_mass + sum(m.mass for m in tank.modes)


def liquid_mass(tank: TankSpec) -> float:
    if tank.liquid_mass is not None:
        return tank.liquid_mass
    return tank.fixed_mass + sum(m.mass for m in tank.modes)


def depth(tank: TankSpec, mass: float) -> float:
    geo = geometry_object(tank.geometry)
    return float(geo.depth(mass / tank.fluid_props.density))


@lru_cache(maxsize=64)
def parameter_table(tank: TankSpec) -> tp.ParameterTable:
    """The tank's parameter table (cached: identical tanks share one)."""
    if tank.geometry is not None:
        return _geometry_table(tank.geometry, tank.fluid_props.density, tank.n_modes)
    t = tank.table
    geo = None
    return tp.ParameterTable.from_user_table(
        t.abscissa, dict(t.columns), against=t.against, capacity=t.capacity, geometry=geo)


CACHE = cache_dir("tables")


@lru_cache(maxsize=64)
def _geometry_table(g: GeometrySpec, density: float, n_modes: int) -> tp.ParameterTable:
    """Built from ~160 Ritz solutions (seconds for a sphere), so kept in the cache folder, keyed
    by the inputs and the tank-physics, tank-shapes and deterministic-arithmetic sources (a
    change rebuilds it)."""
    key = hashlib.sha256(repr((g, density, n_modes)).encode()
                         + Path(tp.__file__).read_bytes()
                         + Path(ts.__file__).read_bytes()
                         + Path(det.__file__).read_bytes()).hexdigest()[:20]
    path = CACHE / f"table-{key}.pickle"
    if path.is_file():
        try:
            with path.open("rb") as f:
                table = pickle.load(f)
            if isinstance(table, tp.ParameterTable):
                return table
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError):
            pass  # a stale or broken cache entry is simply rebuilt
    table = tp.ParameterTable(geometry_object(g), density, n_modes)
    CACHE.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=CACHE, suffix=".tmp")
    with os.fdopen(fd, "wb") as f:
        pickle.dump(table, f)
    os.replace(tmp, path)
    return table


def nominal_parameters(tank: TankSpec, n_modes: int) -> Nominal:
    """Parameters at the tank's initial load (exact for a geometry, interpolated for a table).

    Raises ValueError with a readable message for a load outside what the tank can hold.
    """
    m = tank.liquid_mass
    if tank.geometry is not None:
        cap = capacity(tank)
        if m > cap * (1 + 1e-12):
            raise ValueError(f"at most the tank capacity {cap:.6g} kg")
        e = tp.emm_parameters(geometry_object(tank.geometry), tank.fluid_props.density, m,
                              n_modes)
        return Nominal(float(e.m0), float(e.h0), float(e.I0), tuple(
            (float(a), float(b), float(c))
            for a, b, c in zip(e.masses, e.lengths, e.hinge_heights, strict=True)))
    table = parameter_table(tank)
    lo, hi = table.mass_range
    if not lo <= m <= hi:
        raise ValueError(f"a liquid mass within the table, {lo:.6g} .. {hi:.6g} kg")
    values, _d1, _d2 = table.evaluate(m)
    modes = tuple((float(values[3 + 3 * i]), float(values[4 + 3 * i]),
                   float(values[5 + 3 * i])) for i in range(n_modes))
    return Nominal(float(values[0]), float(values[1]), float(values[2]), modes)


def accuracy(tank: TankSpec) -> dict | None:
    """The solver's error estimate behind a tank's parameter table (tank_physics
    ParameterTable.accuracy_summary: the worst of its solves; None for a user table or the
    closed-form cylinder): per 'mode1' / 'modes23' the estimate, the fill where it is worst, the
    quantity, the stated target and whether it is met."""
    if tank.geometry is None or tank.n_modes == 0:
        return None
    if isinstance(geometry_object(tank.geometry), tp.Cylinder):
        return None
    return parameter_table(tank).accuracy_summary()


def accuracy_warnings(tanks) -> list[str]:
    """One line per tank whose parameters miss the stated accuracy (naming the tank, the fill
    and the figure), for the build to print."""
    lines = []
    for tank in tanks:
        acc = accuracy(tank) or {}
        for label, what in (("mode1", "mode 1"), ("modes23", "modes 2-3")):
            a = acc.get(label)
            if a is not None and not a["met"]:
                lines.append(
                    f"warning: tank {tank.name}: {what} {a['quantity']} estimated accurate to "
                    f"{a['estimate']:.1e} (stated {a['target']:.0e}) at fill {a['fill']:.3g}")
    return lines
