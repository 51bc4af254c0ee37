"""CasADi functions compiled to C once, cached on disk, loaded with ``casadi.external``.

``compiled(functions)`` returns, for each SX ``casadi.Function``, an external function that
computes the same values (and its Jacobian, generated with it) from a shared library in the
user's cache directory, compiling whatever is missing with the system's C compiler first
(docs/optimizer.md, "The compiled model"). Where no compiler is found, or ``ROBONOVA_COMPILE=0``,
or a compilation fails, the functions are returned as they are (CasADi's interpreter: the same
results, slower) and one line says so.

An entry is keyed by the function's own serialized expression graph, the CasADi version, the
compiler's identity and its flags: a change of the robot, the servo data, the problem or the
tools is a new entry, never a stale one. An entry is a folder (``lib.so`` and ``entry.json``
with its key and the library's sha256) built in a temporary folder and renamed into place, so
that two processes compiling the same function install one complete entry; an entry whose
record, hash, signature or values do not match is rebuilt, not trusted.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from .. import optional

CACHE_ENV = "ROBONOVA_CACHE"  # the cache folder (default: $XDG_CACHE_HOME/robonova or ~/.cache/robonova)
#: how long a cold cache's compilation takes (s), for the line that announces it: measured with
#: `ROBONOVA_CACHE=$(mktemp -d) robonova plan --optimize` (cc 12.2, -O1): 21 s of CPU, nearly all
#: of it robonova_instant's one compiler run (65 s of wall time on a busy two-core machine)
EXPECTED_COMPILE_S = 20.0
COMPILE_ENV = "ROBONOVA_COMPILE"  # "0": never compile (the interpreted graph)
CC_ENV = "CC"
#: -O1: the generated code is long straight-line arithmetic; -O2/-O3 take minutes more to
#: compile it for no measurable gain, -O0 runs it half as fast
FLAGS = ("-O1", "-fPIC", "-shared")
FORMAT = 1  # the entry's layout; bump to retire every entry
COMPILE_TIMEOUT = 1800.0  # s

Notify = Callable[[str], None]


def _stderr(line: str) -> None:
    print(f"robonova: {line}", file=sys.stderr, flush=True)


def cache_dir() -> Path:
    """Where compiled functions are kept: ``$ROBONOVA_CACHE``, else the user's cache folder."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser() / "casadi"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "robonova" / "casadi"


@lru_cache(maxsize=4)
def _compiler_of(cc: str) -> tuple[str, str] | None:
    path = shutil.which(cc)
    if path is None:
        return None
    try:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    first = (out.stdout or out.stderr).splitlines()
    return (path, first[0].strip() if first else "unknown") if out.returncode == 0 else None


def compiler() -> tuple[str, str] | None:
    """(path, version line) of the C compiler (``$CC``, else ``cc``, else ``gcc``), or None."""
    for cc in ([os.environ[CC_ENV]] if os.environ.get(CC_ENV) else ["cc", "gcc"]):
        found = _compiler_of(cc)
        if found:
            return found
    return None


def key(f, cc: tuple[str, str]) -> str:
    """The cache key of SX function ``f`` compiled by ``cc``."""
    ca = optional.load("casadi")

    h = hashlib.sha256()
    for part in (f"robonova-codegen {FORMAT}", ca.CasadiMeta.version(), cc[1], " ".join(FLAGS), f.name(), f.serialize()):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _probe(f) -> list[np.ndarray]:
    """Fixed inputs for checking a loaded library against its function: ``f.probe`` where
    the caller set one (a point inside the function's domain), else values of 0.01 to 0.1."""
    rng = np.random.default_rng(20161)
    return [0.01 + 0.09 * rng.random(f.sparsity_in(i).shape) for i in range(f.n_in())]


