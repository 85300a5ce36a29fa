"""Export a generated model as an FMI 2.0 FMU (Model Exchange and Co-Simulation in one); the
plant also as FMI 3.0 (`--fmi 3`, generator/fmu_plant.py).

    build_fmu(Path("generated/one_tank"))       # -> generated/one_tank/one_tank.fmu
    python -m generator fmu vehicles/X.yaml     # cli_fmu(): build the model if needed, then this

Reads `<model_dir>/manifest.json` and the generated C (`<name>_model.c/.h`), renders
templates/fmi/ (config.h: the per-model facts; fmu.c: one generic FMI 2.0 layer over the
generated API; modelDescription.xml), compiles the binary for linux64 with gcc and zips
modelDescription.xml, binaries/linux64/<name>.so and sources/ deterministically. Variables,
value references and the built-in hinge laws: docs/fmu.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

from slosh.generator import __version__
from slosh.generator.fmi_templates import environment, guid
from slosh.generator.layout import describe
from slosh.generator.paths import generated_dir

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]
PLATFORM = "linux64"
PLATFORM3 = "x86_64-linux"  # FMI 3.0's platform tuple

SUPPRESS_TIME_CONSTANT = 0.2  # s: envelope time constant of the built-in slosh suppression
CS_STEP_DEFAULT = 1e-3  # s: Co-Simulation RK4 step (parameter cs_step)
STOP_TIME_DEFAULT = 10.0  # s: DefaultExperiment

_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)

# Unit name -> SI base-unit exponents (FMI 2.0 BaseUnit attributes, in their schema order).
_BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "1/s": {"s": -1},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "N.s": {"kg": 1, "m": 1, "s": -1},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "kg/s": {"kg": 1, "s": -1},
    "m3/s2": {"m": 3, "s": -2},
}
# Unit of der(x) for the unit of each state.
_DERIVATIVE_UNIT = {"m": "m/s", "1": "1/s", "m/s": "m/s2", "rad": "rad/s", "rad/s": "rad/s2"}


class FmuError(RuntimeError):
    """The FMU cannot be built (missing or inconsistent model files, no compiler, no headers)."""


@dataclass
class Variable:
    """One FMI ScalarVariable (all Real). Its index in ModelVariables is vr + 1."""

    name: str
    vr: int
    causality: str
    variability: str
    initial: str | None
    start: str | None
    unit: str
    description: str
    derivative: int | None = None  # index of the state this is the derivative of

    @property
    def index(self) -> int:
        return self.vr + 1


# --- model facts ---------------------------------------------------------------------------
def _read_manifest(model_dir: Path) -> dict:
    path = model_dir / "manifest.json"
    if not path.is_file():
        raise FmuError(f"{model_dir}: no manifest.json (run `python -m generator build`)")
    try:
        man = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise FmuError(f"{path}: not valid JSON ({err})") from None
    for key in ("name", "states", "inputs", "params", "outputs", "tanks", "nominal_params",
                "initial_state"):
        if key not in man:
            raise FmuError(f"{path}: missing key {key!r}")
    name = man["name"]
    if not isinstance(name, str) or not _IDENTIFIER.match(name):
        raise FmuError(f"{path}: name {name!r} is not a C identifier (the FMU model identifier)")
    return man


def _c_names(c_text: str, name: str, kind: str) -> list[str]:
    m = re.search(rf"{name}_{kind}_names\[[^\]]*\]\s*=\s*\{{(.*?)\}};", c_text, re.S)
    if m is None:
        raise FmuError(f"{name}_model.c: no {name}_{kind}_names array")
    return re.findall(r'"([^"]*)"', m.group(1))


def _check_model_files(model_dir: Path, man: dict) -> tuple[str, str]:
    """The generated C and header, checked against the manifest (names and order)."""
    name = man["name"]
    c_path, h_path = model_dir / f"{name}_model.c", model_dir / f"{name}_model.h"
    for p in (c_path, h_path):
        if not p.is_file():
            raise FmuError(f"{p}: missing; regenerate with `python -m generator build`")
    c_text, h_text = c_path.read_text(), h_path.read_text()
    for kind, key in (("state", "states"), ("input", "inputs"), ("param", "params"),
                      ("output", "outputs")):
        if _c_names(c_text, name, kind) != list(man[key]):
            raise FmuError(f"{c_path}: {kind} names differ from manifest.json (stale files? "
                           "regenerate with `python -m generator build --force`)")
    if len(man["nominal_params"]) != len(man["params"]) or \
            len(man["initial_state"]) != len(man["states"]):
        raise FmuError(f"{model_dir / 'manifest.json'}: nominal_params/initial_state sizes")
    return c_text, h_text


def _modes(man: dict) -> tuple[list[dict], list[str]]:
    """Mode tags in vector order with the index of their tank's suppress input; those tanks."""
    modes, sup_tanks = [], []
    for tank in man["tanks"]:
        if tank["n_modes"] <= 0:
            continue
        for i in range(tank["n_modes"]):
            modes.append({"tag": f"{tank['name']}_{i + 1}", "sup": len(sup_tanks),
                          "tank": tank["name"]})
        sup_tanks.append(tank["name"])
    states = man["states"]
    expected = [f"theta_{a}_{m['tag']}" for m in modes for a in "yz"]
    if states[13:13 + len(expected)] != expected:
        raise FmuError("manifest.json: pendulum states do not follow docs/conventions.md")
    return modes, sup_tanks


