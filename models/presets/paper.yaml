# The paper's controller (Tran et al. 2009, §III): the three reflexes of
# Eqs. 6-8 as published, and nothing beyond them (no supervisor, no
# foot-offset modules, no contact-driven phase). Apply it on top of any
# scenario:
#
#   cpg-drake run --scenario slope_12deg --scenario-text "$(cat models/presets/paper.yaml)"
#   cpg-drake validate --overrides models/presets/paper.yaml
reflexes:
  rpy: {enabled: true}
  collision: {enabled: true, direction: force}
  body_balance: {enabled: true, mode: fixed}
  posture: {enabled: false}
  foot_placement: {enabled: false}
  stumble: {enabled: false}
  yaw_stroke: {enabled: false}
  contact_phase: {enabled: false}
heading: {enabled: false}
speed_control: {enabled: false}
