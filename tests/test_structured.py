"""The structured generator (per-body kernels, generator/bodies.py and assemble.py) gives the same
equations as the reference derivation (one KanesMethod for the whole vehicle, generator/kane.py),
in both backends, and its closed-form pendulum elimination equals a dense solve."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from slosh.generator.build import build
from slosh.generator.structured_solve import solve_arrowhead
from slosh.runtime.core.model import load_model
from tests.conftest import ROOT, random_point

TOL = 1e-10


def rel_err(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _axes(yaw_deg: float, pitch_deg: float) -> tuple[list[float], list[float]]:
    """x_T, y_T in F_S components for a tank turned by yaw about z_S, then pitch about y."""
    cy, sy = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    cp, sp = math.cos(math.radians(pitch_deg)), math.sin(math.radians(pitch_deg))
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    C = Rz @ Ry
    return C[:, 0].tolist(), C[:, 1].tolist()


def mixed_vehicle() -> dict:
    """three_tank (1, 2, 3 modes) with the 3-mode tank tilted about two axes, plus a rotated
    tank without slosh modes (fixed liquid with a full inertia)."""
    doc = yaml.safe_load((ROOT / "vehicles" / "three_tank.yaml").read_text())
    doc["name"] = "mixed"
    x_axis, y_axis = _axes(25.0, -12.0)
    doc["tanks"][2]["x_axis"], doc["tanks"][2]["y_axis"] = x_axis, y_axis
    x_axis, y_axis = _axes(-40.0, 30.0)
    doc["tanks"].append({
        "name": "gas", "position": [0.3, -0.2, 0.5], "x_axis": x_axis, "y_axis": y_axis,
        "fluid": "helium", "slosh_modes": 0,
        "fixed": {"mass": 20.0, "height": 0.15, "inertia": [1.0, 2.0, 3.0]},
    })
    return doc


VEHICLES = ("one_tank", "three_tank", "alina_like", "mixed")


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """pair(name) -> (reference CasADi model, {backend: structured model}), built once."""
    root = tmp_path_factory.mktemp("structured")
    cache: dict = {}

    def get(name: str):
        if name not in cache:
            if name == "mixed":
                path = root / "mixed.yaml"
                path.write_text(yaml.safe_dump(mixed_vehicle()))
            else:
                path = ROOT / "vehicles" / f"{name}.yaml"
            ref = build(path, root / "reference", force=True, reference=True)
            fast = build(path, root / "structured", force=True)
            cache[name] = (load_model(ref.out_dir, "casadi"),
                           {b: load_model(fast.out_dir, b) for b in ("c", "casadi")})
        return cache[name]

    return get


@pytest.mark.parametrize("backend", ["c", "casadi"])
@pytest.mark.parametrize("name", VEHICLES)
def test_structured_equals_reference(pair, name, backend):
    ref, fast = pair(name)
    m = fast[backend]
    assert m.manifest["derivation"] == "structured" and ref.manifest["derivation"] == "reference"
    for key in ("states", "inputs", "params", "outputs", "nominal_params", "initial_state"):
        assert m.manifest[key] == ref.manifest[key], key
    rng = np.random.default_rng(17)
    worst: dict[str, float] = {}
    for _ in range(8):
        x, u, p = random_point(ref, rng, rates=True)
        got = {"xdot": m.xdot(x, u, p), "outputs": m.outputs_at(x, u, p),
               "mass_matrix": m.mass_matrix(x, p), "forcing": m.forcing(x, u, p)}
        want = {"xdot": ref.xdot(x, u, p), "outputs": ref.outputs_at(x, u, p),
                "mass_matrix": ref.mass_matrix(x, p), "forcing": ref.forcing(x, u, p)}
        for key in got:
            worst[key] = max(worst.get(key, 0.0), rel_err(got[key], want[key]))
        # every output channel on its own scale, not just relative to the largest one
        for i, n in enumerate(ref.outputs):
            scale = max(abs(want["outputs"][i]), 1e-6)
            assert abs(got["outputs"][i] - want["outputs"][i]) <= 1e-9 * scale, n
    assert max(worst.values()) <= TOL, worst


@pytest.mark.parametrize("name", VEHICLES)
def test_reference_c_equals_reference_casadi(pair, name):
    """The template's reference branch (dense blocks, block solve) compiled and checked: the
    bench's baseline C must be the same model as the reference CasADi functions."""
    ref, _fast = pair(name)
    ref_c = load_model(ref.folder, "c")
    rng = np.random.default_rng(29)
    for _ in range(4):
        x, u, p = random_point(ref, rng, rates=True)
        assert rel_err(ref_c.xdot(x, u, p), ref.xdot(x, u, p)) <= TOL
        assert rel_err(ref_c.outputs_at(x, u, p), ref.outputs_at(x, u, p)) <= TOL
        assert rel_err(ref_c.mass_matrix(x, p), ref.mass_matrix(x, p)) <= TOL
        assert rel_err(ref_c.forcing(x, u, p), ref.forcing(x, u, p)) <= TOL


