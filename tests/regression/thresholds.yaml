# Success-rate regression thresholds (tests/regression/test_success_rates.py).
# The batch below is fixed; min_success_rate is written by benchmarks/set_thresholds.py as the
# lower bound of the 95 % Wilson interval of a reference run, floored to a multiple of 0.05.
# null = not measured yet (the suite then skips with a pointer to set_thresholds.py).
# "Normal not worse than protrusion" on the rugged scenarios is a paired test: it fails when the
# exact one-sided McNemar p-value of protrusion being better is below not_worse_alpha.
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
not_worse_alpha: 0.05
min_success_rate:
  flat-rocky:
    normal: 0.45
    protrusion: 0.35
  rolling-hills:
    normal: 0.3
    protrusion: 0.1
  valley-plateau:
    normal: 0.45
    protrusion: 0.7
  crater-field:
    normal: 0.35
    protrusion: 0.3
reference:
  date: '2026-12-16'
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
          collision: 2
          no_safe_target: 1
    rolling-hills:
      normal:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          unsafe_landing: 1
          tipped: 2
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
        successes: 8
        n: 10
        rate: 0.8
        wilson95:
        - 0.4902
        - 0.9433
        failures:
          collision: 1
          no_safe_target: 1
      protrusion:
        successes: 10
        n: 10
        rate: 1.0
        wilson95:
        - 0.7225
        - 1.0
        failures: {}
    crater-field:
      normal:
        successes: 7
        n: 10
        rate: 0.7
        wilson95:
        - 0.3968
        - 0.8922
        failures:
          collision: 1
          tipped: 1
          no_safe_target: 1
      protrusion:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          collision: 1
          tipped: 1
          no_safe_target: 2
