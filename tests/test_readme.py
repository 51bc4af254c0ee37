"""The README's promises: its Python example runs, its quick start is two commands, every
name the public API lists exists, and every example command does what it says, in order."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import robonova

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.M | re.S)


def test_readme_python_examples_run(tmp_path, monkeypatch, capsys):
    blocks = python_blocks(README)
    assert blocks, "README.md has no ```python example"
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert out.strip(), "the README's example prints what it promises"
    assert not re.search(r"\d\.\d{7,}", out), f"a raw float: {out}"  # mass 1.610 kg, not 1.6099999999999997


def test_quick_start_is_two_commands():
    m = re.search(r"^## Quick start\s*$.*?^```[a-z]*\n(.*?)^```", README, re.M | re.S)
    assert m, "README.md has no fenced block under '## Quick start'"
    lines = [ln for ln in m.group(1).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert len(lines) == 2 and "robonova plan" in lines[0] and "pytest" in lines[1]


def test_public_names_exist():
    for name in robonova.__all__:
        assert hasattr(robonova, name), name
    # the names the README's example and prose use
    for name in ("load", "ik", "JOINT_NAMES", "URDF_PATH", "Unreachable", "RobonovaError"):
        assert name in robonova.__all__
    assert robonova.ik.LEG_JOINTS == robonova.joints.LEG


def test_every_command_is_in_the_readme():
    from robonova.cli import COMMANDS

    missing = [c for c in COMMANDS if not re.search(rf"robonova {c}\b", README)]
    assert not missing, f"commands the README never shows: {missing}"


# --- every example command, run in order ----------------------------------------------------
#
# The README's convention (docs/README.md states it, this test enforces it): example
# commands live in ```sh or ```bash blocks (output and other text in ``` or ```text), one command
# a line, a comment after `#`. A comment that says "exit N" is the exit status the command must
# give (default 0); one that says "Ctrl-C" marks a command that runs until interrupted: the test
# waits for its first line (a URL or a path), then sends it SIGINT. No two commands may write
# the same file, and a command must not change a file an earlier one wrote.

COMMAND_BLOCK = re.compile(r"^```(?:sh|bash)\n(.*?)^```", re.M | re.S)

#: what the test runs instead, and why: (pattern, replacement, reason). Every other command runs
#: as the README writes it.
INSTEAD = [
    (r"^pip install -e \. && ", "", "the test environment is this checkout, installed: installing it again changes nothing"),
    (r'^pip install -e "\.\[test\]" && pytest -q$', "pytest -q --collect-only {root}/tests/test_readme.py",
     "pytest -q is this suite: running it inside itself would recurse; collecting proves it is installed and found"),
    (r'^pip install "robonova\[dask\]"$', 'python -c "import distributed, robonova"',
     "the [dask] extra is installed in the test environment: the import proves it"),
    (r"--runs (100|1000)\b", "--runs 2", "100 or 1000 simulated walks take minutes to hours: 2 runs prove the command"),
    (r"--param step_length=0\.01:0\.07:7 --param step_time=0\.8:1\.6:5 --simulate-runs 20",
     "--param step_length=0.02:0.03:2 --param step_time=1.0:1.2:2 --simulate-runs 1",
     "35 points x 20 simulated walks take about an hour: 4 points x 1 walk prove the command"),
    (r"(?<=\s)examples/", "{root}/examples/", "the examples are files of the checkout; the test runs in an empty folder"),
    (r"/dev/ttyAMA0", "{port}", "no robot in CI: `robonova emulate`'s pseudo-terminal stands in for the servo bus"),
    (r"/dev/pts/3", "{port}", "the emulator's pseudo-terminal gets the path the system gives it, not the README's example"),
    (r"^robonova identify ", "robonova identify --joints l_knee ",
     "identifying all 18 servos takes minutes (and the stand-in's servos are ideal): one joint proves the command"),
    (r"tcp://scheduler\.lab:8786", "{scheduler}", "no lab cluster in CI: a Dask LocalCluster (one worker) stands in"),
]

#: a Dask cluster in a process of its own, as tests/test_cluster.py starts one
CLUSTER = """
import logging, sys
from distributed import LocalCluster
with LocalCluster(n_workers=1, processes=True, threads_per_worker=1, dashboard_address=":0",
                  silence_logs=logging.ERROR) as c:
    print(c.scheduler_address, flush=True)
    sys.stdin.read()
