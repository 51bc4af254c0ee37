"""The one numpy-or-CasADi switch: the few operations the kinematics and the walk need.

The K-K chains (``robonova.kinematics.fk``), the analytic IK (``robonova.kinematics.ik``)
and the walk's splines (``robonova.planners.spline``, ``.walk``) are written once against
this interface. ``NUMPY`` evaluates them on arrays of any leading shape; ``casadi()`` builds
differentiable CasADi expressions from the very same code (imported lazily: plain planning
never loads CasADi).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import optional


@dataclass(frozen=True)
class Backend:
    name: str
    sin: Callable
    cos: Callable
    atan2: Callable
    sqrt: Callable
    zeros_like: Callable
    ones_like: Callable
    matrix: Callable  # rows of scalars/arrays -> (..., n, m) matrix
    matmul: Callable
    where: Callable  # where(condition, a, b)
    clip: Callable  # clip(x, lo, hi)
    stack: Callable  # [x, y, z] -> (..., 3) array or a column vector
    root: Callable = np.sqrt  # the IK's sqrt(1 - c²): numpy refuses |c| > 1 before; CasADi guards it


def _np_matrix(rows):
    arrays = np.broadcast_arrays(*[np.asarray(x, dtype=float) for row in rows for x in row])
    shape = arrays[0].shape
    m = np.stack(arrays, axis=-1)
    return m.reshape(shape + (len(rows), len(rows[0])))


NUMPY = Backend(
    name="numpy",
    sin=np.sin,
    cos=np.cos,
    atan2=np.arctan2,
    sqrt=np.sqrt,
    zeros_like=lambda x: np.zeros_like(np.asarray(x, dtype=float)),
    ones_like=lambda x: np.ones_like(np.asarray(x, dtype=float)),
    matrix=_np_matrix,
    matmul=np.matmul,
    where=np.where,
    clip=np.clip,
    stack=lambda items: np.stack(np.broadcast_arrays(*items), axis=-1),
)


@lru_cache(maxsize=1)
def casadi() -> Backend:
    """The same operations on CasADi SX/MX scalars."""
    ca = optional.load("casadi")

    def where(c, a, b):
        if isinstance(c, (bool, np.bool_)):  # known when the graph is built
            return a if c else b
        return ca.if_else(c, a, b)

    return Backend(
        name="casadi",
        sin=ca.sin,
        cos=ca.cos,
        atan2=ca.atan2,
        sqrt=ca.sqrt,
        zeros_like=lambda x: 0 * x,
        ones_like=lambda x: 0 * x + 1,
        matrix=lambda rows: ca.vertcat(*[ca.horzcat(*row) for row in rows]),
        matmul=ca.mtimes,
        where=where,
        clip=lambda x, lo, hi: ca.fmin(ca.fmax(x, lo), hi),
        stack=lambda items: ca.vertcat(*items),
        # the optimiser's trial points may step past reach: no NaN there (the reach
        # constraint keeps the solution inside, where this is the plain square root)
        root=lambda x: ca.sqrt(ca.fmax(x, 1e-12)),
    )
