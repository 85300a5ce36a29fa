"""`make bench` keeps working: its quick mode (`python -m runtime bench --quick`) runs every
benchmark's code path, and each figure is sane (times positive and finite, ratios against
their same-run baselines finite and positive). The figures themselves are for the bench, not
for a test: the machine is shared."""

from __future__ import annotations

import json
import math
import subprocess
import sys

from tests.conftest import ROOT


def _numbers(node, path=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numbers(v, f"{path}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path, float(node)


def test_bench_quick_runs_and_its_figures_are_sane(tmp_path):
    dest = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "runtime", "bench", "--quick", "--out",
                           str(dest)], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    figures = json.loads(dest.read_text())
    assert figures["quick"] is True
    ratios = {p: v for p, v in _numbers(figures) if "ratio" in p.rsplit(".", 1)[-1]}
    expected = {".xdot_us.ratio", ".integration.python_driven_ratio", ".plant.ratio_median",
                ".closed_loop.ratio", ".closed_loop.gnc_ratio_to_plant", ".campaign.ratio",
                ".closed_loop_callisto.gnc_ratio_to_plant"}
    assert expected <= ratios.keys()
    for path, v in ratios.items():
        assert math.isfinite(v) and v > 0.0, (path, v)
    for path, v in _numbers(figures):
        if path.endswith(("_s", "_us", "_min")):
            assert math.isfinite(v) and v > 0.0, (path, v)
    assert figures["campaign"]["ok"] == figures["campaign"]["runs"] == 2
    assert figures["closed_loop"]["flight_s"] > 4.9
    # the lines a user reads name the same figures
    assert "ratio" in proc.stdout and "closed loop" in proc.stdout and "campaign" in proc.stdout
