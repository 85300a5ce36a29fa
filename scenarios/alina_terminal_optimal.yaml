# alina_terminal_optimal: the minimum-propellant terminal descent of the ALINA-like lander
# from the start of scenarios/alina_terminal.yaml (altitude 2627 m, 120 m/s horizontal,
# -15.5 m/s vertical, 254.6 kg of propellant in the bottom tanks, a 1 deg residual slosh) to
# touchdown at the landing site of that scenario's plan, with every pendulum within 5 deg.
# `slosh optimize scenarios/alina_terminal_optimal.yaml` -> results/optimize/alina_terminal_optimal/
# (docs/optimal-control.md: every key, the transcription, the replay on the C plant).
name: alina_terminal_optimal
description: "ALINA-like terminal descent from 2.6 km, minimum propellant, pendula <= 5 deg"
scenario: alina_terminal.yaml   # start state, vehicle, loads, environment, stop condition
gravity_mu: 4.9048695e12        # m^3/s^2: point-mass lunar gravity at the F_S origin (as gnc.alina:moon_gravity)
model:
  modes_per_tank: 1             # slosh mode 1 of every tank holding liquid (4 modes, 65 of 79 kg)
target:
  # the landing site of alina_terminal.yaml's plan (scenarios/gnc/alina.py plan_descent from
  # its gnc.options.plan_state): on the mean lunar sphere, R = 1737.4 km
  site_N: [1459844.2300318754, 942026.3181263253, 0.0]
  touchdown_speed: 1.0          # m/s, downwards along the site's vertical
  max_tilt_deg: 2.0             # x_S within 2 deg of the vertical at touchdown
  max_rate_deg_s: 1.0           # body rates at touchdown
objective:
  propellant: 1.0               # per kg
  time: 0.0
  smoothness: 1.0e-3            # command-rate regularisation
constraints:
  pendulum_deg: 5.0             # every kept pendulum's rod angle psi
  tvc_rate_deg_s: 10.0
  throttle_rate: 0.5            # per s
  rate_deg_s: 10.0
grid:
  intervals: 60                 # Gauss-Legendre collocation of degree 6 (order 12): about
  degree: 6                     # omega h = 4.5 per interval for mode 1 at T ~ 100 s
  duration: [40.0, 300.0]       # s, bounds of the free final time
solver:
  tol: 1.0e-6
  max_iter: 400
  hessian: exact
warm_start: rigid               # the rigid variant solved from the scenario's recorded flight,
                                # then the slosh-aware problem from its solution
