"""The ground reaction split between two feet: the least-torque split in double support.

Each foot's wrench must lie in the contact wrench cone of its sole rectangle (Caron, Pham,
Nakamura, ICRA 2015: unilateral, the CoP inside the rectangle, friction and yaw friction for
a friction pyramid inscribed in the Coulomb cone of ``mu``). ``least_torque_split`` solves,
for all double-support samples at once, min over w_L of the summed squared leg-joint torques
(over stall) with w_R = W - X w_L, so the total wrench balances exactly by construction and
only the cone inequalities are iterative: a vectorised primal-dual interior-point method
(Mehrotra) with an elastic violation variable sigma, so that where no split exists (the ZMP
outside the support polygon) the result is the least-violating split. docs/torque.md.
"""

from __future__ import annotations

import numpy as np

DEFAULT_MU = 0.5  # Coulomb friction, conservative for servo-plastic or aluminium soles on a floor
PENALTY = 10.0  # weight of the violation sigma, per N (exact: feasible samples keep sigma = 0)
PENALTY_INFEASIBLE = 1e3  # where no split exists: sigma before torque
MOMENT_SCALE = 0.05  # m: the split's unknowns are forces and moments / 5 cm, all in newtons
TIE = 1e-8  # tie-breaker weight on the feet's wrenches (the yaw couple no leg joint resists)


def contact_cone(rect: np.ndarray, mu: float = DEFAULT_MU):
    """(C (16, 6), centre (2,)): C w >= 0 holds iff the wrench w = (f, m about the rectangle's
    centre, sole axes) can be made by pressure on the rectangle ``rect`` (corners (4, 2))
    with every point inside the friction pyramid |f_x|, |f_y| <= mu/sqrt(2) f_z (inscribed
    in the cone of ``mu``). Each row is scaled to newtons: f_z minus what it must carry."""
    rect = np.asarray(rect, dtype=float)
    lo, hi = rect.min(axis=0), rect.max(axis=0)
    X, Y = (hi - lo) / 2
    u = mu / np.sqrt(2.0)
    rows = []  # f_z >= 0 is the sum of the two friction rows of each axis
    for s in (1, -1):
        rows += [[-s / u, 0, 1, 0, 0, 0], [0, -s / u, 1, 0, 0, 0], [0, 0, 1, -s / Y, 0, 0], [0, 0, 1, 0, -s / X, 0]]
    k = u * (X + Y)
    for s1 in (1, -1):
        for s2 in (1, -1):  # yaw: tau_max - m_z >= 0 and m_z - tau_min >= 0 (Caron et al., eq. 15)
            rows.append(np.array([-s1 * Y, -s2 * X, k, -s1 * u, -s2 * u, -1.0]) / k)
            rows.append(np.array([-s1 * Y, -s2 * X, k, s1 * u, s2 * u, 1.0]) / k)
    return np.array(rows, dtype=float), (lo + hi) / 2


def cross(a, b):
    """a x b over the last axis (broadcast), without np.cross's overhead on small arrays."""
    a0, a1, a2, b0, b1, b2 = a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def transport(w, r):
    """Wrenches (N, 6) about a point P moved to a point Q, with r = P - Q: m_Q = m_P + r x f."""
    return np.concatenate([w[:, :3], w[:, 3:] + cross(r, w[:, :3])], axis=1)


def _cross_rows(V, r):
    """X^T applied to every row v = (v_f, v_m) of V (N, k, 6): (v_f + v_m x r, v_m), where X
    moves a wrench by r (m += r x f)."""
    out = V.copy()
    out[..., :3] += cross(V[..., 3:], r[:, None, :])
    return out


def _xt_m_x(M, r):
    """X^T M X for M (N, 6, 6)."""
    return np.swapaxes(_cross_rows(np.swapaxes(_cross_rows(M, r), 1, 2), r), 1, 2)


def _cholesky(M):
    """Lower Cholesky factors of (N, n, n) positive definite matrices, vectorised over N."""
    n = M.shape[-1]
    L = np.zeros_like(M)
    for j in range(n):
        d = M[:, j, j] - np.einsum("nk,nk->n", L[:, j, :j], L[:, j, :j])
        # a pivot lost to rounding (the interior-point method's extreme weights): huge, which
        # zeroes that component of the step instead of breaking the factor
        L[:, j, j] = np.sqrt(np.where(d > 1e-13 * np.abs(M[:, j, j]), d, 1e128))
        L[:, j + 1:, j] = (M[:, j + 1:, j] - np.einsum("nik,nk->ni", L[:, j + 1:, :j], L[:, j, :j])) / L[:, j, j:j + 1]
    return L


