"""Monte-Carlo campaigns (runtime/apps/campaign.py, docs/campaigns.md): reproducibility across
executors, resume after an interruption, failed runs, the distributions of the draws, and
clear errors for bad campaign files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from scipy import stats

from slosh.generator.schema import InputError
from slosh.runtime.apps.campaign import load_campaign, run_campaign
from slosh.runtime.cli import main
from tests.conftest import ROOT

SCENARIO = ROOT / "scenarios" / "one_tank_thrust.yaml"
M_LIQUID = 552.7946433  # kg, one_tank's liquid (vehicles/one_tank.yaml)

# Short runs (0.6 s simulated, 30 RK4 steps) keep the whole file fast; the dispersions touch
# both documents, a list element, a created mapping (`set`) and all three distributions.
BASE_SET = {
    "scenario.duration": 0.6,
    "scenario.step": 0.02,
    "scenario.damping": {"ratio": 0.01},
    "scenario.initial": {"angles_deg": {"fuel_1": [5.0, 0.0]}},
    "vehicle.tanks[0].liquid": None,
}
BASE_DISPERSIONS = [
    {"path": "vehicle.dry.mass", "distribution": "normal", "std": 5.0},
    {"path": "vehicle.dry.com[1]", "distribution": "uniform", "apply": "add", "low": -0.005,
     "high": 0.005},
    {"path": "vehicle.tanks[0].fixed.mass", "distribution": "normal", "apply": "scale",
     "std": 0.02},
    {"path": "scenario.damping.ratio", "distribution": "truncated_normal", "mean": 0.01,
     "std": 0.004, "low": 0.001, "high": 0.03},
    {"path": "scenario.initial.angles_deg.fuel_1[0]", "distribution": "normal", "std": 1.0},
    {"path": "scenario.force_S[2]", "distribution": "normal", "apply": "add", "std": 10.0},
]


def write_campaign(folder: Path, name: str = "campaign.yaml", **fields) -> Path:
    doc = {"scenario": str(SCENARIO), "runs": 6, "seed": 1234, "set": dict(BASE_SET),
           "dispersions": list(BASE_DISPERSIONS), "series": {"every": 5}}
    doc.update(fields)
    path = folder / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def table(out: Path):
    return pq.read_table(out / "results.parquet")


def without_wall(t):
    return t.drop_columns(["wall_s"])


def test_shipped_campaign_file_loads():
    plan = load_campaign(ROOT / "scenarios" / "campaign_one_tank.yaml")
    assert plan.runs == 100 and len(plan.dispersions) == 8
    assert plan.columns[0] == "vehicle.dry.mass"
    assert plan.nominal[0] == 500.0  # read from vehicles/one_tank.yaml, not hard-wired


FUEL_CSV = """fill, I0, m1, l1, h1, h_liq
0.166667, 4.6395, 98.460, 0.4331, 0.4417, 0.1
0.416667, 4.5798, 149.323, 0.2856, 0.3912, 0.25
0.666667, 7.8799, 156.166, 0.2731, 0.5842, 0.4
1.0, 33.8984, 156.986, 0.2716, 0.9414, 0.6
"""


def test_vehicle_from_document_equals_the_file_loader(tmp_path):
    from slosh.generator.schema import read_document
    from slosh.generator.vehicle import load_vehicle, vehicle_from_document

    for path in sorted((ROOT / "vehicles").glob("*.yaml")):
        doc = read_document(path, str(path))
        assert vehicle_from_document(doc, path) == load_vehicle(path), path.name
    # A table tank whose CSV file is relative to the vehicle file's folder.
    folder = tmp_path / "v"
    folder.mkdir()
    (folder / "fuel_table.csv").write_text(FUEL_CSV)
    doc = yaml.safe_load((ROOT / "vehicles" / "one_tank.yaml").read_text())
    tank = doc["tanks"][0]
    for key in ("fixed", "modes", "liquid"):
        del tank[key]
    tank.update(table={"against": "fill", "capacity": 829.192, "file": "fuel_table.csv"},
                liquid_mass=552.795)
    (folder / "one_tank.yaml").write_text(yaml.safe_dump(doc))
    spec = vehicle_from_document(yaml.safe_load(yaml.safe_dump(doc)), folder / "one_tank.yaml")
    assert spec == load_vehicle(folder / "one_tank.yaml")
    doc["tanks"][0]["liquid_mass"] = 400.0  # a dispersed load: other mode values, no file
    lighter = vehicle_from_document(doc, folder / "one_tank.yaml")
    assert lighter.tanks[0].modes[0].mass < spec.tanks[0].modes[0].mass
    with pytest.raises(InputError, match=r"one_tank\.yaml: tanks\[0\]\.liquid_mass: got -1"):
        doc["tanks"][0]["liquid_mass"] = -1.0
        vehicle_from_document(doc, folder / "one_tank.yaml")


# --- 1. same seed, same results, whatever the executor ---------------------------------------
def test_same_seed_same_results_serial_pool_and_dask(tmp_path):
    from distributed import LocalCluster

    path = write_campaign(tmp_path)
    plan = load_campaign(path)
    serial = run_campaign(plan, tmp_path / "serial", workers=1, progress=False, plots=False)
    pool = run_campaign(plan, tmp_path / "pool", workers=2, progress=False, plots=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        dask = run_campaign(plan, tmp_path / "dask", scheduler=cluster.scheduler_address,
                            progress=False, plots=False)
    ref = table(serial.out)
    assert ref.num_rows == 6 and ref.column("status").to_pylist() == ["ok"] * 6
    assert ref.column("run").to_pylist() == list(range(6))
    for other in (pool, dask):
        assert sorted(other.computed) == list(range(6))
        assert without_wall(table(other.out)).equals(without_wall(ref))
        for i in range(6):
            a = np.load(serial.out / "series" / f"run_{i:06d}.npz")
            b = np.load(other.out / "series" / f"run_{i:06d}.npz")
            assert list(a["names"]) == list(b["names"])
            for n in a["names"]:
                np.testing.assert_array_equal(a[n], b[n])
    # Not vacuous: the inputs are run i's own draws, they vary, and they drive the results.
    for i in range(6):
        assert [ref.column(c)[i].as_py() for c in plan.columns] == plan.draws(i)
    masses = ref.column("vehicle.dry.mass").to_pylist()
    assert len(set(masses)) == 6
    finals = ref.column("m_total_final").to_pylist()
    fixed = ref.column("vehicle.tanks[0].fixed.mass").to_pylist()
    modes = 156.1663296
    np.testing.assert_allclose(finals, np.add(masses, fixed) + modes, rtol=1e-12)
    other_seed = run_campaign(write_campaign(tmp_path, "seed2.yaml", seed=1235),
                              tmp_path / "seed2", progress=False, plots=False)
    assert not without_wall(table(other_seed.out)).equals(without_wall(ref))


# --- 2. interrupt and resume ------------------------------------------------------------------
def test_killed_campaign_resumes_without_losing_or_redoing_runs(tmp_path):
    path = write_campaign(tmp_path, runs=60)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "runtime", "campaign", str(path), "--out",
                             str(out), "--no-plots"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    runs = out / "runs"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if runs.is_dir() and len(list(runs.glob("run_*.json"))) >= 5:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the campaign finished before it could be interrupted"
    proc.send_signal(signal.SIGKILL)  # no clean-up of any kind: as a crash or a lost node
    proc.wait()
    proc.stderr.close()
    before = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns, p.read_bytes())
              for p in runs.glob("run_*.json")}
    assert 5 <= len(before) < 60
    for data in (v[2] for v in before.values()):
        json.loads(data)  # every run file is complete (atomic writes)
    # Leftover temporary files of a write cut short must not count as finished runs.
    (runs / ".run_000059.json.tmp123").write_text('{"run": 59, "stat')

    oc = run_campaign(path, out, progress=False, plots=False)
    done_before = {int(n[4:10]) for n in before}
    assert set(oc.computed) == set(range(60)) - done_before  # nothing redone, nothing missed
    assert len(oc.computed) == len(set(oc.computed))
    assert oc.skipped == len(before) and oc.incomplete == []
    for name, (ino, mtime, data) in before.items():
        p = runs / name
        assert (p.stat().st_ino, p.stat().st_mtime_ns, p.read_bytes()) == (ino, mtime, data)
    resumed = table(out)
    assert resumed.column("run").to_pylist() == list(range(60))
    # ... and the result is the one an uninterrupted campaign gives.
    fresh = run_campaign(path, tmp_path / "fresh", progress=False, plots=False)
    assert without_wall(resumed).equals(without_wall(table(fresh.out)))


def test_deleted_runs_are_redone_and_a_campaign_can_be_extended(tmp_path):
    path = write_campaign(tmp_path, runs=5)
    out = tmp_path / "out"
    run_campaign(path, out, progress=False, plots=False)
    full = table(out)
    for i in (1, 3):  # as if those two had not finished
        (out / "runs" / f"run_{i:06d}.json").unlink()
    oc = run_campaign(path, out, progress=False, plots=False)
    assert sorted(oc.computed) == [1, 3] and oc.skipped == 3
    assert without_wall(table(out)).equals(without_wall(full))
    # More runs of the same campaign: only the new indices are computed.
    oc = run_campaign(write_campaign(tmp_path, runs=8), out, progress=False, plots=False)
    assert sorted(oc.computed) == [5, 6, 7]
    assert table(out).column("run").to_pylist() == list(range(8))
    # Other settings in the same folder would mix two campaigns: refused.
    with pytest.raises(InputError, match="other settings"):
        run_campaign(write_campaign(tmp_path, seed=99), out, progress=False, plots=False)


def test_ctrl_c_keeps_finished_runs_and_exits_130(tmp_path):
    path = write_campaign(tmp_path, runs=300)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "runtime", "campaign", str(path), "--out",
                             str(out), "--workers", "2", "--no-plots"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs").is_dir() and len(list((out / "runs").glob("run_*.json"))) >= 4:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "interrupted" in err and "Traceback" not in err
    finished = sorted(int(p.stem[4:]) for p in (out / "runs").glob("run_*.json"))
    assert 4 <= len(finished) < 300
    # The table was merged from what had finished, before exiting.
    assert table(out).column("run").to_pylist() == finished


def test_runs_reuse_the_model_loaded_once(tmp_path, monkeypatch):
    import slosh.runtime.core.model

    plan = load_campaign(write_campaign(tmp_path, runs=3))

    def no_reload(*args, **kwargs):
        raise AssertionError("a run loaded the model again")

    monkeypatch.setattr(slosh.runtime.core.model, "load_model", no_reload)
    oc = run_campaign(plan, tmp_path / "out", progress=False, plots=False)
    assert table(oc.out).column("status").to_pylist() == ["ok"] * 3


# --- 3. failed runs ---------------------------------------------------------------------------
HOOK = '''
def metrics(results):
    m = float(results.channel("m_total")[-1])
    if m > 1100.0:
        raise RuntimeError(f"too heavy: {m:.1f} kg")
    return {"hook_m_final": m, "hook_ok": True}
'''


def test_failed_runs_are_recorded_and_the_campaign_goes_on(tmp_path):
    (tmp_path / "hook.py").write_text(HOOK)
    path = write_campaign(
        tmp_path, runs=12, seed=7, metrics="hook.py:metrics",
        set={"scenario.duration": 0.2, "scenario.step": 0.02},
        dispersions=[{"path": "vehicle.dry.mass", "distribution": "uniform", "low": -300.0,
                      "high": 700.0}])
    oc = run_campaign(path, tmp_path / "out", progress=False)
    rows = table(oc.out).to_pylist()
    assert [r["run"] for r in rows] == list(range(12))
    kinds = set()
    for r in rows:
        mass = r["vehicle.dry.mass"]
        if mass <= 0:  # an invalid vehicle: the loader's message, naming file, field, value
            kinds.add("invalid")
            assert r["status"] == "failed"
            assert "one_tank.yaml: dry.mass: got" in r["error"]
            assert "expected a number > 0" in r["error"]
            assert r["max_angle_deg"] is None
        elif mass + M_LIQUID > 1100.0:  # the hook raised
            kinds.add("hook")
            assert r["status"] == "failed"
            assert r["error"].startswith("RuntimeError: too heavy")
        else:
            kinds.add("ok")
            assert r["status"] == "ok" and r["error"] == "" and r["hook_ok"] is True
            assert r["hook_m_final"] == pytest.approx(mass + M_LIQUID, rel=1e-12)
            assert (oc.out / "series" / f"run_{r['run']:06d}.npz").is_file()
    assert kinds == {"invalid", "hook", "ok"}  # the seed gives all three cases
    s = json.loads((oc.out / "summary.json").read_text())
    assert s["ok"] + s["failed"] == 12 and s["ok"] == sum(r["status"] == "ok" for r in rows)
    assert (oc.out / "plots" / "histograms.png").stat().st_size > 0
    assert oc.summary["columns"]["hook_m_final"]["count"] == s["ok"]


# --- 4. the draws have the stated distributions -----------------------------------------------
def test_dispersions_have_the_stated_distributions(tmp_path):
    path = write_campaign(tmp_path, runs=4000, seed=2026, dispersions=[
        {"path": "vehicle.dry.mass", "distribution": "normal", "mean": 480.0, "std": 7.0},
        {"path": "vehicle.dry.com[1]", "distribution": "uniform", "low": -0.01, "high": 0.03},
        {"path": "scenario.damping.ratio", "distribution": "truncated_normal", "mean": 0.01,
         "std": 0.004, "low": 0.006, "high": 0.03},
        {"path": "vehicle.dry.inertia[1]", "distribution": "normal", "apply": "scale",
         "std": 0.05},
    ])
    plan = load_campaign(path)
    draws = np.array([plan.draws(i) for i in range(plan.runs)])
    mass, com, ratio, inertia = draws.T
    assert stats.kstest(mass, "norm", args=(480.0, 7.0)).pvalue > 0.01
    assert stats.kstest(com, "uniform", args=(-0.01, 0.04)).pvalue > 0.01
    a, b = (0.006 - 0.01) / 0.004, (0.03 - 0.01) / 0.004
    assert stats.kstest(ratio, "truncnorm", args=(a, b, 0.01, 0.004)).pvalue > 0.01
    assert ratio.min() >= 0.006 and ratio.max() <= 0.03
    assert stats.kstest(inertia / 400.0, "norm", args=(1.0, 0.05)).pvalue > 0.01
    # The test has power: the wrong law is rejected on the same samples.
    assert stats.kstest(ratio, "norm", args=(0.01, 0.004)).pvalue < 1e-6
    assert stats.kstest(mass, "norm", args=(481.0, 7.0)).pvalue < 1e-6
    # Run i's draws depend on (seed, i) only: not on the order or the number of runs.
    short = load_campaign(write_campaign(tmp_path, "short.yaml", runs=3, seed=2026,
                                         dispersions=yaml.safe_load(path.read_text())[
                                             "dispersions"]))
    assert short.draws(2) == list(draws[2]) and plan.draws(3999) == list(draws[3999])
    assert abs(np.corrcoef(mass, com)[0, 1]) < 0.05


NOISY_GNC = """
import numpy as np


