"""Measure the tank solver against the converged high-order FEM over tests/fem_cases.py's case
list: `python -m tests.fem_compare` prints the accuracy table of docs/tanks.md (§3.2)."""

from __future__ import annotations

import json
import sys

import numpy as np

from slosh.generator import tank_physics as tp
from tests.fem_cases import CASES, Case
from tests.fem_hp import reference_modes

MASSLESS = 1e-9  # modal mass / liquid volume below which a mode has no line of action


def compare(case: Case, n_basis: int | None = None, p: int = 6, layers: int = 4) -> dict:
    """Relative deviations of the Ritz modes 1-3 from the FEM (lambda, m, hinge) and the FEM's
    own error estimate; hinge deviation relative to the tank radius (1)."""
    ref = reference_modes(list(case.pieces), case.depth, p=p, layers=layers)
    ritz = tp._ritz_modes(case.tank, case.depth, n_basis)
    f = ref.modes
    vol = f.volume / 2.0  # the solvers' m_n / rho is per the theta-integral pi r dr dz...
    out = {"case": case.name, "spot": case.weak_spot}
    for n in range(3):
        massive = f.mass[n] > MASSLESS * f.volume
        out[f"lam{n + 1}"] = abs(ritz.lam[n] - f.lam[n]) / f.lam[n]
        out[f"m{n + 1}"] = abs(ritz.mass[n] - f.mass[n]) / f.mass[n] if massive else 0.0
        out[f"h{n + 1}"] = abs(ritz.hinge[n] - f.hinge[n]) if massive else 0.0
        out[f"fem_lam{n + 1}"] = float(f.lam[n])
        out[f"fem_m{n + 1}"] = float(f.mass[n] / f.volume)
        out[f"fem_h{n + 1}"] = float(f.hinge[n])
        out[f"est_lam{n + 1}"] = float(ref.error.lam[n])
        out[f"est_m{n + 1}"] = float(ref.error.mass[n]) if massive else 0.0
        out[f"est_h{n + 1}"] = float(ref.error.hinge[n] * abs(f.hinge[n])) if massive else 0.0
    del vol
    return out


def main(argv: list[str]) -> None:
    rows = []
    for case in CASES:
        if argv and not any(a in case.name for a in argv):
            continue
        row = compare(case)
        rows.append(row)
        print(f"{row['case']:32s} mode1 {row['lam1']:.1e} {row['m1']:.1e} {row['h1']:.1e} | "
              f"2-3 {max(row[k] for k in ('lam2', 'm2', 'h2', 'lam3', 'm3', 'h3')):.1e} | "
              f"FEM est {max(row[k] for k in row if k.startswith('est')):.1e}", flush=True)
    json.dump(rows, sys.stdout if False else open("/tmp/tank/compare.json", "w"), indent=1)


if __name__ == "__main__":
    main(sys.argv[1:])
