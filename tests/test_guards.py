"""Tests that fail when the line they protect is wrong (issue 20, "Tests that do not catch the
bug they are there for"). Each names the line and the one-line bug it catches; each was
checked by making that bug and seeing the test fail.

- ``send`` ramps at the ramp's rate (``sender.ramp_rate``), not the walk's ``--rate``;
- a late bus stops streaming at the late frame (``sender.send``'s ``break``);
- the simulator's fall counts a torso that sinks below 70 % of its height (``metrics.judge_run``'s
  ``low``);
- "feet flat" is judged with the 2 mm margin the docs promise (``Criteria.flat_margin``);
- ``write_pair`` fsyncs each file before renaming it; a bounded read refuses a file one byte
  over its bound (``files.read_bytes``'s ``limit + 1``);
- a sweep's resume fingerprint holds the seed (tests/test_sweep_resume.py); the compiled
  model's cache key holds the compiler flags (``codegen.key``).
"""

from __future__ import annotations

import os
import re
from dataclasses import replace

import numpy as np
import pytest

from robonova import files
from robonova import table as gait_table
from robonova.cli import main
from robonova.planners import params, plan
from robonova.robot import calibration
from robonova.servo import protocol as P
from robonova.servo import sender
from robonova.servo.emulator import BusEmulator, Faults

CALIB = calibration.load("default")
IDS = sorted(CALIB.ids.values())


@pytest.fixture(scope="module")
def walk(gate_walk):
    return gate_walk  # tests/conftest.py: short, and balanced enough for the gate


@pytest.fixture
def walk_file(tmp_path, walk):
    path = tmp_path / "walk.csv"
    gait_table.write(walk, path)
    return path


def moves(log):
    """(servo id, pulse) of every move command the emulator received, in order."""
    return [(f[1], (f[2] << 8) | f[3]) for _, f in log if f[1] <= P.MAX_ID]


def start_pulses(table):
    pulses = CALIB.to_pulses(list(CALIB.ids), table.commanded[0])
    return {CALIB[j].id: int(p) for j, p in zip(CALIB.ids, pulses)}


# --- send ---------------------------------------------------------------------------------------

def held(table, seconds=1.0):
    """``table``'s first row held for ``seconds``: a table any rate resamples exactly."""
    n = round(seconds / table.sample_period) + 1
    rows = lambda a: np.tile(a[0], (n, 1))  # noqa: E731
    return replace(table, t=np.arange(n) * table.sample_period, phase=np.array(["double"] * n), base=rows(table.base),
                   l_sole=rows(table.l_sole), r_sole=rows(table.r_sole), com=rows(table.com), zmp=rows(table.zmp),
                   joints=rows(table.joints), targets=rows(table.commanded), summary=None, yaw=rows(table.yaws))


def test_send_ramps_at_the_ramps_rate_not_the_walks(walk, tmp_path, capsys):
    # at --rate 2 a ramp at the walk's rate would step 63 µs a frame where 16 µs is the bound
    table = held(walk)
    path = tmp_path / "still.csv"
    gait_table.write(table, path)
    plan_ = sender.plan_frames(table, CALIB, rate=2.0)
    rate = sender.ramp_rate(plan_)
    assert rate > 10  # the bus's rate for every servo
    with BusEmulator(ids=IDS) as em:  # every servo at 1500 µs, far from the walk's crouch
        code = main(["send", str(path), "--port", em.path, "--rate", "2"])
        log = list(em.log)
    assert code == 0, capsys.readouterr().err
    got = moves(log)
    bound = 1.5 * sender.RAMP_SPEED / rate + np.radians(0.1)  # eased in and out: 1.5 x the mean speed
    steepest = 0.0
    for j, name in enumerate(plan_.joints):
        sid = int(plan_.ids[j])
        first = int(plan_.pulses[0, j])
        seq = [p for i, p in got if i == sid]
        if first == 1500 or first not in seq:
            continue
        ramp = [1500] + seq[:seq.index(first) + 1]  # from where it stood to the walk's first row
        q = CALIB.from_pulses([name] * len(ramp), ramp)
        steepest = max(steepest, float(np.abs(np.diff(q)).max()))
    assert 0 < steepest <= bound, (np.degrees(steepest), np.degrees(bound))


def test_a_late_bus_sends_nothing_after_the_late_frame(walk, walk_file, capsys):
    plan_ = sender.plan_frames(walk, CALIB)
    total = sum(len(plan_.commands(k)) for k in range(len(plan_.t)))
    faults = Faults(garbage_every=1)  # noise before every echo: the line carries less than planned
    with BusEmulator(ids=IDS, pulses=start_pulses(walk), real_timing=True, faults=faults) as em:
        code = main(["send", str(walk_file), "--port", em.path, "--no-ramp", "--max-late", "0.05"])
        log = list(em.log)
    err = capsys.readouterr().err
    assert code == 1 and "behind its schedule (bound 50 ms" in err
    frames = int(re.search(r"sent (\d+) frames", err).group(1))
    assert 1 <= frames < len(plan_.t)
    # exactly the frames before the late one: frame 0 (every servo set), then frames 1 .. frames-1
    want = [c for k in range(frames) for c in plan_.commands(k)]
    assert moves(log) == [(int(i), int(p)) for i, p in want]
    assert len(moves(log)) < total


