"""Equivalent-mechanical-model (EMM) parameters of propellant tanks, as functions of the load.

Physics: docs/physics.md (cited below as "§n"), with its literature sources. Everything here is
implemented from the formulas stated there (linear potential flow, flat free surface, settled
liquid); nothing is copied from other code.

Model (paper eqs. (1), (2); docs/conventions.md): per tank a fixed ("nonsloshing") body of mass
``m0`` at height ``h0`` with pitch/yaw inertia ``I0`` about that point (roll inertia 0), plus
``N <= 3`` spherical pendulums, mode ``i`` with bob mass ``m_i``, rod length ``l_i`` and hinge
height ``h_i``; the bob hangs at ``h_i - l_i``. Heights are measured from the tank bottom (lowest
point) along the tank axis. For every N:

    (1)  m0 + sum m_i = m_liq
    (2)  m0 h0 + sum m_i (h_i - l_i) = m_liq h_liq          (h_liq = liquid CoM height)

hold exactly (§2.1, §2.3: m0 and h0 are *defined* by them from the kept modes).
Pendulum frequencies follow the axial specific force a: ``omega_i^2 = a / l_i``, i.e. the
"frequency factor" ``lambda_i = 1/l_i`` (1/m) is the geometric quantity.

Geometries (tanks of revolution, heights from the bottom apex)
--------------------------------------------------------------
:class:`Cylinder` (flat bottom and top), :class:`Sphere`, :class:`Capsule` (cylinder with
hemispherical ends). Each gives the liquid volume at depth h and its inverse, the liquid CoM
height, the wall radius and the free-surface area. Any other contour (ellipsoidal domes,
ellipsoids, cones, common bulkheads, contour tables): generator/tank_shapes.py, whose exact
quadrature feeds the same Ritz eigenproblem (:func:`_ritz_from_quadrature`; docs/tanks.md).

How the parameters are obtained
-------------------------------
* Cylinder: closed forms of §3.2 (xi_n = zeros of J1'; these and tanh, exp computed by
  generator/deterministic.py, so the same floats on every machine), fixed body by the truncation
  rule of §2.3 and ``I0`` from the impulsive-inertia series of §3.2 / §2.4 with the
  truncated-model rule ``I0(N) = J_O + sum_{n>N} m_n b_n^2 - m0(N) h0(N)^2``, all series summed
  over 4000 terms (tails below 1e-7 relative).
* Sphere and capsule: a Rayleigh-Ritz solver for the lateral (m = 1 azimuthal) sloshing modes.
  Velocity potential ``Phi = psi(r, z) cos(theta)``, ``psi = sum_k a_k R_k`` with the regular
  solid harmonics ``R_k = rho^k P_k^1(cos vartheta)`` (k = 1..K) about the axial centroid of the
  liquid (a complete harmonic set; lengths scaled so that |rho| <= 1 in the liquid). Eigenproblem
  ``K a = lambda M a`` with ``K = int_V grad(Phi_i).grad(Phi_j) dV`` (the wall Neumann condition
  is natural) and ``M = int_F Phi_i Phi_j dS`` on the flat free surface; both integrals are
  evaluated *exactly* by Gauss-Legendre quadrature (the integrands are polynomials in r and z
  on every piece of the liquid, including under the spherical domes). Conditioning is handled
  by an SVD of the weighted-gradient matrix (an orthonormal basis of the energy regularised by
  (tau s_0)^2 |a|^2, tau = 1e-12, which damps the directions that are rounding noise, §3.4), so
  the generalized problem reduces to the SVD of the free-surface trace matrix. All of it is
  computed with generator/deterministic.py (no BLAS, LAPACK or libm: Householder QR and
  one-sided Jacobi SVD in elementwise numpy, Gauss-Legendre nodes from exact integers), so the
  outputs are the same floats on every IEEE-754 machine, however ill-conditioned the liquid;
  they are rounded to SOLVER_DIGITS (:func:`rounded`) before eqs. (1), (2) are imposed. Per
  mode: ``lambda_n`` (l_n = 1/lambda_n),
  the modal mass of §2.2 result 1 ``m_n = rho pi lambda_n (int r^2 f_n dr)^2 /
  int r f_n^2 dr`` (f_n = free-surface shape) and the hinge = height of the line of action of
  the modal pressure on the wetted wall *and* bottom (§2.2 result 2; wall integrals by
  Gauss-Legendre in the polar angle on domes). For a sphere the hinge comes out at the centre to
  rounding (the pressure acts through it); it is checked to 1e-8 R and then set exactly.
  ``I0``: the same basis solves the rigid-lid (Stokes-Zhukovsky) pitch problem, whose inertia
  equals the pitch inertia of the all-mode EMM with the bobs frozen,
  ``J_S = J_O + sum_all m_n b_n^2`` (checked against the cylinder series to 1e-8), so the
  §2.4 rule becomes ``I0(N) = J_S - sum_{n<=N} m_n b_n^2 - m0(N) h0(N)^2`` (all about the
  liquid CoM to avoid cancellation). Sphere with N >= 1: ``I0 = 0`` exactly (§3.1: no
  liquid moment about the centre; the rule would add the inertia of the neglected modes n > N
  lumped into m0, at most 6e-4 m R^2 for N = 1 and 3e-5 m R^2 for N = 3 over 0.03-99 % fill,
  which is dropped); with N = 0 the rule (rigid-lid inertia about the CoM, up to 0.11 m R^2).
  Capsule: the rule throughout (continuous across the dome junctions).
  One solve takes ~40 ms (K = 40) to ~250 ms (K = 72), most of it the Householder QR of the
  weighted-gradient matrix (3 x quadrature nodes rows, K columns).

Convergence of the Ritz solver (sphere of radius 1; columns omega_1^2 R/a, m_1/m, omega_2^2 R/a,
m_2/m, omega_3^2 R/a, m_3/m against the number K of solid harmonics; default K = 40, and 56
when the free surface is above the centre of its dome)::

    fill 0.05  K=24  1.100946 0.904279 5.98599 0.002313 10.9629 0.000171   (same for K=32..72)
    fill 0.50  K=24  1.560157 0.579693 5.27555 0.014576  8.5044 0.003717   (same for K=32..72)
    fill 0.90  K=24  2.719163 0.216741 7.01855 0.015246 11.0499 0.004854
               K=40  2.719121 0.216748 7.01810 0.015252 11.0483 0.004861
               K=56  2.719114 0.216749 7.01803 0.015253 11.0480 0.004862
               K=72  2.719112 0.216749 7.01801 0.015253 11.0479 0.004862
    fill 0.95  K=24  3.348996 0.138142 8.23298 0.011919 12.8986 0.003926
               K=56  3.348729 0.138165 8.23066 0.011938 12.8908 0.003946
               K=72  3.348717 0.138166 8.23056 0.011939 12.8905 0.003947
    fill 0.989 K=24  5.144200 0.049015 11.9129 0.005542 20.0541 0.003273
               K=40  5.141499 0.049059 11.8876 0.005589 18.4838 0.001942
               K=56  5.141022 0.049068 11.8840 0.005595 18.4718 0.001948
               K=72  5.140844 0.049071 11.8827 0.005597 18.4681 0.001950

    capsule Lc = 2R (omega_1^2 R/a, m_1/m, H_1/R, omega_2^2 R/a, I0/(m R^2)):
    h/R 1.25   K=24  1.724163 0.464599 1.053778 5.32749 0.0003904
               K=56  1.724163 0.464599 1.053779 5.32749 0.0003905
    h/R 3.5    K=24  2.415417 0.105496 2.771448 6.37660 0.3639384
               K=56  2.415370 0.105500 2.771448 6.37603 0.3639441

i.e. 6-7 digits up to half fill, >= 5 digits at 90 % and ~4 digits at 99 % for mode 1 (3 for
modes 2, 3): the contact line of a more-than-half-full dome is a re-entrant corner, where the
convergence is algebraic. At very low fill the result is limited by rounding to ~1e-6.
The capsule (Lc = 2R) converges like the sphere; a flat-bottom cylinder reproduces the closed
forms (incl. m0, h0, I0) to 1e-7 for 0.25 <= h/R <= 6 and to 4e-5 at h/R = 0.05 and 10
(rounding in the thin or long domain). Usable range of the Ritz solver: depth >= 0.01 R
and, when the surface is in an upper dome, its height above the dome centre <= 0.88 R (sphere
fill <= 0.9896); outside, :func:`emm_parameters` raises ValueError and :class:`ParameterTable`
holds the end values.

Tables for simulation
---------------------
:class:`ParameterTable` samples :func:`emm_parameters` on a liquid-mass grid (or takes a user
table, :meth:`ParameterTable.from_user_table`), interpolates with C2 cubic splines, and at every
evaluation re-imposes eqs. (1) and (2) exactly, with consistent first and second derivatives
with respect to the liquid mass.

Damping (§4): :func:`damping_ratio_cylinder`, :func:`damping_ratio_sphere`,
:func:`hinge_damping_coefficient`; :func:`bond_number` (§5.2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from slosh.generator import deterministic as det
from slosh.generator.tank_shapes import RevolvedTank, flat_bottom_wall

__all__ = [
    "SOLVER_DIGITS",
    "Capsule",
    "Cylinder",
    "EMMParameters",
    "ParameterTable",
    "Sphere",
    "bond_number",
    "damping_ratio_cylinder",
    "damping_ratio_sphere",
    "emm_parameters",
    "hinge_damping_coefficient",
    "rounded",
]

MAX_MODES = 3
RITZ_MIN_DEPTH = 0.01  # [R] shallowest liquid handled by the Ritz solver
RITZ_MAX_DOME_HEIGHT = 0.88  # [R] highest free surface above an upper dome's centre (Ritz)
_N_SERIES = 4000  # terms of the cylinder infinite-mode series
_BASIS_DEFAULT = 40  # solid harmonics used by the Ritz solver (see the convergence study)
_BASIS_REENTRANT = 56  # ... when the free surface is above the centre of its dome
_M0_FLOOR = 1e-9  # ParameterTable: m0 is never allowed below this fraction of m_liq
_ESTIMATE_FRACTION = 0.6  # the error estimate's coarser basis, a fraction of K ...
_ESTIMATE_SAFETY = 3.0  # ... and the factor on the change (see _ritz_from_quadrature)
_RITZ_REGULARISATION = 1e-12  # tau: energy regularisation of the basis (_ritz_from_quadrature)
ACCURACY_MODE1 = 1e-6  # stated relative accuracy of mode 1 (lambda, m, hinge) ...
ACCURACY_HIGHER = 1e-5  # ... and of modes 2-3: tables whose estimates exceed it warn
SOLVER_DIGITS = 10  # significant digits kept of every computed tank parameter (see rounded)


# =============================================================================================
# Small helpers


def _positive(label: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{label} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise ValueError(f"{label} must be positive and finite, got {value!r}")
    return number


def _out(values: np.ndarray, like: object) -> float | np.ndarray:
    """Return a float for scalar input, an array otherwise."""
    return float(values) if np.ndim(like) == 0 else values


def rounded(x, digits: int = SOLVER_DIGITS, scale=None):
    """`x` (a number or an array) rounded to `digits` significant decimal digits of `scale`.

    scale: the size the quantity is judged by (a number, or an array broadcast against x), e.g.
    the liquid mass for a mode mass or the tank height for a hinge height; default x itself.
    Every computed tank parameter (Ritz solver, cylinder closed forms, spline knot slopes) goes
    through here before it reaches generated code or a table. Those values are already the
    same floats on every machine (generator/deterministic.py, docs/architecture.md "Same
    results on every machine"), and so are the rounded ones (correctly rounded through
    Python's decimal conversion); the rounding keeps the tables at the solver's meaningful
    digits: it is accurate to 5-7 digits, so 10 lose nothing. Zeros, infinities and NaN pass
    through. Returns a float for a scalar, an array otherwise.
    """
    if isinstance(digits, bool) or not isinstance(digits, int) or not 1 <= digits <= 17:
        raise ValueError(f"digits must be an integer 1..17, got {digits!r}")
    arr = np.asarray(x, dtype=float)
    ref = np.broadcast_to(arr if scale is None else np.asarray(scale, dtype=float), arr.shape)
    out = np.empty(arr.shape)
    for i, (v, size) in enumerate(zip(arr.ravel().tolist(), ref.ravel().tolist(), strict=True)):
        size = abs(size) if math.isfinite(size) and size != 0.0 else abs(v)
        if size == 0.0 or not math.isfinite(v):
            out.flat[i] = v
            continue
        decade = int(format(size, ".16e").rsplit("e", 1)[1])  # floor(log10 size), exactly
        out.flat[i] = round(v, digits - 1 - decade)
    return float(out) if arr.ndim == 0 else out


def _cap_volume(radius: float, d: np.ndarray) -> np.ndarray:
    """Volume of a spherical cap of depth d (0 <= d <= 2R)."""
    return np.pi * d * d * (3.0 * radius - d) / 3.0


def _cap_depth(radius: float, volume: np.ndarray) -> np.ndarray:
    """Inverse of _cap_volume: safeguarded Newton on the cubic (bisection bracket kept) from
    the small-cap approximation, per element until its step is below 4e-16 of the depth, in
    plain arithmetic: the same float on every machine, to full relative precision also for a
    nearly empty sphere (as tables.c's cap_depth, operation by operation)."""
    total = 4.0 / 3.0 * np.pi * radius**3
    v = np.clip(np.asarray(volume, dtype=float), 0.0, total)
    lo = np.zeros(v.shape)
    hi = np.full(v.shape, 2.0 * radius)
    d = np.where(v <= 0.5 * total, np.minimum(np.sqrt(v / (np.pi * radius)), radius),
                 2.0 * radius - np.minimum(np.sqrt((total - v) / (np.pi * radius)), radius))
    active = (v > 0.0) & (v < total)
    for _ in range(400):
        if not np.any(active):
            break
        f = _cap_volume(radius, d) - v
        lo = np.where(active & ~(f > 0.0), d, lo)
        hi = np.where(active & (f > 0.0), d, hi)
        area = np.pi * d * (2.0 * radius - d)
        with np.errstate(divide="ignore", invalid="ignore"):
            new = np.where(area > 0.0, d - f / area, 0.5 * (lo + hi))
        new = np.where((lo < new) & (new < hi), new, 0.5 * (lo + hi))
        done = (np.abs(new - d) <= 4e-16 * new) | (hi - lo <= 4e-16 * new)
        d = np.where(active, new, d)
        active &= ~done
    return np.where(v <= 0.0, 0.0, np.where(v >= total, 2.0 * radius, d))


def _cap_first_moment(radius: float, d: np.ndarray) -> np.ndarray:
    """int_0^d z A(z) dz for a bottom cap, A = pi z (2R - z)."""
    return np.pi * (2.0 * radius * d**3 / 3.0 - d**4 / 4.0)


# =============================================================================================
# Geometry


@dataclass(frozen=True)
class Cylinder:
    """Upright circular cylinder with flat bottom and top: radius R, inner height H [m].

    The closed forms assume a free surface at every depth up to H included (at h = H they give
    the brim-full values; a closed tank that is completely full has no slosh at all).
    """

    radius: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("Cylinder radius [m]", self.radius))
        object.__setattr__(self, "height", _positive("Cylinder height [m]", self.height))

    @property
    def volume_total(self) -> float:
        return math.pi * self.radius**2 * self.height

    def volume(self, h):
        """Liquid volume [m3] at depth h [m] (clipped to [0, height])."""
        hh = np.clip(np.asarray(h, dtype=float), 0.0, self.height)
        return _out(np.pi * self.radius**2 * hh, h)

    def depth(self, volume):
        """Depth [m] holding `volume` [m3] (clipped to [0, volume_total])."""
        v = np.clip(np.asarray(volume, dtype=float), 0.0, self.volume_total)
        return _out(v / (np.pi * self.radius**2), volume)

    def com_height(self, h):
        """Liquid CoM height above the bottom [m] at depth h."""
        hh = np.clip(np.asarray(h, dtype=float), 0.0, self.height)
        return _out(0.5 * hh, h)

    def wall_radius(self, z):
        """Radius of the wall [m] at height z (0 outside the tank)."""
        zz = np.asarray(z, dtype=float)
        return _out(np.where((zz >= 0.0) & (zz <= self.height), self.radius, 0.0), z)

    def surface_area(self, h):
        """Free-surface area pi w(h)^2 [m2] at depth h."""
        return _out(np.pi * np.asarray(self.wall_radius(h), dtype=float) ** 2, h)

    def _first_moment(self, h: float) -> float:
        hh = min(max(h, 0.0), self.height)
        return math.pi * self.radius**2 * hh * hh / 2.0

    def _ritz_layout(self, h: float) -> _Layout:
        r = self.radius
        return _Layout(
            domain=((0.0, h, "cyl", 0.0),),
            walls=(("cyl", 0.0, h), ("flat", 0.0, r)),
            surface_radius=r,
        )


@dataclass(frozen=True)
class Sphere:
    """Spherical tank of inner radius R [m]; the bottom apex is the height origin."""

    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("Sphere radius [m]", self.radius))

    @property
    def height(self) -> float:
        return 2.0 * self.radius

    @property
    def volume_total(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3

    def volume(self, h):
        hh = np.clip(np.asarray(h, dtype=float), 0.0, self.height)
        return _out(_cap_volume(self.radius, hh), h)

    def depth(self, volume):
        v = np.clip(np.asarray(volume, dtype=float), 0.0, self.volume_total)
        return _out(_cap_depth(self.radius, v), volume)

    def com_height(self, h):
        r = self.radius
        hh = np.clip(np.asarray(h, dtype=float), 0.0, self.height)
        # S/V = [pi(2R h^3/3 - h^4/4)] / [pi h^2 (3R - h)/3], factored so that h -> 0 is fine
        return _out(hh * (8.0 * r - 3.0 * hh) / (4.0 * (3.0 * r - hh)), h)

    def wall_radius(self, z):
        zz = np.asarray(z, dtype=float)
        inside = (zz >= 0.0) & (zz <= self.height)
        return _out(np.where(inside, np.sqrt(np.clip(zz * (self.height - zz), 0.0, None)), 0.0), z)

    def surface_area(self, h):
        return _out(np.pi * np.asarray(self.wall_radius(h), dtype=float) ** 2, h)

    def _first_moment(self, h: float) -> float:
        return float(_cap_first_moment(self.radius, min(max(h, 0.0), self.height)))

    def _ritz_layout(self, h: float) -> _Layout:
        r = self.radius
        return _Layout(
            domain=((0.0, h, "sph", r),),
            walls=(("sph", r, 0.0, h),),
            surface_radius=math.sqrt(max(h * (2.0 * r - h), 0.0)),
        )


@dataclass(frozen=True)
class Capsule:
    """Cylinder of radius R and straight length Lc with hemispherical ends [m].

    Heights from the bottom apex: bottom dome 0..R, straight part R..R+Lc, top dome
    R+Lc..2R+Lc.
    """

    radius: float
    cylinder_length: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("Capsule radius [m]", self.radius))
        object.__setattr__(
            self, "cylinder_length", _positive("Capsule cylinder_length [m]", self.cylinder_length)
        )

    @property
    def height(self) -> float:
        return 2.0 * self.radius + self.cylinder_length

    @property
    def volume_total(self) -> float:
        r = self.radius
        return 4.0 / 3.0 * math.pi * r**3 + math.pi * r * r * self.cylinder_length

    def volume(self, h):
        r, lc = self.radius, self.cylinder_length
        hh = np.clip(np.asarray(h, dtype=float), 0.0, self.height)
        v_bottom = 2.0 / 3.0 * math.pi * r**3
        v = np.where(
            hh <= r,
            _cap_volume(r, np.minimum(hh, r)),
            np.where(
                hh <= r + lc,
                v_bottom + math.pi * r * r * (hh - r),
                self.volume_total - _cap_volume(r, np.clip(self.height - hh, 0.0, r)),
            ),
        )
        return _out(v, h)

    def depth(self, volume):
        r, lc = self.radius, self.cylinder_length
        v = np.clip(np.asarray(volume, dtype=float), 0.0, self.volume_total)
        v_bottom = 2.0 / 3.0 * math.pi * r**3
        v_top = v_bottom + math.pi * r * r * lc
        d = np.where(
            v <= v_bottom,
            _cap_depth(r, np.minimum(v, v_bottom)),
            np.where(
                v <= v_top,
                r + (v - v_bottom) / (math.pi * r * r),
                self.height - _cap_depth(r, np.clip(self.volume_total - v, 0.0, v_bottom)),
            ),
        )
        return _out(d, volume)

    def com_height(self, h):
        hh = np.asarray(h, dtype=float)
        flat = np.atleast_1d(hh).ravel()
        out = np.empty(flat.shape)
        r = self.radius
        for i, x in enumerate(flat):
            x = min(max(float(x), 0.0), self.height)
            if x <= r:  # same as a sphere of the same radius
                out[i] = x * (8.0 * r - 3.0 * x) / (4.0 * (3.0 * r - x))
            else:
                out[i] = self._first_moment(x) / float(self.volume(x))
        return _out(out.reshape(hh.shape), h)

    def wall_radius(self, z):
        r, lc = self.radius, self.cylinder_length
        zz = np.asarray(z, dtype=float)
        zt = r + lc
        w = np.where(
            zz <= r,
            np.sqrt(np.clip(zz * (2.0 * r - zz), 0.0, None)),
            np.where(zz <= zt, r, np.sqrt(np.clip(r * r - (zz - zt) ** 2, 0.0, None))),
        )
        inside = (zz >= 0.0) & (zz <= self.height)
        return _out(np.where(inside, w, 0.0), z)

    def surface_area(self, h):
        return _out(np.pi * np.asarray(self.wall_radius(h), dtype=float) ** 2, h)

    def _first_moment(self, h: float) -> float:
        r, lc = self.radius, self.cylinder_length
        x = min(max(h, 0.0), self.height)
        if x <= r:
            return float(_cap_first_moment(r, x))
        s = float(_cap_first_moment(r, r))
        zt = r + lc
        s += math.pi * r * r * (min(x, zt) ** 2 - r * r) / 2.0
        if x > zt:
            d = x - zt
            s += math.pi * (zt * (r * r * d - d**3 / 3.0) + r * r * d * d / 2.0 - d**4 / 4.0)
        return s

    def _ritz_layout(self, h: float) -> _Layout:
        r, lc = self.radius, self.cylinder_length
        zt = r + lc
        domain = [(0.0, min(h, r), "sph", r)]
        walls: list[tuple] = [("sph", r, 0.0, min(h, r))]
        if h > r:
            domain.append((r, min(h, zt), "cyl", 0.0))
            walls.append(("cyl", r, min(h, zt)))
        if h > zt:
            domain.append((zt, h, "sph", zt))
            walls.append(("sph", zt, zt, h))
        return _Layout(
            domain=tuple(domain), walls=tuple(walls), surface_radius=float(self.wall_radius(h))
        )


