"""The tuner's server: a tornado application in the process around a ``Session``.

``Tune`` holds what the handlers share: the session, the worker that plans the latest
slider values (``worker.LatestWorker``), one slow thread for optimising and simulating, the
scene, the serial port (``sending.Sending``, with ``--serial`` only) and the token.
``TuneServer`` binds it to an address (127.0.0.1 by default; any other address needs the
token, printed in the URL) and serves until stopped: in the foreground (``serve_forever``,
the command) or on a thread (``start``, tests and the benchmark). docs/tuner.md.
"""

from __future__ import annotations

import asyncio
import html
import json
import secrets
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .. import optional
from ..errors import InvalidInput
from ..planners.optimize import OBJECTIVES, ZMP_MARGIN
from ..planners.params import presets
from . import handlers as h
from .scene import Scene
from .session import Session, parameter_info
from .worker import LatestWorker

is_loopback = h.is_loopback
STATIC = Path(__file__).with_name("static")
DEFAULT_PORT = 7010


def parse_listen(text: str) -> tuple[str, int]:
    """``HOST:PORT``, ``HOST`` or ``:PORT`` (``[::1]:7010`` for IPv6) -> (host, port)."""
    text = text.strip()
    host, port = text, str(DEFAULT_PORT)
    if text.startswith("["):
        end = text.find("]")
        if end < 0:
            raise InvalidInput(f"--listen {text!r}: expected HOST:PORT, e.g. 127.0.0.1:{DEFAULT_PORT}")
        host, rest = text[1:end], text[end + 1:]
        if rest:
            if not rest.startswith(":"):
                raise InvalidInput(f"--listen {text!r}: expected [HOST]:PORT")
            port = rest[1:]
    elif text.count(":") == 1:
        host, port = text.split(":")
    host = host or "127.0.0.1"
    try:
        n = int(port)
    except ValueError:
        raise InvalidInput(f"--listen {text!r}: the port {port!r} is not a number") from None
    if not 0 <= n <= 65535:
        raise InvalidInput(f"--listen {text!r}: the port must be 0..65535 (0: any free port)")
    return host, n


class Tune:
    """What the handlers share."""

    def __init__(self, session: Session, token_required: bool = False, sending=None, calibration: str = "default",
                 token: str | None = None, scene: Scene | None = None):
        self.session = session
        self.token_required = token_required
        self.token = token or secrets.token_urlsafe(24)
        self.sending = sending
        self.calibration = calibration
        self.worker = LatestWorker(session.plan)
        self.slow = ThreadPoolExecutor(1, thread_name_prefix="robonova-tune-slow")
        self.quick = ThreadPoolExecutor(2, thread_name_prefix="robonova-tune-quick")
        self._scene = scene
        self._scene_lock = threading.Lock()
        self._walk_cache: tuple[int, dict] | None = None

    @property
    def scene(self) -> Scene:
        with self._scene_lock:
            if self._scene is None:
                self._scene = Scene(self.session.robot)
            return self._scene

    def scene_base(self) -> list[str]:
        scene = self.scene
        with self._scene_lock:
            return scene.base()

    def scene_walk(self) -> dict:
        """The current walk's scene (built once per revision)."""
        scene = self.scene
        with self._scene_lock:
            planned = self.session.current
            if self._walk_cache is None or self._walk_cache[0] != planned.revision:
                self._walk_cache = (planned.revision, {"revision": planned.revision, **scene.walk(planned.table)})
            return self._walk_cache[1]

    def config(self) -> dict:
        s = self.session
        return {"parameters": parameter_info(), "preset": s.preset, "presets": list(presets()),
                "thresholds": s.thresholds.as_dict(), "objectives": list(OBJECTIVES), "zmp_margin": ZMP_MARGIN,
                "serial": None if self.sending is None else self.sending.port, "out_dir": str(s.out_dir.resolve()),
                "base": s.base.as_dict()}

    def index_html(self) -> str:
        text = (STATIC / "index.html").read_text(encoding="utf-8")
        boot = json.dumps({"token": self.token})
        return text.replace("__BOOT__", html.escape(boot, quote=True)).replace("__TOKEN__", self.token)

    def close(self) -> None:
        if self.sending is not None and self.sending.busy:
            self.sending.stop()
        self.worker.close()
        self.slow.shutdown(wait=False, cancel_futures=True)
        self.quick.shutdown(wait=False, cancel_futures=True)


