"""Ballistic range equation with a height difference, its inverse and analytic derivatives.

Derivation (launch speed v at elevation Θ from a point h above the landing point, gravity g):
    x(t) = v cosΘ t,   z(t) = v sinΘ t - g t²/2,   land when z = -h:
    t* = (v sinΘ + sqrt(v² sin²Θ + 2 g h)) / g
    d  = v cosΘ t* = v²/(2g) · sin2Θ · (1 + sqrt(1 + 2 g h / (v² sin²Θ)))
The paper's printed Eq. (1) has sin²(2Θ) under the root; projectile motion gives sin²Θ (the two
agree only at h = 0). We implement the physics; tests check it against the simulator's flights.
Sign convention: h = z_launch - z_landing (positive when landing below the launch point).
"""

from __future__ import annotations

import numpy as np


def hop_distance(v: np.ndarray | float, theta: float, g: float, h: np.ndarray | float,
                 branch: np.ndarray | float = 1.0) -> np.ndarray:
    """Horizontal distance d (m) reached at speed v (m/s), elevation theta (rad); NaN if unreachable.

    ``branch`` = +1 (default) lands on the descending part of the parabola; -1 on the ascending
    part, which only a target more than d·tanΘ/2 above the launch point can intercept.
    """
    v = np.asarray(v, dtype=float)
    s = np.sin(theta)
    disc = v**2 * s**2 + 2 * g * np.asarray(h, float)
    # A landing exactly at the apex has disc = 0, which rounding can push a hair below zero.
    disc = np.where((disc < 0) & (disc > -1e-12 * (v**2 * s**2 + 1.0)), 0.0, disc)
    with np.errstate(invalid="ignore"):
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    return v * np.cos(theta) * (v * s + np.asarray(branch, float) * root) / g


def launch_speed(d: np.ndarray | float, theta: float, g: float, h: np.ndarray | float) -> np.ndarray:
    """Speed (m/s) that lands d metres away and h metres below; NaN where no speed reaches it.

    From z = -h at x = d:  -h = d tanΘ - g d² / (2 v² cos²Θ)  =>  v² = g d² / (2 cos²Θ (d tanΘ + h)).
    """
    d = np.asarray(d, dtype=float)
    denom = 2 * np.cos(theta) ** 2 * (d * np.tan(theta) + np.asarray(h, float))
    with np.errstate(invalid="ignore", divide="ignore"):
        v2 = np.where(denom > 0, g * d**2 / np.where(denom > 0, denom, 1.0), np.nan)
    return np.sqrt(v2)


def hop_distance_derivatives(
    v: np.ndarray | float, theta: float, g: float, h: np.ndarray | float, branch: np.ndarray | float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Analytic (∂d/∂Θ, ∂d/∂v) of :func:`hop_distance` (same ``branch``).

    With R = σ·sqrt(v² sin²Θ + 2gh), σ = branch:  d = v cosΘ (v sinΘ + R) / g
      ∂d/∂v = [cosΘ (v sinΘ + R) + v cosΘ (sinΘ + v sin²Θ / R)] / g
      ∂d/∂Θ = [-v sinΘ (v sinΘ + R) + v cosΘ (v cosΘ + v² sinΘ cosΘ / R)] / g
    (∂R/∂v = v sin²Θ / R and ∂R/∂Θ = v² sinΘ cosΘ / R hold for either sign of R.)
    """
    v = np.asarray(v, dtype=float)
    s, c = np.sin(theta), np.cos(theta)
    with np.errstate(invalid="ignore", divide="ignore"):  # unreachable (disc < 0): NaN, as hop_distance
        R = np.asarray(branch, float) * np.sqrt(v**2 * s**2 + 2 * g * np.asarray(h, float))
        dd_dv = (c * (v * s + R) + v * c * (s + v * s**2 / R)) / g
        dd_dtheta = (-v * s * (v * s + R) + v * c * (v * c + v**2 * s * c / R)) / g
    return dd_dtheta, dd_dv


def landing_branch(d: np.ndarray | float, v: np.ndarray | float, theta: float, g: float) -> np.ndarray:
    """+1 where a flight at speed v lands d metres away after its apex, -1 before it."""
    apex = np.asarray(v, float) ** 2 * np.sin(theta) * np.cos(theta) / g
    return np.where(apex <= np.asarray(d, float), 1.0, -1.0)


def flight_time(v: np.ndarray | float, theta: float, g: float, h: np.ndarray | float) -> np.ndarray:
    """Time of flight (s) to land h metres below the launch point."""
    v = np.asarray(v, dtype=float)
    s = np.sin(theta)
    return (v * s + np.sqrt(v**2 * s**2 + 2 * g * np.asarray(h, float))) / g
