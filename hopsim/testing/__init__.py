"""Test doubles and test machinery, importable from a checkout but not installed with the wheel.

``fakes`` (missions without physics, for the batch machinery), ``worlds`` (small MuJoCo worlds with
known geometry), ``vision_scenes`` (rendered flights over synthetic terrain with true poses),
``clouds`` (synthetic point clouds for the planners) and ``regression`` (the success-regression rules
and batch definitions). They are a package rather than files under tests/ because the batch's worker
processes, Ray tasks and the benchmarks import them by name; ``pyproject.toml`` leaves ``hopsim.testing``
out of the wheel, and the code version does not hash it (nothing here decides a mission's outcome).
"""
