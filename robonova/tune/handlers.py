"""The tuner's HTTP endpoints (tornado): JSON in, JSON out; the page's static files.

Every request passes ``Guard.guard``: with a token required (any address but loopback) the
request carries it (``?token=`` or the ``X-Robonova-Token`` header); every POST carries it
whatever the address (the page has it; another site's page cannot read it); on loopback the
``Host`` must be a loopback name (no DNS rebinding). Endpoints that write files or move the
robot (save, send, stop) and those that change the walk answer POST only. A gait value the CLI
would refuse answers 400 with the CLI's one-line message (``error``), a walk that cannot be
planned or optimised 422; the last good walk stays current (``state``). docs/tuner.md.
"""

from __future__ import annotations

import asyncio
import errno
import hmac
import ipaddress
from typing import TYPE_CHECKING, Any

import tornado.web

from ..errors import InvalidInput, RobonovaError
from ..files import loads_json, to_json

if TYPE_CHECKING:  # the server builds the handlers' application around a Tune
    from .server import Tune

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1", "[::1]")


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine's loopback only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class Refused(Exception):
    """A request the guard or a handler refuses: an HTTP status and a one-line message."""

    def __init__(self, status: int, message: str):
        self.status, self.message = status, message
        super().__init__(message)


def status_of(e: RobonovaError) -> int:
    """400 for what the CLI calls a user's input error (exit 2), 422 for a walk that cannot be made."""
    return 400 if e.exit_code == 2 else 422


class Guard:
    """Token and Host checks shared by the JSON and the static handlers."""

    tune: Tune

    def guard(self) -> None:
        h: Any = self
        req = h.request
        given = h.get_query_argument("token", None) or req.headers.get("X-Robonova-Token", "")
        # as bytes: compare_digest refuses a str that is not ASCII (a TypeError, a 500)
        good = bool(given) and hmac.compare_digest(str(given).encode("utf-8", "surrogatepass"), self.tune.token.encode())
        if self.tune.token_required and not good:
            raise Refused(403, "this server needs its token: open the URL it printed (…?token=…)")
        if req.method not in ("GET", "HEAD") and not good:
            raise Refused(403, "a POST needs the server's token (X-Robonova-Token)")
        if not self.tune.token_required:
            host = req.host.rsplit(":", 1)[0] if not req.host.endswith("]") else req.host
            if host not in LOOPBACK_NAMES and not is_loopback(host):
                raise Refused(403, f"Host {req.host!r} is not a loopback name: this server answers 127.0.0.1 only")


class Static(Guard, tornado.web.StaticFileHandler):
    def initialize(self, path, tune=None, **kw):
        self.tune = tune
        super().initialize(path, **kw)

    def prepare(self):
        try:
            self.guard()
        except Refused as e:
            self.set_status(e.status)
            self.finish(e.message)

    def set_extra_headers(self, path):
        self.set_header("Cache-Control", "no-cache")


