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
import os
from pathlib import Path

from ..errors import InvalidInput, RobonovaError, TableError
from ..files import loads_json, read_bytes, read_text, write_text
from .row import SweepResult
from .sweep import SweepSpec, csv_row, header

SCHEMA, VERSION = "robonova-sweep", 3
#: sidecar versions whose rows a resume reads (2: status ``error`` with a prefixed reason)
READS = (2, 3)


def sidecar(path) -> Path:
    return Path(path).with_suffix(".json")


class ResultsFile:
    """The streamed CSV of a sweep (see the module docstring)."""

    def __init__(self, path, spec: SweepSpec):
        self.path, self.spec = Path(path), spec
        self.rows: dict[int, SweepResult] = {}  # point -> its result, as written
        self.resumed = 0

    def open(self) -> ResultsFile:
        """Read the rows a same-fingerprint earlier run left, or start the file over; refuse
        (``InvalidInput``, the files untouched) when the CSV holds finished rows but the sidecar
        that says which sweep made them is missing or damaged."""
        meta, damage = self._sidecar()
        if self.path.exists():
            if damage is not None:
                held = self._finished_rows()
                if held:
                    side = sidecar(self.path)
                    raise InvalidInput(
                        f"-o {self.path}: holds {held} finished row{'s' if held > 1 else ''} but its sidecar {side} "
                        f"{damage}, so which sweep made them is unknown: restore {side.name}, or move {self.path.name} "
                        "away to start over")
            elif meta.get("fingerprint") == self.spec.fingerprint():
                self.rows = self._read_rows()
                self.resumed = len(self.rows)
        if not self.rows:
            write_text(self.path, _line(header(self.spec)))
        else:  # rewrite what was read (a row cut by a kill is dropped), then append
            self._rewrite(complete=False, final_only=True)
        self._write_sidecar(complete=False)
        self._f = open(self.path, "a", newline="", encoding="utf-8")  # noqa: SIM115 - closed in close()
        return self

    def add(self, result: SweepResult) -> None:
        self.rows[int(result.point)] = result
        self._f.write(_line(csv_row(self.spec, result)))
        self._f.flush()

    def close(self) -> None:
        self._f.close()
        complete = len(self.rows) == self.spec.size
        if complete:
            self._rewrite(complete=True)
        self._write_sidecar(complete)

    def done(self) -> set[int]:
        """The points a resumed sweep skips: every row written but those not computed
        (status ``failed``: a worker that died, a worker refused), which it computes again."""
        return {k for k, r in self.rows.items() if r.status.final}

    # --- internals ----------------------------------------------------------------------

    def _sidecar(self) -> tuple[dict, str | None]:
        """(the sidecar, None), or ({}, what is wrong with it)."""
        side = sidecar(self.path)
        if not side.exists():
            return {}, "is missing"
        try:
            # bounded by what this sweep writes there (its axes' values are listed: a long axis
            # makes it megabytes), not a fixed 1 MiB that refused a long sweep's own sidecar
            limit = max(2**20, 2 * len(self._sidecar_text(False)))
            meta = loads_json(read_text(side, limit=limit, error=lambda p, r: TableError(p, r)), str(side))
        except RobonovaError as e:
            return {}, f"is damaged ({e})"
        if not isinstance(meta, dict) or meta.get("schema") != SCHEMA or meta.get("version") not in READS:
            return {}, f"is not a robonova-sweep sidecar of version {' or '.join(map(str, READS))}"
        if not isinstance(meta.get("fingerprint"), str):
            return {}, "has no fingerprint"
        return meta, None

    def _lines(self) -> list[str]:
        """The finished lines of the CSV after its header (each ends with a newline: a last line
        cut short by a kill, even inside a quoted cell, is not one). The sidecar says they are
        this sweep's, and each row is checked against its point (``_read_rows``): a line that is
        not UTF-8 text (a bad byte, the NUL bytes a power cut leaves where the last rows should
        be) is left out and its point computed again, a damaged header is written again, the
        other rows kept. A CSV that cannot be read is refused (``InvalidInput``, the files
        untouched), never started over."""
        data = read_bytes(self.path, error=lambda p, r: self._refuse(f"it cannot be read ({r})", count=False))
        lines = []
        for raw in data.split(b"\n")[:-1]:  # the piece after the last newline is not finished
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError:
                continue
            if "\x00" not in line:
                lines.append(line)
        return lines[1:] if lines and lines[0] == _line(header(self.spec))[:-1] else lines

    def _refuse(self, why: str, count: bool = True) -> InvalidInput:
        held = self._finished_rows() if count else 0
        rows = f"holds {held} finished row{'s' if held > 1 else ''} but " if held else ""
        return InvalidInput(f"-o {self.path}: {rows}{why} (its sidecar {sidecar(self.path).name} is this sweep's), "
                            f"so which rows are finished is unknown: restore it, or move {self.path.name} away to start over")

    def _finished_rows(self) -> int:
        """How many rows the CSV holds beyond its first line (without a sidecar they may be any
        sweep's, with any columns: none is discarded); a file that is not text counts as one."""
        try:
            text = read_text(self.path, error=lambda p, r: TableError(p, r))
        except TableError:
            return 1
        return sum(1 for line in text.split("\n")[1:] if line.strip())

    def _read_rows(self) -> dict[int, SweepResult]:
        spec = self.spec
        axes = [a.name for a in spec.axes]
        out = {}
        for line in self._lines():
            row = _cells(line)
            # a grid index has at most 10 digits (--max-points <= 10**9): a longer one is damage,
            # and int() of 4300 digits or more is a ValueError of its own
            if (row is None or not row or not row[0].isascii() or not row[0].isdigit() or len(row[0]) > 12
                    or int(row[0]) >= spec.size):
                continue
            try:
                r = SweepResult.from_csv(row, axes, spec.point(int(row[0])))
            except ValueError:
                continue  # damaged: its point is computed again
            out[r.point] = r
        return out

    def _rewrite(self, complete: bool, final_only: bool = False) -> None:
        """The CSV written again from ``rows``; ``final_only``: without the ``failed`` rows (a
        resume computes them again and appends their new rows: one row per point, even if it is
        interrupted before ``close``)."""
        keep = [k for k in sorted(self.rows) if not final_only or self.rows[k].status.final]
        text = _line(header(self.spec)) + "".join(_line(csv_row(self.spec, self.rows[k])) for k in keep)
        write_text(self.path, text)

    def _write_sidecar(self, complete: bool) -> None:
        write_text(sidecar(self.path), self._sidecar_text(complete))

    def _sidecar_text(self, complete: bool) -> str:
        spec = self.spec
        meta = {"schema": SCHEMA, "version": VERSION, "fingerprint": spec.fingerprint(), "points": spec.size,
                "written": len(self.rows), "complete": complete, "base": spec.base,
                "axes": {a.name: list(a.values) for a in spec.axes}, "thresholds": spec.thresholds.as_dict(),
                "optimize": spec.optimize, "simulate_runs": spec.simulate_runs, "seed": spec.seed,
                "columns": header(spec), "pid": os.getpid()}
        return json.dumps(meta, indent=2, allow_nan=False) + "\n"


def _cells(line: str) -> list[str] | None:
    """The cells of one CSV line, or None if it is not one whole row (an open quote)."""
    try:
        rows = list(csv.reader([line], strict=True))
    except csv.Error:
        return None
    return rows[0] if len(rows) == 1 else None


def _line(row) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(row)
    return buf.getvalue()
