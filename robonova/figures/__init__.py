"""Figures (matplotlib, no display needed): a gait table, a sweep's heat map, a send record.

``plot_file`` draws whichever of the three a CSV file is, told apart by its header: a gait
table's columns (``robonova.table.COLUMNS``), a send record's (``robonova.servo.record``) or a
sweep's (first column ``point``).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ..errors import TableError
from ..files import MAX_READ, read_text
from ..servo.record import COLUMNS as RECORD_COLUMNS
from ..servo.record import PREDICTED_COLUMNS
from ..table import read
from .base import FORMATS, check_output, pyplot, save
from .gait import plot_gait, support_outlines
from .record import plot_record
from .sweep import plot_sweep

__all__ = ["FORMATS", "check_output", "kind_of", "plot_file", "plot_gait", "plot_record", "plot_sweep",
           "pyplot", "save", "support_outlines"]


def kind_of(path) -> str:
    """"gait", "record" or "sweep": which figure the CSV file at ``path`` is for."""

    text = read_text(path, MAX_READ, error=lambda p, reason: TableError(p, reason))
    try:
        header = next(csv.reader(io.StringIO(text[:text.find("\n") + 1 or None])), [])
    except csv.Error as e:
        raise TableError(path, f"not a CSV file ({e})", line=1) from None
    if tuple(header) in (RECORD_COLUMNS, PREDICTED_COLUMNS):
        return "record"
    if header and header[0] == "point":
        return "sweep"
    return "gait"


def plot_file(path, out, robot=None, margin: str = "zmp") -> tuple[str, Path]:
    """Draw the figure of the CSV file ``path`` into ``out``; returns (kind, out).

    ``robot`` (a ``Robot``) is needed for a gait table; ``margin`` names the sweep's map.
    """
    out = check_output(out)
    kind = kind_of(path)
    if kind == "record":
        plot_record(path, out)
    elif kind == "sweep":
        plot_sweep(path, out, margin)
    else:
        table = read(path, model_hash=robot.hash, require_meta=False)
        plot_gait(table, out, robot, title=Path(path).name)
    return kind, out