def make(model, spec, options):
    rng = np.random.default_rng(options["seed"])

    def control(t, view):  # a noisy lateral force: sensor noise fed through to the actuator
        return {"force_S": [0.0, float(rng.normal(0.0, options["sigma"])), 0.0]}

    return control
"""


def test_run_seed_makes_scenario_noise_reproducible_per_run(tmp_path):
    (tmp_path / "noisy_gnc.py").write_text(NOISY_GNC)
    doc = yaml.safe_load(SCENARIO.read_text())
    doc["vehicle"] = str(ROOT / "vehicles" / "one_tank.yaml")
    doc["gnc"] = {"python": "noisy_gnc:make", "rate": 10.0, "options": {"seed": 0, "sigma": 0.0}}
    (tmp_path / "noisy.yaml").write_text(yaml.safe_dump(doc))
    # No dispersion at all: the runs differ only by their seeds.
    plan = load_campaign(write_campaign(
        tmp_path, scenario="noisy.yaml", runs=4, run_seed="scenario.gnc.options.seed",
        set={"scenario.duration": 0.6, "scenario.step": 0.02, "scenario.gnc.options.sigma": 30.0},
        dispersions=[]))
    a = table(run_campaign(plan, tmp_path / "a", progress=False, plots=False).out)
    b = table(run_campaign(plan, tmp_path / "b", workers=2, progress=False, plots=False).out)
    assert without_wall(a).equals(without_wall(b))
    seeds = a.column("run_seed").to_pylist()
    assert seeds == [plan.seed_of(i) for i in range(4)] and len(set(seeds)) == 4
    assert all(0 <= s < 2**63 for s in seeds)
    docs, _ = plan.documents(2)
    assert docs["scenario"]["gnc"]["options"]["seed"] == seeds[2]
    # The noise differs between runs (each has its own seed) and drives the result.
    assert len(set(a.column("r_N_y").to_pylist())) == 4
    # The run seed comes from its own stream: adding it leaves the draws as they were.
    sigma = [{"path": "scenario.gnc.options.sigma", "distribution": "uniform", "low": 20.0,
              "high": 40.0}]

    def sigma_plan(name: str, **fields):
        return load_campaign(write_campaign(tmp_path, name, scenario="noisy.yaml", runs=4,
                                            set={"scenario.duration": 0.1}, dispersions=sigma,
                                            **fields))

    with_seed = sigma_plan("s1.yaml", run_seed="scenario.gnc.options.seed")
    without = sigma_plan("s0.yaml")
    assert [with_seed.draws(i) for i in range(4)] == [without.draws(i) for i in range(4)]


# --- 5. bad campaign files --------------------------------------------------------------------
BAD = [
    ({"dispersion": []}, "dispersion", "'dispersion'", "did you mean 'dispersions'"),
    ({"dispersions": [{"path": "vehicle.dry.mas", "distribution": "normal", "std": 1.0}]},
     "dispersions[0].path", "'vehicle.dry.mas'", "did you mean 'mass'"),
    ({"dispersions": [{"path": "vehicle.dry.com[3]", "distribution": "normal", "std": 1.0}]},
     "dispersions[0].path", "'vehicle.dry.com[3]'", "out of range"),
    ({"dispersions": [{"path": "vehicle.tanks[0].name", "distribution": "normal", "std": 1.0}]},
     "dispersions[0].path", "'vehicle.tanks[0].name'", "a number"),
    ({"dispersions": [{"path": "rocket.dry.mass", "distribution": "normal", "std": 1.0}]},
     "dispersions[0].path", "'rocket.dry.mass'", "'vehicle.' or 'scenario.'"),
    ({"dispersions": [{"path": "vehicle.dry.mass", "distribution": "normal", "std": -1.0}]},
     "dispersions[0].std", "-1.0", "a number > 0"),
    ({"dispersions": [{"path": "vehicle.dry.mass", "distribution": "uniform", "low": 2.0,
                       "high": 1.0}]},
     "dispersions[0].high", "1.0", "a number > low"),
    ({"dispersions": [{"path": "vehicle.dry.mass", "distribution": "uniform", "std": 1.0}]},
     "dispersions[0].std", "'std'", "one of the keys"),
    ({"dispersions": [{"path": "vehicle.dry.mass", "distribution": "gauss", "std": 1.0}]},
     "dispersions[0].distribution", "'gauss'", "'truncated_normal'"),
    ({"dispersions": [{"path": "vehicle.dry.mass", "distribution": "truncated_normal",
                       "mean": 0.0, "std": 1.0, "low": 50.0, "high": 60.0}]},
     "dispersions[0].low", "[50.0, 60.0]", "keep some probability"),
    ({"set": {**BASE_SET, "scenario.initial.angle_deg.fuel_1": [1.0, 0.0]}},
     "set.scenario.initial.angle_deg.fuel_1", "'scenario.initial.angle_deg.fuel_1'",
     "did you mean 'angles_deg'"),
    ({"runs": 0}, "runs", "0", "an integer 1.."),
    ({"run_seed": "scenario.gnc.options.seed"}, "run_seed", "'scenario.gnc.options.seed'",
     "scenario has no key 'gnc'"),
    ({"metrics": "nohook.py:f"}, "metrics", "'nohook.py:f'", "an existing Python file"),
]


@pytest.mark.parametrize(("fields", "where", "value", "expected"), BAD)
def test_bad_campaign_files_give_one_clear_line(tmp_path, capsys, fields, where, value,
                                                expected):
    path = write_campaign(tmp_path, **fields)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: {where}: got {value}: expected ")
    assert expected in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()  # nothing is started for a bad file


def test_bad_campaign_file_from_the_command_line(tmp_path):
    path = write_campaign(tmp_path, seed=-3)
    res = subprocess.run([sys.executable, "-m", "runtime", "campaign", str(path)], cwd=ROOT,
                         capture_output=True, text=True, env=dict(os.environ,
                                                                  PYTHONPATH=str(ROOT)))
    assert res.returncode == 2
    assert res.stderr == f"error: {path}: seed: got -3: expected an integer 0..{2**63 - 1}\n"


# --- 6. a distributed campaign over TLS -----------------------------------------------------
def _self_signed(folder: Path, name: str) -> tuple[Path, Path]:
    """A self-signed certificate for 127.0.0.1 (its own authority) and its key, by openssl."""
    cert, key = folder / f"{name}.pem", folder / f"{name}.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
                    "-subj", f"/CN={name}", "-addext", "subjectAltName=IP:127.0.0.1",
                    "-keyout", str(key), "-out", str(cert)], check=True, capture_output=True)
    return cert, key


def test_campaign_through_a_tls_scheduler_that_lets_no_one_else_in(tmp_path, capsys):
    """A scheduler and worker on loopback that speak TLS only and require certificates signed
    by the campaign's authority: the campaign with those certificates gives the serial
    results; a client without certificates, one with a certificate of another authority and
    a plain-TCP address with certificates are all refused, with one clear line."""
    from distributed import Client, LocalCluster
    from distributed.security import Security

    from slosh.runtime.apps.campaign import TLS

    cert, key = _self_signed(tmp_path, "campaign")
    sec = Security(tls_ca_file=str(cert), tls_scheduler_cert=str(cert),
                   tls_scheduler_key=str(key), tls_worker_cert=str(cert),
                   tls_worker_key=str(key), tls_client_cert=str(cert), tls_client_key=str(key),
                   require_encryption=True)
    plan = load_campaign(write_campaign(tmp_path, runs=3))
    serial = run_campaign(plan, tmp_path / "serial", progress=False, plots=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://",
                      host="127.0.0.1", security=sec, dashboard_address=":0") as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        tls = run_campaign(plan, tmp_path / "tls", scheduler=address, progress=False,
                           plots=False, tls=TLS(cert, cert, key))
        assert sorted(tls.computed) == [0, 1, 2]
        assert without_wall(table(tls.out)).equals(without_wall(table(serial.out)))
        with pytest.raises(Exception):  # noqa: B017 - any refusal: TLS handshake, timeout
            Client(address.replace("tls://", "tcp://"), timeout="3s")
        other_cert, other_key = _self_signed(tmp_path, "intruder")
        with pytest.raises(InputError, match="--scheduler.*accepts this client"):
            run_campaign(plan, tmp_path / "intruder", scheduler=address, progress=False,
                         plots=False, tls=TLS(other_cert, other_cert, other_key))
        with pytest.raises(InputError, match="--tls-ca, --tls-cert and --tls-key"):
            run_campaign(plan, tmp_path / "no_certs", scheduler=address, progress=False,
                         plots=False)
        with pytest.raises(InputError, match="a tls://host:port address"):
            run_campaign(plan, tmp_path / "tcp", scheduler=address.replace("tls", "tcp"),
                         progress=False, plots=False, tls=TLS(cert, cert, key))


# --- 7. what a worker loads once ----------------------------------------------------------------
def test_dispersed_vehicle_equals_a_fresh_load_and_reuses_the_tanks(monkeypatch):
    """Documents that differ in `dry` only: the spec of the first with the dry block of each
    equals vehicle_from_document of each (the tanks' Ritz solves are not redone); another
    tank block is loaded afresh; a bad dry value gives the loader's own message."""
    from dataclasses import replace

    from slosh.generator import vehicle as gv
    from slosh.generator.plant import context_sha256, plant_context
    from slosh.runtime.apps import campaign
    from slosh.runtime.core.plantloop import plant_sha256

    path = ROOT / "vehicles" / "alina_like.yaml"
    doc = yaml.safe_load(path.read_text())
    monkeypatch.setattr(campaign, "_SPECS", {})
    first = campaign.dispersed_vehicle(doc, path)
    for scale in (0.98, 1.03):
        d = yaml.safe_load(path.read_text())
        d["dry"]["mass"] *= scale
        d["dry"]["com"][1] += 0.004
        spec = campaign.dispersed_vehicle(d, path)
        assert spec == gv.vehicle_from_document(yaml.safe_load(yaml.safe_dump(d)), path)
        assert spec.tanks is first.tanks  # reused, not recomputed
        # the plant hash does not depend on the dry block or the loads (it is cached so)
        loaded = replace(spec, tanks=tuple(
            replace(t, liquid_mass=0.7 * t.liquid_mass) if t.liquid_mass else t
            for t in spec.tanks))
        assert plant_sha256(loaded) == context_sha256(plant_context(loaded))
    moved = yaml.safe_load(path.read_text())
    moved["tanks"][0]["position"][1] += 0.01
    moved_spec = campaign.dispersed_vehicle(moved, path)
    assert moved_spec.tanks != first.tanks
    assert plant_sha256(moved_spec) != plant_sha256(first)  # the hash sees the tanks
    bad = yaml.safe_load(path.read_text())
    bad["dry"]["mass"] = -1.0
    with pytest.raises(InputError, match=r"alina_like\.yaml: dry\.mass: got -1"):
        campaign.dispersed_vehicle(bad, path)


def test_alina_terminal_campaign_same_for_one_and_two_workers(tmp_path):
    """The shipped closed-loop campaign (cut to 3 runs of 4 s): one worker and two give the
    same table and series, though a worker reuses the vehicle's tanks, the GNC's design and
    plan and the plant hash from its earlier runs (runs 1 and 2 meet them cached in the
    serial case, fresh in the second pool worker)."""
    plan = load_campaign(ROOT / "scenarios" / "campaign_alina_terminal.yaml")
    plan.runs = 3
    plan.docs["scenario"]["duration"] = 4.0
    serial = run_campaign(plan, tmp_path / "serial", workers=1, progress=False, plots=False)
    pool = run_campaign(plan, tmp_path / "pool", workers=2, progress=False, plots=False)
    ref = table(serial.out)
    assert ref.column("status").to_pylist() == ["ok"] * 3
    assert len(set(ref.column("vehicle.dry.mass").to_pylist())) == 3
    assert without_wall(table(pool.out)).equals(without_wall(ref))
    for i in range(3):
        a = np.load(serial.out / "series" / f"run_{i:06d}.npz")
        b = np.load(pool.out / "series" / f"run_{i:06d}.npz")
        for n in a["names"]:
            np.testing.assert_array_equal(a[n], b[n])


def test_progress_lines_have_an_eta_and_end_at_100_percent(tmp_path, capsys):
    """Without a terminal: a line per tenth of the runs with the elapsed time and an ETA, the
    last one at 100 % (and without an ETA)."""
    run_campaign(write_campaign(tmp_path, runs=5), tmp_path / "out", plots=False)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("campaign:")]
    assert len(lines) == 5
    assert all("elapsed, ETA" in ln for ln in lines[:-1])
    assert lines[-1].startswith("campaign: 5/5 runs (100 %, 0 failed)") and "ETA" not in lines[-1]
