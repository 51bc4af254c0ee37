"""A sweep's results file: rows streamed as points finish, resumable, in grid order at the end.

``sweep.csv`` gets its header first, then one row per point as it finishes (each row carries
its grid index, ``point``); ``sweep.json`` beside it records the sweep's fingerprint (what
determines the results) and whether it is complete. A sweep interrupted and re-run with the
same arguments and ``-o`` reads the rows already there and skips those points; one re-run
with other arguments starts the file over. When every point is in, the file is rewritten in
grid order (atomically) and the sidecar marks it complete. docs/schemas.md, "Sweeps".
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

from ..errors import TableError
from ..files import read_text, write_text
from .sweep import SweepSpec, csv_row, header

SCHEMA, VERSION = "robonova-sweep", 2


def sidecar(path) -> Path:
    return Path(path).with_suffix(".json")


class ResultsFile:
    """The streamed CSV of a sweep (see the module docstring)."""

    def __init__(self, path, spec: SweepSpec):
        self.path, self.spec = Path(path), spec
        self.rows: dict[int, list[str]] = {}  # point -> the row as written
        self.resumed = 0

    def open(self) -> ResultsFile:
        """Read the rows a same-fingerprint earlier run left, or start the file over."""
        meta = self._sidecar()
        if meta.get("fingerprint") == self.spec.fingerprint() and self.path.exists():
            try:
                self.rows = self._read_rows()
            except TableError:  # damaged past reading (binary, not UTF-8): its points are computed again
                self.rows = {}
            self.resumed = len(self.rows)
        if not self.rows:
            write_text(self.path, _line(header(self.spec)))
        else:  # rewrite what was read (a row cut by a kill is dropped), then append
            self._rewrite(complete=False)
        self._write_sidecar(complete=False)
        self._f = open(self.path, "a", newline="", encoding="utf-8")  # noqa: SIM115 - closed in close()
        return self

    def add(self, result: dict) -> None:
        row = [str(c) for c in csv_row(self.spec, result)]
        self.rows[int(result["point"])] = row
        self._f.write(_line(row))
        self._f.flush()

    def close(self) -> None:
        self._f.close()
        complete = len(self.rows) == self.spec.size
        if complete:
            self._rewrite(complete=True)
        self._write_sidecar(complete)

    def done(self) -> set[int]:
        """The points a resumed sweep skips: every row written but those whose computation
        failed (``failed: …``: a worker that died, a worker refused), which it computes again."""
        return {k for k, row in self.rows.items() if not row[-1].startswith("failed:")}

    # --- internals ----------------------------------------------------------------------

    def _sidecar(self) -> dict:
        side = sidecar(self.path)
        if not side.exists():
            return {}
        try:
            meta = json.loads(read_text(side, limit=2**20, error=lambda p, r: TableError(p, r)))
        except (TableError, ValueError):
            return {}
        return meta if isinstance(meta, dict) and meta.get("schema") == SCHEMA else {}

    def _read_rows(self) -> dict[int, list[str]]:
        text = read_text(self.path, error=lambda p, r: TableError(p, r))
        rows = list(csv.reader(io.StringIO(text)))
        if not rows or rows[0] != header(self.spec):
            return {}
        out = {}
        for row in rows[1:]:
            if self._row_ok(row):
                out[int(row[0])] = row
            # else: a row cut short by an interruption, or damaged: its point is computed again
        return out

    def _row_ok(self, row: list[str]) -> bool:
        """Whether ``row`` is one this sweep wrote: its grid index, that point's parameters, a
        status and numbers where numbers go."""
        spec = self.spec
        cols = header(spec)
        if len(row) != len(cols) or not row[0].isascii() or not row[0].isdigit() or int(row[0]) >= spec.size:
            return False
        point = spec.point(int(row[0]))
        if row[1:1 + len(spec.axes)] != [str(point[a.name]) for a in spec.axes]:
            return False
        cell = dict(zip(cols, row))
        if cell["status"] not in ("pass", "fail", "error") or cell["bus_fits"] not in ("", "true", "false"):
            return False
        for c in ("zmp_margin", "joint_limit_margin", "singular_margin", "peak_joint_speed", "peak_torque_ratio",
                  "walked", "walked_flat"):
            if cell[c] == "":
                continue
            try:
                if not math.isfinite(float(cell[c])):
                    return False
            except ValueError:
                return False
        return True

    def _rewrite(self, complete: bool) -> None:
        text = _line(header(self.spec)) + "".join(_line(self.rows[k]) for k in sorted(self.rows))
        write_text(self.path, text)

    def _write_sidecar(self, complete: bool) -> None:
        spec = self.spec
        meta = {"schema": SCHEMA, "version": VERSION, "fingerprint": spec.fingerprint(), "points": spec.size,
                "written": len(self.rows), "complete": complete, "base": spec.base,
                "axes": {a.name: list(a.values) for a in spec.axes}, "thresholds": spec.thresholds.as_dict(),
                "optimize": spec.optimize, "simulate_runs": spec.simulate_runs, "seed": spec.seed,
                "columns": header(spec), "pid": os.getpid()}
        write_text(sidecar(self.path), json.dumps(meta, indent=2, allow_nan=False) + "\n")


def _line(row) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(row)
    return buf.getvalue()
