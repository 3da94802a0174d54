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
  speed_mps: [0.3, 0.5]        # both inside the walk k-library (<= 0.6 m/s)
  cpg.gait: [trot, walk]
axes: [speed_mps, cpg.gait]
