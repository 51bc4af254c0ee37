"""Heat map of a sweep's margin over its first two swept parameters (or a curve over one)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import TableError
from .base import pyplot, save

COLUMN = {"zmp": "zmp_margin", "joint_limit": "joint_limit_margin", "singular": "singular_margin"}
UNIT = {"zmp": ("mm", 1000.0), "joint_limit": ("rad", 1.0), "singular": ("m/rad", 1.0)}


def plot_sweep(path, out, margin: str = "zmp"):
    header, rows = read_sweep(path, margin)
    params = header[1:header.index("status")]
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


def read_sweep(path, margin: str = "zmp") -> tuple[list[str], list[dict[str, str]]]:
    """(header, rows as {column: cell}) of a sweep's CSV, every cell the figure uses checked:
    ``TableError`` names the file, the line and the column of the first bad one."""
    from ..evaluation.sweep import MAX_AXIS
    from ..files import read_csv

    rows = read_csv(path, error=lambda p, reason, line=None: TableError(p, reason, line=line), max_rows=MAX_AXIS + 1)
    if not rows or not rows[0] or rows[0][0] != "point":
        raise TableError(path, "not a sweep's results (the first column must be point)", line=1)
    header = rows[0]
    col = COLUMN.get(margin)
    if col is None:
        raise TableError(path, f"no margin {margin!r}; one of {', '.join(COLUMN)}")
    for need in ("status", col):
        if need not in header:
            raise TableError(path, f"no {need} column (is it a sweep's results?)", line=1)
    params = header[1:header.index("status")]
    if not params:
        raise TableError(path, "no swept parameter columns", line=1)
    if len(rows) < 2:
        raise TableError(path, "no sweep results", line=2)
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise TableError(path, f"{len(row)} cells, expected {len(header)}", line=line)
        r = dict(zip(header, row))
        for c in (*params, col):
            if c == col and r[c] == "":
                continue  # a point that could not be planned
            try:
                v = float(r[c])
            except ValueError:
                raise TableError(path, f"{r[c]!r} is not a number", line=line, column=c) from None
            if not math.isfinite(v):
                raise TableError(path, f"{r[c]!r} is not a finite number", line=line, column=c)
        out.append(r)
    return header, out


def _edges(v):
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else np.array([v[0] * 0.95, v[0] * 1.05])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
