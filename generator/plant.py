"""The whole vehicle as data for the plant templates (templates/c/plant.{h,c}.j2).

`plant_context(spec)` is one plain, JSON-serialisable dictionary per vehicle: the names and
order of the plant's vectors (state, inputs, settings, outputs), the propulsion (engines,
thruster clusters, feeds in series and parallel), the draining tanks' parameter tables packed
for templates/c/tables.h (generator/ctables.py), the slots that map table values into the
model's parameter vector, the modes and the tanks the slosh laws act on, and the runtime
constants of the step loop. The runtime (runtime/core/propellant.py, propulsion.py,
slosh_laws.py, simulate.py) imports the constants from here, so the Python reference loop and
the generated C plant use the same numbers.

Vector layouts (docs/plant.md):
  z  state:    the model state x, then the liquid mass of every tank (m_liq_<tank>)
  u  inputs:   throttle_<engine>; tvc_y_<engine>, tvc_z_<engine> (gimballed engines);
               level_<cluster>_<i>; suppress_<tank> (tanks with modes); F_ext_S_x,y,z,
               T_ext_S_x,y,z, g_N_x,y,z; tau_y_ext_<mode>, tau_z_ext_<mode>
  s  settings: step; ratio_<mode>, c_theta_<mode>; auto_<tank>, auto_below,
               auto_above; com_override_<tank>; restart_{theta,dtheta}_{y,z}_<mode>;
               angle_bound, low_accel, damping_law (0 joint, 1 rod)
  y  outputs:  the model outputs, then liquid masses, fills, mass flows, thrust, flame-out,
               suppression, slosh frequencies, hinge damping, the monitor's figures, the
               pendulum charts and their switches
  g  event indicators: dry_<tank> (liquid mass above empty), auto_<tank> (a_x against the
               automatic suppression's next threshold)
"""

from __future__ import annotations

import hashlib
import json
import math

from slosh.generator import propellant as gp
from slosh.generator.ctables import TD_HEADER, pack_tank
from slosh.generator.layout import build_layout
from slosh.generator.spec import VehicleSpec

# Constants of the step loop: one source for the Python engine and the generated plant.
G0 = 9.80665  # m/s^2, standard gravity in the Isp definition
EMPTY = 1e-9  # kg: below this a tank counts as empty
MODE_MASS_FLOOR = 1e-9  # fraction of the tank capacity kept by an empty tank's pendula
TAYLOR_REFRESH = 1e-3  # relative mass change that renews the step parameters' expansion
GAMMA_REFRESH = (1e-2, 1e-3)  # relative change of a_x, liquid mass that renews a correlation
SUPPRESS_OMEGA_H = 0.5  # omega_s * h of the suppression spring-damper
DEFAULT_ANGLE_BOUND_DEG = 15.0
DEFAULT_LOW_ACCEL = 0.05  # m/s^2
DEFAULT_STEP = 0.01  # s: the suppression stiffness's step when none is set
# hinge damping laws (runtime/core/slosh_laws.py), the setting damping_law their index: "joint"
# (0) damps both angle rates of the chart in use, "rod" (1) the rod's rate relative to the tank
DAMPING_LAWS = ("joint", "rod")
DEFAULT_DAMPING_LAW = "rod"

FEED_KIND = {"propellant": 0, "oxidizer": 1, "fuel": 2}


def _r(v: float) -> str:
    """A C double literal that reads back exactly (NaN/inf never occur in baked data)."""
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"non-finite value {v!r} in the plant data")
    return repr(v)


def law_tanks(spec: VehicleSpec) -> list[str]:
    """The tanks the slosh laws act on (those with modes), sorted by name: the order of the
    Python loop's suppression flags (runtime/core/slosh_laws.py)."""
    return sorted(t.name for t in spec.tanks if t.n_modes > 0)


