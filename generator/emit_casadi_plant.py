"""The whole vehicle as one CasADi function, from the plant context the C plant is rendered
from (generator/plant.py): <name>_plant_xdot.casadi, (z, u, p) -> dz/dt.

  z  the plant state of <name>_plant.h: the model state x, then the liquid mass of every tank
  u  the plant inputs, the names and order of <name>_plant.h (X_PLANT_U_*)
  p  the model parameters that no tank table writes, then the laws' parameters (below)

dz/dt is what <name>_plant_derivatives returns, with the C plant's discrete state made explicit:
the laws (generator/plant_laws.py), the packed tank tables (generator/table_eval.py: piecewise
polynomials of the very arrays the C bakes, and the smooth-wall correlation), the feeds, thrust
and TVC, the model's xdot (the generated <name>_xdot_chart). Laws' parameters, with defaults:

  step                   [s] the step the suppression's stiffness is set for (DEFAULT_STEP)
  ratio_<mode>           damping ratio; < 0: the tank's smooth-wall correlation at (a_x, m)
                         (default: the vehicle file's ratio, else -1)
  c_theta_<mode>         [N m s/rad] constant damping added (0)
  laws_held              0: the settling acceleration a_x of every tank and the hold torques of
                         suppressed pendula are live, from the model's outputs at (z, u) with
                         the external hinge torques only and without the CoM override (what
                         a C plant initialised at (z, u) reads at its first update) (default);
                         1: the C plant's step-start values, the next parameters
  a_axial_<tank>         [m/s2] a_x the laws read when laws_held (0)
  tau_hold_{y,z}_<mode>  [N m] hold torques when laws_held (0)
  suppressed_<tank>      1: suppressed besides the input request and an empty tank (the
                         automatic hysteresis's or a window's state) (0)
  com_override_on_<tank>, com_override_<tank> [m]: the CoM override while suppressed (0, 0)
  chart_<mode>           the pendulum chart of the mode's angles (0)
  flameout_<propulsor>   1: flamed out (the C's latch); a feed without liquid also gives 0 (0)
  damping_law            1 "rod", 0 "joint" (DEFAULT_DAMPING_LAW)

The C plant's Taylor expansion of the tables between refreshes is not reproduced: this
function evaluates the tables at z's masses (the C's values at a fresh expansion).
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca

from slosh.generator import plant_laws as L
from slosh.generator.layout import build_layout, initial_state, nominal_parameters
from slosh.generator.plant import (
    DAMPING_LAWS,
    DEFAULT_DAMPING_LAW,
    DEFAULT_STEP,
    EMPTY,
    MODE_MASS_FLOOR,
    default_settings,
)
from slosh.generator.spec import VehicleSpec
from slosh.generator.table_eval import Table, correlation_damping, table_eval

__all__ = ["FILE_SUFFIX", "build_plant_function", "parameters", "write_plant_function"]

FILE_SUFFIX = "_plant_xdot.casadi"
OUTPUTS_SUFFIX = "_plant_outputs.casadi"
OPS = L.CASADI
KIND = {0: "propellant", 1: "oxidizer", 2: "fuel"}


def _f(v) -> float:
    return float(v)


def parameters(spec: VehicleSpec, pctx: dict) -> tuple[list[str], list[float], list[int]]:
    """(names, nominal values, model p index or -1) of the function's parameter vector."""
    lay = build_layout(spec)
    written = {s["dst"] for s in pctx["slots"]} | {r["d1"] for r in pctx["rates"]}
    written |= {r["d2"] for r in pctx["rates"]} | {z["dst"] for z in pctx["izz"]}
    nominal = nominal_parameters(spec)
    names, values, index = [], [], []
    for i, n in enumerate(lay.params):
        if i not in written:
            names.append(n)
            values.append(float(nominal[i]))
            index.append(i)
    tags = [m["tag"] for m in pctx["modes"]]
    lts = [t["name"] for t in pctx["ltanks"]]
    settings = default_settings(spec)
    laws: list[tuple[str, float]] = [("step", DEFAULT_STEP)]
    for j, tag in enumerate(tags):
        r = settings[1 + j]
        laws.append((f"ratio_{tag}", -1.0 if math.isnan(r) else r))
    laws += [(f"c_theta_{t}", 0.0) for t in tags]
    laws.append(("laws_held", 0.0))
    laws += [(f"a_axial_{n}", 0.0) for n in lts]
    for t in tags:
        laws += [(f"tau_hold_y_{t}", 0.0), (f"tau_hold_z_{t}", 0.0)]
    laws += [(f"suppressed_{n}", 0.0) for n in lts]
    for n in lts:
        laws += [(f"com_override_on_{n}", 0.0), (f"com_override_{n}", 0.0)]
    laws += [(f"chart_{t}", 0.0) for t in tags]
    laws += [(f"flameout_{p['name']}", 0.0) for p in pctx["props"]]
    laws.append(("damping_law", float(DAMPING_LAWS.index(DEFAULT_DAMPING_LAW))))
    for n, v in laws:
        names.append(n)
        values.append(float(v))
        index.append(-1)
    return names, values, index


