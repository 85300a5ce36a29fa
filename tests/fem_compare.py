"""The tank solver against the converged high-order finite elements (tests/fem_hp.py) over the
case list of tests/fem_cases.py. `python -m tests.fem_compare` prints docs/tanks.md's accuracy
table (§3.2); tests/test_tank_fem.py checks the same figures."""

from __future__ import annotations

import sys
from functools import cache

import numpy as np

from slosh.generator import tank_physics as tp
from tests.fem_cases import CASES, Case
from tests.fem_hp import Reference, reference_modes

MASSLESS = 1e-9  # modal mass / liquid volume below which a mode has no line of action


@cache
def reference(name: str) -> Reference:
    case = next(c for c in CASES if c.name == name)
    return reference_modes(list(case.pieces), case.depth)


def compare(case: Case) -> dict:
    """Per mode n = 1..3 and quantity q (lambda, m, hinge): 'dev' the solver's relative deviation
    from the FEM, 'est' the solver's own error estimate, 'fem' the FEM's error estimate (hinges
    relative to max(hinge, R), R = 1)."""
    ref = reference(case.name)
    f, fe = ref.modes, ref.error
    p = tp.emm_parameters(case.tank, 1.0, float(case.tank.volume(case.depth)), 3)
    dev, est, fem = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    for n in range(3):
        massive = f.mass[n] > MASSLESS * f.volume
        solver = (p.frequency_factors[n], p.masses[n], p.hinge_heights[n])
        fine = (f.lam[n], f.mass[n], f.hinge[n])
        scale = (f.lam[n], f.mass[n], max(abs(f.hinge[n]), 1.0))
        for q in range(3 if massive else 1):
            dev[n, q] = abs(solver[q] - fine[q]) / abs(scale[q])
            est[n, q] = p.error_estimate[n][q]
        fem[n] = (fe.lam[n], fe.mass[n] if massive else 0.0,
                  fe.hinge[n] * abs(f.hinge[n]) / scale[2] if massive else 0.0)
    return {"case": case, "dev": dev, "est": est, "fem": fem}


def _fmt(x: float) -> str:
    return f"{x:.1e}" if x >= 1e-12 else "<1e-12"


def table(rows: list[dict]) -> str:
    out = ["| case | weak spot | mode 1 λ / m / hinge | worst of modes 2–3 | solver's estimate "
           "(mode 1; 2–3) | FEM's own estimate |", "|---|---|---|---|---|---|"]
    for r in rows:
        d, e = r["dev"], r["est"]
        out.append(f"| {r['case'].name} | {r['case'].weak_spot} | "
                   f"{' / '.join(_fmt(v) for v in d[0])} | {_fmt(d[1:].max())} | "
                   f"{_fmt(e[0].max())}; {_fmt(e[1:].max())} | {_fmt(r['fem'].max())} |")
    met = sum(1 for r in rows if r["dev"][0].max() <= tp.ACCURACY_MODE1
              and r["dev"][1:].max() <= tp.ACCURACY_HIGHER)
    out.append(f"\n{met} of {len(rows)} cases within {tp.ACCURACY_MODE1:g} (mode 1) and "
               f"{tp.ACCURACY_HIGHER:g} (modes 2–3).")
    return "\n".join(out)


def main(argv: list[str]) -> None:
    rows = [compare(c) for c in CASES if not argv or any(a in c.name for a in argv)]
    print(table(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
