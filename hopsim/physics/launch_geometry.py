"""Where the body-fixed launch axis points for each heading of a rover resting on tilted ground.

The paper folds the tilt of launching from uneven ground into Δθ. A rover with an IMU can do better:
at rest it senses which way is up in its body frame. Turning on the spot with the wheel keeps the
body on its three supports, i.e. on the ground plane, so the body's up axis ``n`` (in the world)
stays put while the heading changes. For a body heading φ (the azimuth of body x's horizontal
projection), body x is the unit vector of azimuth φ in the plane normal to ``n``, and the launch direction is
d(φ) = cosΘ·x(φ) + sinΘ·n. Its horizontal azimuth β(φ) and elevation θ(φ) are tabulated over φ; the
table is inverted to give, for a wanted azimuth β, the heading to turn to and the elevation the
launch will then have. On level ground β = φ and θ = Θ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.numerics import matmul, norm

MONOTONE_MARGIN_DEG = 5.0
N_HEADINGS = 1440  # 0.25° steps: the interpolation error is far below the turn tolerance


@dataclass(frozen=True)
class LaunchAttitude:
    """Launch azimuth/elevation as a function of the body heading for one resting attitude."""

    up_world: np.ndarray  # (3,) the body's up axis in the world (sensed)
    theta_body_rad: float  # Θ, the launch axis' elevation in the body frame
    azimuth_rad: np.ndarray  # (K,) unwrapped, increasing launch azimuth for each tabulated heading
    elevation_rad: np.ndarray  # (K,)
    heading_rad: np.ndarray  # (K,) body heading φ
    # (K,) ∂(launch azimuth)/∂δ for a rotation δ of the launch direction about the body's up axis (the
    # launcher's azimuth error, hopsim.sim.launch): 1 on level ground (see azimuth_error_gain)
    azimuth_gain: np.ndarray

    @staticmethod
    def level(theta_body_rad: float) -> LaunchAttitude:
        return LaunchAttitude.from_up(np.array([0.0, 0.0, 1.0]), theta_body_rad)

    @staticmethod
    def from_up(up_world: np.ndarray, theta_body_rad: float) -> LaunchAttitude:
        n = np.asarray(up_world, float) / norm(up_world)
        # the azimuth turns monotonically with the heading only while the tilt stays below 90° - Θ
        max_tilt = np.pi / 2 - theta_body_rad - np.deg2rad(MONOTONE_MARGIN_DEG)
        if n[2] < np.cos(max_tilt):
            raise ValueError(f"body up axis {n.round(3).tolist()} is more than {np.degrees(max_tilt):.0f}° from "
                             "vertical: the launch cannot be aimed by turning")
        phi = np.linspace(-np.pi, np.pi, N_HEADINGS, endpoint=False)
        # heading = azimuth of body x's horizontal projection (readouts.heading_rad, the gyro yaw,
        # turn_to): x = (cos φ, sin φ, z) with z making it lie in the plane normal to n
        x = np.stack([np.cos(phi), np.sin(phi), -(np.cos(phi) * n[0] + np.sin(phi) * n[1]) / n[2]], axis=1)
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        d = np.cos(theta_body_rad) * x + np.sin(theta_body_rad) * n
        az = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        el = np.arcsin(np.clip(d[:, 2], -1.0, 1.0))
        # monotone in φ while the tilt stays below 90° - Θ (checked: the inverse needs it)
        if np.any(np.diff(az) <= 0):
            raise ValueError("launch azimuth is not monotone in the heading at this tilt")
        # rotating d about n by δ moves it by δ·cosΘ·(n × x); the azimuth atan2(d_y, d_x) then moves by
        # cosΘ·(d_x y_y − d_y y_x) / (d_x² + d_y²) per unit δ, y = n × x (exact to first order in δ)
        y = np.cross(n, x)
        gain = np.cos(theta_body_rad) * (d[:, 0] * y[:, 1] - d[:, 1] * y[:, 0]) / (d[:, 0] ** 2 + d[:, 1] ** 2)
        return LaunchAttitude(n, float(theta_body_rad), az, el, phi, gain)

    @property
    def tilt_rad(self) -> float:
        return float(np.arccos(np.clip(self.up_world[2], -1.0, 1.0)))

    def _at_azimuth(self, table: np.ndarray, beta_rad: np.ndarray | float) -> np.ndarray:
        """A per-heading ``table`` interpolated at launch azimuth β (periodic in β)."""
        a0 = self.azimuth_rad[0]
        b = a0 + np.mod(np.asarray(beta_rad, float) - a0, 2 * np.pi)
        return np.interp(b, np.r_[self.azimuth_rad, a0 + 2 * np.pi], np.r_[table, table[0]])

    def elevation_for_azimuth(self, beta_rad: np.ndarray | float) -> np.ndarray:
        """Launch elevation (rad) when the rover turns so that it launches toward azimuth β."""
        return self._at_azimuth(self.elevation_rad, beta_rad)

    def azimuth_error_gain(self, beta_rad: np.ndarray | float) -> np.ndarray:
        """World launch-azimuth error per unit body-frame azimuth error when launching toward azimuth β:
        cosΘ/cosθ to first order in the tilt (θ the world elevation), exactly 1 on level ground."""
        return self._at_azimuth(self.azimuth_gain, beta_rad)

    def heading_for_azimuth(self, beta_rad: float) -> float:
        """Body heading (rad, ccw from +x) that launches toward azimuth β."""
        a0 = self.azimuth_rad[0]
        b = a0 + np.mod(float(beta_rad) - a0, 2 * np.pi)
        phi = np.interp(b, np.r_[self.azimuth_rad, a0 + 2 * np.pi],
                        np.r_[self.heading_rad, self.heading_rad[0] + 2 * np.pi])
        return float((phi + np.pi) % (2 * np.pi) - np.pi)


def launch_direction(world_from_body: np.ndarray, theta_body_rad: float) -> np.ndarray:
    """World direction of the body-fixed launch axis (body x-z plane at elevation Θ)."""
    return matmul(world_from_body, np.array([np.cos(theta_body_rad), 0.0, np.sin(theta_body_rad)]))


def azimuth_elevation(direction: np.ndarray) -> tuple[float, float]:
    d = np.asarray(direction, float)
    return float(np.arctan2(d[1], d[0])), float(np.arctan2(d[2], np.hypot(d[0], d[1])))
