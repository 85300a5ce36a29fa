"""The plant keeps its promises at the edges (issue 27; docs/plant.md "Guarantees").

The property harness tests/c/plant_props.c (ASan/UBSan) asserts every guarantee as an
invariant over random episodes: atomic failures (the instance byte for byte as it was), no
silent non-finite value, liquid masses, time, and free-motion momentum and energy; here it runs
briefly in the fast suite and 1e6 steps in the slow one (seed printed). The Python tests below
measure what the harness cannot: heavy hinge damping against a 100x finer step, advance() at
the step setting, the limits and causes in the runtime's messages.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

from slosh.runtime.core.plant import Plant, PlantError

from .conftest import ROOT

PROPS = ROOT / "tests" / "c" / "plant_props.c"
CC = os.environ.get("CC", "cc")


def _harness(name: str, tmp_path, steps: int, seed: int) -> str:
    folder = ROOT / "generated" / name
    exe = tmp_path / "props"
    res = subprocess.run(
        [CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-g",
         "-fsanitize=address,undefined", "-fno-sanitize-recover=all", f"-DSL_MODEL={name}",
         f"-DSL_UPPER={name.upper()}", f'-DSL_HEADER="{name}_plant.h"', f"-I{folder}",
         str(PROPS), str(folder / f"{name}_plant.c"), str(folder / f"{name}_model.c"), "-lm",
         "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    run = subprocess.run([str(exe), str(steps), str(seed)], capture_output=True, text=True,
                         timeout=5400)
    out = run.stdout
    assert run.returncode == 0 and "FAIL" not in out and run.stderr == "", \
        f"seed {seed}:\n{out}{run.stderr}"
    counts = {line.split(":")[0][3:]: int(line.split(":")[1].split()[0])
              for line in out.splitlines() if line.startswith("ok ")}
    # every invariant was exercised
    for what in ("atomic", "documented code", "finite", "masses", "time", "momentum",
                 "energy", "stiff settings refused with their limit"):
        assert counts.get(what, 0) > 0, f"seed {seed}: {what} never checked\n{out}"
    return out


@pytest.mark.skipif(shutil.which(CC) is None, reason="no C compiler")
def test_property_harness_brief(tmp_path):
    """3000 random steps of methalox_stage: each guarantee holds, each is exercised."""
    _harness("methalox_stage", tmp_path, 3000, 27)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which(CC) is None, reason="no C compiler")
@pytest.mark.parametrize("name, steps", [("methalox_stage", 1_000_000), ("one_tank", 1_000_000),
                                         ("alina_like", 30_000)])
def test_property_harness(name, steps, tmp_path):
    """1e6 random steps (alina_like, 24 modes and 11 tanks: 3e4) under ASan/UBSan, a fresh
    seed each run (printed; SLOSH_SEED repeats one): about 3, 1.5 and 1.5 min of one core."""
    seed = int(os.environ.get("SLOSH_SEED", int.from_bytes(os.urandom(4), "little")))
    print(f"{name}: seed {seed}")
    out = _harness(name, tmp_path, steps, seed)
    print(out.splitlines()[-1])


@pytest.fixture(scope="module")
def methalox(model_of):
    model = model_of("methalox_stage", "c")
    lib = Plant(model).lib

    def fresh() -> Plant:
        return Plant(model, lib=lib)

    return fresh


def _light_ch4(pl: Plant, c_theta: float, h: float = 0.01) -> None:
    """methalox_stage with CH4 1.25 % full (mode CH4_2: 0.85 kg on 0.36 m), the rod of CH4_2
    displaced, 4 kN-class thrust: the case of issue 27 that blew up above 31 N.m.s/rad."""
    pl.init(0.0)
    cap = pl.state()[pl.index("z", "m_liq_CH4")] / pl.outputs()[pl.index("y", "fill_CH4")]
    z = pl.default_state()
    z[pl.index("z", "m_liq_CH4")] = 0.0125 * cap
    z[pl.index("z", "theta_y_CH4_2")] = 0.1
    z[pl.index("z", "dtheta_z_CH4_2")] = 0.3
    s = pl.default_settings()
    s[pl.index("s", "step")] = h
    s[pl.index("s", "c_theta_CH4_2")] = c_theta
    pl.init(0.0, z, s)
    u = pl.zeros("u")
    u[pl.index("u", "throttle_main")] = 0.7
    pl.set_inputs(u)


def _fly(pl: Plant, h: float, t_end: float, every: float) -> np.ndarray:
    rows, n, k = [], round(t_end / h), round(every / h)
    for i in range(n):
        pl.step(h)
        if (i + 1) % k == 0:
            rows.append(pl.state()[: pl.model.nx].copy())
    return np.array(rows)


@pytest.mark.parametrize("c_theta", [31.0, 100.0, 1000.0])
def test_heavy_damping_stable_and_accurate(methalox, c_theta):
    """Heavy hinge damping on the light mode, at the 0.01 s step (sub-steps where h rho > 1)
    against a 100x finer step: every state within 1 % of its channel's scale over 1 s.
    Without the sub-steps 100 N.m.s/rad blew up (0.27 -> 780 rad/s, then ERR_ATTITUDE)."""
    coarse, fine = methalox(), methalox()
    _light_ch4(coarse, c_theta)
    _light_ch4(fine, c_theta, h=1e-4)
    a = _fly(coarse, 0.01, 1.0, 0.01)
    b = _fly(fine, 1e-4, 1.0, 0.01)
    scale = np.maximum(np.abs(b).max(axis=0), 1e-6)
    err = (np.abs(a - b) / scale).max(axis=0)
    assert np.all(np.isfinite(a))
    worst = int(np.argmax(err))
    assert err.max() <= 0.01, (coarse.names["z"][worst], err.max())


def test_stiff_setting_refused_with_limit(methalox):
    """A c_theta the sub-steps cannot honour at this fill is refused when it is set, the
    largest accepted value in the message; that value itself is accepted; the plant is as
    it was."""
    pl = methalox()
    _light_ch4(pl, 0.0)
    s = pl.default_settings()
    i = pl.index("s", "c_theta_CH4_2")
    s[i] = 1e9
    z0 = pl.state()
    with pytest.raises(PlantError, match=r"setting out of range \(c_theta_CH4_2\); the largest "
                                         r"value it takes here is ([0-9.e+]+)") as exc:
        pl.set_settings(s)
    assert exc.value.code == -2
    limit = float(str(exc.value).rsplit(" ", 1)[1])
    j_mode = 0.85 * 0.36 ** 2  # the figures: about the mode's m l^2
    assert 0.5 * 256 * j_mode / 0.01 < limit < 2.0 * 256 * j_mode / 0.01
    np.testing.assert_array_equal(pl.state(), z0)
    s[i] = limit * 0.999  # (the message rounds it)
    pl.set_settings(s)
    pl.step(0.01)
    assert np.all(np.isfinite(pl.state()))


def test_advance_substeps_at_the_step_setting(methalox):
    """Both methalox tanks suppressed: advance(0.05) is five steps of the 0.01 s setting, to
    the bit (it was one RK4 step of 0.05 s and reached theta = 1e29)."""
    a, b = methalox(), methalox()
    for pl in (a, b):
        pl.init(0.0)
        u = pl.zeros("u")
        u[pl.index("u", "throttle_main")] = 0.7
        u[pl.index("u", "suppress_CH4")] = u[pl.index("u", "suppress_LOX")] = 1.0
        z = pl.default_state()
        z[pl.index("z", "theta_y_LOX_1")] = 0.2
        pl.set_state(0.0, z)
        pl.set_inputs(u)
    a.advance(0.05)
    for _ in range(5):
        b.step(0.01)
    np.testing.assert_array_equal(a.state(), b.state())
    assert a.time() == 0.05
    nm = 4  # the suppression spring pulls the displaced rod back, nothing runs away
    assert np.all(np.isfinite(a.state())) and np.abs(a.state()[13:13 + 2 * nm]).max() <= 0.2


def test_step_floor_and_causes(methalox):
    """step(1e-320) is refused (it advanced t by 1e-12 s); a huge body rate that set_state
    takes makes outputs and derivatives fail with ERR_NONFINITE naming the entry instead of
    returning 18 and 54 non-finite values; the failed calls change nothing."""
    pl = methalox()
    pl.init(0.0)
    with pytest.raises(PlantError, match="step length") as exc:
        pl.step(1e-320)
    assert exc.value.code == -7 and pl.time() == 0.0
    z = pl.default_state()
    z[pl.index("z", "omega_SN_S_x")] = z[pl.index("z", "omega_SN_S_y")] = 1e160
    pl.set_state(0.0, z)
    with pytest.raises(PlantError, match=r"not finite .*\(KE\)") as exc:
        pl.outputs()
    assert exc.value.code == -9
    with pytest.raises(PlantError, match=r"not finite .*\(") as exc:
        pl.derivatives(0.0, z)
    assert exc.value.code == -9
    with pytest.raises(PlantError) as exc:
        pl.step(0.01)
    assert exc.value.code == -9
    np.testing.assert_array_equal(pl.state(), z)
    assert pl.time() == 0.0


def test_params_physical(methalox):
    """set_params refuses a negative mass and an inertia breaking the triangle inequality,
    naming the parameter (ERR_PARAM), and takes the nominal vector."""
    pl = methalox()
    pl.init(0.0)
    p0 = np.array(pl.model.manifest["nominal_params"], dtype=float)
    pl.set_params(p0)
    p = p0.copy()
    p[pl.model.manifest["params"].index("m_dry")] = -1.0
    with pytest.raises(PlantError, match=r"not physical .*\(m_dry\)"):
        pl.set_params(p)
    p = p0.copy()
    ixx = pl.model.manifest["params"].index("I_dry_xx")
    p[ixx] = 1.01 * (p0[ixx + 1] + p0[ixx + 2])  # I_xx > I_yy + I_zz
    with pytest.raises(PlantError, match=r"\(I_dry_xx\)") as exc:
        pl.set_params(p)
    assert exc.value.code == -10


def test_set_state_keeps_held_laws_and_rebases(methalox):
    """set_state keeps the held hinge laws (an external solver's derivatives between two
    updates are those of the held laws) and re-bases a rod at theta_z = 89.9 deg into the
    other chart, the rod's direction kept."""
    pl = methalox()
    pl.init(0.0)
    u = pl.zeros("u")
    u[pl.index("u", "throttle_main")] = 0.7
    u[pl.index("u", "suppress_LOX")] = 1.0
    pl.set_inputs(u)
    for _ in range(10):
        pl.step(0.01)
    pl.update()
    z = pl.state()
    d1 = pl.derivatives(pl.time(), z)
    z2 = z.copy()
    z2[pl.index("z", "theta_y_LOX_1")] = 0.3
    pl.set_state(pl.time(), z2)
    pl.set_state(pl.time(), z)
    np.testing.assert_array_equal(pl.derivatives(pl.time(), z), d1)
    # near the chart's singularity
    z3 = z.copy()
    iz = pl.index("z", "theta_z_CH4_1")
    z3[iz] = np.radians(89.9)
    pl.set_state(pl.time(), z3)
    y = pl.outputs()
    assert y[pl.index("y", "chart_CH4_1")] == 1.0
    assert abs(pl.state()[iz]) < np.radians(60.0)
    assert abs(y[pl.index("y", "theta_z_CH4_1")] - np.radians(89.9)) < 1e-9
    pl.step(0.01)
