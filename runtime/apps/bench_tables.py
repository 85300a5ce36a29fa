"""Cold-cache cost of the tank parameter tables (issue 23), for `make bench` (runtime/apps/bench.py
calls run()).

Builds, without the cache, every draining tank's tables of vehicles/methalox_stage.yaml (the
parameter table, ~160 Ritz solves, and the wall-damping table, ~96) twice in the same run:
with the solver as shipped (error estimate on) and with the estimate switched off, the solver's
cost before issue 23 (the regularisation change costs nothing). Figures: seconds and their ratio.
quick: a coarse grid (24 points) instead of the shipped one.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path

from slosh.generator import propellant as gp
from slosh.generator import tank_damping as td
from slosh.generator import tank_physics as tp
from slosh.generator.vehicle import load_vehicle


@contextmanager
def _estimate(on: bool):
    saved = tp._ESTIMATE_FRACTION
    tp._ESTIMATE_FRACTION = saved if on else 0.0
    try:
        yield
    finally:
        tp._ESTIMATE_FRACTION = saved


def _build_all(tanks, quick: bool) -> float:
    t = time.perf_counter()
    for tank in tanks:
        geo = gp.geometry_object(tank.geometry)
        tp.ParameterTable(geo, tank.fluid_props.density, tank.n_modes,
                          n_points=24 if quick else 160)
        if not quick:
            depths = td._table_depths(geo)
            for h in depths:
                td.wall_coefficient(geo, float(h))
    return time.perf_counter() - t


def run(quick: bool = False) -> dict:
    spec = load_vehicle(Path("vehicles") / "methalox_stage.yaml")  # run in a checkout
    tanks = [t for t in spec.tanks if t.drains and t.geometry is not None]
    with _estimate(False):
        base = _build_all(tanks, quick)
    with _estimate(True):
        new = _build_all(tanks, quick)
    return {"tables_cold_s": round(new, 2), "tables_cold_baseline_s": round(base, 2),
            "tables_cold_ratio": round(new / base, 3), "tanks": len(tanks),
            "target_s": 15.0, "quick": quick}


if __name__ == "__main__":
    print(run())
