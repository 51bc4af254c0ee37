"""The clamped cubic spline through a table's samples, without importing SciPy (1 s at start-up).

``ClampedCubic(t, y)`` interpolates samples y (N, ...) at increasing times t (N,) with zero
first derivative at both ends (a walk starts and ends at rest) and continuous first and second
derivatives: the curve ``robonova send`` resamples a table with, and the one its torques are
computed on. The same as ``scipy.interpolate.CubicSpline(t, y, bc_type="clamped")`` (a test
compares them).
"""

from __future__ import annotations

import numpy as np


class ClampedCubic:
    def __init__(self, t, y):
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if t.ndim != 1 or len(t) < 2 or y.shape[0] != len(t) or np.any(np.diff(t) <= 0):
            raise ValueError("ClampedCubic needs increasing times and one sample per time")
        self.t, self.y = t, y
        h = np.diff(t)
        n = len(t)
        flat = y.reshape(n, -1)
        slope = np.diff(flat, axis=0) / h[:, None]
        # the second derivatives M solve a tridiagonal system (clamped ends: y' = 0)
        a = np.zeros(n)  # sub-diagonal
        b = np.zeros(n)  # diagonal
        c = np.zeros(n)  # super-diagonal
        r = np.zeros_like(flat)
        b[0], c[0], r[0] = h[0] / 3, h[0] / 6, slope[0]
        b[-1], a[-1], r[-1] = h[-1] / 3, h[-1] / 6, -slope[-1]
        a[1:-1], b[1:-1], c[1:-1] = h[:-1] / 6, (h[:-1] + h[1:]) / 3, h[1:] / 6
        r[1:-1] = slope[1:] - slope[:-1]
        # Thomas algorithm (diagonally dominant: stable without pivoting); the coefficients'
        # recurrence on Python floats, the right-hand sides' on rows (the same operations)
        al, bl, cl = a.tolist(), b.tolist(), c.tolist()
        cp, rp = [0.0] * n, np.zeros_like(flat)
        cp[0], rp[0] = cl[0] / bl[0], r[0] / bl[0]
        for i in range(1, n):
            den = bl[i] - al[i] * cp[i - 1]
            cp[i] = cl[i] / den
            rp[i] = (r[i] - al[i] * rp[i - 1]) / den
        m = np.zeros_like(flat)
        m[-1] = rp[-1]
        for i in range(n - 2, -1, -1):
            m[i] = rp[i] - cp[i] * m[i + 1]
        self._m, self._flat, self._h = m, flat, h

    def __call__(self, x, nu: int = 0) -> np.ndarray:
        """Values (nu = 0), first or second derivatives (nu = 1, 2) at times x (clamped to the
        samples' span), shape x.shape + y.shape[1:]."""
        x = np.asarray(x, dtype=float)
        xs = np.clip(x.ravel(), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, xs, side="right") - 1, 0, len(self.t) - 2)
        h = self._h[k][:, None]
        u = (self.t[k + 1][:, None] - xs[:, None])  # time to the right knot
        v = (xs[:, None] - self.t[k][:, None])  # time from the left knot
        m0, m1 = self._m[k], self._m[k + 1]
        y0, y1 = self._flat[k], self._flat[k + 1]
        if nu == 0:
            out = (m0 * u**3 + m1 * v**3) / (6 * h) + (y0 / h - m0 * h / 6) * u + (y1 / h - m1 * h / 6) * v
        elif nu == 1:
            out = (-m0 * u**2 + m1 * v**2) / (2 * h) - (y0 / h - m0 * h / 6) + (y1 / h - m1 * h / 6)
        elif nu == 2:
            out = (m0 * u + m1 * v) / h
        else:
            raise ValueError("nu must be 0, 1 or 2")
        return out.reshape(x.shape + self.y.shape[1:])
