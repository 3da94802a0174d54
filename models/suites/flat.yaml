# Flat ground: each gait over its k-library's speed range (cpg-drake gaits:
# the walk up to 0.7 m/s, the trot up to 1.5 m/s), 20 s runs judged on
# progress (>= 0.85) and lateral drift (<= 0.5 m per 10 m).
#
#   cpg-drake validate flat
#
# Format: see the docstring of cpg_drake/studies/validate.py.
name: flat
description: "Flat ground: trot and walk over their speed ranges (bases flat_trot, flat_walk, 20 s)"
timeout_s: 900
splits:
  tuning: {seed: 1707}
  validation: {seed: 2808}
sets:
  trot:
    description: "trot at 0.3-1.5 m/s"
    base_scenario: flat_trot
    fields:
      speed_mps: {uniform: [0.3, 1.5]}
    samples: {tuning: 8, validation: 24}
    bins: 6
  walk:
    description: "walk at 0.2-0.7 m/s"
    base_scenario: flat_walk
    fields:
      speed_mps: {uniform: [0.2, 0.7]}
    samples: {tuning: 8, validation: 24}
    bins: 5
