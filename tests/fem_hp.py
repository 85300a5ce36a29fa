"""A converged independent reference for the lateral sloshing modes of any liquid of revolution:
high-order (Q_p, p = 4..10) axisymmetric finite elements on a geometrically graded mesh with the
exact geometry. Shares no code with generator/ (numpy/scipy only); tests/fem_axisym.py is the
older P1 check.

Lateral modes Phi = F(r, z) cos(theta), lambda = omega^2 / a; weak form (F = 0 on the axis)

    int (F_r G_r + F_z G_z + F G / r^2) r dr dz = lambda int_F F G r dr.

Geometry: pieces z0 <= z <= z1 on which the squared outer and inner wall radii are polynomials in
z (numpy.polynomial.Polynomial in absolute z), cut at the free surface z = h. Each piece is the
image of the unit square (s, u): z = z0 + (z1 - z0) phi(u), r = w_in(z) + s (w_out(z) - w_in(z)),
with phi(u) = u^2 when the liquid closes to a point at z0 (an apex, where w ~ sqrt(z - z0): then
r is smooth in u), phi(u) = 1 - (1 - u)^2 when the inner wall closes at z1 (a bulkhead apex),
phi(u) = u otherwise. The map is exact (no geometric error) and analytic on every piece; the
elements are tensor Lagrange elements on Gauss-Lobatto nodes in (s, u), graded geometrically
towards every piece end (contour kinks, domes' junctions, apexes, the contact line) and towards
the walls, the classical hp-FEM remedy for corner singularities (exponential convergence).
Coincident nodes (a collapsed edge at an apex or a cusp) are merged; nodes on the axis carry
F = 0. The eigenproblem M x = (1/lambda) K x is solved by Lanczos with K^-1 from a sparse LU.

Outputs per mode: lambda_n, m_n / rho = pi lambda (int r^2 f dr)^2 / int r f^2 dr (f = F on the
surface), and the hinge h_n = l_n + b_n with the bob height from Green's theorem,
b_n = int (z Phi_x - x Phi_z) dV / int Phi_x dV, i.e. with the theta integrals done,
int (z (F_r + F/r) - r F_z) r dA / int (F_r + F/r) r dA (docs/tanks.md §3.4): the line of
action of the wall pressure, from volume integrals (more accurate than a boundary trace).

`reference_modes` solves at two resolutions (order p and p + 2 with one more grading layer) and
returns the finer values with the difference as the error estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.polynomial import Polynomial
from numpy.polynomial import legendre as leg


@dataclass(frozen=True)
class Piece:
    """z0 <= z <= z1 with squared wall radii w_out^2, w_in^2 (Polynomials in z; w_in None: no
    inner wall, the liquid reaches the axis)."""

    z0: float
    z1: float
    w2_out: Polynomial
    w2_in: Polynomial | None = None


@dataclass(frozen=True)
class Modes:
    lam: np.ndarray  # [1/length]
    mass: np.ndarray  # m_n / rho [length^3]
    hinge: np.ndarray  # [length], heights as the pieces'
    volume: float  # liquid volume [length^3] (a check of the mesh)


N_EXTRA = 4


def _gll(p: int) -> np.ndarray:
    """Gauss-Lobatto-Legendre nodes on [-1, 1]."""
    inner = leg.legroots(leg.legder([0] * p + [1]))
    return np.concatenate([[-1.0], np.sort(inner), [1.0]])


def _lagrange(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and derivatives (len(x), len(nodes)) of the Lagrange basis on `nodes`."""
    n = nodes.size
    vals = np.ones((x.size, n))
    ders = np.zeros((x.size, n))
    for j in range(n):
        others = np.delete(nodes, j)
        denom = np.prod(nodes[j] - others)
        diff = x[:, None] - others[None, :]
        vals[:, j] = np.prod(diff, axis=1) / denom
        for m in range(n - 1):
            ders[:, j] += np.prod(np.delete(diff, m, axis=1), axis=1) / denom
    return vals, ders


