"""Generated code: strict C99 with libm only, complete headers, deterministic and up to date."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from slosh.generator.build import build, is_up_to_date
from tests.conftest import ROOT, SHIPPED

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]


@pytest.mark.parametrize("name", SHIPPED)
def test_committed_outputs_are_up_to_date(name):
    assert is_up_to_date(ROOT / "vehicles" / f"{name}.yaml", ROOT / "generated" / name), (
        f"generated/{name} is stale: run `make generate` and commit")


@pytest.mark.parametrize("name", ["one_tank", "three_tank", "callisto_like"])
def test_regeneration_is_byte_identical(tmp_path, name):
    build(ROOT / "vehicles" / f"{name}.yaml", tmp_path, force=True)
    committed = ROOT / "generated" / name
    fresh = tmp_path / name
    names = json.loads((committed / "manifest.json").read_text())["files"]
    assert sorted(names) == sorted(p.name for p in fresh.iterdir())
    for fname in names:
        assert (committed / fname).read_bytes() == (fresh / fname).read_bytes(), fname


CORENAME_PROBE = """
import ctypes
import numpy, scipy.linalg  # noqa: F401 (load both OpenBLAS copies)
names = set()
with open("/proc/self/maps") as maps:
    paths = {line.split()[-1] for line in maps if "openblas" in line.lower() and ".so" in line}
for path in sorted(paths):
    lib = ctypes.CDLL(path)
    for symbol in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                   "openblas_get_corename"):
        if hasattr(lib, symbol):
            getattr(lib, symbol).restype = ctypes.c_char_p
            names.add(getattr(lib, symbol)().decode())
            break