def _chol_solve(L, b):
    n = L.shape[-1]
    y = np.empty_like(b)
    for i in range(n):
        y[:, i] = (b[:, i] - np.einsum("nk,nk->n", L[:, i, :i], y[:, :i])) / L[:, i, i]
    x = np.empty_like(b)
    for i in reversed(range(n)):
        x[:, i] = (y[:, i] - np.einsum("nk,nk->n", L[:, i + 1:, i], x[:, i + 1:])) / L[:, i, i]
    return x


class _SplitOps:
    """The double-support QP's constraint matrix as operators: rows C_l u + sigma (left
    cone), -C_r X u + sigma (right cone of w_right = W - X u), sigma >= 0; y = (u, sigma)."""

    def __init__(self, C_l, C_r):
        self.C_l, self.C_r, self.ml, self.mr = C_l, C_r, len(C_l), len(C_r)
        self.Cl2 = np.einsum("ki,kj->kij", C_l, C_l).reshape(self.ml, 36)
        self.Cr2 = np.einsum("ki,kj->kij", C_r, C_r).reshape(self.mr, 36)

    def A(self, y, r):
        u, s = y[:, :6], y[:, 6:]
        return np.concatenate([u @ self.C_l.T + s, -transport(u, r) @ self.C_r.T + s, s], axis=1)

    def AT(self, z, r):
        zl, zr = z[:, :self.ml], z[:, self.ml:self.ml + self.mr]
        u = zl @ self.C_l - _cross_rows((zr @ self.C_r)[:, None, :], r)[:, 0]
        return np.concatenate([u, z.sum(axis=1, keepdims=True)], axis=1)

    def normal(self, H, d, r, reg=1e-8):
        """[[H, 0], [0, reg]] + A^T diag(d) A, (N, 7, 7)."""
        k = len(d)
        M = np.empty((k, 7, 7))
        dl, dr = d[:, :self.ml], d[:, self.ml:self.ml + self.mr]
        M[:, :6, :6] = H + (dl @ self.Cl2).reshape(k, 6, 6) + _xt_m_x((dr @ self.Cr2).reshape(k, 6, 6), r)
        M[:, :6, 6] = M[:, 6, :6] = dl @ self.C_l - _cross_rows((dr @ self.C_r)[:, None, :], r)[:, 0]
        M[:, 6, 6] = reg + d.sum(axis=1)
        return M


def least_torque_split(B_l, B_r, a_l, a_r, W, r, C_l, C_r, stall):
    """The least-torque ground-reaction split of N double-support samples at once.

    B_* (N, 5, 6): leg torque per foot wrench (about the foot's rectangle centre); a_* (N, 5)
    the legs' torques with no ground reaction; W (N, 6) the total wrench about the right
    centre; r (N, 3) left centre - right centre; C_* the feet's cones (``contact_cone``).
    Returns w_left, w_right (N, 6, about the centres) with X w_left + w_right = W exactly,
    the violation sigma (N, newtons; 0 when the split respects every cone row) and the
    interior-point iterations per sample (0: the unconstrained split was admissible).
    """
    n = len(W)
    S = np.r_[np.ones(3), np.full(3, MOMENT_SCALE)]  # solved with moments in N x MOMENT_SCALE
    B_l, B_r, W, r, C_l, C_r = B_l * S, B_r * S, W / S, r / MOMENT_SCALE, C_l * S, C_r * S
    G_l = B_l / stall
    G_r = np.concatenate([B_r[..., :3] + cross(B_r[..., 3:], r[:, None, :]), B_r[..., 3:]], axis=2) / stall
    e_l, e_r = a_l / stall, (a_r - np.einsum("nij,nj->ni", B_r, W)) / stall
    eye = np.broadcast_to(np.eye(6), (n, 6, 6))
    H = (np.einsum("nki,nkj->nij", G_l, G_l) + np.einsum("nki,nkj->nij", G_r, G_r)
         + TIE * (eye + _xt_m_x(eye, r)))  # tie-breaker: |w_l|^2 + |w_r|^2
    g = -np.einsum("nki,nk->ni", G_l, e_l) + np.einsum("nki,nk->ni", G_r, e_r) - TIE * _cross_rows(W[:, None], r)[:, 0]
    ops = _SplitOps(C_l, C_r)
    b = np.concatenate([np.zeros((n, ops.ml)), -W @ C_r.T, np.zeros((n, 1))], axis=1)
    y = np.zeros((n, 7))
    y[:, :6] = _chol_solve(_cholesky(H), -g)  # the unconstrained least-torque split
    iters = np.zeros(n, dtype=int)
    # where it respects every row it is the answer; elsewhere the interior-point method, once
    # with sigma weighed as PENALTY (exact when a split exists), then, where none exists, with
    # sigma first (PENALTY_INFEASIBLE): the least violation, then the least torque
    for weight, pick in ((PENALTY, lambda v, sg: v > 0), (PENALTY_INFEASIBLE, lambda v, sg: sg > 1e-9)):
        viol = -(ops.A(np.c_[y[:, :6], np.zeros(n)], r) - b)[:, :-1].min(axis=1)
        act = np.flatnonzero(pick(viol, y[:, 6]))
        if len(act):
            y[act, 6] = np.maximum(viol[act], 0.0) + 1.0  # a strictly feasible start
            y[act], k = _ipm(H[act], g[act], b[act], r[act], ops, y[act], weight)
            iters[act] += k
    u = y[:, :6]
    return u * S, (W - transport(u, r)) * S, np.maximum(y[:, 6], 0.0), iters


