"""Command line of the runtime (`python -m runtime …`) and the `slosh` umbrella command."""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from slosh.generator.schema import InputError


def _progress_bar(label: str):
    """A one-line progress bar on stderr (only when it is a terminal)."""
    state = {"last": -1}
    tty = sys.stderr.isatty()

    def show(frac: float) -> None:
        pct = int(100 * min(max(frac, 0.0), 1.0))
        if pct == state["last"]:
            return
        state["last"] = pct
        if tty:
            bar = "#" * (pct // 4)
            print(f"\r{label} [{bar:<25}] {pct:3d}%", end="", file=sys.stderr, flush=True)
            if pct == 100:
                print(file=sys.stderr)
        elif pct % 25 == 0:
            print(f"{label}: {pct}%", file=sys.stderr, flush=True)

    return show


def cmd_simulate(args) -> int:
    from slosh.runtime.core.model import load_model
    from slosh.runtime.core.scenario import check_against_model, load_scenario, set_engine
    from slosh.runtime.core.simulate import run

    sc = load_scenario(args.scenario)
    if args.backend:
        sc.backend = args.backend
    if args.engine:
        set_engine(sc, args.engine)
    model = load_model(sc.vehicle, backend=sc.backend)
    check_against_model(sc, model)
    res = run(sc, model, progress=_progress_bar(f"simulate {model.name}"))
    # --out DIR overrides the scenario's output folder (file names kept, CSV and NPZ both
    # written); without it, the scenario's output paths, or results/<scenario stem>.csv/.npz.
    if args.out:
        out_dir = Path(args.out)
        csv_path = out_dir / (sc.csv.name if sc.csv else f"{sc.source.stem}.csv")
        npz_path = out_dir / (sc.npz.name if sc.npz else f"{sc.source.stem}.npz")
    elif sc.csv or sc.npz:
        csv_path, npz_path = sc.csv, sc.npz
    else:
        csv_path = Path("results") / f"{sc.source.stem}.csv"
        npz_path = Path("results") / f"{sc.source.stem}.npz"
    written = [p for p in (csv_path and res.write_csv(csv_path),
                           npz_path and res.write_npz(npz_path)) if p]
    info = res.info
    flown = info["duration"]  # shorter than requested when a stop condition ended the run
    rt = flown / info["wall_seconds"] if info["wall_seconds"] > 0 else float("inf")
    print(f"{model.name}: {flown:g} s simulated in {info['wall_seconds']:.2f} s "
          f"({rt:.1f}x real time, {info['backend']} backend, {info['integrator']}, "
          f"{info['engine']} loop)")
    if info.get("stopped"):
        print(f"  stopped: {info['stopped']}")
    for t, what, event in res.events:
        print(f"  event t = {t:.6g} s: {what} {event}")
    for w in info.get("warnings", []):
        print(f"  warning: {w}")
    for p in written:
        print(f"  wrote {p}")
    return 0


def cmd_new(args) -> int:
    from slosh.generator.starter import write_starter

    for path in write_starter(args.name, args.dir):
        print(f"wrote {path}")
    print(f"next: slosh build {Path(args.dir) / (args.name + '.yaml')}  then  "
          f"slosh simulate {Path(args.dir) / (args.name + '_hover.yaml')}")
    return 0


def _generator_command(sub, name: str, help_text: str) -> None:
    """`slosh build|fmu …`: handed to the generator's own command line (its --help too)."""
    g = sub.add_parser(name, help=help_text, add_help=False)
    g.add_argument("args", nargs=argparse.REMAINDER)

    def run(args) -> int:
        from slosh.generator.cli import main as generator_main

        return generator_main([name, *args.args])

    g.set_defaults(func=run)


def build_parser(prog: str = "python -m runtime",
                 umbrella: bool = False) -> argparse.ArgumentParser:
    """The runtime's jobs; with `umbrella` (the `slosh` command) also the generator's and
    `new`, so that `slosh --help` lists every job."""
    from slosh.generator import __version__

    parser = argparse.ArgumentParser(
        prog=prog, description="slosh: equations of motion of vehicles with propellant slosh "
        "(Kane's method) as CasADi and C, and the runtime that flies them.")
    parser.add_argument("--version", action="version", version=f"slosh {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="JOB")
    if umbrella:
        _generator_command(sub, "build", "derive and emit a vehicle's model (-> ./generated/)")
        _generator_command(sub, "fmu", "export FMI 2.0 or 3.0 FMUs of a vehicle (--fmi 3)")
        n = sub.add_parser("new", help="write a starter vehicle file and scenario")
        n.add_argument("kind", choices=("vehicle",))
        n.add_argument("name", help="vehicle name (an identifier: letters, digits, _)")
        n.add_argument("--dir", default=".", help="folder to write into (default: here)")
        n.set_defaults(func=cmd_new)
    s = sub.add_parser("simulate", help="run a scenario file")
    s.add_argument("scenario", type=Path)
    s.add_argument("--backend", choices=("c", "casadi"), help="override the scenario's backend")
    s.add_argument("--engine", choices=("python", "c"),
                   help="override the scenario's step loop (c: the same loop in C, faster)")
    s.add_argument("--out", help="folder for results (default: as in the scenario, or results/)")
    s.set_defaults(func=cmd_simulate)
    from slosh.runtime.apps.linearize import add_linearize_parser

    add_linearize_parser(sub)
    from slosh.runtime.apps.campaign import add_campaign_parser

    add_campaign_parser(sub)
    from slosh.runtime.apps.casestudy import add_casestudy_parser

    add_casestudy_parser(sub)
    from slosh.runtime.apps.freqmap import add_freqmap_parser

    add_freqmap_parser(sub)
    from slosh.runtime.apps.frequency import add_frequency_parser
    from slosh.runtime.apps.replay import add_replay_parser
    from slosh.runtime.apps.study import add_study_parser

    add_study_parser(sub)
    from slosh.runtime.apps.optimize_cli import add_optimize_parser

    add_optimize_parser(sub)
    add_frequency_parser(sub)
    add_replay_parser(sub)
    b = sub.add_parser("bench", help="benchmarks with same-run baselines (make bench)")
    b.add_argument("--quick", action="store_true",
                   help="short versions of every figure (seconds; run by the test suite)")
    b.add_argument("--out", type=Path, help="where the figures go (default results/bench.json)")
    b.set_defaults(func=lambda args: importlib.import_module("slosh.runtime.apps.bench").main(
        quick=args.quick, out=args.out))
    return parser


def main(argv: list[str] | None = None, umbrella: bool = False) -> int:
    from slosh.runtime.core.model import ModelError

    parser = build_parser("slosh", umbrella=True) if umbrella else build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (InputError, ModelError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except FloatingPointError as err:  # the integrators' one-line "state became non-finite"
        where = getattr(args, "scenario", args.command)
        print(f"error: {where}: simulation failed: {err}", file=sys.stderr)
        return 2


def slosh_main() -> int:
    """The `slosh` command: every job of the generator and the runtime."""
    return main(sys.argv[1:], umbrella=True)
