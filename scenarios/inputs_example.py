"""Example of a Python input signal for a scenario file (docs/scenario-file.md).

A scenario refers to a function here as ``force_S: {python: "inputs_example:thrust_profile"}``;
the module is imported from the scenario file's folder. The function takes the simulation
time t [s] and returns a 3-vector in the units of the key (force_S: N, F_S components).

The profile is continuous on purpose: a fixed-step integrator evaluates inputs at the stage
times t, t + h/2 and t + h of each step, so a jump exactly at a step boundary would already be
seen by the last stage of the step before it (docs/scenario-file.md, "Python inputs").
"""

from __future__ import annotations

import math

import numpy as np

PEAK = 2000.0  # N, full thrust
RAMP_UP = (0.0, 2.0)  # s, smooth (cosine) ramp from zero to PEAK
RAMP_DOWN = (6.0, 7.0)  # s, smooth ramp from PEAK to LOW * PEAK (throttle-down)
LOW = 0.5  # fraction of full thrust after the throttle-down


def _smoothstep(t: float, t_a: float, t_b: float) -> float:
    """0 before t_a, 1 after t_b, a half cosine in between (continuous slope)."""
    if t <= t_a:
        return 0.0
    if t >= t_b:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * (t - t_a) / (t_b - t_a)))


def thrust_magnitude(t: float) -> float:
    """Thrust [N]: 0 -> PEAK over RAMP_UP, PEAK, then PEAK -> LOW*PEAK over RAMP_DOWN."""
    up = _smoothstep(t, *RAMP_UP)
    down = _smoothstep(t, *RAMP_DOWN)
    return PEAK * up * (1.0 - (1.0 - LOW) * down)


def thrust_profile(t: float) -> np.ndarray:
    """force_S(t) [N]: the thrust along +x_S (the vehicle's longitudinal axis)."""
    return np.array([thrust_magnitude(t), 0.0, 0.0])
