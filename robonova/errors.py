"""The exception tree of robonova, in one place: every error a user can cause is a
``RobonovaError``.

Each exception carries the offending values as attributes and says in its message what was
found and, where there is one, how to fix it. The CLI prints the message on one line and
exits with the exception's ``exit_code`` (2: unusable input; 1: the thing asked for failed);
it never shows a traceback for these.

    RobonovaError
    ├── InvalidInput, ConfigError, ParameterError, TableError, LimitError, ModelError
    │   └── UnknownName                 (of InvalidInput) a name that does not exist; also a KeyError
    ├── Unreachable                     a limb target out of reach (the IK)
    ├── PulseRangeError                 a joint value the servo cannot take (the calibration)
    ├── UnsafeTable                     a table `send` refuses: limits, speed, resampling, balance
    ├── PlanningError                   a plan could not be made
    │   ├── OutOfReach                  ... because a leg cannot reach a planned sole pose
    │   └── OptimizationError           ... because the solver or its verification failed
    ├── ProtocolError, BudgetError      the servo bus's frames and rates
    ├── BusError                        the bus failed: PortError, NoAnswer, BusTimeout, BadEcho
    └── PreviewError                    the viewer could not be started or written
"""

from __future__ import annotations

import numpy as np


class RobonovaError(Exception):
    """Root of every error raised on purpose by robonova and planners."""

    exit_code = 2


class InvalidInput(RobonovaError, ValueError):
    """An argument has the wrong shape, type or a non-finite value."""


class UnknownName(InvalidInput, KeyError):
    """A joint, limb, frame, side or servo name that does not exist (also a ``KeyError``, for
    code that looks names up). Its message is the plain sentence, not a quoted key."""

    __str__ = Exception.__str__


class Unreachable(RobonovaError, ValueError):
    """A limb target is out of the limb's reach.

    Attributes:
        limb: "left leg", "right arm", ...
        target: the first offending target (m, in the torso frame).
        excess: by how much it is out of reach (m).
        reach: the reach it was measured against (m).
        count: how many of the targets are out of reach.
        index: index of the first offending target (None for a single target).
    """

    def __init__(self, limb, target, excess, reach, count=1, index=None, detail=""):
        self.limb = limb
        self.target = np.asarray(target, dtype=float)
        self.excess = float(excess)
        self.reach = float(reach)
        self.count = int(count)
        self.index = index
        where = "" if index is None else f" ({count} targets out of reach, first at index {index})"
        x, y, z = self.target
        super().__init__(
            f"{limb}: target ({x:.4f}, {y:.4f}, {z:.4f}) m in the torso frame is "
            f"{self.excess * 1000:.1f} mm out of reach{detail}{where}"
        )


class ModelError(RobonovaError):
    """The URDF, mass table or robot data file is not as expected."""


class ConfigError(RobonovaError, ValueError):
    """A data file (TOML) is missing, unreadable, or has unknown or bad keys."""


class ParameterError(RobonovaError, ValueError):
    """A gait parameter is outside its bounds.

    Attributes: name, value, bound (a human-readable bound such as "> 0").
    """

    def __init__(self, name, value, bound, hint=""):
        self.name, self.value, self.bound = name, value, bound
        super().__init__(f"parameter {name} = {value!r} must be {bound}{hint}")


class TableError(RobonovaError, ValueError):
    """A gait table file is malformed. Names the file, the line and the column."""

    def __init__(self, path, message, line=None, column=None):
        self.path, self.line, self.column = str(path), line, column
        where = str(path)
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        super().__init__(f"{where}: {message}")


class PlanningError(RobonovaError):
    """A plan could not be made (a pose out of reach mid-plan, a failed solve)."""


class OutOfReach(PlanningError):
    """A planned sole pose is out of a leg's reach. Attributes: side, t (s), excess (m)."""

    def __init__(self, message, side=None, t=None, excess=None):
        self.side, self.t, self.excess = side, t, excess
        super().__init__(message)


class OptimizationError(PlanningError):
    """The solver failed, the request is infeasible, or verification failed."""

    exit_code = 1


class LimitError(RobonovaError, ValueError):
    """A joint value is outside its limits where the caller requires it inside."""

    def __init__(self, joint, value, lower, upper, when=""):
        self.joint, self.value, self.lower, self.upper = joint, value, lower, upper
        shown = f"{value:.4f}" if abs(value) < 1e4 else f"{value:.4g}"
        super().__init__(
            f"{joint} = {shown} rad{when} is outside its limits "
            f"[{lower:.4f}, {upper:.4f}] rad"
        )


class UnsafeTable(RobonovaError, ValueError):
    """``robonova send`` refuses a table before its first byte (``robonova.servo.gate``).

    Attributes: check ("limit", "speed", "resampling", "balance"), joint (or None), t (s),
    value and limit (in the check's unit).
    """

    def __init__(self, check, message, joint=None, t=None, value=None, limit=None):
        self.check, self.joint, self.t, self.value, self.limit = check, joint, t, value, limit
        super().__init__(message)


class PulseRangeError(RobonovaError, ValueError):
    """A joint value maps to a pulse outside the servo's range."""

    def __init__(self, joint, servo_id, value, pulse, lo, hi, when=""):
        self.joint, self.servo_id, self.value, self.pulse = joint, servo_id, value, pulse
        super().__init__(
            f"{joint} (servo {servo_id}) = {value:.4f} rad{when} needs a {pulse:.0f} µs pulse, "
            f"outside the servo's {lo}..{hi} µs: check the table or the calibration's zero_deg"
        )


class ProtocolError(RobonovaError, ValueError):
    """A frame or an answer is not valid HMI protocol."""


class BudgetError(RobonovaError, ValueError):
    """A frame rate the bus cannot carry. Attributes: rate, max_rate (frames/s)."""

    def __init__(self, rate, max_rate, commands, commands_per_s):
        self.rate, self.max_rate = rate, max_rate
        super().__init__(f"{rate:.2f} frames/s of {commands} commands each need {rate * commands:.0f} commands/s; "
                         f"the 19200-baud bus carries {commands_per_s:.1f}: at most {max_rate:.2f} frames/s")


class BusError(RobonovaError):
    """The bus failed. Attributes: port, servo (id or None), t (walk time, s, or None)."""

    exit_code = 1

    def __init__(self, port, message, servo=None, t=None):
        self.port, self.servo, self.t = port, servo, t
        who = "" if servo is None else f" servo {servo}"
        when = "" if t is None else f" at t = {t:.3f} s"
        super().__init__(f"{port}{who}{when}: {message}")


class PortError(BusError):
    """The port cannot be opened (missing, busy, permission)."""

    exit_code = 2


class NoAnswer(BusError):
    """The addressed servo left its answer slots empty."""


class BusTimeout(BusError):
    """Nothing (or not enough) came back in time."""


class BadEcho(BusError):
    """What came back is not the frame sent (damaged checksum, garbage)."""


class PreviewError(RobonovaError):
    """The viewer could not be started or written."""


class MissingDependency(RobonovaError, ImportError):
    """A package robonova imports where it is first needed (``robonova.optional``) is not installed."""

    exit_code = 2

    def __init__(self, module: str, install: str):
        self.module, self.install = module, install
        super().__init__(f"{module} is missing: pip install {install}")
