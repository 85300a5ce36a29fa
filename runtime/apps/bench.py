"""Benchmarks (`make bench`, `python -m runtime bench`): every figure next to a baseline
measured in the same run, as a ratio ours / baseline. Issue 7 targets in brackets.

- regenerate: alina_like with one tank moved by 1 cm, in a fresh process: derive + emit CasADi
  + emit C + compile [<= 3 s] (the vehicle-independent kernels from their cache, and once more
  derived afresh); baseline: the same with the reference derivation (one plain KanesMethod for
  the whole vehicle, generator/kane.py) and its C;
- xdot: one C evaluation of the state derivative, mass-matrix solve included [<= 1.5 us];
  baseline: CasADi-generated C of the reference M and f with CasADi's dense LDL solve
  (the reference derivation's own C, with the block solve, is shown too);
- integration: 600 s at 100 Hz of fixed-step RK4 in C (the generated rk4_step in a C loop,
  inputs held) [<= 0.5 s]; and the Python-driven descent (bench_scenario: slosh laws with the
  correlation damping, draining through series tanks, a suppression window with restart, a
  50 Hz Python GNC on the TVC) with the C loop (engine "c", 600 s, best of 3) [<= 1 s];
  baseline the Python loop (engine "python", 6 s scaled to 600 s);
- plant: the generated plant of alina_like from C, median and worst CPU time of one step
  over 1e5 steps (thrust, TVC at 20 Hz, draining to flame-out, laws, monitor), baseline the
  bare equations' RK4 step (<name>_rk4_step, inputs and parameters held: what the plant adds
  is the ratio); and 600 s at 100 Hz through the plant API;
- scaling with K = 1, 2, 4, 8, 16, 32 tanks of 3 modes: generation time, C size, xdot time,
  with the reference derivation as baseline where it finishes in reasonable time (K <= 8).

C timings are process CPU time, best of many batches (the machine is shared); xdot both for
independent calls (throughput) and chained ones (latency). Results go to results/bench.json.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
import yaml

from slosh.generator.build import KERNEL_CACHE, build
from slosh.generator.paths import results_dir
from slosh.runtime.core.model import CFLAGS, load_model
from slosh.runtime.core.results import write_json

FLAGS = [f for f in CFLAGS if f.startswith(("-std", "-O"))]  # as runtime/core/model.py compiles
VEHICLES = Path("vehicles")  # the bench runs in a checkout (make bench)
BASELINE_MAX_K = 8  # the reference derivation grows fast; beyond this it takes minutes

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
static double cpu_now(void)
{{
    struct timespec a;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &a);
    return a.tv_sec + 1e-9 * a.tv_nsec;
}}
"""  # a format string, like the harnesses it opens

EVAL_HARNESS = TIMER + r"""
#include "{header}"
int main(void) {{
    static double x[{nx}], u[{nu}], p[{np}], out[{nout}];
    static const double x0[{nx}] = {{{x0}}}, p0[{np}] = {{{p0}}};
    double best = 1e30, sink = 0.0;
    int i, k, r;
    {decl}
    for (i = 0; i < {nout}; ++i) out[i] = 0.0;
    for (i = 0; i < {nx}; ++i) x[i] = x0[i] + 1e-3 * (i % 7);
    for (i = 0; i < {np}; ++i) p[i] = p0[i];
    u[0] = 1000.0;
    for (r = 0; r < {batches}; ++r) {{
        const double t = cpu_now();
        for (k = 0; k < {n}; ++k) {{
            x[10] = x0[10] + {feed} * out[{probe}];  /* feed 0: calls independent */
            {call};
            sink += out[{probe}];
        }}
        const double dt = cpu_now() - t;
        if (dt < best) best = dt;
    }}
    printf("%.6f %.17g\n", best / {n} * 1e6, sink);
    return 0;
}}
"""

LOOP_HARNESS = TIMER + r"""
#include "{name}_model.h"
int main(void) {{
    static double x[{nx}], xn[{nx}];
    static const double u[{nu}] = {{{u}}};
    double best = 1e30;
    int i, k, r, status = 0;
    for (r = 0; r < 3; ++r) {{
        const double t = cpu_now();
        for (i = 0; i < {nx}; ++i) x[i] = {name}_initial_state[i];
        for (i = 13; i < 13 + 2 * {n_modes}; ++i) x[i] = 0.05;  /* sloshing from 3 deg */
        for (k = 0; k < {steps}; ++k) {{
            status |= {name}_rk4_step(x, u, {name}_nominal_params, {h}, xn);
            for (i = 0; i < {nx}; ++i) x[i] = xn[i];
        }}
        const double dt = cpu_now() - t;
        if (dt < best) best = dt;
    }}
    printf("%.6f %d %.17g\n", best, status, x[7]);
    return status;
}}
"""


