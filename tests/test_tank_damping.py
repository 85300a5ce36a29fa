"""Smooth-wall damping from Stokes-layer theory (docs/physics.md §4.5, docs/tanks.md §4).

The wall-dissipation integral of the Ritz modes against the exact cylinder mode (integrated
here independently by adaptive quadrature), the deep-cylinder limit, and the shape factor
against the published correlations it was not fitted to: the Mikishev-Dorozhkin cone data
(NASA SP-106, as fitted in SLOSH-ML) and the sphere correlation (SP-106), plus the scalings
and the decay of a dome's effect into a straight wall.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import jnp_zeros, jv, jvp

from slosh.generator import tank_damping as td
from slosh.generator import tank_physics as tp
from slosh.generator import tank_shapes as ts
from slosh.generator.spec import FluidSpec, GeometrySpec, TankSpec

XI = float(jnp_zeros(1, 1)[0])
K = 1.0 / math.sqrt(2.0)


def _exact_cylinder_ratio(h: float) -> float:
    """Wall integral of |grad_t Phi|^2 over the volume integral of |grad Phi|^2 for Phi =
    J1(xi r) cosh(xi z) cos(theta) in the cylinder R = 1, depth h, by adaptive quadrature of
    the integrands (theta integrals: pi)."""
    k = XI

    def f(r, z):
        return jv(1, k * r) * math.cosh(k * z)

    def grad2(r, z):  # F_r^2 + F_z^2 + F^2 / r^2
        return ((k * jvp(1, k * r) * math.cosh(k * z)) ** 2
                + (k * jv(1, k * r) * math.sinh(k * z)) ** 2 + (f(r, z) / r) ** 2)

    volume = quad(lambda z: quad(lambda r: grad2(r, z) * r, 0.0, 1.0, epsabs=0,
                                 epsrel=1e-12)[0], 0.0, h, epsabs=0, epsrel=1e-11)[0]
    side = quad(lambda z: (k * jv(1, k) * math.sinh(k * z)) ** 2 + f(1.0, z) ** 2, 0.0, h,
                epsabs=0, epsrel=1e-12)[0]  # r = 1: F_z^2 + F^2 / r^2, times r = 1
    bottom = quad(lambda r: ((k * jvp(1, k * r)) ** 2 + (jv(1, k * r) / r) ** 2) * r, 0.0,
                  1.0, epsabs=0, epsrel=1e-12)[0]  # z = 0: F_r^2 + F^2 / r^2
    return (side + bottom) / volume


@pytest.mark.parametrize("h", [0.05, 0.3, 1.0, 2.5])
def test_cylinder_dissipation_against_the_exact_mode(h) -> None:
    """The closed form (Bessel integrals) and the Ritz modes' wall-dissipation hook (the
    Cylinder's and a flat-ended DomedCylinder's own quadratures) against the exact mode
    integrated numerically here."""
    exact = _exact_cylinder_ratio(h)
    assert td.cylinder_dissipation(1.0, h) == pytest.approx(exact, rel=1e-9)
    assert td.cylinder_dissipation(2.0, 2.0 * h) == pytest.approx(exact / 2.0, rel=1e-9)
    for geo in (tp.Cylinder(1.0, 3.0), ts.DomedCylinder(1.0, 3.0, 0.0, 0.0)):
        modes = tp._ritz_modes(geo, h, None)
        # 1e-7: with the Ritz regularisation tau = 1e-12 (issue 23) the shallowest (h = 0.05)
        # carries 1.1e-7 of rounding; lambda and m there stay within 3e-9 of the closed forms
        assert modes.wall_dissipation[0] == pytest.approx(exact, rel=2e-7)


def test_deep_cylinder_limit_and_the_correlations() -> None:
    """Deep cylinder: side wall only, D R = (xi^2 + 1)/(xi^2 - 1), so the theory gives
    gamma = c sqrt(nu / sqrt(a R^3)) with c = (xi^2 + 1)/(xi^2 - 1) xi^(-1/4) / (2 sqrt 2)
    = 0.5575; the correlations' 0.79 (Mikishev-Dorozhkin) and 0.83 (Stephens et al.) are 1.42
    and 1.49 times that: measured damping exceeds the laminar wall layer (free surface,
    contact line), never falls below it."""
    c = (XI**2 + 1.0) / (XI**2 - 1.0) * XI**-0.25 / (2.0 * math.sqrt(2.0))
    assert c == pytest.approx(0.5575, abs=5e-5)
    assert td.cylinder_dissipation(1.0, 8.0) == pytest.approx(
        (XI**2 + 1.0) / (XI**2 - 1.0), rel=1e-10)
    theory = td.shape_coefficient(td.cylinder_dissipation(1.0, 8.0), XI * math.tanh(8 * XI))
    assert theory == pytest.approx(c, rel=1e-10)
    assert 0.79 / c == pytest.approx(1.417, abs=1e-3)
    assert 0.83 / c == pytest.approx(1.489, abs=1e-3)
    for hr in (0.5, 1.0, 2.0, 4.0):  # correlation above theory at every depth it was fitted
        theory = td.shape_coefficient(td.cylinder_dissipation(1.0, hr), XI * math.tanh(XI * hr))
        assert tp.damping_ratio_cylinder(1.0, 1.0, 1.0, hr) > 1.3 * theory


def _cone_fit(alpha_deg: float, surface_radius: float) -> float:
    """SP-106 (Mikishev-Dorozhkin) upward-opening cone data as fitted in SLOSH-ML, written
    out: gamma / (nu^1/2 g^-1/4) with R the free-surface radius and alpha the half-angle
    (atan(R/h), h the depth from the apex); valid for alpha <= 20 deg."""
    c5 = 0.0126 * alpha_deg + 1.0037
    c4 = -0.0003 * alpha_deg**2 - 0.0031 * alpha_deg + 1.0010
    return 4.964 * c5 * c4**-0.5 * surface_radius**-0.75 / (2.0 * math.pi)


@pytest.mark.parametrize("alpha_deg", [5.0, 10.0, 15.0, 20.0])
def test_cone_shape_factor_matches_the_cone_data(alpha_deg) -> None:
    """Surface in the pointed bottom cone of a cone-bottom cylinder: the shape factor within
    10 % of the cone correlation (measured 1-6 %, growing with the angle; the data scatter
    about +-30 %), and self-similar (Q a_s^(3/4) the same at two fills, as the theory must be
    in a cone; to the Ritz convergence, 3e-5 in the narrow 5 deg cone)."""
    alpha = math.radians(alpha_deg)
    geo = ts.ConeCylinder(1.0, 1.0, alpha, None)
    apex_to_rim = 1.0 / math.tan(alpha)
    values = []
    for frac in (0.3, 0.8):
        h = frac * apex_to_rim
        a_s = h * math.tan(alpha)
        q = td.wall_coefficient(geo, h)
        assert q == pytest.approx(_cone_fit(alpha_deg, a_s), rel=0.10)
        values.append(q * a_s**0.75)
    assert values[0] == pytest.approx(values[1], rel=1e-4)


def test_sphere_shape_factor_against_the_sphere_correlation() -> None:
    """A sphere given as an Ellipsoid (the shape-factor path) against the SP-106 sphere
    correlation: in the lower hemisphere (0.2 <= h/R <= 1) the two fill dependences agree
    within 30 % (the data scatter; measured <= 20 %); the level is 2-5 times below the
    correlation (water/LOX, R = 0.15-1.8 m; docs/tanks.md §4), never above it; the sphere
    therefore keeps its correlation. Above half full the correlation rises towards full and
    the theory does not (documented)."""
    geo = ts.Ellipsoid(1.0, 1.0)
    for nu, a, radius in ((1e-6, 9.81, 0.5), (1.71e-7, 9.81, 1.8), (1e-6, 9.81, 0.15)):
        ratio = []
        for hr in (0.2, 0.4, 0.6, 0.8, 1.0):
            shape = math.sqrt(nu) * a**-0.25 * radius**-0.75 * td.wall_coefficient(geo, hr)
            corr = tp.damping_ratio_sphere(nu, a, radius, hr * radius)
            assert shape < corr
            ratio.append(shape / corr)
        assert max(ratio) / min(ratio) < 1.3
        assert 0.15 < min(ratio) and max(ratio) < 0.6


def test_ritz_sphere_and_ellipsoid_quadratures_agree() -> None:
    """The wall integral through the Sphere's angle quadrature and through the Ellipsoid's
    z-parametrised one (apex: w ds finite, the tangent from (w2'/2, w))."""
    for hr in (0.2, 0.7, 1.0, 1.5):
        a = tp._ritz_modes(tp.Sphere(1.0), hr, None).wall_dissipation
        b = tp._ritz_modes(ts.Ellipsoid(1.0, 1.0), hr, None).wall_dissipation
        assert b[0] == pytest.approx(a[0], rel=1e-6)


def _tank(geometry: GeometrySpec, nu: float) -> TankSpec:
    eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    return TankSpec(name="t", position=(0.0, 0.0, 0.0), dcm_ST=eye, fluid="LOX",
                    fixed_mass=0.0, fixed_height=0.0, fixed_inertia=(0.0, 0.0, 0.0),
                    fluid_props=FluidSpec("LOX", 1141.2, nu), geometry=geometry,
                    liquid_mass=1000.0)


def test_scalings_and_the_table() -> None:
    """gamma ~ nu^(1/2) a^(-1/4) exactly (the factor is geometric); the table's interpolation
    (Q h linear in the depth) within 1 % of the direct shape factor between its points
    (measured <= 0.75 %, largest near empty)."""
    g = GeometrySpec("domed_cylinder", 1.5, 3.0, bottom=K, top=K)
    geo = ts.DomedCylinder(1.5, 3.0, K, K)
    base = _tank(g, 1.71e-7)
    for h in (0.13, 0.71, 1.9, 3.77):
        m = 1141.2 * float(geo.volume(h))
        g0 = td.tank_damping_ratio(base, 9.0, m)
        assert td.tank_damping_ratio(_tank(g, 4 * 1.71e-7), 9.0, m) == pytest.approx(
            2.0 * g0, rel=1e-12)
        assert td.tank_damping_ratio(base, 16 * 9.0, m) == pytest.approx(g0 / 2.0, rel=1e-12)
        direct = math.sqrt(1.71e-7) * 9.0**-0.25 * td.wall_coefficient(geo, h)
        assert g0 == pytest.approx(direct, rel=1e-2)


def test_domed_cylinder_tends_to_the_cylinder() -> None:
    """Surface d >= 1 R above a sqrt(2):1 dome: the mode decays away from the dome (as
    exp(-xi d/R)), so the shape factor is the cylinder correlation at that surface within 2 %,
    closer as d grows."""
    geo = ts.DomedCylinder(1.0, 4.0, K, K)
    errors = []
    for d in (1.0, 1.5, 2.5):
        h = K + d
        cyl = tp.damping_ratio_cylinder(1.0, 1.0, 1.0, h)
        errors.append(abs(td.wall_coefficient(geo, h) / cyl - 1.0))
    assert errors[0] < 0.02
    assert errors[0] > errors[1] > errors[2]


def test_capsule_is_continuous_at_its_dome() -> None:
    """A capsule uses the shape factor at every fill: no jump where the surface enters the
    straight part (the sphere correlation below it would jump by a factor ~3)."""
    g = GeometrySpec("capsule", 0.54, 0.84)
    geo = tp.Capsule(0.54, 0.84)
    tank = _tank(g, 1.71e-7)
    lo, hi = (1141.2 * float(geo.volume(0.54 * (1.0 + s))) for s in (-1e-6, 1e-6))
    assert td.tank_damping_ratio(tank, 9.81, lo) == pytest.approx(
        td.tank_damping_ratio(tank, 9.81, hi), rel=1e-4)
    depths, qh = td.wall_coefficient_table(geo)
    assert np.all(np.diff(depths) > 0.0) and np.all(np.asarray(qh) > 0.0)
