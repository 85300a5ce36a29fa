# campaign_one_tank: a Monte-Carlo campaign over scenarios/one_tank_thrust.yaml (2000 N along
# +x_S, zero gravity), shortened to 10 s. 100 runs take about a minute on one core.
#
# Dispersions (1-sigma unless said otherwise; illustrative, not from a specification):
#   dry mass 500 kg +-1 %; lateral dry CoM offset uniform +-5 mm; pitch inertia +-3 %;
#   tank load: the non-sloshing liquid mass +-2 % (liquid: null drops the stated-whole-liquid
#   check of paper eqs. (1)-(2), which a changed fixed mass would no longer satisfy);
#   hinge damping ratio 1 % +-0.4 %, truncated to [0.1 %, 3 %] (the ratio law replaces the
#   base scenario's constant C_theta); initial pendulum angle 5 +-1 deg;
#   thrust misalignment: a lateral force of 10 N 1-sigma (0.3 deg of 2000 N) on y_S and z_S.
#
# Run:    python -m runtime campaign scenarios/campaign_one_tank.yaml --workers 2
# Schema: docs/campaigns.md. Paths are relative to this file.
description: "one_tank under thrust: mass properties, damping, initial slosh, misalignment"
scenario: one_tank_thrust.yaml
runs: 100
seed: 20261216
output: ../results/campaign_one_tank
set:
  scenario.duration: 10.0                 # s
  scenario.damping: {ratio: 0.01}         # damping ratio law instead of C_theta = 0.614
  scenario.initial: {angles_deg: {fuel_1: [5.0, 0.0]}}   # deg, dispersed below
  vehicle.tanks[0].liquid: null
dispersions:
  - path: vehicle.dry.mass                # kg
    distribution: normal
    std: 5.0                              # mean: the nominal 500 kg
  - path: vehicle.dry.com[1]              # m, lateral CoM offset
    distribution: uniform
    apply: add
    low: -0.005
    high: 0.005
  - path: vehicle.dry.inertia[1]          # kg m^2, pitch
    distribution: normal
    apply: scale
    std: 0.03                             # mean 1
  - path: vehicle.tanks[0].fixed.mass     # kg
    distribution: normal
    apply: scale
    std: 0.02
  - path: scenario.damping.ratio          # -
    distribution: truncated_normal
    mean: 0.01
    std: 0.004
    low: 0.001
    high: 0.03
  - path: scenario.initial.angles_deg.fuel_1[0]   # deg, theta_y
    distribution: normal
    std: 1.0
  - path: scenario.force_S[1]             # N
    distribution: normal
    apply: add
    std: 10.0
  - path: scenario.force_S[2]             # N
    distribution: normal
    apply: add
    std: 10.0
series:
  every: 10                               # keep every 10th sample (0.1 s)
summary:
  metric: max_angle_deg
