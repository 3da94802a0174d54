# A tiny sweep over flat-ground runs: commanded speed x gait, 1 s each
# (4 runs). For the tests and the README:
#
#   cpg-drake sweep models/sweeps/example_flat.yaml --workers 2
#
# Format: see the docstring of cpg_drake/studies/sweep/spec.py.
name: example_flat
description: "Flat ground, 1 s runs: speed_mps x gait (trot, walk)"
# No base_scenario: the Scenario defaults (trot on flat ground).
overrides:
  duration_s: 1.0
  cpg: {startup_s: 0.5}
mode: grid
fields:
  # The walk is designed and measured for 0.2-0.6 m/s (its k-library
  # reaches 0.7), the trot for 0.3-1.5 m/s (the flat suite; docs/robot.md).
  speed_mps: [0.3, 0.5]
  cpg.gait: [trot, walk]
axes: [speed_mps, cpg.gait]