def _same(f, g, probe=None) -> bool:
    """Whether external ``g`` has ``f``'s signature and values at ``probe`` (default ``_probe``)."""
    if (g.n_in(), g.n_out()) != (f.n_in(), f.n_out()):
        return False
    if any(g.sparsity_in(i) != f.sparsity_in(i) for i in range(f.n_in())):
        return False
    if any(g.sparsity_out(i) != f.sparsity_out(i) for i in range(f.n_out())):
        return False
    x = _probe(f) if probe is None else [np.asarray(v, dtype=float).reshape(f.sparsity_in(i).shape)
                                          for i, v in enumerate(probe)]
    with np.errstate(all="ignore"):
        a, b = f.call(x), g.call(x)
        for u, v in zip(a, b):
            u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
            if not np.array_equal(np.isnan(u), np.isnan(v)):
                return False
            ok = ~np.isnan(u)
            if not np.allclose(u[ok], v[ok], rtol=1e-9, atol=1e-12):
                return False
    return True


def _load(entry: Path, f, k: str, probe=None):
    """The external function of a valid entry, else None (missing, stale or corrupt)."""
    ca = optional.load("casadi")

    try:
        record = json.loads((entry / "entry.json").read_text())
        lib = entry / "lib.so"
        if record.get("key") != k or record.get("so_sha256") != _sha256(lib):
            return None
        g = ca.external(f.name(), str(lib))
    except (OSError, ValueError, RuntimeError):
        return None
    return g if _same(f, g, probe) else None


def _discard(path: Path) -> None:
    """Move ``path`` aside (atomically) and delete it."""
    trash = path.with_name(f".trash-{path.name}-{os.getpid()}-{time.monotonic_ns()}")
    try:
        os.rename(path, trash)
    except OSError:
        return
    shutil.rmtree(trash, ignore_errors=True)


def _build(f, k: str, cc: tuple[str, str], root: Path) -> tuple[Path, float]:
    """Generate, compile and install ``f`` (with its Jacobian); returns (entry, seconds)."""
    ca = optional.load("casadi")

    t0 = time.perf_counter()
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".build-{f.name()}-", dir=root))
    try:
        source = f"{f.name()}.c"
        gen = ca.CodeGenerator(source, {"with_header": False})
        gen.add(f)
        gen.add(f.jacobian())
        cwd = os.getcwd()
        os.chdir(tmp)  # CodeGenerator writes into the working folder
        try:
            gen.generate()
        finally:
            os.chdir(cwd)
        out = subprocess.run([cc[0], *FLAGS, source, "-o", "lib.so", "-lm"], cwd=tmp, capture_output=True,
                             text=True, timeout=COMPILE_TIMEOUT)
        if out.returncode != 0:
            first = (out.stderr.strip().splitlines() or ["(no message)"])[0]
            raise CompileError(f"{cc[0]} failed on {f.name()}: {first}")
        (tmp / source).unlink()
        seconds = time.perf_counter() - t0
        record = {"key": k, "function": f.name(), "casadi": ca.CasadiMeta.version(), "compiler": cc[1],
                  "flags": list(FLAGS), "so_sha256": _sha256(tmp / "lib.so"), "compile_s": round(seconds, 2)}
        (tmp / "entry.json").write_text(json.dumps(record, indent=1) + "\n")
        entry = root / f"{f.name()}-{k[:24]}"
        try:
            os.rename(tmp, entry)  # atomic; refused when another process installed it first
        except OSError:
            pass  # theirs is checked by the caller; ours is removed below
        return entry, seconds
    except subprocess.TimeoutExpired as e:
        raise CompileError(f"{cc[0]} took more than {COMPILE_TIMEOUT:.0f} s on {f.name()}") from e
    except OSError as e:
        raise CompileError(f"cannot compile {f.name()} in {root}: {e}") from e
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


class CompileError(Exception):
    """A compilation that failed (internal: the interpreted graph is used instead)."""


_said: set[str] = set()


def _say_once(notify: Notify, line: str) -> None:
    if line not in _said:
        _said.add(line)
        notify(line)


