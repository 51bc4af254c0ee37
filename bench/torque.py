"""Joint torques: throughput, the shipped walks' peak torque ratios, the CasADi approximation.

Run by hand:  python bench/torque.py
Targets (the torque issue): >= 2e4 samples/s for a whole table; the stance knee at 0.77
(default), 0.92 (fastest) and 0.46 (optimised thesis) of the stall torque, hip roll 0.66-0.78.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

import robonova
from robonova import ik
from robonova.dynamics import torque
from robonova.motion import Motion
from robonova.planners import casadi_torque, optimize, params, plan, walk
from robonova.robot.robot_data import load as load_robot_data

SERVO = load_robot_data().servo
LEGS = torque.LEG["left"] + torque.LEG["right"]
ISSUE = {"default": 0.77, "fastest (default, 6 steps, speed)": 0.92, "thesis-2016, 4 steps, optimised": 0.46}




def best_of(f, reps=3):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def stress_samples(robot, n, rng):
    """n double-support samples, violent enough that the split's cones bind (or no split exists)."""
    h = 1e-4
    xl, xr = rng.uniform(-0.03, 0.03, (2, n))
    L = np.c_[xl, 0.028 + rng.uniform(0, 0.01, n), np.zeros(n)]
    R = np.c_[xr, -0.028 - rng.uniform(0, 0.01, n), np.zeros(n)]
    b0 = np.c_[(xl + xr) / 2, np.zeros(n), np.full(n, 0.165)] + rng.uniform(-1, 1, (n, 3)) * [0.03, 0.03, 0.005]
    v, a = rng.uniform(-0.05, 0.05, (n, 3)), rng.uniform(-2, 2, (n, 3))
    qs = []
    for dt in (-h, 0.0, h):
        b = b0 + v * dt + 0.5 * a * dt * dt
        q = np.zeros((n, 18))
        q[:, torque.LEG["left"]], q[:, torque.LEG["right"]] = ik.leg_ik("left", L - b), ik.leg_ik("right", R - b)
        qs.append(q)
    dq, ddq = (qs[2] - qs[0]) / (2 * h), (qs[2] - 2 * qs[1] + qs[0]) / h**2
    return Motion(t=np.arange(n) * 0.01, base=b0, dbase=v, ddbase=a, q=qs[1], dq=dq, ddq=ddq, phase=np.full(n, "double"),
                  l_sole=L, r_sole=R)


def point_mass_robot(robot):
    m = pin.Model(robot.model)
    for j in range(m.njoints):
        m.inertias[j] = pin.Inertia(m.inertias[j].mass, m.inertias[j].lever, np.zeros((3, 3)))
    return robonova.Robot(m, m.createData(), robot.urdf_path, robot.urdf_text, True)


def torque_function(robot):
    """The optimiser's instant model, seen for its torques: (tau, qd, zmp) of
    (x, xd, xdd, base, base_dd, contact, yaw)."""
    import casadi as ca

    from robonova.planners import casadi_model

    G = casadi_model.sample_model(robot).F
    ins = [ca.SX.sym(n, G.size1_in(i)) for i, n in enumerate(G.name_in())]
    out = G(*ins)
    return ca.Function("torques", ins, [out[5], out[3], out[0]])


def casadi_along(F, p, t):
    pos, vel, acc = walk.evaluate(p, t), walk.evaluate(p, t, 1), walk.acceleration(p, t)
    X, Xd, Xdd = (np.c_[k.l_sole - k.base, k.r_sole - k.base] for k in (pos, vel, acc))
    tau, qd, _ = F(X.T, Xd.T, Xdd.T, pos.base.T, acc.base.T, casadi_torque.contact_of(pos.phase).T,
                np.zeros((2, len(t))))
    return np.array(tau).T, np.array(qd).T


