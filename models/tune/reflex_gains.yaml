# Tunes the paper's reflex gains and the heading gain (for the v1 and the
# paper presets, --overrides models/presets/v1.yaml: the default controller
# has RPY leveling and the body-balance step off, see controller_gains.yaml)
# on the tuning splits of the rock-bar (2-6 cm) and the push-from-both-sides
# sets (16 + 12 runs per trial, about
# 4 min of CPU), then scores the best parameters and the untuned defaults
# on the validation splits of the rock_bars and push suites.
#
#   cpg-drake tune reflex_gains --trials 40 --workers 2
#   cpg-drake tune reflex_gains --trials 3 --limit 1 --overrides '{duration_s: 0.5}'
#                                         # a smoke check (see docs/robustness.md)
#
# Format and objective: see the docstring of cpg_drake/studies/tune.py.
name: reflex_gains
description: "RPY, collision, body-balance and heading gains on rock bars and pushes"
params:
  reflexes.rpy.k_rpy: {float: [0.5, 5.0], log: true}            # default 3
  reflexes.collision.hold_s: {float: [0.04, 0.2]}               # default 0.08
  reflexes.collision.force_threshold_N: {float: [20.0, 80.0]}   # default 40
  reflexes.body_balance.capture_gain: {float: [0.5, 1.5]}       # default 1
  heading.heading_gain_per_s: {float: [1.0, 10.0], log: true}   # default 5
  reflexes.collision.direction: {categorical: [lift, force]}    # default lift
objective:
  sets: [rock_bars:bars_2_6, push:sides]
  weights: {success: 1.0, progress: 0.5, tilt: 0.5}
validate: [rock_bars, push]
sampler: tpe
seed: 0
trials: 40
startup_trials: 10
enqueue_defaults: true
