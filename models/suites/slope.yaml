# Slopes (§IV, Fig. 7): trot up a slope to a 2.3 m plateau (3 m long) and
# down again. Every run climbs and descends: the terrain ends at
# x = 2 + 2 * 2.3 / tan(angle) + 3 m (26.6 m at 12 deg, 37.7 m at 8 deg),
# and each set's duration_s is long enough that a run meeting the progress
# criterion (0.8 of the commanded distance) has its body 1 m past that end
# at the set's slowest speed and shallowest angle (tests/test_validate.py
# checks it). Hence the two speed sets with their own durations.
#
#   cpg-drake validate slope
#
# Format: see the docstring of cpg_drake/studies/validate.py.
name: slope
description: "Slopes: angle, speed and friction (base slope_12deg, up and down)"
base_scenario: slope_12deg
timeout_s: 1800
splits:
  tuning: {seed: 1505}
  validation: {seed: 2606}
sets:
  angle:
    description: "8-15 deg at 0.5 m/s (98 s)"
    overrides: {duration_s: 98.0}
    fields:
      terrain.slope_angle_deg: {uniform: [8.0, 15.0]}
    samples: {tuning: 8, validation: 16}
    bins: 4
  speed_slow:
    description: "12 deg at 0.3-0.5 m/s (116 s)"
    overrides: {duration_s: 116.0}
    fields:
      speed_mps: {uniform: [0.3, 0.5]}
    samples: {tuning: 8, validation: 16}
    bins: 4
  speed_fast:
    description: "12 deg at 0.5-0.8 m/s (70 s)"
    overrides: {duration_s: 70.0}
    fields:
      speed_mps: {uniform: [0.5, 0.8]}
    samples: {tuning: 8, validation: 16}
    bins: 4
  friction:
    description: "12 deg at 0.5 m/s, Coulomb friction 0.6-0.9 (70 s)"
    overrides: {duration_s: 70.0}
    fields:
      terrain.friction: {uniform: [0.6, 0.9]}
    samples: {tuning: 8, validation: 16}
    bins: 4
