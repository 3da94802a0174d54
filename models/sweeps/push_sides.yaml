# The paper's push (2000 N for 0.1 s, trot at 1 m/s) from both sides at four
# phases of the gait cycle (8 runs): issue 4's robustness study.
#
#   cpg-drake sweep models/sweeps/push_sides.yaml --workers 2
name: push_sides
description: "push_2000N from the left and the right at 4 gait phases"
base_scenario: push_2000N
mode: grid
fields:
  pushes.0.direction_deg: [-90.0, 90.0]   # -90: on the left side; 90: right
  pushes.0.gait_phase: [0.0, 0.25, 0.5, 0.75]
axes: [pushes.0.gait_phase, pushes.0.direction_deg]
