"""The figure of a gait table (like the thesis's figures 5.2-5.6 and 5.8): task trajectories,
leg joints, and the ground plane with the CoM, the ZMP and the support polygons."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..dynamics.support import distinct_polygons
from ..joints import LEG as LEG_JOINTS
from ..table import GaitTable
from .base import check_output, pyplot, save


def support_outlines(robot, table: GaitTable):
    """(phase, closed outline (K, 2)) of every distinct footprint and support polygon; not those of
    the samples where a sole slides on the ground (a turning step's scissor: one per sample)."""
    rest = np.ones(len(table), dtype=bool)
    for sole in (table.l_sole, table.r_sole):
        on = sole[:, 2] == 0
        moves = np.r_[False, np.any(np.abs(np.diff(sole[:, :2], axis=0)) > 1e-9, axis=1)]
        rest &= ~(on & (moves | np.r_[moves[1:], False]))
    rest[[0, -1]] = True
    yaw = table.base_yaw
    hulls, phases, _ = distinct_polygons(table.phase[rest], table.l_sole[rest, :2], table.r_sole[rest, :2],
                                         robot.sole_rectangle("left"), robot.sole_rectangle("right"), yaw[rest])
    return [(ph, np.vstack([h, h[:1]])) for h, ph in zip(hulls, phases)]


def plot_gait(table: GaitTable, path, robot, title: str | None = None) -> Path:
    path = check_output(path)
    plt = pyplot()
    fig = plt.figure(figsize=(13, 11), constrained_layout=True)
    gs = fig.add_gridspec(3, 3)
    t = table.t
    for k, axis in enumerate("xyz"):
        ax = fig.add_subplot(gs[k, 0])
        ax.plot(t, table.base[:, k], label="torso")
        ax.plot(t, table.l_sole[:, k], label="left sole")
        ax.plot(t, table.r_sole[:, k], label="right sole")
        ax.plot(t, table.com[:, k], "--", label="CoM", lw=1)
        if k < 2:
            ax.plot(t, table.zmp[:, k], ":", label="ZMP", lw=1)
        ax.set_ylabel(f"{axis} [m]")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
            ax.set_title("task trajectories (world)")
    if np.any(table.base_yaw != 0):  # a walk that turns: its yaw beside the heights
        twin = ax.twinx()
        twin.plot(t, np.degrees(table.base_yaw), color="tab:purple", lw=1, label="yaw (torso and soles)")
        twin.set_ylabel("yaw [°]", color="tab:purple")
        twin.legend(fontsize=7, loc="center right")
    ax.set_xlabel("t [s]")
    for k, (side, p) in enumerate((("left", "l"), ("right", "r"))):
        ax = fig.add_subplot(gs[k, 1:])
        for j in LEG_JOINTS:
            ax.plot(t, table.joint(f"{p}_{j}"), label=j)
        ax.set_ylabel(f"{side} leg [rad]")
        ax.grid(alpha=0.3)
        # beside the axes, not over them: the knee's and the ankle's peaks stay visible
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0.0)
    ax.set_xlabel("t [s]")
    ax = fig.add_subplot(gs[2, 1:])
    for phase, outline in support_outlines(robot, table):
        style = dict(color="0.6", lw=0.8, ls="--") if phase == "double" else dict(color="tab:green", lw=1)
        ax.plot(outline[:, 0], outline[:, 1], **style)
    ax.plot(table.com[:, 0], table.com[:, 1], label="CoM (ground projection)")
    ax.plot(table.zmp[:, 0], table.zmp[:, 1], label="ZMP")
    ax.plot([], [], color="tab:green", label="footprints (single support)")
    ax.plot([], [], color="0.6", ls="--", label="support polygons (double support)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0.0)
    zm = None if table.summary is None else table.summary.min_zmp_margin.value
    ax.set_title("ground plane" + (f": min ZMP margin {zm * 1000:.1f} mm" if zm is not None else ""))
    fig.suptitle(title or "gait table")
    save(fig, path)
    plt.close(fig)
    return path
