"""Where the rover comes to rest after touching down: the bounce model the planner uses.

The paper leaves "a more sophisticated landing error calculation model where the impact speed and
angle are used to predict possible secondary bounces" as future work. hopsim measures it on the
simulator itself (``hopsim.sim.bounce``: Monte Carlo landings of the rover model on rough inclined
planes over impact speed, slope and approach direction) and tabulates, per (impact speed, local
slope), the rest-minus-touchdown displacement along the incoming horizontal direction (mean and
spread) and across it (spread). The spread pools every approach direction relative to the fall
line, since the map gives the slope's magnitude (n_v) but the planner treats its direction as unknown.

With ``planner.ellipse.bounce_aware`` the region the planner keeps clear covers both the touchdown ellipse
and the predicted rest region: along range |μ| + k·√(σ_major² + σ_b,along²), across range
k·√(σ_minor² + σ_b,across²), plus the footprint (a centred kernel, so it also holds the bounce path).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BounceModel:
    """Rest-minus-touchdown statistics on a (speed, slope) grid."""

    speeds_mps: np.ndarray  # (S,) impact speeds
    slopes_deg: np.ndarray  # (L,) local ground slopes
    mean_along_m: np.ndarray  # (S, L) mean displacement along the incoming horizontal direction
    std_along_m: np.ndarray  # (S, L)
    std_across_m: np.ndarray  # (S, L)

    def lookup(self, speed_mps: np.ndarray, slope_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mean along, std along, std across) by bilinear interpolation, clamped to the grid."""
        from scipy.interpolate import RegularGridInterpolator

        pts = np.stack([np.clip(np.asarray(speed_mps, float), self.speeds_mps[0], self.speeds_mps[-1]),
                        np.clip(np.asarray(slope_deg, float), self.slopes_deg[0], self.slopes_deg[-1])], axis=-1)
        out = []
        for table in (self.mean_along_m, self.std_along_m, self.std_across_m):
            f = RegularGridInterpolator((self.speeds_mps, self.slopes_deg), table)
            out.append(f(pts))
        return out[0], out[1], out[2]

    def to_dict(self) -> dict[str, list]:
        return {k: np.asarray(getattr(self, k)).tolist() for k in
                ("speeds_mps", "slopes_deg", "mean_along_m", "std_along_m", "std_across_m")}

    @staticmethod
    def from_dict(raw: dict[str, list]) -> BounceModel:
        return BounceModel(*(np.asarray(raw[k], float) for k in
                             ("speeds_mps", "slopes_deg", "mean_along_m", "std_along_m", "std_across_m")))


def rest_region(model: BounceModel, speed_mps: np.ndarray, slope_deg: np.ndarray, major_m: np.ndarray,
                minor_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(shift along range, 1-σ rest major, 1-σ rest minor): the predicted rest distribution is the
    touchdown one moved by the mean bounce and widened by its spread."""
    mu, sa, sc = model.lookup(speed_mps, slope_deg)
    return mu, np.sqrt(np.asarray(major_m) ** 2 + sa**2), np.sqrt(np.asarray(minor_m) ** 2 + sc**2)
