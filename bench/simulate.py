"""Wall time of one simulated second on one core, and the verdicts of the shipped walks.

Run by hand:  python bench/simulate.py [--optimized]
Prints the wall time per simulated second (target <= 0.5 s; the model compiled once, the
run's settle and hold included), then for the default preset and the thesis preset (4
steps), played as `robonova send` streams them and ideally: walked, feet flat, peak tilt,
distance, clamp share, CoP RMS vs the planned ZMP. ``--optimized`` also plans and judges
the optimised walks (`--optimize --objective speed --steps 6`; thesis `--optimize`).
"""

from __future__ import annotations

import math
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from robonova.planners import params, plan
from robonova.sim import SimParams, play, simulate
from robonova.sim.model import build


def wall_per_sim_second(table, repeats: int = 3) -> tuple[float, float]:
    """(wall, CPU) seconds per simulated second, the best of ``repeats`` runs."""
    sm = build(params=SimParams())
    play.run(table, sim_model=sm)  # warm up: imports, the frame plan's first spline
    wall = cpu = math.inf
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        tr = play.run(table, sim_model=sm)
        span = tr.t[-1] - tr.t[0]
        wall = min(wall, (time.perf_counter() - w0) / span)
        cpu = min(cpu, (time.process_time() - c0) / span)
    return wall, cpu


def line(name, mode, r) -> str:
    fall = f"  fell at {r.fall_time:.2f} s: {r.fall_cause}" if r.fell else ""
    return (f"{name:<22} {mode:<5} walked {r.walked!s:<5} flat {r.feet_flat!s:<5} "
            f"tilt {math.degrees(r.peak_tilt):5.1f}° {r.peak_tilt_direction:<7} "
            f"dist {r.distance * 100:5.1f}/{r.planned_distance * 100:4.1f} cm clamp {r.clamp_share:4.0%} "
            f"CoP {r.cop_rms * 1000:5.1f} mm edge {r.edge_share:4.0%}{fall}")


WALKS = (("default", ["--preset", "default"]),
         ("thesis-2016 steps 4", ["--preset", "thesis-2016", "--steps", "4"]))
OPTIMIZED = (("optimized speed 6", ["--optimize", "--objective", "speed", "--steps", "6"]),
             ("thesis-2016 optimized", ["--preset", "thesis-2016", "--steps", "4", "--optimize"]))


def walks(optimized: bool):
    """The shipped walks, planned as a user plans them (`robonova plan ...`)."""
    import contextlib
    import io
    import tempfile
    from pathlib import Path

    from robonova import table as gait_table
    from robonova.cli import main as robonova

    with tempfile.TemporaryDirectory() as tmp:
        for name, argv in WALKS + (OPTIMIZED if optimized else ()):
            out = Path(tmp) / (name.replace(" ", "_") + ".csv")
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                code = robonova(["plan", *argv, "-o", str(out)])
            if code:
                print(f"{name}: not planned (robonova plan exit {code})", file=sys.stderr)
                continue
            yield name, gait_table.read(out)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    table = plan.plan(params.load_preset("default"))
    wall, cpu = wall_per_sim_second(table)
    print(f"one simulated second: {wall:.3f} s wall, {cpu:.3f} s CPU on one core (target <= 0.5 s; timestep "
          f"{SimParams().timestep * 1000:.1f} ms, the default walk as sent)")
    for name, tab in walks("--optimized" in argv):
        for ideal in (False, True):
            mode = "ideal" if ideal else "sent"
            print(line(name, mode, simulate(tab, ideal=ideal)), flush=True)


if __name__ == "__main__":
    main()
