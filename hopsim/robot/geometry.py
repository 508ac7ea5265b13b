"""Launch geometry of the hopper: where the foot, the spring axis and the centre of mass go.

No-spin rule: the ground reaction during the push acts at the foot's contact point Q and must pass
through the rover's CoG, so Q, the CoG and the direction of the slide axis d are collinear; the foot's
own mass centre is also put on that line so its motion along the axis adds no angular momentum.
All vectors are in the rover body frame (x forward, y left, z up), origin = nominal CoG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hopsim.numerics import dot


@dataclass(frozen=True)
class FixedGeometry:
    """The parts of hopper.xml that do not depend on the config (read from the spec)."""

    wheel_pos: np.ndarray  # (3,) wheel centre, m
    wheel_radius: float  # m
    pad_radius: float  # m, radius of the foot pad capsule
    shell_size: np.ndarray  # (3,) MuJoCo size of the shell geom (sphere: radius, 0, 0), m
    shell_pos: np.ndarray  # (3,) shell centre, m

    @property
    def ground_z(self) -> float:
        """z of the flat ground under the rover at rest (body frame)."""
        return float(self.wheel_pos[2] - self.wheel_radius)


@dataclass(frozen=True)
class LaunchLayout:
    """Derived placement for one launch direction."""

    direction: np.ndarray  # (3,) unit launch direction d in the body frame
    contact: np.ndarray  # (3,) foot contact point Q
    foot_pos: np.ndarray  # (3,) foot body origin = Q: the slide joint is anchored on the thrust line
    foot_ipos: np.ndarray  # (3,) foot mass centre relative to the foot body (on the line)
    shell_ipos: np.ndarray  # (3,) shell mass centre
    cog: np.ndarray  # (3,) resulting CoG of the whole rover (latched)


def body_direction(theta_rad: float, d_elev_rad: float = 0.0, d_azim_rad: float = 0.0) -> np.ndarray:
    """Unit launch direction in the body frame at elevation theta + d_elev, azimuth d_azim from +x."""
    el = theta_rad + d_elev_rad
    return np.array([np.cos(el) * np.cos(d_azim_rad), np.cos(el) * np.sin(d_azim_rad), np.sin(el)])


def launch_layout(
    fixed: FixedGeometry,
    theta_rad: float,
    masses: tuple[float, float, float],
    d_elev_rad: float = 0.0,
    d_azim_rad: float = 0.0,
    trim_m: float = 0.0,
) -> LaunchLayout:
    """Layout for nominal elevation ``theta_rad`` tilted by (d_elev, d_azim); masses = (shell, wheel, foot).

    The contact point Q is fixed by the nominal angle (the foot does not move); a tilt of the launch
    direction is realised by tilting the slide axis about Q and shifting the shell's mass centre
    (a few mm) so the CoG stays on the new axis. ``trim_m`` lifts the CoG off the axis (along the
    axis' upward normal) by a fraction of a mm: the thrust then makes a small nose-up torque that
    cancels the nose-down impulse of gravity about the foot during the push.
    """
    m_s, m_w, m_f = masses
    d0 = body_direction(theta_rad)
    q = -(-fixed.ground_z / np.sin(theta_rad)) * d0  # Q on the nominal axis through the origin, at ground level
    d = body_direction(theta_rad, d_elev_rad, d_azim_rad)
    el = theta_rad + d_elev_rad
    up = np.array([-np.sin(el) * np.cos(d_azim_rad), -np.sin(el) * np.sin(d_azim_rad), np.cos(el)])
    cog = q + dot(-q, d) * d + trim_m * up  # nearest point of the new axis to the nominal CoG, trimmed
    # The joint anchor (foot origin) sits at Q on the line: MuJoCo applies the slide force along a line
    # through the child's origin, and an anchor off the line makes the spring pitch the shell at release.
    foot_com = q
    shell_ipos = ((m_s + m_w + m_f) * cog - m_w * fixed.wheel_pos - m_f * foot_com) / m_s
    return LaunchLayout(d, q, q.copy(), np.zeros(3), shell_ipos, cog)


def shell_inertia(fixed: FixedGeometry, mass: float) -> np.ndarray:
    """Diagonal inertia (kg m²) of the shell: solid sphere (size = radius) or box (size = half sizes)."""
    if fixed.shell_size[1] == 0.0:
        return np.full(3, 0.4 * mass * fixed.shell_size[0] ** 2)
    a, b, c = 2 * fixed.shell_size
    return mass / 12.0 * np.array([b**2 + c**2, a**2 + c**2, a**2 + b**2])