def _graded(layers: int, ratio: float, n_mid: int, low: bool, high: bool) -> np.ndarray:
    """Element boundaries on [0, 1]: geometric layers (ratio) towards the graded ends, n_mid
    uniform elements between."""
    mid = np.linspace(0.25 if low else 0.0, 0.75 if high else 1.0, n_mid + 1)
    pts = list(mid)
    if low:
        pts = [0.0] + [0.25 * ratio**k for k in range(layers, 0, -1)] + pts
    if high:
        pts = pts + [1.0 - 0.25 * ratio**k for k in range(1, layers + 1)] + [1.0]
    return np.array(pts)


def _graded2(low: int, high: int, ratio: float, n_mid: int) -> np.ndarray:
    """As _graded, with `low` layers towards 0 and `high` towards 1."""
    mid = np.linspace(0.25 if low else 0.0, 0.75, n_mid + 1)
    return np.array([*([0.0] if low else []), *(0.25 * ratio**k for k in range(low, 0, -1)), *mid,
                     *(1.0 - 0.25 * ratio**k for k in range(1, high + 1)), 1.0])


def _closes_low(pc: Piece, scale: float) -> bool:
    """The liquid closes to a point (an apex on the axis) at the bottom of the piece."""
    w_in0 = 0.0 if pc.w2_in is None else max(pc.w2_in(pc.z0), 0.0)
    return pc.w2_in is None and pc.w2_out(pc.z0) - w_in0 <= 1e-14 * scale**2


def _cusp_low(pc: Piece, scale: float) -> bool:
    """The inner and outer walls meet at the bottom of the piece (a bulkhead's equator)."""
    return pc.w2_in is not None and pc.w2_out(pc.z0) - pc.w2_in(pc.z0) <= 1e-14 * scale**2


