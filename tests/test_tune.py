"""``robonova tune``: its endpoints in process (the same table as ``plan``, the CLI's messages,
saving, the token, POST only, Send through the emulator on a pty), and the page in headless
Chromium (Playwright driving the distribution's /usr/bin/chromium: no browser download)."""

from __future__ import annotations

import io
import json
import shutil
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from robonova import table as gait_table
from robonova.cli import main
from robonova.robot import calibration
from robonova.servo import protocol as P
from robonova.servo.emulator import BusEmulator
from robonova.tune import Session, Tune, TuneServer, is_loopback, parse_listen
from robonova.tune.sending import Sending
from robonova.tune.worker import LatestWorker

CALIB = calibration.load("default")
IDS = sorted(CALIB.ids.values())
#: a walk that passes send's gate, short (1.6 s): tests/test_servo_bus.py's
SHORT = {"steps": 0, "step_time": 0.8, "double_support_time": 0.48, "step_length": 0.02}
#: the thesis-2016 preset over the default one (the walk fails check's ZMP margin and send's gate)
THESIS = {"double_support_time": 0.2, "body_height": 0.17, "hip_rise": 0.005, "foot_height": 0.02,
          "body_overshoot": 0.002, "sample_period": 0.025, "steps": 2}


class Client:
    """JSON requests to a running tuner (loopback only)."""

    def __init__(self, server: TuneServer):
        self.base = f"http://127.0.0.1:{server.port}"
        self.token = server.tune.token

    def call(self, path, body=None, token=True, method=None, headers=None, query_token=False):
        data = None if body is None else json.dumps(body).encode()
        url = self.base + path + (f"?token={self.token}" if query_token else "")
        req = urllib.request.Request(url, data=data, method=method or ("POST" if body is not None else "GET"))
        req.add_header("Content-Type", "application/json")
        if token:
            req.add_header("X-Robonova-Token", self.token)
        for k, v in (headers or {}).items():
            req.add_header(k, v)
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                raw, status = r.read(), r.status
        except urllib.error.HTTPError as e:
            raw, status = e.read(), e.code
        try:
            return status, json.loads(raw)
        except ValueError:
            return status, raw.decode("utf-8", "replace")


