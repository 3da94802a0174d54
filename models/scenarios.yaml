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
  description: "Pace on flat ground at 0.5 m/s for 20 s (the gait's designed controller, docs/gaits.md)"
  duration_s: 20.0
  speed_mps: 0.5
  cpg: {gait: pace}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

bound_flat:
  description: "Bound on flat ground at 0.5 m/s for 20 s (the gait's designed controller, docs/gaits.md)"
  duration_s: 20.0
  speed_mps: 0.5
  cpg: {gait: bound}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

jump_flat:
  description: "Jump gait on flat ground at 0.5 m/s for 20 s (the gait's designed controller, docs/gaits.md)"
  duration_s: 20.0
  speed_mps: 0.5
  cpg: {gait: jump}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

pronk_flat:
  description: "Pronk on flat ground at 0.5 m/s for 20 s (the gait's designed controller, docs/gaits.md)"
  duration_s: 20.0
  speed_mps: 0.5
  cpg: {gait: pronk}
  criteria: {min_progress_ratio: 0.85, max_lateral_drift_per_10m: 0.5}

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

# --- The paper's trials (§IV, Figs. 7-9) ---

slope_12deg:
  description: "Fig. 7: trot at 0.5 m/s up a 12 deg slope to a 2.3 m plateau and down again"
  duration_s: 62.0
  speed_mps: 0.5
  cpg: {gait: trot, step_height_m: 0.10}
  terrain: {kind: slope}
  criteria: {min_progress_ratio: 0.8}

push_2000N:
  description: "Fig. 8: trot at 1 m/s, 2000 N on the left side of the body for 0.1 s (200 N s)"
  duration_s: 10.0
  speed_mps: 1.0
  cpg: {gait: trot}
  pushes:
    - {time_s: 4.0, force_N: 2000.0, duration_s: 0.1, direction_deg: -90.0}
  criteria: {min_progress_ratio: 0.8, push_recovery_roll_deg: 5.0, push_recovery_time_s: 3.0}

rock_bars:
  description: "Fig. 9: trot at 1 m/s over 12 m of randomly crossed rock bars (12 cm wide, 2-6 cm high)"
  duration_s: 14.0
  speed_mps: 1.0
  cpg: {gait: trot, step_height_m: 0.12}
  terrain: {kind: rock_bars}
  criteria: {min_progress_ratio: 0.8}
