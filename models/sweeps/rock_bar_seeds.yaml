# The rock-bar trial (trot at 1 m/s, 12 m of bars) on 10 terrain layouts:
# issue 4's robustness study.
#
#   cpg-drake sweep models/sweeps/rock_bar_seeds.yaml --workers 2
name: rock_bar_seeds
description: "rock_bars over terrain seeds 0..9"
base_scenario: rock_bars
mode: grid
fields:
  terrain.seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
axes: [terrain.seed]