def _ipm(H, g, b, r, ops, y, penalty, tol=1e-9, max_iter=60):
    """Mehrotra's predictor-corrector for min 1/2 u'Hu + g'u + penalty sigma, A y >= b, over
    samples at once (each stops when converged); returns y and the iterations. Not
    converged in max_iter: the iterate of least mu + |r_d| seen."""
    n = len(y)
    s = ops.A(y, r) - b
    z = np.full_like(s, penalty / s.shape[1])  # sum z = penalty: no dual residual in sigma
    gf = np.c_[g, np.full(n, penalty)]
    m = s.shape[1]
    iters = np.zeros(n, dtype=int)
    best, best_merit = y.copy(), np.full(n, np.inf)
    act = np.arange(n)
    for _ in range(max_iter):
        if not len(act):
            break
        yy, ss, zz, rr, HH, bb = y[act], s[act], z[act], r[act], H[act], b[act]
        rd = np.c_[np.einsum("nij,nj->ni", HH, yy[:, :6]), 1e-8 * yy[:, 6]] + gf[act] - ops.AT(zz, rr)
        rp = ops.A(yy, rr) - bb - ss
        mu = (ss * zz).sum(axis=1) / m
        merit = mu + np.abs(rd).max(axis=1)
        better = merit < best_merit[act]
        best[act[better]], best_merit[act[better]] = yy[better], merit[better]
        L = _cholesky(ops.normal(HH, np.minimum(zz / ss, 1e14), rr))
        dy, ds, dz = _direction(ops, L, rd, rp, ss, zz, rr, ss * zz)  # predictor (affine scaling)
        a = _step(ss, zz, ds, dz)[:, None]
        sig = ((((ss + a * ds) * (zz + a * dz)).sum(axis=1) / m) / mu) ** 3
        dy, ds, dz = _direction(ops, L, rd, rp, ss, zz, rr, ss * zz + ds * dz - (sig * mu)[:, None])  # corrector
        ok = np.isfinite(dy).all(1) & np.isfinite(ds).all(1) & np.isfinite(dz).all(1)
        a = np.where(ok[:, None], np.minimum(1.0, 0.995 * _step(ss, zz, ds, dz))[:, None], 0.0)
        y[act], s[act], z[act] = yy + a * np.nan_to_num(dy), ss + a * np.nan_to_num(ds), zz + a * np.nan_to_num(dz)
        iters[act] += 1
        act = act[~(((mu < tol) & (np.abs(rd).max(axis=1) < 1e-9)) | ~ok)]
    y[act] = best[act]
    return y, iters


def _direction(ops, L, rd, rp, s, z, r, rc):
    """The Newton step (dy, ds, dz) for complementarity target rc, from the normal equations' factor L."""
    dy = _chol_solve(L, -rd - ops.AT(rc / s + z / s * rp, r))
    ds = ops.A(dy, r) + rp
    return dy, ds, -(rc + z * ds) / s


def _step(s, z, ds, dz):
    """The longest step in [0, 1] keeping s and z non-negative."""
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.minimum(np.where(ds < 0, -s / ds, np.inf).min(1), np.where(dz < 0, -z / dz, np.inf).min(1))
    return np.minimum(1.0, q)