def build_plant_function(spec: VehicleSpec, pctx: dict, xdot_chart: ca.Function,
                         outputs_chart: ca.Function, debug: dict | None = None
                         ) -> tuple[dict[str, ca.Function], dict]:
    """The plant's derivatives ("xdot": (z, u, p) -> zdot) and outputs ("outputs": (z, u, p)
    -> y: the model's outputs, thrust, flows, suppression, the laws' a_x, damping ratios,
    damping coefficients C_theta (+ the suppression's) and hold torques), each an MX
    composition of SX stages, and their manifest entry (names, defaults)."""
    lay = build_layout(spec)
    nx, nm, nt = pctx["nx"], pctx["nm"], pctx["nt"]
    z_names, u_names = pctx["z_names"], pctx["u_names"]
    p_names, p_values, p_model_index = parameters(spec, pctx)
    z = ca.SX.sym("z", len(z_names))
    u = ca.SX.sym("u", len(u_names))
    p = ca.SX.sym("p", len(p_names))
    ui = {n: u[i] for i, n in enumerate(u_names)}
    pi = {n: p[i] for i, n in enumerate(p_names)}
    x = [z[i] for i in range(nx)]
    m = [z[nx + k] for k in range(nt)]

    # propulsion: levels, flame-out (latched or a feed without liquid), force and torque
    props, units = pctx["props"], pctx["units"]
    branches, btanks = pctx["branches"], pctx["branch_tanks"]

    def draining(b: dict) -> list:
        """Per tank of a series branch: 1 if it is the one drained (first holding liquid)."""
        out, before = [], 0
        for i in range(b["tank0"], b["tank0"] + b["n_tank"]):
            has = L.holds_liquid(m[btanks[i]])
            out.append((btanks[i], ca.if_else(before, 0, has)))
            before = ca.if_else(before, 1, has)
        return out

    feeds = []
    for f in pctx["feeds"]:
        brs = [draining(branches[b]) for b in range(f["branch0"], f["branch0"] + f["n_branch"])]
        any_b = [sum(w for _, w in br) for br in brs]
        feeds.append((f, brs, any_b))
    levels: list[list] = []
    for pr, ps in enumerate(props):
        dry = 0
        for f, _, any_b in feeds:
            if f["prop"] == pr:
                dry = ca.if_else(dry, 1, sum(any_b) == 0)
        out = ca.if_else(pi[f"flameout_{ps['name']}"] >= 0.5, 1, dry)
        lo, hi = _f(ps["lo"]), _f(ps["hi"])
        if ps["kind"] == 0:
            cmd = [ui[f"throttle_{ps['name']}"]]
        else:
            cmd = [ui[f"level_{ps['name']}_{i + 1}"] for i in range(ps["n_unit"])]
        levels.append([L.unit_level(c, lo, hi, out, OPS) for c in cmd])
    F, T = [0.0] * 3, [0.0] * 3
    for pr, ps in enumerate(props):
        for jj, level in enumerate(levels[pr]):
            un = units[ps["unit0"] + jj]
            d = [_f(v) for v in un["dir"]]
            r = [_f(v) for v in un["pos"]]
            if ps["tvc"] >= 0:
                lim = _f(ps["gimbal"])
                ay = L.clip_gimbal(ui[f"tvc_y_{ps['name']}"], lim, OPS)
                az = L.clip_gimbal(ui[f"tvc_z_{ps['name']}"], lim, OPS)
                d = list(L.rotate_direction(d, ay, az, OPS))
            f = [level * _f(ps["thrust"]) * d[c] for c in range(3)]
            F = [F[c] + f[c] for c in range(3)]
            t = L.cross(r, f)
            T = [T[c] + t[c] for c in range(3)]

    # mass flows
    mdot = [0.0] * nt
    for f, brs, any_b in feeds:
        ps = props[f["prop"]]
        total = L.total_flow(sum(levels[f["prop"]][1:], levels[f["prop"]][0]),
                             _f(ps["thrust"]), _f(ps["isp"]))
        share = L.feed_share(KIND[f["kind"]], total, _f(ps["mr"]))
        active = ca.fmax(sum(any_b), 1)
        for br in brs:
            for k, w in br:
                mdot[k] = mdot[k] - ca.if_else(w, share / active, 0.0)

    # parameters of the model at the masses (clipped at zero), rates with the flows
    p_model = [0.0] * len(lay.params)
    for j, idx in enumerate(p_model_index):
        if idx >= 0:
            p_model[idx] = p[j]
    tables = [Table(tb["ti"], [float(v) for v in tb["td"]]) for tb in pctx["tables"]]
    table_fns = [_table_functions(tb) for tb in tables]  # built once, called per tank
    tab_syms: list = []
    tab_of: list[tuple[int, int]] = []  # (tank, table) per table symbol
    slots = pctx["slots"]
    values = [None] * len(slots)
    d1s = [None] * len(slots)
    d2s = [None] * len(slots)
    for k, tt in enumerate(pctx["tank_table"]):
        if tt["table"] < 0:
            continue
        nv = 3 + 3 * tables[tt["table"]].n
        sym = ca.SX.sym(f"table_{k}", 3 * nv)  # the table function's values at m_k
        tab_syms.append(sym)
        tab_of.append((k, tt["table"]))
        v, d1, d2 = ([sym[i * nv + j] for j in range(nv)] for i in range(3))
        for j in range(len(v)):
            values[tt["slot0"] + j], d1s[tt["slot0"] + j], d2s[tt["slot0"] + j] = v[j], d1[j], d2[j]
    for i, s in enumerate(slots):
        if s["is_mass"]:
            low = values[i] < _f(s["floor"])
            values[i] = ca.if_else(low, _f(s["floor"]), values[i])
            d1s[i] = ca.if_else(low, 0.0, d1s[i])
            d2s[i] = ca.if_else(low, 0.0, d2s[i])
        p_model[s["dst"]] = values[i]
    for r in pctx["izz"]:
        p_model[r["dst"]] = values[r["src"]]
    for r in pctx["rates"]:
        md = mdot[slots[r["src"]]["tank"]]
        p_model[r["d1"]], p_model[r["d2"]] = L.rate_terms(d1s[r["src"]], d2s[r["src"]], md)
    p_laws = list(p_model)  # what the laws read: without the CoM override

    # suppression flags and the CoM override
    modes, ltanks = pctx["modes"], pctx["ltanks"]
    caps = [_f(c) for c in pctx["caps"]]
    suppressed = []
    for lt in ltanks:
        k = lt["tank"]
        on = ui[f"suppress_{lt['name']}"] >= 0.5
        if pctx["tank_table"][k]["table"] >= 0:
            on = ca.if_else(on, 1, m[k] <= MODE_MASS_FLOOR * 10 * caps[k])
        on = ca.if_else(on, 1, pi[f"suppressed_{lt['name']}"] >= 0.5)
        suppressed.append(on)
    for li, lt in enumerate(ltanks):
        ms = [md for md in modes if md["ltank"] == li]
        m_liq, shift = L.com_shift(p_model[lt["i_m0"]], p_model[lt["i_h0"]],
                                   [(p_model[md["i_m"]], p_model[md["i_l"]], p_model[md["i_h"]])
                                    for md in ms], pi[f"com_override_{lt['name']}"])
        use = (pi[f"com_override_on_{lt['name']}"] >= 0.5) * suppressed[li] * (m_liq > 0.0)
        shift = ca.if_else(use, shift, 0.0)
        p_model[lt["i_h0"]] = p_model[lt["i_h0"]] + shift
        for md in ms:
            p_model[md["i_h"]] = p_model[md["i_h"]] + shift

    # the model's inputs: thrust and external loads; hinges: the laws, then external torques
    u_model = [0.0] * len(lay.inputs)
    for c, axis in enumerate("xyz"):
        u_model[c] = F[c] + ui[f"F_ext_S_{axis}"]
        u_model[3 + c] = T[c] + ui[f"T_ext_S_{axis}"]
        u_model[6 + c] = ui[f"g_N_{axis}"]
    chart = ca.vertcat(*[pi[f"chart_{md['tag']}"] for md in modes]) if modes else ca.SX(0, 1)
    xv = ca.vertcat(*x)
    pv_model = ca.vertcat(*p_model)
    step = pi["step"]
    coeffs = []
    for md in modes:
        mass, length = p_laws[md["i_m"]], p_laws[md["i_l"]]
        k_s, c_s = L.suppression_coefficients(mass, length, step)
        sup = suppressed[md["ltank"]]
        coeffs.append((ca.if_else(sup, k_s, 0.0), ca.if_else(sup, c_s, 0.0)))
    rod = pi["damping_law"] >= 0.5

    def torques(c_theta: list, hold: list) -> list:
        out = list(u_model)
        for j, md in enumerate(modes):
            tag = md["tag"]
            k_s, c_s = coeffs[j]
            ty, tz = x[md["theta"][0]], x[md["theta"][1]]
            ry, rz = x[md["rate"][0]], x[md["rate"][1]]
            out[md["tau"][0]], out[md["tau"][1]] = L.hinge_torques(
                c_theta[j] + c_s, k_s, ty, tz, ry, rz, hold[j][0], hold[j][1],
                ui[f"tau_y_ext_{tag}"], ui[f"tau_z_ext_{tag}"], rod, OPS)
        return out

    held = pi["laws_held"] >= 0.5 if modes else None
    if modes:
        # live accelerations: the model's outputs with the external hinge torques only
        u_ext = list(u_model)
        for md in modes:
            u_ext[md["tau"][0]] = ui[f"tau_y_ext_{md['tag']}"]
            u_ext[md["tau"][1]] = ui[f"tau_z_ext_{md['tag']}"]
        # and the parameters without the CoM override (as the C's evaluation before the
        # suppression it applies to)
        y_live = outputs_chart(xv, ca.vertcat(*u_ext), ca.vertcat(*p_laws), chart)
        a_expr = [ca.if_else(held, pi[f"a_axial_{lt['name']}"], y_live[lt["accel_y"]])
                  for lt in ltanks]
        live_expr = ca.vertcat(*[ca.fmax(a, 0.0) for a in a_expr],
                               *[y_live[i] for i in pctx["i_f"]],
                               *[y_live[i] for i in pctx["i_dw"]])
        live_sym = ca.SX.sym("live", live_expr.numel())  # stage 1's values
        nl = len(ltanks)
        a_lt = [live_sym[i] for i in range(nl)]
        f_S = [live_sym[nl + i] for i in range(3)]
        dw = [live_sym[nl + 3 + i] for i in range(3)]
    c_theta, hold, gammas = [], [], []
    corr_of: dict[int, object] = {}
    corr_args: list[tuple[int, int, int]] = []  # (tank, table, law tank) per correlation
    for md in modes:
        tag, k = md["tag"], md["tank"]
        sup = suppressed[md["ltank"]]
        mass, length, hinge = p_laws[md["i_m"]], p_laws[md["i_l"]], p_laws[md["i_h"]]
        a = a_lt[md["ltank"]]
        ratio = pi[f"ratio_{tag}"]
        tt = pctx["tank_table"][k]["table"]
        if tt >= 0 and k not in corr_of:  # one ratio per tank (every mode uses it)
            corr_of[k] = ca.SX.sym(f"gamma_{k}")
            corr_args.append((k, tt, md["ltank"]))
        corr = corr_of.get(k, 0.0)
        gamma = ca.if_else(ratio >= 0.0, ratio, corr)
        gammas.append(gamma)
        c_law = L.damping_coefficient(gamma, mass, length, a, OPS) + pi[f"c_theta_{tag}"]
        c_theta.append(ca.if_else(sup, 0.0, c_law))
        fr = pctx["frames"][k]
        live = L.hold_torques(mass, length, hinge, [_f(v) for v in fr["r"]],
                              [_f(v) for v in fr["C"]], x[10:13], f_S, dw,
                              pi[f"chart_{tag}"] >= 0.5, OPS)
        hy = ca.if_else(held, pi[f"tau_hold_y_{tag}"], live[0])
        hz = ca.if_else(held, pi[f"tau_hold_z_{tag}"], live[1])
        hold.append((ca.if_else(sup, hy, 0.0), ca.if_else(sup, hz, 0.0)))
    uv = ca.vertcat(*torques(c_theta, hold))
    xdot = xdot_chart(xv, uv, pv_model, chart)
    dz = ca.vertcat(xdot, *mdot)
    # outputs: the model's (with the laws' torques) and the laws' quantities
    y_names = list(lay.outputs) + [f"F_thrust_S_{c}" for c in "xyz"]
    y_names += [f"T_thrust_S_{c}" for c in "xyz"] + ["thrust_total"]
    y_names += [f"mdot_{t.name}" for t in spec.tanks]
    y_names += [f"suppressed_{lt['name']}" for lt in ltanks]
    y_names += [f"a_law_{lt['name']}" for lt in ltanks]
    tags = [md["tag"] for md in modes]
    y_names += [f"gamma_{t}" for t in tags] + [f"c_theta_{t}" for t in tags]
    for t in tags:
        y_names += [f"tau_hold_y_{t}", f"tau_hold_z_{t}"]
    y_model = outputs_chart(xv, uv, pv_model, chart)
    y = [y_model[i] for i in range(len(lay.outputs))] + F + T
    y.append(ca.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]))
    y += mdot + suppressed + (a_lt if modes else []) + gammas
    y += [c_theta[j] + coeffs[j][1] for j in range(nm)]
    y += [v for pair in hold for v in pair]
    # The composition, in MX so that every SX stage is stored once: the tank tables (one
    # function per distinct table, called per tank), stage 1 (the laws' live accelerations),
    # the correlations (per table), stage 2 (laws, model: dz/dt and the outputs).
    tabs = ca.vertcat(*tab_syms) if tab_syms else ca.SX(0, 1)
    live_in = live_sym if modes else ca.SX(0, 1)
    gam = ca.vertcat(*[corr_of[k] for k, _, _ in corr_args]) if corr_args else ca.SX(0, 1)
    name = spec.name
    stage1 = ca.Function(f"{name}_plant_live", [z, u, p, tabs],
                         [live_expr if modes else ca.SX(0, 1)])
    stage2 = ca.Function(f"{name}_plant_rates", [z, u, p, tabs, live_in, gam], [dz])
    stage2y = ca.Function(f"{name}_plant_laws", [z, u, p, tabs, live_in, gam],
                          [ca.vertcat(*y)])
    zm, um, pm = ca.MX.sym("z", z.numel()), ca.MX.sym("u", u.numel()), ca.MX.sym("p", p.numel())
    tab_mx = [table_fns[t][0](ca.fmax(zm[nx + k], 0.0)) for k, t in tab_of]
    tabs_mx = ca.vertcat(*[ca.vertcat(*o) for o in tab_mx]) if tab_mx else ca.MX(0, 1)
    live_mx = stage1(zm, um, pm, tabs_mx)
    gam_mx = ca.vertcat(*[table_fns[t][1](live_mx[lt], zm[nx + k]) for k, t, lt in corr_args]) \
        if corr_args else ca.MX(0, 1)
    fn = ca.Function(f"{name}_plant_xdot", [zm, um, pm],
                     [stage2(zm, um, pm, tabs_mx, live_mx, gam_mx)], ["z", "u", "p"], ["zdot"])
    fy = ca.Function(f"{name}_plant_outputs", [zm, um, pm],
                     [stage2y(zm, um, pm, tabs_mx, live_mx, gam_mx)], ["z", "u", "p"], ["y"])
    if debug is not None:  # the intermediate expressions, for tests
        debug.update(locals())
    z0 = list(initial_state(spec)) + [float(v) for v in pctx["initial_masses"]]
    entry = {"file": f"{spec.name}{FILE_SUFFIX}", "outputs_file": f"{spec.name}{OUTPUTS_SUFFIX}",
             "states": list(z_names), "inputs": list(u_names), "params": p_names,
             "outputs": y_names, "p_nominal": p_values, "z0": z0, "empty_kg": EMPTY,
             # instructions of the SX stages one evaluation runs (tables: per call)
             "instructions": {"tables": [f.n_instructions() for f, _ in table_fns],
                              "correlations": [g.n_instructions() for _, g in table_fns],
                              "live": stage1.n_instructions(),
                              "xdot": stage2.n_instructions(),
                              "outputs": stage2y.n_instructions()}}
    return {"xdot": fn, "outputs": fy}, entry


def _table_functions(tb: Table) -> tuple[ca.Function, ca.Function]:
    """SX functions of one packed table: m -> (values, d/dm, d2/dm2) and (a, m) -> the
    smooth-wall correlation's damping ratio."""
    m, a = ca.SX.sym("m"), ca.SX.sym("a")
    v, d1, d2 = table_eval(tb, m, OPS)
    values = ca.Function("table", [m], [ca.vertcat(*v), ca.vertcat(*d1), ca.vertcat(*d2)])
    gamma = ca.Function("correlation", [a, m], [correlation_damping(tb, a, m, OPS)])
    return values, gamma


def write_plant_function(fns: dict[str, ca.Function], out_dir: Path, name: str) -> list[Path]:
    paths = []
    for suffix, fn in ((FILE_SUFFIX, fns["xdot"]), (OUTPUTS_SUFFIX, fns["outputs"])):
        path = out_dir / f"{name}{suffix}"
        fn.save(str(path))
        paths.append(path)
    return paths
