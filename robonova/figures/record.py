"""The figure of a send record: desired vs measured positions per servo."""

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
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(11, 1.9 * ((n + 1) // cols) + 1),
                             squeeze=False, constrained_layout=True)
    for ax, j in zip(axes.ravel(), joints):
        mine = [r for r in rows if r["joint"] == j]
        t = np.array([float(r["t"]) for r in mine])
        ax.plot(t, [float(r["desired_rad"]) for r in mine], label="desired")
        read = [r for r in mine if r["measured_rad"] != ""]
        ax.plot([float(r["t"]) for r in read], [float(r["measured_rad"]) for r in read], "o", ms=3,
                label="measured")
        if "predicted_rad" in mine[0]:
            ax.plot(t, [float(r["predicted_rad"]) for r in mine], "--", lw=1, label="servo model")
        flag = " — BEYOND THE BOUND" if j in beyond else ""
        ax.set_title(f"{j} (servo {mine[0]['servo_id']}){flag}", fontsize=9, color="C3" if flag else "black")
        ax.set_ylabel("rad")
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    axes.ravel()[0].legend(fontsize=8)
    title = "desired vs measured (robonova send --record)"
    if beyond:
        title += f"\nbeyond the bound of the servo model: {', '.join(beyond)}"
    fig.suptitle(title, color="C3" if beyond else "black")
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
