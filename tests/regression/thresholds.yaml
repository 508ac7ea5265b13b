# Success regression (tests/regression/test_success_rates.py; rules in hopsim/batch/regression.py).
# The batch below is fixed; reference.outcomes (each seed's status) is recorded by
# benchmarks/set_thresholds.py from one run of the code version it names. A cell fails when it loses
# max_cell_loss successes against the reference, the batch when it loses max_total_loss; for the
# scenarios in difference_checked, normal - protrusion successes must not fall max_difference_drop
# below the reference's. "Normal not worse than protrusion" on the rugged scenarios is a paired test:
# it fails when the exact one-sided McNemar p-value of protrusion being better is below not_worse_alpha.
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
max_cell_loss: 2
max_total_loss: 3
max_difference_drop: 2
difference_checked: []
rugged:
- rolling-hills
- valley-plateau
- crater-field
not_worse_alpha: 0.05
reference: null