# --- the simulator's verdict ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def stand():
    """A still pose simulated once (real MuJoCo, 2 s), with its trace: the verdicts below are
    judged on edits of that trace."""
    from robonova.sim import SimParams, simulate

    walk_ = plan.plan(params.load_preset("default").replace(steps=0))
    n = 21
    rows = lambda a: np.tile(a, (n, 1))  # noqa: E731
    table = replace(walk_, t=np.arange(n) * 0.05, phase=np.array(["double"] * n), base=rows(walk_.base[0]),
                    l_sole=rows(walk_.l_sole[0]), r_sole=rows(walk_.r_sole[0]), com=rows(walk_.com[0]),
                    zmp=rows(walk_.zmp[0]), joints=rows(walk_.joints[0]), meta={}, targets=None, yaw=None)
    params_ = SimParams(settle_time=0.5, hold_time=0.5)
    result, trace = simulate(table, params_, return_trace=True)
    from robonova.sim import metrics
    from robonova.sim.model import build

    sm = build(None, params_)
    return table, trace, metrics.sole_rectangles(sm), sm.mass, result


def judge(stand, trace):
    from robonova.sim import metrics

    table, _, rects, mass, _ = stand
    return metrics.judge_run(trace, table, rects, mass)


def test_the_stand_as_simulated_is_upright_and_flat(stand):
    r = stand[4]
    assert not r.fell and r.feet_flat and r.support_margin > 0.005


def test_a_torso_that_sinks_to_half_its_height_fell(stand):
    _, trace, *_ = stand
    q = trace.qpos.copy()
    after = trace.t >= 0.5
    q[after, 2] = 0.5 * trace.start_height  # upright (no tilt), at half its height
    r = judge(stand, replace(trace, qpos=q))
    assert r.fell and r.fall_time == pytest.approx(float(trace.t[after][0]))
    assert r.fall_cause == "torso dropped to 50% of its height"
    q[after, 2] = 0.75 * trace.start_height  # above the 70 % bound: not a fall
    assert not judge(stand, replace(trace, qpos=q)).fell


@pytest.mark.parametrize("inside_mm, flat", [(1.0, False), (3.0, True)])
def test_feet_flat_needs_the_cop_2mm_inside(stand, inside_mm, flat):
    # the CoP moved to inside_mm behind the front edge of the soles: between 0 and the docs' 2 mm
    # the feet are not flat (a 0 margin would call 1 mm flat)
    table, trace, rects, *_ = stand
    front = max(rects["left"][:, 0].max(), rects["right"][:, 0].max())
    toes = np.einsum("kij,j->ki", trace.sole_pose[:, 0], [front, 0.0, 0.0, 1.0])[:, 0]
    toes = np.minimum(toes, np.einsum("kij,j->ki", trace.sole_pose[:, 1], [front, 0.0, 0.0, 1.0])[:, 0])
    cop = trace.cop.copy()
    ok = np.isfinite(cop[:, 0])
    cop[ok, 0] = toes[ok] - inside_mm / 1000
    sole_cop = trace.sole_cop.copy()
    sole_cop[..., 0] = np.where(np.isfinite(sole_cop[..., 0]), (toes - inside_mm / 1000)[:, None], np.nan)
    r = judge(stand, replace(trace, cop=cop, sole_cop=sole_cop))
    assert r.support_margin == pytest.approx(inside_mm / 1000, abs=0.0003)  # the premise
    assert r.feet_flat is flat


# --- files ------------------------------------------------------------------------------------------

def test_write_pair_fsyncs_each_file_before_renaming_it(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        real_fsync(fd)

    def rename(src, dst, **kw):
        events.append(("replace", str(dst)))
        real_replace(src, dst, **kw)

    monkeypatch.setattr(files.os, "fsync", fsync)
    monkeypatch.setattr(files.os, "replace", rename)
    a, b = tmp_path / "walk.csv", tmp_path / "walk.json"
    files.write_pair((a, "table\n"), (b, "{}\n"))
    monkeypatch.undo()
    renames = [i for i, e in enumerate(events) if e[0] == "replace"]
    syncs = [i for i, e in enumerate(events) if e[0] == "fsync"]
    assert [events[i][1] for i in renames] == [str(a), str(b)]
    assert len(syncs) >= 2 and max(syncs[:2]) < renames[0]  # both files' data on disk before either name
    assert a.read_text() == "table\n" and b.read_text() == "{}\n"


def test_a_bounded_read_refuses_a_file_one_byte_over_its_bound(tmp_path):
    f = tmp_path / "x.csv"
    f.write_bytes(b"a" * 1024)
    assert files.read_bytes(f, limit=1024) == b"a" * 1024  # at the bound: read whole
    f.write_bytes(b"a" * 1025)
    with pytest.raises(files.InvalidInput, match=r"x.csv: larger than 1 KiB: not a file robonova reads"):
        files.read_bytes(f, limit=1024)
    with pytest.raises(files.InvalidInput, match="larger than 1 KiB"):
        files.read_text(f, limit=1024)


# --- the compiled model's cache key ---------------------------------------------------------------

def test_the_compiled_functions_cache_key_holds_the_compiler_flags(monkeypatch):
    ca = pytest.importorskip("casadi")
    from robonova.planners import codegen

    x = ca.SX.sym("x", 2)
    f = ca.Function("guard_fn", [x], [ca.sin(x[0]) * x[1]])
    k = codegen.key(f, ("cc", "gcc 12"))
    monkeypatch.setattr(codegen, "FLAGS", (*codegen.FLAGS, "-ffast-math"))
    assert codegen.key(f, ("cc", "gcc 12")) != k  # a library built with other flags is another entry
    monkeypatch.undo()
    assert codegen.key(f, ("cc", "gcc 12")) == k