"""


def readme_commands(text: str = README) -> list[tuple[str, str]]:
    """(command, comment) of every line of every ```sh / ```bash block, in order."""
    out = []
    for block in COMMAND_BLOCK.findall(text):
        for line in block.splitlines():
            parts = re.split(r"(?:^|\s)#\s?", line, maxsplit=1)
            command, comment = parts[0].strip(), (parts[1].strip() if len(parts) > 1 else "")
            if command:
                out.append((command, comment))
    return out


def written_files(command: str) -> list[str]:
    """The files a command says it writes (-o, --html, --record; plan's sidecar)."""
    words = shlex.split(command)
    out = [words[i + 1] for i, w in enumerate(words[:-1]) if w in ("-o", "--output", "--html", "--record")]
    if words[:2] == ["robonova", "plan"]:
        csv_ = out[0] if out else "walk.csv"
        out = [csv_, csv_[:-4] + ".json"]
    return out


def instead(command: str, **values) -> tuple[str, list[str]]:
    reasons = []
    for pattern, replacement, why in INSTEAD:
        new = re.sub(pattern, replacement.format(**values), command)
        if new != command:
            command = new
            reasons.append(why)
    return command, reasons


def test_readme_commands_are_found_in_every_command_block():
    cmds = readme_commands()
    blocks = COMMAND_BLOCK.findall(README)
    assert len(blocks) >= 10 and len(cmds) >= 40
    assert all(c.startswith(("robonova ", "pip install", "python ")) for c, _ in cmds), cmds
    # the test's own parser: comments split off, the exit status and Ctrl-C read from them
    found = readme_commands("```sh\nrobonova check a.csv   # fails: exit 1\n\n```\n")
    assert found == [("robonova check a.csv", "fails: exit 1")]
    assert readme_commands("```\nrobonova nope\n```\n```text\nrobonova nope\n```\n") == []
    # every stand-in is used (a README edit that drops one must drop it here too)
    for pattern, _, why in INSTEAD:
        assert any(re.search(pattern, c) for c, _ in cmds), f"no README command needs: {why}"


def test_no_two_readme_commands_write_the_same_file():
    """Only the same command again (the quick start's `robonova plan` in the planning section)
    writes a file twice: the same bytes (tested below), so the file keeps its meaning."""
    seen: dict[str, str] = {}
    for command, _ in readme_commands():
        command = re.sub(r"^pip install \S+ && ", "", command)
        for f in written_files(command):
            assert seen.get(f, command) == command, f"{command!r} writes {f}, which {seen[f]!r} wrote"
            seen[f] = command


def _snapshot(folder) -> dict:
    import hashlib

    return {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.rglob("*") if p.is_file()}


def _wait_for(path, pattern: str, proc, timeout: float = 180.0) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        text = "".join(p.read_text(errors="replace") for p in path)
        m = re.search(pattern, text)
        if m:
            return m.group(0)
        if proc.poll() is not None:
            raise AssertionError(f"exited {proc.returncode} before printing {pattern!r}: {text[-2000:]}")
        time.sleep(0.2)
    raise AssertionError(f"no {pattern!r} within {timeout:.0f} s")


@pytest.fixture
def emulated_port(tmp_path):
    """A servo bus emulator on a pseudo-terminal for the commands that need a robot."""
    out = tmp_path / "emulator.out"
    with open(out, "w") as f:
        proc = subprocess.Popen([sys.executable, "-m", "robonova", "emulate"], stdout=f, stderr=subprocess.DEVNULL)
    try:
        yield _wait_for([out], r"/dev/\S+", proc, 60)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(30)


@pytest.fixture
def scheduler():
    proc = subprocess.Popen([sys.executable, "-c", CLUSTER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://"), address
        yield address
    finally:
        proc.stdin.close()
        proc.wait(60)


def test_every_readme_command_runs_in_order(tmp_path, emulated_port, scheduler):
    """Every example command, in the README's order, in one empty folder: it gives the exit
    status its comment says (0 unless "exit N"), writes the files it names, and changes no
    file an earlier command wrote (the same command again writes the same bytes). INSTEAD
    lists what runs in place of what, and why."""
    work = tmp_path / "readme"
    work.mkdir()
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "BROWSER": "true", "MPLBACKEND": "Agg"}  # tune's browser: a program that does nothing
    env.pop("ROBONOVA_TEST_PORT", None)
    done: list[str] = []
    for command, comment in readme_commands():
        run, _ = instead(command, root=ROOT, port=emulated_port, scheduler=scheduler)
        m = re.search(r"\bexit (\d+)", comment)
        expected = int(m.group(1)) if m else 0
        before = _snapshot(work)
        if "Ctrl-C" in comment:
            logs = [work.parent / "server.out", work.parent / "server.err"]
            with open(logs[0], "w") as o, open(logs[1], "w") as e:
                # exec: the shell becomes the command, so Ctrl-C reaches it alone (a shell that waits
                # on it would die of the SIGINT itself)
                proc = subprocess.Popen(f"exec {run}", shell=True, cwd=work, env=env, stdout=o, stderr=e,
                                        start_new_session=True)
            try:
                _wait_for(logs, r"https?://\S+|/dev/\S+", proc)
            finally:
                os.killpg(proc.pid, signal.SIGINT)
                code = proc.wait(60)
            assert code in (0, 130), f"{command!r} (ran {run!r}) stopped with {code}"
        else:
            r = subprocess.run(run, shell=True, cwd=work, env=env, capture_output=True, text=True, timeout=900)
            assert r.returncode == expected, (f"{command!r} (ran {run!r}) exited {r.returncode}, not {expected}:\n"
                                              f"{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
        after = _snapshot(work)
        changed = [str(p.relative_to(work)) for p in before if p in after and after[p] != before[p]]
        assert not changed, f"{command!r} changed {changed}, written by an earlier command ({done})"
        for f in written_files(command):
            assert (work / f).is_file(), f"{command!r} says it writes {f}; it did not"
        if command.startswith("robonova sweep") and "body_height=" in command:
            _sweep_is_as_the_readme_says(work / written_files(command)[0])
        done.append(command)


def _sweep_is_as_the_readme_says(path) -> None:
    """The check sweep's outcome, as the README's prose counts it (pass, fail, out of reach)."""
    import csv

    m = re.search(r"The sweep above maps where the default walk holds: (\d+) of its (\d+) points pass \(.*?\), "
                  r"(\d+) fail .*? and one, .*?, is out of reach", " ".join(README.split()))
    assert m, "the README no longer counts the sweep's outcome: update this test"
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    status = [r["status"] for r in rows]
    unreachable = [r for r in rows if r["status"] == "unreachable"]
    assert (status.count("pass"), len(rows), status.count("fail"), len(unreachable)) == (
        int(m.group(1)), int(m.group(2)), int(m.group(3)), 1), status