PLANT_HARNESS = TIMER + r"""
#include <math.h>
#include <stdlib.h>
#include "{name}_plant.h"
#define N_STEPS {n_steps}
static int cmp(const void *a, const void *b)
{{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}}
/* a rate damper as the GNC (20 Hz): TVC wiggle, torque against the body rates */
static void command(const {name}_plant *pl, double *u, int k)
{{
    int c;
    u[{NAME}_PLANT_U_tvc_y_main] = 0.002 * sin(0.01 * k);
    u[{NAME}_PLANT_U_tvc_z_main] = 0.002 * cos(0.013 * k);
    for (c = 0; c < 3; ++c) u[{NAME}_PLANT_U_T_ext_S_x + c] = -2000.0 * pl->x[10 + c];
}}
/* per-step CPU time of the plant's step (a powered descent: 80 % throttle, TVC commands at
 * 20 Hz, the outputs at 10 Hz) and of the baseline, the bare equations' RK4 step with their
 * inputs and parameters held (the equations alone: no tables, feeds, laws or monitor) */
int main(void) {{
    static {name}_plant pl;
    static double dt_plant[N_STEPS], dt_base[N_STEPS], x[{nx}], xn[{nx}];
    double u[{NAME}_PLANT_NU] = {{0.0}}, y[{NAME}_PLANT_NY], total, t0, ub[{nu}];
    int k, i, rc = {name}_plant_init(&pl, 0.0, NULL, NULL);
    u[{NAME}_PLANT_U_throttle_main] = 0.8;
    u[{NAME}_PLANT_U_g_N_x] = -1.62;
    rc |= {name}_plant_set_inputs(&pl, u);
    for (k = 0; k < N_STEPS && rc >= 0; ++k) {{
        double t;
        if (k % 5 == 0) {{
            command(&pl, u, k);
            rc = {name}_plant_set_inputs(&pl, u);
        }}
        t = cpu_now();
        rc = {name}_plant_step(&pl, 0.01);
        dt_plant[k] = cpu_now() - t;
        if (k % 10 == 0 && rc >= 0) rc = {name}_plant_outputs(&pl, y);
    }}
    if (rc < 0) {{ printf("error %d\n", rc); return 1; }}
    for (i = 0; i < {nu}; ++i) ub[i] = 0.0;
    ub[0] = 3000.0; ub[6] = -1.62;
    for (i = 0; i < {nx}; ++i) x[i] = {name}_initial_state[i];
    for (k = 0; k < N_STEPS; ++k) {{
        const double t = cpu_now();
        rc |= {name}_rk4_step(x, ub, {name}_nominal_params, 0.01, xn);
        dt_base[k] = cpu_now() - t;
        for (i = 0; i < {nx}; ++i) x[i] = xn[i];
    }}
    /* api_steps steps at 100 Hz through the API (600 s): commands at 20 Hz, outputs 10 Hz */
    rc |= {name}_plant_init(&pl, 0.0, NULL, NULL);
    t0 = cpu_now();
    for (k = 0; k < {api_steps} && rc >= 0; ++k) {{
        if (k % 5 == 0) {{
            command(&pl, u, k);
            rc = {name}_plant_set_inputs(&pl, u);
        }}
        if (rc >= 0) rc = {name}_plant_step(&pl, 0.01);
        if (k % 10 == 0 && rc >= 0) rc = {name}_plant_outputs(&pl, y);
    }}
    total = cpu_now() - t0;
    qsort(dt_plant, N_STEPS, sizeof(double), cmp);
    qsort(dt_base, N_STEPS, sizeof(double), cmp);
    printf("%.6f %.6f %.6f %.6f %.6f %d %.6f\n", dt_plant[N_STEPS / 2] * 1e6,
           dt_plant[N_STEPS - 1] * 1e6, dt_base[N_STEPS / 2] * 1e6, dt_base[N_STEPS - 1] * 1e6,
           total, rc < 0 ? rc : 0, pl.t);
    return rc < 0;
}}
"""