@pytest.mark.parametrize("name", VEHICLES)
def test_structured_equals_reference_in_any_chart(pair, name):
    """Chart mixes (docs/conventions.md "Pendulum charts"): the reference derivation carries
    each mode's chart as a symbol (base axes y_M, z_M), the structured one rotates the kernel
    vectors; all four implementations agree."""
    ref, fast = pair(name)
    ref_c = load_model(ref.folder, "c")
    rng = np.random.default_rng(31)
    for _ in range(4):
        x, u, p = random_point(ref, rng, rates=True)
        chart = rng.integers(0, 2, size=ref.n_modes)
        want_x, want_y = ref.xdot(x, u, p, chart), ref.outputs_at(x, u, p, chart)
        for m in (fast["c"], fast["casadi"], ref_c):
            assert rel_err(m.xdot(x, u, p, chart), want_x) <= TOL
            assert rel_err(m.outputs_at(x, u, p, chart), want_y) <= TOL
        for m in (fast["c"], ref_c):  # the C blocks in that chart
            M, f = m.mass_matrix(x, p, chart), m.forcing(x, u, p, chart)
            n2 = 2 * m.n_modes
            assert rel_err(np.linalg.solve(M, f), np.r_[want_x[7:13], want_x[13 + n2:]]) <= TOL


@pytest.mark.parametrize("name", VEHICLES)
def test_mass_matrix_blocks_equal_reference(pair, name):
    """Block by block (hub, coupling, pendulum), and the zero pattern of the arrowhead."""
    ref, fast = pair(name)
    m = fast["c"]
    rng = np.random.default_rng(23)
    x, _u, p = random_point(ref, rng)
    M, Mr = m.mass_matrix(x, p), ref.mass_matrix(x, p)
    assert rel_err(M[:6, :6], Mr[:6, :6]) <= TOL
    for j in range(m.n_modes):
        c = slice(6 + 2 * j, 8 + 2 * j)
        assert rel_err(M[:6, c], Mr[:6, c]) <= TOL
        assert rel_err(M[c, c], Mr[c, c]) <= TOL
        for k in range(m.n_modes):
            if k != j:
                assert not np.any(M[c, 6 + 2 * k: 8 + 2 * k])


@pytest.mark.parametrize("name", VEHICLES)
def test_closed_form_elimination_equals_dense_solve(pair, name):
    """xdot eliminates each pendulum in closed form (rank-one hub update), never forming the
    blocks; the dense M, f of the same model must give the same accelerations."""
    _ref, fast = pair(name)
    for backend in ("c", "casadi"):
        m = fast[backend]
        rng = np.random.default_rng(31)
        for _ in range(5):
            x, u, p = random_point(m, rng)
            dense = np.linalg.solve(m.mass_matrix(x, p), m.forcing(x, u, p))
            xd = m.xdot(x, u, p)
            _angles, rates = m.slice_modes()
            assert rel_err(np.concatenate([xd[7:13], xd[rates]]), dense) <= 1e-9


def test_singular_joint_and_zero_mass_are_reported_by_structured_c(pair):
    from slosh.runtime.core.model import ModelError

    _ref, fast = pair("mixed")
    m = fast["c"]
    x = m.initial_state()
    x[m.index("x", "theta_z_hyd_2")] = np.pi / 2
    with pytest.raises(ModelError):
        m.xdot(x, np.zeros(m.nu), m.nominal_params())
    p = m.nominal_params()
    p[m.index("p", "m_ox_2")] = 0.0  # as the block solve on D = m G: singular
    with pytest.raises(ModelError):
        m.xdot(m.initial_state(), np.zeros(m.nu), p)
    x[m.index("x", "theta_z_hyd_2")] = 0.2
    assert np.all(np.isfinite(m.xdot(x, np.zeros(m.nu), m.nominal_params())))


def test_arrowhead_solve_equals_dense_solve():
    """generator/structured_solve.py on floats: a random SPD arrowhead system."""
    rng = np.random.default_rng(2)
    n_m = 5
    n = 6 + 2 * n_m
    for _ in range(10):
        J = rng.normal(size=(n, n))
        M = J @ J.T + n * np.eye(n)
        for a in range(n_m):  # pendula couple only through the hub
            for b in range(n_m):
                if a != b:
                    M[6 + 2 * a: 8 + 2 * a, 6 + 2 * b: 8 + 2 * b] = 0.0
        M += n * np.eye(n)  # keep it positive definite after zeroing
        f = rng.normal(size=n)
        A = M[:6, :6].tolist()
        B = [M[:6, 6 + 2 * j: 8 + 2 * j].tolist() for j in range(n_m)]
        D = [M[6 + 2 * j: 8 + 2 * j, 6 + 2 * j: 8 + 2 * j].tolist() for j in range(n_m)]
        f_p = [f[6 + 2 * j: 8 + 2 * j].tolist() for j in range(n_m)]
        a, b = solve_arrowhead(A, B, D, f[:6].tolist(), f_p, math.sqrt)
        got = np.concatenate([a, np.ravel(b)])
        assert rel_err(got, np.linalg.solve(M, f)) <= 1e-12


