# The controller planned as the default (being measured): the paper's CPG
# with the modules beyond the paper's reflexes.
reflexes:
  rpy: {enabled: false}
  body_balance: {enabled: false}
  posture: {enabled: true}
  foot_placement: {enabled: true}
  contact_phase: {enabled: true}
  stumble: {enabled: true}
  yaw_stroke: {enabled: true, gain: 0.5}
heading: {heading_gain_per_s: 2.0, yaw_rate_gain_s: 0.1, max_slow_fraction: 0.5}
speed_control: {max_heading_error_deg: 15}
