# Vision success regression (tests/regression/test_success_rates.py; the same rules as thresholds.yaml,
# hopsim/testing/regression.py): the camera pipeline end to end (SfM, parabola scale, dense, ICP, the
# bad-map checks) on two procedural scenarios, 5 seeds each (5 so that the paired "normal not worse" test on
# the rugged one can fire: 0.5^5 < not_worse_alpha). A list left empty must say why under `unchecked`
# (its test is then skipped with that reason, never passed). batch_alpha is 0.02, not 0.01: with 20
# missions, two successes lost in every cell (16 -> 8) has p = 0.011 (tests/test_regression_rules.py
# requires such a loss to fail; redrawn seeds still fail by chance in under 2 % of runs). reference.outcomes is recorded by
# `python benchmarks/set_thresholds.py --file tests/regression/vision.yaml [--from-run RUN_DIR]` from
# one run of the code version it names.
batch:
  scenarios:
  - flat-rocky
  - valley-plateau
  planners:
  - normal
  - protrusion
  seeds: 0-4
  perception: vision
  overrides: []
  timeout_s: 1800
cell_alpha: 0.005
batch_alpha: 0.02
difference_alpha: 0.05
difference_checked: []
rugged:
- valley-plateau
unchecked:
  difference_checked: 'no climbing world has a normal - protrusion difference in vision
    mode to hold: both planners reached 0 of 9 goals on terraced-hill, crater-exit
    and mesa-goal (seeds 0-2, 2026-12-21), with the last-flight map and with the fused
    map (docs/results.md, "Vision on the climbing worlds"; issue 23)'
not_worse_alpha: 0.05
reference:
  date: '2026-12-22'
  code_versions:
  - 4bfec4ff9b33315f
  run_dirs:
  - /tmp/ref/vision/code-4bfec4ff9b33315f
  machine:
    cpu_model: AMD EPYC
    arch: x86_64
    n_cpus: 2
    numpy_simd:
    - X86_V3
    blas:
    - library: openblas
      version: 0.3.15
      core_type: Zen
      threads: 2
      file: libopenblasp-r0-59ffcd50.3.15.so
    - library: openblas
      version: 0.3.30
      core_type: Haswell
      threads: 2
      file: libscipy_openblas-6cdc3b4a.so
    - library: openblas
      version: 0.3.31.188.0
      core_type: Haswell
      threads: 2
      file: libscipy_openblas64_-32a4b2a6.so
    libc: glibc 2.36
    python: 3.11.7
    numpy: 2.4.6
    mujoco: 4.0.1
    numpy_dispatch_pinned: true
    env: {}
  outcomes:
    flat-rocky:
      normal:
        0: collision
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
      protrusion:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
    valley-plateau:
      normal:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: max_hops
        4: reached_goal
      protrusion:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
