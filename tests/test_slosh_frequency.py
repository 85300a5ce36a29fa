"""Small-angle slosh frequency under constant thrust, from the exact Jacobian (CasADi AD).

Vehicle: a dry hub whose CoM is at the hinge, on the thrust line, with one pendulum (m0 = 0).
The rod force then acts through the hub CoM, the hub does not rotate, and the planar analysis
of hub (mass M) + bob (mass m) gives exactly

    a = F/(M + m),   omega^2 = (a/l)(1 + m/M) = F/(M l)

so omega^2 -> a/l for a heavy hub and rises by the factor (1 + m/M) for lighter hubs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

L, H, M_BOB, F = 0.4, 0.9, 50.0, 2000.0


def vehicle(name: str, hub_mass: float) -> dict:
    return {
        "name": name,
        "dry": {"mass": hub_mass, "com": [0.0, 0.0, 0.0], "inertia": [100.0, 150.0, 150.0]},
        "tanks": [{
            "name": "tank", "position": [-H, 0.0, 0.0], "fluid": "water", "slosh_modes": 1,
            "fixed": {"mass": 0.0, "height": 0.3},  # a pure pendulum
            "modes": [{"mass": M_BOB, "length": L, "hinge_height": H}],
        }],
    }


def slosh_frequencies(model) -> np.ndarray:
    f = model.function("xdot")
    x = ca.MX.sym("x", model.nx)
    J = ca.Function("J", [x], [ca.jacobian(f(x, ca.DM(u_thrust(model)), model.nominal_params()),
                                           x)])
    x0 = model.initial_state()
    x0[13:] = 0.0
    A = np.array(J(x0))
    angles, rates = model.slice_modes()
    idx = np.r_[angles, rates]
    ev = np.linalg.eigvals(A[np.ix_(idx, idx)])
    return np.sort(np.abs(ev.imag))


def u_thrust(model) -> np.ndarray:
    u = np.zeros(model.nu)
    u[0] = F
    return u


@pytest.mark.parametrize("hub_mass", [1e7, 5000.0, 500.0, 100.0])
def test_frequency_matches_analytic(build_vehicle, hub_mass):
    m = build_vehicle(vehicle(f"freq{int(hub_mass)}", hub_mass), "casadi")
    w = slosh_frequencies(m)
    a = F / (hub_mass + M_BOB)
    w_expected = np.sqrt(a / L * (1 + M_BOB / hub_mass))
    # two angles, each a +-i*omega pair: all four imaginary parts equal omega
    assert np.allclose(w, w_expected, rtol=1e-9, atol=0), (w, w_expected)
    if hub_mass > 1e6:
        assert abs(w[0] / np.sqrt(a / L) - 1) < 1e-5


def test_frequency_from_simulated_oscillation(model_of):
    """One-tank vehicle, heavy-hub-free case: the simulated period matches the linear one."""
    m = model_of("one_tank", "c")
    p = m.nominal_params()
    u = np.zeros(m.nu)
    u[0] = 3000.0
    x = m.initial_state()
    x[13:] = 0.0
    i_th = m.index("x", "theta_y_fuel_1")
    x[i_th] = np.radians(0.5)
    h, n = 1e-3, 20000
    th = np.empty(n)
    for k in range(n):
        th[k] = x[i_th]
        x = m.rk4_step(x, u, p, h)
    # frequency from zero crossings of the (nearly sinusoidal) angle
    s = np.sign(th - np.mean(th))
    crossings = np.nonzero(np.diff(s))[0]
    t_cross = crossings * h
    period = 2 * np.mean(np.diff(t_cross))
    w_sim = 2 * np.pi / period
    # linear frequency from the CasADi Jacobian at the same operating point
    mx = model_of("one_tank", "casadi")
    X = ca.MX.sym("x", m.nx)
    J = ca.Function("J", [X], [ca.jacobian(mx.function("xdot")(X, u, p), X)])
    x0 = m.initial_state()
    x0[13:] = 0.0
    A = np.array(J(x0))
    ev = np.linalg.eigvals(A)
    w_lin = np.max(np.abs(ev.imag))
    assert abs(w_sim / w_lin - 1) < 2e-3
