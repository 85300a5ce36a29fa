"""Emit C99 code: one plain, JSON-serialisable context rendered by templates/c/*.j2.

The templates receive strings and numbers only. Expressions are printed from the lowered
kernels (the same assignment lists the CasADi emitter uses).
"""

from __future__ import annotations

import math
from decimal import Context, Decimal
from fractions import Fraction
from functools import lru_cache
from typing import TYPE_CHECKING

import jinja2

from slosh.generator.kernel_data import MOMENTS, TRI, CompiledKernel
from slosh.generator.layout import CHART_ENTER_DEG, CHART_LEAVE_DEG, build_layout, describe
from slosh.generator.paths import templates
from slosh.generator.spec import VehicleSpec

if TYPE_CHECKING:  # sympy only where expressions are printed: cached kernels need none
    import sympy as sp

    from slosh.generator.kane import SymbolicModel
    from slosh.generator.lower import Kernel

TEMPLATE_DIR = templates("c")


@lru_cache(maxsize=1)
def _printer():
    from sympy.printing.c import C99CodePrinter

    class _Printer(C99CodePrinter):
        """C99 printer that writes small integer powers as products (no pow() call)."""

        def _print_Pow(self, expr):
            e = expr.exp
            if e.is_Integer and 2 <= int(e) <= 4:
                b = self.parenthesize(expr.base, 100)
                return "(" + "*".join([b] * int(e)) + ")"
            if e.is_Integer and -4 <= int(e) <= -1:
                b = self.parenthesize(expr.base, 100)
                return "(1.0/(" + "*".join([b] * -int(e)) + "))"
            return super()._print_Pow(expr)

        def _print_Float(self, expr):
            return repr(float(expr))

    return _Printer()


def c_expr(expr: sp.Expr) -> str:
    return _printer().doprint(expr)


def kernel_c(kernel: Kernel) -> dict:
    """C text of a per-body kernel (generator/bodies.py): its inputs come from `in`."""
    ctx = _kernel_context(kernel, {s: ("in", i) for i, s in enumerate(kernel.inputs)}, [])
    return {"reads": [{"name": r["name"], "index": r["index"]} for r in ctx["reads"]],
            "assigns": ctx["assigns"], "results": ctx["results"]}


def _kernel_context(kernel: Kernel, sources: dict[sp.Symbol, tuple[str, int]], consts) -> dict:
    """Reads (only of the symbols the kernel uses, in vector order), assignments, results."""
    defined = {s for s, _e in kernel.assignments}
    used: set[sp.Symbol] = set()
    for _s, e in kernel.assignments:
        used |= e.free_symbols
    for e in kernel.results:
        used |= e.free_symbols
    used -= defined
    const_vals = dict(consts)
    reads = []
    for s, (array, index) in sorted(sources.items(), key=lambda kv: (kv[1][0], kv[1][1])):
        if s in used:
            reads.append({"name": str(s), "array": array, "index": index})
    const_reads = [
        {"name": str(s), "value": repr(float(v))}
        for s, v in sorted(const_vals.items(), key=lambda kv: str(kv[0]))
        if s in used
    ]
    missing = used - set(sources) - set(const_vals)
    if missing:
        names = sorted(map(str, missing))
        raise AssertionError(f"unbound symbols in kernel {kernel.name}: {names}")
    arrays = sorted({r["array"] for r in reads})
    return {
        "reads": reads,
        "consts": const_reads,
        "arrays": arrays,
        "assigns": [{"name": str(s), "expr": c_expr(e)} for s, e in kernel.assignments],
        "results": [c_expr(e) for e in kernel.results],
    }


def _names(names, macro_prefix: str) -> list[dict]:
    out = []
    for i, n in enumerate(names):
        unit, text = describe(n)
        out.append({"name": n, "index": i, "macro": f"{macro_prefix}{n}", "unit": unit,
                    "description": text})
    return out