def plant_bench(model, n_steps: int = 100000, api_steps: int = 60000) -> dict:
    """The generated plant from C (alina_like): median and worst CPU time of one step over
    n_steps, next to the bare equations' RK4 step, and api_steps steps at 100 Hz through the
    API (60000: 600 s)."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "plant_bench.c"
        src.write_text(PLANT_HARNESS.format(name=model.name, NAME=model.name.upper(),
                                            nx=model.nx, nu=model.nu, n_steps=n_steps,
                                            api_steps=api_steps))
        out = _compile_run([src, model.folder / f"{model.name}_plant.c",
                            model.folder / f"{model.name}_model.c"], model.folder,
                           Path(tmp) / "plant_bench", runs=1)
    if out[5] != "0":
        raise RuntimeError(f"{model.name} plant: error {out[5]} in the bench")
    med, worst, b_med, b_worst, total = (float(v) for v in out[:5])
    return {"step_median_us": med, "step_worst_us": worst, "baseline_equations_median_us": b_med,
            "baseline_equations_worst_us": b_worst, "ratio_median": _ratio(med, b_med),
            "api_600s_at_100Hz_s": total * 60000 / api_steps, "api_steps": api_steps,
            "steps": n_steps}


def _compile_run(sources: list[Path], include: Path, out: Path, runs: int = 3) -> list[str]:
    """Compile and run `runs` times (separate processes land on differently loaded CPUs);
    the output of the fastest run (first field)."""
    cc = os.environ.get("CC", "cc")
    subprocess.run([cc, *FLAGS, f"-I{include}", *map(str, sources), "-o", str(out), "-lm"],
                   check=True, capture_output=True, text=True)
    outs = [subprocess.run([str(out)], capture_output=True, text=True, check=True).stdout.split()
            for _ in range(runs)]
    return min(outs, key=lambda o: float(o[0]))


def _nums(values) -> str:
    return ", ".join(repr(float(v)) for v in values)


def time_model_xdot(model, n: int = 5000, batches: int = 40, chain: bool = False) -> float:
    """Microseconds per <name>_xdot call of a generated C model. chain: each call's input
    depends on the previous output (latency, as inside an integrator) instead of independent
    calls that the CPU may overlap (throughput)."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "bench.c"
        src.write_text(EVAL_HARNESS.format(
            header=f"{model.name}_model.h", nx=model.nx, nu=model.nu, np=model.np,
            nout=model.nx, x0=_nums(model.initial_state()), p0=_nums(model.nominal_params()),
            decl="", call=f"{model.name}_xdot(x, u, p, out)", probe=7, n=n, batches=batches,
            feed="1e-9" if chain else "0.0"))
        out = _compile_run([src, model.folder / f"{model.name}_model.c"], model.folder,
                           Path(tmp) / "bench")
        return float(out[0])


def time_casadi_ldl(ref_model, n: int = 5000, batches: int = 40, chain: bool = False) -> float:
    """Baseline: CasADi-generated C of the reference M(x, p) and f(x, u, p), solved by CasADi's
    dense LDL inside the generated code (speeds only: the cheap kinematics left out)."""
    M_f, f_f = ref_model.function("mass_matrix"), ref_model.function("forcing")
    x, u = ca.MX.sym("x", ref_model.nx), ca.MX.sym("u", ref_model.nu)
    p = ca.MX.sym("p", ref_model.np)
    speeds = ca.solve(ca.densify(M_f(x, p)), f_f(x, u, p), "ldl")
    fn = ca.Function("base_xdot", [x, u, p], [speeds])
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            fn.generate("base.c", {"with_header": True})
        finally:
            os.chdir(cwd)
        sz_iw, sz_w = int(fn.sz_iw()), int(fn.sz_w())
        decl = (f"static double w[{max(sz_w, 1)}]; static casadi_int iw[{max(sz_iw, 1)}];"
                " const double *arg[3] = {x, u, p}; double *res[1] = {out};")
        src = Path(tmp) / "bench.c"
        src.write_text(EVAL_HARNESS.format(
            header="base.h", nx=ref_model.nx, nu=ref_model.nu, np=ref_model.np,
            nout=ref_model.n_speeds, x0=_nums(ref_model.initial_state()),
            p0=_nums(ref_model.nominal_params()), decl=decl,
            call="base_xdot(arg, res, iw, w, 0)", probe=0, n=n, batches=batches,
            feed="1e-9" if chain else "0.0"))
        out = _compile_run([src, Path(tmp) / "base.c"], Path(tmp), Path(tmp) / "bench")
        return float(out[0])