def names(spec: VehicleSpec) -> dict[str, list[str]]:
    """Names of the plant's state z, inputs u, settings s and outputs y, in order."""
    lay = build_layout(spec)
    tanks = [t.name for t in spec.tanks]
    tags = [m.tag for m in lay.modes]
    lts = law_tanks(spec)
    z = list(lay.states) + [f"m_liq_{n}" for n in tanks]
    u: list[str] = []
    for p in spec.propulsion:
        if p.kind == "engine":
            u.append(f"throttle_{p.name}")
    for p in spec.propulsion:
        if p.kind == "engine" and p.gimbal_max > 0.0:
            u += [f"tvc_y_{p.name}", f"tvc_z_{p.name}"]
    for p in spec.propulsion:
        if p.kind != "engine":
            u += [f"level_{p.name}_{i + 1}" for i in range(len(p.units))]
    u += [f"suppress_{n}" for n in lts]
    u += [f"F_ext_S_{c}" for c in "xyz"] + [f"T_ext_S_{c}" for c in "xyz"]
    u += [f"g_N_{c}" for c in "xyz"]
    for tag in tags:
        u += [f"tau_y_ext_{tag}", f"tau_z_ext_{tag}"]
    s = ["step"] + [f"ratio_{t}" for t in tags] + [f"c_theta_{t}" for t in tags]
    s += [f"auto_{n}" for n in lts] + ["auto_below", "auto_above"]
    s += [f"com_override_{n}" for n in lts]
    for tag in tags:
        s += [f"restart_theta_y_{tag}", f"restart_theta_z_{tag}", f"restart_dtheta_y_{tag}",
              f"restart_dtheta_z_{tag}"]
    s += ["angle_bound", "low_accel", "damping_law"]
    y = list(lay.outputs) + [f"m_liq_{n}" for n in tanks] + [f"fill_{n}" for n in tanks]
    y += [f"mdot_{n}" for n in tanks]
    y += [f"F_thrust_S_{c}" for c in "xyz"] + [f"T_thrust_S_{c}" for c in "xyz"]
    y += ["thrust_total"]
    y += [f"flameout_{p.name}" for p in spec.propulsion]
    y += [f"t_flameout_{p.name}" for p in spec.propulsion]
    y += [f"suppressed_{n}" for n in lts]
    y += [f"omega_slosh_{t}" for t in tags] + [f"c_theta_{t}" for t in tags]
    y += [f"gamma_{t}" for t in tags]
    for key in ("max_psi", "t_max_psi", "time_beyond", "low_accel_time", "max_theta_z",
                "chart", "chart_switches"):
        y += [f"{key}_{t}" for t in tags]
    g = [f"dry_{n}" for n in tanks] + [f"auto_{n}" for n in lts]
    return {"z": z, "u": u, "s": s, "y": y, "g": g}


def default_settings(spec: VehicleSpec) -> list[float]:
    """The settings a plant starts from (NaN: 'none': correlation damping, no override)."""
    lay = build_layout(spec)
    s = [DEFAULT_STEP]
    for m in lay.modes:
        r = spec.tanks[m.tank].damping_ratio
        s.append(math.nan if r is None else float(r[m.number - 1]))
    s += [0.0] * lay.n_modes
    lts = law_tanks(spec)
    s += [0.0] * len(lts) + [0.0, 0.0]
    s += [math.nan] * len(lts)
    s += [0.0] * (4 * lay.n_modes)
    s += [math.radians(DEFAULT_ANGLE_BOUND_DEG), DEFAULT_LOW_ACCEL]
    s += [float(DAMPING_LAWS.index(DEFAULT_DAMPING_LAW))]
    return s


def _c_double(v: float) -> str:
    return "NAN" if math.isnan(v) else _r(v)


