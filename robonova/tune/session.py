"""The tuner's state: the gait parameters on the page, the last good walk, and what the page
asks of them (plan, optimise, simulate, save), through the same functions as the CLI.

``Session.plan(values)`` is ``robonova plan`` with one flag per value: the preset (and
``--config``) first, then the values, through ``GaitParams`` (the same validation, the same
one-line ``ParameterError``), ``planners.plan.plan_evaluated`` and
``evaluation.check.judge`` (``robonova check``'s verdict, with its thresholds). A value that
cannot be planned raises the CLI's error and leaves the last good walk in place.
docs/tuner.md.
"""

from __future__ import annotations

import json
import math
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from .. import files
from .. import table as gait_table
from ..errors import ConfigError, InvalidInput, OptimizationError
from ..planners import params as gp
from ..planners import plan as planner
from ..planners.optimize import OBJECTIVES, Optimizer, default_zmp_margin
from ..planners.params import GaitParams
from ..robot import calibration as cal
from ..sim import Criteria, SimParams
from ..sim import simulate as sim
from ..table import GaitTable
from ..verdict.check import Report, Thresholds, judge, zmp_margin_request
from ..verdict.summary import Evaluation

#: a saved walk's name: letters, digits, ``-``, ``_``, ``.``; no folder
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
#: parameters the page shows a slider for (``first_foot`` is a choice, the rest numbers)
FLOAT_NAMES = tuple(n for n in gp.NAMES if n not in ("steps", "first_foot"))


@dataclass(frozen=True)
class Planned:
    """One planned walk: its parameters, table, evaluation and verdict."""

    revision: int
    params: GaitParams
    table: GaitTable
    evaluation: Evaluation
    report: Report
    elapsed: float = 0.0  # s, planning and judging it (wall time)
    cpu: float = 0.0  # s, the same in this thread's CPU time (what a busy machine does not stretch)


def parameter_info() -> list[dict]:
    """Each parameter's name, symbol, unit, meaning, bounds and slider range (the page's sliders)."""
    out = []
    for name in gp.NAMES:
        i = gp.INFO[name]
        lo, hi = i.slider if i.slider else (i.lo, i.hi)
        step = 1 if name == "steps" else (0.0005 if i.unit == "m" else 0.005)
        out.append({"name": name, "symbol": i.symbol, "unit": i.unit, "meaning": i.meaning, "lo": i.lo, "hi": i.hi,
                    "slider": None if lo is None else [lo, hi], "step": step,
                    "kind": "side" if name == "first_foot" else "int" if name == "steps" else "float",
                    "optional": name == "weight_shift_time"})
    return out


def coerce(values) -> dict:
    """The page's values as a command line would give them: floats for the numbers (``--step-length
    0.03``), a whole number of steps, ``left``/``right``; ``None`` for an unset weight shift.
    Unknown names are refused; the bounds are ``GaitParams``'s to judge."""
    if not isinstance(values, dict):
        raise InvalidInput(f"expected an object of gait parameters, not {type(values).__name__}")
    out = {}
    for name, v in values.items():
        if name not in gp.NAMES:
            raise InvalidInput(f"unknown gait parameter {name!r}; parameters: {', '.join(gp.NAMES)}")
        if name == "first_foot":
            out[name] = v
        elif name == "steps":
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            out[name] = v
        elif v is None and name == "weight_shift_time":
            out[name] = None
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            try:
                out[name] = float(v)
            except OverflowError:  # an int too large for a float (10**400)
                raise InvalidInput(f"parameter {name} = {str(v)[:12]}… ({len(str(v))} digits) is not a number "
                                   "robonova takes") from None
        else:
            out[name] = v  # GaitParams names it and says what it must be
    return out


