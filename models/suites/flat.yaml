# Flat ground: each gait over its speed range (the walk and the trot over
# their k-libraries' ranges, the pace, jump, bound and pronk over the ranges
# issue 14 asks for), 20 s runs judged on progress (>= 0.85) and lateral
# drift (<= 0.5 m per 10 m), each gait with its own controller.
#
#   cpg-drake validate flat
#
# Format: see the docstring of cpg_drake/studies/validate.py.
name: flat
description: "Flat ground: every gait over its speed range (bases flat_trot, flat_walk, <gait>_flat, 20 s)"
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
  pace:
    description: "pace at 0.2-1.2 m/s"
    base_scenario: pace_flat
    fields:
      speed_mps: {uniform: [0.2, 1.2]}
    samples: {tuning: 8, validation: 12}
    bins: 5
  jump:
    description: "jump at 0.3-0.8 m/s"
    base_scenario: jump_flat
    fields:
      speed_mps: {uniform: [0.3, 0.8]}
    samples: {tuning: 6, validation: 12}
    bins: 5
  bound:
    description: "bound at 0.3-0.8 m/s"
    base_scenario: bound_flat
    fields:
      speed_mps: {uniform: [0.3, 0.8]}
    samples: {tuning: 6, validation: 12}
    bins: 5
  pronk:
    description: "pronk at 0.3-0.8 m/s"
    base_scenario: pronk_flat
    fields:
      speed_mps: {uniform: [0.3, 0.8]}
    samples: {tuning: 6, validation: 12}
    bins: 5
