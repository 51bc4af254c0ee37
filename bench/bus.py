"""Frame rate and timing jitter of `send` against the emulator at real 19200-baud byte timing.

Run by hand:  python bench/bus.py
Prints, for the thesis preset and the default walk: the frame rate chosen, the bus use,
the achieved rate, and how late frames start (mean, 99th percentile, max).
"""

from __future__ import annotations

import time

import numpy as np

from robonova.planners import params, plan
from robonova.robot import calibration
from robonova.servo import protocol as P
from robonova.servo import sender
from robonova.servo.bus import ServoBus
from robonova.servo.emulator import BusEmulator


def run(name: str, steps: int, calib, record: bool = False):
    table = plan.plan(params.load_preset(name).replace(steps=steps))
    fp = sender.plan_frames(table, calib, read=record)
    start = {calib[j].id: int(p) for j, p in zip(calib.ids, calib.to_pulses(list(calib.ids), table.joints[0]))}
    with BusEmulator(ids=sorted(calib.ids.values()), real_timing=True, pulses=start) as em, \
            ServoBus.open(em.path) as bus:
        t0 = time.monotonic()
        res = sender.send(bus, fp, calib, record=record, ramp=False)
        wall = time.monotonic() - t0
        moves = np.array([t for t, f in em.log])
    j = res.jitter()
    achieved = (res.frames - 1) / res.elapsed
    used = len(moves) / (moves[-1] - moves[0]) / P.COMMANDS_PER_S
    print(f"{name:<12} {'record' if record else 'send  '}: table {1 / table.sample_period:5.1f} Hz -> {fp.rate:5.2f} "
          f"frames/s planned ({fp.commands_per_frame} commands/frame, bus use {fp.bus_use:.0%} planned, "
          f"{used:.0%} measured); achieved {achieved:5.2f} frames/s; walk {table.duration:.2f} s took {wall:.2f} s; "
          f"late mean {j['mean_ms']:.2f} ms, p99 {j['p99_ms']:.2f} ms, max {j['max_ms']:.2f} ms")


def main():
    calib = calibration.load("default")
    run("thesis-2016", 2, calib)
    run("default", 2, calib)
    run("default", 2, calib, record=True)


if __name__ == "__main__":
    main()
