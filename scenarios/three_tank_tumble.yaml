# three_tank_tumble: the three_tank vehicle tumbling freely in space.
#
# No force, no torque, no gravity and no hinge damping: the system is conservative, so its
# kinetic energy (KE), linear momentum (p_N) and angular momentum about the system CoM (H_N)
# stay constant while the six pendula exchange momentum with the hub. A useful check of the
# generated equations; see tests/test_scenario.py.
#
# Initial state: the vehicle file's attitude (30 deg about z_N) and pendulum angles/rates,
# with the body rate replaced by a faster tumble of [1, -1, 1.5] deg/s.
# With no gravity nothing holds the pendula on their tank axes: the bobs drift under the
# tumble's centrifugal and Coriolis forces (here up to |theta_y| 23 deg, |theta_z| 19 deg in
# 10 s). Much faster tumbles swing pendula close to their |theta_z| = 90 deg joint singularity
# (87 deg within 10 s for [2, -3, 5] deg/s), where RK4 loses accuracy and a run can fail.
#
# Run: python -m runtime simulate scenarios/three_tank_tumble.yaml
# Schema: docs/scenario-file.md. Paths are relative to this file.
description: "three_tank, free tumble: no force, no gravity, no damping"
vehicle: ../vehicles/three_tank.yaml
backend: c
integrator: rk4
duration: 10.0          # s
step: 0.01              # s
force_S: [0.0, 0.0, 0.0]
torque_S: [0.0, 0.0, 0.0]
gravity_N: [0.0, 0.0, 0.0]
damping:
  default: 0.0
initial:
  angular_rate_deg_s: [1.0, -1.0, 1.5]   # omega_SN_S, F_S components
output:
  csv: ../results/three_tank_tumble.csv
  npz: ../results/three_tank_tumble.npz
