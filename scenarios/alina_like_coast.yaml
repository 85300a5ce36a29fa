# alina_like_coast: the ALINA-like lander near powered-descent initiation, main engine on.
# This is the demo run by `make demo`.
#
# Main engine: 4000 N along +x_S (constant). Lunar gravity g_N = [-1.62, 0, 0] m/s^2 with the
# identity attitude, so the vehicle x axis points up; 4000 N of thrust against the 3451 N
# weight of the 2130 kg vehicle accelerates it upwards at 0.26 m/s^2. The tanks feel
# the specific force a = 4000 / 2130 = 1.878 m/s^2 along their axes (gravity does not enter a
# specific force).
# The engine force acts at the F_S origin, 0.319 m below the CoM and 0.0047 m off it along z
# (com_S = [0.3188, 0, -0.0047] m at t = 0; the upper oxidizer tanks of the altered Figure 12
# positions are not quite opposite each other). Untrimmed, it would slowly pitch the lander, so
# torque_S = com_S x F_S = [0, -18.78, 0] N m puts the thrust line through the nominal CoM (a
# trimmed, not a controlled, engine).
#
# Disturbance: a lateral body rate of 2 deg/s about y_S, and initial pendulum angles on two
# mode-1 pendula (BOT1_1 tilted 5 deg about y_T, BFT2_1 tilted 3 deg about z_A).
# Mode tags are <tank>_<i>: UOT1, BOT1, UOT2, BOT2 (MON-3), UFT1, BFT1, UFT2, BFT2 (MMH),
# i = 1..3 (HE, MONS, MMHS have no modes).
#
# Hinge damping C = 2*gamma*m*l^2*sqrt(a/l), gamma = 0.005 (0.5 % of critical for an isolated
# pendulum), a = 1.878 m/s^2. For mode 1, l = 0.3423947 m, sqrt(a/l) = 2.342 rad/s:
#   MON-3 tanks, m = 108.4455 kg: C = 2*0.005*108.4455*0.3423947^2*2.342 = 0.2977 N m s/rad
#     -> `damping.default`;
#   MMH tanks,   m =  65.8152 kg: C = 2*0.005*65.8152*0.3423947^2*2.342  = 0.1807 N m s/rad.
# Modes 2 and 3 are listed with their own gamma = 0.005 values (same formula: l = 0.08329 m,
# sqrt(a/l) = 4.748 rad/s; l = 0.05035 m, sqrt(a/l) = 6.107 rad/s). They must not take the
# mode-1 default: their bobs are so light (m*l^2 = 3.7e-4 kg m^2 for MMH mode 3) that
# C = 0.2977 would damp them at C/(m*l^2) ~ 800 1/s, far beyond the stability limit of RK4
# with a 0.01 s step (about 2.8/h = 280 1/s), and the run would blow up.
# These constant coefficients add to the vehicle's own damping law: its spherical tanks have
# no damping_ratio, so the runtime also applies the smooth-wall Mikishev-Dorozhkin correlation
# at the live fill and a_x (docs/scenario-file.md, damping).
#
# Run: python -m runtime simulate scenarios/alina_like_coast.yaml
# Schema: docs/scenario-file.md. Paths are relative to this file.
description: "alina_like, 4000 N main engine in lunar gravity, lateral rate and slosh disturbance"
vehicle: ../vehicles/alina_like.yaml
backend: c
integrator: rk4
duration: 60.0          # s
step: 0.01              # s
sample_every: 5         # record every 0.05 s
force_S: [4000.0, 0.0, 0.0]     # N, main engine along +x_S
torque_S: [0.0, -18.78, 0.0]    # N m, about the F_S origin: thrust line through the CoM
gravity_N: [-1.62, 0.0, 0.0]    # m/s^2, lunar gravity, inertial components
damping:
  default: 0.2977       # N m s/rad: MON-3 mode 1 (UOT1_1, BOT1_1, UOT2_1, BOT2_1)
  modes:                # N m s/rad, per mode tag <tank>_<i>
    UFT1_1: 0.1807        # MMH mode 1
    BFT1_1: 0.1807        # MMH mode 1
    UFT2_1: 0.1807        # MMH mode 1
    BFT2_1: 0.1807        # MMH mode 1
    UOT1_2: 4.203e-4      # MON-3 mode 2
    UOT1_3: 3.771e-5      # MON-3 mode 3
    BOT1_2: 4.203e-4      # MON-3 mode 2
    BOT1_3: 3.771e-5      # MON-3 mode 3
    UOT2_2: 4.203e-4      # MON-3 mode 2
    UOT2_3: 3.771e-5      # MON-3 mode 3
    BOT2_2: 4.203e-4      # MON-3 mode 2
    BOT2_3: 3.771e-5      # MON-3 mode 3
    UFT1_2: 2.551e-4      # MMH mode 2
    UFT1_3: 2.289e-5      # MMH mode 3
    BFT1_2: 2.551e-4      # MMH mode 2
    BFT1_3: 2.289e-5      # MMH mode 3
    UFT2_2: 2.551e-4      # MMH mode 2
    UFT2_3: 2.289e-5      # MMH mode 3
    BFT2_2: 2.551e-4      # MMH mode 2
    BFT2_3: 2.289e-5      # MMH mode 3
initial:
  quaternion: [1.0, 0.0, 0.0, 0.0]       # identity: x_S = x_N (up)
  angular_rate_deg_s: [0.0, 2.0, 0.0]    # lateral rate about y_S
  angles_deg:                            # [theta_y, theta_z] per mode tag
    BOT1_1: [5.0, 0.0]
    BFT2_1: [0.0, 3.0]
output:
  csv: ../results/alina_like_coast.csv
  npz: ../results/alina_like_coast.npz
