"""Reading and writing files safely: reads bounded in size, writes atomic.

A read takes at most ``limit`` bytes (``/dev/zero`` or a huge file is refused, not read) and
names the file when it is missing, unreadable or not text. A write goes to an unnamed
temporary file in the target's folder (Linux ``O_TMPFILE``: a killed process leaves nothing
behind), is flushed and fsynced, then renamed over the target; where ``O_TMPFILE`` is not
available a named temporary file is used and removed on any error or catchable signal.
``write_pair`` writes two files (a gait table and its sidecar) so that a failure between them
never leaves a mismatched pair unnoticed: see ``robonova.table``.
"""

from __future__ import annotations

import math
import os
import re
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from .errors import InvalidInput, RobonovaError

#: default read bound: 64 MiB (a gait table of 200 000 samples is about 60 MB)
MAX_READ = 64 * 2**20


def read_bytes(path, limit: int = MAX_READ, error: Callable[[str, str], RobonovaError] | None = None) -> bytes:
    """The bytes of ``path``, at most ``limit`` of them; ``error(path, reason)`` builds the
    exception (default ``InvalidInput``)."""
    make = error or (lambda p, reason: InvalidInput(f"{p}: {reason}"))
    path = as_path(path)
    try:
        if path.is_dir():
            raise make(str(path), "is a folder, not a file")
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError as e:
        raise make(str(path), "no such file") from e
    except OSError as e:
        raise make(str(path), f"cannot read it ({e.strerror or e})") from e
    if len(data) > limit:
        raise make(str(path), f"larger than {_size(limit)}: not a file robonova reads")
    return data


def as_path(path, what: str = "path") -> Path:
    """``path`` as a ``Path``: a str or os.PathLike, else an ``InvalidInput`` (not a TypeError)."""
    if isinstance(path, Path):
        return path
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise InvalidInput(f"{what} must be a file path (str or pathlib.Path), not {path!r}")
    return Path(path)


def _size(n: int) -> str:
    return f"{n / 2**20:g} MiB" if n >= 2**20 else f"{n / 2**10:g} KiB" if n >= 2**10 else f"{n} bytes"


def read_text(path, limit: int = MAX_READ, error: Callable[[str, str], RobonovaError] | None = None) -> str:
    """``read_bytes`` decoded as UTF-8; binary or non-UTF-8 content is refused."""
    make = error or (lambda p, reason: InvalidInput(f"{p}: {reason}"))
    data = read_bytes(path, limit, error)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise make(str(path), f"not UTF-8 text (byte {e.start}: {data[e.start:e.start + 1]!r})") from None
    if "\x00" in text:
        raise make(str(path), f"not text (a NUL byte at {text.index(chr(0))})")
    return text


def read_csv(path, limit: int = MAX_READ, error: Callable[..., RobonovaError] | None = None,
             max_rows: int | None = None) -> list[list[str]]:
    """The rows of the CSV file at ``path`` (``read_text``, then parsed); a malformed file or
    one of more than ``max_rows`` rows is refused by ``error(path, reason, line=...)``
    (default ``InvalidInput`` naming the file and the line)."""
    import csv
    import io

    make = error or (lambda p, reason, line=None: InvalidInput(f"{p}{'' if line is None else f', line {line}'}: {reason}"))
    text = read_text(path, limit, lambda p, reason: make(p, reason))
    reader = csv.reader(io.StringIO(text))
    rows: list[list[str]] = []
    try:
        for row in reader:
            rows.append(row)
            if max_rows is not None and len(rows) > max_rows:
                raise make(str(path), f"more than {max_rows} rows: not a file robonova reads", line=reader.line_num)
    except csv.Error as e:
        raise make(str(path), f"not a CSV file ({e})", line=reader.line_num) from None
    return rows


def to_json(obj, **kwargs) -> str:
    """``obj`` as JSON text that is JSON: NaN and infinities become null (never a bare NaN),
    NumPy scalars and arrays plain numbers and lists."""
    import json

    return json.dumps(_finite(obj), allow_nan=False, **kwargs)


#: the deepest nesting of arrays and objects a JSON file or request may have
MAX_JSON_DEPTH = 64
#: the most characters one JSON number may have (a 400-digit number is not a figure robonova reads)
MAX_JSON_NUMBER = 40
#: a JSON string, an unterminated one (to the end: the parser stops there too), or a bracket. One
#: pass, linear: a string that fails to close is taken whole, never rescanned from each later quote
#: (``"\\"\\"\\"…`` made the earlier strings-then-brackets scan quadratic, a 64 KB body a minute)
_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|"[\s\S]*|[\[\]{}]', re.DOTALL)