def make_app(tune: Tune):
    meshcat = optional.load("meshcat")
    optional.load("tornado.web")
    tornado = optional.load("tornado")

    viewer = Path(str(meshcat.__file__)).parent / "viewer" / "dist"  # a module (optional.load): its __file__ may be None
    t = {"tune": tune}
    return tornado.web.Application([
        (r"/", h.Index, t),
        (r"/api/config", h.Config, t),
        (r"/api/state", h.State, t),
        (r"/api/scene", h.SceneBase, t),
        (r"/api/walk", h.Walk, t),
        (r"/api/plan", h.Plan, t),
        (r"/api/optimize", h.Optimize, t),
        (r"/api/simulate", h.Simulate, t),
        (r"/api/save", h.Save, t),
        (r"/api/send", h.Send, t),
        (r"/api/stop", h.Stop, t),
        (r"/static/meshcat/(main\.min\.js)", h.Static, {"path": str(viewer), "tune": tune}),
        (r"/static/(.*)", h.Static, {"path": str(STATIC), "tune": tune}),
    ],  # gzip where the network is slower than compressing (850 kB of viewer script); not on loopback
        compress_response=tune.token_required, log_function=lambda handler: None)  # requests are not news


class TuneServer:
    """``tune`` served on ``host:port`` (port 0: any free port)."""

    def __init__(self, tune: Tune, host: str = "127.0.0.1", port: int = DEFAULT_PORT):
        self.tune, self.host, self.port = tune, host, port
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopped: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        shown = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]"}.get(host, host)
        query = f"?token={self.tune.token}" if self.tune.token_required else ""
        return f"http://{shown}:{self.port}/{query}"

    async def _serve(self) -> None:
        optional.load("tornado.httpserver")
        tornado = optional.load("tornado")
        optional.load("tornado.netutil")
        tornado = optional.load("tornado")

        try:
            sockets = tornado.netutil.bind_sockets(self.port, address=self.host)
        except OSError as e:
            raise InvalidInput(f"--listen {self.host}:{self.port}: {e.strerror or e}") from None
        self.port = sockets[0].getsockname()[1]
        server = tornado.httpserver.HTTPServer(make_app(self.tune), max_body_size=1 << 20)
        server.add_sockets(sockets)
        self._loop = asyncio.get_running_loop()
        self._stopped = asyncio.Event()
        self._ready.set()
        try:
            await self._stopped.wait()
        finally:
            server.stop()
            await server.close_all_connections()

    def serve_forever(self, on_ready=None, serve_for: float | None = None) -> None:
        """Serve in this thread until ``stop`` (or Ctrl-C, or ``serve_for`` seconds)."""
        async def main():
            task = asyncio.create_task(self._serve())
            while not self._ready.is_set() and not task.done():
                await asyncio.sleep(0.01)
            if task.done():
                task.result()
            if on_ready:
                on_ready(self.url)
            if serve_for is not None:
                asyncio.get_running_loop().call_later(serve_for, self.stop)
            await task

        try:
            asyncio.run(main())
        finally:
            self.tune.close()

    def start(self, timeout: float = 30.0) -> TuneServer:
        """Serve on a thread; returns once the socket listens."""
        def run():
            try:
                asyncio.run(self._serve())
            except BaseException as e:  # handed to start()
                self._error = e
                self._ready.set()

        self._thread = threading.Thread(target=run, name="robonova-tune-server", daemon=True)
        self._thread.start()
        self._ready.wait(timeout)
        if self._error is not None:
            raise self._error
        return self

    def stop(self) -> None:
        if self._loop is not None and self._stopped is not None:
            self._loop.call_soon_threadsafe(self._stopped.set)
        if self._thread is not None:
            self._thread.join(10)
            self.tune.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
