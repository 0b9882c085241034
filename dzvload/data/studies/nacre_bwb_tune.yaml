# The paper's DZV shaper (section 4.2) re-tuned for robustness on the surrogate aircraft:
#
#   dzvload tune studies/nacre_bwb_tune.yaml --output results/nacre_bwb_tune
#
# The shaper's design mode (omega, zeta) is chosen by differential evolution so that the
# worst wing-root bending-moment peak, relative to the SAS-only aircraft of the same case,
# over all seven mass cases and 8 Latin-hypercube draws of an uncertain first wing mode
# (frequency N(1, 0.05), damping U(0.5, 1.5)) is smallest, with the shaper's added delay
# bounded. Writes tune.json and tune.md. `dzvload run` on this file runs the nominal study.
# Units: SI, except fields ending in _deg / _deg_s. omega is always rad/s.

name: nacre_bwb_tune
description: >-
  The DZV shaper's design mode tuned for the worst Mx peak over mass cases and an uncertain
  first wing mode, under a bound on its delay.

aircraft:
  builtin: nacre_bwb_surrogate        # all seven mass cases, the surrogate's SAS gains and 1 g loads

loop: sas

actuator:
  elevator:
    tau_s: 0.0                        # ideal rate limiter + saturation (section 5)
    rate_limit_deg_s: 30.0
    min_deg: -30.0
    max_deg: 30.0

controllers:
  - type: none                        # SAS only: the reference of Eq. 26
    label: none
  - type: shaper                      # the paper's design (5.94 rad/s, zeta 0.1, alpha 0.25): the start
    kind: dzv
    omega: 5.94
    zeta: 0.1
    params: {alpha: 0.25}
    label: DZV

maneuver:                             # the push-pull of studies/nacre_bwb_pushpull.yaml
  type: push_pull
  push_deg: 2.0
  pull_deg: -2.0
  t_start_s: 1.0
  ramp_s: 0.2
  push_s: 2.0
  pull_s: 2.0

simulation:
  duration_s: 20.0
  dt_s: 0.005

metrics:
  loads: [Mx, Fz, My]
  peak: total

sweep:
  seed: 2026
  method: lhs
  samples: 8
  parameters:
    - path: plant.modes[0].omega_scale
      distribution: {name: norm, loc: 1.0, scale: 0.05}
    - path: plant.modes[0].zeta_scale
      distribution: {name: uniform, loc: 0.5, scale: 1.0}
  tune:
    controller: DZV
    variables:
      - {path: "controllers[DZV].omega", low: 4.5, high: 7.5}
      - {path: "controllers[DZV].zeta", low: 0.02, high: 0.3}
    objective: {signal: Mx, metric: peak, statistic: max, relative: true}
    max_delay: 0.35                   # [s] of added delay; the paper's design adds 0.29 s
    maxiter: 8
    popsize: 5