def c_rk4_loop(model, seconds: float = 600.0, h: float = 0.01) -> float:
    """CPU seconds of `seconds` of fixed-step RK4 in C (generated rk4_step, inputs held): a
    powered descent with 3 kN of thrust through the CoM in lunar gravity, pendula from 3 deg."""
    u = np.zeros(model.nu)
    u[0], u[6] = 3000.0, -1.62
    com = model.outputs_at(model.initial_state(), u, model.nominal_params())[1:4]
    u[3:6] = np.cross(com, u[0:3])  # the thrust acts through the CoM
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "loop.c"
        src.write_text(LOOP_HARNESS.format(name=model.name, nx=model.nx, nu=model.nu,
                                           u=_nums(u), n_modes=model.n_modes,
                                           steps=int(round(seconds / h)), h=repr(h)))
        out = _compile_run([src, model.folder / f"{model.name}_model.c"], model.folder,
                           Path(tmp) / "loop")
        if out[1] != "0" or not np.isfinite(float(out[2])):
            raise RuntimeError(f"{model.name}: the RK4 loop left the valid state space")
        return float(out[0])


def cold_regenerate(vehicle: Path, tmp: Path, reference: bool, tag: str,
                    kernel_cache: Path | None = KERNEL_CACHE) -> dict:
    """Move the first tank by 1 cm, then generate and compile in a fresh Python process.
    The per-body kernels come from `kernel_cache` (vehicle independent; None: derived)."""
    doc = yaml.safe_load(vehicle.read_text())
    doc["tanks"][0]["position"][0] += 0.01
    path = tmp / tag / vehicle.name
    path.parent.mkdir(parents=True)
    path.write_text(yaml.safe_dump(doc))
    kc = "None" if kernel_cache is None else f"Path({str(kernel_cache)!r})"
    code = (
        "import time\n"
        "t0 = time.perf_counter()\n"
        "from pathlib import Path\n"
        "from slosh.generator.build import build\n"
        "from slosh.runtime.core.model import compile_shared\n"
        f"r = build({str(path)!r}, {str(tmp / tag / 'gen')!r}, force=True,"
        f" reference={reference}, kernel_cache={kc})\n"
        "t1 = time.perf_counter()\n"
        f"compile_shared(r.out_dir / (r.name + '_model.c'), cache=Path({str(tmp / tag)!r}))\n"
        "t2 = time.perf_counter()\n"
        "print(t1 - t0, t2 - t1, r.out_dir)\n"
    )
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    wall = time.perf_counter() - t
    return {"generate_s": float(out[0]), "compile_s": float(out[1]), "process_s": wall,
            "out_dir": out[2]}


def bench_scenario(seconds: float = 600.0, engine: str = "c", window=(20.0, 40.0)):
    """The Python-driven descent of the issue-7 target: alina_like at 80 % throttle in lunar
    gravity, 100 Hz RK4, the vehicle's correlation damping, draining (tanks run dry in
    series), the upper tanks suppressed over `window` (released with restart values) and a
    50 Hz Python GNC callback (attitude PD on the main engine's TVC)."""
    from slosh.runtime.core.scenario import Scenario, constant
    from slosh.runtime.core.slosh_laws import SuppressionWindow

    def gnc(_model, _spec, _options):
        def controller(t, view):
            x = view.x  # q_SN vector part and omega_SN_S -> gimbal angles (small-angle PD)
            ay = 0.25 * x[5] + 0.4 * x[11]  # a gimbal angle about y turns the vehicle
            az = 0.25 * x[6] + 0.4 * x[12]  # about -y (engine below the CoM), likewise z
            return {"throttle": {"main": 0.8}, "tvc": {"main": (ay, az)}}

        return controller

    sc = Scenario(source=Path("bench.yaml"), vehicle=VEHICLES / "alina_like.yaml")
    sc.duration, sc.step, sc.sample_every = seconds, 0.01, 10
    sc.engine = engine
    sc.throttle = {"main": 0.8}
    sc.gnc, sc.gnc_rate = gnc, 50.0
    sc.gravity_N = constant([-1.62, 0.0, 0.0])
    sc.windows = [SuppressionWindow(("UOT1", "UOT2", "UFT1", "UFT2"), *window,
                                    restart={"UOT1_1": (0.02, 0.0, 0.0, 0.05)})]
    return sc


def python_loop(seconds: float = 600.0, engine: str = "c") -> tuple[float, object]:
    """Wall seconds of the Python-driven loop (runtime/core/simulate.py, with the given engine) for
    `seconds` of bench_scenario, and its results."""
    from slosh.runtime.core.simulate import Simulation

    sim = Simulation(bench_scenario(seconds, engine))
    if engine == "c":  # compile (cached) outside the timing, as a user's second run
        from slosh.runtime.core.plant import compile_plant

        compile_plant(sim.model)
    t = time.perf_counter()
    res = sim.run()
    return time.perf_counter() - t, res


SCENARIOS = Path("scenarios")


