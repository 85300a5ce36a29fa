# one_tank_python_input: a scenario whose force is a Python function of time.
#
# force_S comes from inputs_example.thrust_profile (inputs_example.py, next to this file):
# a smooth 2 s ramp to 2000 N along +x_S, full thrust until 6 s, a smooth 1 s throttle-down to
# 1000 N, then 1000 N. The pendulum starts at rest on the tank axis (angles overridden to
# zero), so with no gravity and the force on the symmetry axis nothing rotates or sloshes and
# the x velocity at the end is exactly the integral of F/m:
#   (2000 + 4*2000 + 1500 + 3*1000) N s / 1052.79 kg = 14500 / 1052.79 = 13.77 m/s
# (checked by tests/test_scenario.py).
#
# Run: python -m runtime simulate scenarios/one_tank_python_input.yaml
# Schema: docs/scenario-file.md. Paths are relative to this file.
description: "one_tank, thrust profile from a Python function (ramp, hold, throttle-down)"
vehicle: ../vehicles/one_tank.yaml
backend: c
integrator: rk4
duration: 10.0          # s
step: 0.01              # s
force_S: {python: "inputs_example:thrust_profile"}   # N, F_S components, function of t [s]
gravity_N: [0.0, 0.0, 0.0]
damping:
  default: 0.614        # N m s/rad (as one_tank_thrust.yaml)
initial:
  angles_deg:
    fuel_1: [0.0, 0.0]
  rates_deg_s:
    fuel_1: [0.0, 0.0]
output:
  csv: ../results/one_tank_python_input.csv
  npz: ../results/one_tank_python_input.npz