def loads_json(text: str | bytes, what: str = "JSON", max_depth: int = MAX_JSON_DEPTH):
    """``text`` parsed as JSON, bounded: nesting deeper than ``max_depth``, a number longer than
    ``MAX_JSON_NUMBER`` characters (or not finite), NaN and infinities are refused, like any
    malformed text, by an ``InvalidInput`` ``what: reason`` (``e.reason``), never a
    RecursionError or an OverflowError."""
    import json

    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as e:
            raise _json_error(what, f"not UTF-8 text (byte {e.start})") from None
    if not isinstance(text, str):
        raise _json_error(what, f"expected JSON text, not {type(text).__name__}")
    depth = deepest = 0
    for m in _TOKENS.finditer(text):
        c = m.group()
        if c[0] == '"':
            continue
        depth += 1 if c in "[{" else -1
        if depth > deepest:
            deepest = depth
            if deepest > max_depth:
                raise _json_error(what, f"nested more than {max_depth} deep")

    def number(kind):
        def parse(s: str):
            if len(s) > MAX_JSON_NUMBER:
                raise _JsonNumber(f"a number of {len(s)} characters ({s[:12]}…)")
            v = kind(s)
            if isinstance(v, float) and not math.isfinite(v):
                raise _JsonNumber(f"{s} is not a finite number")
            return v
        return parse

    def constant(name):
        raise _JsonNumber(f"{name} is not a number")

    try:
        return json.loads(text, parse_int=number(int), parse_float=number(float), parse_constant=constant)
    except _JsonNumber as e:
        raise _json_error(what, str(e)) from None
    except RecursionError:  # pragma: no cover - bounded above
        raise _json_error(what, "nested too deeply") from None
    except ValueError as e:
        raise _json_error(what, f"not valid JSON ({e})") from None


def _json_error(what: str, reason: str) -> InvalidInput:
    """``what: reason``, with ``reason`` kept (``e.reason``) for a caller's own sentence."""
    e = InvalidInput(f"{what}: {reason}")
    e.reason = reason  # type: ignore[attr-defined]
    return e


class _JsonNumber(ValueError):
    pass


def _finite(o):
    if isinstance(o, bool) or o is None or isinstance(o, (str, int)):
        return o
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    try:  # NumPy scalars and arrays, without importing NumPy here
        return _finite(o.tolist())
    except AttributeError:
        return o


