# The paper's case study over the flight envelope (the paper's conclusion: "robustness with
# respect to flight envelope and aircraft configuration changes appears acceptable", and its Fig. 3a):
# the seven controllers of bwb_fem_pushpull.yaml, every mass case at every flight point of the built-in
# bwb_fem (dzvload/data/aircraft/bwb_fem.yaml: the paper's design point, Mach 0.85 at q = 11069 Pa, and
# Mach 0.70, 0.78, 0.85 at 9, 11 and 13 km), 7 x 10 x 7 = 490 cases, one batched simulation per point.
#
#   dzvload run studies/bwb_fem_envelope.yaml      -> results/bwb_fem_envelope/
#
# The plants: dzvload/data/aircraft/bwb_fem/envelope/bwb_mc<N>_<point>.npz, each with the SAS designed at
# its point by the requirement of the design point's plants (a scheduled SAS, gains in the meta), written by
#
#   dzvload model build --flight-point all --reduce 60 --sas --workers 2 \
#       --out dzvload/data/aircraft/bwb_fem/envelope/bwb.npz
#
# (about 24 minutes on two cores). 60 states (59-62: the nearest order without a loop pole faster than
# 400 1/s), not the 40 of bwb_fem_pushpull.yaml's plants: away from the
# design point a 40-state reduction loses up to 17 % of the My response (mass case 4 at M078_h11000), 60
# states keep each plant within its full state space's fit error. The results directory is laid out as
# bwb_fem_pushpull.yaml's, for the design point (the reference point, the first flight point), plus
# flight_points/<name>/ (every point's Tables A.2/A.3), envelope_summary.csv/.md (mean, worst and best
# case over the envelope and where), envelope_poles.csv and the figures envelope_poles (Fig. 3a) and
# envelope_map (each controller's reduction on a Mach-altitude map); report.md checks claim C7.
# Units: SI, except fields ending in _deg / _deg_s. omega is always rad/s.

name: bwb_fem_envelope
description: >-
  The paper's case study (bwb_fem_pushpull.yaml) over the flight envelope: the same seven controllers,
  manoeuvre, actuator and metrics, every mass case at the ten flight points of the built-in bwb_fem,
  each with the SAS designed at that point.

aircraft:
  builtin: bwb_fem                    # mass cases 1-7 (Table 1), gains and 1 g loads from the plants' meta

flight_points: all                    # the ten points of bwb_fem.yaml, design first (the reference point)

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
  title: "bwb_fem (aeroelastic chain) over the flight envelope: push-pull manoeuvre, SAS loop (paper sections 4-5)"
  claims: true
  roles:                              # Bessel is given by explicit coefficients: name its role
    bessel: [Bessel]
