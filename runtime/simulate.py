"""Run a scenario on a generated model: inputs, hinge laws, integration, recording."""

from __future__ import annotations

import time

import numpy as np

from runtime import integrate
from runtime.model import Model, load_model
from runtime.results import Results
from runtime.scenario import Scenario


def initial_state(model: Model, sc: Scenario) -> np.ndarray:
    """The vehicle file's initial state with the scenario's overrides applied."""
    x = model.initial_state()
    for name, value in sc.initial.items():
        x[model.index("x", name)] = value
    x[3:7] /= np.linalg.norm(x[3:7])
    return x


def damping_vector(model: Model, sc: Scenario) -> np.ndarray:
    """Hinge damping coefficient C_theta [N m s/rad] for each angle, in rate order."""
    c = np.full(2 * model.n_modes, sc.damping_default)
    _angles, rates = model.slice_modes()
    for tag, value in sc.damping.items():
        for axis in ("y", "z"):
            c[model.index("x", f"dtheta_{axis}_{tag}") - rates.start] = value
    return c


def run(sc: Scenario, model: Model | None = None, progress=None) -> Results:
    model = model or load_model(sc.vehicle, backend=sc.backend)
    p = model.nominal_params()
    x0 = initial_state(model, sc)
    c_theta = damping_vector(model, sc)
    _angles, rates = model.slice_modes()
    u = np.zeros(model.nu)

    def inputs(t: float, x: np.ndarray) -> np.ndarray:
        u[0:3] = sc.force_S(t)
        u[3:6] = sc.torque_S(t)
        u[6:9] = sc.gravity_N(t)
        u[9:] = -c_theta * x[rates]
        return u

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return model.xdot(x, inputs(t, x), p)

    res = Results(model.name, model.states, model.outputs)
    say = progress or (lambda frac: None)

    def on_sample(t: float, x: np.ndarray) -> None:
        res.append(t, x, model.outputs_at(x, inputs(t, x), p))
        say((t - sc.t0) / sc.duration if sc.duration > 0 else 1.0)

    wall = time.perf_counter()
    t_end = sc.t0 + sc.duration
    if sc.integrator == "rk4":
        integrate.rk4(rhs, x0, sc.t0, t_end, sc.step, on_sample, sample_every=sc.sample_every)
    else:
        integrate.adaptive(rhs, x0, sc.t0, t_end, sc.step * sc.sample_every, on_sample,
                           rtol=sc.rtol, atol=sc.atol)
    res.info = {
        "wall_seconds": time.perf_counter() - wall,
        "backend": model.backend,
        "integrator": sc.integrator,
        "step": sc.step,
        "duration": sc.duration,
    }
    return res
