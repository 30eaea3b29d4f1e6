# config.yaml of a record written at a746286, before robot: became a section
scene: tiny-test
modes:
- poke
mode_settings: {}
interactions: 2
count_failed: true
strategy: entropy
strategy_options: {}
preset: default
seed: 3
robot: sim
franka: null
device: cpu
threads: null
images: true
rerun: false
heldout: true
scan:
  views: 8
  radius_m: 0.45
  height_m: 0.5
  geometry_s: 30.0
  mesh_resolution: 64
training:
  per_interaction_s: 2.0
  background: true
  steps_per_second: null
  motion_steps_per_second: 1.0
  table_confidence: 0.3
  keep_labels_after_change: true
  label_all_views: true
selection:
  width: 160
  views: first
  candidates: 64
  reach_m: 0.8
  coverage_m: 0.05
  categorical_coverage: 0.5
  categorical_coverage_end: null
  coverage_surfaces: true
  refine_iterations: 600
  confident_below: null
disturbance:
  enabled: true
  surge: 0.01
  max_rescans: 3
