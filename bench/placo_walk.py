"""PlaCo's walk pattern generator on robonova's walk, for bench/plan.py (imports no robonova).

PlaCo (Rhoban, https://github.com/Rhoban/placo; its walk example: placo-examples, walk/walk.py)
plans a walk from footsteps: a QP over the whole horizon for the CoM (linear inverted pendulum,
the ZMP inside the supports) and cubic swing-foot trajectories. What is timed, once per call of
``Walk.plan``: the footsteps (``FootstepsPlannerRepetitive``), their supports, the pattern
generator's plan (``WalkPatternGenerator.plan``) and the trajectory read at every sample (CoM,
both feet, trunk orientation): the same walk's table, without PlaCo's whole-body IK.

PlaCo's ``HumanoidRobot`` looks its frames up by name (``trunk``, ``left_foot``, ``right_foot``):
the URDF is loaded from its text with robonova's ``torso``, ``l_sole`` and ``r_sole`` renamed so
(the same model otherwise).

Run by bench/plan.py, in its own process when PlaCo is installed in another environment (PlaCo
pins its own Pinocchio): ``python placo_walk.py URDF JSON`` reads a line per plan on stdin and
answers the plan's wall-clock and CPU times in seconds.
"""

from __future__ import annotations

import json
import re
import sys
import time

RENAME = {"torso": "trunk", "l_sole": "left_foot", "r_sole": "right_foot"}


class Walk:
    """``walk``: step_length, step_time, double_support_time, steps, sample_period, hip_half_width,
    foot_height, com_height (m, s)."""

    def __init__(self, urdf: str, walk: dict):
        import os
        import warnings

        import placo

        warnings.filterwarnings("ignore")
        self.placo = placo
        with open(urdf, encoding="utf-8") as f:
            text = f.read()
        for a, b in RENAME.items():
            text = re.sub(f'"{a}"', f'"{b}"', text)
        self.robot = placo.HumanoidRobot(os.path.dirname(os.path.abspath(urdf)), 0, text)
        w = walk
        single = w["step_time"] - w["double_support_time"]
        par = placo.HumanoidParameters()
        par.single_support_duration = single
        par.single_support_timesteps = round(single / w["sample_period"])
        par.double_support_ratio = w["double_support_time"] / single
        # robonova's walk starts and ends with half a double support (t_ds / 2); PlaCo finds no CoM
        # trajectory that shifts in so short a time: a whole t_ds at each end (0.2 s more in all)
        par.startend_double_support_ratio = w["double_support_time"] / single
        par.walk_com_height = w["com_height"]
        par.walk_foot_height = w["foot_height"]
        par.walk_trunk_pitch = 0.0
        par.walk_foot_rise_ratio = 0.2
        par.foot_length, par.foot_width = w["foot_length"], w["foot_width"]
        par.feet_spacing = 2 * w["hip_half_width"]
        par.zmp_margin = 0.0
        par.walk_max_dx_forward = par.walk_max_dx_backward = max(0.08, 2 * w["step_length"])
        par.walk_max_dy, par.walk_max_dtheta = 0.04, 1.0  # the example's (the footsteps are clipped to them)
        self.walk, self.par = w, par
        n = w["steps"] + 2  # swing phases: a half step, `steps` steps, a half step back beside
        duration = n * single + (n - 1) * w["double_support_time"] + 2 * par.startend_double_support_duration()
        par.planned_timesteps = round(duration / w["sample_period"]) + 1  # the whole walk in one horizon
        self.robot.set_T_world_frame("left_foot", _translation(0.0, w["hip_half_width"], 0.0))
        self.robot.update_kinematics()
        # PlaCo's footstep planner shortens a step whose swing foot would pass the stance foot closer
        # than its overlap margin; robonova's soles pass 8 mm apart: its footsteps are planned with
        # a narrower foot (the steps robonova's walk takes), the pattern generator keeps the soles
        steps_par = placo.HumanoidParameters()
        for k in ("single_support_duration", "single_support_timesteps", "double_support_ratio",
                  "startend_double_support_ratio", "feet_spacing", "walk_max_dx_forward", "walk_max_dx_backward",
                  "walk_max_dy", "walk_max_dtheta", "foot_length"):
            setattr(steps_par, k, getattr(par, k))
        steps_par.foot_width = 0.0
        self.steps_par = steps_par  # referenced by the planner
        self.footsteps_planner = placo.FootstepsPlannerRepetitive(steps_par)
        self.footsteps_planner.configure(w["step_length"], 0.0, 0.0, n)
        self.generator = placo.WalkPatternGenerator(self.robot, par)
        import numpy as np

        self.com0 = np.array([0.0, 0.0, w["com_height"]])

    def plan(self):
        """One plan: footsteps, supports, the pattern generator's plan, the trajectory sampled."""
        placo, w = self.placo, self.walk
        left = _translation(0.0, w["hip_half_width"], 0.0)
        right = _translation(0.0, -w["hip_half_width"], 0.0)
        footsteps = self.footsteps_planner.plan(placo.HumanoidRobot_Side.left, left, right)
        supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, self.par.has_double_support(), True)
        traj = self.generator.plan(supports, self.com0, 0.0)
        n = int(round((traj.t_end - traj.t_start) / w["sample_period"])) + 1
        rows = []
        for k in range(n):
            t = traj.t_start + k * w["sample_period"]
            rows.append((traj.get_p_world_CoM(t), traj.get_T_world_left(t), traj.get_T_world_right(t),
                         traj.get_R_world_trunk(t)))
        return traj, rows

    def time_one(self) -> tuple[float, float]:
        """(wall, CPU) seconds of one plan."""
        t0, c0 = time.perf_counter(), time.process_time()
        self.plan()
        return time.perf_counter() - t0, time.process_time() - c0

    def describe(self) -> dict:
        traj, rows = self.plan()
        return {"duration": traj.t_end - traj.t_start, "samples": len(rows),
                "supports": len(traj.get_supports())}


def _translation(x, y, z):
    import numpy as np

    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def main():
    urdf, walk = sys.argv[1], json.loads(sys.argv[2])
    w = Walk(urdf, walk)
    print(json.dumps(w.describe()), flush=True)
    for line in sys.stdin:
        if line.strip() != "plan":
            break
        print(json.dumps(w.time_one()), flush=True)


if __name__ == "__main__":
    main()
