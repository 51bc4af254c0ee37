"""Second-order jets: a value with its first two time derivatives, through the IK's formulas.

A ``Jet`` (x, x', x'') carries the derivatives of a quantity along time through arithmetic and
the few functions of ``robonova.kinematics.backend`` (sin, cos, atan2, sqrt): the chain rule
applied exactly (forward-mode differentiation to second order). ``JET`` is that backend: the
analytic IK evaluated on the jets of a sole target gives the joints' exact rates and
accelerations (``robonova.kinematics.ik.leg_ik_motion``), from the very formulas that give the
angles.
"""

from __future__ import annotations

import numpy as np

from .backend import Backend


class Jet:
    """x (value), d (first time derivative), dd (second): numpy arrays of one shape, or floats."""

    __slots__ = ("x", "d", "dd")
    __array_priority__ = 100  # ndarray (op) Jet defers to Jet's reflected operator

    def __init__(self, x, d, dd):
        self.x, self.d, self.dd = x, d, dd

    def __add__(self, o):
        if isinstance(o, Jet):
            return Jet(self.x + o.x, self.d + o.d, self.dd + o.dd)
        return Jet(self.x + o, self.d, self.dd)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.x, -self.d, -self.dd)

    def __sub__(self, o):
        if isinstance(o, Jet):
            return Jet(self.x - o.x, self.d - o.d, self.dd - o.dd)
        return Jet(self.x - o, self.d, self.dd)

    def __rsub__(self, o):
        return Jet(o - self.x, -self.d, -self.dd)

    def __mul__(self, o):
        if isinstance(o, Jet):
            return Jet(self.x * o.x, self.d * o.x + self.x * o.d, self.dd * o.x + 2 * self.d * o.d + self.x * o.dd)
        return Jet(self.x * o, self.d * o, self.dd * o)

    __rmul__ = __mul__

    def _inverse(self):
        inv = 1.0 / self.x
        return Jet(inv, -self.d * inv**2, (2 * self.d**2 * inv - self.dd) * inv**2)

    def __truediv__(self, o):
        if isinstance(o, Jet):
            return self * o._inverse()
        return Jet(self.x / o, self.d / o, self.dd / o)

    def __rtruediv__(self, o):
        return o * self._inverse()

    def __pow__(self, k):
        if k == 2:
            return self * self
        if k == 3:
            return self * self * self
        raise ValueError("a Jet takes the powers 2 and 3 only")


def _chain(u: Jet, f, df, ddf) -> Jet:
    """f(u) with f' = df(u), f'' = ddf(u): (f, f' u', f'' u'^2 + f' u'')."""
    return Jet(f, df * u.d, ddf * u.d**2 + df * u.dd)


def sin(u: Jet) -> Jet:
    s, c = np.sin(u.x), np.cos(u.x)
    return _chain(u, s, c, -s)


def cos(u: Jet) -> Jet:
    s, c = np.sin(u.x), np.cos(u.x)
    return _chain(u, c, -s, -c)


def sqrt(u: Jet) -> Jet:
    r = np.sqrt(u.x)
    return _chain(u, r, 0.5 / r, -0.25 / (r * u.x))


def atan2(y: Jet, x: Jet) -> Jet:
    """θ = atan2(y, x): θ' = (x y' - y x') / r², θ'' = ((x y'' - y x'') r² - (x y' - y x') (r²)') / r⁴."""
    r2 = x.x**2 + y.x**2
    n = x.x * y.d - y.x * x.d
    dn = x.x * y.dd - y.x * x.dd
    dr2 = 2 * (x.x * x.d + y.x * y.d)
    return Jet(np.arctan2(y.x, x.x), n / r2, (dn * r2 - n * dr2) / r2**2)


def _unsupported(*_):
    raise NotImplementedError("the jet backend carries the IK's scalar formulas only")


JET = Backend(name="jet", sin=sin, cos=cos, atan2=atan2, sqrt=sqrt, zeros_like=_unsupported, ones_like=_unsupported,
              matrix=_unsupported, matmul=_unsupported, where=_unsupported, clip=_unsupported, stack=_unsupported,
              root=sqrt)