def readouts(planned: Planned, th: Thresholds) -> list[dict]:
    """The page's readouts: value, unit, what it is held against, and whether it fails (red)."""
    s = planned.table.summary
    assert s is not None  # plan_evaluated summarises every table it makes
    failed = set(planned.report.failed_checks())
    p = planned.params
    z, lim, sg, sp, tq, bus = (s.min_zmp_margin, s.min_joint_limit_margin, s.min_singular_margin, s.peak_joint_speed,
                               s.peak_torque_ratio, s.bus)
    use = bus.commands_per_s_needed / bus.commands_per_s_available
    assert z.value is not None  # a planned walk stands on a foot at every sample
    return [
        {"key": "zmp", "label": "ZMP margin", "value": z.value * 1000, "unit": "mm", "digits": 1,
         "detail": f"at t = {z.t:.2f} s; ≥ {th.min_zmp_margin * 1000:g} mm", "fail": "zmp" in failed},
        {"key": "joint_limit", "label": "joint-limit margin", "value": lim.value, "unit": "rad", "digits": 3,
         "detail": f"{lim.joint} at t = {lim.t:.2f} s; ≥ {th.min_limit_margin:g} rad", "fail": "joint_limit" in failed},
        {"key": "singular", "label": "singularity margin", "value": sg.value, "unit": "m/rad", "digits": 4,
         "detail": f"{sg.limb.replace('_', ' ')} at t = {sg.t:.2f} s ({sg.condition}); ≥ {th.min_singular:g}",
         "fail": "singular" in failed},
        {"key": "speed", "label": "peak joint speed", "value": sp.value, "unit": "rad/s", "digits": 2,
         "detail": f"{sp.joint}; ≤ {sp.limit:.2f} rad/s", "fail": "speed" in failed},
        {"key": "torque", "label": "peak torque ratio", "value": tq.value, "unit": "", "digits": 2,
         "detail": f"{tq.joint} at t = {tq.t:.2f} s; ≤ {th.max_torque_ratio:g}", "fail": "torque" in failed}
        if tq.value is not None else  # past the no-load speed: no ratio, the speed it needs
        {"key": "torque", "label": "speed without torque", "value": tq.speed, "unit": "rad/s", "digits": 1,
         "detail": f"{tq.joint} needs {tq.speed:.2f} rad/s at t = {tq.t:.2f} s; the servo does "
                   f"{tq.no_load_speed:.2f} unloaded", "fail": True},
        {"key": "bus", "label": "bus use", "value": use * 100, "unit": "%", "digits": 0,
         "detail": f"{bus.commands_per_s_needed:.0f} of {bus.commands_per_s_available:.1f} commands/s"
                   + ("" if bus.fits else " (send resamples it)"), "fail": "bus" in failed},
        {"key": "walk_speed", "label": "walking speed", "value": p.distance / p.duration * 100, "unit": "cm/s",
         "digits": 2, "detail": f"{p.distance * 100:.1f} cm in {p.duration:.2f} s", "fail": False},
    ]


def preset_toml(p: GaitParams, description: str) -> str:
    """``p`` as a preset TOML file (``plan --config`` reads it back to the same parameters:
    floats in their shortest round-trip form). An unset ``weight_shift_time`` is left out."""
    lines = [f"description = {json.dumps(description, ensure_ascii=False)}"]
    for name, v in p.as_dict().items():
        if v is None:
            lines.append(f"# {name} unset: {gp.INFO[name].meaning}")
        elif isinstance(v, str):
            lines.append(f"{name} = {json.dumps(v)}")
        elif isinstance(v, int):
            lines.append(f"{name} = {v}")
        else:
            lines.append(f"{name} = {float(v)!r}")
    return "\n".join(lines) + "\n"