Geometry = Cylinder | Sphere | Capsule | RevolvedTank  # the latter: generator/tank_shapes.py


def _check_geometry(geometry: object) -> None:
    if not isinstance(geometry, (Cylinder, Sphere, Capsule, RevolvedTank)):
        raise TypeError(f"geometry must be a Cylinder, Sphere, Capsule or a tank_shapes shape, "
                        f"got {geometry!r}")


# =============================================================================================
# EMM parameters


@dataclass(frozen=True)
class EMMParameters:
    """EMM of one tank at one load (SI units; heights above the tank bottom along its axis).

    liquid_mass m_liq [kg]; fill = liquid volume / tank volume; depth h [m] (on the axis);
    com_height h_liq [m]; fixed body m0 [kg] at h0 [m] with pitch/yaw inertia I0 [kg m2] about
    that point (roll 0); per mode (tuples of length N): masses m_i [kg], lengths l_i [m],
    hinge_heights h_i [m], frequency_factors lambda_i = omega_i^2 / a = 1 / l_i [1/m].
    """

    liquid_mass: float
    fill: float
    depth: float
    com_height: float
    m0: float
    h0: float
    I0: float
    masses: tuple[float, ...]
    lengths: tuple[float, ...]
    hinge_heights: tuple[float, ...]
    frequency_factors: tuple[float, ...]
    # per kept mode, the solver's error estimate (relative lambda, m_i, hinge / max(hinge, R)):
    # the difference to a ~0.6 K-harmonic solve (tank_physics._estimate); zeros for closed forms
    error_estimate: tuple[tuple[float, float, float], ...] = ()

    @property
    def n_modes(self) -> int:
        return len(self.masses)

    @property
    def bob_heights(self) -> tuple[float, ...]:
        """h_i - l_i [m]."""
        return tuple(hh - ll for hh, ll in zip(self.hinge_heights, self.lengths, strict=True))

    def frequencies(self, a: float) -> tuple[float, ...]:
        """Natural frequencies omega_i = sqrt(a / l_i) [rad/s] at axial specific force a."""
        return tuple(math.sqrt(max(a, 0.0) * lam) for lam in self.frequency_factors)


