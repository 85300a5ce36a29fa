"""Per-body Kane kernels: the equations are derived once per kind of body, not per vehicle.

Kane's equations are sums over bodies of (partial velocity) . (active force - inertia force).
The hub's generalized speeds (v_SN_S, omega_SN_S) are shared by all bodies and every pendulum
owns its two angle rates, so each body adds to the hub block of the mass matrix and the hub
forcing, and a pendulum also fills its own coupling block, 2x2 block and forcing. The kinds:

- `pend_kin`: bob kinematics in tank axes, from sympy.physics.vector (position, partial
  velocities wrt the angle rates, velocity and acceleration relative to the tank without the
  angle accelerations);
- `pend`, `rigid`: Kane terms of a point mass (the bob) and of a rigid body rotating with F_S
  whose CoM moves relative to F_S (dry body, nonsloshing liquid), all in F_S components, with
  position, rates and mass properties as kernel inputs;
- `pend_out`, `rigid_out`: per-body sums for the outputs (mass, first moment, momenta, energy);
- `hub`, `out_hub`, `out_tank`: attitude kinematics and gravity; outputs from the sums.

Each kernel is small straight-line code (sympy cse) over named inputs. The emitters evaluate
it once per body from tables (generator/assemble.py, templates/c/model.c.j2), so derivation
time and code size do not grow with the vehicle and evaluation cost grows linearly.
generator/kane.py (one KanesMethod for the whole vehicle) is the reference; tests compare them.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp
import sympy.physics.mechanics as me
from sympy.physics.vector import partial_velocity

from slosh.generator.kernel_data import MOMENTS, TRI
from slosh.generator.lower import Kernel

# Input names of every kernel, in order (the C template and assemble.py fill them by position).
PEND_KIN_IN = ("th_y", "th_z", "dth_y", "dth_z", "l", "h", "dl", "ddl", "dh", "ddh")
# outputs: r, e1, e2, rd, ra (3 each, tank axes): bob relative to the tank origin, partial
# velocities wrt the two angle rates, velocity and acceleration relative to the tank; then the
# rod direction n = x_B (3) and the Gram diagonal g11 = |e1|^2, g22 = |e2|^2 (e1 . e2 = 0)
HUB_ACC = ("vx", "vy", "vz", "wx", "wy", "wz", "gx", "gy", "gz")
PEND_IN = (*HUB_ACC, "m", "tau_y", "tau_z", "rx", "ry", "rz", "e1x", "e1y", "e1z",
           "e2x", "e2y", "e2z", "rdx", "rdy", "rdz", "rax", "ray", "raz", "nx", "ny", "nz",
           "g11", "g22")
# outputs: hub block lower triangle (21, row-major, i >= j), coupling 6x2 (12, row-major),
# pendulum 2x2 (4), hub forcing (6), pendulum forcing (2)
RIGID_IN = (*HUB_ACC, "m", "cx", "cy", "cz", "cdx", "cdy", "cdz", "cax", "cay", "caz",
            "Jxx", "Jyy", "Jzz", "Jxy", "Jxz", "Jyz")
# outputs: hub block lower triangle (21), hub forcing (6)
# rigid_sum (same inputs): the body's MOMENTS (34): m, m c (3), m c c^T (6, SYM6 order),
# J (6), m c' (3), m c'' (3), m c' c^T (9, row-major), m c x c'' (3)
SYM6 = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
RIGID_TOT_IN = (*HUB_ACC, "M", "sx", "sy", "sz", "Pxx", "Pyy", "Pzz", "Pxy", "Pxz", "Pyz",
                "Jxx", "Jyy", "Jzz", "Jxy", "Jxz", "Jyz", "sdx", "sdy", "sdz",
                "sddx", "sddy", "sddz", *(f"N{i}{j}" for i in range(3) for j in range(3)),
                "Tx", "Ty", "Tz")
# rigid_tot outputs: hub block lower triangle (21), hub forcing (6) of all rigid bodies
# pend_red (same inputs as pend; the proof of mode_red, not emitted): the pendulum with its own
# accelerations eliminated:
# hub block lower triangle (21), hub right-hand side (6), back substitution K (12, 2x6 row-major)
# and k0 (2) such that (ddth_y, ddth_z) = k0 - K (dv, dw), and det G and G_22 of the Gram matrix
# G of e1, e2 (the joint-singularity check)
# pend_out / rigid_out take the same inputs; outputs (11 sums): mass, m r (3), linear momentum (3),
# kinetic energy, angular momentum about the F_S origin (3), all F_S components
HUB_IN = ("q0", "q1", "q2", "q3", "vx", "vy", "vz", "wx", "wy", "wz", "gNx", "gNy", "gNz")
# outputs: r_dot_N (3), q_dot (4), g_S (3), C_NS (9, row-major)
OUT_HUB_IN = ("sm", "smrx", "smry", "smrz", "spx", "spy", "spz", "ske", "shx", "shy", "shz",
              "rNx", "rNy", "rNz", "vx", "vy", "vz", "wx", "wy", "wz", "gNx", "gNy", "gNz",
              "gx", "gy", "gz", *(f"C{i}{j}" for i in range(3) for j in range(3)),
              "dvx", "dvy", "dvz", "dwx", "dwy", "dwz")
# outputs: m_total, com_S (3), KE, PE, p_N (3), H_N (3), f_S (3), domega_S (3)
MODE_RED_IN = ("cy", "sy", "cz", "sz", "dth_y", "dth_z", "m", "l", "h", "dl", "ddl", "dh",
               "ddh", "tau_y", "tau_z", "wx", "wy", "wz", "ax", "ay", "az", "ox", "oy", "oz")
# mode_red (xdot, one pendulum from its state): pend_kin and pend_red fused, in the axes B of
# the mode's chart, from cos/sin of theta_y, theta_z; w = omega_SN_S, a = g_S - w x v
# - w x (w x r_T) at the tank origin and o = r_T (tank origin from the F_S origin), all in B.
# Outputs: a = (n, rho x n) (6), the hub right-hand side (q, rho x q) (6), then for the back
# substitution rho (3), e1/g11 (3), e2/g22 (3), k0 (2): (ddth_y, ddth_z) = k0 - (e_i/g_ii) .
# (dv + dw x rho); then l^4 cos^2(theta_z), l^2 (the singularity check of pend_red: det G, G_22)
OUT_TANK_IN = ("fx", "fy", "fz", "dwx", "dwy", "dwz", "wx", "wy", "wz",
               "rTx", "rTy", "rTz", "xTx", "xTy", "xTz")
# output: a_axial (specific force along the tank axis at the tank origin)



def _syms(names) -> list[sp.Symbol]:
    return [sp.Symbol(n, real=True) for n in names]


def _kernel(name: str, inputs: list[sp.Symbol], results) -> Kernel:
    repl, reduced = sp.cse(list(results), symbols=sp.numbered_symbols(f"{name}_c"),
                           order="canonical")
    return Kernel(name, list(repl), list(reduced), inputs=list(inputs))


def _hub_partials(r: sp.Matrix) -> list[sp.Matrix]:
    """Partial velocities of a point at r (F_S comps) wrt v_SN_S and omega_SN_S components."""
    e = sp.eye(3)
    return [e[:, k] for k in range(3)] + [e[:, k].cross(r) for k in range(3)]


def _point_force(v, w, g, m, r, rd, ra) -> sp.Matrix:
    """Gravity minus the inertia force of a point mass at r moving relative to F_S with rd, ra
    (ra without generalized accelerations): m (g - w x v - w x (w x r) - 2 w x rd - ra)."""
    return m * (g - w.cross(v) - w.cross(w.cross(r)) - 2 * w.cross(rd) - ra)


def _sums(v, w, m, r, rd, J=None) -> list[sp.Expr]:
    v_abs = v + w.cross(r) + rd
    ke = m * v_abs.dot(v_abs) / 2
    h = m * r.cross(v_abs)
    if J is not None:
        ke += (w.T * J * w)[0] / 2
        h += J * w
    return [m, *(m * r), *(m * v_abs), ke, *h]


def _pendulum_kinematics() -> Kernel:
    t = me.dynamicsymbols._t
    T = me.ReferenceFrame("T")
    th_y, th_z, lf, hf = me.dynamicsymbols("th_y th_z l h")
    x_B = (sp.cos(th_z) * sp.cos(th_y) * T.x + sp.sin(th_z) * T.y
           - sp.cos(th_z) * sp.sin(th_y) * T.z)
    r = hf * T.x - lf * x_B  # bob relative to the tank origin (docs/conventions.md)
    rd = r.dt(T)
    rdd = rd.dt(T)
    s = _syms(PEND_KIN_IN)
    # the angle accelerations are unknowns: rdd without them is the known remainder
    plain = {
        th_y.diff(t, 2): 0, th_z.diff(t, 2): 0, lf.diff(t, 2): s[7], hf.diff(t, 2): s[9],
        th_y.diff(t): s[2], th_z.diff(t): s[3], lf.diff(t): s[6], hf.diff(t): s[8],
        th_y: s[0], th_z: s[1], lf: s[4], hf: s[5],
    }
    e1, e2 = partial_velocity([rd], [th_y.diff(t), th_z.diff(t)], T)[0]

    def comps(vec: me.Vector) -> list[sp.Expr]:
        return [sp.sympify(c).xreplace(plain) for c in vec.to_matrix(T)]

    # The joint's partial velocities are orthogonal, with |e1| = l cos(theta_z), |e2| = l and
    # e1 x e2 = l^2 cos(theta_z) x_B: proved here once, used by the closed-form elimination.
    g11, g22 = (lf * sp.cos(th_z))**2, lf**2
    for claim in (e1 & e2, (e1 & e1) - g11, (e2 & e2) - g22,
                  *((e1 ^ e2) - lf**2 * sp.cos(th_z) * x_B).to_matrix(T)):
        if sp.trigsimp(sp.expand(claim)) != 0:
            raise AssertionError(f"pendulum kinematics: {claim} != 0")
    extra = comps(x_B) + [sp.sympify(g).xreplace(plain) for g in (g11, g22)]
    return _kernel("pk", s, comps(r) + comps(e1) + comps(e2) + comps(rd) + comps(rdd) + extra)


def _pendulum() -> tuple[Kernel, Kernel]:
    s = _syms(PEND_IN)
    v, w, g = sp.Matrix(s[0:3]), sp.Matrix(s[3:6]), sp.Matrix(s[6:9])
    m, tau_y, tau_z = s[9:12]
    r, e1, e2 = sp.Matrix(s[12:15]), sp.Matrix(s[15:18]), sp.Matrix(s[18:21])
    rd, ra = sp.Matrix(s[21:24]), sp.Matrix(s[24:27])
    pv = _hub_partials(r) + [e1, e2]
    F = _point_force(v, w, g, m, r, rd, ra)
    M_hh = [m * pv[i].dot(pv[j]) for i, j in TRI]
    M_hp = [m * pv[i].dot(pv[6 + k]) for i in range(6) for k in range(2)]
    M_pp = [m * pv[6 + i].dot(pv[6 + k]) for i in range(2) for k in range(2)]
    f = [pv[i].dot(F) for i in range(8)]
    f[6] += tau_y  # a hinge torque pair's generalized forces are the torques themselves
    f[7] += tau_z
    pend = _kernel("pc", s, M_hh + M_hp + M_pp + f)
    return pend, _kernel("po", s, _sums(v, w, m, r, rd))


def _pendulum_reduced() -> Kernel:
    """Block elimination of one pendulum, in closed form.

    With J = [I, -[r x]] (bob velocity = J (v, omega) + E (dth_y, dth_z)), E = [e1 e2] and
    G = E^T E, the pendulum's rows are B = m J^T E, D = m G, f_p = E^T F + tau, and its hub
    terms m J^T J, J^T F (F: gravity minus the known inertia force). Eliminating its two
    accelerations leaves m J^T (I - E G^-1 E^T) J = m a a^T with a = J^T n = (n, r x n), n the
    unit rod direction (I - E G^-1 E^T projects on it, as e1, e2 are orthogonal to the rod),
    and the right-hand side J^T (n n^T F - E G^-1 tau). G = diag(g11, g22) (e1 . e2 = 0, proved
    in _pendulum_kinematics). Back substitution: G^-1 (E^T (F/m - J (dv, dw)) + tau/m), split
    into k0 - K (dv, dw) so that after the hub solve each pendulum costs 24 flops
    (generator/assemble.py and the C template run that loop). A rank-one update instead of a
    6x2 Schur product: the cheapest exact form."""
    s = _syms(PEND_IN)
    v, w, g = sp.Matrix(s[0:3]), sp.Matrix(s[3:6]), sp.Matrix(s[6:9])
    m, tau = s[9], sp.Matrix(s[10:12])
    r, e1, e2 = sp.Matrix(s[12:15]), sp.Matrix(s[15:18]), sp.Matrix(s[18:21])
    rd, ra, n = sp.Matrix(s[21:24]), sp.Matrix(s[24:27]), sp.Matrix(s[27:30])
    g11, g22 = s[30], s[31]
    F = _point_force(v, w, g, m, r, rd, ra)
    ig = [1 / g11, 1 / g22]  # G^-1 (G is diagonal)
    a = sp.Matrix([*n, *r.cross(n)])
    ma = m * a
    tri = [ma[i] * a[j] for i, j in TRI]
    Gt = [ig[0] * tau[0], ig[1] * tau[1]]
    q = n * n.dot(F) - (e1 * Gt[0] + e2 * Gt[1])
    rhs = [*q, *r.cross(q)]
    K = [ig[0] * c for c in (*e1, *r.cross(e1))] + [ig[1] * c for c in (*e2, *r.cross(e2))]
    k0 = [(ig[0] * e1.dot(F) + Gt[0]) / m, (ig[1] * e2.dot(F) + Gt[1]) / m]
    return _kernel("pr", s, tri + rhs + K + k0 + [g11 * g22, g22])  # det G, G_22: the check


def _mode_reduced() -> Kernel:
    """One pendulum eliminated in closed form (the algebra of `_pendulum_reduced`) straight from
    its angles' cosines and sines, in the axes B of its chart, projected on the rod's triad
    b1 = n = x_B, b2 = (sy, 0, cy), b3 = (sz cy, -cz, -sz sy) (orthonormal, right-handed;
    e1 = l cz b2, e2 = l b3, so G^-1 E^T is b2/(l cz), b3/l). With W = F/m of the bob (gravity
    minus the known inertia force per unit mass), the rod's reaction is m (n . W) n, so the hub
    gets a = (n, rho x n), rho x n = (o + h x_T) x n, and the right-hand side (q, rho x q),
    q = m W_1 b1 - tau_y/(l cz) b2 - tau_z/l b3; the angles' accelerations are
    (W_i - Q_i/m - b_i . (dv + dw x rho))/L_i (L = l cz, l). One division, 1/(m l^2 cz), for
    the four reciprocals. Checked here against `_pendulum_kinematics` and `_pendulum_reduced`
    at fixed points (the tests compare every model with the reference derivation)."""
    s = _syms(MODE_RED_IN)
    cy, sy, cz, sz, dty, dtz, m, l_, h, dl, ddl, dh, ddh, tau_y, tau_z = s[0:15]
    w, a0, o = sp.Matrix(s[15:18]), sp.Matrix(s[18:21]), sp.Matrix(s[21:24])
    inv = sp.Symbol("mr_inv", real=True)
    b = [sp.Matrix([cz * cy, sz, -cz * sy]), sp.Matrix([sy, 0, cy]),
         sp.Matrix([sz * cy, -cz, -sz * sy])]

    def comps(vec: sp.Matrix) -> sp.Matrix:  # B components -> triad components
        return sp.Matrix([bk.dot(vec) for bk in b])

    xh = sp.Matrix([cz * cy, sy, sz * cy])  # x_T (= x_B) in the triad
    r_b = h * xh + sp.Matrix([-l_, 0, 0])
    rd_b = dh * xh + sp.Matrix([-dl, l_ * dty * cz, l_ * dtz])
    ra_b = ddh * xh + sp.Matrix([-ddl + l_ * (dty**2 * cz**2 + dtz**2),
                                 2 * dl * dty * cz - 2 * l_ * dty * dtz * sz,
                                 2 * dl * dtz + l_ * dty**2 * cz * sz])
    w_b, a_b = comps(w), comps(a0)
    W = a_b - (w_b.dot(r_b) * w_b - w.dot(w) * r_b) - 2 * w_b.cross(rd_b) - ra_b
    i_lcz, i_l = m * l_ * inv, m * l_ * cz * inv  # 1/(l cz), 1/l
    i_mlcz, i_ml = l_ * inv, l_ * cz * inv  # 1/(m l cz), 1/(m l)
    Q = [m * W[0], -tau_y * i_lcz, -tau_z * i_l]
    q = b[0] * Q[0] + b[1] * Q[1] + b[2] * Q[2]
    k0 = [(W[1] + tau_y * i_mlcz) * i_lcz, (W[2] + tau_z * i_ml) * i_l]
    pivot = o + sp.Matrix([h, 0, 0])
    rho = pivot - l_ * b[0]
    results = [*b[0], *pivot.cross(b[0]), *q, *rho.cross(q), *rho, *(b[1] * i_lcz),
               *(b[2] * i_l), *k0, l_**4 * cz**2, l_**2]
    _check_mode_reduced(s, inv, results)
    repl, reduced = sp.cse(results, symbols=sp.numbered_symbols("mr_c"), order="canonical")
    return Kernel("mr", [(inv, 1 / (m * l_ * l_ * cz))] + list(repl), list(reduced),
                  inputs=list(s))


def _check_mode_reduced(s: list[sp.Symbol], inv: sp.Symbol, results: list) -> None:
    """mode_red equals pend_kin followed by pend_red (tank at o, axes B) at fixed points."""
    kin, red = _pendulum_kinematics(), _pendulum_reduced()

    def run(k: Kernel, vals: list) -> list:
        env = dict(zip(k.inputs, vals, strict=True))
        for sym, e in k.assignments:
            env[sym] = e.xreplace(env).evalf(30)
        return [e.xreplace(env).evalf(30) for e in k.results]

    for pt in range(3):
        th_y, th_z = sp.Rational(3 + pt, 7), sp.Rational(-2 - pt, 5)
        rest = [sp.Rational(k * 7 % 11 - 5 + pt, 3 + k % 4) for k in range(20)]
        dty, dtz, l_, h, dl, ddl, dh, ddh, tau_y, tau_z = rest[0:10]
        l_, m = abs(l_) + 1, abs(rest[19]) + 1
        v, w, g, o = [0, 0, 0], rest[10:13], rest[13:16], rest[16:19]
        kt = run(kin, [th_y, th_z, dty, dtz, l_, h, dl, ddl, dh, ddh])
        vec = [kt[3 * k:3 * k + 3] for k in range(6)]
        r = [o[i] + vec[0][i] for i in range(3)]
        pr = run(red, v + w + g + [m, tau_y, tau_z] + r + vec[1] + vec[2] + vec[3] + vec[4]
                 + vec[5] + kt[18:20])
        wm, om = sp.Matrix(w), sp.Matrix(o)
        a0 = sp.Matrix(g) - wm.cross(wm.cross(om))  # v = 0
        cyv, syv, czv, szv = (f(a).evalf(30) for f, a in ((sp.cos, th_y), (sp.sin, th_y),
                                                          (sp.cos, th_z), (sp.sin, th_z)))
        env = dict(zip(s, [cyv, syv, czv, szv, dty, dtz, m, l_, h, dl, ddl, dh, ddh,
                           tau_y, tau_z, *w, *a0, *o], strict=True))
        env[inv] = 1 / (m * l_**2 * czv)
        got = [sp.sympify(e).xreplace(env).evalf(30) for e in results]
        aa = got[0:6]
        tri = [m * aa[i] * aa[j] for i, j in TRI]
        K = pr[27:39]
        th_dd = []  # k0 - K (dv, dw) against k0 - e_i . (dv + dw x rho) for unit (dv, dw)
        for k in range(6):
            dv, dw = sp.Matrix([1 if k == i else 0 for i in range(3)]), sp.Matrix(
                [1 if k == 3 + i else 0 for i in range(3)])
            acc = dv + dw.cross(sp.Matrix(got[12:15]))
            th_dd += [got[21] - sp.Matrix(got[15:18]).dot(acc) - (pr[39] - K[k]),
                      got[22] - sp.Matrix(got[18:21]).dot(acc) - (pr[40] - K[6 + k])]
        diffs = ([t - p for t, p in zip(tri, pr[0:21], strict=True)]
                 + [got[6 + k] - pr[21 + k] for k in range(6)] + th_dd
                 + [got[23] - pr[41], got[24] - pr[42]])
        if max(abs(d) for d in diffs) > 1e-20:
            raise AssertionError("mode_red differs from pend_kin + pend_red")


def _rigid() -> tuple[Kernel, Kernel]:
    s = _syms(RIGID_IN)
    (v, w, m, c, cd, J), terms = _rigid_terms(s)
    rigid = _kernel("rc", s, terms)
    return rigid, _kernel("ro", s, _sums(v, w, m, c, cd, J))


def _rigid_terms(s: list[sp.Symbol]) -> tuple[tuple, list]:
    """Kane terms of one rigid body rotating with F_S: hub block lower triangle, forcing."""
    v, w, g = sp.Matrix(s[0:3]), sp.Matrix(s[3:6]), sp.Matrix(s[6:9])
    m = s[9]
    c, cd, ca = sp.Matrix(s[10:13]), sp.Matrix(s[13:16]), sp.Matrix(s[16:19])
    Jxx, Jyy, Jzz, Jxy, Jxz, Jyz = s[19:25]
    J = sp.Matrix([[Jxx, Jxy, Jxz], [Jxy, Jyy, Jyz], [Jxz, Jyz, Jzz]])
    pv = _hub_partials(c)
    F = _point_force(v, w, g, m, c, cd, ca)
    M = sp.Matrix(6, 6, lambda i, j: m * pv[i].dot(pv[j]))
    M[3:6, 3:6] += J  # its partial angular velocities wrt omega are the F_S unit vectors
    f = [pv[i].dot(F) for i in range(6)]
    tq = -w.cross(J * w)  # inertia torque without the angular acceleration term
    for k in range(3):
        f[3 + k] += tq[k]
    return (v, w, m, c, cd, J), [M[i, j] for i, j in TRI] + f


def _moments(m, c, cd, ca, J6) -> list:
    """The sums through which rigid bodies rotating with F_S enter Kane's equations (MOMENTS)."""
    mc, mcd = m * c, m * cd
    return [m, *mc, *(mc[i] * c[j] for i, j in SYM6), *J6, *mcd, *(m * ca),
            *(mcd[i] * c[j] for i in range(3) for j in range(3)), *mc.cross(ca)]


