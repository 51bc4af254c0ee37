"""The multibody ZMP from Pinocchio's centroidal dynamics (rate of angular momentum included).

With the total mass m, CoM c, the rate of linear momentum ṗ and of angular momentum about
the CoM L̇ (``pinocchio.computeCentroidalMomentumTimeVariation``), the ground reaction is
f = ṗ - m g and its moment about a ground point p is (c - p) x f + L̇. The ZMP is the
point of the ground plane z = 0 where that moment has no horizontal part:

    zmp_x = c_x - (c_z f_x + L̇_y) / f_z,    zmp_y = c_y - (c_z f_y - L̇_x) / f_z

For a robot at rest it is the CoM's ground projection. Not the cart-table approximation.
"""

from __future__ import annotations

import numpy as np

from ..errors import PlanningError
from ..motion import Motion, yaw_frame
from ..robot import GRAVITY, Robot


def zmp_from_rates(com: np.ndarray, dh: np.ndarray, mass: float) -> np.ndarray:
    """(N, 2) ZMP on z = 0 from CoM (N, 3) and centroidal momentum rate (N, 6)."""
    f = dh[:, :3] + mass * np.array([0.0, 0.0, GRAVITY])
    dL = dh[:, 3:]
    if np.any(f[:, 2] <= 0):
        i = int(np.argmax(f[:, 2] <= 0))
        raise PlanningError(f"sample {i}: the vertical ground force is {f[i, 2]:.3f} N <= 0 (the robot would "
                            "leave the ground); no ZMP exists")
    zx = com[:, 0] - (com[:, 2] * f[:, 0] + dL[:, 1]) / f[:, 2]
    zy = com[:, 1] - (com[:, 2] * f[:, 1] - dL[:, 0]) / f[:, 2]
    return np.stack([zx, zy], axis=-1)


def com_and_zmp(robot: Robot, motion: Motion):
    """CoM (N, 3) and ZMP (N, 2) of an upright-torso ``Motion`` (world frame), computed in each
    sample's yaw frame (``motion.yaw_frame``: the torso's yaw rate included) and turned back."""
    f = yaw_frame(motion)
    m = f.local
    com, dh = robot.centroidal_rate(m.q, m.dq, m.ddq, m.base, m.dbase, f.spatial, f.omega, f.domega)
    return f.to_world(com), f.to_world(zmp_from_rates(com, dh, robot.mass))


def finite_differences(t: np.ndarray, x: np.ndarray):
    """First and second time derivatives of uniformly sampled x (N, ...), second order."""
    dt = float(t[1] - t[0])
    dx = np.gradient(x, dt, axis=0, edge_order=2)
    ddx = np.gradient(dx, dt, axis=0, edge_order=2)
    return dx, ddx