def closed_loop(duration: float | None = None, scenario: str = "alina_terminal",
                throttle: float = 0.6) -> dict:
    """CPU seconds of one closed-loop flight (default the ALINA-like terminal descent,
    scenarios/alina_terminal.yaml, engine "c": the 20 Hz Python GNC, Moon gravity and the
    touchdown test in C; to touchdown, or `duration` seconds of it), the second of two runs
    (the first builds the GNC's design and plan, as a campaign worker's first run), and the
    GNC's CPU time per call. Baseline: the same steps without the GNC (the plant and the C
    loop alone, the main engine held at `throttle`): what the closed loop costs beyond its
    physics is the ratio; the GNC's per call against the plant's steps between calls."""
    from slosh.runtime.core.scenario import load_scenario
    from slosh.runtime.core.simulate import Simulation

    gnc_cpu = [0.0, 0]

    def timed(controller):
        def call(t, view):
            t0 = time.process_time()
            out = controller(t, view)
            gnc_cpu[0] += time.process_time() - t0
            gnc_cpu[1] += 1
            return out
        return call

    def run(gnc: bool, seconds: float | None):
        sc = load_scenario(SCENARIOS / f"{scenario}.yaml")
        if seconds is not None:
            sc.duration = seconds
        if not gnc:
            sc.gnc, sc.stop, sc.throttle = None, None, {"main": throttle}
        sim = Simulation(sc)
        if sim.controller is not None:
            gnc_cpu[:] = [0.0, 0]
            sim.controller = timed(sim.controller)
        t = time.process_time()
        res = sim.run()
        return time.process_time() - t, res

    run(True, duration)
    closed, res = run(True, duration)
    per_call = gnc_cpu[0] / max(gnc_cpu[1], 1)
    flown = float(res.t[-1] - res.t[0])
    open_loop, _ = run(False, flown)
    sc = load_scenario(SCENARIOS / f"{scenario}.yaml")
    steps_per_call = 1.0 / (sc.gnc_rate * sc.step)
    plant_period = open_loop / max(round(flown / sc.step), 1) * steps_per_call
    return {"closed_loop_cpu_s": closed, "flight_s": flown, "stopped": res.info["stopped"],
            "baseline_open_loop_cpu_s": open_loop, "ratio": _ratio(closed, open_loop),
            "gnc_calls": gnc_cpu[1], "gnc_us_per_call": 1e6 * per_call,
            "plant_us_per_gnc_period": 1e6 * plant_period,
            "gnc_ratio_to_plant": _ratio(per_call, plant_period)}


def campaign_throughput(runs: int, workers: int, duration: float | None = None) -> dict:
    """A cut of scenarios/campaign_alina_terminal.yaml (its dispersions; `runs` runs on
    `workers` local processes; `duration`: each flight cut to that many seconds): wall time,
    CPU seconds per run per core (wall x workers / runs: a worker's first run includes its
    start-up, as in any campaign) and the 1000-run time on this machine's cores, extrapolated
    from it. Baseline: the runs' own mean time inside their workers (what the campaign
    machinery adds is the ratio)."""
    from slosh.runtime.apps.campaign import load_campaign, run_campaign

    plan = load_campaign(SCENARIOS / "campaign_alina_terminal.yaml")
    plan.runs = runs
    if duration is not None:
        plan.docs["scenario"]["duration"] = duration
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        oc = run_campaign(plan, Path(tmp) / "campaign", workers=workers, progress=False,
                          plots=False)
        wall = time.perf_counter() - t
    rows = oc.summary
    per_core = wall * workers / runs
    inside = rows["wall_s_total"] / max(rows["finished"], 1)
    cores = min(workers, os.cpu_count() or 1)
    return {"runs": runs, "workers": workers, "ok": rows["ok"], "wall_s": wall,
            "s_per_run_per_core": per_core, "run_mean_s": inside,
            "ratio": _ratio(per_core, inside),
            "extrapolated_1000_runs_min": 1000 * per_core / cores / 60.0, "cores": cores,
            "target_s_per_run_per_core": 1.2, "flight_cut_s": duration}


def tables_bench(quick: bool) -> dict | None:
    """runtime/apps/bench_tables.py's figures (tank tables), where that module exists."""
    try:
        from slosh.runtime.apps import bench_tables  # type: ignore[attr-defined]
    except ImportError:
        return None
    return bench_tables.run(quick=quick)


def scaling_vehicle(k: int) -> dict:
    tanks = []
    for i in range(k):
        ang = 2 * np.pi * i / k
        tanks.append({"name": f"t{i}", "position": [0.1, round(float(np.cos(ang)), 6),
                                                    round(float(np.sin(ang)), 6)],
                      "fluid": "MMH", "slosh_modes": 3,
                      "geometry": {"shape": "cylinder", "radius": 0.3, "length": 0.8},
                      "liquid_mass": 100.0})
    return {"name": f"scale{k}", "dry": {"mass": 1000.0, "com": [0.3, 0.0, 0.0],
                                         "inertia": [800.0, 900.0, 900.0]}, "tanks": tanks}