def check_writable(path, what: str = "output") -> Path:
    """``path`` if a file can be written there (its folder exists and is a folder), else an
    ``InvalidInput`` naming it: checked before the work that would fill it starts."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InvalidInput(f"{what} {path}: is a folder")
    refuse_special(path, what)
    if not folder.is_dir():
        raise InvalidInput(f"{what} {path}: no folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InvalidInput(f"{what} {path}: cannot write in {folder}")
    if path.exists() and not os.access(path, os.W_OK):
        raise InvalidInput(f"{what} {path}: not writable")
    return path


def same_file(a, b) -> bool:
    """Whether two paths name one file (existing or not)."""
    a, b = Path(a), Path(b)
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def refuse_overwrite(output, inputs, what: str = "output") -> None:
    """An ``InvalidInput`` if ``output`` is one of ``inputs`` (no command overwrites its input)."""
    for i in inputs:
        if i is not None and same_file(output, i):
            raise InvalidInput(f"{what} {output} is an input of this command ({i}): choose another file")


_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"))


def refuse_special(path, what: str = "") -> None:
    """An ``InvalidInput`` if ``path`` exists and is not a regular file (or a link to one): a
    write renames a new file over its target, which would replace a device node such as /dev/null."""
    try:
        mode = os.stat(path).st_mode  # through a link: a link to /dev/null is refused too
    except OSError:  # missing (or a dangling link): a new file
        return
    if stat.S_ISREG(mode):
        return
    kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
    raise InvalidInput(f"{what + ' ' if what else ''}{path}: is {kind}, not a regular file: robonova writes only files")


def _through(path: Path) -> Path:
    """``path``, or the file a symbolic link there points to: a write goes through the link to
    its file (which ``refuse_special`` found regular, or missing) and leaves the link a link,
    not replaced by a regular file."""
    return Path(os.path.realpath(path)) if os.path.islink(path) else path


def _named(e: OSError, path) -> OSError:
    """``e`` with the file it concerns (a write's ENOSPC names none)."""
    if e.filename is None and e.errno is not None:
        return OSError(e.errno, os.strerror(e.errno), str(path))
    return e


class _Temp:
    """A temporary file beside ``path``: unnamed (O_TMPFILE) where the system allows."""

    def __init__(self, path: Path, binary: bool):
        refuse_special(path)
        self.path = path
        self.name: str | None = None
        folder = str(path.parent) or "."
        flags = getattr(os, "O_TMPFILE", 0)
        fd = -1
        if flags:
            try:
                fd = os.open(folder, flags | os.O_WRONLY, 0o666 & ~_umask())
            except OSError:
                fd = -1
        if fd < 0:
            fd, self.name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
            os.chmod(self.name, 0o666 & ~_umask())
        self.fd = fd

    def install(self) -> None:
        """Rename (or link) the written file over ``path``."""
        if self.name is None:  # unnamed: link it under a temporary name, then rename over
            folder = str(self.path.parent) or "."
            dir_fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
            try:
                for _ in range(100):
                    base = f".{self.path.name}.{os.urandom(6).hex()}.tmp"
                    try:  # linkat(AT_SYMLINK_FOLLOW) of /proc/self/fd/N names the unnamed file
                        os.link(f"/proc/self/fd/{self.fd}", base, dst_dir_fd=dir_fd, follow_symlinks=True)
                        break
                    except FileExistsError:
                        continue
                else:  # pragma: no cover
                    raise OSError(f"cannot name a temporary file in {folder}")
            finally:
                os.close(dir_fd)
            self.name = os.path.join(folder, base)
        os.replace(self.name, self.path)
        self.name = None

    def discard(self) -> None:
        if self.name is not None:
            try:
                os.unlink(self.name)
            except FileNotFoundError:
                pass
            self.name = None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_open(path, mode: str = "w", **kwargs) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success it replaces ``path``, on any error
    (or a signal turned into an exception) nothing of it remains."""
    path = Path(path)
    refuse_special(path)
    path = _through(path)
    try:
        temp = _Temp(path, "b" in mode)
    except OSError as e:
        raise _named(e, path) from None
    try:
        with os.fdopen(temp.fd, mode, closefd=False, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        temp.install()
    except OSError as e:
        temp.discard()
        raise _named(e, path) from None
    except BaseException:
        temp.discard()
        raise
    finally:
        if temp.fd >= 0:
            os.close(temp.fd)


def write_text(path, text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(text)


def write_pair(first: tuple[Path, str], second: tuple[Path, str]) -> None:
    """Write two files, each atomically, ``first`` then ``second``.

    Both are written to temporary files (unnamed where the system allows) before either is
    renamed. If the second rename fails, the first is rolled back to its old content (kept in
    memory) or removed if it was new, so an error leaves the old pair or the new pair, never a
    mix, and no temporary file. A kill between the two renames can still leave a mix (and no
    temporary file): ``robonova.table`` records the first file's hash in the second and
    refuses a pair that does not match.
    """
    (p1, t1), (p2, t2) = first, second
    p1, p2 = Path(p1), Path(p2)
    refuse_special(p1)
    refuse_special(p2)
    p1, p2 = _through(p1), _through(p2)
    temps = []
    try:
        for p, text in ((p1, t1), (p2, t2)):
            try:
                tmp = _Temp(p, False)
                temps.append(tmp)
                with os.fdopen(tmp.fd, "w", closefd=False, encoding="utf-8") as f:
                    f.write(text)
                    f.flush()
                    os.fsync(f.fileno())
            except OSError as e:
                raise _named(e, p) from None
        # the old first file, kept in memory (not as a file a kill could leave behind) until the
        # second is in place
        old = p1.read_bytes() if p1.is_file() else None
        mode = p1.stat().st_mode & 0o7777 if old is not None else 0o644
        temps[0].install()  # if this fails, nothing has changed
        try:
            _fail_between_hook()
            temps[1].install()
        except BaseException:
            if old is not None:
                with atomic_open(p1, "wb") as f:
                    f.write(old)
                os.chmod(p1, mode)  # as it was (the rewrite has the umask's mode)
            else:
                try:
                    p1.unlink()
                except FileNotFoundError:
                    pass
            raise
    finally:
        for tmp in temps:
            tmp.discard()
            os.close(tmp.fd)


def _fail_between_hook() -> None:
    """Tests replace this to simulate a failure between the two renames of ``write_pair``."""
