# alina_like: an ALINA-like lunar lander at powered-descent initiation (PDI, ~15 km altitude),
# after the configuration of the paper's Figure 12 (class `Alina`, 11 tanks) and Table 2
# (/work/shared/reference/vlvl-slosh-paper.txt), with slosh parameters from
# /work/shared/reference/slosh-physics.md. Values marked "confidential" in the paper were
# modified by its authors, so this is an example vehicle, not ALINA.
#
# Tanks (positions r_wrt_S of Figure 12, in row order; tank frame origin = sphere bottom):
#   rows 1-4: MON-3 oxidizer, rows 5-8: MMH fuel (Table 2). The paper gives no mapping of the
#   rows to its "Upper"/"Bottom" series pairs (Figure 17); the labels are assigned here as
#   rows 1,2 = UOT1,BOT1; 3,4 = UOT2,BOT2; 5,6 = UFT1,BFT1; 7,8 = UFT2,BFT2 (U/B is the
#   plumbing order of a series pair, not a geometric position).
#   Note: with R = 0.443 m some of these (altered) positions would make spheres overlap
#   (rows 1/3 and 5/8); harmless for the dynamics, which only see points and masses.
#   rows 9-11: helium pressurant (8 kg) and two small MON-3 / MMH tanks (0.5 kg each), no slosh
#   modes (Table 2), placed at the F_S origin as in Figure 12 (its nSloshModes lists 3 modes for
#   row 9; Table 2, which says 0 for the helium tank, is followed).
# Slosh parameters (§7.1 PDI state; §2.1-2.2 sphere): spheres of inner radius R = 0.443 m;
#   MON-3 tank 145 kg, MMH tank 88 kg (each ~27.5 % full). The §2.2 table row fill = 0.25
#   (nearest tabulated fill) is used for both: m1/m 0.7479, l1/R 0.7729, m2/m 0.00880,
#   w2^2 R/a 5.319, m3/m 0.00168, w3^2 R/a 8.799, d_cg/R 0.5800; l_n = R/(w_n^2 R/a) for n = 2,3.
#   Hinges at the sphere centre (height R) for every mode; liquid CoM height R - d_cg R;
#   m0, h0 from the §1.3 truncation rule (m0 sits 0.19 mm below the centre); I0 = 0 (sphere).
# Dry body: mass chosen so that the vehicle totals 2130 kg at PDI (§7.1):
#   2130 - (4*145 + 4*88 + 8 + 0.5 + 0.5) = 1189 kg; CoM and inertia are plausible estimates.
name: alina_like
description: "ALINA-like lunar lander at PDI: 8 spherical MON-3/MMH tanks, 3 modes each, plus 3 small tanks"

dry:
  mass: 1189.0
  com: [0.3, 0.0, 0.0]
  inertia: [1800.0, 1500.0, 1500.0]

tanks:
  - name: UOT1    # Figure 12 row 1
    position: [0.1, -0.2, 0.7]
    fluid: MON-3
    slosh_modes: 3
    fixed:
      mass: 35.0349
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 108.4455
        length: 0.3423947
        hinge_height: 0.443
      - mass: 1.276
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.2436
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 145.0
      com_height: 0.18606

  - name: BOT1    # Figure 12 row 2
    position: [0.1, 0.2, -0.95]
    fluid: MON-3
    slosh_modes: 3
    fixed:
      mass: 35.0349
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 108.4455
        length: 0.3423947
        hinge_height: 0.443
      - mass: 1.276
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.2436
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 145.0
      com_height: 0.18606

  - name: UOT2    # Figure 12 row 3
    position: [0.1, 0.2, 0.95]
    fluid: MON-3
    slosh_modes: 3
    fixed:
      mass: 35.0349
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 108.4455
        length: 0.3423947
        hinge_height: 0.443
      - mass: 1.276
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.2436
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 145.0
      com_height: 0.18606

  - name: BOT2    # Figure 12 row 4
    position: [0.1, -0.2, -0.95]
    fluid: MON-3
    slosh_modes: 3
    fixed:
      mass: 35.0349
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 108.4455
        length: 0.3423947
        hinge_height: 0.443
      - mass: 1.276
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.2436
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 145.0
      com_height: 0.18606

  - name: UFT1    # Figure 12 row 5
    position: [0.1, 0.95, 0.2]
    fluid: MMH
    slosh_modes: 3
    fixed:
      mass: 21.26256
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 65.8152
        length: 0.3423947
        hinge_height: 0.443
      - mass: 0.7744
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.14784
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 88.0
      com_height: 0.18606

  - name: BFT1    # Figure 12 row 6
    position: [0.1, -0.95, -0.2]
    fluid: MMH
    slosh_modes: 3
    fixed:
      mass: 21.26256
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 65.8152
        length: 0.3423947
        hinge_height: 0.443
      - mass: 0.7744
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.14784
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 88.0
      com_height: 0.18606

  - name: UFT2    # Figure 12 row 7
    position: [0.1, -0.95, 0.2]
    fluid: MMH
    slosh_modes: 3
    fixed:
      mass: 21.26256
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 65.8152
        length: 0.3423947
        hinge_height: 0.443
      - mass: 0.7744
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.14784
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 88.0
      com_height: 0.18606

  - name: BFT2    # Figure 12 row 8
    position: [0.1, 0.95, -0.2]
    fluid: MMH
    slosh_modes: 3
    fixed:
      mass: 21.26256
      height: 0.442811680286
      inertia: [0.0, 0.0, 0.0]
    modes:
      - mass: 65.8152
        length: 0.3423947
        hinge_height: 0.443
      - mass: 0.7744
        length: 0.08328633202
        hinge_height: 0.443
      - mass: 0.14784
        length: 0.0503466303
        hinge_height: 0.443
    liquid:
      mass: 88.0
      com_height: 0.18606

  - name: HeT    # Figure 12 row 9: helium pressurant
    position: [0.0, 0.0, 0.0]
    fluid: He
    slosh_modes: 0
    fixed:
      mass: 8.0
      height: 0.0

  - name: OxAux    # Figure 12 row 10: small MON-3 tank
    position: [0.0, 0.0, 0.0]
    fluid: MON-3
    slosh_modes: 0
    fixed:
      mass: 0.5
      height: 0.0

  - name: FuAux    # Figure 12 row 11: small MMH tank
    position: [0.0, 0.0, 0.0]
    fluid: MMH
    slosh_modes: 0
    fixed:
      mass: 0.5
      height: 0.0

initial:
  position: [0.0, 0.0, 0.0]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  velocity: [0.0, 0.0, 0.0]
  angular_rate_deg_s: [0.0, 0.0, 0.0]