print(",".join(sorted(names)))
"""


# (name, environment): three OpenBLAS kernels, which round differently (SSE3 without FMA, AVX,
# AVX2 with FMA), and numpy's own SIMD loops (tanh, ...) held at its x86-64-v2 baseline, which
# round differently from its AVX2 ones (as on a CPU with or without AVX2/AVX-512)
MACHINES = (
    ("Prescott", {"OPENBLAS_CORETYPE": "Prescott"}),
    ("SandyBridge", {"OPENBLAS_CORETYPE": "SandyBridge"}),
    ("Haswell", {"OPENBLAS_CORETYPE": "Haswell"}),
    ("numpy-baseline", {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}),
)


# every shipped vehicle, the methalox stage's ill-conditioned common-bulkhead LOX tank included:
# the tank tables come from arithmetic that is the same on every machine (docs/physics.md §3.4)
MACHINE_INDEPENDENT = SHIPPED


@pytest.mark.slow
def test_generation_is_machine_independent(tmp_path):
    """Every shipped vehicle regenerated in fresh processes (and a fresh cache, so no tank
    table or kernel is reused) as on other machines (MACHINES): every file byte-identical to
    generated/ (the default set-up is test_regeneration_is_byte_identical). The probe shows
    that the three OpenBLAS kernels really ran."""
    import os

    vehicles = [str(ROOT / "vehicles" / f"{name}.yaml") for name in MACHINE_INDEPENDENT]
    cores = {}
    for label, settings in MACHINES:
        env = {k: v for k, v in os.environ.items()
               if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
        env.update(settings, SLOSH_CACHE_DIR=str(tmp_path / f"cache-{label}"))
        out = tmp_path / label
        subprocess.run([sys.executable, "-m", "generator", "build", *vehicles, "--out", str(out),
                        "--force", "--quiet"], cwd=ROOT, env=env, check=True,
                       capture_output=True, text=True)
        if "OPENBLAS_CORETYPE" in settings:
            cores[label] = subprocess.run([sys.executable, "-c", CORENAME_PROBE], env=env,
                                          check=True, capture_output=True, text=True).stdout
        for name in MACHINE_INDEPENDENT:
            committed = ROOT / "generated" / name
            names = json.loads((committed / "manifest.json").read_text())["files"]
            assert sorted(names) == sorted(p.name for p in (out / name).iterdir())
            for fname in names:
                assert (committed / fname).read_bytes() == (out / name / fname).read_bytes(), (
                    f"{label}: {name}/{fname} differs from the committed file")
    assert len(set(cores.values())) == 3, cores  # three different kernels really ran


HARNESS = r"""
#include <stdio.h>
#include "{name}_model.h"
int main(void) {{
    double xdot[{NAME}_NX], y[{NAME}_NY], u[{NAME}_NU] = {{0.0}};
    int i, s;
    u[{NAME}_U_F_S_x] = 1000.0;
    s = {name}_xdot({name}_initial_state, u, {name}_nominal_params, xdot);
    s |= {name}_outputs({name}_initial_state, u, {name}_nominal_params, y);
    for (i = 0; i < {NAME}_NX; ++i) printf("%.17g\n", xdot[i]);
    printf("%.17g\n", y[{NAME}_Y_m_total]);
    return s;
}}
"""


@pytest.mark.parametrize("name", SHIPPED)
def test_c_compiles_strict_and_links_with_libm_only(tmp_path, model_of, name):
    gen = ROOT / "generated" / name
    (tmp_path / "main.c").write_text(HARNESS.format(name=name, NAME=name.upper()))
    exe = tmp_path / "harness"
    cmd = ["cc", *STRICT, "-O1", f"-I{gen}", str(gen / f"{name}_model.c"),
           str(tmp_path / "main.c"), "-o", str(exe), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    values = np.array([float(v) for v in out])
    m = model_of(name, "casadi")
    u = np.zeros(m.nu)
    u[0] = 1000.0
    expected = m.xdot(m.initial_state(), u, m.nominal_params())
    assert np.allclose(values[:-1], expected, rtol=1e-12, atol=1e-12)
    assert values[-1] == pytest.approx(sum(m.nominal_params()[[
        i for i, n in enumerate(m.params) if re.fullmatch(r"m_dry|m0_\w+|m_\w+_\d", n)]]))


@pytest.mark.parametrize("name", SHIPPED)
def test_header_names_every_vector_entry(name):
    gen = ROOT / "generated" / name
    header = (gen / f"{name}_model.h").read_text()
    manifest = json.loads((gen / "manifest.json").read_text())
    up = name.upper()
    for kind, letter in (("states", "X"), ("inputs", "U"), ("params", "P"), ("outputs", "Y")):
        for i, n in enumerate(manifest[kind]):
            assert re.search(rf"#define {up}_{letter}_{n} {i}  /\* \[", header), (kind, n)
        assert re.search(rf"#define {up}_N{letter} {len(manifest[kind])}  /\*", header), kind


def test_bad_vehicle_file_cli_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = (ROOT / "vehicles" / "one_tank.yaml").read_text()
    bad.write_text(text.replace("length:", "lenght:", 1))
    res = subprocess.run([sys.executable, "-m", "generator", "build", str(bad), "--out",
                          str(tmp_path / "gen")], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.yaml" in lines[0] and "lenght" in lines[0]
    assert "did you mean 'length'" in lines[0]
    assert not (tmp_path / "gen").exists()


def test_failed_build_leaves_previous_output_intact(tmp_path, monkeypatch):
    src = ROOT / "vehicles" / "one_tank.yaml"
    build(src, tmp_path)
    before = {p.name: p.read_bytes() for p in (tmp_path / "one_tank").iterdir()}

    import slosh.generator.build as gb

    def boom(*_a, **_k):
        raise RuntimeError("interrupted")

    monkeypatch.setattr(gb, "build_functions", boom)
    with pytest.raises(RuntimeError):
        gb.build(src, tmp_path, force=True)
    after = {p.name: p.read_bytes() for p in (tmp_path / "one_tank").iterdir()}
    assert before == after
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one_tank"]  # no temp folder left
    shutil.rmtree(tmp_path / "one_tank")


QUATERNION_HARNESS = r"""
#include <math.h>
#include <stdio.h>
#include "{name}_model.h"
#define SENTINEL 12345.0
static int untouched(const double *v, int n)
{{
    int i;
    for (i = 0; i < n; ++i) if (v[i] != SENTINEL) return 0;
    return 1;
}}
static void fill(double *v, int n)
{{
    int i;
    for (i = 0; i < n; ++i) v[i] = SENTINEL;
}}
/* one line per attitude: the codes of xdot, outputs, accelerations, forcing, rk4_step, each
 * followed by 1 if its output was left untouched (failure) or is all finite (success) */