def test_kernels_are_vehicle_independent_and_manifest_records_costs(pair):
    """Only the tables differ between vehicles; the manifest records operation counts and code
    size per function."""
    _r1, f1 = pair("one_tank")
    _r2, f2 = pair("alina_like")
    man1, man2 = f1["c"].manifest, f2["c"].manifest
    src1 = (f1["c"].folder / "one_tank_model.c").read_text()
    src2 = (f2["c"].folder / "alina_like_model.c").read_text()
    kernels = [k for k in man1["c_function_bytes"] if k.startswith("k_")]
    assert {"k_pend", "k_mode_red", "k_rigid_sum", "k_rigid_tot", "k_hub"} <= set(kernels)
    for k in kernels:
        assert man1["c_function_bytes"][k] == man2["c_function_bytes"][k], k
        start = src1.index(f"static void {k}(")
        body = src1[start: src1.index("\n}\n", start)]
        assert body in src2, k
    for man in (man1, man2):
        assert set(man["operations"]) >= {"pend", "mode_red", "rigid_sum", "rigid_tot", "hub"}
        assert all(v["sympy_ops"] > 0 for v in man["operations"].values())
        assert set(man["c_function_bytes"]) >= {f"{man['name']}_{f}" for f in
                                                ("xdot", "outputs", "mass_matrix", "forcing",
                                                 "rk4_step")}
        assert all(n > 0 for n in man["casadi_instructions"].values())
    # the per-call kernel cost grows with the vehicle, the kernels themselves do not
    assert man2["c_kernel_ops_per_call"]["xdot"] > man1["c_kernel_ops_per_call"]["xdot"]


@pytest.mark.parametrize("k", [2, 4])
def test_cost_is_linear_in_the_number_of_tanks(tmp_path, k):
    """C size and the CasADi instructions of xdot (measured on the generated function, not
    the manifest's hand count): tanks of 3 modes each add the same amount."""
    def vehicle(n: int) -> dict:
        doc = yaml.safe_load((ROOT / "vehicles" / "three_tank.yaml").read_text())
        hyd = doc["tanks"][2]
        tanks = []
        for i in range(n):
            t = dict(hyd, name=f"t{i}", position=[0.5, 0.1 * i, -0.6 + 0.05 * i])
            tanks.append(t)
        doc.update(name=f"lin{n}", tanks=tanks)
        return doc

    sizes, ops = [], []
    for n in (1, k, 2 * k):
        path = tmp_path / f"lin{n}.yaml"
        path.write_text(yaml.safe_dump(vehicle(n)))
        man = json.loads((build(path, tmp_path / "gen").out_dir / "manifest.json").read_text())
        sizes.append(man["code_bytes"][f"lin{n}_model.c"])
        ops.append(man["casadi_instructions"]["xdot"])
    for series in (sizes, ops):
        per_tank_a = (series[1] - series[0]) / (k - 1)
        per_tank_b = (series[2] - series[1]) / k
        assert per_tank_b == pytest.approx(per_tank_a, rel=0.05), series


def test_kernel_cache_gives_the_same_files(tmp_path, monkeypatch):
    """Kernels derived now, stored in an empty cache, or loaded from it (deriving is then
    forbidden): identical outputs."""
    import slosh.generator.kernels as gk

    src = ROOT / "vehicles" / "three_tank.yaml"
    cache = tmp_path / "kernels"
    outs = []
    for i, kc in enumerate((None, cache, cache)):
        if i == 2:
            monkeypatch.setattr(gk, "derive_kernels", lambda: pytest.fail("derived again"))
        outs.append(build(src, tmp_path / f"gen{i}", force=True, kernel_cache=kc).out_dir)
        if kc is not None:
            assert len(list(cache.iterdir())) == 1  # one folder per generator version
    names = sorted(p.name for p in outs[0].iterdir())
    for other in outs[1:]:
        assert sorted(p.name for p in other.iterdir()) == names
        for n in names:
            assert (outs[0] / n).read_bytes() == (other / n).read_bytes(), n


def test_broken_kernel_cache_is_replaced(tmp_path, monkeypatch):
    """An unreadable cache entry is derived again and replaced (not derived at every build)."""
    import slosh.generator.kernels as gk

    src = ROOT / "vehicles" / "one_tank.yaml"
    cache = tmp_path / "kernels"
    build(src, tmp_path / "a", force=True, kernel_cache=cache)
    (folder,) = cache.iterdir()
    (folder / "kernels.json").write_text("{ not json")
    build(src, tmp_path / "b", force=True, kernel_cache=cache)
    assert json.loads((folder / "kernels.json").read_text())  # rewritten
    monkeypatch.setattr(gk, "derive_kernels", lambda: pytest.fail("derived again"))
    build(src, tmp_path / "c", force=True, kernel_cache=cache)