def cli(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("tune-out")


@pytest.fixture(scope="module")
def server(robot_ff, out_dir):
    s = TuneServer(Tune(Session(robot_ff, out_dir=out_dir)), "127.0.0.1", 0).start()
    yield s
    s.stop()


@pytest.fixture
def client(server):
    c = Client(server)
    assert c.call("/api/plan", {"values": {}})[0] == 200  # every test starts from the preset
    return c


def test_a_parameter_change_plans_the_table_plan_plans(client, server, tmp_path, capsys):
    status, state = client.call("/api/plan", {"values": {"step_length": 0.04, "steps": 3, "body_height": 0.175}})
    assert status == 200 and state["ok"] in (True, False)
    out = tmp_path / "walk.csv"
    code, _, _ = cli(["plan", "--step-length", "0.04", "--steps", "3", "--body-height", "0.175", "-o", str(out)], capsys)
    assert code == 0
    # the very table: every cell as `plan` writes it
    assert server.tune.session.current.table.to_csv() == out.read_text()
    summary = json.loads(out.with_suffix(".json").read_text())["summary"]
    readouts = {r["key"]: r for r in state["readouts"]}
    assert readouts["zmp"]["value"] == pytest.approx(summary["min_zmp_margin"]["value"] * 1000, abs=1e-9)
    assert readouts["speed"]["value"] == pytest.approx(summary["peak_joint_speed"]["value"], abs=1e-12)
    assert readouts["torque"]["value"] == pytest.approx(summary["peak_torque_ratio"]["value"], abs=1e-12)
    assert readouts["walk_speed"]["value"] == pytest.approx(0.04 * 4 / (5 * 1.0) * 100, abs=1e-9)  # cm/s
    assert state["values"]["steps"] == 3 and state["revision"] == server.tune.session.current.revision


def test_a_failing_walk_is_red_where_check_fails(client, tmp_path, capsys):
    status, state = client.call("/api/plan", {"values": THESIS})
    assert status == 200
    red = {r["key"] for r in state["readouts"] if r["fail"]}
    out = tmp_path / "thesis.csv"
    assert cli(["plan", "--preset", "thesis-2016", "-o", str(out)], capsys)[0] == 0
    code, stdout, _ = cli(["check", str(out), "--json"], capsys)
    failed = {f["check"] for f in json.loads(stdout)["tables"][0]["failures"]}
    assert code == 1 and failed and red == failed and not state["ok"]
    assert len(state["failures"]) == len(json.loads(stdout)["tables"][0]["failures"])


@pytest.mark.parametrize("values, flags", [
    ({"step_length": 0.2}, ["--step-length", "0.2"]),
    ({"double_support_time": 1.2}, ["--double-support-time", "1.2"]),
    ({"sample_period": 0.03}, ["--sample-period", "0.03"]),
    ({"body_height": 0.2, "step_length": 0.08}, ["--body-height", "0.2", "--step-length", "0.08"]),
])
def test_an_invalid_setting_gives_the_cli_message_and_keeps_the_last_walk(client, server, tmp_path, capsys, values,
                                                                           flags):
    good = client.call("/api/state")[1]
    status, reply = client.call("/api/plan", {"values": values})
    code, _, err = cli(["plan", *flags, "-o", str(tmp_path / "w.csv")], capsys)
    assert code == 2 and status == 400
    line = err.strip().splitlines()[-1]
    assert line == f"robonova plan: error: {reply['error']}"
    # the last good walk stays: the same revision, the same readouts
    assert reply["state"]["revision"] == good["revision"] == client.call("/api/state")[1]["revision"]
    assert reply["state"]["readouts"] == good["readouts"]


def test_unknown_parameters_and_bad_bodies_are_400(client):
    status, reply = client.call("/api/plan", {"values": {"stride": 0.03}})
    assert status == 400 and "unknown gait parameter 'stride'" in reply["error"]
    status, reply = client.call("/api/plan", {"values": {"steps": 2.5}})
    assert status == 400 and reply["error"] == "parameter steps = 2.5 must be a whole number"
    req = urllib.request.Request(client.base + "/api/plan", data=b"{not json", method="POST",
                                 headers={"X-Robonova-Token": client.token})
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(req, timeout=30)
    assert e.value.code == 400 and "not JSON" in json.loads(e.value.read())["error"]


def test_save_writes_table_sidecar_and_a_preset_that_plan_reads_back(client, server, out_dir, tmp_path, capsys):
    assert client.call("/api/plan", {"values": {"step_length": 0.035, "foot_height": 0.02, "weight_shift_time": 0.4}})[0] \
        == 200
    status, reply = client.call("/api/save", {"name": "mine"})
    assert status == 200 and reply["names"] == ["mine.csv", "mine.json", "mine.toml"]
    csv, toml = out_dir / "mine.csv", out_dir / "mine.toml"
    saved = gait_table.read(csv)  # a pair `read` accepts (its sha256 matches)
    assert saved.meta["parameters"]["weight_shift_time"] == 0.4
    again = tmp_path / "again.csv"
    assert cli(["plan", "--config", str(toml), "-o", str(again)], capsys)[0] == 0
    assert again.read_text() == csv.read_text()
    # a second save never overwrites: the next free name
    assert client.call("/api/save", {"name": "mine"})[1]["names"][0] == "mine-2.csv"
    for bad in ("../escape", "a/b", "", "x.csv"):
        status, reply = client.call("/api/save", {"name": bad})
        assert status == 400 and "save name" in reply["error"]
    assert not (out_dir.parent / "escape.csv").exists()


def test_writing_and_moving_endpoints_answer_post_only(client, out_dir):
    before = sorted(p.name for p in out_dir.iterdir())
    for path in ("/api/save", "/api/stop", "/api/plan", "/api/optimize", "/api/simulate"):
        status, reply = client.call(path, query_token=True)  # a GET, even with the token
        assert status == 405 and "POST only" in reply["error"], path
    assert sorted(p.name for p in out_dir.iterdir()) == before
    status, reply = client.call("/api/save", {"name": "x"}, token=False)  # a POST without the token
    assert status == 403 and "token" in reply["error"]
    assert sorted(p.name for p in out_dir.iterdir()) == before
    status, reply = client.call("/api/send", {})
    assert status == 409 and "--serial" in reply["error"]


def test_loopback_refuses_foreign_host_names(client):
    assert client.call("/api/state")[0] == 200
    status, reply = client.call("/api/state", headers={"Host": "attacker.example:7010"})
    assert status == 403 and "loopback" in reply["error"]


def test_token_on_every_request_beyond_loopback(robot_ff, tmp_path):
    # the server a non-loopback --listen makes (token_required), bound here to loopback only
    with TuneServer(Tune(Session(robot_ff, out_dir=tmp_path), token_required=True), "127.0.0.1", 0) as s:
        c = Client(s)
        assert "?token=" + s.tune.token in s.url
        for path in ("/", "/api/state", "/api/config", "/static/tune.js", "/static/meshcat/main.min.js"):
            assert c.call(path, token=False)[0] == 403, path
            assert c.call(path, token=False, query_token=True)[0] == 200, path
        assert c.call("/api/state", token=False, headers={"X-Robonova-Token": "wrong"})[0] == 403
        assert c.call("/api/plan", {"values": {}}, token=False)[0] == 403
        assert c.call("/api/plan", {"values": {}})[0] == 200
        assert c.call("/api/save", {"name": "t"}, token=False, query_token=False)[0] == 403
        assert not list(tmp_path.iterdir())
        page = c.call("/", query_token=True)[1]
        assert s.tune.token in page and "https://" not in page and "http://" not in page  # no CDN


def test_the_page_is_installed_with_the_package():
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    from robonova.tune.server import STATIC

    root = Path(__file__).resolve().parents[1]
    config = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "robonova.tune.static" in config["packages"]
    patterns = config["package-data"]["robonova.tune.static"]
    shipped = sorted(f.name for f in STATIC.iterdir() if f.is_file())
    assert shipped == ["index.html", "tune.css", "tune.js"]
    assert all(any(Path(f).match(pat) for pat in patterns) for f in shipped)


def test_listen_addresses():
    assert parse_listen("127.0.0.1:7010") == ("127.0.0.1", 7010)
    assert parse_listen(":0") == ("127.0.0.1", 0) and parse_listen("[::1]:80") == ("::1", 80)
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "192.168.1.7", "10.0.0.1", "robot.local"))
    from robonova.errors import InvalidInput

    with pytest.raises(InvalidInput, match="port"):
        parse_listen("127.0.0.1:http")


