# An extra held-out draw of the `transitions` suite (issue 14): the same sets
# and fields with another validation seed (3636) and 40 runs per set, drawn
# after the gait routes (cpg.gait_routes) were chosen on the transition matrix,
# to judge them on cases no choice was made on (docs/gaits.md). Not a shipped
# suite (`cpg-drake validate` with no SUITE does not run it):
#
#   cpg-drake validate models/suites/held_out/transitions_seed3636.yaml:from_jump,from_bound --workers 2
#
# Run-time gait changes (issue 14): from each gait of Table I to another
# drawn at random, commanded at a random moment of 4-4.5 s (more than a
# whole cycle of every gait but the walk, whose cycle is 0.8 s) during an
# 8 s run at 0.5 m/s, every run with models/presets/next.yaml's controller,
# as scripts/gait_transitions.py runs its matrix. A run succeeds by the
# gait-change criteria (criteria.gait_change_*: no fall, the joint commands
# continuous, the 1 s mean speed back within 25% within 2 s and staying
# there); progress is not judged (the speed is).
#
#
# Format: see the docstring of cpg_drake/studies/validate.py.
name: transitions_seed3636
description: "Run-time gait changes at 0.5 m/s from each gait to another at a random moment of 4-4.5 s (8 s, next.yaml's controller)"
presets: [next]
overrides:
  duration_s: 8.0
  speed_mps: 0.5
  cpg: {gait_controller: false}
  commands: [{time_s: 4.0, gait: trot}]
  output: {log_period_s: 0.002}
  criteria: {min_progress_ratio: 0.0}
timeout_s: 600
samples: {tuning: 10, validation: 40}
splits:
  tuning: {seed: 1414}
  validation: {seed: 3636}
sets:
  from_walk:
    description: "walk to trot, pace, jump, bound or pronk"
    overrides: {cpg: {gait: walk}}
    fields:
      commands.0.gait: {choice: [trot, pace, jump, bound, pronk]}
      commands.0.time_s: {uniform: [4.0, 4.5]}
  from_trot:
    description: "trot to walk, pace, jump, bound or pronk"
    overrides: {cpg: {gait: trot}}
    fields:
      commands.0.gait: {choice: [walk, pace, jump, bound, pronk]}
      commands.0.time_s: {uniform: [4.0, 4.5]}
  from_pace:
    description: "pace to walk, trot, jump, bound or pronk"
    overrides: {cpg: {gait: pace}}
    fields:
      commands.0.gait: {choice: [walk, trot, jump, bound, pronk]}
      commands.0.time_s: {uniform: [4.0, 4.5]}
  from_jump:
    description: "jump to walk, trot, pace, bound or pronk"
    overrides: {cpg: {gait: jump}}
    fields:
      commands.0.gait: {choice: [walk, trot, pace, bound, pronk]}
      commands.0.time_s: {uniform: [4.0, 4.5]}
  from_bound:
    description: "bound to walk, trot, pace, jump or pronk"
    overrides: {cpg: {gait: bound}}
    fields:
      commands.0.gait: {choice: [walk, trot, pace, jump, pronk]}
      commands.0.time_s: {uniform: [4.0, 4.5]}
  from_pronk:
    description: "pronk to walk, trot, pace, jump or bound"
    overrides: {cpg: {gait: pronk}}
    fields:
      commands.0.gait: {choice: [walk, trot, pace, jump, bound]}
      commands.0.time_s: {uniform: [4.0, 4.5]}
