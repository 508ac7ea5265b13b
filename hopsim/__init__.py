"""hopsim: a closed-loop simulator of a vision-guided hopping rover (README)."""

# First, before anything imports numpy: the same SIMD kernels on every machine (hopsim/dispatch.py).
from hopsim import dispatch as _dispatch  # noqa: F401
