"""The figure of a send record: desired vs measured positions per servo.

``send --record`` reads the servos back in turn, ``--read-per-frame`` of them a frame (one by
default, in the bus time the frame leaves: docs/servo-protocol.md), so each joint has one
measured point every (moving servos / reads per frame) frames: about one a second at 20
frames/s with ten moving servos and one read every other frame. Every measured point is drawn
(a marker each, not joined: nothing was measured between them), and the title says how often
each joint was read; ``--read-per-frame N`` reads more (and may slow the walk's rate).
"""

from __future__ import annotations

import numpy as np

from ..servo.record import read_record
from .base import pyplot, save


def plot_record(path, out) -> list[str]:
    """Draw the record; returns the joints whose read-back departs beyond the record's bound
    from the servo model's prediction (named in the figure too)."""
    rows = read_record(path)
    beyond = departed(rows)
    joints = sorted({r["joint"] for r in rows}, key=lambda j: rows.index(next(r for r in rows if r["joint"] == j)))
    plt = pyplot()
    n = len(joints)
    cols = 2 if n > 1 else 1
    nrows = (n + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(11, 1.9 * nrows + 1.2), squeeze=False, sharex=True,
                             constrained_layout=True)
    intervals, counts = [], []
    for ax, j in zip(axes.ravel(), joints):
        mine = [r for r in rows if r["joint"] == j]
        t = np.array([float(r["t"]) for r in mine])
        ax.plot(t, [float(r["desired_rad"]) for r in mine], label="desired", lw=1.2)
        read = [r for r in mine if r["measured_rad"] != ""]
        tm = np.array([float(r["t"]) for r in read])
        # markers only: a line between readings a second apart would draw motion nobody measured
        ax.plot(tm, [float(r["measured_rad"]) for r in read], "o", ms=4, label="measured")
        if "predicted_rad" in mine[0]:
            ax.plot(t, [float(r["predicted_rad"]) for r in mine], "--", lw=1, label="servo model")
        counts.append(len(read))
        if len(tm) > 1:
            intervals.append(float(np.median(np.diff(tm))))
        flag = " — BEYOND THE BOUND" if j in beyond else ""
        ax.set_title(f"{j} (servo {mine[0]['servo_id']}): {len(read)} measured{flag}", fontsize=9,
                     color="C3" if flag else "black")
        ax.set_ylabel("angle [rad]")
        ax.grid(alpha=0.3)
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.set_visible(False)
        elif k + cols >= n:  # the lowest axes of each column
            ax.set_xlabel("t [s] (the table's time)")
            ax.xaxis.set_tick_params(labelbottom=True)
    axes.ravel()[0].legend(fontsize=8)
    every = f", one every {np.median(intervals):.2f} s per joint" if intervals else ""
    title = (f"desired vs measured (robonova send --record): {sum(counts)} readings{every}\n"
             "(the servos are read back in turn, --read-per-frame N of them a frame)")
    if beyond:
        title += f"\nbeyond the bound of the servo model: {', '.join(beyond)}"
    fig.suptitle(title, fontsize=10, color="C3" if beyond else "black")
    save(fig, out)
    plt.close(fig)
    return beyond


def departed(rows) -> list[str]:
    """Joints whose measured positions depart from ``predicted_rad`` beyond ``departure_bound_rad``."""
    out = []
    for r in rows:
        if r.get("predicted_rad") and r["measured_rad"] != "" and r["joint"] not in out:
            if abs(float(r["measured_rad"]) - float(r["predicted_rad"])) > float(r["departure_bound_rad"]):
                out.append(r["joint"])
    return out
