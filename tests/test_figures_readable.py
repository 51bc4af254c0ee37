"""The figures are readable: the joint legends beside the axes (not over the curves), the heat
map's axes with units, its numbers white on dark cells and black on light ones, its colours
telling apart the points of a sweep that fails everywhere, and the record plot with a time
axis and every measured point."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from robonova.figures import gait, record, sweep
from robonova.planners import params, plan
from robonova.robot import calibration
from robonova.servo.record import write_record
from robonova.sweeps.sweep import RESULT_COLUMNS


def _captured(monkeypatch, module):
    """The figure ``module``'s plot function saves (drawn, so that extents are known)."""
    figs = []

    def keep(fig, path):
        fig.canvas.draw()
        figs.append(fig)
        return path
    monkeypatch.setattr(module, "save", keep)
    return figs


def test_the_joint_legends_stand_beside_their_axes(monkeypatch, robot, tmp_path):
    figs = _captured(monkeypatch, gait)
    gait.plot_gait(plan.plan(params.load_preset("default").replace(steps=2)), tmp_path / "w.png", robot)
    fig = figs[0]
    legs = [ax for ax in fig.axes if ax.get_ylabel().endswith("leg [rad]")]
    assert len(legs) == 2
    for ax in legs:
        box, legend = ax.get_window_extent(), ax.get_legend().get_window_extent()
        assert legend.x0 >= box.x1 - 1  # right of the axes: no curve under it
        assert legend.x1 <= fig.bbox.x1 + 1  # and inside the figure


def _sweep_csv(path, values):
    """A 3 x 3 sweep of step_length x body_height with these ZMP margins (m)."""
    header = ["point", "step_length", "body_height", *RESULT_COLUMNS]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        k = 0
        for h in (0.15, 0.16, 0.17):
            for s in (0.02, 0.04, 0.06):
                row = {c: "" for c in header}
                row.update(point=k, step_length=s, body_height=h, status="fail", zmp_margin=values[k],
                           joint_limit_margin=0.2, singular_margin=0.02)
                w.writerow([row[c] for c in header])
                k += 1
    return path


@pytest.mark.parametrize("values", [np.linspace(-0.0065, -0.0055, 9), np.linspace(-0.004, 0.012, 9)],
                         ids=["all-failing", "mixed"])
def test_the_heat_map_has_units_readable_numbers_and_tells_points_apart(monkeypatch, tmp_path, values):
    figs = _captured(monkeypatch, sweep)
    sweep.plot_sweep(_sweep_csv(tmp_path / "s.csv", values), tmp_path / "s.png")
    ax = figs[0].axes[0]
    assert ax.get_xlabel() == "step_length [m]" and ax.get_ylabel() == "body_height [m]"
    mesh = ax.collections[0]
    rgba = mesh.cmap(mesh.norm(mesh.get_array().ravel()))
    # the cells differ: the worst and the best of a failing sweep are not one red
    assert np.abs(rgba[0, :3] - rgba[-1, :3]).max() > 0.3
    if values.max() < 0:
        assert all(r > g for r, g, _, _ in rgba)  # still the failing colours: red to orange
    else:  # yellow at 0: the passing cells green, the failing red
        for v, (r, g, _, _) in zip(mesh.get_array().ravel(), rgba):
            if abs(v) > 0.5:  # mm: yellow near 0
                assert (g > r) == (v > 0), v
    for text, c in zip(ax.texts, rgba):
        lum = sum(w * (x / 12.92 if x <= 0.04045 else ((x + 0.055) / 1.055) ** 2.4)
                  for w, x in zip((0.2126, 0.7152, 0.0722), c[:3]))
        # the number contrasts with its cell at least 4.5 : 1 (WCAG AA)
        ink = 1.0 if text.get_color() == "white" else 0.0
        contrast = (max(lum, ink) + 0.05) / (min(lum, ink) + 0.05)
        assert contrast >= 4.5, (text.get_text(), text.get_color(), c)


def test_text_colour_is_white_on_dark_and_black_on_light():
    assert sweep.text_colour((0.65, 0.0, 0.15, 1.0)) == "white"  # RdYlGn's deep red
    assert sweep.text_colour((1.0, 1.0, 0.75, 1.0)) == "black"  # its yellow
    assert sweep.text_colour((0.0, 0.41, 0.22, 1.0)) == "white"  # its deep green


def test_the_record_plot_has_a_time_axis_and_every_measured_point(monkeypatch, tmp_path):
    calib = calibration.load("default")
    joints = ["l_knee", "r_knee", "l_hip_pitch", "r_hip_pitch", "l_ankle_pitch"]
    rng = np.random.default_rng(3)
    rows, k = [], 0
    for f in range(60):  # 3 s at 20 frames/s, one servo read a frame, in turn
        t = f * 0.05
        for j in joints:
            desired = int(calib.to_pulses([j], [0.3 * np.sin(t)])[0])
            measured = desired + int(rng.integers(-5, 5)) if joints[f % len(joints)] == j else None
            rows.append((t, calib[j].id, j, desired, measured))
            k += measured is not None
    path = tmp_path / "rec.csv"
    write_record(path, rows, calib)
    figs = _captured(monkeypatch, record)
    record.plot_record(path, tmp_path / "rec.png")
    fig = figs[0]
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == len(joints)
    drawn = sum(len(line.get_xdata()) for ax in shown for line in ax.get_lines() if line.get_label() == "measured")
    assert drawn == k == 60
    bottom = [ax for ax in shown if ax.get_xlabel()]
    assert bottom and all(ax.get_xlabel().startswith("t [s]") for ax in bottom)
    assert all(ax.get_ylabel() == "angle [rad]" for ax in shown)
    assert "60 readings, one every 0.25 s per joint" in fig._suptitle.get_text()