def compiled(functions: Sequence, notify: Notify | None = None, what: str = "the optimiser's model",
             probes: Sequence | None = None) -> list:
    """Each of ``functions`` (SX) as a compiled external function, or as it is where it cannot
    be compiled. Missing entries are compiled in parallel, with a line when it starts and one
    when it ends (``notify``, default stderr). ``probes[i]``: inputs inside function i's
    domain at which a loaded library is checked against it (None: small positive values)."""
    probes = list(probes) if probes is not None else [None] * len(functions)
    notify = notify or _stderr
    if os.environ.get(COMPILE_ENV, "1").strip() == "0":
        return list(functions)
    cc = compiler()
    if cc is None:
        _say_once(notify, f"no C compiler found (cc, gcc or $CC): {what} runs interpreted "
                          "(the same results, several times slower)")
        return list(functions)
    root = cache_dir()
    keys = [key(f, cc) for f in functions]
    out: list = [None] * len(functions)
    missing = []
    for i, (f, k) in enumerate(zip(functions, keys)):
        entry = root / f"{f.name()}-{k[:24]}"
        if entry.exists():
            out[i] = _load(entry, f, k, probes[i])
            if out[i] is None:
                _discard(entry)  # stale or corrupt: rebuilt below
        if out[i] is None:
            missing.append(i)
    if not missing:
        return out
    names = ", ".join(functions[i].name() for i in missing)
    notify(f"compiling {what} to C (first use only, about {EXPECTED_COMPILE_S:.0f} s; longer on a busy machine), once "
           f"for this robot and CasADi ({names}; cache {root}) ...")
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=min(len(missing), os.cpu_count() or 1)) as pool:
        jobs = {i: pool.submit(_build, functions[i], keys[i], cc, root) for i in missing}
        failed = []
        for i, job in jobs.items():
            try:
                entry, _ = job.result()
            except CompileError as e:
                failed.append(str(e))
                out[i] = functions[i]
                continue
            out[i] = _load(entry, functions[i], keys[i], probes[i])
            if out[i] is None:  # pragma: no cover - a compiler that miscompiles
                failed.append(f"{functions[i].name()}: the compiled library does not reproduce the function")
                _discard(entry)
                out[i] = functions[i]
    if failed:
        notify(f"compilation failed ({failed[0]}): {what} runs interpreted where it failed (the same results, slower)")
    else:
        notify(f"compiled {what} in {time.perf_counter() - t0:.1f} s (cached for the next runs)")
    return out


@lru_cache(maxsize=1)
def source_hash() -> str:
    """sha256 of robonova's own source and data files (every .py, .toml and .urdf of the
    package): any change of the code or the shipped data that builds a function is a new memo."""
    # the package and this subpackage (imported before this module is), wherever each lives
    roots = {Path(d) for name in ("robonova", __package__ or "robonova.planners") for d in sys.modules[name].__path__}
    h = hashlib.sha256()
    for root in sorted(roots):
        for f in sorted(p for ext in ("*.py", "*.toml", "*.urdf") for p in root.rglob(ext)):
            h.update(str(f.relative_to(root.parent)).encode())
            h.update(b"\0")
            h.update(f.read_bytes())
            h.update(b"\0")
    return h.hexdigest()


def memo(name: str, inputs: str, build: Callable[[], Any]):
    """The CasADi function ``build()`` makes, kept serialized in the cache (``memo/``) under the
    sha256 of CasADi's version, robonova's source and data (``source_hash``), ``name`` and
    ``inputs`` (a text of everything else it depends on): building the instant model in Python
    costs a good part of a whole-process ``plan --optimize`` (docs/optimizer.md, "The compiled model"),
    deserializing it a tenth. The entry holds the sha256 of its text, checked when read; an
    entry that fails the check or does not deserialize is built again and replaced."""
    ca = optional.load("casadi")

    h = hashlib.sha256()
    for part in (f"robonova-memo {FORMAT}", ca.CasadiMeta.version(), source_hash(), name, inputs):
        h.update(part.encode())
        h.update(b"\0")
    path = cache_dir() / "memo" / f"{name}-{h.hexdigest()[:24]}.casadi"
    try:
        digest, _, text = path.read_text(encoding="utf-8").partition("\n")
        if hashlib.sha256(text.encode()).hexdigest() == digest:
            return ca.Function.deserialize(text)
    except (OSError, RuntimeError, ValueError):
        pass
    f = build()
    try:
        text = f.serialize()
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.write(hashlib.sha256(text.encode()).hexdigest() + "\n" + text)
        os.replace(tmp, path)  # atomic: a reader sees the old entry, none, or this one
    except OSError:  # a read-only cache: built each time, as without the memo
        pass
    return f