def plant_context(spec: VehicleSpec) -> dict:
    """Everything the plant templates need, as plain data (strings and numbers)."""
    lay = build_layout(spec)
    tanks = [t.name for t in spec.tanks]
    p_index = {n: i for i, n in enumerate(lay.params)}
    y_index = {n: i for i, n in enumerate(lay.outputs)}
    nx, nm = len(lay.states), lay.n_modes
    lts = law_tanks(spec)

    # propulsion: propulsors, units, feeds (parallel branches of tanks in series)
    props, units, feeds, branches, branch_tanks = [], [], [], [], []
    tvc_slot = 0
    for pr, ps in enumerate(spec.propulsion):
        gimballed = ps.kind == "engine" and ps.gimbal_max > 0.0
        props.append({
            "name": ps.name, "kind": 0 if ps.kind == "engine" else 1, "unit0": len(units),
            "n_unit": len(ps.units), "thrust": _r(ps.thrust), "isp": _r(ps.isp),
            "lo": _r(ps.throttle_range[0]), "hi": _r(ps.throttle_range[1]),
            "gimbal": _r(ps.gimbal_max), "mr": _r(ps.mixture_ratio or 0.0),
            "tvc": tvc_slot if gimballed else -1})
        tvc_slot += 2 if gimballed else 0
        units += [{"dir": [_r(v) for v in un.direction], "pos": [_r(v) for v in un.position]}
                  for un in ps.units]
        for prop_name, bs in ps.feeds:
            feeds.append({"prop": pr, "kind": FEED_KIND[prop_name], "branch0": len(branches),
                          "n_branch": len(bs)})
            for b in bs:
                branches.append({"tank0": len(branch_tanks), "n_tank": len(b)})
                branch_tanks += [tanks.index(n) for n in b]

    # parameter tables of the draining tanks (identical tanks share one) and the slots
    tables, table_key, tank_table = [], {}, []
    slots, rates, izz = [], [], []
    caps = [gp.capacity(t) for t in spec.tanks]
    for k, tank in enumerate(spec.tanks):
        if not tank.drains:
            tank_table.append({"table": -1, "slot0": 0})
            continue
        ti, td = pack_tank(tank)
        key = (tuple(int(v) for v in ti), tuple(float(v) for v in td))
        if key not in table_key:
            table_key[key] = len(tables)
            tables.append({"ti": list(key[0]), "td": [_r(v) for v in key[1]]})
        n = tank.name
        value_idx = [p_index[f"m0_{n}"], p_index[f"h0_{n}"], p_index[f"I0_yy_{n}"]]
        rate_idx: list = [None, (p_index[f"dh0_{n}"], p_index[f"ddh0_{n}"]), None]
        for i in range(1, tank.n_modes + 1):
            tag = f"{n}_{i}"
            value_idx += [p_index[f"{c}_{tag}"] for c in ("m", "l", "h")]
            rate_idx += [None, (p_index[f"dl_{tag}"], p_index[f"ddl_{tag}"]),
                         (p_index[f"dh_{tag}"], p_index[f"ddh_{tag}"])]
        base = len(slots)
        tank_table.append({"table": table_key[key], "slot0": base})
        for j, (vi, ri) in enumerate(zip(value_idx, rate_idx, strict=True)):
            is_mass = j >= 3 and j % 3 == 0
            slots.append({"dst": vi, "tank": k, "is_mass": int(is_mass),
                          "floor": _r(MODE_MASS_FLOOR * caps[k] if is_mass else 0.0)})
            if ri is not None:
                rates.append({"src": base + j, "d1": ri[0], "d2": ri[1]})
        izz.append({"src": base + 2, "dst": p_index[f"I0_zz_{n}"]})
    n_table_tanks = sum(1 for t in tank_table if t["table"] >= 0)

    modes = []
    for m in lay.modes:
        tag = m.tag
        modes.append({
            "tag": tag, "tank": m.tank, "ltank": lts.index(spec.tanks[m.tank].name),
            "theta": [13 + 2 * m.index, 14 + 2 * m.index],
            "rate": [13 + 2 * nm + 2 * m.index, 14 + 2 * nm + 2 * m.index],
            "tau": [9 + 2 * m.index, 10 + 2 * m.index],
            "i_m": p_index[f"m_{tag}"], "i_l": p_index[f"l_{tag}"], "i_h": p_index[f"h_{tag}"]})
    ltanks = [{"name": n, "tank": tanks.index(n), "accel_y": y_index[f"a_axial_{n}"],
               "i_m0": p_index[f"m0_{n}"], "i_h0": p_index[f"h0_{n}"]} for n in lts]
    frames = [{"r": [_r(v) for v in t.position],
               "C": [_r(t.dcm_ST[i][j]) for i in range(3) for j in range(3)]}
              for t in spec.tanks]
    vec = names(spec)
    ctx = {
        "name": spec.name,
        "NAME": spec.name.upper(),
        "nx": nx, "nm": nm, "nt": len(tanks), "n_prop": len(props), "n_unit": len(units),
        "n_tvc": tvc_slot, "n_feed": len(feeds), "n_branch": len(branches),
        "n_branch_tank": len(branch_tanks), "n_table": len(tables),
        "n_table_tanks": n_table_tanks, "n_slot": len(slots), "n_rate": len(rates),
        "n_izz": len(izz), "n_ltank": len(lts),
        "props": props, "units": units, "feeds": feeds, "branches": branches,
        "branch_tanks": branch_tanks, "tables": tables, "tank_table": tank_table,
        "slots": slots, "rates": rates, "izz": izz, "modes": modes, "ltanks": ltanks,
        "frames": frames,
        "caps": [_r(c) for c in caps],
        "initial_masses": [_r(gp.liquid_mass(t)) for t in spec.tanks],
        "i_f": [y_index[f"f_S_{c}"] for c in "xyz"],
        "i_dw": [y_index[f"domega_S_{c}"] for c in "xyz"],
        "const": {"g0": _r(G0), "empty": _r(EMPTY), "floor_frac": _r(MODE_MASS_FLOOR),
                  "taylor_refresh": _r(TAYLOR_REFRESH), "gamma_refresh_a": _r(GAMMA_REFRESH[0]),
                  "gamma_refresh_m": _r(GAMMA_REFRESH[1]), "omega_h": _r(SUPPRESS_OMEGA_H)},
        "z_names": vec["z"], "u_names": vec["u"], "s_names": vec["s"], "y_names": vec["y"],
        "g_names": vec["g"],
        "default_settings": [_c_double(v) for v in default_settings(spec)],
        "n_model_y": len(lay.outputs),
        "pchk": param_checks(lay.params),
    }
    return ctx


