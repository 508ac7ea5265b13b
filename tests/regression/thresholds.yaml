# Success-rate regression thresholds (tests/regression/test_success_rates.py).
# The batch below is fixed; min_success_rate is written by benchmarks/set_thresholds.py as the
# lower bound of the 95 % Wilson interval of a reference run, floored to a multiple of 0.05.
# null = not measured yet (the suite then skips with a pointer to set_thresholds.py).
batch:
  scenarios: [flat-rocky, rolling-hills, valley-plateau, crater-field]
  planners: [normal, protrusion]
  seeds: "0-9"
  perception: oracle
  overrides: []
  timeout_s: 900
rugged: [rolling-hills, valley-plateau, crater-field]  # normal must not be worse than protrusion here
not_worse_tolerance: 0  # missions protrusion may win by before "normal is worse" fails
min_success_rate: null
reference: null  # measured rates of the run the thresholds came from (for the record)
