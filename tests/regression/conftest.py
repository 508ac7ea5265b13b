"""The regression suite runs with the rest of the tests (it is part of CI: 140 oracle missions, ~30 min on 2 cores).

For a fast local loop deselect it: ``pytest -m "not regression"`` (or ``make test-fast``).
"""
