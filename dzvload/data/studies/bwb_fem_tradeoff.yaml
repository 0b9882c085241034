# Load reduction against signal lag on the built-in aircraft: each feed-forward family at its
# best (dzvload tradeoff), around the paper's study (the same aircraft, loop, actuator,
# manoeuvre and metrics as bwb_fem_pushpull.yaml, whose controllers are the designs marked in
# the figures).
#
#   dzvload tradeoff studies/bwb_fem_tradeoff.yaml -o results/bwb_fem_tradeoff
#
# The families are the defaults (dzvload.sweep.tradeoff.default_families, around the DZV's
# 5.94 rad/s and zeta 0.1): Butterworth and Bessel by cut-off (2.4-23.8 rad/s) and order (2, 4),
# notch by frequency (5.05-6.83 rad/s) and Q, ZV, ZVD and EI by design frequency (4.2-8.3 rad/s),
# D^alpha ZV by alpha (0, 0.25, 0.5, 1) and design frequency (4.8-7.1 rad/s), and the two-mode
# DZV cascade by both its frequencies: 120 designs x 7 mass cases. The equal-lag table is taken
# at the DZV's phase delay at the short-period frequency (and 0.5, 1.5, 2 times it). The
# response delay of q is not used: for a lumped shaper it follows the first impulse (a ZV at
# 4.2 rad/s: -3 ms by q, 266 ms by theta, 320 ms by phase).
#
name: bwb_fem_tradeoff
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
  title: "bwb_fem: load reduction against signal lag, each feed-forward family at its best"
  claims: true
  roles:                              # Bessel is given by explicit coefficients: name its role
    bessel: [Bessel]

tradeoff:
  reference: DZV                      # its lag sets the equal-lag table
  lag: phase_delay                    # phase delay at the loop's short-period frequency [s]