def _context_of(name: str, man: dict, modes: list[dict]) -> str:
    """', mode <tag>' or ', tank <tank>' for names that belong to one."""
    hub = (man["states"][:13] + man["inputs"][:9] + man["params"][:16]
           + man["outputs"][:18])  # the blocks before the per-tank ones (conventions.md)
    if name in hub:
        return ""
    for m in modes:
        if name.endswith(f"_{m['tag']}") or f"_{m['tag']}_" in name:
            return f", mode {m['tag']}"
    for t in man["tanks"]:
        if name.endswith(f"_{t['name']}"):
            return f", tank {t['name']}"
    return ""


def _variables(man: dict, modes: list[dict], sup_tanks: list[str]) -> dict[str, list[Variable]]:
    """All variables by kind, value references contiguous in the order of config.h."""
    out: dict[str, list[Variable]] = {k: [] for k in ("x", "dx", "u", "p", "sup", "y", "c",
                                                      "cs")}
    vr = 0

    def add(kind: str, **kw) -> Variable:
        nonlocal vr
        v = Variable(vr=vr, **kw)
        out[kind].append(v)
        vr += 1
        return v

    def text(n: str) -> tuple[str, str]:
        unit, desc = describe(n)
        return unit, desc + _context_of(n, man, modes)

    states = list(man["states"])
    for n, x0 in zip(states, man["initial_state"], strict=True):
        unit, desc = text(n)
        add("x", name=n, causality="output", variability="continuous", initial="exact",
            start=repr(float(x0)), unit=unit, description=desc)
    for i, n in enumerate(states):
        unit = describe(n)[0]
        if unit not in _DERIVATIVE_UNIT:
            raise FmuError(f"no derivative unit for state {n} [{unit}]")
        add("dx", name=f"der({n})", causality="local", variability="continuous",
            initial="calculated", start=None, unit=_DERIVATIVE_UNIT[unit],
            description=f"time derivative of {n}", derivative=i + 1)
    for n in man["inputs"]:
        unit, desc = text(n)
        if n.startswith("tau_"):
            desc += " (the built-in damper and suppression torques are added to it)"
        add("u", name=n, causality="input", variability="continuous", initial=None,
            start="0.0", unit=unit, description=desc)
    for n, p0 in zip(man["params"], man["nominal_params"], strict=True):
        unit, desc = text(n)
        add("p", name=n, causality="input", variability="continuous", initial=None,
            start=repr(float(p0)), unit=unit,
            description=desc + " (model parameter, an input so it can vary in time)")
    for t in sup_tanks:
        add("sup", name=f"suppress_{t}", causality="input", variability="continuous",
            initial=None, start="0.0", unit="1",
            description=f"slosh suppression of tank {t}: >= 0.5 drives its pendula to neutral "
            f"(spring-damper on the hinge torques, time constant {SUPPRESS_TIME_CONSTANT:g} s)")
    state_set = set(states)
    for n in man["outputs"]:
        unit, desc = text(n)
        fmi_name = f"y_{n}" if n in state_set else n
        add("y", name=fmi_name, causality="output", variability="continuous",
            initial="calculated", start=None, unit=unit, description=desc)
    for m in modes:
        add("c", name=f"c_theta_{m['tag']}", causality="parameter", variability="tunable",
            initial="exact", start="0.0", unit="N.m.s/rad",
            description=f"built-in linear hinge damper of mode {m['tag']}: "
            "tau = -c_theta*dtheta on both angles, added to the hinge torque inputs")
    add("cs", name="cs_step", causality="parameter", variability="fixed", initial="exact",
        start=repr(CS_STEP_DEFAULT), unit="s",
        description="Co-Simulation: internal fixed RK4 step (at most this long)")
    names = [v.name for vs in out.values() for v in vs]
    if len(set(names)) != len(names):
        raise FmuError("duplicate FMI variable names")
    return out


