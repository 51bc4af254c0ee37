"""Support polygons and the ZMP's margin to them, vectorised over samples.

The support polygon of a sample is the support sole's rectangle (single support) or the
convex hull of both rectangles (double support), the rectangles being the URDF's sole
plates placed at the table's sole positions (soles flat on the ground). The margin is the
signed distance from the ZMP to the polygon's boundary: positive inside, negative outside.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput


def convex_hull(points) -> np.ndarray:
    """Vertices (K, 2) of the convex hull of a few 2-D points, counter-clockwise, no
    collinear points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, dtype=float), 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    upper: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def corners(sole_xy, rect, yaw=None) -> np.ndarray:
    """(N, K, 2) world corners of a sole rectangle ``rect`` (K, 2; its own frame) placed at
    ``sole_xy`` (N, 2) and turned by ``yaw`` ((N,) rad; None: 0)."""
    sole_xy = np.asarray(sole_xy, dtype=float)
    if yaw is None:
        return sole_xy[:, None, :] + rect[None]
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x, y = rect[None, :, 0], rect[None, :, 1]
    return sole_xy[:, None, :] + np.stack([c * x - s * y, s * x + c * y], axis=-1)


def support_points(phase, l_sole_xy, r_sole_xy, l_rect, r_rect, yaw=None) -> np.ndarray:
    """(N, 8, 2) points whose convex hull is each sample's support polygon (the soles turned by
    the torso's ``yaw``, (N,) rad, the soles' too: the legs have no hip yaw)."""
    phase = np.asarray(phase)
    left = corners(l_sole_xy, l_rect, yaw)
    right = corners(r_sole_xy, r_rect, yaw)
    unknown = ~np.isin(phase, ("double", "left", "right"))
    if np.any(unknown):
        raise InvalidInput(f"unknown phase {phase[np.argmax(unknown)]!r}: expected double, left or right")
    a = np.where((phase == "right")[:, None, None], right, left)
    b = np.where((phase == "left")[:, None, None], left, right)
    return np.concatenate([a, b], axis=1)


def hull_margin(points: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance (N,) from p (N, 2) to the convex hull of points (N, K, 2).

    A pair (i, j) is a hull edge when every point lies on its left (points in any order,
    duplicates allowed). Inside: the smallest distance to a hull edge's line; outside: minus
    the distance to the nearest hull edge segment.
    """
    P = points
    N, K, _ = P.shape
    i, j = np.triu_indices(K, 1)
    i, j = np.concatenate([i, j]), np.concatenate([j, i])  # both orientations
    a, b = P[:, i], P[:, j]  # (N, E, 2)
    e = b - a
    length = np.linalg.norm(e, axis=-1)
    valid = length > 1e-12
    n = np.stack([-e[..., 1], e[..., 0]], axis=-1) / np.where(valid, length, 1.0)[..., None]  # left normal
    side = np.einsum("nek,nmk->nem", n, P) - np.einsum("nek,nek->ne", n, a)[..., None]  # (N, E, K)
    edge = valid & np.all(side >= -1e-12 * np.maximum(1.0, np.abs(P).max()), axis=-1)
    d_line = np.einsum("nek,nk->ne", n, p) - np.einsum("nek,nek->ne", n, a)
    inside = np.all(np.where(edge, d_line >= 0, True), axis=-1)
    d_in = np.min(np.where(edge, d_line, np.inf), axis=-1)
    # distance to each hull edge segment
    u = np.clip(np.einsum("nek,nek->ne", p[:, None, :] - a, e) / np.where(valid, length**2, 1.0), 0, 1)
    closest = a + u[..., None] * e
    d_seg = np.linalg.norm(p[:, None, :] - closest, axis=-1)
    d_out = np.min(np.where(edge, d_seg, np.inf), axis=-1)
    return np.where(inside, d_in, -d_out)


def polygon_margin(vertices: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance (N,) from p (N, 2) to convex polygons (N, K, 2), vertices counter-clockwise.

    A polygon with fewer vertices repeats its last one (zero-length edges are ignored).
    """
    a, b = vertices, np.roll(vertices, -1, axis=1)
    e = b - a
    length = np.linalg.norm(e, axis=-1)
    valid = length > 1e-12
    n = np.stack([-e[..., 1], e[..., 0]], axis=-1) / np.where(valid, length, 1.0)[..., None]
    d_line = np.einsum("nek,nek->ne", n, p[:, None, :] - a)
    inside = np.all(np.where(valid, d_line >= 0, True), axis=-1)
    d_in = np.min(np.where(valid, d_line, np.inf), axis=-1)
    u = np.clip(np.einsum("nek,nek->ne", p[:, None, :] - a, e) / np.where(valid, length**2, 1.0), 0, 1)
    d_seg = np.linalg.norm(p[:, None, :] - (a + u[..., None] * e), axis=-1)
    d_out = np.min(np.where(valid, d_seg, np.inf), axis=-1)
    return np.where(inside, d_in, -d_out)


def zmp_margin(zmp_xy, phase, l_sole_xy, r_sole_xy, l_rect, r_rect, yaw=None) -> np.ndarray:
    """(N,) signed distance (m) of the ZMP to the support polygon of each sample.

    A walk's support polygon stays the same over each phase (the swing foot is not part of
    it): each run of equal polygons is hulled once, then every sample is measured against
    its own polygon. ``yaw``: the soles' (N,) rad (None: 0).
    """
    points = support_points(phase, l_sole_xy, r_sole_xy, l_rect, r_rect, yaw)
    zmp_xy = np.asarray(zmp_xy, dtype=float)
    flat = points.reshape(len(points), -1)
    new_run = np.r_[True, np.any(flat[1:] != flat[:-1], axis=1)]
    starts = np.flatnonzero(new_run)
    if len(starts) > max(64, len(points) // 4):  # polygons change all the time
        return hull_margin(points, zmp_xy)
    hulls = []
    for u in points[starts]:
        v = convex_hull(u)
        hulls.append(np.vstack([v, np.repeat(v[-1:], 8 - len(v), axis=0)]))
    return polygon_margin(np.array(hulls)[np.cumsum(new_run) - 1], zmp_xy)


def distinct_polygons(phase, l_sole_xy, r_sole_xy, l_rect, r_rect, yaw=None):
    """The distinct support polygons of a walk and which one each sample stands on.

    Returns (hulls, phases, index): hull vertices (counter-clockwise) of each distinct
    polygon, the phase it belongs to ("double", "left", "right"), and per sample the index
    of its polygon. ``yaw``: the soles' (N,) rad (None: 0).
    """
    points = support_points(phase, l_sole_xy, r_sole_xy, l_rect, r_rect, yaw)
    keys, hulls, phases = {}, [], []
    index = np.empty(len(points), dtype=int)
    for i, pts in enumerate(points):
        P = pts if phase[i] == "double" else pts[:4]
        key = (phase[i] == "double",) + tuple(np.round(P.ravel(), 6))
        if key not in keys:
            keys[key] = len(hulls)
            hulls.append(convex_hull(P))
            phases.append(str(phase[i]))
        index[i] = keys[key]
    return hulls, phases, index