def _ratio(a: float, b: float) -> float:
    return a / b if b else float("nan")


def main(quick: bool = False, out: Path | None = None) -> int:
    """All figures to results/bench.json (or `out`); quick: short versions of each (seconds,
    for the test suite: the same code paths, noisier figures)."""
    dest = out or results_dir("bench.json")
    figures = quick_figures() if quick else full_figures()
    print(f"wrote {write_json(dest, figures)}")
    return 0


def quick_figures() -> dict:
    """The quick mode: xdot against CasADi's LDL of the same model, 60 s of RK4 loops, the
    Python-driven loops (6 s and 0.6 s), 1e4 plant steps, 5 s of both closed loops, a 2-run
    campaign of 5-s flights, the tables' quick figures."""
    out: dict = {"quick": True, "machine": {"cpus": os.cpu_count(),
                                            "load_avg": list(os.getloadavg())}}
    m = load_model("alina_like", backend="casadi")
    us, us_ldl = time_model_xdot(m, n=500, batches=5), time_casadi_ldl(m, n=500, batches=5)
    out["xdot_us"] = {"ours": us, "baseline_casadi_ldl": us_ldl, "ratio": _ratio(us, us_ldl)}
    print(f"xdot {us:.3f} us; baseline CasADi C + LDL of the same M, f {us_ldl:.3f} us; ratio "
          f"{_ratio(us, us_ldl):.3f}", flush=True)
    loop_c = c_rk4_loop(m, seconds=60.0)
    fast, _ = python_loop(6.0, engine="c")
    slow, _ = python_loop(0.6, engine="python")
    out["integration"] = {"c_rk4_60s_s": loop_c, "python_driven_6s_s": fast,
                          "python_driven_python_engine_6s_s": 10 * slow,
                          "python_driven_ratio": _ratio(fast, 10 * slow)}
    print(f"RK4 in C, 60 s: {loop_c:.3f} s; Python-driven 6 s: C loop {fast:.3f} s, Python "
          f"loop {10 * slow:.3f} s (0.6 s x10); ratio {_ratio(fast, 10 * slow):.4f}", flush=True)
    pb = plant_bench(load_model("alina_like", backend="c"), n_steps=10000, api_steps=6000)
    out["plant"] = pb
    print(f"plant step {pb['step_median_us']:.2f} us; bare RK4 step "
          f"{pb['baseline_equations_median_us']:.2f} us; ratio {pb['ratio_median']:.2f}",
          flush=True)
    out["closed_loop"] = cl = closed_loop(5.0)
    print(f"closed loop, 5 s of alina_terminal: {cl['closed_loop_cpu_s']:.3f} s CPU; baseline "
          f"without the GNC {cl['baseline_open_loop_cpu_s']:.3f} s; ratio {cl['ratio']:.2f}; "
          f"GNC {cl['gnc_us_per_call']:.1f} us a call, ratio {cl['gnc_ratio_to_plant']:.2f} to "
          f"the plant's 5 steps between calls", flush=True)
    out["closed_loop_callisto"] = cc = closed_loop(5.0, "callisto_rtls", throttle=1.0)
    print(f"closed loop, 5 s of callisto_rtls: GNC {cc['gnc_us_per_call']:.1f} us a call, "
          f"ratio {cc['gnc_ratio_to_plant']:.2f} to the plant's steps between calls",
          flush=True)
    out["campaign"] = cp = campaign_throughput(2, 1, duration=5.0)
    print(f"campaign, 2 runs of 5 s: {cp['s_per_run_per_core']:.3f} s per run per core; "
          f"baseline the runs' own time {cp['run_mean_s']:.3f} s; ratio {cp['ratio']:.2f}",
          flush=True)
    tables = tables_bench(quick=True)
    if tables is not None:
        out["tables"] = tables
    return out


