"""Vectorised analytic leg IK against Pinocchio damped-least-squares IK, per solve.

Run by hand:  python bench/ik.py [--n 10000]
Prints the time per solve of each, the speed-up, and the accuracy of both (m).
Target (issue 2): at least 1000x faster than DLS, at 1e-9 m accuracy.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import robonova
from robonova import ik
from robonova.joints import NAMES as JOINT_NAMES


def dls_ik(robot, frame_id, target_T, q0, idx, tol=1e-10, damping=1e-6, max_iter=200):
    """Pinocchio damped least squares on the sole pose (6D), moving the leg joints only."""
    model, data = robot.model, robot.data
    q = q0.copy()
    for it in range(max_iter):
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[frame_id].actInv(target_T)).vector
        if np.linalg.norm(err) < tol:
            return q, it
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.ReferenceFrame.LOCAL)[:, idx]
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err)
        v = np.zeros(model.nv)
        v[idx] = dq
        q = pin.integrate(model, q, v)
    return q, max_iter


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000, help="targets for the analytic IK")
    ap.add_argument("--n-dls", type=int, default=200, help="targets for DLS (slow)")
    args = ap.parse_args(argv)
    robot = robonova.load()
    rng = np.random.default_rng(0)
    targets = np.column_stack([rng.uniform(-0.04, 0.04, args.n), 0.028 + rng.uniform(-0.03, 0.03, args.n),
                               rng.uniform(-0.18, -0.14, args.n)])
    ik.leg_ik("left", targets[:10])  # warm up
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        sol = ik.leg_ik("left", targets)
    t_analytic = (time.perf_counter() - t0) / reps / args.n
    q = np.zeros((args.n, 18))
    leg = [JOINT_NAMES.index(f"l_{j}") for j in ik.LEG_JOINTS]
    q[:, leg] = sol
    err_analytic = np.abs(robot.frame_placement(q, "l_sole")[:, :3, 3] - targets).max()

    fid = robot.frame_id("l_sole")
    idx = [robot.model.joints[robot.model.getJointId(JOINT_NAMES[i])].idx_v for i in leg]
    q0 = robot.q(np.zeros(18))
    q0[[robot.model.joints[robot.model.getJointId(JOINT_NAMES[i])].idx_q for i in leg]] = \
        ik.leg_ik("left", [0, 0.028, -0.17])
    errs, iters = [], []
    t0 = time.perf_counter()
    for p in targets[: args.n_dls]:
        qs, it = dls_ik(robot, fid, pin.SE3(np.eye(3), p), q0, idx)
        iters.append(it)
        pin.framesForwardKinematics(robot.model, robot.data, qs)
        errs.append(np.abs(robot.data.oMf[fid].translation - p).max())
    t_dls = (time.perf_counter() - t0) / args.n_dls
    print(f"analytic leg IK : {t_analytic * 1e6:9.3f} µs/solve  max error {err_analytic:.1e} m  ({args.n} targets, vectorised)")
    print(f"Pinocchio DLS   : {t_dls * 1e6:9.1f} µs/solve  max error {max(errs):.1e} m  "
          f"({args.n_dls} targets, {np.mean(iters):.1f} iterations on average, tol 1e-10)")
    print(f"speed-up        : {t_dls / t_analytic:9.0f} x")


if __name__ == "__main__":
    main()
