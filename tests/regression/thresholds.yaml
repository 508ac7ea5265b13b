# Success-rate regression thresholds (tests/regression/test_success_rates.py).
# The batch below is fixed; min_success_rate is written by benchmarks/set_thresholds.py as the
# lower bound of the 95 % Wilson interval of a reference run, floored to a multiple of 0.05.
# null = not measured yet (the suite then skips with a pointer to set_thresholds.py).
# With 10 paired seeds a one-mission difference is noise (exact McNemar p = 1): "normal not worse"
# fails only when protrusion wins by 2+ missions.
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
not_worse_tolerance: 1
min_success_rate:
  flat-rocky:
    normal: 0.2
    protrusion: 0.2
  rolling-hills:
    normal: 0.2
    protrusion: 0.1
  valley-plateau:
    normal: 0.7
    protrusion: 0.55
  crater-field:
    normal: 0.55
    protrusion: 0.3
reference:
  date: '2026-12-16'
  run_dir: runs/regression-thresholds
  rates:
    flat-rocky:
      normal:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          collision: 3
          no_safe_target: 2
      protrusion:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          collision: 3
          no_safe_target: 2
    rolling-hills:
      normal:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          unsafe_landing: 1
          tipped: 3
          no_safe_target: 1
      protrusion:
        successes: 3
        n: 10
        rate: 0.3
        wilson95:
        - 0.1078
        - 0.6032
        failures:
          collision: 1
          unsafe_landing: 2
          tipped: 2
          no_safe_target: 2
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
        successes: 9
        n: 10
        rate: 0.9
        wilson95:
        - 0.5958
        - 0.9821
        failures:
          no_safe_target: 1
    crater-field:
      normal:
        successes: 9
        n: 10
        rate: 0.9
        wilson95:
        - 0.5958
        - 0.9821
        failures:
          no_safe_target: 1
      protrusion:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          no_safe_target: 4
