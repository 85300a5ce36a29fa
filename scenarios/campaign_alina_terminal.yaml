# campaign_alina_terminal: Monte-Carlo campaign over the ALINA-like final approach and landing
# (scenarios/alina_terminal.yaml, ~210 s of flight from 2.6 km, slosh model, closed loop).
# About 0.6 CPU-s per run (docs/campaigns.md, "Throughput"): 50 runs take ~20 s on 2 idle cores.
#
# Dispersions (1-sigma unless said otherwise; illustrative, not from a specification):
#   dry mass 1188 kg +-1 %; lateral dry CoM offsets uniform +-1 cm (y_S, z_S); pitch and yaw
#   dry inertia +-5 %; bottom-tank loads +-3 % (fill levels at the start); slosh damping ratio
#   0.5 % +-0.2 %, truncated to [0.05 %, 2 %] (the ratio law replaces the sphere correlation);
#   initial mode-1 angles of BOT1 and BFT2 1 +-1 deg; thrust misalignment as a lateral force
#   of 7 N 1-sigma (0.1 deg of 4 kN) on y_S and z_S; attitude-knowledge noise 0.02 deg per axis
#   and rate noise 0.005 deg/s at the GNC rate, with a per-run noise seed.
# Touchdown metrics from the GNC module (gnc/alina.py:touchdown_metrics; the landing site is
# in the results' info, Results.info["gnc"]).
#
# Run:    python -m runtime campaign scenarios/campaign_alina_terminal.yaml --workers 2
# Schema: docs/campaigns.md. Paths are relative to this file.
description: "ALINA-like landing: mass properties, loads, damping, slosh, misalignment, noise"
scenario: alina_terminal.yaml
runs: 50
seed: 20261216
output: ../results/campaign_alina_terminal
run_seed: scenario.gnc.options.seed
metrics: gnc/alina.py:touchdown_metrics
set:
  scenario.damping: {ratio: 0.005}          # damping ratio law, dispersed below
  scenario.force_S: [0.0, 0.0, 0.0]         # N, misalignment force, dispersed below
  scenario.gnc.options.attitude_noise_deg: 0.02
  scenario.gnc.options.rate_noise_deg_s: 0.005
dispersions:
  - path: vehicle.dry.mass                  # kg
    distribution: normal
    apply: scale
    std: 0.01
  - path: vehicle.dry.com[1]                # m
    distribution: uniform
    apply: add
    low: -0.01
    high: 0.01
  - path: vehicle.dry.com[2]                # m
    distribution: uniform
    apply: add
    low: -0.01
    high: 0.01
  - path: vehicle.dry.inertia[1]            # kg m^2
    distribution: normal
    apply: scale
    std: 0.05
  - path: vehicle.dry.inertia[2]            # kg m^2
    distribution: normal
    apply: scale
    std: 0.05
  - path: scenario.initial.liquid_mass.BOT1   # kg
    distribution: normal
    apply: scale
    std: 0.03
  - path: scenario.initial.liquid_mass.BOT2
    distribution: normal
    apply: scale
    std: 0.03
  - path: scenario.initial.liquid_mass.BFT1
    distribution: normal
    apply: scale
    std: 0.03
  - path: scenario.initial.liquid_mass.BFT2
    distribution: normal
    apply: scale
    std: 0.03
  - path: scenario.damping.ratio            # -
    distribution: truncated_normal
    mean: 0.005
    std: 0.002
    low: 0.0005
    high: 0.02
  - path: scenario.initial.angles_deg.BOT1_1[0]   # deg
    distribution: normal
    std: 1.0
  - path: scenario.initial.angles_deg.BFT2_1[1]   # deg
    distribution: normal
    std: 1.0
  - path: scenario.force_S[1]               # N
    distribution: normal
    apply: add
    std: 7.0
  - path: scenario.force_S[2]               # N
    distribution: normal
    apply: add
    std: 7.0
series:
  every: 10                                 # keep every 10th sample (1 s)
summary:
  metric: touchdown_position_error_m
