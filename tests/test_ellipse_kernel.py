"""The ellipse kernels built from shared per-window terms (hopsim/planning/ellipse.py) are bit-identical
to the direct per-kernel computation they replaced: offsets, their order and the mask."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.planning import ellipse


def _direct(a_q: int, b_q: int, o_q: int, axis_step_px: float, n_orient: int) -> tuple[np.ndarray, ...]:
    """The kernel as computed before the shared terms (each kernel on its own window)."""
    a, b = a_q * axis_step_px, b_q * axis_step_px
    w = int(np.ceil(max(a, b))) + 1
    dy, dx = np.mgrid[-w:w + 1, -w:w + 1]
    phi = o_q * np.pi / n_orient
    delta = np.pi / (2 * n_orient)
    t = np.mod(np.arctan2(dy, dx) - phi, np.pi)
    ang = np.minimum(t, np.pi - t)
    ang = np.clip(ang - delta, 0.0, None) if a >= b else np.clip(ang + delta, None, np.pi / 2)
    r2 = dy * dy + dx * dx
    mask = r2 * (np.cos(ang) ** 2 / a**2 + np.sin(ang) ** 2 / b**2) <= 1.0
    mask[w, w] = True
    order = np.argsort(r2[mask], kind="stable")
    return (dy[mask][order].astype(np.int16), dx[mask][order].astype(np.int16), r2[mask][order].astype(np.int32),
            mask)


KEYS = [(int(a), int(b), int(o) % int(n), float(s), int(n)) for a, b, o, s, n in zip(
    *(np.random.default_rng(7).integers(1, 90, 400) for _ in range(2)), np.random.default_rng(8).integers(0, 16, 400),
    np.random.default_rng(9).choice([0.25, 0.37, 0.5, 1.0, 1.3], 400), np.random.default_rng(10).choice([8, 16], 400),
    strict=True)] + [(5, 5, 0, 1.0, 16), (1, 1, 3, 0.5, 16), (40, 2, 15, 1.0, 16), (2, 40, 7, 1.0, 16)]


@pytest.mark.parametrize("chunk", range(4))
def test_shared_terms_give_the_direct_kernels_bits(chunk: int) -> None:
    for key in KEYS[chunk::4]:
        got = ellipse.kernel.__wrapped__(*key)
        for name, want in zip(("dy", "dx", "r2", "mask"), _direct(*key), strict=True):
            have = getattr(got, name)
            assert have.dtype == want.dtype and np.array_equal(have, want), (key, name)