int main(void) {{
    static double x[{NAME}_NX], u[{NAME}_NU], xd[{NAME}_NX], y[{NAME}_NY], f[{NAME}_N_SPEEDS];
    static double xn[{NAME}_NX];
    const double scale[] = {{0.0, NAN, INFINITY, 1e160, 1e-160, 2.0, -1.0}};
    int k, i;
    u[{NAME}_U_F_S_x] = 1000.0;
    for (k = 0; k < 7; ++k) {{
        int r[5], ok[5];
        for (i = 0; i < {NAME}_NX; ++i) x[i] = {name}_initial_state[i];
        for (i = 3; i < 7; ++i) x[i] *= scale[k];
        if (k == 1) x[3] = 1.0;  /* a unit q_0 and NaN in the others */
        fill(xd, {NAME}_NX); fill(y, {NAME}_NY); fill(f, {NAME}_N_SPEEDS); fill(xn, {NAME}_NX);
        r[0] = {name}_xdot(x, u, {name}_nominal_params, xd);
        r[1] = {name}_outputs(x, u, {name}_nominal_params, y);
        r[2] = {name}_accelerations(x, u, {name}_nominal_params, y);
        r[3] = {name}_forcing(x, u, {name}_nominal_params, f);
        r[4] = {name}_rk4_step(x, u, {name}_nominal_params, 0.01, xn);
        ok[0] = r[0] ? untouched(xd, {NAME}_NX) : isfinite(xd[0]) && isfinite(xd[{NAME}_NX - 1]);
        ok[1] = r[1] ? untouched(y, {NAME}_NY) : isfinite(y[0]) && isfinite(y[{NAME}_NY - 1]);
        ok[2] = r[2] ? untouched(y, {NAME}_NY) : isfinite(y[12]);
        ok[3] = r[3] ? untouched(f, {NAME}_N_SPEEDS) : isfinite(f[0]);
        ok[4] = r[4] ? untouched(xn, {NAME}_NX) : isfinite(xn[3]) && isfinite(xn[7]);
        for (i = 0; i < 5; ++i) printf("%d %d ", r[i], ok[i]);
        printf("\n");
    }}
    printf("%d %d\n", {NAME}_ERR_SINGULAR, {NAME}_ERR_QUATERNION);
    return 0;
}}
"""


@pytest.mark.parametrize("name", ["one_tank", "alina_like"])
def test_bad_quaternion_is_an_error_code_not_a_nan(tmp_path, model_of, name):
    """Issue 27: q_SN = 0, a NaN or infinite component, |q|^2 overflowing or underflowing:
    every function that divides by |q|^2 returns <NAME>_ERR_QUATERNION and leaves its output
    untouched (the header's promise); a non-unit q (2 q, -q) is still a valid attitude."""
    gen = ROOT / "generated" / name
    (tmp_path / "main.c").write_text(QUATERNION_HARNESS.format(name=name, NAME=name.upper()))
    exe = tmp_path / "harness"
    res = subprocess.run(["cc", *STRICT, "-O1", f"-I{gen}", str(gen / f"{name}_model.c"),
                          str(tmp_path / "main.c"), "-o", str(exe), "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lines = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.splitlines()
    singular, quaternion = map(int, lines[-1].split())
    assert (singular, quaternion) == (-1, -2)
    for k, line in enumerate(lines[:-1]):
        vals = list(map(int, line.split()))
        codes, ok = vals[0::2], vals[1::2]
        assert all(ok), (k, line)  # untouched on failure, finite on success
        assert codes == ([quaternion] * 5 if k < 5 else [0] * 5), (k, line)
    m = model_of(name, "c")
    x = m.initial_state()
    x[3:7] = 0.0
    from slosh.runtime.core.model import ModelError
    with pytest.raises(ModelError, match="quaternion"):
        m.xdot(x, np.zeros(m.nu), m.nominal_params())


TRIG_HARNESS = r"""
#include "{name}_model.c"
#include <stdio.h>
#include <stdlib.h>
#define N 200000
/* cos_sin_all (the pendulum angles' trigonometry in xdot) against libm: the largest absolute
 * difference over random angles in +-R, and whether the libm fallback is exact */
int main(void) {{
    static double th[N], c[N], s[N];
    const double range[] = {{0.8, 4.0, 100.0, 1e5}};
    double worst = 0.0;
    int i, j, exact = 1;
    srand(7);
    for (j = 0; j < 4; ++j) {{
        for (i = 0; i < N; ++i) th[i] = range[j] * (2.0 * rand() / RAND_MAX - 1.0);
        th[0] = 0.0; th[1] = -0.0; th[2] = range[j]; th[3] = -range[j];
        cos_sin_all(th, N, c, s);
        for (i = 0; i < N; ++i) {{
            const double d = fmax(fabs(c[i] - cos(th[i])), fabs(s[i] - sin(th[i])));
            if (!(d <= worst)) worst = d;
        }}
    }}
    th[5] = 2e5;  /* beyond the reduction's range: libm for all */
    th[6] = NAN;
    cos_sin_all(th, N, c, s);
    for (i = 0; i < N; ++i) {{
        if (i != 6 && (c[i] != cos(th[i]) || s[i] != sin(th[i]))) exact = 0;
    }}
    exact = exact && isnan(c[6]) && isnan(s[6]);
    printf("%.6g %d\n", worst, exact);
    return 0;
}}
"""


def test_inline_trigonometry_agrees_with_libm(tmp_path):
    """xdot takes cos/sin of the pendulum angles from its own call-free loop (model.c.j2
    cos_sin_all, for speed): within 2.3e-16 of libm for |theta| up to 1e5 (2 ulp of 1), and
    libm itself beyond that and for NaN."""
    gen = ROOT / "generated" / "one_tank"
    (tmp_path / "main.c").write_text(TRIG_HARNESS.format(name="one_tank"))
    exe = tmp_path / "trig"
    res = subprocess.run(["cc", "-std=c99", "-O2", f"-I{gen}", str(tmp_path / "main.c"), "-o",
                          str(exe), "-lm"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    worst, exact = subprocess.run([str(exe)], capture_output=True, text=True,
                                  check=True).stdout.split()
    assert float(worst) <= 2.3e-16 and exact == "1", (worst, exact)
