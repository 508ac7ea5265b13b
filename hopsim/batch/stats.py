"""Small, exact statistics for planner comparison: Wilson score interval and exact McNemar test."""

from __future__ import annotations

import math
from dataclasses import dataclass

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (n = 0 gives the uninformative (0, 1)).

    Chosen over the normal (Wald) interval because it stays inside [0, 1] and keeps its coverage
    at the 10–100 missions per cell a batch has, including 0 % and 100 % success.
    """
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}] (got {successes})")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # clamp round-off so 0/n gives exactly 0 and n/n exactly 1
    return max(0.0, centre - half) if successes else 0.0, min(1.0, centre + half) if successes < n else 1.0


@dataclass(frozen=True)
class McNemarResult:
    """Paired comparison of planners A and B on the same (scenario, seed) missions."""

    n_pairs: int  # seeds both planners ran
    a_only: int  # A reached the goal, B did not
    b_only: int  # B reached the goal, A did not
    p_value: float  # exact two-sided binomial test of a_only vs b_only at p = 0.5 (1.0 without discordance)


def mcnemar_exact(a_only: int, b_only: int, n_pairs: int | None = None) -> McNemarResult:
    """Exact McNemar test: only discordant pairs carry information; under H0 each side is p = 1/2."""
    from scipy.stats import binomtest

    n_disc = a_only + b_only
    p = 1.0 if n_disc == 0 else float(binomtest(a_only, n_disc, 0.5, alternative="two-sided").pvalue)
    return McNemarResult(n_pairs if n_pairs is not None else n_disc, a_only, b_only, min(1.0, p))


def mcnemar_from_outcomes(a: dict[object, bool], b: dict[object, bool]) -> McNemarResult:
    """McNemar over the keys both dicts share (missions present for one planner only are ignored)."""
    common = sorted(set(a) & set(b), key=repr)
    a_only = sum(1 for k in common if a[k] and not b[k])
    b_only = sum(1 for k in common if b[k] and not a[k])
    return mcnemar_exact(a_only, b_only, len(common))


def one_sided_worse_p(a_only: int, b_only: int) -> float:
    """Exact one-sided p-value that A is worse than B on paired missions: P(X <= a_only) for
    X ~ Binomial(a_only + b_only, 1/2) (1.0 without discordant pairs)."""
    from scipy.stats import binomtest

    n_disc = a_only + b_only
    return 1.0 if n_disc == 0 else float(binomtest(a_only, n_disc, 0.5, alternative="less").pvalue)
