"""The FMI 2.0 variables and sources of the plant FMU (the whole vehicle, docs/fmu.md).

`render_plant(model_dir)` reads the generated plant (`<name>_plant.{h,c}`, its vectors in
`manifest.json` "plant") and renders templates/fmi/plant_fmu.c.j2 and
plant_modelDescription.xml.j2: the plant's inputs as FMI inputs, its settings as parameters,
its state (model state and liquid masses) as continuous states, its outputs as outputs, one
event indicator per tank (its liquid mass while it drains). emit_fmu.build_fmu compiles and
zips it; the bare-equations FMU (emit_fmu.render) stays behind `--equations`.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from slosh.generator import __version__, fluids
from slosh.generator.fmi_templates import environment, guid
from slosh.generator.layout import describe

# (prefix, unit, description) of the plant's own names; longest prefix wins
_PLANT_TEXT = [
    ("m_liq_", "kg", "liquid mass in the tank"),
    ("throttle_", "1", "throttle command of the engine (fraction of full thrust)"),
    ("tvc_y_", "rad", "TVC angle of the engine about F_S y (applied first), clamped to its "
     "gimbal limit"),
    ("tvc_z_", "rad", "TVC angle of the engine about F_S z (applied second), clamped to its "
     "gimbal limit"),
    ("level_", "1", "level of one thruster of the cluster (fraction of its thrust)"),
    ("suppress_", "1", "slosh suppression request of the tank (true: suppressed; its end "
     "restarts the pendula at restart_*)"),
    ("F_ext_S_", "N", "external force at the F_S origin, F_S components (added to thrust)"),
    ("T_ext_S_", "N.m", "external torque about the F_S origin, F_S components"),
    ("g_N_", "m/s2", "uniform gravitational acceleration, N components (added to the "
     "point-mass gravity of mu_gravity)"),
    ("tau_y_ext_", "N.m", "external hinge torque on theta_y of the mode (added to the laws')"),
    ("tau_z_ext_", "N.m", "external hinge torque on theta_z of the mode (added to the laws')"),
    ("step", "s", "the plant's step: Co-Simulation RK4 step (unless cs_step), Model Exchange "
     "law-update period, and the suppression spring-damper's stiffness (omega = 0.5/step)"),
    ("ratio_", "1", "damping ratio gamma of the mode's damping law (< 0: from the tank's "
     "damping correlation)"),
    ("c_theta_", "N.m.s/rad", "fixed extra hinge damping of the mode (added to the law's)"),
    ("auto_below", "m/s2", "automatic suppression: suppress below this axial acceleration"),
    ("auto_above", "m/s2", "automatic suppression: release above this axial acceleration"),
    ("auto_", "1", "automatic suppression of the tank on low axial acceleration"),
    ("com_override_on_", "1", "use com_override of the tank while it is suppressed"),
    ("com_override_", "m", "liquid CoM height above the tank bottom while the tank is "
     "suppressed (with com_override_on_<tank> = 1)"),
    ("restart_theta_y_", "rad", "theta_y given to the mode when a suppression request ends"),
    ("restart_theta_z_", "rad", "theta_z given to the mode when a suppression request ends"),
    ("restart_dtheta_y_", "rad/s", "dtheta_y given to the mode when a suppression request "
     "ends"),
    ("restart_dtheta_z_", "rad/s", "dtheta_z given to the mode when a suppression request "
     "ends"),
    ("angle_bound", "rad", "monitor: slosh angle bound"),
    ("low_accel", "m/s2", "monitor: axial acceleration below which unsuppressed slosh is "
     "outside the model's validity"),
    ("damping_law", "1", "hinge damping law: 1 rod (default: the torque against the rod's "
     "rate relative to the tank, the same in both pendulum charts), 0 joint (on both angle "
     "rates of the chart in use)"),
    ("fill_", "1", "fill fraction of the tank (propellant mass / capacity)"),
    ("mdot_", "kg/s", "rate of change dm/dt of the tank's propellant mass (negative while "
     "it drains)"),
    ("F_thrust_S_", "N", "total thrust force, F_S components"),
    ("T_thrust_S_", "N.m", "total thrust torque about the F_S origin, F_S components"),
    ("thrust_total", "N", "magnitude of the total thrust force"),
    ("flameout_", "1", "flame-out of the propulsor (true: its feed ran dry; it stays out)"),
    ("t_flameout_", "s", "time of the propulsor's flame-out (0 before)"),
    ("suppressed_", "1", "the tank's slosh is suppressed (true) or free (false)"),
    ("omega_slosh_", "rad/s", "natural frequency sqrt(a_x / l) of the mode"),
    ("y_c_theta_", "N.m.s/rad", "hinge damping the mode sees (law + fixed + suppression)"),
    ("gamma_", "1", "damping ratio the mode's law uses"),
    ("max_psi_", "rad", "monitor: largest slosh angle psi so far"),
    ("t_max_psi_", "s", "monitor: time of the largest slosh angle"),
    ("time_beyond_", "s", "monitor: time with psi beyond angle_bound"),
    ("low_accel_time_", "s", "monitor: time unsuppressed below low_accel"),
    ("max_theta_z_", "rad", "monitor: largest |theta_z| so far"),
    ("chart_", "1", "pendulum chart (0/1) of the mode's angle states"),
    ("chart_switches_", "1", "monitor: the mode's chart switches so far"),
]
_PLANT_TEXT.sort(key=lambda e: -len(e[0]))

NOMINAL_SMALL = 1e-3  # rad, rad/s: nominal of pendulum states and body rates (tolerances)

# command inputs: piecewise constant (discrete, they change at events); loads are continuous
_DISCRETE_INPUTS = ("throttle_", "tvc_y_", "tvc_z_", "level_", "suppress_")


class PlantFmuError(RuntimeError):
    """The plant FMU cannot be rendered (no plant in the model folder, stale files)."""


def _text(name: str, plant_name: str | None = None) -> tuple[str, str]:
    """(unit, description) of an FMU variable name; plant_name: the plant's name for it
    (without the y_ prefix of an output named like a state or a setting)."""
    for cand in (name, plant_name or name):
        for prefix, unit, desc in _PLANT_TEXT:
            if cand.startswith(prefix):
                return unit, desc
    return describe(plant_name or name)


def _r(v: float) -> str:
    return repr(float(v))


# FMI types and variabilities beyond Real/continuous (docs/fmu.md, "Variables"): flags are
# Boolean, counters and law selectors Integer; event-only signals (held between the plant's
# law updates) are discrete. Settings: Boolean auto_<tank> (law tanks) and com_override_on_*.
_BOOLEAN_OUT = ("flameout_", "suppressed_")
_INTEGER_OUT = ("chart_",)  # chart_<mode>, chart_switches_<mode>
_DISCRETE_OUT = ("t_flameout_", "gamma_", "y_c_theta_", "max_psi_", "t_max_psi_",
                 "time_beyond_", "low_accel_time_", "max_theta_z_")
# outputs of the state alone (no direct feedthrough of any input; tested in
# test_fmu_conformance.py). Not the velocities, momenta and KE: a draining tank's pendulum
# length changes at a rate set by the commanded flow.
_STATE_ONLY_OUT = ("m_total", "com_S_", "r_bob_S_", "y_theta_", "y_m_liq_", "fill_")


def _fmi_type(kind: str, name: str, law_tanks: list[str]) -> str:
    if kind == "u" and name.startswith("suppress_"):
        return "Boolean"
    if kind == "co" or (kind == "s" and name in {f"auto_{t}" for t in law_tanks}):
        return "Boolean"
    if kind == "s" and name == "damping_law":
        return "Integer"
    if kind == "y" and name.startswith(_BOOLEAN_OUT):
        return "Boolean"
    if kind == "y" and name.startswith(_INTEGER_OUT):
        return "Integer"
    return "Real"


def _start(ftype: str, v: float) -> str:
    if ftype == "Boolean":
        return "true" if v != 0.0 else "false"
    if ftype == "Integer":
        return str(int(v))
    return _r(v)


def _c_rows(c_text: str, struct: str) -> list[tuple[list[float], str]]:
    """The rows of a generated `static const struct <struct> NAME[...] = {...};` table: the
    numbers of each row and its trailing comment (the propulsor's name)."""
    m = re.search(rf"static const struct {struct} \w+\[\w+\] = \{{\n(.*?)\n\}};", c_text, re.S)
    if m is None:
        raise PlantFmuError(f"plant C: no {struct} table (stale files? regenerate)")
    rows = []
    for line in m.group(1).splitlines():
        body, _, comment = line.partition("/*")
        nums = [float(v) for v in re.findall(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", body)]
        rows.append((nums, comment.replace("*/", "").strip()))
    return rows


def _propulsion_text(c_text: str) -> dict[str, str]:
    """Descriptions of the command inputs from the plant's own propulsion tables (PROPS,
    UNITS in <name>_plant.c): each engine's throttle rule with its numbers, each cluster
    thruster's mounting point and direction in F_S."""
    props = _c_rows(c_text, "prop_row")
    units = _c_rows(c_text, "unit_row")
    out: dict[str, str] = {}

    def rule(thrust: float, lo: float, hi: float, what: str) -> str:
        if lo > 0.0:
            return (f"{what}: fraction of full thrust {thrust:g} N; off below {0.5 * lo:g} "
                    f"(half the minimum throttle), from there to {lo:g} raised to {lo:g}, "
                    f"clamped to {hi:g} above")
        return f"{what}: fraction of full thrust {thrust:g} N; off at 0 or below, clamped to {hi:g}"

    for nums, pname in props:
        kind, unit0, n_unit, thrust, _isp, lo, hi, gimbal = nums[:8]
        if kind == 0:
            out[f"throttle_{pname}"] = rule(thrust, lo, hi, f"throttle of engine {pname}")
            if gimbal > 0.0:
                deg = math.degrees(gimbal)
                out[f"tvc_y_{pname}"] = (f"TVC angle of engine {pname}: rotation of its thrust "
                                         f"direction about F_S y (applied first), clamped to "
                                         f"+-{deg:g} deg")
                out[f"tvc_z_{pname}"] = (f"TVC angle of engine {pname}: rotation about F_S z "
                                         f"(applied after tvc_y), clamped to +-{deg:g} deg")
            continue
        for i in range(int(n_unit)):
            (d, r) = (units[int(unit0) + i][0][:3], units[int(unit0) + i][0][3:6])
            vec = ", ".join(f"{v:g}" for v in d)
            pos = ", ".join(f"{v:g}" for v in r)
            out[f"level_{pname}_{i + 1}"] = rule(
                thrust, lo, hi, f"level of thruster {i + 1} of cluster {pname} at "
                f"r = ({pos}) m in F_S, thrust along ({vec}) in F_S")
    return out


def _mass_word(tank: dict) -> str:
    """'liquid' for a liquid, 'gas' for a gas (a fluid without surface tension)."""
    try:
        return "gas" if fluids.fluid(str(tank.get("fluid", ""))).surface_tension is None \
            else "liquid"
    except KeyError:
        return "liquid"


def _plant_facts(model_dir: Path) -> tuple[dict, dict, str, str]:
    path = model_dir / "manifest.json"
    if not path.is_file():
        raise PlantFmuError(f"{model_dir}: no manifest.json (run `python -m generator build`)")
    man = json.loads(path.read_text())
    name = man["name"]
    if "plant" not in man:
        raise PlantFmuError(f"{model_dir}: generated before the plant existed; regenerate it "
                            "with `python -m generator build --force`")
    h_path = model_dir / f"{name}_plant.h"
    c_path = model_dir / f"{name}_plant.c"
    for p in (h_path, c_path, model_dir / f"{name}_model.h", model_dir / f"{name}_model.c"):
        if not p.is_file():
            raise PlantFmuError(f"{p}: missing; regenerate with `python -m generator build`")
    return man, man["plant"], h_path.read_text(), c_path.read_text()


def render_plant(model_dir: Path, units: dict, base_order: tuple,
                 hinge_torques: bool = False, fmi_version: int = 2) -> tuple[str, dict, str]:
    """(name, {file in sources/: text}, modelDescription.xml) of the plant FMU.
    hinge_torques: export the expert inputs tau_y/z_ext_<mode> (else held at 0);
    fmi_version 2 or 3 (FMI 3.0: templates/fmi/plant_fmu3.c.j2 over the FMI 2.0 layer)."""
    if fmi_version not in (2, 3):
        raise PlantFmuError(f"FMI version {fmi_version}: expected 2 or 3")
    model_dir = Path(model_dir)
    man, plant, h_text, c_text = _plant_facts(model_dir)
    name = man["name"]
    z, u, s, y = (list(plant[k]) for k in ("states", "inputs", "settings", "outputs"))
    nx = len(man["states"])
    tanks = [t["name"] for t in man["tanks"]]
    law_tanks = list(plant["law_tanks"])
    z0, s0 = _plant_defaults(model_dir, name, len(z), len(s))
    m_init = z0[nx:]
    if z[:nx] != list(man["states"]) or z[nx:] != [f"m_liq_{t}" for t in tanks]:
        raise PlantFmuError(f"{model_dir}: plant states differ from the model's")
    commands = _propulsion_text(c_text)
    word = {t["name"]: _mass_word(t) for t in man["tanks"]}
    owners = [(f"{t['name']}_{i + 1}", "mode") for t in man["tanks"]
              for i in range(t["n_modes"])]
    owners += [(t, "tank") for t in tanks]
    owners += [(row[1], "propulsor") for row in _c_rows(c_text, "prop_row")]
    owners.sort(key=lambda o: -len(o[0]))  # BOT1_1 before BOT1

    def of(n: str, desc: str) -> str:
        """The description with what the variable belongs to (the plant's own names)."""
        for tag, what in owners:
            if (n.endswith(f"_{tag}") or f"_{tag}_" in n) and f" {tag}" not in desc:
                return f"{desc} ({what} {tag})"
        return desc

    variables: list[dict] = []

    def add(kind: str, fmi_name: str, causality: str, variability: str, initial, start,
            unit: str, desc: str, **extra) -> dict:
        ftype = _fmi_type(kind, fmi_name, law_tanks)
        desc = of(fmi_name, desc)
        if ftype != "Real" and variability == "continuous":
            variability = "discrete"
        v = {"kind": kind, "name": fmi_name, "vr": len(variables), "index": len(variables) + 1,
             "causality": causality, "variability": variability, "initial": initial,
             "start": start, "unit": unit if ftype == "Real" else None, "description": desc,
             "derivative": None, "type": ftype, "nominal": None, "dependencies": None,
             **extra}
        variables.append(v)
        return v

    x0 = man["initial_state"]
    for i, n in enumerate(z):
        if i < nx:
            unit, desc = describe(n)
            v = add("z", n, "output", "continuous", "exact", _r(x0[i]), unit, desc)
        else:
            t = n[6:]
            v = add("z", n, "output", "continuous", "calculated", None, "kg",
                    f"{word[t]} mass in tank {t} (starts at m0_liq_{t})")
        v["nominal"] = _r(_nominal(n))
        v["dependencies"] = str(v["index"])
    der_unit = {"m": "m/s", "1": "1/s", "m/s": "m/s2", "rad": "rad/s", "rad/s": "rad/s2",
                "kg": "kg/s"}
    for i, n in enumerate(z):
        unit = variables[i]["unit"]
        add("dz", f"der({n})", "local", "continuous", "calculated", None, der_unit[unit],
            f"time derivative of {n}", derivative=i + 1)
    u_plant = []
    for j, n in enumerate(u):
        if n.startswith(("tau_y_ext_", "tau_z_ext_")) and not hinge_torques:
            continue
        unit, desc = _text(n)
        desc = commands.get(n, desc)
        disc = n.startswith(_DISCRETE_INPUTS)
        ftype = _fmi_type("u", n, law_tanks)
        add("u", n, "input", "discrete" if disc else "continuous", None, _start(ftype, 0.0),
            unit, desc)
        u_plant.append(j)
    ratio_idx, co_idx = [], []
    for i, (n, v) in enumerate(zip(s, s0, strict=True)):
        unit, desc = _text(n)
        if n.startswith("ratio_"):
            ratio_idx.append(i)
            v = -1.0 if math.isnan(v) else v
        elif n.startswith("com_override_"):
            co_idx.append(i)
            v = 0.0 if math.isnan(v) else v
        add("s", n, "parameter", "fixed" if n == "step" else "tunable", "exact",
            _start(_fmi_type("s", n, law_tanks), v), unit, desc)
    for i, lt in zip(co_idx, law_tanks, strict=True):
        on = 0.0 if math.isnan(s0[i]) else 1.0
        add("co", f"com_override_on_{lt}", "parameter", "tunable", "exact",
            _start("Boolean", on), "1", _text(f"com_override_on_{lt}")[1])
    for t, m0 in zip(tanks, m_init, strict=True):
        add("m0", f"m0_liq_{t}", "parameter", "fixed", "exact", _r(m0), "kg",
            f"initial {word[t]} mass of tank {t}")
    add("mu", "mu_gravity", "parameter", "fixed", "exact", "0.0", "m3/s2",
        "gravitational parameter of a point-mass central body at the N origin: g_N = "
        "-mu r_SN_N / |r_SN_N|^3 at the F_S origin, evaluated at every integration stage "
        "(0: none; added to the g_N inputs)")
    add("cs", "cs_step", "parameter", "fixed", "exact", "0.0", "s",
        "Co-Simulation: inner RK4 step (0: the plant's step); each communication step is "
        "divided into ceil(H / cs_step) steps")
    taken = {v["name"] for v in variables}
    state_idx = " ".join(str(v["index"]) for v in variables if v["kind"] == "z")
    for n in y:
        fmi_name = f"y_{n}" if n in taken else n
        unit, desc = _text(fmi_name, n)
        if n.startswith("m_liq_") and n[6:] in word:
            desc = f"{word[n[6:]]} mass in the tank"
        disc = fmi_name.startswith(_DISCRETE_OUT)
        v = add("y", fmi_name, "output", "discrete" if disc else "continuous", "calculated",
                None, unit, desc)
        if fmi_name.startswith(_STATE_ONLY_OUT):
            v["dependencies"] = state_idx
    names = [v["name"] for v in variables]
    if len(set(names)) != len(names):
        raise PlantFmuError(f"{name}: duplicate FMI variable names")

    by_kind: dict[str, list[dict]] = {}
    for v in variables:
        by_kind.setdefault(v["kind"], []).append(v)
    used_units = sorted({v["unit"] for v in variables if v["unit"] is not None})
    unit_defs = []
    for un in used_units:
        if un not in units:
            raise PlantFmuError(f"unit {un!r} has no base-unit definition")
        unit_defs.append({"name": un, "base": [(k, units[un][k]) for k in base_order
                                               if k in units[un]]})
    def to_vr(deps: str | None) -> str | None:
        return None if deps is None else " ".join(str(int(i) - 1) for i in deps.split())

    outputs = [{"index": v["index"], "dependencies": v["dependencies"],
                "dependencies_vr": to_vr(v["dependencies"])}
               for v in by_kind["z"] + by_kind["y"]]
    indicators = [{"name": f"indicator_{t}", "vr": len(variables) + k,
                   "description": f"event indicator of tank {t}: its {word[t]} mass while it "
                   "drains (a zero crossing: it ran dry), else 1"}
                  for k, t in enumerate(tanks)]
    initial_unknowns = [{"index": v["index"]} for v in variables
                        if v["causality"] in ("output", "local") and v["initial"] == "calculated"]
    type_code = {"Real": 0, "Integer": 1, "Boolean": 2}
    ctx = {
        "name": name, "NAME": name.upper(), "generator_version": __version__,
        "vehicle_sha256": man.get("vehicle_sha256", ""),
        "description": f"{name}: the whole vehicle as one plant (propulsion, draining tanks, "
                       f"slosh laws, monitor; {len(tanks)} tanks, "
                       f"{man['sizes']['n_modes']} pendula), generated by slosh from "
                       f"{man.get('source', name)}",
        "variables": variables, "units": unit_defs, "outputs": outputs,
        "derivatives": [{"index": v["index"]} for v in by_kind["dz"]],
        "initial_unknowns": initial_unknowns,
        "n_z": len(z), "n_x": nx, "n_t": len(tanks), "n_lt": len(law_tanks),
        "n_u_fmi": len(u_plant), "u_plant": u_plant,
        "vr_types": [type_code[v["type"]] for v in variables],
        "ratio_idx": ratio_idx, "co_idx": co_idx,
        "s_names": s, "u_names": u, "z_names": z, "y_fmi": [v["name"] for v in by_kind["y"]],
        "m_init": [_r(v) for v in m_init],
        "z_nominal": [_r(_nominal(n)) for n in z],
        "source_files": ["fmu.c", f"{name}_plant.c", f"{name}_model.c"],
        "plant_sha256": plant.get("sha256", ""),
        "fmi3": fmi_version == 3, "indicators": indicators,
    }
    model_c = (model_dir / f"{name}_model.c").read_text()
    model_h = (model_dir / f"{name}_model.h").read_text()
    ctx["guid"] = guid((c_text, h_text, model_c, model_h, json.dumps(ctx, sort_keys=True)))
    c_env, x_env = environment(False), environment(True)
    layer, md = (("plant_fmu3.c.j2", "plant_modelDescription3.xml.j2") if fmi_version == 3
                 else ("plant_fmu.c.j2", "plant_modelDescription.xml.j2"))
    sources = {
        "fmu.c": c_env.get_template(layer).render(**ctx),
        f"{name}_plant.c": c_text, f"{name}_plant.h": h_text,
        f"{name}_model.c": model_c, f"{name}_model.h": model_h,
    }
    if fmi_version == 3:
        sources["buildDescription.xml"] = x_env.get_template(
            "plant_buildDescription3.xml.j2").render(**ctx)
    xml = x_env.get_template(md).render(**ctx)
    return name, sources, xml


def _nominal(state: str) -> float:
    """Nominal of a state (scales an importer's absolute tolerances): pendulum angles and
    rates and body rates are small, 1e-3 (rad, rad/s); 1 elsewhere."""
    return NOMINAL_SMALL if state.startswith(("theta_", "dtheta_", "omega_")) else 1.0


def _plant_defaults(model_dir: Path, name: str, nz: int, ns: int) -> tuple[list[float],
                                                                          list[float]]:
    """<name>_plant_default_state() and _default_settings() (NaN: none), asked from a small
    compiled program: the generated plant is the one source of these values."""
    import os
    import shutil
    import subprocess
    import tempfile

    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise PlantFmuError(f"C compiler {cc!r} not found (set CC)")
    prog = (f'#include <stdio.h>\n#include "{name}_plant.h"\nint main(void) {{\n'
            f"    double z[{nz}], s[{ns}]; int i;\n"
            f"    {name}_plant_default_state(z);\n"
            f"    {name}_plant_default_settings(s);\n"
            f"    for (i = 0; i < {nz}; ++i) printf(\"%.17g\\n\", z[i]);\n"
            f"    for (i = 0; i < {ns}; ++i) printf(\"%.17g\\n\", s[i]);\n"
            "    return 0;\n}\n")
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "ask.c"
        src.write_text(prog)
        exe = Path(tmp) / "ask"
        res = subprocess.run([cc, "-std=c99", "-O0", f"-I{model_dir}", "-o", str(exe), str(src),
                              str(model_dir / f"{name}_plant.c"),
                              str(model_dir / f"{name}_model.c"), "-lm"],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise PlantFmuError(f"compiling {name}_plant.c failed:\n{res.stderr}")
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    vals = [float(v) for v in out.split()]  # float("nan") reads printf's nan
    if len(vals) != nz + ns:
        raise PlantFmuError(f"{name}_plant: {len(vals)} default values, expected {nz + ns}")
    return vals[:nz], vals[nz:]