class Session:
    """The parameters, the last good walk and the page's actions on them (thread-safe)."""

    def __init__(self, robot_ff, preset: str | None = None, config=None, overrides: dict | None = None,
                 thresholds: Thresholds | None = None, out_dir=".", urdf: str | None = None, limit_margin: float | None = None,
                 torque_ratio: float | None = None):
        self.robot = robot_ff
        self.preset = preset or gp.DEFAULT_PRESET
        base = gp.load_preset(self.preset)
        if config:
            base = gp.load_config(config, base)
        self.base = base
        self.thresholds = thresholds or Thresholds()
        self.out_dir = Path(out_dir)
        self.urdf = urdf
        d = Thresholds()  # the defaults are written once, there
        self.limit_margin = d.min_limit_margin if limit_margin is None else limit_margin
        self.torque_ratio = d.max_torque_ratio if torque_ratio is None else torque_ratio
        self._lock = threading.Lock()
        self._save_lock = threading.Lock()
        self._revision = 0
        self._optimizer = None
        self.current: Planned = self.plan(overrides or {})

    # --- planning -------------------------------------------------------------------------

    def params_for(self, values) -> GaitParams:
        """The preset (and --config) with ``values`` over it: ``robonova plan --preset P --flag v``."""
        v = coerce(values)
        return self.base.replace(**v) if v else self.base

    def plan(self, values) -> Planned:
        """Plan and judge the walk of ``values``; it becomes the current walk. Raises the CLI's
        error (``RobonovaError``) and keeps the current walk when they cannot be planned."""
        return self.plan_params(self.params_for(values))

    def plan_params(self, p: GaitParams) -> Planned:
        t0, c0 = time.perf_counter(), time.thread_time()
        table, ev = planner.plan_evaluated(p, self.robot, preset=self.preset)
        report = judge(ev, self.thresholds)
        with self._lock:
            self._revision += 1
            self.current = Planned(self._revision, p, table, ev, report, time.perf_counter() - t0,
                                   time.thread_time() - c0)
            return self.current

    def state(self, planned: Planned | None = None) -> dict:
        """The page's view of a walk: its parameters, readouts, verdict."""
        planned = planned or self.current
        return {"revision": planned.revision, "values": planned.params.as_dict(),
                "readouts": readouts(planned, self.thresholds), "ok": planned.report.ok,
                "failures": [f.message for f in planned.report.failures or ()],
                "samples": len(planned.table), "duration": planned.table.duration,
                "server_ms": planned.elapsed * 1000, "server_cpu_ms": planned.cpu * 1000}

    # --- optimising -----------------------------------------------------------------------

    def optimizer(self):
        with self._lock:
            if self._optimizer is None:
                self._optimizer = Optimizer(self.robot, limit_margin=self.limit_margin,
                                            max_torque_ratio=self.torque_ratio)
            return self._optimizer

    def optimize(self, objective: str = "margin", zmp_margin: float | None = None) -> tuple[Planned, dict]:
        """``robonova plan --optimize --objective O`` from the current walk: the optimum becomes
        the current walk (re-planned from its parameters, as ``plan --config`` of a saved preset
        would); returns it and what the optimiser reports (status, active constraints)."""

        if objective not in OBJECTIVES:
            raise InvalidInput(f"unknown objective {objective!r}; objectives: {', '.join(OBJECTIVES)}")
        zmp_margin = zmp_margin_request(default_zmp_margin(objective) if zmp_margin is None else zmp_margin,
                                        "--zmp-margin")
        result = self.optimizer().solve(self.current.params, objective=objective, zmp_margin=zmp_margin)
        if not result.success:  # pragma: no cover - solve raises unless keep_best
            raise OptimizationError(f"no {objective} walk found ({result.status})")
        planned = self.plan_params(result.params)
        v = result.verified
        info = {"objective": objective, "status": result.status, "iterations": result.iterations,
                "solve_time": result.solve_time, "active": [str(a) for a in result.active],
                "active_constraints": [a.as_dict() for a in result.active],
                "verified_zmp_margin": v.min_zmp_margin.value, "verified_torque_ratio": v.peak_torque_ratio.value,
                "model_zmp_margin": result.model_zmp_margin}
        return planned, info

    # --- simulating -----------------------------------------------------------------------

    def simulate(self, calibration: str = "default", ideal: bool = False) -> dict:
        """``robonova simulate`` of the current walk (nominal run): the verdict and its figures."""

        planned = self.current
        calib = cal.load(calibration)
        r = sim(planned.table, SimParams(), calib=calib, ideal=ideal, urdf_text=self.robot.urdf_text,
                criteria=Criteria(), robot_data=self.robot.robot_data)
        return {"revision": planned.revision, "walked": r.walked, "feet_flat": r.feet_flat, "fell": r.fell,
                "fall_time": r.fall_time, "fall_cause": r.fall_cause, "distance": r.distance,
                "planned_distance": r.planned_distance, "peak_tilt_deg": math.degrees(r.peak_tilt),
                "reasons": list(r.reasons), "mode": "ideal" if ideal else "sent"}

    # --- saving ---------------------------------------------------------------------------

    def save(self, name: str = "tuned") -> list[Path]:
        """The current walk's table + sidecar and its parameters as a preset TOML, in the output
        folder, under ``name`` (``name-2``, ``name-3``, ... if taken): never over a file."""
        if not isinstance(name, str) or not NAME.fullmatch(name) or name.endswith((".csv", ".json", ".toml")):
            raise InvalidInput(f"save name {name!r}: letters, digits, '-', '_' and '.', without a folder or suffix")
        with self._save_lock:  # two saves at once never pick the same name
            return self._save(name)

    def _save(self, name: str) -> list[Path]:
        planned = self.current
        folder = self.out_dir
        if not folder.is_dir():
            raise ConfigError(f"--out-dir {folder}: not a folder")
        for k in range(1, 1000):
            stem = name if k == 1 else f"{name}-{k}"
            paths = [folder / f"{stem}.csv", folder / f"{stem}.json", folder / f"{stem}.toml"]
            if not any(p.exists() for p in paths):
                break
        else:  # pragma: no cover - a thousand saves under one name
            raise InvalidInput(f"save name {name!r}: {name}-2 .. {name}-999 are taken")
        for p in paths:
            files.check_writable(p, "--out-dir")
        description = (f"saved by robonova tune from preset {self.preset}"
                       f"{'' if planned.report.ok else ' (it fails: ' + ', '.join(planned.report.failed_checks()) + ')'}")
        try:
            gait_table.write(planned.table, paths[0])
            files.write_text(paths[2], preset_toml(planned.params, description))
        except BaseException:  # a full disk between the files: none of them is left (they were new)
            for p in paths:
                try:
                    p.unlink()
                except FileNotFoundError:
                    pass
            raise
        return paths
