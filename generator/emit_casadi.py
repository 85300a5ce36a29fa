"""Emit CasADi functions from the lowered kernels.

sympy expressions become SX by a memoised walk (shared subtrees stay shared); the mass matrix
is solved inside the graph by slosh.generator.structured_solve (numeric block elimination), so the
functions are exact and differentiable (CasADi AD gives the linearisations).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca

from slosh.generator.kernel_data import CompiledKernel
from slosh.generator.structured_solve import solve_arrowhead

if TYPE_CHECKING:  # sympy only where expressions are translated: cached kernels need none
    import sympy as sp

    from slosh.generator.kane import SymbolicModel
    from slosh.generator.lower import Kernel


@lru_cache(maxsize=1)
def _sympy_table():
    import sympy as sp

    funcs = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
             sp.Abs: ca.fabs, sp.asin: ca.asin, sp.acos: ca.acos, sp.atan: ca.atan}
    return funcs, sp.Rational(1, 2), sp.atan2


def to_sx(expr: sp.Expr, env: dict, cache: dict):
    """sympy -> SX; `env` maps symbols to SX, `cache` memoises sub-expressions."""
    if expr in cache:
        return cache[expr]
    funcs, half, atan2 = _sympy_table()
    if expr.is_Symbol:
        out = env[expr]
    elif expr.is_Number:
        out = ca.SX(float(expr))
    elif expr.is_Add:
        out = None
        for a in expr.args:
            v = to_sx(a, env, cache)
            out = v if out is None else out + v
    elif expr.is_Mul:
        out = None
        for a in expr.args:
            v = to_sx(a, env, cache)
            out = v if out is None else out * v
    elif expr.is_Pow:
        base = to_sx(expr.base, env, cache)
        e = expr.exp
        if e == half:
            out = ca.sqrt(base)
        elif e == -half:
            out = 1 / ca.sqrt(base)
        elif e.is_Integer:
            n = int(e)
            out = ca.constpow(base, n) if n >= 0 else 1 / ca.constpow(base, -n)
        else:
            out = base ** to_sx(e, env, cache)
    elif expr.func in funcs:
        out = funcs[expr.func](to_sx(expr.args[0], env, cache))
    elif expr.func == atan2:
        out = ca.atan2(to_sx(expr.args[0], env, cache), to_sx(expr.args[1], env, cache))
    else:
        raise NotImplementedError(f"no CasADi translation for {expr.func}")
    cache[expr] = out
    return out


def eval_kernel(kernel: Kernel, env: dict) -> list:
    env = dict(env)
    cache: dict = {}
    for s, e in kernel.assignments:
        env[s] = to_sx(e, env, cache)
    return [to_sx(e, env, cache) for e in kernel.results]


def build_functions(
    model: SymbolicModel | dict, kernels: dict[str, Kernel] | dict[str, CompiledKernel]
) -> dict[str, ca.Function]:
    """The five CasADi functions, from the reference derivation (a SymbolicModel and its lowered
    kernels) or from a structured plan (generator/assemble.py) and the per-body kernels."""
    if isinstance(model, dict):
        return build_structured(model, model["name"], kernels)
    name = model.spec.name
    lay = model.layout
    nx, nu, npar = len(lay.states), len(lay.inputs), len(lay.params)
    n_m = lay.n_modes
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    p = ca.SX.sym("p", npar)
    chart = ca.SX.sym("chart", n_m)
    env = {}
    for vec, syms in ((x, model.x), (u, model.u), (p, model.p), (chart, model.chart)):
        for i, s in enumerate(syms):
            env[s] = vec[i]
    for s, val in model.consts:
        env[s] = ca.SX(val)
    xdot, y, M, f = _reference_graphs(model, kernels, env, x, n_m)
    zero = ca.SX.zeros(n_m)  # the plain functions: chart 0 everywhere
    plain = [ca.substitute(e, chart, zero) for e in (xdot, y, M, f)]
    out = _functions(name, x, u, p, *plain)
    out.update(_chart_functions(name, x, u, p, chart, xdot, y))
    return out


def _reference_graphs(model: SymbolicModel, kernels: dict, env: dict, x, n_m: int) -> tuple:
    """xdot, outputs, mass matrix, forcing of the reference derivation (SX, chart symbolic)."""
    res = eval_kernel(kernels["blocks"], env)
    it = iter(res)

    def take(n):
        return [next(it) for _ in range(n)]

    A = _rows(take(36), 6, 6)
    B = [_rows(take(12), 6, 2) for _ in range(n_m)]
    D = [_rows(take(4), 2, 2) for _ in range(n_m)]
    f_h = take(6)
    f_p = [take(2) for _ in range(n_m)]
    kin = take(7)

    acc_h, acc_p = solve_arrowhead(A, B, D, f_h, f_p, ca.sqrt)
    udot = list(acc_h) + [v for b in acc_p for v in b]
    # xdot = [r_dot, q_dot, v_dot, w_dot, theta_dot, theta_ddot]
    xdot = ca.vertcat(*kin, *acc_h, *[x[13 + 2 * n_m + j] for j in range(2 * n_m)],
                      *[v for b in acc_p for v in b])

    env_o = dict(env)
    for s, v in zip(model.udot, udot, strict=True):
        env_o[s] = v
    y = ca.vertcat(*eval_kernel(kernels["outputs"], env_o))

    M = _dense(A, B, D, n_m)
    f = ca.vertcat(*f_h, *[v for b in f_p for v in b])
    return xdot, y, M, f


def _dense(A, B, D, n_m: int):
    """The dense mass matrix from its arrowhead blocks (for the mass_matrix function)."""
    n_speed = 6 + 2 * n_m
    M = ca.SX.zeros(n_speed, n_speed)
    for i in range(6):
        for j in range(6):
            M[i, j] = A[i][j]
    for m in range(n_m):
        c = 6 + 2 * m
        for i in range(6):
            for k in range(2):
                M[i, c + k] = B[m][i][k]
                M[c + k, i] = B[m][i][k]
        for i in range(2):
            for k in range(2):
                M[c + i, c + k] = D[m][i][k]
    return M


def _functions(name: str, x, u, p, xdot, y, M, f) -> dict[str, ca.Function]:
    nx, nu, npar = x.numel(), u.numel(), p.numel()
    fx = ca.Function(f"{name}_xdot", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])
    fy = ca.Function(f"{name}_outputs", [x, u, p], [y], ["x", "u", "p"], ["y"])
    fM = ca.Function(f"{name}_mass_matrix", [x, p], [M], ["x", "p"], ["M"])
    ff = ca.Function(f"{name}_forcing", [x, u, p], [f], ["x", "u", "p"], ["f"])

    # One fixed RK4 step with u and p held (zero-order hold), as Simulink's ODE4. Built on MX
    # calls of the xdot function so the saved file does not hold four inlined copies.
    X, U, P, h = ca.MX.sym("x", nx), ca.MX.sym("u", nu), ca.MX.sym("p", npar), ca.MX.sym("h")
    k1 = fx(X, U, P)
    k2 = fx(X + h / 2 * k1, U, P)
    k3 = fx(X + h / 2 * k2, U, P)
    k4 = fx(X + h * k3, U, P)
    x_next = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    frk = ca.Function(f"{name}_rk4_step", [X, U, P, h], [x_next], ["x", "u", "p", "h"], ["x_next"])
    return {"xdot": fx, "outputs": fy, "mass_matrix": fM, "forcing": ff, "rk4_step": frk}


def _rows(flat: list, n: int, m: int) -> list[list]:
    return [flat[i * m : (i + 1) * m] for i in range(n)]


def write_functions(funcs: dict[str, ca.Function], out_dir: Path, name: str) -> list[Path]:
    paths = []
    for key, fn in funcs.items():
        path = out_dir / f"{name}_{key}.casadi"
        fn.save(str(path))
        paths.append(path)
    return paths


def kernel_function(kernel: Kernel) -> ca.Function:
    """A per-body kernel (generator/bodies.py) as an SX function of its input vector."""
    inp = ca.SX.sym(kernel.name, len(kernel.inputs))
    env = {s: inp[i] for i, s in enumerate(kernel.inputs)}
    return ca.Function(kernel.name, [inp], [ca.vertcat(*eval_kernel(kernel, env))])


def build_structured(pl: dict, name: str,
                     kernels: dict[str, CompiledKernel]) -> dict[str, ca.Function]:
    """The same five functions from the per-body kernels, assembled by generator/assemble.py."""
    from slosh.generator import assemble

    fns = {k: kern.function for k, kern in kernels.items()}

    def call(key: str, args: list) -> list:
        out = fns[key](ca.vertcat(*[ca.SX(a) if isinstance(a, float) else a for a in args]))
        return [out[i] for i in range(out.numel())]

    nx, nu, npar, n_m = pl["nx"], pl["nu"], pl["np"], pl["n_modes"]
    x, u, p = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", npar)
    xs, us, ps = ([v[i] for i in range(v.numel())] for v in (x, u, p))
    zero = ca.SX(0)
    xd, udot = assemble.xdot(pl, xs, us, ps, call, ca.sqrt, zero, trig=(ca.cos, ca.sin))
    y = assemble.outputs(pl, xs, us, ps, udot, call, zero)
    b = assemble.blocks(pl, xs, [zero] * nu, ps, call, zero)  # M does not depend on u
    M = _dense(b.A, b.B, b.D, n_m)
    bf = assemble.blocks(pl, xs, us, ps, call, zero)
    f = ca.vertcat(*bf.f_h, *[v for pair in bf.f_p for v in pair])
    out = _functions(name, x, u, p, ca.vertcat(*xd), ca.vertcat(*y), M, f)
    # the same with a per-mode chart selector (0/1, docs/conventions.md "Pendulum charts")
    chart = ca.SX.sym("chart", n_m)
    cs = [chart[j] for j in range(n_m)]
    xdc, udc = assemble.xdot(pl, xs, us, ps, call, ca.sqrt, zero, cs, ca.if_else,
                             trig=(ca.cos, ca.sin))
    yc = assemble.outputs(pl, xs, us, ps, udc, call, zero, cs, ca.if_else,
                          (ca.sin, ca.cos, ca.atan2, ca.sqrt))
    out.update(_chart_functions(name, x, u, p, chart, ca.vertcat(*xdc), ca.vertcat(*yc)))
    return out


def _chart_functions(name: str, x, u, p, chart, xdot, y) -> dict[str, ca.Function]:
    """xdot and outputs with the chart selector as a fourth input (chart 0 everywhere gives
    the plain functions' values exactly)."""
    args, names = [x, u, p, chart], ["x", "u", "p", "chart"]
    return {"xdot_chart": ca.Function(f"{name}_xdot_chart", args, [xdot], names, ["xdot"]),
            "outputs_chart": ca.Function(f"{name}_outputs_chart", args, [y], names, ["y"])}
