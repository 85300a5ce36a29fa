# one_tank_thrust: the one_tank vehicle under constant thrust, no gravity.
#
# A 2000 N force along +x_S (the tank axis, through the F_S origin) accelerates the
# 1052.8 kg vehicle at a = 2000 / 1052.79 = 1.900 m/s^2. The pendulum starts at the vehicle
# file's initial angle (theta_y = 5 deg) and swings about the tank axis at about
# sqrt(a/l) = 2.6 rad/s while the hinge damper slowly settles it.
#
# Hinge damping: C = 2*gamma*m*l^2*sqrt(a/l) with gamma = 0.01 (1 % of critical for an
# isolated pendulum), m = 156.166 kg, l = 0.27307 m, a = 1.900 m/s^2:
#   C = 2*0.01*156.166*0.27307^2*sqrt(1.900/0.27307) = 0.614 N m s/rad.
#
# Run: python -m runtime simulate scenarios/one_tank_thrust.yaml
# Schema: docs/scenario-file.md. Paths are relative to this file.
description: "one_tank, 2000 N constant thrust along +x_S, zero gravity, 1 % hinge damping"
vehicle: ../vehicles/one_tank.yaml
backend: c
integrator: rk4
duration: 20.0          # s
step: 0.01              # s, RK4 step
sample_every: 1         # record every step
force_S: [2000.0, 0.0, 0.0]    # N, F_S components, at the F_S origin
torque_S: [0.0, 0.0, 0.0]      # N m
gravity_N: [0.0, 0.0, 0.0]     # m/s^2, inertial components
damping:
  default: 0.614        # N m s/rad, on theta_y and theta_z of every mode
# initial: none -- the vehicle file's initial state (theta_y_fuel_1 = 5 deg) is used as is.
output:
  csv: ../results/one_tank_thrust.csv
  npz: ../results/one_tank_thrust.npz
