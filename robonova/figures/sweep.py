"""Heat map of a sweep's margin over its first two swept parameters (or a curve over one).

``margin="walked"``: the share of a ``sweep --simulate-runs N`` point's robustness runs that
walked (0 .. 1), where a walk holds up; a point planned but not simulated, or not planned,
is grey. Over further swept axes each cell shows the worst (smallest) value.
"""

from __future__ import annotations

import math

import numpy as np

from .. import optional
from ..errors import RobonovaError, TableError
from ..files import loads_json, read_csv, read_text
from ..planners import params as gp
from ..sweeps.sweep import MAX_AXIS
from .base import pyplot, save

COLUMN = {"zmp": "zmp_margin", "joint_limit": "joint_limit_margin", "singular": "singular_margin", "walked": "walked"}
UNIT = {"zmp": ("mm", 1000.0), "joint_limit": ("rad", 1.0), "singular": ("m/rad", 1.0), "walked": ("share", 1.0)}
MARGINS = tuple(COLUMN)


def plot_sweep(path, out, margin: str = "zmp"):
    header, rows = read_sweep(path, margin)
    params = header[1:header.index("status")]
    col = COLUMN[margin]
    unit, scale = UNIT[margin]
    if col not in header:
        raise TableError(path, f"no {col} column: not a sweep of this robonova")
    try:
        value = np.array([float(r[col]) * scale if r[col] else np.nan for r in rows])
    except (TypeError, ValueError) as e:
        raise TableError(path, f"a {col} value is not a number ({e})") from None
    walked = margin == "walked"
    if walked and not np.isfinite(value).any():
        raise TableError(path, "no point has a walked share: make the sweep with --simulate-runs N")
    label = "share of the robustness runs that walked" if walked else f"{margin} margin [{unit}]"
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    if len(params) == 1:
        x = np.array([float(r[params[0]]) for r in rows])
        ax.plot(x, value, "o-")
        ax.axhline(0, color="k", lw=0.8)
        if walked:
            ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(axis_label(params[0]))
        ax.set_ylabel(label)
    else:
        xs = sorted({float(r[params[0]]) for r in rows})
        ys = sorted({float(r[params[1]]) for r in rows})
        Z = np.full((len(ys), len(xs)), np.nan)
        for r, v in zip(rows, value):
            i, j = ys.index(float(r[params[1]])), xs.index(float(r[params[0]]))
            Z[i, j] = v if np.isnan(Z[i, j]) else min(Z[i, j], v)  # worst over further axes
        cmap, norm = colour_scale(Z, walked)
        im = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(Z), cmap=cmap, norm=norm, shading="flat")
        grey = "not simulated" if walked else "not planned"
        side = "" if walked or not np.isfinite(Z).any() else (
            " (every point below 0)" if np.nanmax(Z) <= 0 else " (every point above 0)" if np.nanmin(Z) >= 0 else "")
        fig.colorbar(im, ax=ax, label=f"{'worst ' if walked else 'min '}{label}{side} (grey: {grey})")
        ax.set_facecolor("0.8")
        for x, y, z in zip(xs_cells(xs, ys), ys_cells(xs, ys), Z.ravel()):
            colour = "black" if np.isnan(z) else text_colour(im.cmap(im.norm(z)))
            ax.text(x, y, "x" if np.isnan(z) else f"{z:.0%}" if walked else f"{z:.3g}",
                    ha="center", va="center", fontsize=7, color=colour)
        ax.set_xlabel(axis_label(params[0]))
        ax.set_ylabel(axis_label(params[1]))
    if walked:
        n = _simulate_runs(path)
        ax.set_title(f"sweep: share of the {f'{n} ' if n else ''}robustness runs per point that walked")
    else:
        ax.set_title(f"sweep: {margin} margin")
    save(fig, out)
    plt.close(fig)
    return out


def axis_label(name: str) -> str:
    """A swept parameter's axis label with its unit: ``step_length [m]``."""

    info = gp.INFO.get(name)
    unit = getattr(info, "unit", "") if info is not None else ""
    return f"{name} [{unit}]" if unit and unit != "side" else name


def colour_scale(Z, walked: bool):
    """The map's (colormap, norm): a share that walked from 0 (red) to 1 (green). A margin: red
    below 0, green above, yellow at 0, each side scaled to its own values; a sweep whose every
    margin is on one side of 0 gets that side's colours only, from its smallest value to its
    largest (all red but one shade would hide which of its points fail least; deep red is the
    worst)."""
    colormaps = optional.load("matplotlib").colormaps
    ListedColormap = optional.load("matplotlib.colors").ListedColormap
    Normalize = optional.load("matplotlib.colors").Normalize
    TwoSlopeNorm = optional.load("matplotlib.colors").TwoSlopeNorm

    cmap = colormaps["RdYlGn"]
    if walked:
        return cmap, Normalize(0.0, 1.0)
    finite = Z[np.isfinite(Z)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (-1.0, 1.0)
    if lo < 0 < hi:
        return cmap, TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
    if hi == lo:  # one value: its side's middle shade
        lo, hi = lo - max(abs(lo) * 0.01, 1e-9), hi + max(abs(hi) * 0.01, 1e-9)
    part = (0.0, 0.42) if hi <= 0 else (0.58, 1.0)
    return ListedColormap(cmap(np.linspace(*part, 256)), name="RdYlGn-part"), Normalize(lo, hi)


def text_colour(rgba) -> str:
    """White on a dark cell, black on a light one (the cell's relative luminance, WCAG)."""
    def linear(c):
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (linear(float(c)) for c in rgba[:3])
    luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b
    # black and white contrast equally at L = 0.179
    return "white" if luminance < 0.179 else "black"


def _simulate_runs(path) -> int | None:
    """``--simulate-runs`` of the sweep, from its sidecar (None: no readable sidecar)."""
    from pathlib import Path


    try:
        n = loads_json(read_text(Path(path).with_suffix(".json"), limit=2**20)).get("simulate_runs")
    except (RobonovaError, AttributeError):
        return None
    return n if isinstance(n, int) and n > 0 else None


def xs_cells(xs, ys):
    return [x for _ in ys for x in xs]


def ys_cells(xs, ys):
    return [y for y in ys for _ in xs]


def read_sweep(path, margin: str = "zmp") -> tuple[list[str], list[dict[str, str]]]:
    """(header, rows as {column: cell}) of a sweep's CSV, every cell the figure uses checked:
    ``TableError`` names the file, the line and the column of the first bad one."""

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