@dataclass(frozen=True)
class _Layout:
    """Liquid region for the Ritz solver: domain pieces (z0, z1, kind, centre), wall pieces
    ('cyl', z0, z1) | ('sph', centre, z0, z1) | ('flat', 0, R), free-surface radius [m]."""

    domain: tuple[tuple[float, float, str, float], ...]
    walls: tuple[tuple, ...]
    surface_radius: float


@dataclass(frozen=True)
class _Modes:
    """Raw modal data (all modes found): lambda [1/m], m_n/rho [m3], hinge [m]; rigid-lid pitch
    inertia J_S/rho [m5] about z_ref."""

    lam: np.ndarray
    mass: np.ndarray
    hinge: np.ndarray
    lid_inertia: float
    z_ref: float
    # per mode: wall integral of |grad_t Phi|^2 over volume integral of |grad Phi|^2 [1/m]
    # (Stokes-layer damping, docs/physics.md §4.5); None without the wall's area weights
    wall_dissipation: np.ndarray | None = None
    # error estimate (3, modes): relative lambda, m and hinge / max(hinge, R) (see _estimate)
    estimate: np.ndarray | None = None


@lru_cache(maxsize=1)
def _xi() -> np.ndarray:
    """Zeros of J1' (§1), enough for the infinite-mode series (mpmath and McMahon's expansion:
    the same floats everywhere; scipy's jnp_zeros agrees to 5e-16)."""
    return det.bessel_j1_derivative_zeros(_N_SERIES)


def _cylinder_modes(radius: float, h: float) -> tuple[np.ndarray, ...]:
    """Closed forms of §3.2 for all series modes: lambda, m_n/m, l, hinge, bob."""
    xi = _xi()
    x = xi * h / radius
    t = det.tanh(x)  # not numpy's tanh, whose last bit depends on the SIMD dispatch
    lam = xi * t / radius
    frac = 2.0 * t / (xi * (xi * xi - 1.0) * (h / radius))
    length = 1.0 / lam
    bob = h - (2.0 * radius / xi) * det.tanh(0.5 * x)
    return lam, frac, length, bob + length, bob


def _cylinder_impulsive_inertia(radius: float, h: float, density: float) -> float:
    """J_O of §3.2 / §2.4: impulsive pitch inertia about the bottom centre."""
    xi = _xi()
    k = xi / radius
    kh = k * h
    t = det.tanh(kh)
    e = det.exp(-kh)
    s = 2.0 * e / (1.0 + e * e)  # sech, overflow-free
    beta = 2.0 * radius / (xi * xi - 1.0)
    series = np.sum(radius * beta * (-h * h * t / k + h * (1.0 - 4.0 * s) / k**2 + 4.0 * t / k**3))
    return density * math.pi * (radius**2 * h**3 / 3.0 + series)


def _solid_harmonics(k_max: int, r: np.ndarray, z: np.ndarray):
    """m = 1 regular solid harmonics R_k = rho^k P_k^1 (sign such that R_1 = r), k = 1..k_max,
    with dR/dr and dR/dz; recurrence k R_{k+1} = (2k+1) z R_k - (k+1) rho^2 R_{k-1}."""
    n = r.shape[0]
    val = np.empty((k_max, n))
    d_r = np.empty((k_max, n))
    d_z = np.empty((k_max, n))
    rho2 = r * r + z * z
    prev = np.zeros(n)
    prev_r = np.zeros(n)
    prev_z = np.zeros(n)
    cur = r.copy()
    cur_r = np.ones(n)
    cur_z = np.zeros(n)
    val[0], d_r[0], d_z[0] = cur, cur_r, cur_z
    for k in range(1, k_max):
        a, b = (2 * k + 1) / k, (k + 1) / k
        nxt = a * z * cur - b * rho2 * prev
        nxt_r = a * z * cur_r - b * (2.0 * r * prev + rho2 * prev_r)
        nxt_z = a * (cur + z * cur_z) - b * (2.0 * z * prev + rho2 * prev_z)
        prev, prev_r, prev_z = cur, cur_r, cur_z
        cur, cur_r, cur_z = nxt, nxt_r, nxt_z
        val[k], d_r[k], d_z[k] = cur, cur_r, cur_z
    return val, d_r, d_z


def _default_basis(layout: _Layout, h: float, radius: float) -> int:
    """Number of solid harmonics: 40, more for long columns and for re-entrant contact lines."""
    k = _BASIS_DEFAULT
    top = layout.walls[-1] if layout.walls[-1][0] != "flat" else layout.walls[0]
    if top[0] == "sph" and h > top[1] + 1e-12 * radius:
        k = _BASIS_REENTRANT  # surface above a dome centre: obtuse contact angle
    if h > 4.0 * radius:  # long column
        k = max(k, min(_BASIS_REENTRANT, int(_BASIS_DEFAULT + 2.0 * (h / radius - 4.0))))
    return k


def _ritz_modes(geometry: Geometry, h: float, n_basis: int | None) -> _Modes:
    """Rayleigh-Ritz lateral sloshing modes of the liquid of depth h (see module docstring)."""
    if isinstance(geometry, RevolvedTank):  # any contour: its own exact quadrature
        k_max = n_basis if n_basis is not None else geometry.default_basis(h)
        if k_max < 4 or k_max > 120:
            raise ValueError(f"n_basis must be in 4..120, got {k_max}")
        q = geometry.ritz_quadrature(h, k_max)
        modes = _ritz_from_quadrature(
            k_max, geometry.radius, q.hs, q.r_dom, q.z_dom, q.w_dom, q.z_cg, q.r_wall,
            q.z_wall, q.w_force, q.w_moment, q.r_fs, q.z_fs, q.w_fs, q.a_s,
            wall_area=(q.w_area, q.t_r, q.t_z))
        return geometry.settle_massless_hinges(modes, h)
    return _ritz_solve(geometry, h, n_basis)