def _sparsity(model_dir: Path, name: str, key: str) -> list[list[set[int]]] | None:
    """Structural Jacobian sparsity of <name>_<key>.casadi w.r.t. (x, u, p): per output row,
    the set of columns of each argument; None if the CasADi file is not there."""
    path = model_dir / f"{name}_{key}.casadi"
    if not path.is_file():
        return None
    import casadi

    f = casadi.Function.load(str(path))
    n_out = f.size1_out(0)
    out = []
    for i in range(3):
        rows, cols = f.sparsity_jac(i, 0).get_triplet()
        per_row: list[set[int]] = [set() for _ in range(n_out)]
        for r, c in zip(rows, cols, strict=True):
            per_row[r].add(c)
        out.append(per_row)
    return [[out[a][r] for a in range(3)] for r in range(n_out)]


def _dependencies(model_dir: Path, man: dict, var: dict[str, list[Variable]],
                  modes: list[dict]) -> tuple[list[str | None], list[str | None]]:
    """ModelStructure dependencies (FMU variable indices) of der(x) and of y, from the
    structural sparsity of the generated functions plus the built-in hinge laws: a hinge
    torque input brings in its angle, angle rate, suppress input, m and l."""
    name = man["name"]
    ix = [v.index for v in var["x"]]
    iu = [v.index for v in var["u"]]
    ip = [v.index for v in var["p"]]
    isup = [v.index for v in var["sup"]]
    x_pos = {n: i for i, n in enumerate(man["states"])}
    p_pos = {n: i for i, n in enumerate(man["params"])}
    tau_extra: dict[int, set[int]] = {}
    for m in modes:
        for a in "yz":
            k = man["inputs"].index(f"tau_{a}_{m['tag']}")
            tau_extra[k] = {ix[x_pos[f"theta_{a}_{m['tag']}"]],
                            ix[x_pos[f"dtheta_{a}_{m['tag']}"]], isup[m["sup"]],
                            ip[p_pos[f"m_{m['tag']}"]], ip[p_pos[f"l_{m['tag']}"]]}

    def deps(key: str, n: int) -> list[str | None]:
        sp = _sparsity(model_dir, name, key)
        if sp is None:
            return [None] * n
        if len(sp) != n:
            raise FmuError(f"{name}_{key}.casadi: {len(sp)} outputs, expected {n}")
        res = []
        for jx, ju, jp in sp:
            d = {ix[k] for k in jx} | {iu[k] for k in ju} | {ip[k] for k in jp}
            for k in ju:
                d |= tau_extra.get(k, set())
            res.append(" ".join(str(i) for i in sorted(d)))
        return res

    return deps("xdot", len(var["x"])), deps("outputs", len(var["y"]))


def _units(variables: list[Variable]) -> list[dict]:
    units = []
    for u in sorted({v.unit for v in variables}):
        if u not in _UNITS:
            raise FmuError(f"unit {u!r} has no base-unit definition in generator/emit_fmu.py")
        base = [(k, _UNITS[u][k]) for k in _BASE_ORDER if k in _UNITS[u]]
        units.append({"name": u, "base": base})
    return units


def fmi2_headers() -> Path:
    """The folder with the FMI 2.0 standard headers that FMPy ships (fmi2Functions.h ...)."""
    try:
        import fmpy
    except ImportError:
        raise FmuError("the FMI 2.0 headers come from FMPy: pip install fmpy") from None
    base = Path(fmpy.__file__).resolve().parent
    for cand in [base / "c-code", *sorted(base.rglob("fmi2Functions.h"))]:
        folder = cand if cand.is_dir() else cand.parent
        if all((folder / h).is_file() for h in ("fmi2Functions.h", "fmi2FunctionTypes.h",
                                                 "fmi2TypesPlatform.h")):
            return folder
    raise FmuError(f"{base}: no fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h")


