"""``robonova tune`` given hostile requests: a one-line JSON error, never a 500 (issue 20)."""

from __future__ import annotations

import errno
import http.client
import json

import pytest

from robonova import files
from robonova.tune import Session, Tune, TuneServer


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("tune-hostile")


@pytest.fixture(scope="module")
def server(robot_ff, out_dir):
    s = TuneServer(Tune(Session(robot_ff, out_dir=out_dir)), "127.0.0.1", 0).start()
    yield s
    s.stop()


def call(server, path, body: bytes | None = None, headers=None, token=True):
    """(status, reply): raw bytes out, any header (http.client sends latin-1)."""
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=120)
    h = {"Content-Type": "application/json", **({"X-Robonova-Token": server.tune.token} if token else {}),
         **(headers or {})}
    conn.request("POST" if body is not None else "GET", path, body=body, headers=h)
    r = conn.getresponse()
    raw = r.read()
    conn.close()
    try:
        return r.status, json.loads(raw)
    except ValueError:
        return r.status, raw.decode("utf-8", "replace")


def test_a_token_that_is_not_ascii_is_refused_not_a_500(server):
    assert call(server, "/api/state?token=%C3%A9t%C3%A9", token=False)[0] == 200  # loopback: no token needed to read
    status, reply = call(server, "/api/plan?token=%C3%A9", b'{"values": {}}', token=False)
    assert status == 403 and "token" in reply["error"]
    status, reply = call(server, "/api/plan", b'{"values": {}}', headers={"X-Robonova-Token": "\u00e9t\u00e9"}, token=False)
    assert status == 403 and "token" in reply["error"]


@pytest.mark.parametrize("body, why", [
    (b"[" * 100_000 + b"]" * 100_000, "nested more than 64 deep"),
    (b'{"values": {}, "seq": ' + b"[" * 500 + b"]" * 500 + b"}", "nested more than 64 deep"),
    (b'{"values": {"step_length": ' + b"9" * 400 + b"}}", "a number of 400 characters (999999999999…)"),
    (b'{"values": {"step_length": 1e400}}', "1e400 is not a finite number"),
])
def test_a_body_too_deep_or_a_number_too_long_is_a_400(server, body, why):
    status, reply = call(server, "/api/plan", body)
    assert status == 400 and reply["error"] == f"the request's body is not JSON robonova reads: {why}"


def test_a_huge_zmp_margin_is_a_400(server):
    status, reply = call(server, "/api/optimize", b'{"zmp_margin": ' + b"9" * 400 + b"}")
    assert status == 400 and "a number of 400 characters" in reply["error"]


@pytest.mark.parametrize("where", ["table", "preset"])
def test_a_save_into_a_full_folder_is_a_507_and_leaves_no_file(server, out_dir, monkeypatch, where):
    assert call(server, "/api/plan", b'{"values": {}}')[0] == 200
    before = sorted(p.name for p in out_dir.iterdir())
    real, calls = files.os.fsync, []

    def no_space(fd):  # a full disk: fsync is where a write finds it out (the data reach the disk)
        calls.append(fd)
        if where == "table" or len(calls) > 2:  # the pair's two files, then the preset
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)

    monkeypatch.setattr(files.os, "fsync", no_space)
    status, reply = call(server, "/api/save", b'{"name": "full"}')
    monkeypatch.undo()
    named = out_dir / ("full.csv" if where == "table" else "full.toml")
    assert status == 507 and reply["error"].startswith(f"not saved: {named}")
    assert reply["error"].endswith(": No space left on device") and "state" in reply
    assert sorted(p.name for p in out_dir.iterdir()) == before  # no partial save, no temporary file


def test_a_save_into_a_folder_it_cannot_write_in_is_a_400_not_the_tokens_403(server, out_dir, monkeypatch):
    # docs/tuner.md: 403 is a missing token or a foreign Host; a folder the save cannot write in
    # is the user's to fix (check_writable's refusal, or EACCES/EROFS met while writing)
    assert call(server, "/api/plan", b'{"values": {}}')[0] == 200
    before = sorted(p.name for p in out_dir.iterdir())

    def read_only(fd):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(files.os, "fsync", read_only)
    status, reply = call(server, "/api/save", b'{"name": "ro"}')
    monkeypatch.undo()
    assert status == 400 and reply["error"] == f"not saved: {out_dir / 'ro.csv'}: Read-only file system"
    assert sorted(p.name for p in out_dir.iterdir()) == before
    monkeypatch.setattr(files.os, "access", lambda path, mode: False)
    status, reply = call(server, "/api/save", b'{"name": "ro"}')
    monkeypatch.undo()
    assert status == 400 and "cannot write in" in reply["error"]