def _ritz_solve(geometry: Geometry, h: float, n_basis: int | None) -> _Modes:
    radius = geometry.radius
    layout = geometry._ritz_layout(h)
    k_max = n_basis if n_basis is not None else _default_basis(layout, h, radius)
    if k_max < 4 or k_max > 120:
        raise ValueError(f"n_basis must be in 4..120, got {k_max}")
    hs = h / radius  # everything below in units of R
    nq = k_max + 3  # Gauss points per direction: exact for the degree-2K integrands
    x, w = det.gauss_legendre(nq)
    xw, ww = det.gauss_legendre(k_max + 16)

    # --- liquid domain quadrature (exact: polynomial integrands on every piece)
    rs, zs, ws = [], [], []
    for z0, z1, kind, centre in layout.domain:
        z0s, z1s, cs = z0 / radius, z1 / radius, centre / radius
        if z1s <= z0s:
            continue
        zq = z0s + 0.5 * (z1s - z0s) * (x + 1.0)
        wz = 0.5 * (z1s - z0s) * w
        if kind == "cyl":
            wall = np.ones_like(zq)
        else:
            wall = np.sqrt(np.clip(1.0 - (zq - cs) ** 2, 0.0, None))
        rq = 0.5 * wall[:, None] * (x[None, :] + 1.0)
        wq = (wz * 0.5 * wall)[:, None] * w[None, :]
        rs.append(rq.ravel())
        zs.append(np.broadcast_to(zq[:, None], rq.shape).ravel())
        ws.append((np.pi * rq * wq).ravel())
    r_dom, z_dom, w_dom = np.concatenate(rs), np.concatenate(zs), np.concatenate(ws)
    # w_dom = pi r dr dz (the theta integral of cos^2), so sum(w_dom) = V / 2
    z_cg = float(np.sum(w_dom * z_dom) / np.sum(w_dom))

    # --- wall quadrature: force and moment (about z = 0) weights, pi included; plain area
    # weights pi w ds and the unit meridional tangent (t_r, t_z) for the Stokes layer
    wr, wz_, wf, wm, wa, tr, tz = [], [], [], [], [], [], []
    for piece in layout.walls:
        if piece[0] == "cyl":
            z0s, z1s = piece[1] / radius, piece[2] / radius
            if z1s <= z0s:
                continue
            zq = z0s + 0.5 * (z1s - z0s) * (xw + 1.0)
            wq = 0.5 * (z1s - z0s) * ww
            wr.append(np.ones_like(zq))
            wz_.append(zq)
            wf.append(np.pi * wq)
            wm.append(np.pi * wq * zq)
            wa.append(np.pi * wq)
            tr.append(np.zeros_like(zq))
            tz.append(np.ones_like(zq))
        elif piece[0] == "sph":  # parametrised by z: w = sqrt(1 - (z - c)^2), weights pi w dz
            cs, z0s, z1s = piece[1] / radius, piece[2] / radius, piece[3] / radius
            if z1s <= z0s:
                continue
            zq = z0s + 0.5 * (z1s - z0s) * (xw + 1.0)
            wall = np.sqrt(np.clip(1.0 - (zq - cs) ** 2, 0.0, None))
            wq = 0.5 * (z1s - z0s) * ww * wall
            wr.append(wall)
            wz_.append(zq)
            wf.append(np.pi * wq)
            wm.append(np.pi * wq * cs)  # the pressure acts through the sphere centre
            # unit sphere: ds = dz / w, so the area weight pi w ds is pi dz; tangent (c - z, w)
            wa.append(np.pi * 0.5 * (z1s - z0s) * ww)
            tr.append(cs - zq)
            tz.append(wall)
        else:  # flat bottom disk z = 0
            for out, part in zip((wr, wz_, wf, wm, wa, tr, tz),
                                 flat_bottom_wall(0.0, 1.0, k_max + 16), strict=True):
                out.append(part)
    r_wall, z_wall = np.concatenate(wr), np.concatenate(wz_)
    w_force, w_moment = np.concatenate(wf), np.concatenate(wm)
    wall_area = (np.concatenate(wa), np.concatenate(tr), np.concatenate(tz))

    # --- free surface
    a_s = layout.surface_radius / radius
    r_fs = 0.5 * a_s * (x + 1.0)
    w_fs = np.pi * r_fs * 0.5 * a_s * w
    z_fs = np.full_like(r_fs, hs)

    return _ritz_from_quadrature(k_max, radius, hs, r_dom, z_dom, w_dom, z_cg, r_wall, z_wall,
                                 w_force, w_moment, r_fs, z_fs, w_fs, a_s, wall_area=wall_area)


def _ritz_from_quadrature(k_max, radius, hs, r_dom, z_dom, w_dom, z_cg, r_wall, z_wall,
                          w_force, w_moment, r_fs, z_fs, w_fs, a_s, wall_area=None) -> _Modes:
    """The Ritz eigenproblem from the quadrature of one liquid region (units of R).

    All arithmetic is generator/deterministic.py's (elementwise IEEE operations, numpy's
    pairwise sums, Householder QR and one-sided Jacobi SVDs written out in numpy): no BLAS,
    LAPACK or libm, so the outputs are the same floats on every machine (docs/physics.md §3.4).
    """
    # --- basis about the axial centroid, scaled to |rho| <= 1
    corners = np.sqrt(np.concatenate([r_wall * r_wall + (z_wall - z_cg) ** 2,
                                      [a_s * a_s + (hs - z_cg) ** 2]]))
    scale = float(np.max(corners)) * (1.0 + 1e-12)

    def basis(r: np.ndarray, z: np.ndarray):
        val, d_r, d_z = _solid_harmonics(k_max, r / scale, (z - z_cg) / scale)
        return val, d_r / scale, d_z / scale

    val, d_r, d_z = basis(r_dom, z_dom)
    sq = np.sqrt(w_dom)
    grad_t = np.concatenate([d_r * sq, d_z * sq, val / r_dom * sq], axis=1)  # row k: harmonic k
    col = np.sqrt(np.add.reduce(grad_t * grad_t, axis=1))
    grad_t /= col[:, None]
    val_fs = basis(r_fs, z_fs)[0]
    trace = (val_fs * np.sqrt(w_fs)).T / col  # (free-surface nodes, harmonics)
    tri = det.householder_r(grad_t)
    # Orthonormal directions of the regularised energy a'(K + (tau s_0)^2 I)a (a: the column-
    # scaled coefficients, K = tri' tri, s_0 its largest singular value): the solid harmonics
    # are nearly dependent on a thin or long liquid (singular values down to 1e-25 s_0), and
    # directions computed from s < 1e-8 s_0 are rounding noise. Damping them smoothly (no rank
    # decision, continuous in the depth) bounds the condition number by 1/tau^2. tau = 1e-12:
    # the former 3e-7 moved results by up to 8e-3 (a bulkhead apex) and 3e-5 (a cone-cylinder
    # kink) against the converged finite elements (tests/test_tank_fem.py); with 1e-12 none of
    # the case list's results is worse and the machine independence is the arithmetic's. (§3.4)
    # The basis is to_orth = L^-1 with L'L = K + (tau s_0)^2 I (L: the triangle
    # of the QR of [tri; tau s_0 I]); any T with T'(K + (tau s_0)^2 I)T = I gives the same
    # modes (the ones of V diag(1/sqrt(s^2 + (tau s_0)^2)) from an SVD of tri up to a rotation).
    k = tri.shape[0]
    damping = _RITZ_REGULARISATION * det.largest_singular_value(tri)
    val_wall = basis(r_wall, z_wall)[0]

    def reduced(kk: int):
        """Modes of the first kk harmonics: the leading kk x kk block of tri is the QR triangle
        of the first kk columns, so a coarser basis costs only this small reduction."""
        stacked = np.concatenate([tri[:kk, :kk].T, damping * np.eye(kk)], axis=1)
        to_orth = det.triangular_inverse(det.householder_r(stacked))
        s2, v2t = det.jacobi_svd(det.matmul(np.ascontiguousarray(trace[:, :kk]), to_orth))
        good = s2 > s2[0] * 1e-10
        lam = 1.0 / s2[good] ** 2
        coef = det.matmul(to_orth, v2t[good].T) / col[:kk, None]  # columns: raw-basis modes
        coef_t = np.ascontiguousarray(coef.T)
        f_fs = det.matmul(coef_t, val_fs[:kk])
        c = det.matmul(f_fs, r_fs * w_fs)  # pi int r^2 f dr
        norm = det.matmul(f_fs**2, w_fs)  # pi int r f^2 dr
        mass = lam * c * c / norm  # m_n / rho (units R^3)
        f_wall = det.matmul(coef_t, val_wall[:kk])
        hinge = det.matmul(f_wall, w_moment) / det.matmul(f_wall, w_force)
        return lam, mass, hinge, coef, to_orth

    lam, mass, hinge, coef, to_orth = reduced(k)
    # error estimate: _ESTIMATE_SAFETY times the change from a solve with the first ~0.6 K
    # harmonics. Measured against the converged finite elements (tests/test_tank_fem.py) the
    # change alone underestimates where the convergence stalls (re-entrant corner 0.76, bulkhead
    # apex 0.43 of the true error), three times it bounds the error on every case.
    if _ESTIMATE_FRACTION:
        coarse = reduced(max(4, int(round(_ESTIMATE_FRACTION * k))))
        estimate = _estimate((lam, mass, hinge), coarse[:3], float(np.sum(w_dom)))
    else:  # switched off (runtime/apps/bench_tables.py: the cost of the estimate)
        estimate = np.zeros((3, MAX_MODES))

    # --- rigid-lid pitch inertia about the liquid CoM: Neumann data (z - z_ref) n_r - r n_z
    b = det.matmul(val_wall, w_moment - z_cg * w_force)
    b -= det.matmul(val_fs, w_fs * r_fs)  # lid: n = +z, v_n = -r cos(theta)
    lid = float(np.add.reduce(det.matmul(np.ascontiguousarray(to_orth.T), b / col) ** 2))

    return _Modes(
        lam=lam / radius,
        mass=mass * radius**3,
        hinge=hinge * radius,
        lid_inertia=lid * radius**5,
        z_ref=z_cg * radius,
        estimate=estimate,
        wall_dissipation=_wall_dissipation(coef, basis, r_dom, z_dom, w_dom, r_wall, z_wall,
                                           wall_area, radius),
    )


