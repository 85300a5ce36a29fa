"""Example of a Python input signal for a scenario file (docs/scenario-file.md).

A scenario refers to a function here as ``force_S: {python: "inputs_example:thrust_profile"}``;
the module is imported from the scenario file's folder. The function takes the simulation
time t [s] and returns a 3-vector in the units of the key (force_S: N, F_S components).
"""

from __future__ import annotations

import math

import numpy as np

PEAK = 2000.0  # N, full thrust
RAMP = 2.0  # s, smooth (cosine) ramp-up from zero to full thrust
HOLD_END = 6.0  # s, full thrust until here
LOW = 0.5  # fraction of full thrust after HOLD_END (a throttle step)


def thrust_magnitude(t: float) -> float:
    """Thrust [N]: cosine ramp 0 -> PEAK over [0, RAMP], PEAK until HOLD_END, then LOW*PEAK."""
    if t <= 0.0:
        return 0.0
    if t < RAMP:
        return PEAK * 0.5 * (1.0 - math.cos(math.pi * t / RAMP))
    if t < HOLD_END:
        return PEAK
    return LOW * PEAK


def thrust_profile(t: float) -> np.ndarray:
    """force_S(t) [N]: the thrust along +x_S (the vehicle's longitudinal axis)."""
    return np.array([thrust_magnitude(t), 0.0, 0.0])
