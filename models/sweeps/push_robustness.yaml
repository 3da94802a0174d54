# Push recovery over push force x push direction x gait phase at which the
# push starts (6 x 8 x 4 = 192 runs) on the base scenario push_2000N (the
# paper's 2000 N push on the left side, §IV). The heat map is force x
# direction, over all gait phases.
#
#   cpg-drake sweep models/sweeps/push_robustness.yaml --workers 2
#
# Format: see the docstring of cpg_drake/studies/sweep/spec.py.
name: push_robustness
description: "Push recovery: force x direction x gait phase (base push_2000N)"
base_scenario: push_2000N
mode: grid
fields:
  pushes.0.force_N: [500, 1000, 1500, 2000, 2500, 3000]
  # The direction the force points, from +x; -90 pushes toward -y (applied
  # on the left side, as in the paper).
  pushes.0.direction_deg: [-180, -135, -90, -45, 0, 45, 90, 135]
  # Leg LF's gait phase at the start of the push.
  pushes.0.gait_phase: [0.0, 0.25, 0.5, 0.75]
axes: [pushes.0.force_N, pushes.0.direction_deg]