def _estimate(fine, coarse, half_volume: float) -> np.ndarray:
    """(3, n) relative differences of lambda, m and hinge (over max(|hinge|, R); units of R)
    between the K- and the ~0.6 K-harmonic solutions times _ESTIMATE_SAFETY, for the first
    MAX_MODES modes; modes
    without mass (< 1e-12 of the liquid: no line of action) count only by lambda."""
    n = min(MAX_MODES, fine[0].size, coarse[0].size)
    out = np.zeros((3, MAX_MODES))
    lam, mass, hinge = (np.asarray(v[:n]) for v in fine)
    lam_c, mass_c, hinge_c = (np.asarray(v[:n]) for v in coarse)
    out[0, :n] = _ESTIMATE_SAFETY * np.abs(lam - lam_c) / lam
    massive = mass > 1e-12 * half_volume
    with np.errstate(divide="ignore", invalid="ignore"):
        out[1, :n] = np.where(massive, np.abs(mass - mass_c) / np.abs(mass), 0.0)
        out[2, :n] = np.where(massive, np.abs(hinge - hinge_c) / np.maximum(np.abs(hinge), 1.0),
                              0.0)
    out[1:, :n] *= _ESTIMATE_SAFETY
    out[:, n:] = 1.0  # modes the coarse basis did not find: no estimate (100 %)
    return out


_DISSIPATION_MODES = 1  # modes whose wall dissipation is computed (tank_damping uses mode 1)


def _wall_dissipation(coef, basis, r_dom, z_dom, w_dom, r_wall, z_wall, wall_area,
                      radius: float) -> np.ndarray | None:
    """Stokes-layer dissipation integrals of the first modes (docs/physics.md §4.5): for
    Phi = F(r, z) cos(theta), the wall integral of |grad_t Phi|^2 = (dF/ds)^2 cos^2 + (F/r)^2
    sin^2 over the volume integral of |grad Phi|^2 [1/m]. coef: raw-basis coefficients (columns:
    modes), basis: (r, z) -> values and r, z derivatives of the basis; wall_area: plain area
    weights pi r ds (the theta integral of cos^2 included) and the unit meridional tangent
    (t_r, t_z) at the wall nodes, units of R. Elementwise numpy and sums only (no BLAS), like
    the rest of the solver: the same floats on every machine."""
    if wall_area is None:
        return None
    w_area, t_r, t_z = wall_area
    c = coef[:, :_DISSIPATION_MODES, None]

    def field(r, z):  # F, dF/dr, dF/dz of each kept mode at the nodes
        val, d_r, d_z = basis(r, z)
        return (np.sum(c * val[:, None, :], axis=0), np.sum(c * d_r[:, None, :], axis=0),
                np.sum(c * d_z[:, None, :], axis=0))

    f, f_r, f_z = field(r_dom, z_dom)
    volume = np.sum(w_dom * (f_r * f_r + f_z * f_z + (f / r_dom) ** 2), axis=1)
    f, f_r, f_z = field(r_wall, z_wall)
    f_s = f_r * t_r + f_z * t_z
    wall = np.sum(w_area * (f_s * f_s + (f / r_wall) ** 2), axis=1)
    return wall / volume / radius


def _check_ritz_range(geometry: Geometry, h: float) -> None:
    if isinstance(geometry, RevolvedTank):
        geometry.check_ritz_depth(h)
        return
    r = geometry.radius
    slack = 1e-12 * r  # depths come back from masses: allow the round trip's rounding
    if h < RITZ_MIN_DEPTH * r - slack:
        raise ValueError(
            f"depth {h!r} m is below the Ritz solver's range (>= {RITZ_MIN_DEPTH} R = "
            f"{RITZ_MIN_DEPTH * r!r} m)"
        )
    top_centre = geometry.height - r
    if isinstance(geometry, (Sphere, Capsule)) and (
            h > top_centre + RITZ_MAX_DOME_HEIGHT * r + slack):
        raise ValueError(
            f"depth {h!r} m is above the Ritz solver's range (free surface at most "
            f"{RITZ_MAX_DOME_HEIGHT} R above the top-dome centre, depth <= "
            f"{top_centre + RITZ_MAX_DOME_HEIGHT * r!r} m)"
        )


def _fixed_body(mass: float, h_liq: float, masses: np.ndarray, hinges: np.ndarray,
                lengths: np.ndarray) -> tuple[float, float]:
    """m0 and h0 from eqs. (1), (2) for the given modes (sums in a fixed order)."""
    m0 = mass - math.fsum(masses)
    h0 = (mass * h_liq - math.fsum(masses * (hinges - lengths))) / m0
    return m0, h0


def emm_parameters(
    geometry: Geometry,
    density: float,
    liquid_mass: float,
    n_modes: int,
    *,
    method: str = "auto",
    n_basis: int | None = None,
) -> EMMParameters:
    """EMM parameters of `geometry` holding `liquid_mass` [kg] of liquid of `density` [kg/m3].

    n_modes: 0..3 pendulums kept; m0, h0 from eqs. (1), (2) (§2.1), I0 by the §2.4
    rule (sphere with n_modes >= 1: 0). method: 'auto' (closed form for a Cylinder, Ritz otherwise),
    'closed_form' (Cylinder only) or 'ritz'; n_basis: number of solid harmonics for the Ritz
    solver (default chosen from the geometry, see the module docstring).

    Raises ValueError for a load outside (0, capacity], a load outside the Ritz solver's range,
    or bad arguments.
    """
    _check_geometry(geometry)
    rho = _positive("density [kg/m3]", density)
    mass = _positive("liquid_mass [kg]", liquid_mass)
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)):
        raise ValueError(f"n_modes must be an integer 0..{MAX_MODES}, got {n_modes!r}")
    n = int(n_modes)
    if not 0 <= n <= MAX_MODES:
        raise ValueError(f"n_modes must be an integer 0..{MAX_MODES}, got {n_modes!r}")
    capacity = rho * geometry.volume_total
    if mass > capacity * (1.0 + 1e-9):
        raise ValueError(
            f"liquid_mass {mass!r} kg exceeds the tank capacity {capacity!r} kg "
            f"(density {rho!r} kg/m3 x volume {geometry.volume_total!r} m3)"
        )
    mass = min(mass, capacity)
    volume = mass / rho
    h = float(geometry.depth(volume))
    h_liq = float(geometry.com_height(h))
    fill = volume / geometry.volume_total

    if method not in ("auto", "closed_form", "ritz"):
        raise ValueError(f"method must be 'auto', 'closed_form' or 'ritz', got {method!r}")
    closed = isinstance(geometry, Cylinder) and method != "ritz"
    if method == "closed_form" and not isinstance(geometry, Cylinder):
        raise ValueError("method 'closed_form' exists for a Cylinder only")

    # The modal values (the same floats on every machine: generator/deterministic.py) are
    # rounded to SOLVER_DIGITS, the solver's meaningful digits and a little more; m0 and h0
    # then follow from them by eqs. (1), (2) in plain arithmetic, so the equations hold
    # exactly for the rounded values.
    if closed:
        radius = geometry.radius
        lam, frac, length, hinge, bob = _cylinder_modes(radius, h)
        m_all = frac * mass
        lams = rounded(lam[:n])
        lengths = 1.0 / lams
        masses = rounded(m_all[:n], scale=mass)
        hinges = rounded(hinge[:n], scale=geometry.height)
        m0, h0 = _fixed_body(mass, h_liq, masses, hinges, lengths)
        # J_O + sum_{n>N} m_n b_n^2: the pitch inertia of the liquid with the kept bobs frozen
        # minus theirs, about the bottom
        j_rest = rounded(_cylinder_impulsive_inertia(radius, h, rho)
                         + float(np.sum(m_all[n:] * bob[n:] ** 2)))
        i0 = j_rest - m0 * h0 * h0
        estimate = tuple((0.0, 0.0, 0.0) for _ in range(n))
    else:
        _check_ritz_range(geometry, h)
        modes = _ritz_modes(geometry, h, n_basis)
        if modes.lam.size < n:
            raise RuntimeError(f"Ritz solver found only {modes.lam.size} modes")
        # plus the rounding to SOLVER_DIGITS of the liquid mass / the tank height (rounded())
        ulp = 0.5 * 10.0 ** (1 - SOLVER_DIGITS)
        massive = rho * modes.mass[:n] > 1e-12 * mass  # others: no m, no line of action
        estimate = tuple(
            (float(modes.estimate[0, i] + ulp),
             float(modes.estimate[1, i] + ulp * mass / (rho * modes.mass[i])) if massive[i]
             else 0.0,
             float(modes.estimate[2, i] + ulp * geometry.height / max(
                 abs(modes.hinge[i]), geometry.radius)) if massive[i] else 0.0)
            for i in range(n))
        lams = rounded(modes.lam[:n])
        lengths = 1.0 / lams
        masses = rounded(rho * modes.mass[:n], scale=mass)
        hinges = rounded(modes.hinge[:n], scale=geometry.height)
        centre_hinge = isinstance(geometry, Sphere) or (
            isinstance(geometry, Capsule) and h <= geometry.radius
        )
        if centre_hinge:
            # §3.1: all wall pressure passes through the (bottom-dome) centre
            err = np.max(np.abs(modes.hinge[:n] - geometry.radius), initial=0.0)
            if err > 1e-8 * geometry.radius:
                raise RuntimeError(f"Ritz hinge off the sphere centre by {err!r} m")
            hinges[:] = geometry.radius
        m0, h0 = _fixed_body(mass, h_liq, masses, hinges, lengths)
        zr = rounded(modes.z_ref, scale=geometry.height)
        i0 = (
            rounded(rho * modes.lid_inertia)
            - float(np.sum(masses * (hinges - lengths - zr) ** 2))
            - m0 * (h0 - zr) ** 2
        )
        if isinstance(geometry, Sphere) and n > 0:
            i0 = 0.0  # §3.1 (the rule would give <= 6e-4 m R^2 for N >= 1)
    if m0 <= 0.0:
        raise RuntimeError(f"non-positive fixed mass m0 = {m0!r} kg")
    if i0 < -1e-6 * mass * geometry.radius**2:
        raise RuntimeError(f"negative fixed-body inertia I0 = {i0!r} kg m2")
    return EMMParameters(
        liquid_mass=mass,
        fill=fill,
        depth=h,
        com_height=h_liq,
        m0=m0,
        h0=h0,
        I0=float(max(i0, 0.0)),
        masses=tuple(float(v) for v in masses),
        lengths=tuple(float(v) for v in lengths),
        hinge_heights=tuple(float(v) for v in hinges),
        frequency_factors=tuple(float(v) for v in lams),
        error_estimate=estimate,
    )


