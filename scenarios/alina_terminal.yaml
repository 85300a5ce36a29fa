# alina_terminal: the last part of the ALINA-like descent (the tests' case, ~210 s): from
# 30 s before the high gate of scenarios/alina_descent.yaml's plan to touchdown, with the same
# vehicle, GNC and environment, tracking the same plan (gnc.options.plan_state: the PDI state
# of alina_descent.yaml at t = 0, so the GNC plans the very same descent and this run starts
# on it at t = 1055.4 s). Initial state from that plan at t = 1055.4 s: altitude 2627.3 m,
# horizontal speed 120.3 m/s, vertical -15.5 m/s, mass 1451.6 kg with 254.6 kg of propellant
# left (upper tanks empty, O/F 1.65 in the bottom tanks); attitude with x_S along the plan's
# thrust direction, z_S = z_N. See docs/case-studies.md.
description: "ALINA-like final approach and landing from 2.6 km, closed loop (MCI frame)"
vehicle: ../vehicles/alina_like.yaml
backend: c
integrator: rk4
engine: c               # the step loop in C (same results as engine: python, ~10x faster)
start_time: 1055.4      # s, on the clock of alina_descent.yaml
duration: 400.0         # s, upper bound: the run stops at touchdown
step: 0.01              # s, 100 Hz fixed-step RK4
sample_every: 10        # record every 0.1 s
initial:
  position: [1465948.3599617481, 937384.82913276, 0.0]      # m, r_SN_N
  quaternion: [0.9870509779680665, 0.0, 0.0, -0.1604068791925192]
  velocity: [-103.30498597557768, 63.49948868506732, 0.0]   # m/s, v_SN_S
  angles_deg:                                              # a residual slosh disturbance
    BOT1_1: [1.0, 0.0]
    BFT2_1: [0.0, 1.0]
  liquid_mass:                                             # kg
    UOT1: 0.0
    UOT2: 0.0
    BOT1: 79.25
    BOT2: 79.25
    UFT1: 0.0
    UFT2: 0.0
    BFT1: 48.03
    BFT2: 48.03
environment:
  python: gnc.alina:moon_gravity
gnc:
  python: gnc.alina:controller
  rate: 20.0            # Hz
  options:
    omega_att: 0.6      # rad/s, attitude loop, well below slosh mode 1 (>= 2.2 rad/s)
    omega_pos: 0.1      # rad/s, translation loop
    throttle: 0.92      # planned braking thrust fraction (margin for the loops)
    gate_altitude: 1500.0 # m
    gate_speed: 60.0      # m/s
    approach_time: 150.0  # s
    blend_time: 30.0      # s
    v_touch: 1.0          # m/s
    plan_state:           # the PDI state of alina_descent.yaml, at t = 0
      position: [1752400.0, 0.0, 0.0]           # m, N
      velocity: [0.0, 1692.6954758832887, 0.0]  # m/s, N
      mass: 2697.0                              # kg
      time: 0.0                                 # s
stop:
  python: gnc.alina:touchdown
output:
  npz: ../results/alina_terminal.npz
