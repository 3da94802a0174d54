# Named scenarios for `cpg-drake run --scenario NAME`. Each entry overrides
# the defaults of cpg_drake.scenarios.Scenario (loaded with Drake's
# yaml_load_typed: an unknown or mistyped key is an error). Without a name,
# `cpg-drake run` is the main job: trot on flat ground at 1 m/s for 10 s.

flat_trot:
  description: "Trot on flat ground at 1.0 m/s for 20 s"
  duration_s: 20.0
  speed_mps: 1.0
  cpg: {gait: trot}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

flat_trot_slow:
  description: "Trot on flat ground at 0.5 m/s for 20 s"
  duration_s: 20.0
  speed_mps: 0.5
  cpg: {gait: trot}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

flat_walk:
  description: "Walk on flat ground at 0.5 m/s for 20 s"
  duration_s: 20.0
  speed_mps: 0.5
  cpg: {gait: walk, step_height_m: 0.06}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

speed_change:
  description: "Trot at 0.5 m/s, then 1.0 m/s from t = 8 s (run-time k swap)"
  duration_s: 16.0
  speed_mps: 0.5
  cpg: {gait: trot}
  commands:
    - {time_s: 8.0, speed_mps: 1.0}

gait_change:
  description: "Trot at 0.5 m/s, then walk from t = 8 s (run-time network swap)"
  duration_s: 16.0
  speed_mps: 0.5
  cpg: {gait: trot, step_height_m: 0.06}
  commands:
    - {time_s: 8.0, gait: walk}

pace_flat:
  description: "Pace on flat ground at 0.5 m/s for 10 s"
  duration_s: 10.0
  speed_mps: 0.5
  cpg: {gait: pace}

bound_flat:
  description: "Bound on flat ground at 0.5 m/s for 10 s"
  duration_s: 10.0
  speed_mps: 0.5
  cpg: {gait: bound}

jump_flat:
  description: "Jump gait on flat ground at 0.5 m/s for 10 s"
  duration_s: 10.0
  speed_mps: 0.5
  cpg: {gait: jump}

pronk_flat:
  description: "Pronk on flat ground at 0.5 m/s for 10 s"
  duration_s: 10.0
  speed_mps: 0.5
  cpg: {gait: pronk}

continuous_check:
  description: "Cross-check: the default trot on a continuous plant (implicit Euler, torque PD), 2 s"
  duration_s: 2.0
  speed_mps: 1.0
  cpg: {gait: trot, startup_s: 0.5}
  robot: {pd_controlled: false}
  plant_config: {time_step: 0.0}
  simulator_config:
    integration_scheme: implicit_euler
    max_step_size: 0.001
    accuracy: 0.001
    use_error_control: true