# Where the per-body kernels' results go in C: (array, count, "=" or "+="), in result order.
# Accumulating in place saves a copy and a loop per body; the template passes the arrays.
KERNEL_OUTPUTS: dict[str, tuple[tuple[str, int, str], ...]] = {
    "rigid_sum": (("mom", 34, "+="),),
    "rigid_sum_aligned": (("mom", 34, "+="),),
    "rigid_tot": (("tri", 21, "+="), ("rhs", 6, "+=")),
    "rigid_out": (("sums", 11, "+="),),
    "pend_out": (("sums", 11, "+="),),
}
# Where their inputs come from: (array, count) in input order; the default is one array `in`.
# Reading straight from the state, input and parameter vectors saves packing an `in` array per
# call (and the stalls of reading it back wider than it was written).
KERNEL_INPUTS: dict[str, tuple[tuple[str, int], ...]] = {
    "hub": (("in_x", 10), ("in_g", 3)),  # x[3..12] (q, v, omega), u[6..8] (g_N)
    # the head (unused), m, c, cd, ca, J: the dry body's block of p, or a tank's liquid
    "rigid_sum": (("in_h", 9), ("in_m", 1), ("in_c", 3), ("in_cd", 3), ("in_ca", 3),
                  ("in_J", 6)),
    "rigid_sum_aligned": (("in_q", 7), ("in_r", 3)),  # the tank's block of p, r_T
    # angles, rates, the mode's parameter block, its torques, the head in the chart's axes
    "mode_red": (("in_cs", 4), ("in_dth", 2), ("in_p", 7), ("in_tau", 2), ("in_hb", 9)),
}
# chart 1's base axes in tank components: (a, b, c)_B -> (a, -c, b)_T (docs/conventions.md)
R_CHART1 = ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))