def test_the_command_prints_its_url_and_refuses_bad_settings(capsys, tmp_path):
    code, _, err = cli(["tune", "--listen", "127.0.0.1:0", "--no-browser", "--serve-for", "0.2",
                        "--out-dir", str(tmp_path)], capsys)
    assert code == 0 and "robonova tune: open http://127.0.0.1:" in err and "token=" not in err
    # with a robot attached, the token even on loopback (another user could move it)
    code, _, err = cli(["tune", "--listen", "127.0.0.1:0", "--no-browser", "--serve-for", "0.2", "--serial", "loop://",
                        "--out-dir", str(tmp_path)], capsys)
    assert code == 0 and "/?token=" in err and "the robot on loop://: every request needs the token" in err
    code, _, err = cli(["tune", "--step-length", "0.2", "--no-browser", "--serve-for", "0"], capsys)
    assert code == 2 and err.strip() == "robonova tune: error: parameter step_length = 0.2 must be in [-0.12, 0.12] m"
    code, _, err = cli(["tune", "--listen", "127.0.0.1:99999", "--no-browser"], capsys)
    assert code == 2 and "0..65535" in err and "Traceback" not in err


def test_the_worker_runs_the_latest_request_for_everyone_waiting():
    gate, ran = threading.Event(), []

    def fn(x):
        ran.append(x)
        if x == "a":
            gate.wait(10)
        return x.upper()

    w = LatestWorker(fn)
    try:
        fa = w.submit("a")
        time.sleep(0.05)  # "a" is running
        fb, fc = w.submit("b"), w.submit("c")
        gate.set()
        a, b, c = (f.result(10) for f in (fa, fb, fc))
    finally:
        w.close()
    assert ran == ["a", "c"] and w.runs == 2
    assert (a.value, a.superseded) == ("A", False)
    assert (b.value, b.superseded) == ("C", True) and (c.value, c.superseded) == ("C", False)


