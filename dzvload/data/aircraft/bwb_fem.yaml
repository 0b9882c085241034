# Physics-based BWB-like aircraft for the dzvload aeroelastic chain (dzvload.aero).
# Symmetric half model (right side, y >= 0); masses are half-aircraft values.
# Structural axes: x aft from the nose, y right, z up [m]. SI units; angles in degrees
# only in fields ending _deg.
name: bwb_fem
description: >
  Blended wing body of the NACRE/ACFA class (80 m span, 1520 m^2): centre body with spine,
  swept outer wings, engines on the aft centre body. Most of the fuel is in the centre body
  (50 t of 64 t per side), as in BWB designs whose thick centre section holds the tanks; 14 t
  is in the outer-wing box. The outer wing carries 19.41 kg/m^2 of non-structural mass
  (leading- and trailing-edge devices, secondary structure, systems: mass 1210.54 / 227.63 kg/m,
  i_torsion 2.496e4 / 345 kg m at root / tip, on 900 / 150 kg/m of box structure). Tuned
  inputs (benchmarks/tune_bwb_fem.py, on the shipped 40-state plant of the Roger fit): the
  non-structural mass and the outer wing's out-of-plane bending stiffness (about 3 % below the
  initial estimate) place mass case 4's eta_z-law peaks,
  with the SAS in the loop (the paper's "original aircraft"), at 5.94 and 12.58 rad/s; the first
  peak follows the wing's mass, the second its stiffness. The centre-body box's EI_out (x1.54 of
  the initial estimate) sets the third peak (23.1 rad/s, a mode with centre-body bending): at
  x2.57 it was larger than the first peak, unlike Fig. 7. With the earlier fuel split (28 t in
  each wing) the first wing mode fell to 4.35 rad/s at full fuel and coupled with the SAS short
  period; now it spans 6.5 (MC1) to 5.0 rad/s (MC7).
flight:
  mach: 0.85
  dynamic_pressure: 11069.0     # Pa (paper, Fig. 4)
  temperature: 216.65           # K, ISA stratosphere -> V = 250.9 m/s, rho = 0.352 kg/m^3
reference:
  chord: 20.0                   # m; b_ref = 10 m in k = omega b_ref / V (Eq. 8)
components:
  - name: spine                 # centre-body keel on the symmetry plane
    up: [0.0, 0.0, 1.0]
    elements: [3, 3, 3, 2]
    stations:
      - {axis: [0.0, 0.0, 0.0],  ea: 1.0e11, gj: 2.0e11, ei_out: 2.0e11, ei_in: 4.0e11, mass: 300.0, i_torsion: 2000.0}
      - {axis: [8.0, 0.0, 0.0],  ea: 1.0e11, gj: 2.0e11, ei_out: 2.0e11, ei_in: 4.0e11, mass: 400.0, i_torsion: 4000.0}
      - {axis: [18.0, 0.0, 0.0], ea: 1.0e11, gj: 2.0e11, ei_out: 2.0e11, ei_in: 4.0e11, mass: 400.0, i_torsion: 4000.0}
      - {axis: [32.0, 0.0, 0.0], ea: 1.0e11, gj: 2.0e11, ei_out: 1.0e11, ei_in: 2.0e11, mass: 300.0, i_torsion: 3000.0}
      - {axis: [42.0, 0.0, 0.0], ea: 1.0e11, gj: 1.0e11, ei_out: 5.0e10, ei_in: 1.0e11, mass: 200.0, i_torsion: 1000.0}
  - name: centre_body           # spanwise box of the centre body, lifting
    elements: [6]
    lifting: {axis_chord_fraction: 0.40, cl_alpha: auto}
    stations:
      - {axis: [18.0, 0.0, 0.0], chord: 45.0, incidence_deg: 1.5, ea: 2.0e11, gj: 2.0e+11, ei_out: 7.6758e+9, ei_in: 1.0e+12, mass: 1500.0, cg_aft: 0.0, i_torsion: 2.0e5}
      - {axis: [20.0, 16.0, 0.6], chord: 20.0, incidence_deg: 2.5, ea: 1.0e11, gj: 6.0e+10, ei_out: 1.5352e+9, ei_in: 5.0e+11, mass: 900.0, cg_aft: 0.5, i_torsion: 3.0e4}
  - name: wing                  # outer wing, LE sweep 35 deg, dihedral 5 deg
    elements: [18]
    lifting: {axis_chord_fraction: 0.375, cl_alpha: auto}
    stations:
      - {axis: [20.0, 16.0, 0.6], chord: 16.0, incidence_deg: 3.5, ea: 5.0e10, gj: 3.6e+9, ei_out: 3.4043e+8, ei_in: 3.0e+11, mass: 1210.54, cg_aft: 0.6, i_torsion: 2.4956e+4}
      - {axis: [33.3, 40.0, 2.7], chord: 4.0, incidence_deg: 1.5, ea: 1.0e10, gj: 9.0e+7, ei_out: 6.8084e+6, ei_in: 6.0e+9, mass: 227.63, cg_aft: 0.3, i_torsion: 344.68}
point_masses:
  - {name: cockpit,  at: [4.0, 0.0, 0.5],  mass: 4000.0, component: spine}
  - {name: systems,  at: [8.0, 0.0, 0.0], mass: 12000.0, component: spine}
  - {name: payload,  at: [11.0, 6.0, 0.0], mass: 24000.0, inertia: [1.0e5, 1.0e5, 1.0e5], component: centre_body}
  - {name: engine,   at: [36.0, 5.0, 3.0], mass: 7000.0, inertia: [1.0e4, 3.0e4, 3.0e4], component: spine}
  - {name: fin,      at: [40.0, 10.0, 3.0], mass: 1500.0, component: centre_body}
fuel_tanks:
  - {name: centre_tank, component: centre_body, y_range: [0.0, 16.0], mass: 50000.0, cg_aft: -1.5, i_torsion: 3.0e4}
  - {name: wing_tank,   component: wing, y_range: [16.0, 34.0], mass: 14000.0, cg_aft: 0.5, i_torsion: 4.0e3}
controls:
  elevator: {component: centre_body, y_range: [0.0, 8.0], chord_fraction: 0.15}
sensors:
  cg: {component: spine, station: 2}
  tip: {component: wing, station: -1}
cut: {component: wing, station: 0}
modes: {n_elastic: 94, damping: 0.02}
aero:
  method: strip
  k: [0.0, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.65, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5]
  cd0: 0.010
  oswald: 0.85
rfa: {method: roger, n_lag: 12}  # each GAF column its own 12 lag terms, weighted (weight_k_floor): every plant passes its build check
mass_cases:
  - {number: 1, fuel_fraction: 0.0}
  - {number: 2, fuel_fraction: 0.0625}
  - {number: 3, fuel_fraction: 0.125}
  - {number: 4, fuel_fraction: 0.25}
  - {number: 5, fuel_fraction: 0.5}
  - {number: 6, fuel_fraction: 0.75}
  - {number: 7, fuel_fraction: 1.0}
flight_points:                  # the envelope (dzvload model build --flight-point NAME|all); flight above is the paper's
  - {name: design, mach: 0.85, dynamic_pressure: 11069.0}
  - {name: M070_h09000, mach: 0.70, altitude_m: 9000.0}
  - {name: M070_h11000, mach: 0.70, altitude_m: 11000.0}
  - {name: M070_h13000, mach: 0.70, altitude_m: 13000.0}
  - {name: M078_h09000, mach: 0.78, altitude_m: 9000.0}
  - {name: M078_h11000, mach: 0.78, altitude_m: 11000.0}
  - {name: M078_h13000, mach: 0.78, altitude_m: 13000.0}
  - {name: M085_h09000, mach: 0.85, altitude_m: 9000.0}
  - {name: M085_h11000, mach: 0.85, altitude_m: 11000.0}
  - {name: M085_h13000, mach: 0.85, altitude_m: 13000.0}
reduce_states: 40              # the shipped plants: balanced SPA of all but the flight mechanics (docs/validation.md)
