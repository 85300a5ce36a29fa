"""With no slosh modes anywhere the model is a rigid body: Newton-Euler about the F_S origin."""

from __future__ import annotations

import math

import numpy as np

from tests.conftest import random_point


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rigid_vehicle() -> dict:
    c, s = math.cos(0.3), math.sin(0.3)
    return {
        "name": "rigid",
        "dry": {"mass": 700.0, "com": [0.4, 0.1, -0.2],
                "inertia": [[300.0, 12.0, -5.0], [12.0, 420.0, 8.0], [-5.0, 8.0, 380.0]]},
        "tanks": [
            {"name": "a", "position": [1.0, 0.5, 0.0], "fluid": "MMH", "slosh_modes": 0,
             "fixed": {"mass": 120.0, "height": 0.3, "inertia": [1.0, 6.0, 6.0]}},
            {"name": "b", "position": [0.5, -0.4, 0.6], "fluid": "MON-3", "slosh_modes": 0,
             "x_axis": [c, s, 0.0], "y_axis": [-s, c, 0.0],
             "fixed": {"mass": 200.0, "height": 0.5, "inertia": [2.0, 9.0, 7.0]}},
        ],
    }


def expected_xdot(doc, x, u):
    """Mass properties by hand, then the 6x6 Newton-Euler equations about S."""
    bodies = [(doc["dry"]["mass"], np.array(doc["dry"]["com"]), np.array(doc["dry"]["inertia"]))]
    for t in doc["tanks"]:
        xa = np.array(t.get("x_axis", [1.0, 0, 0]))
        ya = np.array(t.get("y_axis", [0, 1.0, 0]))
        C = np.column_stack([xa, ya, np.cross(xa, ya)])
        fx = t["fixed"]
        r = np.array(t["position"]) + fx["height"] * xa
        bodies.append((fx["mass"], r, C @ np.diag(fx["inertia"]) @ C.T))
    m = sum(b[0] for b in bodies)
    c = sum(b[0] * b[1] for b in bodies) / m
    J = sum(Ib + mi * (r @ r * np.eye(3) - np.outer(r, r)) for mi, r, Ib in bodies)
    q = x[3:7] / np.linalg.norm(x[3:7])
    q0, q1, q2, q3 = q
    C_NS = np.array([
        [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)],
    ])
    v, w = x[7:10], x[10:13]
    F, T, g = u[0:3], u[3:6], C_NS.T @ u[6:9]
    # m (vdot + w x v + wdot x c + w x (w x c)) = F + m g
    # J wdot + w x J w + m c x (vdot + w x v) = T + c x m g
    A = np.zeros((6, 6))
    A[0:3, 0:3] = m * np.eye(3)
    A[0:3, 3:6] = -m * skew(c)
    A[3:6, 0:3] = m * skew(c)
    A[3:6, 3:6] = J
    b = np.concatenate([
        F + m * g - m * np.cross(w, v) - m * np.cross(w, np.cross(w, c)),
        T + np.cross(c, m * g) - np.cross(w, J @ w) - m * np.cross(c, np.cross(w, v)),
    ])
    acc = np.linalg.solve(A, b)
    return acc, m, c, J


def test_no_modes_reduces_to_rigid_body(build_vehicle):
    doc = rigid_vehicle()
    for backend in ("c", "casadi"):
        model = build_vehicle(doc, backend)
        assert model.nx == 13 and model.n_modes == 0
        rng = np.random.default_rng(2)
        for _ in range(10):
            x, u, p = random_point(model, rng, rates=False)
            xd = model.xdot(x, u, p)
            acc, m, c, J = expected_xdot(doc, x, u)
            assert np.allclose(xd[7:13], acc, rtol=1e-11, atol=1e-11 * np.max(np.abs(acc)))
            y = model.outputs_at(x, u, p)
            assert math.isclose(y[model.index("y", "m_total")], m, rel_tol=1e-14)
            com = [y[model.index("y", f"com_S_{k}")] for k in "xyz"]
            assert np.allclose(com, c, rtol=1e-13, atol=1e-14)


def test_torque_free_axisymmetric_precession(build_vehicle):
    """Euler's equations, closed form: for an axisymmetric body (CoM at S) spinning about its
    symmetry axis x with a transverse rate, the transverse rate rotates at
    Omega = (I_x - I_t)/I_t * w_x in body axes."""
    doc = {"name": "spinner", "dry": {"mass": 100.0, "com": [0.0, 0.0, 0.0],
                                      "inertia": [50.0, 80.0, 80.0]}}
    model = build_vehicle(doc, "c")
    x = model.initial_state()
    wx, wt = 2.0, 0.3
    x[10:13] = [wx, wt, 0.0]
    u, p = np.zeros(model.nu), model.nominal_params()
    h, T = 1e-3, 3.0
    for _ in range(int(round(T / h))):
        x = model.rk4_step(x, u, p, h)
    Om = (50.0 - 80.0) / 80.0 * wx
    expected = [wx, wt * math.cos(Om * T), wt * math.sin(Om * T)]
    assert np.allclose(x[10:13], expected, atol=1e-10)
