"""Can the Robonova-I turn without hip yaw? The yaw its arms' swing achieves in MuJoCo, and the
yaw the planner's scissor of the soles achieves over drawn runs.

The legs have no hip yaw (docs/gait.md, "Turning"): the torso and both soles keep one yaw, and
the robot can turn only if its soles rotate on the floor. The largest free motion the robot has
is its arms': both shoulders pitching, at equal angles or at opposite ones (one arm forward, the
other back), change the angular momentum about the vertical axis. This
script steps in place (the default walk with step_length 0) and swings the arms fast one way
during each single support (when one sole alone resists the yaw) and slowly back during the
double support (when both do, with the feet's lever arm), a ratchet, at full shoulder range;
it plays each table with its rows themselves (``ideal``: no bus limits, the best case) at
friction 0.5, 0.75 and 1.0 and prints the torso's yaw at the end and per single support, whether
it fell, and the feet's slip.

Then the scissor (docs/gait.md, "Turning"): the presets turn-left and turn-right, as ``send``
streams them, over ``--runs`` drawn runs (seed 0; friction 0.5-1.0, servo gain, voltage, latency,
torso mass, contact): the achieved turn against the planned, per step and as a share of the
plan, how many runs walked (the simulator's verdict: no fall, travel and the final yaw within
10° or 20 % of the plan) and how many turned within 20 %, by friction.

Then (``--sensitivity``) what the scissor's spread is made of: turn-left's nominal run with one
drawn figure changed at a time, and at the two corners of the contact model's draws, for the
preset's scissor time, 0.6 s and 1.5 s and for 90° in 7 steps (docs/gait.md, "Turning").

    python bench/turn.py            # arms (about a minute), then 100 drawn runs of each turn preset
    python bench/turn.py --runs 20 --no-arms
    python bench/turn.py --runs 0 --no-arms --sensitivity     # about two minutes
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from robonova import joints
from robonova.planners import footsteps as fs
from robonova.planners import params, plan
from robonova.planners.spline import smooth_step
from robonova.sim import SimParams, simulate
from robonova.sim.robust import run_many

AMPLITUDE = 1.5  # rad of shoulder pitch either side (the limit is 1.66)


def arm_ratchet(table, sign_right: float, amplitude: float = AMPLITUDE):
    """The table with both shoulders pitching: fast over each single support, slowly back over
    the double support after it (left = a, right = sign_right * a)."""
    t, phase = table.t, table.phase
    a = np.zeros(len(t))
    single = phase != "double"
    edges = np.flatnonzero(np.diff(single.astype(int)))
    starts, ends = edges[::2] + 1, edges[1::2] + 1
    direction = 1.0
    for k, (s, e) in enumerate(zip(starts, ends)):
        nxt = starts[k + 1] if k + 1 < len(starts) else len(t)
        lo, hi = -amplitude * direction, amplitude * direction
        ts, te = t[s], t[e]
        a[s:e] = smooth_step(t[s:e] - ts, te - ts, lo, hi)
        a[e:nxt] = smooth_step(t[e:nxt] - te, max(t[nxt - 1] - te, 1e-3), hi, lo)
    q = table.joints.copy()
    q[:, joints.INDEX["l_shoulder_pitch"]] = a
    q[:, joints.INDEX["r_shoulder_pitch"]] = sign_right * a
    targets = table.commanded.copy()
    targets[:, joints.INDEX["l_shoulder_pitch"]] = a
    targets[:, joints.INDEX["r_shoulder_pitch"]] = sign_right * a
    return replace(table, joints=q, targets=targets), int(len(starts))


def scissor(runs: int, jobs: int = 2) -> None:
    for name in ("turn-left", "turn-right"):
        p = params.load_preset(name)
        table = plan.plan(p, preset=name)
        planned = float(table.base_yaw[-1])
        steps = len(fs.from_params(p).steps)
        t0 = time.perf_counter()
        rr = run_many(table, runs, 0, jobs=jobs)
        share = np.array([r.yaw / planned for r in rr.runs])
        mu = np.array([r.params["friction"] for r in rr.runs])
        walked = sum(r.walked for r in rr.runs)
        within = int(np.sum(np.abs(share - 1) <= 0.2))
        print(f"{name}: planned {math.degrees(planned):+.1f}° in {steps} steps ({math.degrees(planned) / steps:+.2f}° a step), "
              f"check {'passes' if table.summary.ok else 'FAILS'}; {runs} drawn runs [{time.perf_counter() - t0:.0f} s]")
        lo, hi = np.degrees(planned) * np.percentile(share, [5, 95])
        print(f"  achieved: {lo:+.1f}° .. {hi:+.1f}° "
              f"(5th..95th percentile), mean {share.mean():.3f} of the plan (sd {share.std():.3f}); "
              f"a step {np.degrees(planned) / steps * share.mean():+.2f}° on average")
        print(f"  walked {walked}/{runs} (feet flat {sum(r.walked and r.feet_flat for r in rr.runs)}); "
              f"turned within 20 % of the plan {within}/{runs}")
        for lo, hi in ((0.5, 0.75), (0.75, 1.0001)):
            m = (mu >= lo) & (mu < hi)
            if m.any():
                print(f"  friction {lo:.2f}-{min(hi, 1.0):.2f}: {share[m].mean():.3f} of the plan on average, "
                      f"within 20 % {int(np.sum(np.abs(share[m] - 1) <= 0.2))}/{int(m.sum())}")


def main() -> None:
    ap = argparse.ArgumentParser(description="The yaw the arms' swing and the soles' scissor achieve in MuJoCo.")
    ap.add_argument("--runs", type=int, default=100, help="drawn runs of each turn preset (default 100)")
    ap.add_argument("--no-arms", action="store_true", help="skip the arms' ratchet")
    ap.add_argument("--jobs", type=int, default=2, help="processes for the drawn runs (default 2)")
    ap.add_argument("--sensitivity", action="store_true",
                    help="also turn-left's turn against one drawn figure at a time, and at the contact's corners")
    args = ap.parse_args()
    if not args.no_arms:
        arms()
    if args.runs:
        scissor(args.runs, args.jobs)
    if args.sensitivity:
        sensitivity()


#: one drawn figure at a time (robonova.sim.robust.Ranges), the rest nominal
SWEEPS = {
    "friction": [("friction", v) for v in (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)],
    "impratio": [("impratio", v) for v in (1.0, 2.0, 4.0, 7.0, 10.0)],
    "contact time (s)": [("solref", (v, 1.0)) for v in (0.005, 0.01, 0.015, 0.02)],
    "cone": [("cone", v) for v in ("elliptic", "pyramidal")],
    "servo gain": [("position_gain", v) for v in (7.0, 10.0, 14.0, 20.0)],
    "torso mass": [("torso_mass_scale", v) for v in (0.8, 1.0, 1.2)],
    "latency (s)": [("latency", v) for v in (0.0, 0.01, 0.02)],
}
#: the corners of the contact model's draws: the least turn and the most
SOFT = SimParams(cone="pyramidal", impratio=1.0, solref=(0.02, 1.0), friction=0.5)
HARD = SimParams(cone="elliptic", impratio=10.0, solref=(0.005, 1.0), friction=1.0)


def sensitivity() -> None:
    table = plan.plan(params.load_preset("turn-left"))
    print("\nturn-left's nominal run, one figure changed at a time: the share of the planned turn "
          "(x: the run did not walk)")
    for name, values in SWEEPS.items():
        cells = []
        for field, v in values:
            r = simulate(table, SimParams().replace(**{field: v}))
            shown = v[0] if isinstance(v, tuple) else v
            cells.append(f"{shown}: {r.yaw / r.planned_yaw:.2f}{'' if r.walked else ' x'}")
        print(f"  {name:17s} " + "  ".join(cells), flush=True)
    print("the contact's corners (pyramidal, impratio 1, 20 ms, friction 0.5 / elliptic, impratio 10, 5 ms, "
          "friction 1.0); a +-20 % band holds 1.50x")
    preset = params.load_preset("turn-left")
    for label, p in (("scissor 1.0 s (the preset)", preset), ("scissor 0.6 s", preset.replace(scissor_time=0.6)),
                     ("scissor 1.5 s", preset.replace(scissor_time=1.5)),
                     ("90 deg in 7 steps", preset.replace(turn=math.radians(90 / 7)))):
        t = plan.plan(p)
        lo, mid, hi = (simulate(t, s) for s in (SOFT, SimParams(), HARD))
        a, n, b = (r.yaw / r.planned_yaw for r in (lo, mid, hi))
        print(f"  {label:26s} {a:.2f} / nominal {n:.2f} / {b:.2f}: {b / a:.2f}x", flush=True)


def arms() -> None:
    p = params.load_preset("default").replace(step_length=0.0, steps=6)
    base = plan.plan(p)
    print(f"stepping in place, {p.steps + 2} steps of {p.step_time} s; shoulders ±{AMPLITUDE} rad, fast in single "
          "support, back in double support; rows played as they are (ideal)")
    for sign, label in ((-1.0, "q_r = -q_l"), (1.0, "q_r = q_l")):
        table, swings = arm_ratchet(base, sign)
        for mu in (0.5, 0.75, 1.0):
            t0 = time.perf_counter()
            r = simulate(table, SimParams(friction=mu), ideal=True)
            yaw = math.degrees(r.yaw)
            print(f"  {label:14s} friction {mu:.2f}: yaw {yaw:+6.2f}° at the end, {yaw / swings:+5.2f}° a step "
                  f"({swings} single supports); {'fell' if r.fell else 'stood'}; slip {r.foot_slip * 1000:.1f} mm "
                  f"[{time.perf_counter() - t0:.1f} s]")


if __name__ == "__main__":
    main()
