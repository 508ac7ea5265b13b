# Vision success regression (tests/regression/test_success_rates.py; the same rules as thresholds.yaml,
# hopsim/batch/regression.py): the camera pipeline end to end (SfM, parabola scale, dense, ICP, the
# bad-map checks) on two procedural scenarios. reference.outcomes is recorded by
# `python benchmarks/set_thresholds.py --file tests/regression/vision.yaml [--from-run RUN_DIR]` from
# one run of the code version it names.
batch:
  scenarios:
  - flat-rocky
  - valley-plateau
  planners:
  - normal
  - protrusion
  seeds: 0-2
  perception: vision
  overrides: []
  timeout_s: 1800
cell_alpha: 0.005
batch_alpha: 0.01
difference_alpha: 0.05
difference_checked: []
rugged: []
not_worse_alpha: 0.05
reference:
  date: '2026-12-17'
  code_versions:
  - c77aea8634c91afd
  run_dirs:
  - runs/vision-reference-v6/code-c77aea8634c91afd
  outcomes:
    flat-rocky:
      normal:
        0: reached_goal
        1: collision
        2: reached_goal
      protrusion:
        0: reached_goal
        1: collision
        2: reached_goal
    valley-plateau:
      normal:
        0: reached_goal
        1: reached_goal
        2: perception_failed
      protrusion:
        0: reached_goal
        1: reached_goal
        2: no_safe_target
