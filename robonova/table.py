"""The gait table: the contract between planner, checker, preview, optimiser and servo sender.

``walk.csv`` holds one row per sample at a uniform sample period: time, phase, the torso, the
soles, CoM and ZMP (world frame, SI), the 18 planned joints and their 18 servo targets (the
planned angles plus each servo's sag under the planned torque, docs/torque.md, "Servo sag");
``walk.json`` beside it the format, the parameters, the hashes of the URDF and the robot data,
and the table's ``Report`` (``robonova.verdict.report``). What a table is judged on is what it
commands (``robonova.verdict.commanded``). ``write`` is atomic; ``read`` validates and names
the file, line and column of the first problem. The columns and fields: docs/schemas.md.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInput, TableError, UnknownName
from .files import as_path, loads_json, read_text, write_pair
from .joints import NAMES as JOINT_NAMES
from .motion import Motion
from .verdict.summary import Summary

#: the most samples a table may hold (an hour at 50 Hz; bounded before anything is allocated)
MAX_SAMPLES = 200_000
#: the longest walk a table may hold (s): what is sent, simulated or previewed is bounded by it
MAX_DURATION = 3600.0
FORMAT = "robonova-gait-table"
VERSION = 4  # 2: the target_ columns; 3: the summary's torque peak may be null, with the speed it needs; 4: the yaw columns
READABLE_VERSIONS = (2, 3, 4)  # a version-2 sidecar reads as it is (its summary has no speed fields); 2 and 3 have no yaw
PHASES = ("double", "left", "right")
XYZ = ("x", "y", "z")
TASK_COLUMNS = (
    ["base_" + a for a in XYZ] + ["l_sole_" + a for a in XYZ] + ["r_sole_" + a for a in XYZ]
    + ["com_" + a for a in XYZ] + ["zmp_x", "zmp_y"]
)
#: rad: the torso's and the soles' yaw in the world (+ = counter-clockwise seen from above); the
#: legs have no hip yaw, so the three are one (docs/gait.md, "Turning")
YAW_COLUMNS = ("base_yaw", "l_sole_yaw", "r_sole_yaw")
TARGET_COLUMNS = tuple("target_" + j for j in JOINT_NAMES)
COLUMNS = ("t", "phase", *TASK_COLUMNS, *YAW_COLUMNS, *JOINT_NAMES, *TARGET_COLUMNS)
#: versions 2 and 3: no yaw columns (a walk that does not turn)
COLUMNS_V3 = ("t", "phase", *TASK_COLUMNS, *JOINT_NAMES, *TARGET_COLUMNS)


@dataclass
class GaitTable:
    t: np.ndarray  # (N,) s
    phase: np.ndarray  # (N,) str
    base: np.ndarray  # (N, 3) m, torso origin in the world
    l_sole: np.ndarray  # (N, 3)
    r_sole: np.ndarray  # (N, 3)
    com: np.ndarray  # (N, 3)
    zmp: np.ndarray  # (N, 2)
    joints: np.ndarray  # (N, 18) rad, JOINT_NAMES order
    meta: dict[str, Any] = field(default_factory=dict)
    summary: Summary | None = None  # what the table is worth (the sidecar's "summary")
    targets: np.ndarray | None = None  # (N, 18) rad: what the servos are told (None: the joints)
    yaw: np.ndarray | None = None  # (N, 3) rad: the torso's, the left and the right sole's yaw (None: 0)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def sample_period(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def joint(self, name: str) -> np.ndarray:
        if name not in JOINT_NAMES:
            raise UnknownName(f"no joint {name!r}; joints: {', '.join(JOINT_NAMES)}")
        return self.joints[:, JOINT_NAMES.index(name)]

    def sole(self, side: str) -> np.ndarray:
        return self.l_sole if side == "left" else self.r_sole

    @property
    def yaws(self) -> np.ndarray:
        """(N, 3) rad: the torso's, the left and the right sole's yaw (zeros for a table without)."""
        if self.yaw is None:
            return np.zeros((len(self.t), 3))
        yaw = np.asarray(self.yaw, dtype=float)
        if yaw.shape != (len(self.t), 3):
            raise InvalidInput(f"table.yaw must have shape ({len(self.t)}, 3) (the table's samples × the torso's and the "
                               f"soles' yaw), not {yaw.shape}: a table resampled or cut keeps its yaw in step, or sets it None")
        return yaw

    @property
    def base_yaw(self) -> np.ndarray:
        """(N,) rad: the torso's yaw."""
        return self.yaws[:, 0]

    def with_meta(self, **items) -> GaitTable:
        return replace(self, meta={**self.meta, **items})

    def with_summary(self, summary: Summary) -> GaitTable:
        return replace(self, summary=summary)

    def motion(self) -> Motion:
        """The table's ``Motion``: its samples, their rates and accelerations from the clamped
        cubic spline through them (``Motion.from_samples``), the curve ``send`` resamples with."""
        return Motion.from_samples(self.t, self.base, self.joints, self.phase, self.l_sole, self.r_sole, self.base_yaw)

    @property
    def commanded(self) -> np.ndarray:
        """(N, 18) rad: the servos' targets (``targets``, or the planned joints)."""
        return self.joints if self.targets is None else self.targets

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        task = np.column_stack([self.base, self.l_sole, self.r_sole, self.com, self.zmp, self.yaws])
        for i in range(len(self.t)):
            w.writerow([f"{self.t[i]:.9f}", self.phase[i]] + [f"{v:.10g}" for v in task[i]]
                       + [f"{v:.12g}" for v in self.joints[i]] + [f"{v:.12g}" for v in self.commanded[i]])
        return buf.getvalue()