def param_checks(params) -> dict[str, list]:
    """Physical checks of a nominal parameter vector (set_params), as p indices: masses of
    rigid bodies and pendulum lengths positive; liquid and pendulum masses not negative; a
    body's inertia tensor positive definite with principal moments satisfying the triangle
    inequality (I_xx, I_yy, I_zz, I_xy, I_xz, I_yz); a liquid's diagonal inertia likewise
    (zero allowed: an empty tank)."""
    p_index = {n: i for i, n in enumerate(params)}
    bodies = [n[2:-3] for n in params if n.startswith("I_") and n.endswith("_xx")]
    pos = [p_index[f"m_{b}"] for b in bodies if f"m_{b}" in p_index]
    pos += [i for n, i in p_index.items() if n.startswith("l_")]
    nonneg = [i for n, i in p_index.items()
              if n.startswith("m0_") or (n.startswith("m_") and n[2:] not in bodies)]
    inertia6 = [[p_index[f"I_{b}_{c}"] for c in ("xx", "yy", "zz", "xy", "xz", "yz")]
                for b in bodies]
    liquids = [n[6:] for n in params if n.startswith("I0_xx_")]
    inertia3 = [[p_index[f"I0_{c}_{t}"] for c in ("xx", "yy", "zz")] for t in liquids]
    return {"pos": sorted(pos), "nonneg": sorted(nonneg), "inertia6": inertia6,
            "inertia3": inertia3}


LOAD_DEPENDENT = ("initial_masses", "default_settings")  # values a scenario or campaign sets


def context_sha256(ctx: dict) -> str:
    """Hash of a plant context without its load-dependent defaults: the runtime compares it
    with the generated plant's, so that a vehicle whose tables or propulsion differ from the
    generated one (e.g. a dispersed tank) is not run on it. Of a table only its layout and its
    header (mass range, capacity, geometry, density, viscosity: what it is computed from)
    count, not the spline coefficients, which a solver on another machine may round
    differently in the last bits."""
    fixed = {k: v for k, v in ctx.items() if k not in LOAD_DEPENDENT}
    fixed["tables"] = [{"ti": t["ti"], "td": t["td"][:TD_HEADER], "n_td": len(t["td"])}
                       for t in ctx["tables"]]
    return hashlib.sha256(json.dumps(fixed, sort_keys=True).encode()).hexdigest()