def _sqrt_and_slope(w2: Polynomial | None, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if w2 is None:
        return np.zeros_like(z), np.zeros_like(z)
    v = np.clip(w2(z), 0.0, None)
    w = np.sqrt(v)
    with np.errstate(divide="ignore", invalid="ignore"):
        dw = np.where(w > 0.0, 0.5 * w2.deriv()(z) / w, 0.0)
    return w, dw


def solve(pieces: list[Piece], h: float, p: int, layers: int, n_modes: int = 3,
          ratio: float = 0.35) -> Modes:
    """Lowest n_modes lateral modes of the liquid below z = h at order p with `layers`
    geometric layers at every graded end (lengths in the pieces' unit)."""
    cut = [pc for pc in pieces if pc.z0 < h]
    cut = [Piece(pc.z0, min(pc.z1, h), pc.w2_out, pc.w2_in) for pc in cut]
    scale = max(float(np.sqrt(max(pc.w2_out(pc.z1), pc.w2_out(pc.z0), 0.0))) for pc in cut)
    has_inner = any(pc.w2_in is not None for pc in cut)
    s_cuts = _graded(layers, ratio, 2, low=has_inner, high=True)
    gll = _gll(p)
    xg, wg = leg.leggauss(p + N_EXTRA)
    nv, nd = _lagrange(gll, xg)
    n_s = (s_cuts.size - 1) * p + 1
    s_nodes = np.concatenate([
        a + (b - a) * 0.5 * (gll[(1 if i else 0):] + 1.0)
        for i, (a, b) in enumerate(zip(s_cuts[:-1], s_cuts[1:], strict=True))])

    def mapping(pc: Piece, s: np.ndarray, u: np.ndarray):
        """r, z and the Jacobian entries r_s, r_u, z_u at parameter points."""
        dz = pc.z1 - pc.z0
        closes_inner_high = pc.w2_in is not None and abs(pc.w2_in(pc.z1)) <= 1e-14 * scale**2
        if _closes_low(pc, scale):
            phi, dphi = u * u, 2.0 * u
        elif closes_inner_high:
            phi, dphi = 1.0 - (1.0 - u) ** 2, 2.0 * (1.0 - u)
        else:
            phi, dphi = u, np.ones_like(u)
        z = pc.z0 + dz * phi
        z_u = dz * dphi
        wo, dwo = _sqrt_and_slope(pc.w2_out, z)
        wi, dwi = _sqrt_and_slope(pc.w2_in, z)
        r = wi + s * (wo - wi)
        r_s = wo - wi
        r_u = (dwi + s * (dwo - dwi)) * z_u
        return r, z, r_s, r_u, z_u

    # structured node grid: rows (u) stacked over the pieces, shared interface rows
    rows_r, rows_z, elems = [], [], []  # elems: (piece, s-interval, u-interval, row offset)
    row0 = 0
    for k, pc in enumerate(cut):
        lengthish = (pc.z1 - pc.z0) / scale
        # an apex piece (z ~ u^2) is graded twice as fast in z already
        low_layers = (layers + 1) // 2 if _closes_low(pc, scale) else layers
        if _cusp_low(pc, scale):  # the walls meet tangentially: no corner to resolve, and
            low_layers = 0  # elements there would be slivers of width ~ z^2
        u_cuts = _graded2(low_layers, layers, ratio, max(2, int(np.ceil(2 * lengthish))))
        u_nodes = np.concatenate([
            a + (b - a) * 0.5 * (gll[(1 if (i or k) else 0):] + 1.0)
            for i, (a, b) in enumerate(zip(u_cuts[:-1], u_cuts[1:], strict=True))])
        if k:  # first row shared with the piece below
            u_nodes = np.concatenate([[0.0], u_nodes])
        ss, uu = np.meshgrid(s_nodes, u_nodes)
        r, z, *_ = mapping(pc, ss, uu)
        start = 1 if k else 0
        rows_r.append(r[start:])
        rows_z.append(z[start:])
        for iu, (ua, ub) in enumerate(zip(u_cuts[:-1], u_cuts[1:], strict=True)):
            for is_, (sa, sb) in enumerate(zip(s_cuts[:-1], s_cuts[1:], strict=True)):
                elems.append((k, sa, sb, ua, ub, row0 + iu * p, is_ * p))
        row0 += (u_cuts.size - 1) * p
    grid_r = np.concatenate(rows_r)
    grid_z = np.concatenate(rows_z)
    n_rows = grid_r.shape[0]
    assert n_rows == row0 + 1
    pts = np.column_stack([grid_r.ravel(), grid_z.ravel()])
    key = np.round(pts / scale * 1e11).astype(np.int64)
    _, first, index = np.unique(key, axis=0, return_index=True, return_inverse=True)
    index = index.reshape(n_rows, n_s)
    n_dof = first.size
    on_axis = np.abs(pts[first, 0]) <= 1e-12 * scale

    # element matrices, vectorised over elements
    n_loc = (p + 1) ** 2
    q_s = np.tile(xg, xg.size)  # quadrature point (xi, eta), xi fastest
    q_u = np.repeat(xg, xg.size)
    q_w = np.repeat(wg, xg.size) * np.tile(wg, xg.size)
    # local node (a, b) -> a + (p + 1) b, a along s
    val = np.einsum("qa,qb->qba", nv[np.tile(np.arange(xg.size), xg.size)],
                    nv[np.repeat(np.arange(xg.size), xg.size)]).reshape(q_w.size, n_loc)
    d_xi = np.einsum("qa,qb->qba", nd[np.tile(np.arange(xg.size), xg.size)],
                     nv[np.repeat(np.arange(xg.size), xg.size)]).reshape(q_w.size, n_loc)
    d_eta = np.einsum("qa,qb->qba", nv[np.tile(np.arange(xg.size), xg.size)],
                      nd[np.repeat(np.arange(xg.size), xg.size)]).reshape(q_w.size, n_loc)
    n_el = len(elems)
    geo = np.empty((n_el, 6, q_w.size))  # r, z, F_r factor pieces...
    dofs = np.empty((n_el, n_loc), dtype=np.int64)
    lb = np.arange(p + 1)
    for e, (k, sa, sb, ua, ub, r0, c0) in enumerate(elems):
        s = sa + (sb - sa) * 0.5 * (q_s + 1.0)
        u = ua + (ub - ua) * 0.5 * (q_u + 1.0)
        r, z, r_s, r_u, z_u = mapping(cut[k], s, u)
        geo[e] = (r, z, r_s * 0.5 * (sb - sa), r_u * 0.5 * (ub - ua), z_u * 0.5 * (ub - ua),
                  q_w * np.abs(r_s * z_u) * 0.25 * (sb - sa) * (ub - ua))
        dofs[e] = index[r0 + lb[None, :], c0 + lb[:, None]].T.ravel()
    r, z, j_s, j_u, j_zu, dw = geo.transpose(1, 0, 2)
    # F_r = F_xi / j_s, F_z = (F_eta - F_r j_u) / j_zu
    f_r = d_xi[None] / j_s[:, :, None]
    f_z = (d_eta[None] - f_r * j_u[:, :, None]) / j_zu[:, :, None]
    f_o = val[None] / r[:, :, None]
    wt = dw * r
    k_loc = sum(np.matmul(np.swapaxes(g * wt[:, :, None], 1, 2), g) for g in (f_r, f_z, f_o))
    rows = np.repeat(dofs, n_loc, axis=1).ravel()
    cols = np.tile(dofs, (1, n_loc)).ravel()
    stiff = sp.csr_matrix((k_loc.ravel(), (rows, cols)), shape=(n_dof, n_dof))
    volume = 2.0 * np.pi * float(np.sum(dw * r))

    # free-surface mass: top row, 1-D Lagrange along s
    top = cut[-1]
    surf = index[-1]
    wo_h = float(np.sqrt(max(top.w2_out(h), 0.0)))
    wi_h = 0.0 if top.w2_in is None else float(np.sqrt(max(top.w2_in(h), 0.0)))
    mass_rows, mass_cols, mass_vals = [], [], []
    c_vec = np.zeros(n_dof)  # int r^2 f dr as a linear functional
    for is_, (sa, sb) in enumerate(zip(s_cuts[:-1], s_cuts[1:], strict=True)):
        s = sa + (sb - sa) * 0.5 * (xg + 1.0)
        rr = wi_h + s * (wo_h - wi_h)
        wq = wg * 0.5 * (sb - sa) * (wo_h - wi_h)
        loc = surf[is_ * p + lb]
        m_loc = np.einsum("q,qi,qj->ij", wq * rr, nv, nv)
        mass_rows.append(np.repeat(loc, p + 1))
        mass_cols.append(np.tile(loc, p + 1))
        mass_vals.append(m_loc.ravel())
        np.add.at(c_vec, loc, (wq * rr * rr) @ nv)
    mass = sp.csr_matrix((np.concatenate(mass_vals),
                          (np.concatenate(mass_rows), np.concatenate(mass_cols))),
                         shape=(n_dof, n_dof))

    # M x = mu K x for the largest mu = 1/lambda (Lanczos with K^-1 by sparse LU): no
    # Schur complement, whose K_SS - K_SI K_II^-1 K_IS cancels ~1/(lambda h_min) digits
    free = np.flatnonzero(~on_axis)
    k_ff = stiff[free][:, free].tocsc()
    m_ff = mass[free][:, free].tocsc()
    lu = spla.splu(k_ff, permc_spec="MMD_AT_PLUS_A")
    k_inv = spla.LinearOperator(k_ff.shape, matvec=lu.solve, dtype=float)
    start = np.ones(free.size)
    mu, vec = spla.eigsh(m_ff, k=n_modes, M=k_ff, Minv=k_inv, which="LA", tol=1e-15,
                         v0=start, ncv=max(4 * n_modes, 20))
    order = np.argsort(-mu)
    lam = 1.0 / mu[order]
    full = np.zeros((n_dof, n_modes))
    full[free] = vec[:, order]
    # modal masses: pi lambda c^2 / (f' M f); hinge = 1/lambda + bob (volume identity)
    c = c_vec @ full
    norm = np.einsum("in,in->n", full, mass @ full)
    m_n = np.pi * lam * c * c / norm
    coef = full[dofs]  # (elements, local, modes)
    fv = np.einsum("eqi,ein->eqn", np.broadcast_to(val, (n_el, *val.shape)), coef)
    fr = np.einsum("eqi,ein->eqn", f_r, coef)
    fz = np.einsum("eqi,ein->eqn", f_z, coef)
    phix = fr + fv / r[:, :, None]
    num = np.einsum("eq,eqn->n", wt, z[:, :, None] * phix - r[:, :, None] * fz)
    den = np.einsum("eq,eqn->n", wt, phix)
    hinge = 1.0 / lam + num / den
    return Modes(lam=lam, mass=m_n, hinge=hinge, volume=volume)


@dataclass(frozen=True)
class Reference:
    modes: Modes  # the finer solution
    error: Modes  # |fine - coarse| per quantity (lam, mass, hinge), relative to the fine
    coarse: Modes


def _truncated(pieces: list[Piece], zc: float) -> list[Piece]:
    first = pieces[0]
    return [Piece(first.z0 + zc, first.z1, first.w2_out, first.w2_in), *pieces[1:]]


def _levels(pieces, h, p, layers, n_modes):
    return solve(pieces, h, p, layers, n_modes), solve(pieces, h, p + 2, layers + 1, n_modes)


def reference_modes(pieces: list[Piece], h: float, p: int = 6, layers: int = 4,
                    n_modes: int = 3) -> Reference:
    """Modes at (p, layers) and (p + 2, layers + 1); returns the finer and the relative
    differences (the error estimate of the coarser, an upper bound for the finer).

    Grading ratio 0.35: stronger grading (0.15-0.2, 6-8 layers) makes elements so thin that the
    assembled stiffness loses digits (1e-7 .. 1e-4 noise, worst in thin sheared rings). A cusp
    at the bottom (a bulkhead's equator, where the walls meet tangentially and the liquid is a
    sliver of width ~ z^2) is cut off at zc = 0.01 and 0.02 R and extrapolated to zc = 0 with the
    sliver's volume law zc^3; the extrapolation step is added to the error estimate."""
    cusp = _cusp_low(pieces[0], max(float(np.sqrt(max(pc.w2_out(pc.z0), pc.w2_out(pc.z1))))
                                    for pc in pieces))
    if not cusp:
        coarse, fine = _levels(pieces, h, p, layers, n_modes)
        extra = None
    else:
        c1, f1 = _levels(_truncated(pieces, 0.01), h, p, layers, n_modes)
        c2, f2 = _levels(_truncated(pieces, 0.02), h, p, layers, n_modes)

        def extrapolate(a: Modes, b: Modes) -> Modes:
            return Modes(*((8.0 * x - y) / 7.0 for x, y in
                           ((a.lam, b.lam), (a.mass, b.mass), (a.hinge, b.hinge))),
                         volume=(8.0 * a.volume - b.volume) / 7.0)
        coarse, fine = extrapolate(c1, c2), extrapolate(f1, f2)
        extra = Modes(lam=np.abs(f1.lam - fine.lam), mass=np.abs(f1.mass - fine.mass),
                      hinge=np.abs(f1.hinge - fine.hinge), volume=0.0)

    def rel(a, b, scale, add=0.0):
        return (np.abs(a - b) + add) / np.abs(scale)

    def add(name):
        return 0.0 if extra is None else 0.5 * getattr(extra, name)

    err = Modes(lam=rel(fine.lam, coarse.lam, fine.lam, add("lam")),
                mass=rel(fine.mass, coarse.mass, fine.mass, add("mass")),
                hinge=rel(fine.hinge, coarse.hinge, fine.hinge, add("hinge")),
                volume=abs(fine.volume - coarse.volume) / fine.volume)
    return Reference(modes=fine, error=err, coarse=coarse)
