# The controller as it was before the modules beyond the paper's reflexes
# were added (the defaults of cpg-drake up to the robustness work): the
# paper's three reflexes with this library's changes (collision lifts the
# foot, body balance steps by the capture point), the heading and speed
# supervisor as first tuned. The "before" of docs/robustness.md.
#
#   cpg-drake validate --overrides models/presets/v1.yaml
reflexes:
  rpy: {enabled: true}
  collision: {enabled: true, direction: lift}
  body_balance: {enabled: true, mode: capture}
  posture: {enabled: false}
  foot_placement: {enabled: false}
  stumble: {enabled: false}
  yaw_stroke: {enabled: false}
  contact_phase: {enabled: false}
heading: {enabled: true, heading_gain_per_s: 5.0, yaw_rate_gain_s: 0.0, max_slow_fraction: 0.0}
speed_control: {enabled: true, max_heading_error_deg: 180.0}