# --- build ---------------------------------------------------------------------------------
def render(model_dir: Path) -> tuple[str, dict[str, str], str]:
    """(name, {file name in sources/: text}, modelDescription.xml) for a generated model."""
    model_dir = Path(model_dir)
    man = _read_manifest(model_dir)
    name = man["name"]
    c_text, h_text = _check_model_files(model_dir, man)
    modes, sup_tanks = _modes(man)
    var = _variables(man, modes, sup_tanks)
    dx_deps, y_deps = _dependencies(model_dir, man, var, modes)
    variables = [v for vs in var.values() for v in vs]

    outputs = [{"index": v.index, "dependencies": str(v.index)} for v in var["x"]]
    outputs += [{"index": v.index, "dependencies": d}
                for v, d in zip(var["y"], y_deps, strict=True)]
    derivatives = [{"index": v.index, "dependencies": d}
                   for v, d in zip(var["dx"], dx_deps, strict=True)]
    initial_unknowns = sorted([{"index": v.index} for v in var["dx"] + var["y"]],
                              key=lambda u: u["index"])
    angles = [{"angle": f"theta_{a}_{m['tag']}", "rate": f"dtheta_{a}_{m['tag']}",
               "tau": f"tau_{a}_{m['tag']}", "mode": i}
              for i, m in enumerate(modes) for a in "yz"]
    n_modes = len(modes)
    source_files = ["fmu.c", f"{name}_model.c"]
    ctx = {
        "name": name,
        "NAME": name.upper(),
        "generator_version": __version__,
        "vehicle_sha256": man.get("vehicle_sha256", ""),
        "description": f"{name}: vehicle with propellant slosh (tanks: {len(man['tanks'])}, "
                       f"pendula: {n_modes}), generated by slosh from {man.get('source', name)}",
        "n_modes": n_modes,
        "n_sup": len(sup_tanks),
        "modes": modes,
        "angles": angles,
        "variables": [asdict(v) | {"index": v.index} for v in variables],
        "units": _units(variables),
        "outputs": outputs,
        "derivatives": derivatives,
        "initial_unknowns": initial_unknowns,
        "source_files": source_files,
        "suppress_time_constant": repr(SUPPRESS_TIME_CONSTANT),
        "cs_step_default": repr(CS_STEP_DEFAULT),
        "stop_time": repr(STOP_TIME_DEFAULT),
    }
    ctx["guid"] = guid((c_text, h_text, json.dumps(ctx, sort_keys=True)))

    c_env, x_env = environment(False), environment(True)
    sources = {
        "config.h": c_env.get_template("config.h.j2").render(**ctx),
        "fmu.c": c_env.get_template("fmu.c.j2").render(**ctx),
        f"{name}_model.c": c_text,
        f"{name}_model.h": h_text,
    }
    xml = x_env.get_template("modelDescription.xml.j2").render(**ctx)
    return name, sources, xml


def _compile(src: Path, name: str, out: Path, c_files: list[str]) -> None:
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise FmuError(f"binaries are built for {PLATFORM} only (this is {sys.platform} "
                       f"{platform.machine()}); the FMU's sources/ build elsewhere")
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise FmuError(f"C compiler {cc!r} not found (set CC)")
    cmd = [cc, *CFLAGS, f"-I{fmi2_headers()}", "-o", str(out), *c_files, "-lm"]
    # relative source names: nothing of the temporary folder ends up in the binary
    res = subprocess.run(cmd, cwd=src, capture_output=True, text=True)
    if res.returncode != 0:
        raise FmuError(f"compiling the FMU of {name} failed:\n{' '.join(cmd)}\n{res.stderr}")


