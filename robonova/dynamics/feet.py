"""How far apart the two soles are: the feet must never cross or collide (docs/gait.md, "Footsteps: walking in every direction").

The soles are the URDF's sole plates (``Robot.sole_rectangle``), flat and parallel (the legs have
no hip yaw: both soles have the torso's yaw), placed at the table's sole columns and measured in
the frame of their common yaw. ``clearance`` is the signed horizontal gap
between the two rectangles: positive when they are apart (the Euclidean distance between them),
negative when they overlap (minus the depth of the overlap along the axis of least overlap),
and never positive when the left sole is not to the left of the right one (crossed feet).
"""

from __future__ import annotations

import numpy as np

from ..motion import turned


def clearance(l_sole: np.ndarray, r_sole: np.ndarray, l_rect: np.ndarray, r_rect: np.ndarray, yaw=None) -> np.ndarray:
    """(N,) signed gap (m) between the left and right sole rectangles at positions (N, >= 2).

    ``l_rect``/``r_rect``: (K, 2) corners of each sole in its own frame (x forward, y left);
    ``yaw``: the soles' (N,) rad (None: 0)."""
    lo_l, hi_l = np.min(l_rect, axis=0), np.max(l_rect, axis=0)
    lo_r, hi_r = np.min(r_rect, axis=0), np.max(r_rect, axis=0)
    lp, rp = np.asarray(l_sole, dtype=float)[:, :2], np.asarray(r_sole, dtype=float)[:, :2]
    if yaw is not None:  # both in the frame of their yaw: the left sole's offset from the right's
        lp, rp = turned(lp - rp, -np.asarray(yaw, dtype=float)), np.zeros_like(rp)
    # gap along y with the left sole expected on the left: its lowest edge above the right's highest
    gy = (lp[:, 1] + lo_l[1]) - (rp[:, 1] + hi_r[1])
    # gap along x, either order
    gx = np.maximum((lp[:, 0] + lo_l[0]) - (rp[:, 0] + hi_r[0]), (rp[:, 0] + lo_r[0]) - (lp[:, 0] + hi_l[0]))
    crossed = lp[:, 1] < rp[:, 1]
    apart = np.where((gx > 0) & (gy > 0), np.hypot(gx, gy), np.maximum(gx, gy))
    return np.where(crossed, np.minimum(gy, 0.0), apart)