def sidecar(path) -> Path:
    return Path(path).with_suffix(".json")


def write(table: GaitTable, path) -> tuple[Path, Path]:
    """Write ``path`` (CSV) and its ``.json`` sidecar as a pair: each atomically, the sidecar
    recording the CSV's sha256 (``read`` refuses a pair that does not match)."""

    if not isinstance(table, GaitTable):
        raise InvalidInput(f"table must be a GaitTable, not {type(table).__name__}")
    path = as_path(path, "a gait table's path")
    _check_table(table)
    text = table.to_csv()
    meta = {"format": FORMAT, "version": VERSION, "columns": list(COLUMNS),
            "sample_period": table.sample_period, **table.meta, "csv_sha256": _sha256(text)}
    if table.summary is not None:
        meta["summary"] = table.summary.to_json()
    try:
        side = json.dumps(meta, indent=2, sort_keys=False, default=_json_default, allow_nan=False) + "\n"
        loads_json(side, "table.meta")  # what read reads back: bounded depth, numbers of 40 characters
    except (TypeError, ValueError, RecursionError) as e:  # NaN, an object JSON has no form for, a cycle
        raise InvalidInput(f"table.meta must be JSON read can read back: {getattr(e, 'reason', e)}") from None
    write_pair((path, text), (sidecar(path), side))
    return path, sidecar(path)


