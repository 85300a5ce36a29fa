"""The case list of the high-order finite-element check (tests/fem_hp.py) of the tank solver:
every shape the vehicle file accepts, with the free surface in the bottom, the straight part and
the closing top, at and above cone-cylinder kinks, above a re-entrant corner, around and over a
bulkhead. Each case gives the project's shape (generator/tank_shapes.py, tank_physics.py) and,
written out independently from the closed-form geometry, the FEM's pieces. R = 1 throughout."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial as P

from slosh.generator import tank_physics as tp
from slosh.generator import tank_shapes as ts
from tests.fem_hp import Piece


@dataclass(frozen=True)
class Case:
    name: str
    tank: object  # a tank_physics / tank_shapes geometry
    pieces: tuple[Piece, ...]
    depth: float
    weak_spot: str  # what makes it hard ("" for a smooth case)


def _dome_low(k: float) -> P:  # ellipsoidal bottom dome of height k, equator at z = k
    return 1.0 - ((P([0.0, 1.0]) - k) / k) ** 2


def _dome_high(z_eq: float, k: float) -> P:  # top dome, equator at z_eq
    return 1.0 - ((P([0.0, 1.0]) - z_eq) / k) ** 2


def _line(z0: float, r0: float, z1: float, r1: float) -> P:  # (linear radius)^2
    slope = (r1 - r0) / (z1 - z0)
    return P([r0 - slope * z0, slope]) ** 2


ONE = P([1.0])


def sphere_pieces() -> tuple[Piece, ...]:
    w2 = P([0.0, 2.0, -1.0])
    return (Piece(0.0, 1.0, w2), Piece(1.0, 2.0, w2))


def capsule_pieces(lc: float) -> tuple[Piece, ...]:
    return (Piece(0.0, 1.0, P([0.0, 2.0, -1.0])), Piece(1.0, 1.0 + lc, ONE),
            Piece(1.0 + lc, 2.0 + lc, _dome_high(1.0 + lc, 1.0)))


def domed_pieces(k: float, length: float) -> tuple[Piece, ...]:
    return (Piece(0.0, k, _dome_low(k)), Piece(k, k + length, ONE),
            Piece(k + length, 2 * k + length, _dome_high(k + length, k)))


def ellipsoid_pieces(c: float) -> tuple[Piece, ...]:
    return (Piece(0.0, c, _dome_low(c)), Piece(c, 2 * c, _dome_high(c, c)))


def cone_pieces(deg: float, length: float, top_deg: float | None = None) -> tuple[Piece, ...]:
    t = math.tan(math.radians(deg))
    zc = 1.0 / t
    out = [Piece(0.0, zc, P([0.0, t]) ** 2), Piece(zc, zc + length, ONE)]
    if top_deg is not None:
        tt = math.tan(math.radians(top_deg))
        out.append(Piece(zc + length, zc + length + 1.0 / tt,
                         _line(zc + length, 1.0, zc + length + 1.0 / tt, 0.0)))
    return tuple(out)


def bulkhead_pieces(k: float, length: float, top: float) -> tuple[Piece, ...]:
    return (Piece(0.0, k, ONE, 1.0 - (P([0.0, 1.0]) / k) ** 2), Piece(k, length, ONE),
            Piece(length, length + top, _dome_high(length, top)))


BOTTLE = ((0.0, 1.0), (2.0, 1.0), (2.5, 0.5), (3.5, 0.5))  # flat bottom, body, 45 deg, neck


def contour_pieces(points) -> tuple[Piece, ...]:
    return tuple(Piece(z0, z1, _line(z0, r0, z1, r1))
                 for (z0, r0), (z1, r1) in zip(points[:-1], points[1:], strict=True))


def _cone(length: float, bottom: float, top: float | None) -> ts.ConeCylinder:
    return ts.ConeCylinder(1.0, length, bottom_half_angle=math.radians(bottom),
                           top_half_angle=None if top is None else math.radians(top))


def _cases() -> list[Case]:
    out: list[Case] = []

    def add(name, tank, pieces, fills_or_depths, spot, by="depth"):
        for x in fills_or_depths:
            h = x if by == "depth" else float(tank.depth(x * tank.volume_total))
            out.append(Case(f"{name} {by[0]}={x:g}", tank, tuple(pieces), h, spot))

    add("sphere", tp.Sphere(1.0), sphere_pieces(), (0.1, 0.5, 0.8), "closing top at 0.8",
        by="fill")
    add("capsule Lc=2", tp.Capsule(1.0, 2.0), capsule_pieces(2.0), (0.6, 2.0, 3.5),
        "surface in the top dome at 3.5")
    add("cylinder L=3", ts.DomedCylinder(1.0, 3.0, 0.0, 0.0), (Piece(0.0, 3.0, ONE),), (1.0,),
        "")
    for k in (0.5, 0.7071):
        add(f"domed k={k} L=2", ts.DomedCylinder(1.0, 2.0, k, k), domed_pieces(k, 2.0),
            (0.5 * k, k + 1.0, 2.0 + k + 0.5 * k), "surface in the top dome")
    add("oblate c=0.6", ts.Ellipsoid(1.0, 0.6), ellipsoid_pieces(0.6), (0.3, 0.8),
        "closing top at 0.8 (67 %)")
    add("prolate c=1.6", ts.Ellipsoid(1.0, 1.6), ellipsoid_pieces(1.6), (1.0, 2.4),
        "closing top at 2.4 (75 %)")
    for deg in (20.0, 30.0, 45.0):
        zc = 1.0 / math.tan(math.radians(deg))
        add(f"cone {deg:g} L=2", _cone(2.0, deg, None),
            cone_pieces(deg, 2.0), (0.6 * zc, zc + 0.05, zc + 1.0),
            "cone-cylinder kink just below / below the surface")
    zt = 1.0 / math.tan(math.radians(30.0)) + 2.0
    add("cone 30/45 L=2", _cone(2.0, 30.0, 45.0),
        cone_pieces(30.0, 2.0, 45.0), (zt + 0.3,), "surface in the top cone (kink below)")
    bottle = ts.ContourTank(tuple(z for z, _ in BOTTLE), tuple(r for _, r in BOTTLE))
    add("bottle", bottle, contour_pieces(BOTTLE), (1.0, 2.3, 3.0),
        "surface in the shoulder / in the neck above the re-entrant corner")
    add("bulkhead k=0.7071 L=3", ts.BulkheadCylinder(1.0, 3.0, 0.7071, 0.7071),
        bulkhead_pieces(0.7071, 3.0, 0.7071), (0.3, 0.69, 0.75, 1.5),
        "ring around the bulkhead; at / over its apex")
    # not tuned on: a 60 deg cone bottom, a spline contour (a vase), a short 2:1 domed tank
    add("cone 60 L=1", _cone(1.0, 60.0, None), cone_pieces(60.0, 1.0),
        (0.4, 1.2), "")
    vase = ((0.0, 0.6), (0.8, 1.0), (1.6, 0.8), (2.2, 0.9))
    spline = ts.ContourTank(tuple(z for z, _ in vase), tuple(r for _, r in vase), "spline")
    add("spline vase", spline, tuple(Piece(s.z0, s.z1, P(_shifted(s.outer, s.z0)))
                                      for s in spline.slices), (0.5, 1.2), "")
    return out


def _shifted(coef, z0: float) -> np.ndarray:
    """Ascending coefficients in t = z - z0 -> in z (the spline's own cubic pieces: the FEM
    takes the project's spline of r^2 as the geometry, an exact cubic per piece)."""
    return (P(list(coef))(P([-z0, 1.0]))).coef


CASES = _cases()
