"""Send and Stop: the current walk streamed to the robot through exactly ``robonova send``'s gate.

``Sending.start`` calls ``servo.gate.prepare`` (``robonova send``'s frames and every check of
its gate, with send's defaults: the table's rate within the bus share, 0.5° resampling
tolerance, the balance check at ``robonova check``'s ZMP margin) before the bus is opened;
a table the gate refuses is refused with send's own one-line message. The walk then runs on
a thread through ``servo.sender.send`` (every servo read back, the ramp from where the robot
stands); ``stop`` sets the event that ``send`` checks between frames: the robot stops at a
frame boundary and holds the last frame.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from ..errors import InvalidInput, RobonovaError
from ..robot import calibration as cal
from ..servo import gate, sender
from ..servo.bus import ServoBus
from ..table import GaitTable
from ..verdict.check import Thresholds


@dataclass
class Status:
    state: str = "idle"  # idle, sending, done, stopped, failed
    frames: int = 0  # frames of the walk
    sent: int | None = None  # frames sent, when it ended
    message: str = ""
    revision: int | None = None  # the walk's revision (the session's)

    def as_dict(self) -> dict:
        return {"state": self.state, "frames": self.frames, "sent": self.sent, "message": self.message,
                "revision": self.revision}


class Sending:
    """One serial port; one walk at a time."""

    def __init__(self, port: str, robot_ff, calibration: str = "default", echo: bool = True, timeout: float = 0.1,
                 open_bus=None):

        self.port = port
        self.robot = robot_ff
        self.calib = cal.load(calibration)
        self.echo, self.timeout = echo, timeout
        self._open = open_bus or (lambda: ServoBus.open(self.port, echo=self.echo, timeout=self.timeout,
                                                           baud=robot_ff.bus.baud))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.status = Status()

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, table: GaitTable, revision: int | None = None) -> dict:
        """Gate ``table`` as ``robonova send`` does (raises its ``UnsafeTable`` etc.), then stream
        it on a thread. Refused while a walk is being sent."""
        with self._lock:
            if self.busy:
                raise InvalidInput("a walk is being sent: stop it first")
            frames = gate.prepare(table, self.calib, self.robot, min_zmp_margin=Thresholds().min_zmp_margin,
                                  max_torque_ratio=Thresholds().max_torque_ratio)
            try:  # a port that cannot be opened is refused here, with send's one line
                bus = self._open()
            except OSError as e:
                raise InvalidInput(f"{self.port}: {e.strerror or e}") from None
            self._stop.clear()
            self.status = Status("sending", len(frames.t), None,
                                 f"{len(frames.t)} frames at {frames.rate:.2f} frames/s, bus use {frames.bus_use:.0%}",
                                 revision)
            self._thread = threading.Thread(target=self._run, args=(bus, frames), name="robonova-tune-send",
                                            daemon=True)
            self._thread.start()
            return self.status.as_dict()

    def _run(self, bus, frames) -> None:
        status = self.status
        try:
            with bus:
                result = sender.send(bus, frames, self.calib, stop=self._stop)
        except RobonovaError as e:
            status.state, status.message = "failed", str(e)
            return
        except OSError as e:
            status.state, status.message = "failed", f"{self.port}: {e.strerror or e}"
            return
        except Exception as e:  # noqa: BLE001 - the page must not show "sending" for ever
            status.state, status.message = "failed", f"the send stopped: {type(e).__name__}: {e}"
            return
        status.sent = result.frames
        if result.interrupted:
            at = frames.t[max(0, result.frames - 1)]
            why = (f"the stream fell {result.late_stop * 1000:.0f} ms behind its schedule" if result.late_stop is not None
                   else "Stop")
            status.state = "stopped"
            where = f"t = {at:.3f} s" if result.frames else "in the ramp to the first row"
            status.message = f"stopped at a frame boundary, {where} ({why}); servos holding"
        else:
            status.state = "done"
            status.message = f"sent {result.frames} frames in {result.elapsed:.2f} s"

    def stop(self, wait: float = 5.0) -> dict:
        """Stop the walk at the next frame boundary (and wait up to ``wait`` s for it)."""
        self._stop.set()
        thread = self._thread
        if thread is not None:
            t0 = time.monotonic()
            thread.join(max(0.0, wait - (time.monotonic() - t0)))
        return self.status.as_dict()
