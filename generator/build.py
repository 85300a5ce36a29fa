"""Build one vehicle: vehicle file -> generated/<name>/ (C, CasADi, manifest, summary).

Outputs are written into a temporary sibling folder and swapped in at the end, so a failed
or interrupted build never leaves a half-written model. A build is skipped when the input
hash (vehicle file, generator sources, templates, tool versions) matches the manifest.
"""

from __future__ import annotations

import hashlib
import json
import platform
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING

from slosh.generator import __version__
from slosh.generator.assemble import plan
from slosh.generator.emit_c import build_context, build_structured_context, render
from slosh.generator.emit_casadi import build_functions, write_functions
from slosh.generator.emit_casadi_plant import build_plant_function, write_plant_function
from slosh.generator.emit_main import render_main
from slosh.generator.kernels import load_kernels
from slosh.generator.layout import build_layout, initial_state, nominal_parameters
from slosh.generator.paths import cache_dir, generated_dir
from slosh.generator.plant import context_sha256, plant_context
from slosh.generator.propellant import accuracy, accuracy_warnings
from slosh.generator.sources import generator_sha256
from slosh.generator.vehicle import load_vehicle

if TYPE_CHECKING:  # the reference derivation (sympy.physics.mechanics) loads on demand
    from slosh.generator.kane import SymbolicModel

MANIFEST = "manifest.json"
KERNEL_CACHE = cache_dir("kernels")  # vehicle-independent kernels (generator/kernels.py)


@dataclass
class BuildResult:
    name: str
    out_dir: Path
    skipped: bool
    seconds: float


def tool_versions() -> dict[str, str]:
    return {
        "python": ".".join(platform.python_version_tuple()[:2]),
        "sympy": version("sympy"),
        "casadi": version("casadi"),
        "jinja2": version("jinja2"),
    }


def input_sha256(vehicle_bytes: bytes, reference: bool = False) -> str:
    h = hashlib.sha256(vehicle_bytes)
    h.update(generator_sha256().encode())
    if reference:
        h.update(b"reference")
    h.update(json.dumps(tool_versions(), sort_keys=True).encode())
    return h.hexdigest()


def is_up_to_date(vehicle_path: Path, out_dir: Path, reference: bool = False) -> bool:
    manifest = out_dir / MANIFEST
    if not manifest.is_file():
        return False
    try:
        data = json.loads(manifest.read_text())
    except json.JSONDecodeError:
        return False
    if data.get("input_sha256") != input_sha256(Path(vehicle_path).read_bytes(), reference):
        return False
    return all((out_dir / f).is_file() for f in data.get("files", []))