# =============================================================================================
# Tables for simulation


def _normal_name(name: str) -> str:
    return name.strip().lower().replace("_", "")


_FIXED_COLUMNS = {"i0": "I0", "hliq": "h_liq", "m0": "m0", "h0": "h0"}


def _depth_grid(geometry: Geometry, n_points: int, lo: float, hi: float) -> list[np.ndarray]:
    """Depth grids of the smooth pieces between dome junctions, cosine-clustered towards both
    ends of every piece, about n_points in total (at least 8 per piece)."""
    breaks = [lo]
    junctions: tuple[float, ...] = ()
    if isinstance(geometry, Capsule):
        junctions = (geometry.radius, geometry.radius + geometry.cylinder_length)
    elif isinstance(geometry, RevolvedTank):
        junctions = geometry.junctions
    if junctions:
        for junction in junctions:
            if lo + 0.02 * geometry.radius < junction < hi - 0.02 * geometry.radius:
                breaks.append(junction)
    breaks.append(hi)
    spans = np.diff(breaks)
    # weight short pieces up: parameters vary on the scale R near domes, slowly in between
    weight = np.minimum(spans, 2.0 * geometry.radius)
    counts = np.maximum(8, np.round(n_points * weight / weight.sum())).astype(int)
    pieces = []
    for a, b, k in zip(breaks[:-1], breaks[1:], counts, strict=True):
        # (1 - cos(pi t)) / 2 at t = 0, 1/(k-1), ..., 1, correctly rounded (not libm's cosine)
        x = a + (b - a) * np.array(det.cosine_clustering(int(k)))
        x[0], x[-1] = a, b  # exact ends: b (1 + ulp) would leave the solver's range
        pieces.append(x)
    return pieces


def _spline(x: np.ndarray, y: np.ndarray) -> CubicHermiteSpline:
    """The C2 cubic spline (not-a-knot) through (x, y) with its knot slopes (scipy's
    CubicSpline system, solved in plain arithmetic: deterministic.not_a_knot_slopes) rounded to
    SOLVER_DIGITS: the Hermite cubics through the data with those slopes (values and slopes
    continuous exactly, second derivatives to the rounding). scipy's CubicHermiteSpline forms
    its coefficients elementwise, so they are the same floats everywhere too."""
    slopes = det.not_a_knot_slopes(x, y)
    slopes = rounded(slopes, scale=np.max(np.abs(slopes), axis=0))  # per column
    return CubicHermiteSpline(x, y, slopes, axis=0)


class _PiecewiseSpline:
    """C2 cubic splines (not-a-knot) on consecutive pieces sharing their end points; values and
    derivatives at a junction are those of the piece above it."""

    def __init__(self, pieces_x: list[np.ndarray], pieces_y: list[np.ndarray]) -> None:
        self.splines = [_spline(x, y) for x, y in zip(pieces_x, pieces_y, strict=True)]
        self.starts = np.array([x[0] for x in pieces_x])

    def __call__(self, x: float, nu: int = 0) -> np.ndarray:
        k = max(int(np.searchsorted(self.starts, x, side="right")) - 1, 0)
        return self.splines[k](x, nu)


