"""The tank solver against a converged independent reference: high-order axisymmetric finite
elements (tests/fem_hp.py) over tests/fem_cases.py's case list (docs/tanks.md §3.2, whose
accuracy table `python -m tests.fem_compare` prints).

* The reference is checked against exact solutions (the flat cylinder's closed forms, the 45°
  cone's single mode) and by its own convergence (two resolutions).
* The solver's error estimate (EMMParameters.error_estimate) is checked to bound its true error
  on every case; where the estimate says the stated accuracy is met, it is.
* The cases docs/tanks.md states within 1e-6 (mode 1) and 1e-5 (modes 2-3) are within it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial as P

from slosh.generator import tank_physics as tp
from slosh.generator import tank_shapes as ts
from tests.fem_cases import BOTTLE, CASES, cone_pieces
from tests.fem_compare import compare
from tests.fem_hp import Piece, reference_modes, solve

XI = np.array([1.8411837813406593, 5.331442773525032, 8.536316366346286])  # zeros of J1'


def test_fem_reproduces_the_cylinder_closed_forms() -> None:
    h = 0.7
    m = solve([Piece(0.0, 2.0, P([1.0]))], h, 6, 4)
    lam = XI * np.tanh(XI * h)
    frac = 2.0 * np.tanh(XI * h) / (XI * (XI * XI - 1.0) * h)
    hinge = h - 2.0 / XI * np.tanh(0.5 * XI * h) + 1.0 / lam  # bob + length (physics.md §3.2)
    np.testing.assert_allclose(m.lam, lam, rtol=1e-8)
    np.testing.assert_allclose(m.volume, math.pi * h, rtol=1e-13)
    np.testing.assert_allclose(m.mass / m.volume, frac, rtol=1e-7)
    np.testing.assert_allclose(m.hinge, hinge, rtol=1e-8)


def test_fem_reproduces_the_45_degree_cone() -> None:
    h = 0.6  # surface in the cone: lambda = 1/h, m1 = 3/4 m, hinge 8h/5 (docs/tanks.md §3.4)
    ref = reference_modes(list(cone_pieces(45.0, 2.0)), h)
    m = ref.modes
    assert abs(m.lam[0] * h - 1.0) < 1e-9
    assert abs(m.mass[0] / m.volume - 0.75) < 1e-9
    assert abs(m.hinge[0] - 1.6 * h) < 1e-9 * h
    assert np.all(m.mass[1:] < 1e-9 * m.volume)  # every other mode massless


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_solver_against_converged_fem(case) -> None:
    r = compare(case)
    dev, est, fem = r["dev"], r["est"], r["fem"]
    # the reference converged: its two resolutions agree (measured <= 1.1e-6 on every case but
    # the bulkhead's: over its apex 2.8e-6, the ring 1.8e-5, the cusp extrapolation; §3.2)
    assert fem.max() < (3e-5 if "bulkhead" in case.name else 3e-6), f"FEM: {fem.max():.1e}"
    # the estimate bounds the true error (beyond the reference's own uncertainty)
    slack = 3.0 * fem + 2e-8
    assert np.all(est + slack >= dev), (
        f"estimate {est.max():.1e} below the deviation {dev.max():.1e}\n{dev}\n{est}")
    # so where the estimate meets the stated accuracy, the solver does
    if est[0].max() <= tp.ACCURACY_MODE1:
        assert dev[0].max() <= tp.ACCURACY_MODE1
    if est[1:].max() <= tp.ACCURACY_HIGHER:
        assert dev[1:].max() <= tp.ACCURACY_HIGHER


@pytest.mark.parametrize("h", [0.02, 0.05])
def test_shallow_cylinder_against_the_closed_forms(h) -> None:
    """A shallow liquid (thin: the solid harmonics nearly dependent) is where the basis
    regularisation tau shows: with tau = 3e-7, lambda was 1.6e-7 and m 1.1e-6 off; with 1e-12
    (docs/tanks.md §3.2) both within 3e-9 (measured), tolerance 1e-8."""
    lam, frac, _length, hinge, _bob = tp._cylinder_modes(1.0, h)
    m = tp._ritz_modes(tp.Cylinder(1.0, 3.0), h, None)  # the Ritz path, not the closed form
    np.testing.assert_allclose(m.lam[:3], lam[:3], rtol=1e-8)
    np.testing.assert_allclose(m.mass[:3] / (math.pi * h), frac[:3], rtol=1e-8)
    np.testing.assert_allclose(m.hinge[:3], hinge[:3], rtol=1e-8)


def test_build_warns_where_the_estimate_misses_the_target(tmp_path) -> None:
    """The one-line warning (tank, quantity, figure, fill) for a tank whose solve misses the
    stated accuracy (the bottle's neck above its re-entrant corner: measured 1.2e-3 off), none
    for one that meets it (a domed tank in its bottom dome: 1.5e-10); the manifest's record."""
    from slosh.generator import propellant as gp
    from tests.test_tank_shapes import _vehicle

    bottle = ts_bottle()
    neck = _vehicle(tmp_path, {"shape": "contour", "points": [list(p) for p in BOTTLE]},
                    809.954 * float(bottle.volume(3.0))).tanks[0]
    acc = gp.accuracy(neck)
    assert acc is not None and not acc["mode1"]["met"] and acc["mode1"]["estimate"] > 1e-4
    lines = gp.accuracy_warnings([neck])  # one mode: one line
    assert len(lines) == 1 and "\n" not in lines[0]
    assert lines[0].startswith("warning: tank t: mode 1 ")
    assert f"at fill {acc['mode1']['fill']:.3g}" in lines[0] and "(stated 1e-06)" in lines[0]
    # a table over the bottom of a domed tank, where the solver is converged: met, no warning
    table = tp.ParameterTable(ts.DomedCylinder(1.0, 2.0, 0.7071, 0.7071), 809.954, 2,
                              n_points=8, fill_range=(0.02, 0.12))
    summary = table.accuracy_summary()
    assert summary["mode1"]["met"] and summary["modes23"]["met"]
    assert summary["mode1"]["estimate"] < 1e-8


def ts_bottle():
    return ts.ContourTank(tuple(z for z, _ in BOTTLE), tuple(r for _, r in BOTTLE))
