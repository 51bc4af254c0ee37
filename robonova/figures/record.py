"""The figure of a send record: desired vs measured positions per servo."""

from __future__ import annotations

import numpy as np

from ..servo.record import read_record
from .base import pyplot, save


def plot_record(path, out):
    rows = read_record(path)
    joints = sorted({r["joint"] for r in rows}, key=lambda j: rows.index(next(r for r in rows if r["joint"] == j)))
    plt = pyplot()
    n = len(joints)
    cols = 2 if n > 1 else 1
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(11, 1.9 * ((n + 1) // cols) + 1),
                             squeeze=False, constrained_layout=True)
    for ax, j in zip(axes.ravel(), joints):
        mine = [r for r in rows if r["joint"] == j]
        t = np.array([float(r["t"]) for r in mine])
        ax.plot(t, [float(r["desired_rad"]) for r in mine], label="desired")
        read = [r for r in mine if r["measured_rad"] != ""]
        ax.plot([float(r["t"]) for r in read], [float(r["measured_rad"]) for r in read], "o", ms=3,
                label="measured")
        ax.set_title(f"{j} (servo {mine[0]['servo_id']})", fontsize=9)
        ax.set_ylabel("rad")
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    axes.ravel()[0].legend(fontsize=8)
    fig.suptitle("desired vs measured (robonova send --record)")
    save(fig, out)
    plt.close(fig)
