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
not_worse_tolerance: 0
min_success_rate:
  flat-rocky:
    normal: 0.0
    protrusion: 0.0
  rolling-hills:
    normal: 0.3
    protrusion: 0.15
  valley-plateau:
    normal: 0.3
    protrusion: 0.2
  crater-field:
    normal: 0.2
    protrusion: 0.2
reference:
  date: '2026-12-13'
  run_dir: /tmp/bt/regr
  rates:
    flat-rocky:
      normal:
        successes: 1
        n: 10
        rate: 0.1
        wilson95:
        - 0.0179
        - 0.4042
        failures:
          crashed: 9
      protrusion:
        successes: 1
        n: 10
        rate: 0.1
        wilson95:
        - 0.0179
        - 0.4042
        failures:
          crashed: 9
    rolling-hills:
      normal:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          tipped: 1
          no_safe_target: 1
          max_hops: 2
      protrusion:
        successes: 4
        n: 10
        rate: 0.4
        wilson95:
        - 0.1682
        - 0.6873
        failures:
          collision: 1
          tipped: 1
          no_safe_target: 3
          max_hops: 1
    valley-plateau:
      normal:
        successes: 6
        n: 10
        rate: 0.6
        wilson95:
        - 0.3127
        - 0.8318
        failures:
          collision: 1
          max_hops: 3
      protrusion:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          max_hops: 4
          physics_error: 1
    crater-field:
      normal:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          collision: 1
          no_safe_target: 1
          max_hops: 3
      protrusion:
        successes: 5
        n: 10
        rate: 0.5
        wilson95:
        - 0.2366
        - 0.7634
        failures:
          collision: 1
          unsafe_landing: 1
          tipped: 1
          max_hops: 2
