"""A ``--scheduler`` that cannot be used ends ``sweep`` and ``simulate`` with one line, after a
bounded wait, and leaves no "Exception ignored" traceback behind (issue 20)."""

from __future__ import annotations

import gc
import socket
import sys
import threading

import pytest

from robonova.cli import main
from robonova.sweeps import executors

pytest.importorskip("distributed")

SWEEP = ["sweep", "--steps", "0", "--param", "step_length=0.01:0.02:2"]


@pytest.fixture
def silent():
    """A local server that accepts connections and never answers: its address."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    held, stop = [], threading.Event()

    def accept():
        srv.settimeout(0.1)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                continue

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    t.join()
    for c in held:
        c.close()
    srv.close()


def one_line(capsys, argv):
    """(exit status, stderr); an exception ignored in a ``__del__`` counts as printed there."""
    ignored = []
    hook, sys.unraisablehook = sys.unraisablehook, ignored.append
    try:
        code = main(argv)
        gc.collect()  # a half-made Client's __del__ runs here
    finally:
        sys.unraisablehook = hook
    err = capsys.readouterr().err
    return code, err + "".join(f"Exception ignored in {u.object}: {u.exc_value!r}\n" for u in ignored)


@pytest.mark.parametrize("command", [SWEEP, ["simulate", "{walk}", "--runs", "2"]])
def test_a_scheduler_that_accepts_and_never_answers_ends_the_command(silent, capsys, monkeypatch, command, tmp_path):
    monkeypatch.setattr(executors, "TIMEOUT", 0.5)
    if command[0] == "simulate":
        assert main(["plan", "--steps", "0", "-o", str(tmp_path / "walk.csv")]) == 0
        command = [c.format(walk=tmp_path / "walk.csv") for c in command]
    code, err = one_line(capsys, [*command, "--scheduler", silent])
    assert code == 2
    assert err.strip().splitlines()[-1] == (f"robonova {command[0]}: error: --scheduler {silent}: no Dask scheduler "
                                             "answered there within 0.5 s")


@pytest.mark.parametrize("address, why", [("tls://127.0.0.1:1", "TLS expects a `ssl_context`"),
                                          ("ucx://127.0.0.1:1", "UCXConnector")])
def test_a_tls_or_ucx_scheduler_that_cannot_be_used_is_one_line(capsys, address, why):
    code, err = one_line(capsys, [*SWEEP, "--scheduler", address])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Exception ignored" not in err
    assert err.startswith(f"robonova sweep: error: --scheduler {address}: cannot reach a Dask scheduler there (")
    assert why in err


def test_the_probe_works_from_a_running_event_loop(silent, monkeypatch):
    # a notebook calls executors.dask inside its running loop: asyncio.run refuses to run there,
    # and every scheduler, a working one too, was "cannot reach a Dask scheduler there
    # (asyncio.run() cannot be called from a running event loop)"
    import asyncio

    async def inside():
        with pytest.raises(executors.ExecutorError) as e:
            executors.dask(silent, timeout=0.5)
        return str(e.value)

    assert asyncio.run(inside()) == f"--scheduler {silent}: no Dask scheduler answered there within 0.5 s"
