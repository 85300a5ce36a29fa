"""The command line of `slosh optimize` (runtime/apps/optimize.py, runtime/apps/mpc.py;
docs/optimal-control.md)."""

from __future__ import annotations

import json
from pathlib import Path

from slosh.generator.schema import InputError
from slosh.runtime.apps import mpc
from slosh.runtime.apps import optimize as opt
from slosh.runtime.apps.ocp_problem import OcpProblem, load_problem
from slosh.runtime.core.results import write_atomic

__all__ = ["add_optimize_parser", "cmd_optimize"]


def cmd_optimize(args) -> int:
    problem = load_problem(args.problem)
    if args.intervals:  # one grid: this one
        problem.intervals = args.intervals
        problem.coarse_intervals = None
    if args.degree:
        problem.degree = args.degree
    out = Path(args.out) if args.out else (problem.output or Path("results") / "optimize" /
                                           problem.name)
    if args.sweep:
        return opt.sweep(problem, args, out)
    if args.mpc:
        return _mpc(problem, out)
    pieces = opt.run_problem(problem, verbose=args.verbose, rigid=not args.no_rigid)
    written = opt.write_outputs(out, pieces["setup"], pieces["sol"], pieces["summary"],
                            pieces["replay_res"])
    written.append(opt.figure(out / "trajectory.png", pieces["setup"], pieces["sol"],
                          pieces["replay_res"], pieces.get("rigid")))
    for p in written:
        print(f"  wrote {p}")
    return 0 if pieces["sol"].converged else 1


def _mpc(problem: OcpProblem, out: Path) -> int:
    ref_path = out / "trajectory.npz"
    if not ref_path.is_file():
        raise InputError(str(problem.source), "--mpc", str(ref_path),
                         "the optimizer's trajectory (run `slosh optimize` on it first)")
    setup = opt.prepare(problem)
    ref = opt.load_solution(ref_path)
    if ref.names != setup.names:
        raise InputError(str(ref_path), "names", str(ref.names[:3]),
                         f"the problem's reduced state {setup.names[:3]}...")
    figs = mpc.fly(setup, ref)
    write_atomic(out / "mpc.json", lambda f: f.write(json.dumps(figs, indent=2) + "\n"),
                 text=True)
    print(f"  MPC: touchdown error {figs['touchdown_position_error_m']:.3f} m, speed "
          f"{figs['touchdown_speed_m_s']:.2f} m/s, max pendulum {figs['max_pendulum_deg']:.2f} "
          f"deg; solve time median {figs['solve_time_median_s']:.3f} s, worst "
          f"{figs['solve_time_worst_s']:.3f} s over {figs['updates']} updates")
    print(f"  wrote {out / 'mpc.json'}")
    return 0


def add_optimize_parser(sub) -> None:
    o = sub.add_parser("optimize", help="optimal trajectory of a problem file, replayed on the "
                       "C plant (docs/optimal-control.md)")
    o.add_argument("problem", type=Path)
    o.add_argument("--out", help="output folder (default results/optimize/<problem>/)")
    o.add_argument("--sweep", help="pendulum bounds in deg, comma separated (e.g. 15,10,5,2)")
    o.add_argument("--intervals", type=int, help="override grid.intervals (and solve on that "
                   "grid only)")
    o.add_argument("--degree", type=int, help="override grid.degree")
    o.add_argument("--no-rigid", action="store_true", help="skip the rigid-variant comparison")
    o.add_argument("--verbose", action="store_true", help="IPOPT's iteration log")
    o.add_argument("--mpc", action="store_true", help="fly the scenario with the nonlinear "
                   "MPC tracking the solution in the output folder (-> mpc.json)")
    o.set_defaults(func=cmd_optimize)


