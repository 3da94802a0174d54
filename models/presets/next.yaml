# The modules beyond the paper's reflexes, as the pace, bound, jump and
# pronk are designed with (GaitMotion.controller, robot/klibrary.py): the
# same switches and heading settings as the default controller, kept as a
# preset so that a flight gait keeps them under the v1 or paper presets'
# defaults. The push responses added after those gaits were measured
# (ground-frame foot targets, 0.5 m / 5 m/s steps, the push cadence) are
# held at their earlier values here: a bound or a jump pitches by design,
# and the pushes were not measured with those gaits. (The pace's controller,
# robot/klibrary.py, puts them back: the pace does not pitch by design.)
# The stride is calibrated (cpg.speed_calibration, models/library/
# speed_calibration.json): without it these gaits run 12-16% faster than
# commanded (the pace 10% slower), and a gait command hands the new gait a
# stride that overshoots the band its speed is judged by.
# The stumble correction's lift ramps its rate (max_accel_mps2): at a
# flight gait's lift-off and touchdown the leg is nearly straight, and a
# 3 m/s step of the lift's rate is a 16-24 rad/s step of the knee command
# through J⁻¹ (the command steps of the transitions into the bound,
# docs/gaits.md).
cpg: {speed_calibration: true}
reflexes:
  rpy: {enabled: false}
  body_balance: {enabled: false}
  posture: {enabled: true}
  foot_placement: {enabled: true, attitude_compensation: 0.0, max_step_m: 0.25, max_rate_mps: 2.5}
  contact_phase: {enabled: true, push_cadence_factor: 0.0}
  stumble: {enabled: true, max_accel_mps2: 200.0}
  yaw_stroke: {enabled: true, gain: 0.5}
heading: {heading_gain_per_s: 2.0, yaw_rate_gain_s: 0.1, max_slow_fraction: 0.5}
speed_control: {max_heading_error_deg: 15}
