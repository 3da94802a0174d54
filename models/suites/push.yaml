# Push recovery (§IV, Fig. 8): a 0.1 s push at t = 4 s while trotting, at a
# gait phase (leg LF's) drawn uniformly in [0, 1). The runs are
# deterministic, so the splits differ by their sampling seeds: every
# sampled scenario is in one split only.
#
#   cpg-drake validate push
#
# Format: see the docstring of cpg_drake/studies/validate.py.
name: push
description: "Pushes: side, direction, force, gait phase and speed (base push_2000N, 10 s)"
base_scenario: push_2000N
timeout_s: 600
splits:
  tuning: {seed: 1303}
  validation: {seed: 2404}
sets:
  sides:
    description: "the paper's 2000 N x 0.1 s push on the left (-90) or the right (90) side, at a random gait phase"
    fields:
      # The direction the force points, from +x: -90 pushes toward -y
      # (applied on the left side, as in the paper), 90 toward +y.
      pushes.0.direction_deg: {choice: [-90.0, 90.0]}
      pushes.0.gait_phase: {uniform: [0.0, 1.0]}
    samples: {tuning: 12, validation: 32}
    axes: [pushes.0.gait_phase, pushes.0.direction_deg]
    bins: 4
  directions:
    description: "2000 N x 0.1 s from any direction round the body, at a random gait phase"
    fields:
      pushes.0.direction_deg: {uniform: [-180.0, 180.0]}
      pushes.0.gait_phase: {uniform: [0.0, 1.0]}
    samples: {tuning: 12, validation: 32}
    axes: [pushes.0.direction_deg, pushes.0.gait_phase]
    bins: {pushes.0.direction_deg: 8, pushes.0.gait_phase: 4}
  force_3000:
    description: "3000 N x 0.1 s (300 N s) on the left or the right side, at a random gait phase"
    overrides:
      pushes: [{time_s: 4.0, force_N: 3000.0, duration_s: 0.1, direction_deg: -90.0}]
    fields:
      pushes.0.direction_deg: {choice: [-90.0, 90.0]}
      pushes.0.gait_phase: {uniform: [0.0, 1.0]}
    samples: {tuning: 16, validation: 24}
    axes: [pushes.0.gait_phase, pushes.0.direction_deg]
    bins: 4
  speed:
    description: "2000 N x 0.1 s on the left or the right side while trotting at 0.6-1.4 m/s, at a random gait phase"
    fields:
      speed_mps: {uniform: [0.6, 1.4]}
      pushes.0.direction_deg: {choice: [-90.0, 90.0]}
      pushes.0.gait_phase: {uniform: [0.0, 1.0]}
    samples: {tuning: 8, validation: 24}
    axes: [speed_mps, pushes.0.direction_deg]
    bins: 4
