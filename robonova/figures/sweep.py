"""Heat map of a sweep's margin over its first two swept parameters (or a curve over one)."""

from __future__ import annotations

import csv

import numpy as np

from ..errors import TableError
from .base import pyplot, save

COLUMN = {"zmp": "zmp_margin", "joint_limit": "joint_limit_margin", "singular": "singular_margin"}
UNIT = {"zmp": ("mm", 1000.0), "joint_limit": ("rad", 1.0), "singular": ("m/rad", 1.0)}


def plot_sweep(path, out, margin: str = "zmp"):
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise TableError(path, "no sweep results")
    header = list(rows[0])
    params = header[1:header.index("status")]
    if not params:
        raise TableError(path, "no swept parameter columns", line=1)
    col = COLUMN[margin]
    unit, scale = UNIT[margin]
    value = np.array([float(r[col]) * scale if r[col] else np.nan for r in rows])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    if len(params) == 1:
        x = np.array([float(r[params[0]]) for r in rows])
        ax.plot(x, value, "o-")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xlabel(params[0])
        ax.set_ylabel(f"{margin} margin [{unit}]")
    else:
        xs = sorted({float(r[params[0]]) for r in rows})
        ys = sorted({float(r[params[1]]) for r in rows})
        Z = np.full((len(ys), len(xs)), np.nan)
        for r, v in zip(rows, value):
            i, j = ys.index(float(r[params[1]])), xs.index(float(r[params[0]]))
            Z[i, j] = v if np.isnan(Z[i, j]) else min(Z[i, j], v)  # worst over further axes
        lim = np.nanmax(np.abs(Z)) if np.isfinite(Z).any() else 1.0
        im = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(Z), cmap="RdYlGn", vmin=-lim, vmax=lim,
                           shading="flat")
        fig.colorbar(im, ax=ax, label=f"min {margin} margin [{unit}] (grey: not planned)")
        ax.set_facecolor("0.8")
        for r, v in zip(rows, value):
            ax.text(float(r[params[0]]), float(r[params[1]]), "x" if np.isnan(v) else f"{v:.3g}",
                    ha="center", va="center", fontsize=7)
        ax.set_xlabel(params[0])
        ax.set_ylabel(params[1])
    ax.set_title(f"sweep: {margin} margin")
    save(fig, out)
    plt.close(fig)
    return out


def _edges(v):
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else np.array([v[0] * 0.95, v[0] * 1.05])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
