# Success regression (tests/regression/test_success_rates.py; rules in hopsim/testing/regression.py).
# The batch below is fixed; reference.outcomes (each seed's status) is recorded by
# benchmarks/set_thresholds.py from one run of the code version it names. The rules test rates, not
# seeds (exact one-sided Fisher tests): a cell fails when its successes are significantly below its
# reference's (p < cell_alpha), the batch when its pooled successes are (p < batch_alpha); for the
# scenarios in difference_checked, normal - protrusion successes must not fall significantly below the
# reference's (p < difference_alpha). "Normal not worse than protrusion" on the rugged scenarios is a
# paired test: it fails when the exact one-sided McNemar p-value of protrusion being better is below
# not_worse_alpha.
batch:
  scenarios:
  - flat-rocky
  - rolling-hills
  - valley-plateau
  - crater-field
  - terraced-hill
  - mars-hirise
  - apollo15
  planners:
  - normal
  - protrusion
  seeds: 0-9
  perception: oracle
  overrides: []
  timeout_s: 900
cell_alpha: 0.005
batch_alpha: 0.01
difference_alpha: 0.05
difference_checked:
- terraced-hill
rugged:
- rolling-hills
- valley-plateau
- crater-field
not_worse_alpha: 0.05
reference:
  date: '2026-12-22'
  code_versions:
  - 4bfec4ff9b33315f
  run_dirs:
  - /tmp/ref/oracle/code-4bfec4ff9b33315f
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
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: reached_goal
        6: collision
        7: reached_goal
        8: collision
        9: reached_goal
      protrusion:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: reached_goal
        6: collision
        7: reached_goal
        8: collision
        9: reached_goal
    rolling-hills:
      normal:
        0: reached_goal
        1: reached_goal
        2: tipped
        3: reached_goal
        4: collision
        5: tipped
        6: reached_goal
        7: reached_goal
        8: reached_goal
        9: reached_goal
      protrusion:
        0: reached_goal
        1: tipped
        2: tipped
        3: unsafe_landing
        4: reached_goal
        5: tipped
        6: no_safe_target
        7: unsafe_landing
        8: no_safe_target
        9: reached_goal
    valley-plateau:
      normal:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: reached_goal
        6: reached_goal
        7: reached_goal
        8: reached_goal
        9: reached_goal
      protrusion:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: unsafe_landing
        6: reached_goal
        7: reached_goal
        8: reached_goal
        9: reached_goal
    crater-field:
      normal:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: reached_goal
        6: reached_goal
        7: reached_goal
        8: reached_goal
        9: reached_goal
      protrusion:
        0: reached_goal
        1: max_hops
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: reached_goal
        6: reached_goal
        7: reached_goal
        8: reached_goal
        9: reached_goal
    terraced-hill:
      normal:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: reached_goal
        4: reached_goal
        5: reached_goal
        6: max_hops
        7: reached_goal
        8: reached_goal
        9: reached_goal
      protrusion:
        0: no_safe_target
        1: max_hops
        2: max_hops
        3: max_hops
        4: no_safe_target
        5: no_safe_target
        6: max_hops
        7: unsafe_landing
        8: no_safe_target
        9: no_safe_target
    mars-hirise:
      normal:
        0: reached_goal
        1: reached_goal
        2: reached_goal
        3: tipped
        4: collision
        5: reached_goal
        6: reached_goal
        7: tipped
        8: tipped
        9: tipped
      protrusion:
        0: tipped
        1: tipped
        2: unsafe_landing
        3: reached_goal
        4: unsafe_landing
        5: tipped
        6: tipped
        7: unsafe_landing
        8: collision
        9: tipped
    apollo15:
      normal:
        0: tipped
        1: reached_goal
        2: unsafe_landing
        3: no_safe_target
        4: out_of_bounds
        5: reached_goal
        6: collision
        7: reached_goal
        8: out_of_bounds
        9: tipped
      protrusion:
        0: reached_goal
        1: tipped
        2: unsafe_landing
        3: no_safe_target
        4: reached_goal
        5: reached_goal
        6: reached_goal
        7: collision
        8: reached_goal
        9: reached_goal