def main():
    robot = robonova.load(free_flyer=True)
    rng = np.random.default_rng(20161)
    # --- throughput ----------------------------------------------------------------------
    long = params.load_preset("default").replace(steps=100, sample_period=0.01)
    m = plan.joint_motion(long, walk.sample_times(long))
    n = len(m)
    torque.torque_profile(robot, m)  # warm up
    dt, _ = best_of(lambda: torque.torque_profile(robot, m))
    print(f"throughput, default walk x 100 steps at 100 Hz ({n} samples, {np.mean(m.phase == 'double'):.0%} double "
          f"support): {n / dt:8.0f} samples/s")
    table = plan.plan(long, robot)
    dt, _ = best_of(lambda: torque.torque_profile_from_table(robot, table))
    print(f"throughput, the same from its gait table (clamped cubic spline rates):  {n / dt:8.0f} samples/s")
    stress = stress_samples(robot, 10000, rng)
    dt, prof = best_of(lambda: torque.torque_profile(robot, stress), reps=1)
    print(f"throughput, 10000 violent double-support samples (the interior-point split on most; "
          f"{prof.infeasible.sum()} without any admissible split): {1e4 / dt:8.0f} samples/s")
    # --- the shipped walks ---------------------------------------------------------------
    thesis = params.load_preset("thesis-2016").replace(steps=4)
    walks = {"default": params.load_preset("default"), "thesis-2016, 4 steps": thesis}
    t0 = time.perf_counter()
    walks["thesis-2016, 4 steps, optimised"] = optimize.Optimizer(robot).solve(thesis).params
    walks["fastest (default, 6 steps, speed)"] = optimize.Optimizer(robot).solve(
        params.load_preset("default").replace(steps=6), objective="speed").params
    print(f"\n(optimised walks solved in {time.perf_counter() - t0:.1f} s)")
    F = torque_function(robot)
    pm_robot = point_mass_robot(robot)
    for name, p in walks.items():
        m = plan.joint_motion(p, walk.sample_times(p))
        prof = torque.torque_profile(robot, m)
        pk, s = prof.peaks(), prof.summary()
        print(f"\n== {name}: {len(m)} samples, {p.duration:.2f} s, {prof.infeasible.sum()} samples without an "
              f"admissible ground reaction (ZMP outside the support)")
        for j in ("l_knee", "r_knee", "l_hip_roll", "r_hip_roll", "l_ankle_roll", "l_ankle_pitch", "r_ankle_pitch"):
            v = pk[j]
            print(f"  {j:14s} peak |tau| {v['peak_torque']:.3f} N·m = {v['peak_stall_ratio']:.2f} stall at t = "
                  f"{v['t_peak_torque']:5.2f} s | peak |tau|/available {v['peak_ratio']:.2f} at t = "
                  f"{v['t_peak_ratio']:5.2f} s ({v['phase']}, available {v['available_at_peak_ratio']:.3f} N·m)")
        knee = max(pk["l_knee"]["peak_stall_ratio"], pk["r_knee"]["peak_stall_ratio"])
        hip = max(pk["l_hip_roll"]["peak_stall_ratio"], pk["r_hip_roll"]["peak_stall_ratio"])
        quoted = f" (issue: {ISSUE[name]:.2f})" if name in ISSUE else ""
        print(f"  stance knee {knee:.2f} of stall{quoted}; hip roll {hip:.2f} (issue: 0.66-0.78); worst of "
              f"available: {s['worst']['joint']} {s['worst']['ratio']:.2f} at t = {s['worst']['t']:.2f} s")
        sag = torque.commanded_targets(prof, m.q, m.dq, SERVO) - m.q
        j = int(np.argmax(np.abs(sag).max(axis=0)))
        print(f"  servo sag to compensate: up to {np.abs(sag).max():.3f} rad ({np.degrees(np.abs(sag).max()):.1f}°, "
              f"{robonova.JOINT_NAMES[j]}) at k = {SERVO.position_gain} N·m/rad")
        noarm = torque.torque_profile(robot, m, armature=False)
        pm = torque.torque_profile(pm_robot, m)
        peak = np.abs(prof.tau[:, LEGS]).max()
        da, dr = np.abs(prof.tau - noarm.tau)[:, LEGS].max(), np.abs(prof.tau - pm.tau)[:, LEGS].max()
        print(f"  armature (rotor {SERVO.armature:.2e} kg·m²): up to {da:.4f} N·m ({da / peak:.1%} of the peak "
              f"|tau|); the links' rotational inertia: up to {dr:.4f} N·m ({dr / peak:.1%})")
        tau_c, qd_c = casadi_along(F, p, m.t)
        ratio_c = np.abs(tau_c) / (SERVO.available_torque(qd_c, np.sign(tau_c)) - SERVO.friction_loss)
        for ph, k in (("single", m.phase != "double"), ("double", m.phase == "double")):
            d, dq = (tau_c - prof.tau[:, LEGS])[k], (ratio_c - prof.ratio[:, LEGS])[k]
            print(f"  CasADi vs RNEA, {ph} support: tau max {np.abs(d).max():.4f} rms {np.sqrt(np.mean(d**2)):.4f} "
                  f"N·m; ratio max {np.abs(dq).max():.4f} rms {np.sqrt(np.mean(dq**2)):.4f}")


if __name__ == "__main__":
    main()