def build(
    vehicle_path: str | Path,
    out_root: str | Path | None = None,
    force: bool = False,
    progress: Callable[[str], None] | None = None,
    reference: bool = False,
    kernel_cache: Path | None = KERNEL_CACHE,
) -> BuildResult:
    """Generate the model of one vehicle. The default is the structured path (per-body kernels
    derived once, generator/bodies.py, and the vehicle as tables); `reference=True` derives the
    whole vehicle with one KanesMethod (generator/kane.py), as the tests' and the bench's
    baseline. Both give the same files with the same interface. `kernel_cache`: where the
    per-body kernels are kept between builds (None: derive them afresh)."""
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    vehicle_path = Path(vehicle_path)
    spec = load_vehicle(vehicle_path)
    out_root = Path(out_root) if out_root is not None else generated_dir()
    out_dir = out_root / spec.name
    if not force and is_up_to_date(vehicle_path, out_dir, reference):
        say(f"{spec.name}: up to date ({out_dir})")
        return BuildResult(spec.name, out_dir, True, time.perf_counter() - t0)

    vehicle_bytes = vehicle_path.read_bytes()
    meta = {
        "generator_version": __version__,
        "source": vehicle_path.name,
        "vehicle_sha256": hashlib.sha256(vehicle_bytes).hexdigest(),
    }
    t = time.perf_counter()
    if reference:
        from slosh.generator.kane import derive
        from slosh.generator.lower import lower

        say(f"{spec.name}: KanesMethod ({len(spec.tanks)} tanks, {spec.n_modes} pendula)")
        model = derive(spec, progress=lambda m: say(f"  derive: {m}"))
        say(f"  derived in {time.perf_counter() - t:.1f} s; common subexpressions")
        kernels = lower(model)
        ctx = build_context(model, kernels, meta)
        calls = {"xdot": {"blocks": 1}, "outputs": {"blocks": 1, "outputs": 1}}
        source: SymbolicModel | dict = model
        ops = {k: {"sympy_ops": kern.op_count(), "assignments": len(kern.assignments)}
               for k, kern in kernels.items()}
    else:
        say(f"{spec.name}: per-body kernels, {len(spec.tanks)} tanks, {spec.n_modes} pendula")
        key = hashlib.sha256((generator_sha256() + json.dumps(tool_versions(), sort_keys=True))
                             .encode()).hexdigest()[:32]
        kernels = load_kernels(kernel_cache, key)
        source = plan(spec)
        ctx = build_structured_context(source, spec, kernels, meta)
        calls = _kernel_calls(len(spec.tanks), sum(t.axis_aligned for t in spec.tanks),
                              spec.n_modes)
        ops = {k: {"sympy_ops": kern.sympy_ops, "assignments": kern.n_assignments}
               for k, kern in kernels.items()}
    say(f"  kernels ready in {time.perf_counter() - t:.1f} s; emitting")

    lay = build_layout(spec)
    ctx["nominal_params"] = [repr(v) for v in nominal_parameters(spec)]
    ctx["initial_state"] = [repr(v) for v in initial_state(spec)]
    pctx = plant_context(spec)
    c_files = render(ctx, pctx)
    c_files[f"{spec.name}_main.c"] = render_main(spec.name)  # the C program (issue 16)
    funcs = build_functions(source, kernels)
    plant_fns, plant_entry = build_plant_function(spec, pctx, funcs["xdot_chart"],
                                                 funcs["outputs_chart"])

    out_root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{spec.name}.", dir=out_root))
    try:
        for fname, text in c_files.items():
            (tmp / fname).write_text(text)
        casadi_paths = write_functions(funcs, tmp, spec.name)
        casadi_paths += write_plant_function(plant_fns, tmp, spec.name)
        files = sorted([*c_files, *(p.name for p in casadi_paths), "summary.md"])
        manifest = {
            "name": spec.name,
            "source": vehicle_path.name,
            "input_sha256": input_sha256(vehicle_bytes, reference),
            "vehicle_sha256": meta["vehicle_sha256"],
            "generator_version": __version__,
            "tools": tool_versions(),
            "files": files + [MANIFEST],
            "sizes": {"nx": len(lay.states), "nu": len(lay.inputs), "np": len(lay.params),
                      "ny": len(lay.outputs), "n_modes": lay.n_modes, "n_speeds": lay.n_speeds},
            "states": list(lay.states),
            "inputs": list(lay.inputs),
            "params": list(lay.params),
            "outputs": list(lay.outputs),
            "tanks": [
                {"name": t.name, "n_modes": t.n_modes, "fluid": t.fluid,
                 "accuracy": accuracy(t)} for t in spec.tanks
            ],
            "nominal_params": nominal_parameters(spec),
            # the plant (<name>_plant.h): its vectors and the hash of its vehicle data
            "plant": {"states": pctx["z_names"], "inputs": pctx["u_names"],
                      "settings": pctx["s_names"], "outputs": pctx["y_names"],
                      "indicators": pctx["g_names"],
                      "law_tanks": [t["name"] for t in pctx["ltanks"]],
                      "sha256": context_sha256(pctx)},
            "initial_state": initial_state(spec),
            # the plant as one CasADi function (z, u, p) -> zdot (generator/emit_casadi_plant.py)
            "plant_casadi": plant_entry,
            "derivation": "reference" if reference else "structured",
            "operations": ops,
            # sympy operations of the kernels one call of the C function evaluates (the block
            # solve and the table glue not included)
            "c_kernel_ops_per_call": {
                fn: sum(ops[k]["sympy_ops"] * n for k, n in uses.items())
                for fn, uses in calls.items()
            },
            "casadi_nodes": {k: int(f.n_nodes()) for k, f in funcs.items()},
            "casadi_instructions": {k: int(f.n_instructions()) for k, f in funcs.items()},
            "code_bytes": {fname: len(text.encode()) for fname, text in c_files.items()},
            "c_function_bytes": {**c_function_sizes(c_files[f"{spec.name}_model.c"]),
                                 **c_function_sizes(c_files[f"{spec.name}_plant.c"])},
        }
        for line in accuracy_warnings(spec.tanks):  # the solver's estimate (docs/tanks.md)
            print(line, file=sys.stderr)
        (tmp / "summary.md").write_text(_summary(spec, lay, manifest))
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
        _swap_in(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    dt = time.perf_counter() - t0
    say(f"  wrote {out_dir} in {dt:.1f} s total")
    return BuildResult(spec.name, out_dir, False, dt)


def _kernel_calls(n_tanks: int, n_aligned: int, n_modes: int) -> dict[str, dict[str, int]]:
    """How often one call of the C xdot / outputs function evaluates each per-body kernel."""
    xdot = {"hub": 1, "rigid_sum": 1 + n_tanks - n_aligned, "rigid_sum_aligned": n_aligned,
            "rigid_tot": 1, "mode_red": n_modes}
    out = {**xdot, "rigid_out": 1 + n_tanks, "pend_kin": n_modes, "pend_out": n_modes,
           "out_hub": 1, "out_tank": n_tanks}
    out["hub"] = 2
    return {"xdot": xdot, "outputs": out}


_C_FUNCTION = re.compile(r"^(?:static )?(?:void|int) (\w+)\(", re.M)


def c_function_sizes(text: str) -> dict[str, int]:
    """Bytes of every function definition in a generated C file (to its closing brace)."""
    sizes = {}
    for m in _C_FUNCTION.finditer(text):
        end = text.index("\n}\n", m.start()) + 3
        sizes[m.group(1)] = len(text[m.start():end].encode())
    return sizes


def _swap_in(tmp: Path, out_dir: Path) -> None:
    old = None
    if out_dir.exists():
        old = out_dir.with_name(f".{out_dir.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        out_dir.rename(old)
    tmp.rename(out_dir)
    out_dir.chmod(0o755)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _summary(spec, lay, manifest) -> str:
    lines = [
        f"# {spec.name}",
        "",
        f"Generated from `{manifest['source']}` by slosh {manifest['generator_version']}.",
        "Conventions: docs/conventions.md.",
        "",
        f"- {len(spec.tanks)} tanks, {lay.n_modes} pendula, {lay.n_speeds} generalized speeds",
        f"- sizes: nx = {len(lay.states)}, nu = {len(lay.inputs)}, np = {len(lay.params)}, "
        f"ny = {len(lay.outputs)}",
        f"- dry mass {spec.dry.mass:g} kg, total nominal mass "
        f"{spec.dry.mass + sum(t.fixed_mass + sum(m.mass for m in t.modes) for t in spec.tanks):g}"
        " kg",
        "",
        "| tank | fluid | position in F_S [m] | modes | m0 [kg] | h0 [m] | m_i [kg] | l_i [m] "
        "| h_i [m] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for t in spec.tanks:
        pos = ", ".join(f"{v:g}" for v in t.position)
        ms = ", ".join(f"{m.mass:.4g}" for m in t.modes) or "-"
        ls = ", ".join(f"{m.length:.4g}" for m in t.modes) or "-"
        hs = ", ".join(f"{m.hinge_height:.4g}" for m in t.modes) or "-"
        lines.append(
            f"| {t.name} | {t.fluid} | {pos} | {t.n_modes} | {t.fixed_mass:.4g} | "
            f"{t.fixed_height:.4g} | {ms} | {ls} | {hs} |"
        )
    lines += ["", "| kernel | sympy ops | assignments |", "|---|---|---|"]
    for k, v in manifest["operations"].items():
        lines.append(f"| {k} | {v['sympy_ops']} | {v['assignments']} |")
    lines.append("")
    return "\n".join(lines)
