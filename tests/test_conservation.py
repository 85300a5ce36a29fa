"""Free motion conserves energy, linear momentum and angular momentum about the CoM.

A tumbling hub with pendula swinging in three tanks (one tank tilted), integrated with the
generated fixed-step RK4, for both backends. These invariants are computed by the generated
outputs from the states; nothing in the equations enforces them, so any wrong term shows.
"""

from __future__ import annotations

import numpy as np
import pytest


def simulate(model, x, u, p, h, n):
    iy = [model.index("y", k) for k in ("KE", "PE")]
    ip = [model.index("y", f"p_N_{c}") for c in "xyz"]
    ih = [model.index("y", f"H_N_{c}") for c in "xyz"]
    hist = []
    for k in range(n + 1):
        if k % 100 == 0 or k == n:
            y = model.outputs_at(x, u, p)
            hist.append((y[iy].sum(), y[ip], y[ih], y[iy[0]]))
        if k < n:
            x = model.rk4_step(x, u, p, h)
            x[3:7] /= np.linalg.norm(x[3:7])
    return x, hist


def tumbling_state(model):
    x = model.initial_state()
    # Without thrust nothing restores the pendula: they wander far (several rad), and faster
    # spins drive them through the joint singularity, where fixed-step RK4 loses accuracy.
    x[10:13] = [0.06, -0.1, 0.08]  # rad/s
    x[7:10] = [1.0, -2.0, 0.5]  # m/s
    angles, rates = model.slice_modes()
    rng = np.random.default_rng(1)
    x[angles] = rng.uniform(-0.4, 0.4, size=angles.stop - angles.start)
    x[rates] = rng.uniform(-0.1, 0.1, size=rates.stop - rates.start)
    return x


@pytest.mark.parametrize("backend", ["c", "casadi"])
def test_free_tumbling_conserves_energy_and_momenta(model_of, backend):
    m = model_of("three_tank", backend)
    assert sum(1 for t in m.tanks if t["n_modes"] > 0) >= 2
    x0 = tumbling_state(m)
    u = np.zeros(m.nu)
    p = m.nominal_params()
    x_end, hist = simulate(m, x0, u, p, h=1e-3, n=20000)
    E = np.array([h[0] for h in hist])
    P = np.array([h[1] for h in hist])
    H = np.array([h[2] for h in hist])
    assert np.max(np.abs(E - E[0])) / abs(E[0]) <= 1e-10
    assert np.max(np.linalg.norm(P - P[0], axis=1)) / np.linalg.norm(P[0]) <= 1e-10
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) <= 1e-10
    # the run is not trivial: the pendula move and exchange energy with the hub
    angles, _ = m.slice_modes()
    assert np.max(np.abs(x_end[angles] - x0[angles])) > 0.1


def test_energy_with_uniform_gravity(model_of):
    """KE + PE is constant in a uniform field (no forces, no damping)."""
    m = model_of("three_tank", "c")
    x0 = tumbling_state(m)
    u = np.zeros(m.nu)
    u[6:9] = [-3.0, 1.0, 2.0]
    p = m.nominal_params()
    _x, hist = simulate(m, x0, u, p, h=1e-3, n=5000)
    E = np.array([h[0] for h in hist])
    KE = np.array([h[3] for h in hist])
    assert np.max(np.abs(E - E[0])) / abs(E[0]) <= 1e-10
    assert np.ptp(KE) > 1e-3 * abs(E[0])  # gravity does work, so the check means something