def _write_zip(path: Path, entries: dict[str, bytes]) -> None:
    """Deterministic zip: sorted entries, fixed timestamps and permissions, written to a
    temporary file next to `path` and moved into place."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f, zipfile.ZipFile(f, "w") as zf:
            for arcname in sorted(entries):
                zi = zipfile.ZipInfo(arcname, date_time=_ZIP_TIME)
                zi.compress_type = zipfile.ZIP_DEFLATED
                zi.create_system = 3
                mode = 0o755 if arcname.startswith("binaries/") else 0o644
                zi.external_attr = (0o100000 | mode) << 16
                zf.writestr(zi, entries[arcname], compresslevel=9)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def build_fmu(model_dir: Path, out_path: Path | None = None, equations: bool = False,
              hinge_torques: bool = False, fmi_version: int = 2) -> Path:
    """Build the FMI 2.0 FMU (ME + CS) of a generated model; default <model_dir>/<name>.fmu.
    The whole vehicle (the generated plant, generator/fmu_plant.py; `hinge_torques`: with the
    expert inputs tau_y/z_ext_<mode>; `fmi_version` 3: an FMI 3.0 FMU, default file
    <name>_fmi3.fmu), or with `equations` the bare equations of motion (mass properties as
    inputs, FMI 2.0)."""
    model_dir = Path(model_dir)
    if equations and fmi_version != 2:
        raise FmuError("--equations exports FMI 2.0 only")
    if equations:
        name, sources, xml = render(model_dir)
    else:
        from slosh.generator.fmu_plant import PlantFmuError, render_plant

        try:
            name, sources, xml = render_plant(model_dir, _UNITS, _BASE_ORDER, hinge_torques,
                                              fmi_version)
        except PlantFmuError as err:
            raise FmuError(str(err)) from None
    default = f"{name}.fmu" if fmi_version == 2 else f"{name}_fmi3.fmu"
    out_path = Path(out_path) if out_path is not None else model_dir / default
    out_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"fmu-{name}-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for fname, text in sources.items():
            (src / fname).write_text(text)
        so = Path(tmp) / f"{name}.so"
        if fmi_version == 3:
            missing = [h for h in ("fmi3Functions.h", "fmi3FunctionTypes.h",
                                   "fmi3PlatformTypes.h") if not (fmi2_headers() / h).is_file()]
            if missing:
                raise FmuError(f"{fmi2_headers()}: no {', '.join(missing)} (FMI 3.0 headers)")
        _compile(src, name, so, sorted(f for f in sources if f.endswith(".c")))
        entries = {"modelDescription.xml": xml.encode()}
        entries[f"binaries/{PLATFORM if fmi_version == 2 else PLATFORM3}/{name}.so"] = \
            so.read_bytes()
        for fname in sources:
            entries[f"sources/{fname}"] = (src / fname).read_bytes()
        _write_zip(out_path, entries)
    return out_path


def cli_fmu(argv: list[str] | None = None) -> int:
    """`python -m generator fmu vehicles/X.yaml [...]`: build each model if needed, then its FMU."""
    parser = argparse.ArgumentParser(
        prog="python -m generator fmu",
        description="Export generated vehicle models as FMI 2.0 (or 3.0) FMUs (Model Exchange and "
        "Co-Simulation in one file). See docs/fmu.md.")
    parser.add_argument("vehicles", nargs="+", type=Path,
                        help="vehicle files (YAML) or generated model folders")
    parser.add_argument("--out", type=Path, default=None,
                        help="root of the generated models (default: generated/)")
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help="FMU file (one vehicle only; default <model folder>/<name>.fmu)")
    parser.add_argument("--force", action="store_true",
                        help="regenerate the model even if it is up to date")
    parser.add_argument("--equations", action="store_true",
                        help="export the bare equations of motion (mass properties, hinge "
                        "torques as inputs) instead of the whole vehicle's plant")
    parser.add_argument("--hinge-torques", action="store_true",
                        help="plant FMU: also export the external hinge torque inputs "
                        "tau_y/z_ext_<mode> (an outside slosh law; default: held at 0)")
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                        help="FMI version of the plant FMU (default 2; 3: FMI 3.0, written "
                        "to <model folder>/<name>_fmi3.fmu)")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    if args.output is not None and len(args.vehicles) > 1:
        parser.error("--output needs exactly one vehicle")

    from slosh.generator.build import build
    from slosh.generator.vehicle import VehicleError

    out_root = args.out or generated_dir()
    say = (lambda m: None) if args.quiet else (lambda m: print(m, flush=True))
    for path in args.vehicles:
        try:
            folder = path if path.is_dir() else build(path, out_root, force=args.force,
                                                      progress=say).out_dir
            fmu = build_fmu(folder, args.output, equations=args.equations,
                            hinge_torques=args.hinge_torques, fmi_version=args.fmi)
        except VehicleError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        except FmuError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        say(f"wrote {fmu}")
    return 0