def _rigid_sum_aligned() -> Kernel:
    """rigid_sum of an axis-aligned tank's nonsloshing liquid (C_ST = I): its CoM at
    r_T + h0 x_S moves along x_S and its inertia is diagonal, so a third of the moments vanish
    and are not summed. Inputs: the tank's parameter block (m0, h0, I0_xx, I0_yy, I0_zz, dh0,
    ddh0) and r_T."""
    s = _syms(("m0", "h0", "I0xx", "I0yy", "I0zz", "dh0", "ddh0", "rx", "ry", "rz"))
    m0, h0, ixx, iyy, izz, dh0, ddh0, rx, ry, rz = s
    c = sp.Matrix([rx + h0, ry, rz])
    cd, ca = sp.Matrix([dh0, 0, 0]), sp.Matrix([ddh0, 0, 0])
    zero = sp.S.Zero
    return _kernel("ra", s, [sp.sympify(e) for e in _moments(m0, c, cd, ca,
                                                             [ixx, iyy, izz, zero, zero, zero])])


def _rigid_sum() -> tuple[Kernel, Kernel]:
    """All rigid bodies rotate with F_S, so their Kane terms are linear in a few moments:
    mass M, s = sum m c, P = sum m c c^T, J = sum J_i, sd = sum m c', sdd = sum m c'',
    N = sum m c' c^T, T = sum m c x c''. `rigid_sum` accumulates them body by body and
    `rigid_tot` turns them into the hub block and forcing once (with w x (w x c) summed as
    -w x (P w), c x (w x c') as w tr N - N w). Checked here against `_rigid`'s terms for one
    body, which by linearity proves the sum."""
    s = _syms(RIGID_IN)
    c, cd, ca = sp.Matrix(s[10:13]), sp.Matrix(s[13:16]), sp.Matrix(s[16:19])
    acc = _kernel("rs", s, _moments(s[9], c, cd, ca, s[19:25]))
    assert len(acc.results) == MOMENTS

    t = _syms(RIGID_TOT_IN)
    v, w, g = sp.Matrix(t[0:3]), sp.Matrix(t[3:6]), sp.Matrix(t[6:9])
    M, sv = t[9], sp.Matrix(t[10:13])
    Pxx, Pyy, Pzz, Pxy, Pxz, Pyz = t[13:19]
    P = sp.Matrix([[Pxx, Pxy, Pxz], [Pxy, Pyy, Pyz], [Pxz, Pyz, Pzz]])
    Jxx, Jyy, Jzz, Jxy, Jxz, Jyz = t[19:25]
    J = sp.Matrix([[Jxx, Jxy, Jxz], [Jxy, Jyy, Jyz], [Jxz, Jyz, Jzz]])
    sd, sdd = sp.Matrix(t[25:28]), sp.Matrix(t[28:31])
    N, T = sp.Matrix(3, 3, t[31:40]), sp.Matrix(t[40:43])
    A = sp.zeros(6, 6)
    A[0:3, 0:3] = M * sp.eye(3)
    sx = sp.Matrix([[0, -sv[2], sv[1]], [sv[2], 0, -sv[0]], [-sv[1], sv[0], 0]])  # [s x]
    A[3:6, 0:3] = sx  # m (e_i x c) . e_k
    A[0:3, 3:6] = sx.T
    A[3:6, 3:6] = P.trace() * sp.eye(3) - P + J  # m (|c|^2 I - c c^T) + J
    a0 = g - w.cross(v)
    force = M * a0 - w.cross(w.cross(sv)) - 2 * w.cross(sd) - sdd
    torque = (sv.cross(a0) + w.cross(P * w) - 2 * (w * N.trace() - N * w) - T
              - w.cross(J * w))
    tot = [A[i, j] for i, j in TRI] + [*force, *torque]
    # one body: the moments of _rigid's body give _rigid's terms
    one = dict(zip(t[9:], _moments(s[9], c, cd, ca, s[19:25]), strict=True))
    one.update(zip(t[0:9], s[0:9], strict=True))
    _, terms = _rigid_terms(s)
    for a, b in zip(tot, terms, strict=True):
        if sp.expand(a.xreplace(one) - b) != 0:
            raise AssertionError("rigid-body moments do not reproduce the Kane terms")
    return acc, _kernel("rt", t, tot)


