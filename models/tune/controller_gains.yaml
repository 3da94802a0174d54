# Tunes the default controller's module gains (posture, foot placement, yaw
# strokes, heading) on the tuning splits of the rock-bar (2-6 cm), the
# push-from-any-direction and the flat-trot sets, then scores the best
# parameters and the untuned defaults on the validation splits of the
# rock_bars, push and flat suites.
#
#   cpg-drake tune controller_gains --trials 40 --workers 2
#   cpg-drake tune controller_gains --trials 8 --limit 6 --workers 2 --no-validate
#                                         # the small study of docs/robustness.md
#
# (reflex_gains.yaml tunes the paper's reflexes: use it with
# --overrides models/presets/v1.yaml.) Format and objective: see the
# docstring of cpg_drake/studies/tune.py.
name: controller_gains
description: "Posture, foot-placement, yaw-stroke and heading gains on rock bars, pushes and flat trots"
params:
  reflexes.posture.attitude_gain: {float: [0.5, 2.0]}             # default 1
  reflexes.posture.height_gain: {float: [0.2, 1.0]}               # default 0.5
  reflexes.foot_placement.gain: {float: [0.5, 1.5]}               # default 1
  reflexes.foot_placement.forward_gain: {float: [0.0, 1.0]}       # default 0.25
  reflexes.yaw_stroke.gain: {float: [0.2, 1.0]}                   # default 0.5
  heading.heading_gain_per_s: {float: [1.0, 5.0], log: true}      # default 2
objective:
  sets: [rock_bars:bars_2_6, push:directions, flat:trot]
  weights: {success: 1.0, progress: 0.5, tilt: 0.5}
validate: [rock_bars, push, flat]
sampler: tpe
seed: 0
trials: 40
startup_trials: 10
enqueue_defaults: true
