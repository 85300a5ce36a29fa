"""A packed tank table (generator/ctables.py, templates/c/tables.h) evaluated for numbers or
CasADi expressions: the parameters of sl_table_eval and the damping ratio of
sl_correlation_damping, operation by operation as templates/c/tables.c.

The CasADi function of the plant (generator/emit_casadi_plant.py) evaluates the very tables the
C plant bakes through this module: the spline pieces are piecewise polynomials whose interval
is selected by comparisons (one-hot weights, so the selected coefficients are exact and the
derivative with respect to the mass flows only through the local polynomial); depths from a
volume are the C's safeguarded Newton iterations, run a fixed number of times symbolically
(converged to rounding long before; extra iterations change nothing).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from slosh.generator.plant_laws import FLOAT, Ops

__all__ = ["Table", "correlation_damping", "table_eval"]

SHAPE_NONE, SHAPE_CYLINDER, SHAPE_SPHERE, SHAPE_CAPSULE, SHAPE_SLICES = range(5)
SLICE_LEN, RING_LEN, TD_HEADER, MAX_MODES = 18, 3, 7, 3
M0_FLOOR = 1e-9
# Symbolic Newton: a fixed count (the C stops at a step below 4e-16), beyond what the C takes:
# slices, where the slope vanishes at a full dome, bisect to 2^-52 in 52 halvings; a spherical
# cap takes up to 54 iterations (median 5) over a sphere's fills.
NEWTON_ITERATIONS = 64
CAP_NEWTON_ITERATIONS = 64
PI = math.pi


class Table:
    """The packed arrays of one table, split into their parts."""

    def __init__(self, ti: Sequence[int], td: Sequence[float]):
        self.ti = [int(v) for v in ti]
        td = np.asarray(td, dtype=np.float64)
        self.td = td
        self.n = n = self.ti[0]
        pieces = self.ti[1]
        self.shape = self.ti[2]
        self.has_moment = bool(self.ti[3])
        self.ncol = ncol = 3 * n + 1
        self.lo, self.hi, self.cap = float(td[0]), float(td[1]), float(td[2])
        self.radius, self.length = float(td[3]), float(td[4])
        self.rho, self.nu = float(td[5]), float(td[6])
        pos = TD_HEADER
        self.pieces = []  # (breakpoints, coefficients c[4][n][ncol])
        total = 0
        for k in range(pieces):
            nk = self.ti[4 + k]
            x = td[pos:pos + nk + 1]
            pos += nk + 1
            c = td[pos:pos + 4 * nk * ncol].reshape(4, nk, ncol)
            pos += 4 * nk * ncol
            self.pieces.append((x, c))
            total += nk
        self.moment = None
        if self.has_moment:
            x = td[pos:pos + total + 1]
            pos += total + 1
            self.moment = (x, td[pos:pos + 4 * total].reshape(4, total, 1))
            pos += 4 * total
        ns, nr, nw = self.ti[4 + pieces], self.ti[5 + pieces], self.ti[6 + pieces]
        self.slices = td[pos:pos + ns * SLICE_LEN].reshape(ns, SLICE_LEN)
        pos += ns * SLICE_LEN
        self.amplitude = 0.0
        self.rings = np.zeros((0, RING_LEN))
        if nr > 0:
            self.amplitude = float(td[pos])
            self.rings = td[pos + 1:pos + 1 + nr * RING_LEN].reshape(nr, RING_LEN)
            pos += 1 + nr * RING_LEN
        self.wall = (td[pos:pos + nw], td[pos + nw:pos + 2 * nw])
        pos += 2 * nw
        if pos != td.size:
            raise ValueError(f"packed table of {td.size} doubles: its layout needs {pos}")


# --- selection of an interval ---------------------------------------------------------------
def _interval_weights(xb: np.ndarray, x, ops: Ops):
    """Interval i of x (xb[i] <= x < xb[i+1], clamped to the first and last): an index for
    numbers, one-hot 0/1 weights for expressions."""
    n = xb.size - 1
    if not ops.symbolic:
        lo, hi = 0, n
        while hi - lo > 1:
            mid = lo + (hi - lo) // 2
            if x >= xb[mid]:
                lo = mid
            else:
                hi = mid
        return lo
    above = [x >= float(xb[i]) for i in range(1, n)]  # above[i-1]: x >= xb[i]
    w = []
    for i in range(n):
        lower = 1 if i == 0 else above[i - 1]
        upper = 1 if i == n - 1 else 1 - above[i]
        w.append(lower * upper)
    return w


def _pick(sel, values: np.ndarray):
    """values[i] of the selected interval (values along the first axis)."""
    return _pick_many(sel, np.asarray(values)[:, None])[0]


def _pick_many(sel, values: np.ndarray) -> list:
    """Rows values[i, :] of the selected interval, as a list (one-hot weights: a product
    with exact zeros, so the picked values are exact)."""
    if isinstance(sel, int):
        return [float(v) for v in values[sel]]
    import casadi as ca

    w = ca.vertcat(*sel)
    out = ca.mtimes(ca.DM(np.ascontiguousarray(values.T)), w)
    return [out[k] for k in range(values.shape[1])]


def _ppoly(xb: np.ndarray, c: np.ndarray, x, ops: Ops, derivs: bool) -> tuple[list, list, list]:
    """scipy PPoly value (and first two derivatives) of every column at x, as tables.c."""
    sel = _interval_weights(xb, x, ops)
    s = x - _pick(sel, xb[:-1])
    s2 = s * s
    s3 = s2 * s
    v, d1, d2 = [], [], []
    ncol = c.shape[2]
    picked = _pick_many(sel, np.concatenate([c[k] for k in range(4)], axis=1))
    for j in range(ncol):
        c0, c1, c2, c3 = (picked[k * ncol + j] for k in range(4))
        v.append(((0.0 + c3) + c2 * s + c1 * s2) + c0 * s3)
        if derivs:
            d1.append(((0.0 + c2) + c1 * s * 2.0) + c0 * s2 * 3.0)
            d2.append((0.0 + c1 * 2.0) + c0 * s * 6.0)
    return v, d1, d2


def _select_pieces(tb: Table, mc, ops: Ops):
    """The piece holding mc (a junction belongs to the piece above) as one piecewise
    polynomial: pieces are contiguous, so their intervals concatenate."""
    if len(tb.pieces) == 1:
        return tb.pieces[0]
    xs = [tb.pieces[0][0]]
    cs = [tb.pieces[0][1]]
    for x, c in tb.pieces[1:]:
        if x[0] != xs[-1][-1]:
            raise ValueError("table pieces are not contiguous")
        xs.append(x[1:])
        cs.append(c)
    return np.concatenate(xs), np.concatenate(cs, axis=1)


# --- geometry (heights from the bottom apex) ------------------------------------------------
def _clamp(x, lo, hi, ops: Ops):
    return ops.if_else(x < lo, lo, ops.if_else(x > hi, hi, x))


def _cap_volume(r, d):
    return PI * d * d * (3.0 * r - d) / 3.0


def _newton(f_and_slope, start, lo, hi, scale_tol, ops: Ops, iterations: int = NEWTON_ITERATIONS):
    """The safeguarded Newton loop of tables.c (cap_depth, slices_depth): f_and_slope(t) ->
    (f, slope); bracket [lo, hi]; stop when the step or the bracket is below scale_tol(t)."""
    t = start
    if not ops.symbolic:
        for _ in range(400):
            f, slope = f_and_slope(t)
            if f > 0.0:
                hi = t
            else:
                lo = t
            nxt = t - f / slope if slope > 0.0 else 0.5 * (lo + hi)
            if not (lo < nxt < hi):
                nxt = 0.5 * (lo + hi)
            tol = scale_tol(nxt, hi)
            done = abs(nxt - t) <= tol or hi - lo <= tol
            t = nxt
            if done:
                break
        return t
    done = 0
    for _ in range(iterations):
        f, slope = f_and_slope(t)
        hi_n = ops.if_else(f > 0.0, t, hi)
        lo_n = ops.if_else(f > 0.0, lo, t)
        mid = 0.5 * (lo_n + hi_n)
        nxt = ops.if_else(slope > 0.0, t - f / ops.if_else(slope > 0.0, slope, 1.0), mid)
        nxt = ops.if_else((lo_n < nxt) * (nxt < hi_n), nxt, mid)
        tol = scale_tol(nxt, hi_n)
        now = ops.if_else(done, 1, (ops_abs(nxt - t) <= tol) + (hi_n - lo_n <= tol) > 0)
        t = ops.if_else(done, t, nxt)
        lo = ops.if_else(done, lo, lo_n)
        hi = ops.if_else(done, hi, hi_n)
        done = now
    return t


def ops_abs(x):
    return abs(x)


def _cap_depth(r: float, volume, ops: Ops):
    total = 4.0 / 3.0 * PI * r ** 3
    v = _clamp(volume, 0.0, total, ops)
    start = ops.if_else(v <= 0.5 * total, ops.fmin(ops.sqrt(ops.fmax(v, 0.0) / (PI * r)), r),
                        2.0 * r - ops.fmin(ops.sqrt(ops.fmax(total - v, 0.0) / (PI * r)), r))

    def fs(d):
        return _cap_volume(r, d) - v, PI * d * (2.0 * r - d)

    d = _newton(fs, start, 0.0, 2.0 * r, lambda nxt, hi: 4e-16 * nxt, ops, CAP_NEWTON_ITERATIONS)
    if not ops.symbolic:
        return 0.0 if v <= 0.0 else (2.0 * r if v >= total else d)
    return ops.if_else(v <= 0.0, 0.0, ops.if_else(v >= total, 2.0 * r, d))


def _cap_first_moment(r, d):
    return PI * (2.0 * r * d ** 3 / 3.0 - d ** 4 / 4.0)


def depth(tb: Table, volume, ops: Ops):
    """Liquid depth [m] for a volume (sl_depth; slices: slices_depth)."""
    r, length, shape = tb.radius, tb.length, tb.shape
    if shape == SHAPE_CYLINDER:
        total = PI * r ** 2 * length
        return _clamp(volume, 0.0, total, ops) / (PI * r ** 2)
    if shape == SHAPE_SPHERE:
        total = 4.0 / 3.0 * PI * r ** 3
        return _cap_depth(r, _clamp(volume, 0.0, total, ops), ops)
    if shape == SHAPE_CAPSULE:
        total = 4.0 / 3.0 * PI * r ** 3 + PI * r * r * length
        v = _clamp(volume, 0.0, total, ops)
        v_bottom = 2.0 / 3.0 * PI * r ** 3
        v_top = v_bottom + PI * r * r * length
        return ops.if_else(v <= v_bottom, _cap_depth(r, v, ops),
                           ops.if_else(v <= v_top, r + (v - v_bottom) / (PI * r * r),
                                       (2.0 * r + length)
                                       - _cap_depth(r, _clamp(total - v, 0.0, v_bottom, ops),
                                                    ops)))
    if shape == SHAPE_SLICES:
        return _slices_depth(tb.slices, volume, ops)
    return 0.0


def _first_moment(tb: Table, h, ops: Ops):
    r, length, shape = tb.radius, tb.length, tb.shape
    if shape == SHAPE_CYLINDER:
        hh = ops.fmin(ops.fmax(h, 0.0), length)
        return PI * r ** 2 * hh * hh / 2.0
    if shape == SHAPE_SPHERE:
        return _cap_first_moment(r, ops.fmin(ops.fmax(h, 0.0), 2.0 * r))
    x = ops.fmin(ops.fmax(h, 0.0), 2.0 * r + length)
    s = _cap_first_moment(r, r)
    zt = r + length
    s = s + PI * r * r * (ops.fmin(x, zt) ** 2 - r * r) / 2.0
    d = x - zt
    s_top = s + PI * (zt * (r * r * d - d ** 3 / 3.0) + r * r * d * d / 2.0 - d ** 4 / 4.0)
    return ops.if_else(x <= r, _cap_first_moment(r, x), ops.if_else(x > zt, s_top, s))


def _surface_area(tb: Table, z, ops: Ops):
    r, length, shape = tb.radius, tb.length, tb.shape
    inside_any = None
    if shape == SHAPE_CYLINDER:
        w = ops.if_else((z >= 0.0) * (z <= length), r, 0.0)
    elif shape == SHAPE_SPHERE:
        height = 2.0 * r
        inside_any = (z >= 0.0) * (z <= height)
        w = ops.if_else(inside_any, ops.sqrt(ops.fmax(z * (height - z), 0.0)), 0.0)
    else:
        zt, height = r + length, 2.0 * r + length
        inside_any = (z >= 0.0) * (z <= height)
        w = ops.if_else(z <= r, ops.sqrt(ops.fmax(z * (2.0 * r - z), 0.0)),
                        ops.if_else(z <= zt, r,
                                    ops.sqrt(ops.fmax(r * r - (z - zt) * (z - zt), 0.0))))
        w = ops.if_else(inside_any, w, 0.0)
    return PI * (w * w)


# --- slices (RevolvedTank.packed) -----------------------------------------------------------
def _horner(c: Sequence[float], x):
    r = float(c[-1])
    for k in range(len(c) - 2, -1, -1):
        r = float(c[k]) + r * x
    return r


def _slice_rows(sl: np.ndarray, z, ops: Ops, key_col: int, strict: bool):
    """Selector of the slice holding z: k = the number of leading rows k+1 < ns with
    z > sl[k][1] (slice_at), or with sl[k+1][2] <= z (slices_depth)."""
    ns = sl.shape[0]
    if not ops.symbolic:
        k = 0
        if strict:
            while k + 1 < ns and z > sl[k, 1]:
                k += 1
        else:
            while k + 1 < ns and sl[k + 1, 2] <= z:
                k += 1
        return k
    # the loops advance while the condition holds; rows are ordered, so the conditions are
    # monotone and k = sum of them
    conds = [(z > float(sl[k, 1])) if strict else (float(sl[k + 1, 2]) <= z)
             for k in range(ns - 1)]
    w = []
    for k in range(ns):
        lower = 1 if k == 0 else conds[k - 1]
        upper = 1 if k == ns - 1 else 1 - conds[k]
        w.append(lower * upper)
    return w


def _row_horner(sel, sl: np.ndarray, cols: slice, x):
    """horner(row + cols) of the selected row."""
    coeffs = _pick_many(sel, sl[:, cols])
    r = coeffs[-1]
    for k in range(len(coeffs) - 2, -1, -1):
        r = coeffs[k] + r * x
    return r


def _slices_area(sl: np.ndarray, h, ops: Ops):
    height = float(sl[-1, 1])
    sel = _slice_rows(sl, h, ops, 1, True)
    a = _row_horner(sel, sl, slice(3, 7), h - _pick(sel, sl[:, 0]))
    return ops.if_else((h >= 0.0) * (h <= height), a, 0.0)


def _slices_first_moment(sl: np.ndarray, h, ops: Ops):
    h = ops.fmin(ops.fmax(h, 0.0), float(sl[-1, 1]))
    total = 0.0
    for k in range(sl.shape[0]):
        row = sl[k]
        term = _horner(row[12:18], ops.fmin(h, float(row[1])) - float(row[0]))
        # the C loop stops at the first row with h <= z0 (rows ascend: every later one too)
        total = total + ops.if_else(h <= float(row[0]), 0.0, term)
    return total


def _slices_depth(sl: np.ndarray, v, ops: Ops):
    last = sl[-1]
    v = ops.fmin(ops.fmax(v, 0.0), float(last[2]) + _horner(last[7:12], last[1] - last[0]))
    sel = _slice_rows(sl, v, ops, 2, False)
    z0, z1, v0 = (_pick(sel, sl[:, j]) for j in (0, 1, 2))
    target = v - v0

    def fs(t):
        return (_row_horner(sel, sl, slice(7, 12), t) - target,
                _row_horner(sel, sl, slice(3, 7), t))

    width = z1 - z0
    t = _newton(fs, 0.5 * (0.0 + width), 0.0, width,
                lambda nxt, hi: 4e-16 * ops.fmax(hi, 1.0), ops)
    return z0 + t


# --- the parameter table ---------------------------------------------------------------------
def table_eval(tb: Table, m, ops: Ops = FLOAT) -> tuple[list, list, list]:
    """Values, first and second mass derivatives of the 3 + 3N parameters (m0, h0, I0, then
    m_i, l_i, h_i per mode) at liquid mass m [kg] (sl_table_eval)."""
    n = tb.n
    lo, hi, cap = tb.lo, tb.hi, tb.cap
    if cap > 0.0:
        m = ops.fmin(m, cap) if ops.symbolic else (cap if m > cap else m)
    inside = (lo <= m) * (m <= hi) if ops.symbolic else (lo <= m <= hi)
    mc = ops.fmin(ops.fmax(m, lo), hi)
    xb, c = _select_pieces(tb, mc, ops)
    s, s1, s2 = _ppoly(xb, c, mc, ops, True)
    s1 = [ops.if_else(inside, v, 0.0) for v in s1]
    s2 = [ops.if_else(inside, v, 0.0) for v in s2]
    phi, phi1, phi2 = s[:n], s1[:n], s2[:n]
    lam, lam1, lam2 = s[n:2 * n], s1[n:2 * n], s2[n:2 * n]
    bob, bob1, bob2 = s[2 * n:3 * n], s1[2 * n:3 * n], s2[2 * n:3 * n]
    iota, iota1, iota2 = s[3 * n], s1[3 * n], s2[3 * n]
    ln, ln1, ln2, mi, mi1, mi2 = [], [], [], [], [], []
    for i in range(n):
        li = 1.0 / lam[i]
        sq = li * li
        ln.append(li)
        ln1.append(-lam1[i] * sq)
        ln2.append((2.0 * lam1[i] * lam1[i] / lam[i] - lam2[i]) * sq)
        mi.append(phi[i] * m)
        mi1.append(phi[i] + m * phi1[i])
        mi2.append(2.0 * phi1[i] + m * phi2[i])
    i0, i01, i02 = iota * m, iota + m * iota1, 2.0 * iota1 + m * iota2
    neg = i0 < 0.0  # spline undershoot where I0 ~ 0
    i0, i01, i02 = (ops.if_else(neg, 0.0, q) for q in (i0, i01, i02))

    sm, sm1, sm2 = 0.0, 0.0, 0.0
    for i in range(n):
        sm, sm1, sm2 = sm + mi[i], sm1 + mi1[i], sm2 + mi2[i]
    m0, m01, m02 = m - sm, 1.0 - sm1, -sm2
    low = m0 < M0_FLOOR * m
    m0 = ops.if_else(low, M0_FLOOR * m, m0)
    m01, m02 = ops.if_else(low, 0.0, m01), ops.if_else(low, 0.0, m02)

    if not tb.has_moment:
        safe_m = ops.fmax(m, 0.0) if ops.symbolic else m
        h = depth(tb, safe_m / tb.rho, ops)
        if tb.shape == SHAPE_SLICES:
            area = ops.fmax(_slices_area(tb.slices, h, ops), 1e-12 * PI * tb.radius ** 2)
            big_s = tb.rho * _slices_first_moment(tb.slices, h, ops)
        else:
            area = ops.fmax(_surface_area(tb, h, ops), 1e-12 * PI * tb.radius ** 2)
            big_s = tb.rho * _first_moment(tb, h, ops)
        big_s1, big_s2 = h, 1.0 / (tb.rho * area)
    else:
        mx, mcoef = tb.moment
        a_in = _ppoly(mx, mcoef, ops.fmin(ops.fmax(m, lo), hi), ops, True)
        h_liq = a_in[0][0] / mc
        big_s = ops.if_else(inside, a_in[0][0], m * h_liq)
        big_s1 = ops.if_else(inside, a_in[1][0], h_liq)
        big_s2 = ops.if_else(inside, a_in[2][0], 0.0)
    q, q1, q2 = 0.0, 0.0, 0.0
    for i in range(n):
        q = q + mi[i] * bob[i]
        q1 = q1 + (mi1[i] * bob[i] + mi[i] * bob1[i])
        q2 = q2 + ((mi2[i] * bob[i] + 2.0 * mi1[i] * bob1[i]) + mi[i] * bob2[i])
    p, p1, p2 = big_s - q, big_s1 - q1, big_s2 - q2
    if not ops.symbolic and m0 == 0.0:  # m == 0: the empty tank below
        m0 = 1.0
    h0 = p / m0
    h01 = (p1 - h0 * m01) / m0
    h02 = (p2 - 2.0 * h01 * m01 - h0 * m02) / m0

    v = [m0, h0, i0]
    d1 = [m01, h01, i01]
    d2 = [m02, h02, i02]
    for i in range(n):
        v += [mi[i], ln[i], bob[i] + ln[i]]
        d1 += [mi1[i], ln1[i], bob1[i] + ln1[i]]
        d2 += [mi2[i], ln2[i], bob2[i] + ln2[i]]
    # an empty tank: no liquid besides the vanishing pendula, h0 from the pendula's balance
    sum_pb, sum_p = 0.0, 0.0
    for i in range(n):
        sum_pb, sum_p = sum_pb + phi[i] * bob[i], sum_p + phi[i]
    empty = (-sum_pb) / (1.0 - sum_p)
    zero = m == 0.0
    if not ops.symbolic:
        if zero:
            return [0.0, empty, 0.0] + v[3:], [0.0] * len(v), [0.0] * len(v)
        return v, d1, d2
    v = [ops.if_else(zero, 0.0, v[0]), ops.if_else(zero, empty, v[1]),
         ops.if_else(zero, 0.0, v[2])] + v[3:]
    d1 = [ops.if_else(zero, 0.0, q) for q in d1]
    d2 = [ops.if_else(zero, 0.0, q) for q in d2]
    return v, d1, d2


# --- smooth-wall and ring damping -------------------------------------------------------------
def _damping_sphere(nu, a, r, h, ops: Ops):
    base = 0.131 * (1e4 * nu / (ops.sqrt(a) * (2.0 * r) ** 1.5)) ** 0.359
    y = h / r
    rest = ops.fmax(2.0 - y, 1e-300)
    delta = ops.if_else(y <= 1.0, base / y, base * (1.0 + 0.46 * rest) / (1.46 * rest))
    return delta / (2.0 * PI)


def _damping_cylinder(nu, a, r, h, ops: Ops):
    if ops.symbolic:
        import casadi as ca

        sinh, cosh = ca.sinh, ca.cosh
    else:
        sinh, cosh = math.sinh, math.cosh
    x = 1.84 * h / r
    bracket = 1.0 + (0.318 / sinh(x)) * (1.0 + (1.0 - h / r) / cosh(x))
    return 0.79 * ops.sqrt(nu / ops.sqrt(a * r ** 3)) * bracket


def _wall_coefficient(xs: np.ndarray, ys: np.ndarray, h, ops: Ops):
    nw = xs.size
    first, last = float(ys[0] / xs[0]), float(ys[-1] / xs[-1])
    sel = _interval_weights(xs, h, ops)  # xs[lo] <= h < xs[lo+1] inside the table
    x0, y0 = _pick(sel, xs[:-1]), _pick(sel, ys[:-1])
    x1, y1 = _pick(sel, xs[1:]), _pick(sel, ys[1:])
    mid = (y0 + (y1 - y0) * (h - x0) / (x1 - x0)) / h
    del nw
    return ops.if_else(h <= float(xs[0]), first, ops.if_else(h >= float(xs[-1]), last, mid))


def _damping_rings(tb: Table, h, ops: Ops):
    total = 0.0
    for ring in tb.rings:
        d = h - float(ring[0])
        r = float(ring[2])
        alpha = 1.0 - (1.0 - float(ring[1]) / r) ** 2.0
        term = 2.83 * _exp(-4.6 * d / r, ops) * alpha ** 1.5 * math.sqrt(tb.amplitude)
        total = total + ops.if_else(d < 0.0, 0.0, term)
    return total


def _exp(x, ops: Ops):
    if not ops.symbolic:
        return math.exp(x)
    import casadi as ca

    return ca.exp(x)


def correlation_damping(tb: Table, a, mass, ops: Ops = FLOAT):
    """Damping ratio from the geometry at settling acceleration a [m/s2] and liquid mass [kg]
    (sl_correlation_damping): 0 without geometry, viscosity, acceleration or liquid."""
    if tb.shape == SHAPE_NONE or not tb.nu > 0.0:
        return 0.0
    r, nu = tb.radius, tb.nu
    valid = (a > 0.0) * (mass > 0.0) if ops.symbolic else (a > 0.0 and mass > 0.0)
    if not ops.symbolic and not valid:
        return 0.0
    a_s = ops.fmax(a, 1e-300) if ops.symbolic else a
    m = ops.fmin(ops.fmax(mass, 0.0) if ops.symbolic else mass, tb.hi)
    h = depth(tb, m / tb.rho, ops)
    if ops.symbolic:  # a positive depth on the branch not taken keeps the graph finite
        h = ops.if_else(valid, h, 0.5 * tb.radius)
    if tb.shape == SHAPE_SPHERE:
        gamma = _damping_sphere(nu, a_s, r, h, ops)
    elif tb.shape == SHAPE_CYLINDER:
        gamma = _damping_cylinder(nu, a_s, r, h, ops)
    elif tb.wall[0].size > 0:
        gamma = math.sqrt(nu) * a_s ** -0.25 * _wall_coefficient(tb.wall[0], tb.wall[1], h, ops)
    else:
        gamma = 0.0
    if tb.rings.shape[0] > 0:
        gamma = gamma + _damping_rings(tb, h, ops)
    return ops.if_else(valid, gamma, 0.0) if ops.symbolic else gamma
