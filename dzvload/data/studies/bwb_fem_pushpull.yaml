# The paper's case study (sections 4-5, Tables A.2/A.3) on the built-in aircraft of the
# aeroelastic chain (dzvload.aero, paper section 3: beam FE modes, Theodorsen strip GAFs,
# Roger's RFA, coupled state space, reduction).
#
#   dzvload run studies/bwb_fem_pushpull.yaml      -> results/bwb_fem_pushpull/
#
# aircraft: {builtin: bwb_fem} reads the shipped plants dzvload/data/aircraft/bwb_fem/bwb_mc1..7.npz,
# 37-40 states each (u, w, theta, q and balanced states: the elastic modes above 150 rad/s
# residualised, then a balanced singular perturbation of the other modes and the 1176 aerodynamic
# lag states of Roger's fit, exact at DC; the order nearest 40 without a pole faster than 400 1/s;
# the response of each plant within 2.5-2.9 % of the one solved from its GAFs, docs/validation.md),
# written by
#
#   dzvload model build --reduce 40 --sas --out dzvload/data/aircraft/bwb_fem/bwb.npz
#
# from dzvload/data/aircraft/bwb_fem.yaml (tests/test_study_bwb_fem.py rebuilds mass case 4 and
# compares). The SAS gains and the static
# 1 g loads of each mass case come from the file's meta (a mass case given here with sas: or
# static_loads: overrides them). Gains: dzvload.models.laws.design_sas_gains_full (the plants are
# open-loop unstable in pitch, a real pole at +0.98..+1.44 1/s; the residualised short-period
# design does not stabilise them): the smallest (k_alpha, k_q) for which every loop with gain
# x0.5, x1, x2 (6 dB gain margin each way) and an ideal or 0.05 s actuator is stable and its
# flight-band poles, the first wing mode included, decay at >= 0.25 1/s. The lower gain margin
# (-6.02 dB) binds at the light mass cases, where alpha feedback alone meets the decay; with fuel
# the first wing mode comes down towards the short period (7 rad/s closed loop) and pitch
# damping k_q enters (0.24 s at MC6, 0.74 s at MC7). Loads: the flexible 1 g trim (force
# summation, section 3.1).
# Same controllers, actuator, manoeuvre and metrics as nacre_bwb_pushpull.yaml; time step 1 ms
# (this loop's fastest pole, 271-388 1/s, needs |lambda| dt <= 0.5: the surrogate study's 5 ms is too long).
# Units: SI, except fields ending in _deg / _deg_s. omega is always rad/s.

name: bwb_fem_pushpull
description: >-
  Paper case study on the aeroelastic chain's BWB (bwb_fem): DZV shaper (as printed in Eq. 18
  and designed exactly at 5.94 rad/s), a two-mode DZV cascade, Butterworth (Eq. 20), Bessel
  (Eq. 22) and notch (Eq. 24/25) structural filters, push-pull elevator manoeuvre, SAS loop,
  seven mass cases.

aircraft:
  builtin: bwb_fem                    # mass cases 1-7 (Table 1), gains and 1 g loads from the plants' meta

loop: sas                             # Fig. 6b position 1: alpha/q feedback, pilot signal = elevator command

actuator:
  elevator:
    tau_s: 0.0                        # the paper gives no servo lag: ideal rate limiter + saturation
    rate_limit_deg_s: 30.0            # section 5: rate limited by +-30 deg/s
    min_deg: -30.0                    # section 5: saturated at +-30 deg
    max_deg: 30.0

controllers:
  - type: none                        # SAS only: the reference of Eq. 26 ("original aircraft")
    label: none

  - type: filter                      # Eq. 19 with w_p = 5.94 rad/s: 35.28 / (s^2 + 8.4 s + 35.28) = Eq. 20
    kind: butterworth
    omega: 5.94
    params: {order: 2}
    label: Butterworth

  - type: tf                          # Eq. 22 with the coefficients as printed (docs/paper-notes.md, item 4:
    num: [35.28]                      # they match no standard 2nd-order Bessel normalisation at
    den: [1.0, 10.8, 35.28]           # 5.94 rad/s, so they are given explicitly)
    label: Bessel

  - type: filter                      # Eq. 24: notch (Eq. 23) times the roll-off w_p/(s + w_p), with
    kind: notch                       # w_p = 5.94 rad/s and Q w_p = 2 (Q = 2/5.94). This is Eq. 25
    omega: 5.94                       # corrected to unit DC gain (docs/paper-notes.md, item 3): denominator
    params: {q: 0.3367003367003367}   # constant w_p^3 = 209.6, not the printed 35.28 (DC gain 5.94),
    label: Notch                      # and no 2.97 s numerator term.

  - type: shaper_params               # Eq. 18 as printed: A = 0.4254, T = 0.4020 s, alpha = 0.25.
    A: 0.4254                         # docs/paper-notes.md, item 2: this T does not place the zero at 5.94 rad/s;
    T: 0.4020                         # report.md lists the mode it actually cancels.
    alpha: 0.25
    label: DZV Eq. 18

  - type: shaper                      # D^alpha ZV designed by exact zero placement at the chosen mode
    kind: dzv                         # (section 4.2: w_n = 5.94 rad/s, zeta = 0.1, alpha = 0.25)
    omega: 5.94
    zeta: 0.1
    params: {alpha: 0.25}
    label: DZV

  - type: cascade                     # both peaks of Fig. 7 (5.94 and 12.58 rad/s), one shaper each
    label: DZV 2 modes
    stages:
      - {type: shaper, kind: dzv, omega: 5.94, zeta: 0.1, params: {alpha: 0.25}}
      - {type: shaper, kind: dzv, omega: 12.58, zeta: 0.1, params: {alpha: 0.25}}

# The paper does not print the manoeuvre's timing; Fig. 8a shows a push followed by a pull
# of a few seconds each. Chosen here: from trim at t = 1 s, a 0.2 s ramp to +2 deg (push;
# positive elevator = trailing edge down = nose down), held 2 s, a 0.2 s ramp to -2 deg
# (pull), held 2 s, a 0.2 s ramp back to trim at t = 5.6 s. The ramps (10-20 deg/s of
# pilot command) are fast enough to excite the wing modes and leave the SAS room below
# the 30 deg/s rate limit.
maneuver:
  type: push_pull
  push_deg: 2.0
  pull_deg: -2.0
  t_start_s: 1.0
  ramp_s: 0.2
  push_s: 2.0
  pull_s: 2.0

simulation:
  duration_s: 20.0                    # 14 s after the manoeuvre: the wing oscillations die out
  dt_s: 0.001                         # 1 kHz: the SAS loop's fastest pole is ~400 1/s (engine: |lambda| dt <= 0.5)
  # record left out: every plant output, the actuator signals, the pilot and feed-forward signals

metrics:
  loads: [Fx, Fy, Fz, Mx, My, Mz]     # wing-root forces and moments of Tables A.2/A.3
  peak: total                         # Table A.2 peaks on the total load (static 1 g load of section
                                      # 3.1 added): the paper's 1-2 % reductions of Fz, Mx, My
                                      # indicate peaks dominated by the static load
  delay_signals: [q, theta]           # C6: response delay of pitch rate and pitch angle
  max_lag_s: 2.0

report:
  title: "bwb_fem (aeroelastic chain): push-pull manoeuvre, SAS loop (paper sections 4-5)"
  claims: true
  roles:                              # Bessel is given by explicit coefficients: name its role
    bessel: [Bessel]
