"""One grid point's result: a typed value with a status, and its CSV and JSON forms.

docs/schemas.md, "Sweeps", defines the columns and the statuses. A row read back from a CSV
(a resumed sweep) is the same value as the one computed, as far as the CSV holds it: the
margins to their 6 significant digits, the failed checks by name. Rows of version 2 files
(status ``error`` and a ``reason`` prefixed ``invalid: ``, ``failed: ``, …) read as the
status the prefix names, so a resume keeps them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class Status(str, Enum):
    """What became of a grid point."""

    PASS = "pass"  # planned, every check passed
    FAIL = "fail"  # planned, a check failed
    INVALID = "invalid"  # its parameters are out of range
    UNREACHABLE = "unreachable"  # a leg cannot reach a planned sole pose
    NOT_OPTIMISED = "not optimised"  # the optimiser failed
    NOT_PLANNED = "not planned"  # another robonova error
    FAILED = "failed"  # not computed: it raised something else, its worker died or was refused

    @property
    def planned(self) -> bool:
        return self in (Status.PASS, Status.FAIL)

    @property
    def final(self) -> bool:
        """Whether a resumed sweep keeps it (every status but ``failed``, which it computes again)."""
        return self is not Status.FAILED

    def __str__(self) -> str:
        return self.value


#: the columns of a row after the grid index and the axes
RESULT_COLUMNS = ("status", "zmp_margin", "joint_limit_margin", "singular_margin", "peak_joint_speed",
                  "peak_torque_ratio", "bus_fits", "walked", "walked_flat", "worst_run", "failed_checks", "reason")
#: result margin key -> CSV column
MARGIN_COLUMNS = {"zmp": "zmp_margin", "joint_limit": "joint_limit_margin", "singular": "singular_margin",
                  "peak_joint_speed": "peak_joint_speed", "peak_torque_ratio": "peak_torque_ratio"}
#: version 2 rows: status ``error`` and this prefix in ``reason``
_LEGACY = {f"{s.value}: ": s for s in Status if not s.planned}


@dataclass(frozen=True)
class SweepResult:
    """The result of grid point ``point`` (its ``params``: the swept values)."""

    point: int
    params: dict
    status: Status
    reason: str | None = None  # why it was not planned or not computed
    margins: dict | None = None  # MARGIN_COLUMNS' keys, SI (planned points)
    bus_fits: bool | None = None
    failures: tuple = ()  # the failed checks, as `robonova check` gives them ({"check": name, ...})
    simulation: dict | None = None  # with --simulate-runs: runs, share_walked, share_flat, worst_run, worst, failed_runs

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))

    # --- JSON ---------------------------------------------------------------------------

    def as_dict(self) -> dict:
        """The JSON form (``sweep --json``'s ``results``)."""
        d: dict = {"point": self.point, "params": dict(self.params), "status": self.status.value, "reason": self.reason}
        if self.margins is not None:
            d.update(margins=dict(self.margins), bus_fits=self.bus_fits, failures=[dict(f) for f in self.failures])
        if self.simulation is not None:
            d["simulation"] = dict(self.simulation)
        return d

    # --- CSV ----------------------------------------------------------------------------

    def csv_row(self, axes) -> list[str]:
        """The CSV form: ``point``, one cell per axis (``axes``: their names), ``RESULT_COLUMNS``."""
        m = self.margins or {}
        s = self.simulation or {}

        def cell(k):
            return "" if m.get(k) is None else f"{m[k]:.6g}"

        return [str(self.point), *[str(self.params[a]) for a in axes], self.status.value,
                *[cell(k) for k in MARGIN_COLUMNS],
                "" if self.bus_fits is None else str(bool(self.bus_fits)).lower(),
                "" if not s else f"{s['share_walked']:.4g}", "" if not s else f"{s['share_flat']:.4g}",
                "" if not s else f"{s['worst_run']}: {s['worst']}",
                " ".join(sorted({f["check"] for f in self.failures})), _one_line(self.reason or "")]

    @classmethod
    def from_csv(cls, row: list[str], axes, values: dict) -> SweepResult:
        """The result a CSV row holds (``axes``: the axes' names; ``values``: that point's
        parameters, which the row must repeat); ``ValueError`` if it is not a row a sweep wrote."""
        cols = ["point", *axes, *RESULT_COLUMNS]
        if len(row) != len(cols) or not row[0].isascii() or not row[0].isdigit():
            raise ValueError("not a sweep row")
        if row[1:1 + len(axes)] != [str(values[a]) for a in axes]:
            raise ValueError("not this point's parameters")
        c = dict(zip(cols, row))
        reason = c["reason"] or None
        if c["status"] == "error":  # version 2
            prefix = next((p for p in _LEGACY if (reason or "").startswith(p)), None)
            if prefix is None:
                raise ValueError(f"an error row without a known reason: {reason!r}")
            status, reason = _LEGACY[prefix], reason[len(prefix):] if reason else reason
        else:
            status = Status(c["status"])  # ValueError if it is none
        margins = {k: _number(c[col]) for k, col in MARGIN_COLUMNS.items()}
        if status.planned:
            # a torque ratio is empty past the speed where a servo has no torque left (no ratio exists)
            if any(v is None for k, v in margins.items() if k != "peak_torque_ratio") \
                    or c["bus_fits"] not in ("true", "false"):
                raise ValueError("a planned point without its margins")
        elif any(v is not None for v in margins.values()) or c["bus_fits"]:
            raise ValueError("margins of a point not planned")
        simulation = None
        if c["walked"] or c["walked_flat"] or c["worst_run"]:
            run, sep, worst = c["worst_run"].partition(": ")
            walked, flat = _number(c["walked"]), _number(c["walked_flat"])
            if not sep or not run.isascii() or not run.isdigit() or walked is None or flat is None:
                raise ValueError("a damaged simulation")
            simulation = {"share_walked": walked, "share_flat": flat, "worst_run": int(run), "worst": worst}
        return cls(int(row[0]), dict(values), status, reason, margins if status.planned else None,
                   None if not status.planned else c["bus_fits"] == "true",
                   tuple({"check": name} for name in c["failed_checks"].split()), simulation)


def _number(cell: str) -> float | None:
    if cell == "":
        return None
    if len(cell) > 40:
        raise ValueError("not a figure")
    v = float(cell)
    if not math.isfinite(v):
        raise ValueError("not finite")
    return v


def _one_line(text: str) -> str:
    """A reason on one line: a finished row is exactly one line of the file (docs/schemas.md)."""
    return " ".join(text.splitlines()) if ("\n" in text or "\r" in text) else text


def counts(results) -> dict[str, int]:
    """``{"pass": n, "fail": n, "error": n}``: ``error`` counts every point not planned or not computed."""
    out = {"pass": 0, "fail": 0, "error": 0}
    for r in results:
        key = r.status.value if r.status.planned else "error"
        out[key] += 1
    return out


__all__ = ["MARGIN_COLUMNS", "RESULT_COLUMNS", "Status", "SweepResult", "counts"]