def _trig_constants() -> dict:
    """Constants of the template's cos_sin_all: pi/2 in three parts for Cody and Waite's
    reduction (the first two of 33 significant bits, so k * part is exact for |k| < 2^20; pi
    from Machin's formula in 60-digit decimals), 2/pi, and the Taylor coefficients (-1)^k/n!
    (sin to x^17, cos to x^16: the first term left out is below 1e-19 on |x| <= pi/4), all
    correctly rounded (Fraction -> float): the same text on every machine."""
    ctx = Context(prec=60)

    def atan_inv(n: int) -> Decimal:  # arctan(1/n) by its series
        x = ctx.divide(Decimal(1), Decimal(n))
        x2, term, total, k = ctx.multiply(x, x), x, x, 1
        while abs(term) > Decimal("1e-59"):
            term = ctx.minus(ctx.multiply(term, x2))
            k += 2
            total = ctx.add(total, ctx.divide(term, Decimal(k)))
        return total

    half_pi = Fraction(ctx.multiply(Decimal(2), ctx.subtract(ctx.multiply(Decimal(4),
                                                                          atan_inv(5)),
                                                             atan_inv(239))))
    rest, parts = half_pi, []
    for _ in range(2):
        e = math.frexp(float(rest))[1]
        part = Fraction(math.floor(rest * 2**(33 - e)), 2**(33 - e))  # its 33 leading bits
        parts.append(float(part))
        rest -= part
    parts.append(float(rest))

    def coef(n: int) -> str:
        return repr(float(Fraction((-1) ** (n // 2), math.factorial(n))))

    return {"pio2": [repr(v) for v in parts], "two_over_pi": repr(float(1 / half_pi)),
            "s": [coef(n) for n in range(3, 18, 2)], "c": [coef(n) for n in range(4, 17, 2)]}


def _chart_rows(tank: dict) -> list[dict]:
    """Per chart: A = C_ST R_k (base axes -> F_S) and the tank origin in base axes, A^T r.
    R_k permutes and flips signs only, so A is C_ST's entries exactly."""
    C = [tank["C"][3 * i:3 * i + 3] for i in range(3)]
    rows = []
    for R in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), R_CHART1:
        A = [[sum(C[i][k] * R[k][j] for k in range(3) if R[k][j] != 0.0) + 0.0
              for j in range(3)] for i in range(3)]
        o = [sum(A[i][j] * tank["r"][i] for i in range(3)) + 0.0 for j in range(3)]
        plain = all(A[i][j] == (1.0 if i == j else 0.0) for i in range(3) for j in range(3))
        rows.append({"plain": int(plain), "A": [repr(A[i][j]) for i in range(3) for j in range(3)],
                     "o": [repr(v) for v in o]})
    return rows


def _common(spec: VehicleSpec, meta: dict) -> dict:
    lay = build_layout(spec)
    name = spec.name
    up = name.upper()
    n_m = lay.n_modes
    return {
        "name": name,
        "NAME": up,
        "meta": meta,
        "nx": len(lay.states),
        "nu": len(lay.inputs),
        "np": len(lay.params),
        "ny": len(lay.outputs),
        "n_modes": n_m,
        "n_tanks": len(spec.tanks),
        "n_speeds": lay.n_speeds,
        "n_blk": 36 + 16 * n_m + 6 + 2 * n_m + 7,
        "states": _names(lay.states, f"{up}_X_"),
        "inputs": _names(lay.inputs, f"{up}_U_"),
        "params": _names(lay.params, f"{up}_P_"),
        "outputs": _names(lay.outputs, f"{up}_Y_"),
        "chart_enter_deg": repr(CHART_ENTER_DEG),
        "chart_leave_deg": repr(CHART_LEAVE_DEG),
        "chart_enter_sin": repr(math.sin(math.radians(CHART_ENTER_DEG))),
        "chart_leave_sin": repr(math.sin(math.radians(CHART_LEAVE_DEG))),
    }


def build_context(model: SymbolicModel, kernels: dict[str, Kernel], meta: dict) -> dict:
    """Context of the reference derivation: two vehicle-specific straight-line kernels."""
    sources: dict[sp.Symbol, tuple[str, int]] = {}
    for array, syms in (("x", model.x), ("u", model.u), ("p", model.p),
                        ("chart", model.chart)):
        for i, s in enumerate(syms):
            sources[s] = (array, i)
    sources_o = dict(sources)
    for i, s in enumerate(model.udot):
        sources_o[s] = ("udot", i)
    return {
        **_common(model.spec, meta),
        "structured": False,
        "blocks": _kernel_context(kernels["blocks"], sources, model.consts),
        "outputs_kernel": _kernel_context(kernels["outputs"], sources_o, model.consts),
    }


def build_structured_context(pl: dict, spec: VehicleSpec, kernels: dict[str, CompiledKernel],
                             meta: dict) -> dict:
    """Context of the structured path: the per-body kernels and the vehicle's tables."""
    ks = []
    for key, kern in kernels.items():
        segments = KERNEL_OUTPUTS.get(key, (("out", len(kern.results), "="),))
        if sum(n for _a, n, _op in segments) != len(kern.results):
            raise AssertionError(f"kernel {key}: output segments do not match its results")
        stores, it = [], iter(kern.results)
        for array, n, op in segments:
            for i in range(n):
                expr = next(it)
                if not (op == "+=" and expr == "0"):  # x += 0 is no operation C may drop
                    stores.append({"lhs": f"{array}[{i}]", "op": op, "expr": expr})
        sources = KERNEL_INPUTS.get(key, (("in", kern.n_inputs),))
        if sum(n for _a, n in sources) != kern.n_inputs:
            raise AssertionError(f"kernel {key}: input segments do not match its inputs")
        where = [(a, i) for a, n in sources for i in range(n)]
        reads = [{"name": r["name"], "array": where[r["index"]][0],
                  "index": where[r["index"]][1]} for r in kern.reads]
        ks.append({"name": key, "reads": reads, "assigns": kern.assigns, "stores": stores,
                   "inputs": [a for a, _n in sources if any(r["array"] == a for r in reads)],
                   "arrays": [a for a, _n, _op in segments]})
    tanks = [{"p": t["p"], "aligned": int(t["aligned"]), "r": [repr(v) for v in t["r"]],
              "C": [repr(v) for v in t["C"]], "charts": _chart_rows(t)} for t in pl["tanks"]]
    return {
        **_common(spec, meta),
        "structured": True,
        "kernels": ks,
        "tanks": tanks,
        "modes": [{"tank": m["tank"], "p": m["p"]} for m in pl["modes"]],
        "tri": TRI,
        "moments": MOMENTS,
        "trig": _trig_constants(),
    }


def render(context: dict, plant: dict | None = None) -> dict[str, str]:
    """The model's C files from `context`, and the plant's from `plant` (generator/plant.py)
    if given."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    name = context["name"]
    out = {
        f"{name}_model.h": env.get_template("model.h.j2").render(**context),
        f"{name}_model.c": env.get_template("model.c.j2").render(**context),
    }
    if plant is not None:
        out[f"{name}_plant.h"] = env.get_template("plant.h.j2").render(**plant)
        out[f"{name}_plant.c"] = env.get_template("plant.c.j2").render(**plant)
    return out