def _check_table(table: GaitTable) -> None:
    """An ``InvalidInput`` naming the field of ``table`` that would make a file ``read`` refuses
    (``write`` writes only tables ``read`` reads): its shapes, finite numbers, phases, and a
    time that increases at a uniform step, as written (9 decimals)."""

    def array(name, value, width):
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(f"table.{name} must be numbers, not {type(value).__name__}") from None
        want = (n,) if width is None else (n, width)
        if a.shape != want:
            raise InvalidInput(f"table.{name} must have shape {want} (the table's {n} samples"
                               f"{'' if width is None else f' × {width}'}), not {a.shape}")
        bad = ~np.isfinite(a)
        if bad.any():
            i = np.argwhere(bad)[0]
            raise InvalidInput(f"table.{name} must be finite numbers: {a[tuple(i)]} at sample {i[0]}")
        return a

    try:
        n = len(table.t)
    except TypeError:
        raise InvalidInput(f"table.t must be the samples' times, not {type(table.t).__name__}") from None
    if not 2 <= n <= MAX_SAMPLES:
        raise InvalidInput(f"a gait table holds 2 to {MAX_SAMPLES} samples, not {n}")
    t = np.round(array("t", table.t, None), 9)
    for name, width in (("base", 3), ("l_sole", 3), ("r_sole", 3), ("com", 3), ("zmp", 2), ("joints", len(JOINT_NAMES))):
        array(name, getattr(table, name), width)
    if table.targets is not None:
        array("targets", table.targets, len(JOINT_NAMES))
    if table.yaw is not None:
        array("yaw", table.yaw, 3)
    phase = list(np.asarray(table.phase, dtype=object).ravel()) if table.phase is not None else []
    if len(phase) != n:
        raise InvalidInput(f"table.phase must have {n} entries (one per sample), not {len(phase)}")
    bad = next((i for i, ph in enumerate(phase) if ph not in PHASES), None)
    if bad is not None:
        raise InvalidInput(f"table.phase[{bad}] = {phase[bad]!r} is not one of {', '.join(PHASES)}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise InvalidInput(f"table.t must increase: {t[i]} then {t[i + 1]} at sample {i + 1}")
    off = np.abs(dt - dt[0]) > 1e-6 * max(dt[0], 1e-3)
    if np.any(off):
        i = int(np.argmax(off))
        raise InvalidInput(f"table.t must have a uniform step: {dt[i]:.6g} s at sample {i + 1}, {dt[0]:.6g} s before")
    if t[-1] - t[0] > MAX_DURATION:
        raise InvalidInput(f"table.t lasts {t[-1] - t[0]:.6g} s, more than a table holds ({MAX_DURATION:g} s)")


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON: {type(o)}")


def read(path, model_hash: str | None = None, require_meta: bool = True) -> GaitTable:
    """Read and validate a gait table.

    Checks the header (every column, in order), that every cell is a finite number (phase:
    double/left/right), that time increases at a uniform step, and, with ``model_hash``,
    that the table was planned for that URDF. Raises ``TableError`` naming file, line, column.
    """

    path = as_path(path, "a gait table's path")
    text = read_text(path, error=lambda p, reason: TableError(p, reason))
    rows = []
    reader = csv.reader(io.StringIO(text))
    try:
        for row in reader:
            rows.append(row)
            if len(rows) > MAX_SAMPLES + 1:
                raise TableError(path, f"more than {MAX_SAMPLES} samples: not a gait table robonova plays",
                                 line=reader.line_num)
    except csv.Error as e:
        raise TableError(path, f"not a CSV table ({e})", line=reader.line_num) from None
    if not rows:
        raise TableError(path, "empty file", line=1)
    header = rows[0]
    if tuple(header) == COLUMNS[:len(COLUMNS) - len(TARGET_COLUMNS)]:
        raise TableError(path, "a gait table of format version 1 (no target_ columns, planned for an earlier model): "
                         "re-plan it", line=1)
    missing = [c for c in COLUMNS if c not in header and c not in YAW_COLUMNS]
    if missing:
        which = "joint" if set(missing) & set(JOINT_NAMES + TARGET_COLUMNS) else "column"
        raise TableError(path, f"missing {which}{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                         f"(is it a gait table of this robot?)", line=1)
    columns = COLUMNS if set(YAW_COLUMNS) & set(header) else COLUMNS_V3
    if tuple(header) != columns:
        raise TableError(path, f"unexpected columns {[c for c in header if c not in COLUMNS]} or order", line=1)
    body = rows[1:]
    if len(body) < 2:
        raise TableError(path, "a gait table needs at least two samples", line=len(rows) + 1)
    n = len(body)
    values = np.empty((n, len(columns) - 1))
    phase = np.empty(n, dtype=object)
    for i, row in enumerate(body):
        line = i + 2
        if len(row) != len(columns):
            raise TableError(path, f"{len(row)} cells, expected {len(columns)}", line=line)
        if row[1] not in PHASES:
            raise TableError(path, f"phase {row[1]!r} is not one of {', '.join(PHASES)}", line=line, column="phase")
        phase[i] = row[1]
        for j, cell in enumerate(row):
            if j == 1:
                continue
            k = j if j == 0 else j - 1
            try:
                v = float(cell)
            except ValueError:
                raise TableError(path, f"{cell!r} is not a number", line=line, column=columns[j]) from None
            if not np.isfinite(v):
                raise TableError(path, f"{cell!r} is not a finite number", line=line, column=columns[j])
            values[i, k] = v
    t = values[:, 0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise TableError(path, f"time does not increase ({t[i]} then {t[i + 1]})", line=i + 3, column="t")
    bad = np.abs(dt - dt[0]) > 1e-6 * max(dt[0], 1e-3)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise TableError(path, f"time step {dt[i]:.6g} s differs from the table's {dt[0]:.6g} s "
                         "(the sample period must be uniform)", line=i + 3, column="t")
    if t[-1] - t[0] > MAX_DURATION:
        raise TableError(path, f"the walk lasts {t[-1] - t[0]:.6g} s, more than {MAX_DURATION:g} s: not a gait table "
                         "robonova plays", line=n + 1, column="t")
    meta: dict[str, Any] = {}
    side = sidecar(path)
    if side.exists():
        side_text = read_text(side, limit=2**20, error=lambda p, reason: TableError(p, reason))
        try:  # bounded depth and number sizes (files.loads_json)
            meta = loads_json(side_text, str(side))
        except InvalidInput as e:
            raise TableError(side, getattr(e, "reason", str(e))) from None
        if not isinstance(meta, dict):
            raise TableError(side, f"must be a JSON object, not {type(meta).__name__}")
        if meta.get("format") != FORMAT:
            raise TableError(side, f"format {meta.get('format')!r} is not {FORMAT!r}")
        if meta.get("version") not in READABLE_VERSIONS:
            raise TableError(side, f"version {meta.get('version')!r} is not {VERSION} (re-plan it)")
        if (meta["version"] >= 4) != (columns is COLUMNS):
            raise TableError(side, f"version {meta['version']} does not match the CSV's columns (version 4 has "
                             f"{', '.join(YAW_COLUMNS)}; 2 and 3 have not)")
    elif require_meta:
        raise TableError(side, f"missing: a gait table's metadata lies beside it ({side.name})")
    if meta and "csv_sha256" in meta and meta["csv_sha256"] != _sha256(text):
        raise TableError(path, f"does not match its sidecar {side.name} (the sidecar is of another table, or a "
                         f"write stopped between the two files): re-plan it, or, if you edited {path.name} on purpose, "
                         f"delete csv_sha256 from {side.name}")
    for key, kind in (("parameters", dict), ("urdf_sha256", str), ("planner", str), ("preset", (str, type(None)))):
        if key in meta and not isinstance(meta[key], kind):
            raise TableError(side, f"{key} = {meta[key]!r} has the wrong type")
    if model_hash is not None and meta and meta.get("urdf_sha256") != model_hash:
        raise TableError(side, f"planned for another model (URDF sha256 {str(meta.get('urdf_sha256'))[:12]}…, "
                         f"this one is {model_hash[:12]}…): re-plan it, or pass the URDF it was planned with")
    summary = None
    if "summary" in meta:
        summary = Summary.from_json(meta.pop("summary"), f"{side}: summary")
    cells = values[:, 1:]
    yaw = None
    if columns is COLUMNS:
        yaw, cells = cells[:, 14:17], np.delete(cells, np.s_[14:17], axis=1)
        spread = np.abs(yaw - yaw[:, :1]).max(axis=1)
        if spread.max() > 1e-6:
            i = int(np.argmax(spread))
            raise TableError(path, f"the soles' yaw differs from the torso's by {spread[i]:.3g} rad: the legs have no hip "
                             "yaw, the three are one", line=i + 2, column="l_sole_yaw")
    return GaitTable(t=t, phase=phase.astype(str), base=cells[:, 0:3], l_sole=cells[:, 3:6], r_sole=cells[:, 6:9],
                     com=cells[:, 9:12], zmp=cells[:, 12:14], joints=cells[:, 14:32], meta=meta, summary=summary,
                     targets=cells[:, 32:50], yaw=yaw)
