# Walking over random rock-bar fields: terrain seed x maximum bar height
# (10 x 6 = 60 runs) on the base scenario rock_bars (§IV: bars 12 cm wide,
# 2-6 cm high, laid in a grid net with holes). The heat map is maximum bar
# height x terrain seed; the per-value table of bar height is the result.
#
#   cpg-drake sweep models/sweeps/rock_bar_robustness.yaml --workers 2
#
# Format: see the docstring of cpg_drake/studies/sweep/spec.py.
name: rock_bar_robustness
description: "Rock bars: terrain seed x maximum bar height (base rock_bars)"
base_scenario: rock_bars
mode: grid
fields:
  terrain.bar_height_max_m: [0.03, 0.04, 0.05, 0.06, 0.07, 0.08]
  terrain.seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
axes: [terrain.bar_height_max_m, terrain.seed]