class Api(Guard, tornado.web.RequestHandler):
    """A JSON endpoint: ``reply``; ``RobonovaError``s and ``Refused`` become JSON errors."""

    def initialize(self, tune):
        self.tune = tune

    def prepare(self):
        try:
            self.guard()
        except Refused as e:
            self.fail(e.status, e.message)

    def check_xsrf_cookie(self):  # the token is the page's proof
        return None

    def reply(self, obj, status: int = 200) -> None:
        self.set_status(status)
        self.set_header("Content-Type", "application/json; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.finish(to_json(obj, default=_json_default))

    def write_error(self, status_code, **kwargs):
        if status_code == 405:
            allowed = [m for m in ("GET", "POST") if type(self).__dict__.get(m.lower())]
            message = f"{self.request.method} is not answered here: {' or '.join(allowed) or 'nothing'} only"
        else:
            message = self._reason
        self.reply({"error": message}, status_code)

    def fail(self, status: int, message: str, **extra) -> None:
        self.reply({"error": message, **extra}, status)

    def body(self) -> dict:
        if not self.request.body:
            return {}
        try:  # bounded: depth and number sizes (a 100 000-deep body, a 400-digit number)
            data = loads_json(self.request.body, "the request's body")
        except InvalidInput as e:
            raise InvalidInput(f"the request's body is not JSON robonova reads: {getattr(e, 'reason', e)}") from None
        if not isinstance(data, dict):
            raise InvalidInput("the request's body must be a JSON object")
        return data

    async def slow(self, fn, *args):
        """Run ``fn`` on the tuner's slow thread (optimise, simulate): one at a time."""
        return await asyncio.wrap_future(self.tune.slow.submit(fn, *args))

    async def quick(self, fn, *args):
        return await asyncio.get_running_loop().run_in_executor(self.tune.quick, fn, *args)

    def refused(self, e: BaseException) -> bool:
        """Reply to ``e`` if it is a user's error; False if it is not one (re-raise it)."""
        if isinstance(e, Refused):
            self.fail(e.status, e.message)
            return True
        if isinstance(e, RobonovaError):
            self.fail(status_of(e), str(e), state=self.tune.session.state())
            return True
        return False


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


class Index(Api):
    def get(self):
        text = self.tune.index_html()
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.finish(text)


class Config(Api):
    def get(self):
        self.reply(self.tune.config())


class State(Api):
    def get(self):
        self.reply(self.tune.session.state())


class SceneBase(Api):
    async def get(self):
        self.reply({"commands": await self.quick(self.tune.scene_base)})


class Walk(Api):
    async def get(self):
        self.reply(await self.quick(self.tune.scene_walk))


class Plan(Api):
    async def post(self):
        try:
            b = self.body()
            values, seq = b.get("values", {}), b.get("seq")
            outcome = await asyncio.wrap_future(self.tune.worker.submit(values))
            if outcome.error is not None:
                raise outcome.error
            self.reply({**self.tune.session.state(outcome.value), "seq": seq, "superseded": outcome.superseded})
        except Exception as e:
            if not self.refused(e):
                raise


class Optimize(Api):
    async def post(self):
        try:
            b = self.body()
            planned, info = await self.slow(self.tune.session.optimize, b.get("objective", "margin"), b.get("zmp_margin"))
            self.reply({**self.tune.session.state(planned), "optimizer": info})
        except Exception as e:
            if not self.refused(e):
                raise


class Simulate(Api):
    async def post(self):
        try:
            b = self.body()
            ideal = b.get("ideal", False)
            if not isinstance(ideal, bool):
                raise InvalidInput(f"ideal must be true or false, not {ideal!r}")
            self.reply(await self.slow(self.tune.session.simulate, self.tune.calibration, ideal))
        except Exception as e:
            if not self.refused(e):
                raise


class Save(Api):
    async def post(self):
        try:
            name = self.body().get("name", "tuned")
            paths = await self.quick(self.tune.session.save, name)
            self.reply({"wrote": [str(p) for p in paths], "names": [p.name for p in paths]})
        except OSError as e:  # a full or read-only --out-dir: the save left nothing (Session.save)
            where = f"{e.filename}: " if e.filename else ""
            full = e.errno in (errno.ENOSPC, errno.EDQUOT)
            # a folder it cannot write in is a user's input error, 400 as check_writable's own refusal
            # (403 is the token's and the Host's refusal)
            self.fail(507 if full else 400 if e.errno in (errno.EACCES, errno.EPERM, errno.EROFS) else 500,
                      f"not saved: {where}{e.strerror or e}", state=self.tune.session.state())
        except Exception as e:
            if not self.refused(e):
                raise


class Send(Api):
    def get(self):
        s = self.tune.sending
        self.reply({"serial": None if s is None else s.port, **(s.status.as_dict() if s else {"state": "unavailable"})})

    async def post(self):
        try:
            s = self.tune.sending
            if s is None:
                raise Refused(409, "Send needs a serial port: start the tuner with --serial PORT")
            planned = self.tune.session.current
            self.reply(await self.quick(s.start, planned.table, planned.revision))
        except Exception as e:
            if not self.refused(e):
                raise


class Stop(Api):
    async def post(self):
        s = self.tune.sending
        if s is None:
            self.fail(409, "nothing to stop: start the tuner with --serial PORT to send")
            return
        self.reply(await self.quick(s.stop))