class ParameterTable:
    """EMM parameters of one tank against the liquid mass, with exact eqs. (1), (2) and rates.

    Built from :func:`emm_parameters` on a grid of depths (cosine-clustered towards empty and
    full, dome junctions included) or from a user table (:meth:`from_user_table`). Interpolated
    quantities ("shape" parameters): the mode mass fractions m_i/m_liq, the frequency factors
    lambda_i = 1/l_i, the bob heights b_i = h_i - l_i and I0/m_liq (smooth also where l_i and h_i
    grow like 1/depth in a shallow cylinder), each by a C2 cubic spline in the liquid mass
    (not-a-knot ends; for a capsule one spline per smooth piece between the dome junctions,
    where the parameters have a jump in their second derivative). At every evaluation

        m_i = (m_i/m_liq) m_liq,  m0 = m_liq - sum m_i,
        h0 = (m_liq h_liq - sum m_i (h_i - l_i)) / m0

    are recomputed with the exact h_liq of the geometry (user tables without a geometry: a
    spline of m_liq h_liq), so eqs. (1) and (2) hold to rounding, and the first and second
    derivatives with respect to m_liq are differentiated consistently (for a geometry
    d(m h_liq)/dm = depth and d2(m h_liq)/dm2 = 1/(rho A_surface)).

    Outside the grid [liquid_mass[0], liquid_mass[-1]] the shape parameters are held at the end
    value with zero derivatives (clamping); masses and I0 keep scaling with m_liq so that eqs.
    (1), (2) stay exact. m_liq = 0 gives zero masses and inertia, h0 at its limit, zero rates.
    Should m0 fall below 1e-9 m_liq (a user table with almost no fixed liquid), it is floored
    there with zero rates; eq. (1) is then off by at most that floor.
    """

    def __init__(
        self,
        geometry: Geometry,
        density: float,
        n_modes: int,
        *,
        n_points: int = 160,
        fill_range: tuple[float, float] | None = None,
        n_basis: int | None = None,
    ) -> None:
        _check_geometry(geometry)
        rho = _positive("density [kg/m3]", density)
        if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)):
            raise ValueError(f"n_modes must be an integer 0..{MAX_MODES}, got {n_modes!r}")
        if not 0 <= int(n_modes) <= MAX_MODES:
            raise ValueError(f"n_modes must be an integer 0..{MAX_MODES}, got {n_modes!r}")
        if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)):
            raise ValueError(f"n_points must be an integer >= 8, got {n_points!r}")
        if n_points < 8:
            raise ValueError(f"n_points must be an integer >= 8, got {n_points!r}")
        r = geometry.radius
        lo = 2.0 * RITZ_MIN_DEPTH * r
        if isinstance(geometry, Cylinder):
            hi = geometry.height
        else:
            hi = geometry.height - r + RITZ_MAX_DOME_HEIGHT * r
        if isinstance(geometry, RevolvedTank):
            lo, hi = geometry.ritz_depth_range()
            lo *= 2.0
        if fill_range is not None:
            f_lo, f_hi = (float(v) for v in fill_range)
            if not 0.0 < f_lo < f_hi <= 1.0:
                raise ValueError(f"fill_range must satisfy 0 < lo < hi <= 1, got {fill_range!r}")
            lo = float(geometry.depth(f_lo * geometry.volume_total))
            hi = min(hi, float(geometry.depth(f_hi * geometry.volume_total)))
            if not isinstance(geometry, Cylinder) and lo < RITZ_MIN_DEPTH * r:
                raise ValueError(f"fill_range {fill_range!r} starts below the Ritz solver range")
            if hi <= lo:
                raise ValueError(f"fill_range {fill_range!r} is outside the solver range")
        n = int(n_modes)
        masses, shapes, cache = [], [], {}
        for depths in _depth_grid(geometry, int(n_points), lo, hi):
            # interior grid depths rounded (they come out of a cosine), the ends kept exact
            depths = np.concatenate([depths[:1], rounded(depths[1:-1], scale=hi), depths[-1:]])
            piece_m = rho * np.asarray(geometry.volume(depths), dtype=float)
            shape = np.empty((depths.size, 3 * n + 1))
            for j, m in enumerate(piece_m):
                key = float(depths[j])
                if key not in cache:  # junctions are shared by two pieces
                    cache[key] = emm_parameters(geometry, rho, float(m), n, n_basis=n_basis)
                shape[j] = _shape_row(cache[key])
            masses.append(piece_m)
            shapes.append(shape)
        self._setup(masses, shapes, n, geometry, rho, rho * geometry.volume_total, None)
        grid = sorted(cache)
        self.accuracy_depths = np.array(grid)
        self.accuracy = np.array([cache[d].error_estimate for d in grid]).reshape(len(grid), n, 3)

    # ----------------------------------------------------------------------------------------
    def _setup(self, masses, shapes, n_modes, geometry, density, capacity, moment) -> None:
        """masses, shapes: lists (one entry per smooth piece) of grid masses and shape rows
        [m_i/m, lambda_i = 1/l_i, b_i = h_i - l_i, I0/m]; moment: m h_liq at the grid (no
        geometry)."""
        self.n_modes = n_modes
        self.geometry = geometry
        self.density = density
        self.capacity = capacity
        keep = [np.ones(masses[0].size, bool)] + [
            np.arange(x.size) > 0 for x in masses[1:]
        ]  # drop the duplicated junction rows from the flat copies
        self.liquid_mass = np.concatenate([x[k] for x, k in zip(masses, keep, strict=True)])
        self.shape_table = np.concatenate([y[k] for y, k in zip(shapes, keep, strict=True)])
        self._shape = _PiecewiseSpline(masses, shapes)
        self._moment = None if moment is None else _spline(self.liquid_mass, moment)
        self.accuracy_depths = None  # solver error estimates at the grid (computed tables)
        self.accuracy = None

    def accuracy_summary(self) -> dict | None:
        """The worst error estimate of the solves behind the table (None for a user table):
        mode 1 (max of relative lambda, m, hinge) and modes 2-3, each with the fill [0-1] where
        it occurs, and whether they are within ACCURACY_MODE1 / ACCURACY_HIGHER."""
        if self.accuracy is None or self.n_modes == 0:
            return None
        geo = self.geometry
        fills = np.asarray(geo.volume(self.accuracy_depths), dtype=float) / geo.volume_total
        out: dict = {}
        for label, sel, target in (("mode1", slice(0, 1), ACCURACY_MODE1),
                                   ("modes23", slice(1, 3), ACCURACY_HIGHER)):
            part = self.accuracy[:, sel, :]
            if part.size == 0:
                continue
            worst = np.max(part.reshape(part.shape[0], -1), axis=1)
            j = int(np.argmax(worst))
            q = ("lambda", "m", "hinge")[int(np.argmax(part[j].max(axis=0)))]
            out[label] = {"estimate": float(rounded(worst[j], 2)),
                          "fill": round(float(fills[j]), 4),
                          "quantity": q, "target": target, "met": bool(worst[j] <= target)}
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the evaluated values, in order: m0, h0, I0, then m_i, l_i, h_i per mode."""
        out = ["m0", "h0", "I0"]
        for i in range(1, self.n_modes + 1):
            out += [f"m{i}", f"l{i}", f"h{i}"]
        return tuple(out)

    @property
    def mass_range(self) -> tuple[float, float]:
        """Liquid-mass interval covered by the table [kg]."""
        return float(self.liquid_mass[0]), float(self.liquid_mass[-1])

    def _liquid_moment(self, m: float, mc: float, inside: bool) -> tuple[float, float, float]:
        """S = m h_liq and its first two derivatives with respect to m."""
        if self._moment is None:
            geo, rho = self.geometry, self.density
            h = float(geo.depth(m / rho))
            area = max(float(geo.surface_area(h)), 1e-12 * math.pi * geo.radius**2)
            return rho * geo._first_moment(h), h, 1.0 / (rho * area)
        if inside:
            return (float(self._moment(m)), float(self._moment(m, 1)), float(self._moment(m, 2)))
        h_liq = float(self._moment(mc)) / mc
        return m * h_liq, h_liq, 0.0

    def evaluate(self, liquid_mass: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(values, d/dm, d2/dm2) at `liquid_mass` [kg], each ordered as :attr:`names`."""
        m = float(liquid_mass)
        if not math.isfinite(m) or m < 0.0:
            raise ValueError(f"liquid_mass must be finite and >= 0, got {liquid_mass!r}")
        if self.capacity is not None and m > self.capacity * (1.0 + 1e-9):
            raise ValueError(
                f"liquid_mass {m!r} kg exceeds the tank capacity {self.capacity!r} kg"
            )
        if self.capacity is not None:
            m = min(m, self.capacity)
        n = self.n_modes
        lo, hi = self.mass_range
        inside = lo <= m <= hi
        mc = min(max(m, lo), hi)
        s = self._shape(mc)
        s1 = self._shape(mc, 1) if inside else np.zeros_like(s)
        s2 = self._shape(mc, 2) if inside else np.zeros_like(s)
        phi, phi1, phi2 = s[:n], s1[:n], s2[:n]
        lam, lam1, lam2 = s[n : 2 * n], s1[n : 2 * n], s2[n : 2 * n]
        bob, bob1, bob2 = s[2 * n : 3 * n], s1[2 * n : 3 * n], s2[2 * n : 3 * n]
        iota, iota1, iota2 = s[3 * n], s1[3 * n], s2[3 * n]
        # lambda = 1/l and the bob height b = h - l stay smooth where l and h ~ 1/depth
        length = 1.0 / lam
        length1 = -lam1 * length**2
        length2 = (2.0 * lam1 * lam1 / lam - lam2) * length**2
        hinge, hinge1, hinge2 = bob + length, bob1 + length1, bob2 + length2

        mi = phi * m
        mi1 = phi + m * phi1
        mi2 = 2.0 * phi1 + m * phi2
        i0, i01, i02 = iota * m, iota + m * iota1, 2.0 * iota1 + m * iota2
        if i0 < 0.0:  # spline undershoot where I0 ~ 0
            i0 = i01 = i02 = 0.0

        if m == 0.0:
            h0 = float((-np.sum(phi * bob)) / (1.0 - np.sum(phi)))
            values = np.concatenate([[0.0, h0, 0.0], np.column_stack([mi, length, hinge]).ravel()])
            return values, np.zeros_like(values), np.zeros_like(values)

        m0 = m - float(np.sum(mi))
        m01 = 1.0 - float(np.sum(mi1))
        m02 = -float(np.sum(mi2))
        if m0 < _M0_FLOOR * m:
            m0, m01, m02 = _M0_FLOOR * m, 0.0, 0.0
        big_s, big_s1, big_s2 = self._liquid_moment(m, mc, inside)
        p = big_s - float(np.sum(mi * bob))
        p1 = big_s1 - float(np.sum(mi1 * bob + mi * bob1))
        p2 = big_s2 - float(np.sum(mi2 * bob + 2.0 * mi1 * bob1 + mi * bob2))
        h0 = p / m0
        h01 = (p1 - h0 * m01) / m0
        h02 = (p2 - 2.0 * h01 * m01 - h0 * m02) / m0

        values = np.concatenate([[m0, h0, i0], np.column_stack([mi, length, hinge]).ravel()])
        d1 = np.concatenate([[m01, h01, i01], np.column_stack([mi1, length1, hinge1]).ravel()])
        d2 = np.concatenate([[m02, h02, i02], np.column_stack([mi2, length2, hinge2]).ravel()])
        return values, d1, d2

    __call__ = evaluate

    # ----------------------------------------------------------------------------------------
    @classmethod
    def from_user_table(
        cls,
        abscissa: Sequence[float] | np.ndarray,
        columns: Mapping[str, Sequence[float] | np.ndarray],
        against: str = "liquid_mass",
        capacity: float | None = None,
        *,
        geometry: Geometry | None = None,
        density: float | None = None,
    ) -> ParameterTable:
        """A table from user data: rows at liquid masses [kg] or fills (against='fill').

        columns (names case-insensitive, '_' ignored, so 'm_1' = 'm1', 'h_liq' = 'hliq'):
        per mode i = 1..N (N <= 3, contiguous) ``m{i}`` [kg] >= 0, ``l{i}`` [m] > 0,
        ``h{i}`` [m]; ``I0`` [kg m2] >= 0 (optional, default 0); and either ``h_liq`` [m] (the
        liquid CoM; m0, h0 are then computed from eqs. (1), (2)) or both ``m0`` [kg] and ``h0``
        [m] (eq. (1) is then checked to 1e-6 relative at every row). If both are given, both
        equations are checked. capacity [kg]: tank capacity, required for against='fill'
        (mass = fill x capacity). geometry and density (optional, together): the exact liquid
        CoM of the geometry is then used (and checked against h_liq/h0 data to 1e-6).

        Raises ValueError naming the column, the row (0-based) and the value for: a
        non-increasing or out-of-range abscissa (fill outside (0, 1], mass outside
        (0, capacity]), negative masses or inertia, non-positive lengths, non-finite values,
        columns of the wrong length, unknown or incomplete columns, and eq. (1)/(2) failures.
        """
        if against not in ("liquid_mass", "fill"):
            raise ValueError(f"against must be 'liquid_mass' or 'fill', got {against!r}")
        if (geometry is None) != (density is None):
            raise ValueError("geometry and density must be given together")
        rho = None
        if geometry is not None:
            _check_geometry(geometry)
            rho = _positive("density [kg/m3]", density)
            geo_capacity = rho * geometry.volume_total
            if capacity is not None:
                cap = _positive("capacity [kg]", capacity)
                if abs(cap - geo_capacity) > 1e-9 * geo_capacity:
                    raise ValueError(
                        f"capacity {capacity!r} kg differs from density x tank volume = "
                        f"{geo_capacity!r} kg"
                    )
            capacity = geo_capacity
        elif capacity is not None:
            capacity = _positive("capacity [kg]", capacity)
        if against == "fill" and capacity is None:
            raise ValueError("capacity [kg] is required for a table against fill")

        x = _column_values(against, abscissa, None)
        if x.size < 2:
            raise ValueError(f"column {against!r}: got {x.size} rows: expected at least 2")
        for i in range(x.size):
            if i > 0 and not x[i] > x[i - 1]:
                raise ValueError(
                    f"column {against!r}, row {i}: got {float(x[i])!r}: expected strictly "
                    f"increasing values (previous row {float(x[i - 1])!r})"
                )
            if against == "fill" and not 0.0 < x[i] <= 1.0:
                raise ValueError(
                    f"column 'fill', row {i}: got {float(x[i])!r}: expected 0 < fill <= 1"
                )
            if against == "liquid_mass" and not (
                x[i] > 0.0 and (capacity is None or x[i] <= capacity * (1.0 + 1e-12))
            ):
                upper = "" if capacity is None else f" <= capacity {capacity!r} kg"
                raise ValueError(
                    f"column 'liquid_mass', row {i}: got {float(x[i])!r}: "
                    f"expected a mass > 0{upper}"
                )
        mass = x * capacity if against == "fill" else x

        if not isinstance(columns, Mapping):
            raise ValueError(f"columns must map column names to arrays, got {columns!r}")
        data: dict[str, tuple[str, np.ndarray]] = {}
        allowed = "m1, l1, h1, m2, l2, h2, m3, l3, h3, I0, h_liq, m0, h0"
        for key, value in columns.items():
            if not isinstance(key, str):
                raise ValueError(f"column name {key!r}: expected text (one of {allowed})")
            canon = _normal_name(key)
            if canon not in _FIXED_COLUMNS and not (
                len(canon) == 2 and canon[0] in "mlh" and canon[1] in "123"
            ):
                raise ValueError(f"column {key!r}: unknown column name: expected one of {allowed}")
            if canon in data:
                raise ValueError(f"column {key!r}: duplicates column {data[canon][0]!r}")
            data[canon] = (key, _column_values(key, value, x.size))

        n = 0
        while n < MAX_MODES and any(f"{c}{n + 1}" in data for c in "mlh"):
            n += 1
        for i in range(1, MAX_MODES + 1):
            present = [c for c in "mlh" if f"{c}{i}" in data]
            if i > n and present:
                raise ValueError(
                    f"column {data[present[0] + str(i)][0]!r}: mode {i} given without mode {n + 1}"
                )
            if i <= n and len(present) < 3:
                missing = [f"{c}{i}" for c in "mlh" if c not in present]
                raise ValueError(f"columns for mode {i}: missing {', '.join(missing)}")

        def col(canon: str) -> np.ndarray:
            return data[canon][1]

        def name(canon: str) -> str:
            return data[canon][0]

        for i in range(1, n + 1):
            _check_rows(name(f"m{i}"), col(f"m{i}"), lambda v: v >= 0.0, "a mass >= 0")
            _check_rows(name(f"l{i}"), col(f"l{i}"), lambda v: v > 0.0, "a length > 0")
        i0 = col("i0") if "i0" in data else np.zeros(x.size)
        if "i0" in data:
            _check_rows(name("i0"), i0, lambda v: v >= 0.0, "an inertia >= 0")
        if "m0" in data:
            _check_rows(name("m0"), col("m0"), lambda v: v >= 0.0, "a mass >= 0")
        mi = np.array([col(f"m{i}") for i in range(1, n + 1)]).reshape(n, x.size)
        li = np.array([col(f"l{i}") for i in range(1, n + 1)]).reshape(n, x.size)
        hi = np.array([col(f"h{i}") for i in range(1, n + 1)]).reshape(n, x.size)
        sum_m = mi.sum(axis=0)
        sum_mb = (mi * (hi - li)).sum(axis=0)

        if geometry is not None:
            depth = np.asarray(geometry.depth(mass / rho), dtype=float)
            h_liq = np.asarray(geometry.com_height(depth), dtype=float)
        elif "hliq" in data:
            h_liq = col("hliq")
        elif "m0" in data and "h0" in data:
            h_liq = None
        else:
            raise ValueError("columns: need 'h_liq', or both 'm0' and 'h0' (or a geometry)")

        for j in range(x.size):
            m0 = mass[j] - sum_m[j]
            if not m0 > 0.0:
                raise ValueError(
                    f"column {name('m1') if n else 'm0'!r}, row {j}: mode masses sum to "
                    f"{sum_m[j]!r} kg: expected less than the liquid mass {mass[j]!r} kg"
                )
            if "m0" in data and abs(col("m0")[j] - m0) > 1e-6 * mass[j]:
                raise ValueError(
                    f"column {name('m0')!r}, row {j}: got {col('m0')[j]!r}: expected "
                    f"m_liq - sum m_i = {m0!r} (eq. (1), tolerance 1e-6 m_liq)"
                )
            scale = 1e-6 * mass[j] * max(1e-3, float(np.max(np.abs(hi[:, j]), initial=0.0)),
                                         float(np.max(li[:, j], initial=0.0)))
            if "hliq" in data and h_liq is not None and geometry is not None:
                if abs(col("hliq")[j] - h_liq[j]) * mass[j] > scale + 1e-6 * mass[j] * abs(
                    h_liq[j]
                ):
                    raise ValueError(
                        f"column {name('hliq')!r}, row {j}: got {col('hliq')[j]!r}: expected "
                        f"the liquid CoM of the geometry {float(h_liq[j])!r}"
                    )
            if "h0" in data and h_liq is not None:
                h0 = (mass[j] * h_liq[j] - sum_mb[j]) / m0
                tol = scale + 1e-6 * mass[j] * max(abs(h_liq[j]), abs(h0))
                if abs(col("h0")[j] - h0) * m0 > tol:
                    raise ValueError(
                        f"column {name('h0')!r}, row {j}: got {col('h0')[j]!r}: expected "
                        f"(m_liq h_liq - sum m_i (h_i - l_i)) / m0 = {h0!r} (eq. (2), "
                        f"tolerance 1e-6 m_liq x max height)"
                    )
        if h_liq is None:  # from eq. (2) with the given fixed body
            h_liq = (col("m0") * col("h0") + sum_mb) / mass

        shape = np.column_stack([(mi / mass).T, (1.0 / li).T, (hi - li).T, i0 / mass])
        table = cls.__new__(cls)
        moment = None if geometry is not None else mass * h_liq
        table._setup([mass], [shape.reshape(x.size, 3 * n + 1)], n, geometry, rho, capacity, moment)
        return table


