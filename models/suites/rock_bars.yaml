# Walking over random rock-bar fields (§IV, Fig. 9): trot over 12 m of bars
# laid crosswise and lengthwise at random. The layouts are drawn per split
# from disjoint seed ranges (neither holds seeds 0-9, the fixed instances
# the gains were first tuned on), so no layout is in both splits. The set
# flight_gaits crosses the same fields in the pace, jump, bound and pronk.
#
#   cpg-drake validate rock_bars                 # the validation split
#   cpg-drake validate rock_bars --split tuning
#
# Format: see the docstring of cpg_drake/studies/validate.py.
name: rock_bars
description: "Rock bars: random layouts, bar heights and speeds (base rock_bars, 14 s)"
base_scenario: rock_bars
timeout_s: 900
splits:
  tuning:
    seed: 1101
    fields:
      terrain.seed: {integers: [10000, 19999]}
  validation:
    seed: 2202
    fields:
      terrain.seed: {integers: [20000, 29999]}
sets:
  bars_2_6:
    description: "bars from 2 cm up to 4-6 cm high, trot at 0.8-1.0 m/s"
    fields:
      # Bar heights are uniform in [bar_height_min_m (2 cm), this].
      terrain.bar_height_max_m: {uniform: [0.04, 0.06]}
      speed_mps: {uniform: [0.8, 1.0]}
    samples: {tuning: 16, validation: 50}
    axes: [terrain.bar_height_max_m, speed_mps]
    bins: 4
  bars_8cm:
    description: "bars from 2 cm up to 8 cm high (a 12 cm swing clears up to ~10 cm), trot at 0.8-1.0 m/s"
    overrides:
      terrain: {bar_height_max_m: 0.08}
      cpg: {step_height_m: 0.12}
    fields:
      speed_mps: {uniform: [0.8, 1.0]}
    samples: {tuning: 8, validation: 24}
    bins: 4
  flight_gaits:
    description: "bars from 2 cm up to 4-6 cm high, the pace, jump, bound or pronk at 0.5-0.8 m/s (the top of their ranges), each gait with its own controller (28 s: the whole 12 m field at 0.5 m/s)"
    overrides: {duration_s: 28.0}
    fields:
      cpg.gait: {choice: [pace, jump, bound, pronk]}
      terrain.bar_height_max_m: {uniform: [0.04, 0.06]}
      speed_mps: {uniform: [0.5, 0.8]}
    samples: {tuning: 12, validation: 24}
    axes: [speed_mps, terrain.bar_height_max_m]
    bins: 4