def test_optimise_moves_the_parameters_and_says_what_is_active(client, server):
    before = client.call("/api/state")[1]
    status, reply = client.call("/api/optimize", {"objective": "margin"})
    assert status == 200, reply
    o = reply["optimizer"]
    assert o["objective"] == "margin" and o["status"] == "Solve_Succeeded" and o["active"]
    assert reply["revision"] > before["revision"] and reply["values"] != before["values"]
    zmp = {r["key"]: r["value"] for r in reply["readouts"]}["zmp"]
    assert zmp == pytest.approx(o["verified_zmp_margin"] * 1000, abs=1e-9) and zmp >= 15.0 - 1e-6
    # the step length and time are the user's with --objective margin
    assert reply["values"]["step_length"] == before["values"]["step_length"]
    status, reply = client.call("/api/optimize", {"objective": "fastest"})
    assert status == 400 and "unknown objective 'fastest'" in reply["error"]


@pytest.fixture(scope="module")
def short_server(robot_ff, tmp_path_factory):
    session = Session(robot_ff, overrides=SHORT, out_dir=tmp_path_factory.mktemp("short"))
    pulses = CALIB.to_pulses(list(CALIB.ids), session.current.table.commanded[0])
    # the emulated robot stands at the walk's first row
    with BusEmulator(ids=IDS, pulses={CALIB[j].id: int(p) for j, p in zip(CALIB.ids, pulses)}) as em:
        s = TuneServer(Tune(session, sending=Sending(em.path, robot_ff)), "127.0.0.1", 0).start()
        yield s, em
        s.stop()