def full_figures() -> dict:
    out: dict = {"machine": {"cpus": os.cpu_count(), "load_avg": list(os.getloadavg())}}
    vehicle = VEHICLES / "alina_like.yaml"
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        print("cold regenerate of alina_like after moving one tank (fresh process) ...",
              flush=True)
        build(vehicle, tmp / "warm", force=True)  # the kernels are in the cache from now on
        ours = cold_regenerate(vehicle, tmp, False, "ours")
        fresh = cold_regenerate(vehicle, tmp, False, "fresh_kernels", kernel_cache=None)
        base = cold_regenerate(vehicle, tmp, True, "reference")
        o_tot, b_tot = ours["generate_s"] + ours["compile_s"], base["generate_s"] + base[
            "compile_s"]
        f_tot = fresh["generate_s"] + fresh["compile_s"]
        out["regenerate"] = {"ours": ours, "ours_kernels_derived": fresh, "baseline": base,
                             "ours_s": o_tot, "ours_kernels_derived_s": f_tot,
                             "baseline_s": b_tot, "ratio": _ratio(o_tot, b_tot),
                             "target_s": 3.0}
        print(f"  ours {o_tot:.2f} s (generate {ours['generate_s']:.2f} + compile "
              f"{ours['compile_s']:.2f}; {ours['process_s']:.2f} s with interpreter start)\n"
              f"  ours with the kernels derived too (empty kernel cache) {f_tot:.2f} s\n"
              f"  baseline {b_tot:.2f} s (KanesMethod etc. {base['generate_s']:.2f} + compile "
              f"{base['compile_s']:.2f}); ratio {_ratio(o_tot, b_tot):.3f}  [target <= 3 s]",
              flush=True)

        m_ours = load_model(Path(ours["out_dir"]), "casadi")
        m_ref = load_model(Path(base["out_dir"]), "casadi")
        print("one C evaluation of xdot, alina_like ...", flush=True)
        us = time_model_xdot(m_ours)
        us_ldl = time_casadi_ldl(m_ref)
        us_ref = time_model_xdot(m_ref)
        lat = time_model_xdot(m_ours, chain=True)
        lat_ldl = time_casadi_ldl(m_ref, chain=True)
        out["xdot_us"] = {"ours": us, "baseline_casadi_ldl": us_ldl,
                          "reference_derivation_c": us_ref, "ratio": _ratio(us, us_ldl),
                          "target_us": 1.5, "ours_chained": lat,
                          "baseline_casadi_ldl_chained": lat_ldl,
                          "ratio_chained": _ratio(lat, lat_ldl)}
        print(f"  ours {us:.3f} us; baseline CasADi C + dense LDL {us_ldl:.3f} us; ratio "
              f"{_ratio(us, us_ldl):.3f}  [target <= 1.5 us]\n"
              f"  (reference derivation's C with the block solve: {us_ref:.3f} us)\n"
              f"  chained calls (each input from the previous output, as in an integrator): "
              f"ours {lat:.3f} us, baseline {lat_ldl:.3f} us, ratio {_ratio(lat, lat_ldl):.3f}",
              flush=True)

        print("integration, 600 s at 100 Hz ...", flush=True)
        loop_c = c_rk4_loop(m_ours)
        loop_ref = c_rk4_loop(m_ref)
        loop_base = 4 * 60000 * us_ldl * 1e-6
        py6, _ = python_loop(6.0, engine="python")
        fast_runs = [python_loop(600.0, engine="c")[0] for _ in range(3)]
        fast = min(fast_runs)
        out["integration_600s"] = {
            "c_rk4_ours_s": loop_c, "c_rk4_reference_derivation_s": loop_ref,
            "baseline_casadi_ldl_estimate_s": loop_base, "ratio": _ratio(loop_c, loop_base),
            "target_c_s": 0.5, "python_driven_s": fast, "python_driven_runs_s": fast_runs,
            "python_driven_python_engine_s": 100 * py6,
            "python_driven_ratio": _ratio(fast, 100 * py6), "target_python_s": 1.0}
        runs = ", ".join(f"{v:.3f}" for v in fast_runs)
        print(f"  pure C RK4: ours {loop_c:.3f} s; reference derivation's C {loop_ref:.3f} s; "
              f"baseline 240000 x LDL xdot = {loop_base:.3f} s; ratio "
              f"{_ratio(loop_c, loop_base):.3f}  [target <= 0.5 s]\n"
              f"  Python-driven (slosh laws, draining, suppression, 50 Hz Python GNC), C loop: "
              f"{fast:.3f} s (best of 3; runs {runs}); baseline the Python loop "
              f"{100 * py6:.2f} s (6 s simulated in {py6:.2f} s, x100); ratio "
              f"{_ratio(fast, 100 * py6):.4f}  [target <= 1 s]", flush=True)

    print("the generated plant from C (alina_like, 1e5 steps) ...", flush=True)
    pb = plant_bench(load_model("alina_like", backend="c"))
    out["plant"] = pb
    print(f"  step: median {pb['step_median_us']:.2f} us, worst {pb['step_worst_us']:.2f} us; "
          f"baseline the bare equations' RK4 step: median "
          f"{pb['baseline_equations_median_us']:.2f} us, worst "
          f"{pb['baseline_equations_worst_us']:.2f} us; ratio {pb['ratio_median']:.2f}\n"
          f"  600 s at 100 Hz through the plant API (commands 20 Hz, outputs 10 Hz): "
          f"{pb['api_600s_at_100Hz_s']:.3f} s", flush=True)

    print("scaling, K tanks of 3 modes (ours; baseline = reference derivation, K <= "
          f"{BASELINE_MAX_K}) ...", flush=True)
    out["scaling"] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for k in (1, 2, 4, 8, 16, 32):
            path = tmp / f"scale{k}.yaml"
            path.write_text(yaml.safe_dump(scaling_vehicle(k)))
            t = time.perf_counter()
            r = build(path, tmp / "ours", force=True)
            t_build = time.perf_counter() - t
            mk = load_model(r.out_dir, "casadi")
            row = {"K": k, "dof": mk.n_speeds, "generate_s": t_build,
                   "c_bytes": (r.out_dir / f"{mk.name}_model.c").stat().st_size,
                   "xdot_us": time_model_xdot(mk, n=2000, batches=20)}
            if k <= BASELINE_MAX_K:
                t = time.perf_counter()
                rb = build(path, tmp / "reference", force=True, reference=True)
                row["baseline_generate_s"] = time.perf_counter() - t
                mb = load_model(rb.out_dir, "casadi")
                row["baseline_c_bytes"] = (rb.out_dir / f"{mb.name}_model.c").stat().st_size
                row["baseline_xdot_us"] = time_casadi_ldl(mb, n=2000, batches=20)
            out["scaling"].append(row)
            line = (f"  K={k:2d} dof={mk.n_speeds:3d}  generate {t_build:6.2f} s  C "
                    f"{row['c_bytes'] / 1e3:7.1f} kB  xdot {row['xdot_us']:7.3f} us")
            if "baseline_generate_s" in row:
                line += (f"  | baseline {row['baseline_generate_s']:7.2f} s  "
                         f"{row['baseline_c_bytes'] / 1e3:7.1f} kB  "
                         f"{row['baseline_xdot_us']:7.3f} us")
            print(line, flush=True)

    print("closed loop: scenarios/alina_terminal.yaml to touchdown (engine c) ...", flush=True)
    out["closed_loop"] = cl = closed_loop()
    print(f"  {cl['flight_s']:.1f} s of flight in {cl['closed_loop_cpu_s']:.3f} s CPU "
          f"({cl['stopped']}); baseline the same steps without the GNC "
          f"{cl['baseline_open_loop_cpu_s']:.3f} s; ratio {cl['ratio']:.2f}\n"
          f"  GNC (gnc/alina.py): {cl['gnc_us_per_call']:.1f} us a call ({cl['gnc_calls']} "
          f"calls); baseline the plant's 5 steps between calls "
          f"{cl['plant_us_per_gnc_period']:.1f} us; ratio {cl['gnc_ratio_to_plant']:.2f}",
          flush=True)
    out["closed_loop_callisto"] = cc = closed_loop(None, "callisto_rtls", throttle=1.0)
    print(f"  callisto_rtls: {cc['flight_s']:.1f} s of flight in {cc['closed_loop_cpu_s']:.3f} s"
          f" CPU; baseline without the GNC {cc['baseline_open_loop_cpu_s']:.3f} s; ratio "
          f"{cc['ratio']:.2f}; GNC (gnc/callisto.py) {cc['gnc_us_per_call']:.1f} us a call, "
          f"baseline the plant's {cc['plant_us_per_gnc_period']:.1f} us between calls, ratio "
          f"{cc['gnc_ratio_to_plant']:.2f}", flush=True)
    workers = min(2, os.cpu_count() or 1)
    print(f"campaign: 20 runs of campaign_alina_terminal.yaml, {workers} workers ...",
          flush=True)
    out["campaign"] = cp = campaign_throughput(20, workers)
    print(f"  {cp['wall_s']:.1f} s: {cp['s_per_run_per_core']:.3f} s per run per core "
          f"[target <= 1.2 s]; baseline the runs' own mean {cp['run_mean_s']:.3f} s; ratio "
          f"{cp['ratio']:.2f}; 1000 runs on {cp['cores']} cores: "
          f"~{cp['extrapolated_1000_runs_min']:.1f} min (extrapolated)", flush=True)
    tables = tables_bench(quick=False)
    if tables is not None:
        out["tables"] = tables
    return out


if __name__ == "__main__":
    sys.exit(main())
