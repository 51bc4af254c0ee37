"""Writing outputs: a path that exists and is not a regular file is refused in one line (never
replaced), a full disk names the file, a URDF the C++ parser refuses is one line (issue 20)."""

from __future__ import annotations

import errno
import os
import stat

import pytest

from robonova import files
from robonova.cli import main
from robonova.errors import InvalidInput
from robonova.planners import params, plan
from robonova.table import write as write_table

ROOT = os.geteuid() == 0


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    d = tmp_path_factory.mktemp("walk")
    write_table(plan.plan(params.load_preset("default").replace(steps=0)), d / "walk.csv")
    return d / "walk.csv"


def special(path, kind):
    """Make ``path`` a ``kind``: a character device (a copy of /dev/null's node), a FIFO or a folder."""
    if kind == "character device":
        if not ROOT:
            pytest.skip("making a device node needs root")
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    elif kind == "FIFO":
        os.mkfifo(path)
    else:
        path.mkdir()
    return path


def kind_of(path) -> str:
    mode = os.lstat(path).st_mode
    return ("character device" if stat.S_ISCHR(mode) else "FIFO" if stat.S_ISFIFO(mode)
            else "folder" if stat.S_ISDIR(mode) else "regular file")


KINDS = ["character device", "FIFO", "folder"]
COMMANDS = {  # the command, the flag naming the output, the output's suffix
    "plan": (["plan", "--steps", "0", "-o", "{out}"], "-o", ".csv"),
    "plot": (["plot", "{walk}", "-o", "{out}"], "-o", ".png"),
    "preview": (["preview", "{walk}", "--html", "{out}"], "--html", ".html"),
    "send": (["send", "{walk}", "--dry-run", "--record", "{out}"], "--record", ".csv"),
}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_output_that_is_not_a_regular_file_is_refused_and_left_as_it_is(walk, tmp_path, capsys, command, kind):
    argv, flag, suffix = COMMANDS[command]
    out = special(tmp_path / f"out{suffix}", kind)
    code = main([a.format(walk=walk, out=out) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"robonova {command}: error: {flag} {out}: is a {kind}"), err
    assert kind_of(out) == kind  # not replaced by a regular file


def test_a_link_to_a_device_is_refused_too(walk, tmp_path, capsys):
    dev = special(tmp_path / "null", "character device")
    (tmp_path / "fig.png").symlink_to(dev)
    assert main(["plot", str(walk), "-o", str(tmp_path / "fig.png")]) == 2
    assert "is a character device" in capsys.readouterr().err
    assert kind_of(dev) == "character device" and (tmp_path / "fig.png").is_symlink()


@pytest.mark.parametrize("kind", KINDS)
def test_the_atomic_writer_itself_refuses_what_is_not_a_regular_file(tmp_path, kind):
    # every writer goes through it: a command that forgot its own check cannot replace a device node
    out = special(tmp_path / "x.csv", kind)
    with pytest.raises(InvalidInput, match=f"x.csv: is a {kind}, not a regular file"):
        files.write_text(out, "text")
    with pytest.raises(InvalidInput, match=f"x.csv: is a {kind}, not a regular file"):
        files.write_pair((tmp_path / "a.csv", "a"), (out, "b"))
    assert kind_of(out) == kind and not (tmp_path / "a.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]  # no temporary file left


def test_a_full_disk_names_the_file(tmp_path, capsys, monkeypatch):
    def no_space(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", no_space)
    out = tmp_path / "walk.csv"
    code = main(["plan", "--steps", "0", "-o", str(out)])
    monkeypatch.undo()
    err = capsys.readouterr().err.strip()
    assert code == 2 and err == f"robonova plan: error: {out}: No space left on device"
    assert list(tmp_path.iterdir()) == []


def test_an_os_error_without_a_file_has_one_colon(capsys, monkeypatch):
    import robonova.cli as cli

    args = cli.build_parser().parse_args(["info"])

    def boom(_):
        raise OSError(errno.EIO, "Input/output error")

    args.func = boom
    monkeypatch.setattr(cli, "build_parser", lambda: type("Parser", (), {"parse_args": lambda self, argv: args})())
    assert cli.main(["info"]) == 2
    assert capsys.readouterr().err.strip() == "robonova info: error: Input/output error"  # was "error:: Input…"


def test_a_urdf_the_parser_refuses_is_one_line(tmp_path, capfd):
    # the C++ URDF parser writes its own errors on file descriptor 2: silenced, the message says it once
    bad = tmp_path / "garbage.urdf"
    bad.write_text("garbage\n", encoding="utf-8")
    assert main(["info", "--urdf", str(bad)]) == 2
    err = capfd.readouterr().err
    assert err.splitlines() == [f"robonova info: error: {bad}: Pinocchio cannot read it (The XML stream does not "
                                "contain a valid URDF model.)"]


def test_models_loaded_in_threads_at_once_leave_stderr_as_it_was():
    # the silencing redirects file descriptor 2: two threads at once must not leave it on /dev/null
    import threading

    from robonova.robot import URDF_PATH
    from robonova.robot.robot import from_text

    text = URDF_PATH.read_text(encoding="utf-8")
    before = os.fstat(2)
    threads = [threading.Thread(target=lambda: [from_text(text, True) for _ in range(8)]) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    after = os.fstat(2)
    assert (after.st_dev, after.st_ino) == (before.st_dev, before.st_ino)


def test_a_link_to_a_regular_file_is_written_through_and_stays_a_link(tmp_path, capsys):
    # the file it points to gets the output; the link was replaced by a regular file, the file it
    # pointed to left as it was
    real = tmp_path / "real"
    real.mkdir()
    (real / "walk.csv").write_text("old\n", encoding="utf-8")
    link = tmp_path / "walk.csv"
    link.symlink_to(real / "walk.csv")
    assert main(["plan", "--steps", "0", "-o", str(link)]) == 0
    assert link.is_symlink() and (real / "walk.csv").read_text(encoding="utf-8").startswith("t,phase,")
    assert main(["check", str(link)]) == 0  # the pair still matches: the sidecar beside the link
    dangling = tmp_path / "fig.png"
    dangling.symlink_to(real / "fig.png")  # to a file not yet there: made there
    assert main(["plot", str(tmp_path / "walk.csv"), "-o", str(dangling)]) == 0
    assert dangling.is_symlink() and (real / "fig.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in real.iterdir()) == ["fig.png", "walk.csv"]  # no temporary file left
