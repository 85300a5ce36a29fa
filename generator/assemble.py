"""Assembly of the per-body kernels into blocks, state derivative and outputs.

`plan(spec)` is the vehicle's structure as plain, JSON-serialisable data (parameter offsets and
placement of every tank, the tank and parameter offset of every mode); `assemble(...)` sums the
kernels' contributions body by body, solves the arrowhead mass matrix
(generator/structured_solve.py) and forms xdot and the outputs. It is generic over the scalar
type: the CasADi emitter runs it on SX, tests on floats. templates/c/model.c.j2 runs the same
steps in C over the same plan, printed as tables.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from slosh.generator.kernel_data import MOMENTS, TRI
from slosh.generator.layout import build_layout
from slosh.generator.spec import VehicleSpec
from slosh.generator.structured_solve import cholesky_solve

# parameter vector: dry block offsets (docs/conventions.md)
P_DRY_M, P_DRY_R, P_DRY_I, P_DRY_DR, P_DRY_DDR = 0, 1, 4, 10, 13

Call = Callable[[str, list], Sequence]
Select = Callable  # select(k, a, b): a where chart k is 1, b where it is 0 (exactly)


def plan(spec: VehicleSpec) -> dict:
    lay = build_layout(spec)
    ip = {n: i for i, n in enumerate(lay.params)}
    tanks = []
    for tank in spec.tanks:
        tanks.append({
            "p": ip[f"m0_{tank.name}"],  # m0, h0, I0_xx, I0_yy, I0_zz, dh0, ddh0
            "r": [float(v) for v in tank.position],
            "C": [float(tank.dcm_ST[i][j]) for i in range(3) for j in range(3)],  # row-major
            "aligned": bool(tank.axis_aligned),
        })
    modes = [{"tank": ref.tank, "p": ip[f"m_{ref.tag}"]}  # m, l, h, dl, ddl, dh, ddh
             for ref in lay.modes]
    return {"name": spec.name, "nx": len(lay.states), "nu": len(lay.inputs), "np": len(lay.params),
            "ny": len(lay.outputs), "n_modes": lay.n_modes, "tanks": tanks, "modes": modes}


@dataclass
class Blocks:
    A: list[list]  # 6x6 hub block
    B: list[list[list]]  # per mode 6x2
    D: list[list[list]]  # per mode 2x2
    f_h: list
    f_p: list[list]
    kin: list  # r_dot_N (3), q_dot (4)


def _rot(C: Sequence[float], v: Sequence) -> list:
    return [C[3 * i] * v[0] + C[3 * i + 1] * v[1] + C[3 * i + 2] * v[2] for i in range(3)]


def _tank_inertia(C: Sequence[float], d: Sequence) -> list:
    """C diag(d) C^T as (xx, yy, zz, xy, xz, yz)."""
    def e(i, j):
        return C[3 * i] * d[0] * C[3 * j] + C[3 * i + 1] * d[1] * C[3 * j + 1] \
            + C[3 * i + 2] * d[2] * C[3 * j + 2]
    return [e(0, 0), e(1, 1), e(2, 2), e(0, 1), e(0, 2), e(1, 2)]


def _fixed_liquid_inputs(tk: dict, p, head: list, zero) -> list:
    m0, h0, ixx, iyy, izz, dh0, ddh0 = (p[tk["p"] + k] for k in range(7))
    C = tk["C"]
    xT = [C[0], C[3], C[6]]
    c = [tk["r"][k] + h0 * xT[k] for k in range(3)]
    if tk["aligned"]:
        J = [ixx, iyy, izz, zero, zero, zero]
    else:
        J = _tank_inertia(C, (ixx, iyy, izz))
    return head + [m0] + c + [dh0 * a for a in xT] + [ddh0 * a for a in xT] + J


def _dry_inputs(p, head: list) -> list:
    def sl(a, n):
        return [p[a + k] for k in range(n)]
    return head + [p[P_DRY_M]] + sl(P_DRY_R, 3) + sl(P_DRY_DR, 3) + sl(P_DRY_DDR, 3) \
        + sl(P_DRY_I, 6)


def _base_to_tank(vec: list, k, select: Select | None) -> list:
    """A vector of the mode's chart base frame M in tank components. Chart 0: M = T; chart 1:
    M = T rotated by +90 deg about x_T (y_M = z_T, z_M = -y_T), (a, b, c)_M -> (a, -c, b)_T:
    exact, no rounding (docs/conventions.md, "Pendulum charts")."""
    if select is None:
        return [vec[0], -vec[2], vec[1]] if k else vec
    return [vec[0], select(k, -vec[2], vec[1]), select(k, vec[1], vec[2])]


def chart_angles(th_y, th_z, k, select: Select | None, sin, cos, atan2, sqrt) -> list:
    """The output angles of a mode: the chart-0 angles of its rod direction, whatever the chart
    (chart 0: the state itself; chart 1: from x_B = (cz cy, cz sy, sz) in tank axes,
    theta_z = atan2(x_B_y, |(x_B_x, x_B_z)|), theta_y = atan2(-x_B_z, x_B_x))."""
    if select is None and not k:
        return [th_y, th_z]
    cy, sy, cz, sz = cos(th_y), sin(th_y), cos(th_z), sin(th_z)
    nx, ny, nz = cz * cy, cz * sy, sz
    ty0, tz0 = atan2(-nz, nx), atan2(ny, sqrt(nx * nx + nz * nz))
    if select is None:
        return [ty0, tz0]
    return [select(k, ty0, th_y), select(k, tz0, th_z)]


def _mode_inputs(pl: dict, j: int, md: dict, x, u, p, head: list, call: Call, chart=None,
                 select: Select | None = None) -> tuple:
    """Inputs of the pendulum kernels of mode j, and its bob position and relative velocity.
    chart: per mode 0/1 (None: all 0), numbers, or symbols chosen between by `select`."""
    n2 = 2 * pl["n_modes"]
    tk = pl["tanks"][md["tank"]]
    m, l_, h, dl, ddl, dh, ddh = (p[md["p"] + k] for k in range(7))
    kin_T = call("pend_kin", [x[13 + 2 * j], x[14 + 2 * j], x[13 + n2 + 2 * j],
                              x[14 + n2 + 2 * j], l_, h, dl, ddl, dh, ddh])
    vecs = [[kin_T[3 * k + i] for i in range(3)] for k in range(6)]  # r, e1, e2, rd, ra, n
    if chart is not None:
        vecs = [_base_to_tank(vec, chart[j], select) for vec in vecs]
    if not tk["aligned"]:
        vecs = [_rot(tk["C"], vec) for vec in vecs]
    r = [tk["r"][k] + vecs[0][k] for k in range(3)]
    inp = head + [m, u[9 + 2 * j], u[10 + 2 * j]] + r + vecs[1] + vecs[2] + vecs[3] + vecs[4] \
        + vecs[5] + [kin_T[18], kin_T[19]]
    return inp, r, vecs[3]


def _hub(x, u, call: Call) -> tuple[list, ...]:
    v, w = [x[7 + k] for k in range(3)], [x[10 + k] for k in range(3)]
    gN = [u[6 + k] for k in range(3)]
    hub = call("hub", [x[3], x[4], x[5], x[6]] + v + w + gN)
    return v, w, gN, list(hub[0:7]), list(hub[7:10]), list(hub[10:19])


def _rigid_bodies(pl: dict, p, head: list, call: Call, zero) -> list:
    """Hub block lower triangle (21) and forcing (6) of all rigid bodies (dry body and every
    tank's nonsloshing liquid): their moments summed body by body, then turned into Kane terms
    once (generator/bodies.py `rigid_sum`, `rigid_tot`)."""
    mom = [zero] * MOMENTS
    inputs = [_dry_inputs(p, head)] + [_fixed_liquid_inputs(tk, p, head, zero)
                                       for tk in pl["tanks"]]
    for inp in inputs:
        vals = call("rigid_sum", inp)
        for k in range(MOMENTS):
            mom[k] = mom[k] + vals[k]
    return list(call("rigid_tot", head + mom))


def _add(acc: list, vals, off: int = 0) -> None:
    """acc[k] += vals[off + k], in place (kernel outputs summed body by body)."""
    for k in range(len(acc)):
        acc[k] = acc[k] + vals[off + k]


def blocks(pl: dict, x, u, p, call: Call, zero=0.0, chart=None,
           select: Select | None = None) -> Blocks:
    """Mass-matrix blocks, forcing and kinematics, summed body by body."""
    v, w, _gN, kin, g, _C = _hub(x, u, call)
    head = v + w + g
    tri = [zero] * 21
    f_h = [u[k] for k in range(6)]  # external force at the F_S origin, torque about it

    rc = _rigid_bodies(pl, p, head, call, zero)
    _add(tri, rc)
    _add(f_h, rc, 21)
    B, D, f_p = [], [], []
    for j, md in enumerate(pl["modes"]):
        inp, _r, _rd = _mode_inputs(pl, j, md, x, u, p, head, call, chart, select)
        pc = call("pend", inp)
        _add(tri, pc)
        B.append([[pc[21 + 2 * i], pc[22 + 2 * i]] for i in range(6)])
        D.append([[pc[33], pc[34]], [pc[35], pc[36]]])
        _add(f_h, pc, 37)
        f_p.append([pc[43], pc[44]])
    A = [[zero] * 6 for _ in range(6)]
    for k, (i, jj) in enumerate(TRI):
        A[i][jj] = A[jj][i] = tri[k]
    return Blocks(A, B, D, f_h, f_p, kin)


def _rot_t(C: Sequence[float], v: Sequence) -> list:
    return [C[k] * v[0] + C[3 + k] * v[1] + C[6 + k] * v[2] for k in range(3)]


def _tank_to_base(vec: list, k, select: Select | None) -> list:
    """The inverse of `_base_to_tank`: (a, b, c)_T -> (a, c, -b)_M in chart 1 (exact)."""
    if select is None:
        return [vec[0], vec[2], -vec[1]] if k else vec
    return [vec[0], select(k, vec[2], vec[1]), select(k, -vec[1], vec[2])]


def _cross(a: Sequence, b: Sequence) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def xdot(pl: dict, x, u, p, call: Call, sqrt: Callable, zero=0.0, chart=None,
         select: Select | None = None, trig: tuple[Callable, Callable] | None = None
         ) -> tuple[list, list]:
    """(xdot, generalized accelerations), the steps of the C template's speeds_dot_hub: every
    pendulum eliminated in closed form by its `mode_red` kernel in its chart's base axes
    (generator/bodies.py; the hub vectors rotated into and out of F_S), the 6x6 hub system
    solved by Cholesky, then the angle accelerations k0 - (e_i/g_ii) . (dv + dw x rho).
    trig = (cos, sin) of the scalar type (default: math's)."""
    import math

    cos, sin = trig if trig is not None else (math.cos, math.sin)
    v, w, _gN, kin, g, _C = _hub(x, u, call)
    head = v + w + g
    tri = [zero] * 21
    rhs = [u[k] for k in range(6)]

    rc = _rigid_bodies(pl, p, head, call, zero)
    _add(tri, rc)
    _add(rhs, rc, 21)
    wv = _cross(w, v)

    def to_base(tk: dict, vec: list, k) -> list:  # F_S -> the chart's base axes
        return _tank_to_base(vec if tk["aligned"] else _rot_t(tk["C"], vec), k, select)

    def from_base(tk: dict, vec: list, k) -> list:
        vec = vec if chart is None else _base_to_tank(vec, k, select)
        return vec if tk["aligned"] else _rot(tk["C"], vec)

    keep = []
    n2 = 2 * pl["n_modes"]
    for j, md in enumerate(pl["modes"]):
        tk = pl["tanks"][md["tank"]]
        k = 0 if chart is None else chart[j]
        rt = tk["r"]
        ww = _cross(w, _cross(w, rt))
        a_t = [g[i] - wv[i] - ww[i] for i in range(3)]  # at the tank origin, per unit mass
        hb = to_base(tk, w, k) + to_base(tk, a_t, k) + to_base(tk, list(rt), k)
        th_y, th_z = x[13 + 2 * j], x[14 + 2 * j]
        out = call("mode_red", [cos(th_y), sin(th_y), cos(th_z), sin(th_z),
                                x[13 + n2 + 2 * j], x[14 + n2 + 2 * j]]
                   + [p[md["p"] + i] for i in range(7)] + [u[9 + 2 * j], u[10 + 2 * j]] + hb)
        m = p[md["p"]]
        aa = from_base(tk, list(out[0:3]), k) + from_base(tk, list(out[3:6]), k)
        ff = from_base(tk, list(out[6:9]), k) + from_base(tk, list(out[9:12]), k)
        for t, (i, jj) in enumerate(TRI):
            tri[t] = tri[t] + m * aa[i] * aa[jj]
        _add(rhs, ff)
        keep.append((tk, k, [out[12 + i] for i in range(11)]))
    A = [[zero] * 6 for _ in range(6)]
    for t, (i, jj) in enumerate(TRI):
        A[i][jj] = A[jj][i] = tri[t]
    acc_h = cholesky_solve(A, rhs, sqrt)
    acc_p = []
    for tk, k, kp in keep:  # (ddth_y, ddth_z) = k0 - (e_i/g_ii) . (dv + dw x rho), as in the C
        dv, dw = to_base(tk, list(acc_h[0:3]), k), to_base(tk, list(acc_h[3:6]), k)
        rw = _cross(dw, kp[0:3])
        b = [dv[i] + rw[i] for i in range(3)]
        for i in range(2):
            e = kp[3 + 3 * i:6 + 3 * i]
            acc_p.append(kp[9 + i] - (e[0] * b[0] + e[1] * b[1] + e[2] * b[2]))
    udot = list(acc_h) + acc_p
    return kin + list(acc_h) + [x[13 + n2 + k] for k in range(n2)] + acc_p, udot


def outputs(pl: dict, x, u, p, udot: Sequence, call: Call, zero=0.0, chart=None,
            select: Select | None = None, trig: tuple | None = None) -> list:
    """Outputs in layout order (docs/conventions.md), given the generalized accelerations.
    With a chart, trig = (sin, cos, atan2, sqrt) give the output angles (`chart_angles`)."""
    v, w, gN, _kin, g, C = _hub(x, u, call)
    head = v + w + g
    sums = [zero] * 11
    _add(sums, call("rigid_out", _dry_inputs(p, head)))
    for tk in pl["tanks"]:
        _add(sums, call("rigid_out", _fixed_liquid_inputs(tk, p, head, zero)))
    bobs = []
    for j, md in enumerate(pl["modes"]):
        inp, r, rd = _mode_inputs(pl, j, md, x, u, p, head, call, chart, select)
        _add(sums, call("pend_out", inp))
        angles = [x[13 + 2 * j], x[14 + 2 * j]]
        if chart is not None:
            angles = chart_angles(*angles, chart[j], select, *trig)
        bobs.append(angles + r + rd)
    y = list(call("out_hub", sums + [x[0], x[1], x[2]] + v + w + gN + g + C
                  + [udot[k] for k in range(6)]))
    f_S, dw = y[12:15], y[15:18]
    for tk in pl["tanks"]:
        xT = [tk["C"][0], tk["C"][3], tk["C"][6]]
        y += list(call("out_tank", f_S + dw + w + tk["r"] + xT))
    for bob in bobs:
        y += bob
    return y
