# callisto_like: a CALLISTO-like reusable VTVL demonstrator (LOX/LH2) at lift-off, after the
# example set of /work/shared/reference/slosh-physics.md §7.2 (all sizes and masses there are
# estimates, not CALLISTO data). F_S origin at the vehicle base, x_S up the vehicle axis
# (along thrust); both tanks are coaxial, so their axes are the F_S axes.
#
# Tanks: capsules (cylinder + hemispherical domes), inner radius R = 0.54 m; tank frame origin at
#   the bottom dome apex. LH2 (lower): straight length Lc = 4.30 m, bottom apex at x = 1.0 m
#   (top apex 6.38 m). LOX (upper): Lc = 0.84 m, bottom apex at x = 6.6 m.
#   Loads: 95 % of the §7.2 loads, LOX 1550*0.95 = 1472.5 kg (rho 1141.2), LH2 310*0.95 =
#   294.5 kg (rho 70.8, para-H2 at NBP), i.e. ~90 % of each tank volume.
# Slosh parameters, 1 mode per tank, §2.3 rule (ii): a flat-bottom cylinder holding the same
#   volume, h_eq = V/(pi R^2), with the §1.1 closed forms for m_1, l_1, H_1 at depth h_eq; the
#   hinge is then shifted by (h - h_eq), h = true liquid depth above the apex, so it refers to
#   the capsule bottom apex. The liquid CoM (com_height) is the exact CoM of the liquid in the
#   capsule; m0 and h0 follow from the §1.3 truncation rule, so paper eqs. (1), (2) hold.
#     LH2: V = 4.159604520 m^3, h = 4.720614682 m, h_eq = 4.540614682 m (h_eq/R = 8.41),
#          shift R/3 = 0.18 m. The surface is in the straight part: rule (ii) applies.
#     LOX: V = 1.290308447 m^3, h = 1.600803497 m, h_eq = 1.408497719 m (h_eq/R = 2.61),
#          shift 0.1923057778 m. CAUTION [estimate]: the surface lies 0.22 m inside the TOP
#          dome, where §2.3 says neither shortcut is accurate (rule (iii): mass falls faster);
#          rule (ii) is used anyway, so m_1 (257 kg) is likely high -- §7.2 quotes ~210 kg and
#          l_1 0.24 m from a Ritz solution at the nominal load. Replace with a Ritz/SLOSH-ML
#          result when one is available.
# I0 (pitch = yaw; roll 0): computed with the §4 series (J_O, truncated to N = 1) for the
#   equal-volume flat-bottom cylinder, about that cylinder's fixed-mass point, and used as is
#   (I0/I_rig = 0.259 for LOX, 0.768 for LH2).
# Dry body: estimates (§7.2: dry 1.7-2.0 t; ~13.5 m long slender body, diameter ~1.1 m).
name: callisto_like
description: "CALLISTO-like LOX/LH2 VTVL demonstrator at lift-off: 2 stacked capsule tanks, 1 mode each"

dry:
  mass: 1800.0
  com: [4.0, 0.0, 0.0]
  inertia: [300.0, 30000.0, 30000.0]

tanks:
  - name: LH2
    position: [1.0, 0.0, 0.0]
    fluid: LH2
    slosh_modes: 1
    fixed:
      mass: 278.58132019
      height: 2.35220998111
      inertia: [0.0, 404.8641548, 404.8641548]
    modes:
      - mass: 15.91867981
        length: 0.2932895703
        hinge_height: 4.427325333
    liquid:
      mass: 294.5
      com_height: 2.44852344154

  - name: LOX
    position: [6.6, 0.0, 0.0]
    fluid: LOX
    slosh_modes: 1
    fixed:
      mass: 1215.9470531
      height: 0.848364455079
      inertia: [0.0, 90.77880781, 90.77880781]
    modes:
      - mass: 256.5529469
        length: 0.2933291099
        hinge_height: 1.317106561
    liquid:
      mass: 1472.5
      com_height: 0.87892657464

initial:
  position: [0.0, 0.0, 0.0]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  velocity: [0.0, 0.0, 0.0]
  angular_rate_deg_s: [0.0, 0.0, 0.0]
