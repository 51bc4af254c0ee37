"""`robonova search` through the CLI: candidates judged by check and the simulator, progress on
stderr, Ctrl-C at a candidate boundary, --resume, the preset written (docs/optimizer.md)."""

from __future__ import annotations

import json

from robonova import cli
from robonova.planners import params
from robonova.sweeps import search

ARGS = ["search", "--steps", "2", "--runs", "2", "--setting", "0.015:0.9:0.01", "--setting", "0.005:0.9:0.01"]


def test_a_stopped_search_resumes_and_writes_its_preset(tmp_path, capsys, monkeypatch):
    out = tmp_path / "found.toml"
    log = tmp_path / "found.search.json"
    real = search.evaluate
    calls = []

    def stop_at_the_second(p0, robot, setting, *a, **kw):
        calls.append(setting)
        if len(calls) == 2:
            raise KeyboardInterrupt  # Ctrl-C inside the second candidate
        return real(p0, robot, setting, *a, **kw)

    monkeypatch.setattr(search, "evaluate", stop_at_the_second)
    assert cli.main(ARGS + ["-o", str(out)]) == 130
    err = capsys.readouterr().err
    assert "candidate 1 of 2" in err and "1 left" in err and "stopped: 1 of 2 candidates judged" in err and "--resume" in err
    assert not out.exists()  # nothing found yet: no preset
    first = json.loads(log.read_text())["candidates"]
    assert len(first) == 1 and first[0]["setting"]["zmp_margin"] == 0.015 and first[0]["runs"] == 2

    calls.clear()
    monkeypatch.setattr(search, "evaluate", lambda *a, **kw: (calls.append(a[2]), real(*a, **kw))[1])
    code = cli.main(ARGS + ["-o", str(out), "--resume"])
    cap = capsys.readouterr()
    assert "resuming: 1 candidates already judged" in cap.err
    assert [s.zmp_margin for s in calls] == [0.005]  # only the one not judged yet
    cands = [search.Candidate.from_dict(c) for c in json.loads(log.read_text())["candidates"]]
    assert [c.setting.zmp_margin for c in cands] == [0.015, 0.005]
    best = search.fastest(cands)
    assert (code == 0) == (best is not None)
    for c in cands:  # every candidate is printed, with its drawn runs that did not walk
        assert f"{c.speed * 100:.2f} cm/s" in cap.out or c.params is None
        for why in c.failed:
            assert why in cap.out
    if best is not None:  # the preset is the fastest passing walk, read back as a config
        p = params.load_config(out, params.load_preset("default"))
        assert p == best.params
        text = out.read_text()
        assert f"--runs 2 --seed 0: {best.walked:.0%} walked" in text and "robonova check: passes" in text
        assert f"fastest passing: {best.speed * 100:.2f} cm/s" in cap.out


def test_resume_refuses_a_log_of_another_search(tmp_path, capsys):
    log = tmp_path / "s.json"
    log.write_text(json.dumps({"schema": "robonova-search", "params": {}, "runs": 5, "seed": 0, "candidates": []}))
    assert cli.main(ARGS + ["--log", str(log), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "other params, runs" in err and err.count("\n") == 1
    assert cli.main(["search", "--setting", "0.005:0.9", "--resume"]) == 2
    assert "ZMP:ANKLES:CLEARANCE" in capsys.readouterr().err


def test_search_takes_robot_data_and_resumes_only_a_search_for_the_same(tmp_path, capsys):
    # the identify merge's --robot-data on every command: a search judged for other servos is not resumed
    from robonova.robot import robot_data

    data = tmp_path / "my-servos.toml"
    data.write_text("[servo]\nposition_gain = 12.0\n", encoding="utf-8")
    log = tmp_path / "s.search.json"
    p0 = params.load_preset("default").replace(steps=2)
    log.write_text(json.dumps({"schema": "robonova-search", "version": 1, "params": p0.as_dict(), "runs": 2, "seed": 0,
                               "robot_data_sha256": robot_data.load().sha256, "candidates": []}), encoding="utf-8")
    assert cli.main(ARGS + ["--log", str(log), "--resume", "--robot-data", str(data)]) == 2
    err = capsys.readouterr().err
    assert "other robot_data_sha256" in err and "--robot-data" in err and len(err.strip().splitlines()) == 1