def _hub() -> Kernel:
    s = _syms(HUB_IN)
    q = sp.Matrix(s[0:4])
    q0, q1, q2, q3 = q / sp.sqrt((q.T * q)[0])  # C_NS from the normalised attitude
    C = sp.Matrix([
        [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)],
    ])
    v, w, gN = sp.Matrix(s[4:7]), sp.Matrix(s[7:10]), sp.Matrix(s[10:13])
    qv = q[1:4, 0]
    qdot = [-(qv.T * w)[0] / 2, *((q[0] * w + qv.cross(w)) / 2)]
    return _kernel("hk", s, [*(C * v), *qdot, *(C.T * gN), *C])


def _out_hub() -> Kernel:
    s = _syms(OUT_HUB_IN)
    m, mr, lin, ke, h_O = s[0], sp.Matrix(s[1:4]), sp.Matrix(s[4:7]), s[7], sp.Matrix(s[8:11])
    r_N, v, w = sp.Matrix(s[11:14]), sp.Matrix(s[14:17]), sp.Matrix(s[17:20])
    gN, g = sp.Matrix(s[20:23]), sp.Matrix(s[23:26])
    C = sp.Matrix(3, 3, s[26:35])
    dv, dw = sp.Matrix(s[35:38]), sp.Matrix(s[38:41])
    com = mr / m
    h_c = h_O - com.cross(lin)  # about the system CoM
    pe = -m * gN.dot(r_N) - g.dot(mr)
    f_S = dv + w.cross(v) - g
    return _kernel("oh", s, [m, *com, ke, pe, *(C * lin), *(C * h_c), *f_S, *dw])


def _out_tank() -> Kernel:
    s = _syms(OUT_TANK_IN)
    f_S, dw, w = sp.Matrix(s[0:3]), sp.Matrix(s[3:6]), sp.Matrix(s[6:9])
    rT, xT = sp.Matrix(s[9:12]), sp.Matrix(s[12:15])
    return _kernel("ot", s, [xT.dot(f_S + dw.cross(rT) + w.cross(w.cross(rT)))])


@lru_cache(maxsize=1)
def body_kernels() -> dict[str, Kernel]:
    """All kernels by name (derived once per process; about 0.2 s)."""
    pend, pend_out = _pendulum()
    _rigid_kernel, rigid_out = _rigid()  # its terms are what rigid_sum/rigid_tot reproduce
    rigid_sum, rigid_tot = _rigid_sum()
    return {"hub": _hub(), "pend_kin": _pendulum_kinematics(), "pend": pend,
            "mode_red": _mode_reduced(), "pend_out": pend_out,
            "rigid_sum": rigid_sum, "rigid_sum_aligned": _rigid_sum_aligned(),
            "rigid_tot": rigid_tot,
            "rigid_out": rigid_out, "out_hub": _out_hub(), "out_tank": _out_tank()}
