"""Plan a short walk, preview it as one offline HTML page, and send it to the servo bus
emulator, reading the servos back as they walk; plot desired against measured.

    python examples/preview_and_emulate.py [OUT_DIR]      # default: the current directory

The emulator is ``robonova emulate`` (18 HSR-8498HB servos on a pseudo-terminal), started here
as a second program as you would in a second terminal; the send is what ``robonova send
walk.csv --port /dev/pts/N --record record.csv`` does: the safety gate first, a ramp from where
the servos are, then the frames in real time. Open walk.html in a browser: its menu switches
the camera (corner, side, front, top, follow).
"""

import subprocess
import sys
from pathlib import Path

from robonova import load, preview
from robonova import table as gait_table
from robonova.figures import plot_file
from robonova.planners import params, plan
from robonova.robot import calibration
from robonova.servo import gate, sender
from robonova.servo.bus import ServoBus
from robonova.servo.record import write_record

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)
# the emulator starts (in its own process) while this one plans
emulator = subprocess.Popen([sys.executable, "-m", "robonova", "emulate", "--serve-for", "120"],
                            stdout=subprocess.PIPE, text=True)
try:
    robot = load(free_flyer=True)
    table = plan.plan(params.load_preset("default").replace(steps=0), robot, preset="default")  # 2 s: two half steps
    gait_table.write(table, out / "walk.csv")
    preview.html(table, out / "walk.html", robot, view="follow")  # no server, no network: one file
    print(f"wrote walk.csv and walk.html ({(out / 'walk.html').stat().st_size / 1e6:.1f} MB): {table.duration:.1f} s, "
          f"{table.summary.distance * 100:.0f} cm")

    calib = calibration.load("default")
    frames = sender.plan_frames(table, calib, read=True)  # resampled for the bus, one servo read back a frame
    gate.check(frames, table, calib, robot)  # limits, speed, resampling, balance: raises UnsafeTable
    port = emulator.stdout.readline().strip()  # it prints its pseudo-terminal's path
    print(f"emulator on {port}; sending {len(frames.t)} frames at {frames.rate:.1f} frames/s")
    # the emulator shares the CPU with this script: more patience than a real bus needs
    # (send's defaults: 0.1 s for an echo, 0.1 s behind the schedule at most)
    with ServoBus.open(port, timeout=0.5) as bus:
        result = sender.send(bus, frames, calib, record=True, max_late=0.5)
finally:
    emulator.terminate()
    emulator.wait(timeout=10)
if result.late_stop is not None:
    sys.exit(f"the stream fell {result.late_stop * 1000:.0f} ms behind its schedule: a busy machine?")
if result.interrupted:
    sys.exit("stopped at a frame boundary")
j = result.jitter()
print(f"sent {result.frames} frames ({result.commands} commands) in {result.elapsed:.2f} s, late by "
      f"{j['mean_ms']:.2f} ms on average; {sum(m is not None for *_, m in result.record)} positions read back")
write_record(out / "record.csv", result.record, calib)
plot_file(out / "record.csv", out / "record.png")
print(f"wrote record.csv and record.png in {out}")