def _shape_row(p: EMMParameters) -> np.ndarray:
    """Interpolated quantities of one grid point: m_i/m, lambda_i, b_i = h_i - l_i, I0/m."""
    m = p.liquid_mass
    return np.concatenate(
        [np.asarray(p.masses) / m, p.frequency_factors, p.bob_heights, [p.I0 / m]]
    )


def _column_values(name: str, values: object, n_rows: int | None) -> np.ndarray:
    """A user column as a 1-D float array, finite, of n_rows entries (if given)."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"column {name!r}: got {values!r}: expected a list of numbers") from None
    if arr.ndim != 1:
        raise ValueError(f"column {name!r}: got an array of shape {arr.shape}: expected 1-D")
    if n_rows is not None and arr.size != n_rows:
        raise ValueError(
            f"column {name!r}: got {arr.size} rows: expected {n_rows} (as many as the abscissa)"
        )
    for i, v in enumerate(arr):
        if not math.isfinite(v):
            raise ValueError(
                f"column {name!r}, row {i}: got {float(v)!r}: expected a finite number"
            )
    if isinstance(values, (list, tuple)):
        for i, v in enumerate(values):
            if isinstance(v, bool):
                raise ValueError(f"column {name!r}, row {i}: got {v!r}: expected a number")
    return arr


def _check_rows(name: str, values: np.ndarray, ok, expected: str) -> None:
    for i, v in enumerate(values):
        if not ok(v):
            raise ValueError(f"column {name!r}, row {i}: got {float(v)!r}: expected {expected}")


# =============================================================================================
# Damping and Bond number


def _positive_array(label: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f"{label} must be positive and finite, got {value!r}")
    return arr


def damping_ratio_cylinder(nu, a, R, h):
    """Smooth-wall damping ratio of mode 1 in an upright cylinder (§4.1).

    Mikishev-Dorozhkin correlation (as given in NASA SP-106), a logarithmic decrement
    ``delta = 4.98 nu^(1/2) R^(-3/4) a^(-1/4) [...]`` turned into a damping ratio
    (0.79 = 4.98 / 2 pi):

        gamma = 0.79 sqrt(Re1) [1 + (0.318 / sinh(1.84 h/R)) (1 + (1 - h/R) / cosh(1.84 h/R))],
        Re1 = nu / sqrt(a R^3)

    with the shallow-liquid bracket (-> 1 for h/R >~ 2; 2.12 at h/R = 0.25).

    Note: the paper's eq. (3) reads ``gamma = sqrt(0.79) Re1``; that is a transcription error.
    The square root belongs on the viscosity group: boundary-layer (Stokes-layer) dissipation
    scales as nu^(1/2), and the original correlation is written as nu^(1/2) R^(-3/4) g^(-1/4),
    i.e. exactly sqrt(nu / sqrt(g R^3)); in magnitude the mistyped form gives ~8e-7 instead of
    ~7.6e-4 for water in a 1 m diameter tank at 1 g (three orders too small). L is the tank
    radius (the diameter would change the result by 2^(3/4)).

    nu: kinematic viscosity [m2/s]; a: axial specific force [m/s2] (> 0: settled liquid);
    R: tank radius [m]; h: liquid depth [m]. Scalars or numpy arrays.
    """
    nu_ = _positive_array("nu [m2/s]", nu)
    a_ = _positive_array("a [m/s2] (settled liquid needs a > 0)", a)
    r_ = _positive_array("R [m]", R)
    h_ = _positive_array("h [m]", h)
    x = 1.84 * h_ / r_
    bracket = 1.0 + (0.318 / np.sinh(x)) * (1.0 + (1.0 - h_ / r_) / np.cosh(x))
    gamma = 0.79 * np.sqrt(nu_ / np.sqrt(a_ * r_**3)) * bracket
    return float(gamma) if np.ndim(gamma) == 0 else gamma


def damping_ratio_sphere(nu, a, R, h):
    """Smooth-wall damping ratio of mode 1 in a spherical tank (§4.2).

    Mikishev-Dorozhkin data (NASA SP-106) as fitted in SLOSH-ML: with
    ``B = 1e4 nu / (a^(1/2) D^(3/2))``, D = 2R,
    ``delta = 0.131 B^0.359 (R/h)`` for h/R <= 1,
    ``delta = 0.131 B^0.359 [1 + 0.46 (2 - h/R)] / [1.46 (2 - h/R)]`` for h/R >= 1,
    and gamma = delta / 2 pi. Rises strongly towards empty (and towards full).

    nu [m2/s], a [m/s2] > 0, R [m], h [m] with 0 < h < 2R. Scalars or numpy arrays.
    """
    nu_ = _positive_array("nu [m2/s]", nu)
    a_ = _positive_array("a [m/s2] (settled liquid needs a > 0)", a)
    r_ = _positive_array("R [m]", R)
    h_ = _positive_array("h [m]", h)
    if np.any(h_ >= 2.0 * r_):
        raise ValueError(f"h must be below the sphere diameter 2R, got h={h!r}, R={R!r}")
    base = 0.131 * (1e4 * nu_ / (np.sqrt(a_) * (2.0 * r_) ** 1.5)) ** 0.359
    y = h_ / r_
    rest = np.maximum(2.0 - y, 1e-300)
    delta = np.where(y <= 1.0, base / y, base * (1.0 + 0.46 * rest) / (1.46 * rest))
    gamma = delta / (2.0 * np.pi)
    return float(gamma) if np.ndim(gamma) == 0 else gamma


def hinge_damping_coefficient(gamma, m, l, a):  # noqa: E741 (the reference's symbol)
    """Rotary hinge damper C_theta = 2 gamma m l^2 omega, omega = sqrt(a/l) [N m s/rad].

    Gives the pendulum (bob mass m [kg], length l [m]) the modal damping ratio gamma at axial
    specific force a [m/s2] (§4.3, from m l^2 psi'' + C psi' + m a l psi = 0).
    Returns 0 for a <= 0 (no restoring force, no defined damping ratio).
    """
    g = np.asarray(gamma, dtype=float)
    mm = np.asarray(m, dtype=float)
    ll = _positive_array("l [m]", l)
    aa = np.asarray(a, dtype=float)
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(mm)) and np.all(np.isfinite(aa))):
        raise ValueError("gamma, m and a must be finite")
    if np.any(g < 0.0) or np.any(mm < 0.0):
        raise ValueError(f"gamma and m must be >= 0, got gamma={gamma!r}, m={m!r}")
    c = np.where(aa > 0.0, 2.0 * g * mm * ll**2 * np.sqrt(np.maximum(aa, 0.0) / ll), 0.0)
    return float(c) if np.ndim(c) == 0 else c


def bond_number(density, a, R, surface_tension):
    """Bo = rho a R^2 / sigma (§5.2): gravity (axial specific force) over capillarity.

    density [kg/m3], a [m/s2] (any sign; |Bo| matters for adverse acceleration), R [m],
    surface_tension [N/m] > 0.
    """
    rho = _positive_array("density [kg/m3]", density)
    aa = np.asarray(a, dtype=float)
    if not np.all(np.isfinite(aa)):
        raise ValueError(f"a must be finite, got {a!r}")
    r_ = _positive_array("R [m]", R)
    if surface_tension is None:
        raise ValueError("surface_tension is unknown (None) for this fluid")
    sigma = _positive_array("surface_tension [N/m]", surface_tension)
    bo = rho * aa * r_**2 / sigma
    return float(bo) if np.ndim(bo) == 0 else bo
