# Success-rate regression thresholds (tests/regression/test_success_rates.py).
# The batch below is fixed; min_success_rate is written by benchmarks/set_thresholds.py as the
# lower bound of the 95 % Wilson interval of a reference run, floored to a multiple of 0.05.
# null = not measured yet (the suite then skips with a pointer to set_thresholds.py).
batch:
  scenarios:
  - flat-rocky
  - rolling-hills
  - valley-plateau
  - crater-field
  planners:
  - normal
  - protrusion
  seeds: 0-9
  perception: oracle
  overrides: []
  timeout_s: 900
rugged:
- rolling-hills
- valley-plateau
- crater-field
# With 10 paired seeds a one-mission difference is noise (exact McNemar p = 1): "normal not worse"
# fails only when protrusion wins by 2+ missions.
not_worse_tolerance: 1
min_success_rate:
  flat-rocky:
    normal: 0.45
    protrusion: 0.35
  rolling-hills:
    normal: 0.3
    protrusion: 0.2
  valley-plateau:
    normal: 0.7
    protrusion: 0.45
  crater-field:
    normal: 0.35
    protrusion: 0.3
reference:
  date: '2026-12-13'
  run_dir: runs/regression-thresholds
  rates:
    flat-rocky:
      normal:
        successes: 8
        n: 10
        rate: 0.8
        wilson95:
        - 0.4902
        - 0.9433
        failures:
          collision: 2
      protrusion:
        successes: 7
        n: 10
        rate: 0.7
        wilson95:
        - 0.3968
        - 0.8922
        failures:
          collision: 3
    rolling-hills:
      normal:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          collision: 1
          unsafe_landing: 1
          tipped: 1
          physics_error: 1
      protrusion:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          collision: 1
          tipped: 1
          no_safe_target: 3
    valley-plateau:
      normal:
        successes: 10
        n: 10
        rate: 1.0
        wilson95:
        - 0.7225
        - 1.0
        failures: {}
      protrusion:
        successes: 8
        n: 10
        rate: 0.8
        wilson95:
        - 0.4902
        - 0.9433
        failures:
          collision: 1
          no_safe_target: 1
    crater-field:
      normal:
        successes: 7
        n: 10
        rate: 0.7
        wilson95:
        - 0.3968
        - 0.8922
        failures:
          no_safe_target: 2
          physics_error: 1
      protrusion:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          tipped: 1
          no_safe_target: 3