def _wait_state(c, states, timeout=15.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        reply = c.call("/api/send")[1]
        if reply["state"] in states:
            return reply
        time.sleep(0.05)
    raise AssertionError(f"send did not reach {states}: {reply}")


def test_send_streams_the_walk_to_the_emulator_and_stops_at_a_frame_boundary(short_server):
    s, em = short_server
    c = Client(s)
    assert c.call("/api/send")[1]["state"] == "idle"
    status, reply = c.call("/api/send", {})
    assert status == 200 and reply["state"] == "sending"
    done = _wait_state(c, ("done", "failed"))
    assert done["state"] == "done" and done["sent"] == done["frames"]
    # the servos end at the walk's last row (the emulator moves them at the servo's speed)
    last = CALIB.to_pulses(list(CALIB.ids), s.tune.session.current.table.commanded[-1])
    time.sleep(0.3)
    assert [em.servos[CALIB[j].id].target for j in CALIB.ids] == [int(p) for p in last]
    # again, stopped part-way: at a frame boundary, fewer frames than the walk
    n_log = len(em.log)
    assert c.call("/api/send", {})[0] == 200
    assert c.call("/api/send", {})[0] == 400  # one walk at a time
    time.sleep(1.4)  # the read-back, the ramp (1 s at least), some frames
    stopped = c.call("/api/stop", {})[1]
    assert stopped["state"] == "stopped" and "frame boundary" in stopped["message"]
    assert 0 <= stopped["sent"] < stopped["frames"]
    frames = [f for _, f in list(em.log)[n_log:]]
    assert all(len(f) == P.FRAME_LEN for f in frames)  # no frame cut short


def test_send_applies_send_gate(short_server, tmp_path, capsys):
    s, _ = short_server
    c = Client(s)
    try:
        assert c.call("/api/plan", {"values": THESIS})[0] == 200
        status, reply = c.call("/api/send", {})
        path = tmp_path / "w.csv"
        gait_table.write(s.tune.session.current.table, path)
        code, _, err = cli(["send", str(path), "--dry-run"], capsys)
        assert code == 2 and status == 400
        assert err.strip().splitlines()[-1] == f"robonova send: error: {reply['error']}"
        assert c.call("/api/send")[1]["state"] in ("idle", "done", "stopped")  # nothing was sent
    finally:
        c.call("/api/plan", {"values": SHORT})


def test_send_to_a_port_that_cannot_be_opened_is_one_line(robot_ff, tmp_path, capsys):
    missing = str(tmp_path / "no-such-port")
    session = Session(robot_ff, overrides=SHORT, out_dir=tmp_path)
    with TuneServer(Tune(session, sending=Sending(missing, robot_ff)), "127.0.0.1", 0) as s:
        status, reply = Client(s).call("/api/send", {})
    path = tmp_path / "w.csv"
    gait_table.write(session.current.table, path)
    code, _, err = cli(["send", str(path), "--port", missing], capsys)
    assert status == 400 and code == 2 and missing in reply["error"]
    assert err.strip().splitlines()[-1] == f"robonova send: error: {reply['error']}"


def test_simulate_judges_the_walk_as_simulate_does(short_server, tmp_path, capsys):
    s, _ = short_server
    c = Client(s)
    status, reply = c.call("/api/simulate", {})
    assert status == 200
    path = tmp_path / "w.csv"
    gait_table.write(s.tune.session.current.table, path)
    code, out, _ = cli(["simulate", str(path), "--json"], capsys)
    nominal = json.loads(out)["nominal"]
    assert reply["walked"] == nominal["walked"] == (code == 0)
    assert reply["distance"] == pytest.approx(nominal["distance"], abs=1e-12)
    assert reply["feet_flat"] == nominal["feet_flat"] and reply["mode"] == "sent"


# --- the page in a real browser -------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip("Chromium (Debian package chromium) is not installed")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        yield b
        b.close()


def test_the_page_moves_the_step_length_and_shows_the_new_walk(browser, server, client):
    from PIL import Image

    page = browser.new_page(viewport={"width": 900, "height": 640})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(f"http://127.0.0.1:{server.port}/", wait_until="domcontentloaded")
    page.wait_for_function("window.tune && tune.ready && tune.sceneRevision === tune.revision", timeout=30000)
    before = page.evaluate("({r: tune.revision, speed: tune.readouts.walk_speed.value, "
                           "zmp: tune.readouts.zmp.value, digest: tune.sceneDigest})")
    assert page.locator("#readout-walk_speed .value").inner_text().startswith("2.50")
    page.locator('input[type=range][name="step_length"]').fill("0.05")
    page.wait_for_function(f"tune.revision > {before['r']} && tune.sceneRevision === tune.revision", timeout=30000)
    after = page.evaluate("({r: tune.revision, speed: tune.readouts.walk_speed.value, "
                          "zmp: tune.readouts.zmp.value, digest: tune.sceneDigest})")
    assert after["speed"] == pytest.approx(0.05 * 5 / 6 * 100, abs=1e-9)  # 5 steps of L_p in 6 s: cm/s
    assert after["zmp"] != before["zmp"] and after["digest"] != before["digest"]
    assert page.locator("#readout-walk_speed .value").inner_text().startswith("4.17")
    assert page.input_value('input[name="step_length-number"]') == "0.05"
    # an invalid value: the CLI's message on the page, the last good walk kept
    page.locator('input[name="step_length-number"]').fill("0.2")
    page.wait_for_function("tune.errors > 0", timeout=30000)
    assert "parameter step_length = 0.2 must be in [-0.12, 0.12] m" in page.locator("#message").inner_text()
    assert page.evaluate("tune.revision") == after["r"] and page.evaluate("tune.readouts.zmp.value") == after["zmp"]
    assert page.locator("#param-step_length").get_attribute("class") == "param bad"
    # the scene is drawn: the 3-D pane's screenshot is neither blank nor one colour
    shot = Image.open(io.BytesIO(page.locator("#scene").screenshot())).convert("RGB")
    pixels = np.asarray(shot, dtype=float)
    assert pixels.std() > 10 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200
    # Optimise (margin): the sliders move to the optimum, sent back as the optimiser gave them
    page.locator('input[name="step_length-number"]').fill("0.03")
    page.wait_for_function(f"tune.revision > {after['r']}", timeout=30000)
    height = page.input_value('input[name="body_height-number"]')
    page.click("#opt-margin")
    page.wait_for_function("document.getElementById('result').textContent.includes('active: ')", timeout=120000)
    state = client.call("/api/state")[1]
    assert page.input_value('input[name="body_height-number"]') != height
    assert page.evaluate("values()") == state["values"]  # every digit: touching a slider keeps the optimum
    assert page.evaluate("tune.revision") == state["revision"]
    assert not errors
    assert all(u.startswith(f"http://127.0.0.1:{server.port}/") or u.startswith("data:") for u in requests)
    page.close()
