"""``robonova simulate``'s words: one run's figures, and the robustness runs as a table of
what was drawn against what came of it (every run in full: ``--json``). docs/simulation.md
defines the figures; ``robonova.sim.metrics`` computes them."""

from __future__ import annotations

import math

import numpy as np

#: the drawn figures shown (robonova.sim.robust.Ranges): label, the run's value, its text
FACTORS = (
    ("floor friction", lambda p: p["friction"], lambda v: f"{v:.2f}"),
    ("torso mass", lambda p: p["torso_mass_scale"], lambda v: f"{(v - 1) * 100:+.0f} %"),
    ("servo gain", lambda p: p["position_gain"], lambda v: f"{v:.1f} N·m/rad"),
    ("supply voltage", lambda p: p["voltage"], lambda v: f"{v:.2f} V"),
    ("command latency", lambda p: p["latency"], lambda v: f"{v * 1000:.1f} ms"),
    ("contact softness", lambda p: p["solref"][0], lambda v: f"{v * 1000:.1f} ms"),
)


def _deg(x: float) -> float:
    return math.degrees(x)


def _mm(x: float) -> str:
    return f"{x * 1000:.1f} mm"


def flat_text(r, flat_margin: float) -> str:
    """Feet flat, said against the criterion: the CoP of all contact forces at least
    ``flat_margin`` inside the touching soles, and how close it came."""
    need = f"flat needs {flat_margin * 1000:.0f} mm"
    if r.support_margin_time is None:
        return f"no (no sole touched the floor after the start; {need})"
    where = f"at t = {r.support_margin_time:.2f} s"
    if r.support_margin < 0:
        return f"no (the CoP left the touching soles by {_mm(-r.support_margin)} {where}; {need} inside)"
    if r.feet_flat:
        return f"yes (the CoP stayed at least {_mm(r.support_margin)} inside the touching soles, closest {where}; {need})"
    return f"no (closest {_mm(r.support_margin)} inside the touching soles' edge {where}; {need})"


def print_result(r, file, flat_margin: float, indent: str = "  ") -> None:
    """One run's figures, each in words and units."""
    fell = "no" if not r.fell else f"at t = {r.fall_time:.2f} s: {r.fall_cause}"
    print(f"{indent}fell                 {fell}", file=file)
    print(f"{indent}distance             {r.distance * 100:.1f} of {r.planned_distance * 100:.1f} cm", file=file)
    if r.planned_side_distance or abs(r.side_distance) > 0.01:
        print(f"{indent}sideways             {r.side_distance * 100:.1f} of {r.planned_side_distance * 100:.1f} cm",
              file=file)
    print(f"{indent}peak tilt            {_deg(r.peak_tilt):.1f}° ({r.peak_tilt_direction}) at t = {r.peak_tilt_time:.2f} s",
          file=file)
    planned = f" of {_deg(r.planned_yaw):+.1f}° planned" if r.planned_yaw else ""
    print(f"{indent}at the end           yaw {_deg(r.yaw):+.1f}°{planned}, lateral drift {r.lateral_drift * 100:+.1f} cm",
          file=file)
    print(f"{indent}feet flat            {flat_text(r, flat_margin)}", file=file)
    if r.min_cop_margin_side is not None:
        print(f"{indent}each sole's own CoP  closest {_mm(max(0.0, r.min_cop_margin))} to its edge ({r.min_cop_margin_side} "
              f"sole at t = {r.min_cop_margin_time:.2f} s); within {flat_margin * 1000:.0f} mm of an edge "
              f"{r.edge_share:.0%} of the loaded time ({r.edge_share_double:.0%} in double support, "
              f"{r.edge_share_single:.0%} in single support); shown, not judged", file=file)
    print(f"{indent}swing foot loaded    {r.swing_load_share:.0%} of single support", file=file)
    print(f"{indent}foot slip            {_mm(r.foot_slip)}", file=file)
    print(f"{indent}servos at full force {r.clamp_share:.0%} of the walk (some servo pushing with all its stall torque: "
          "it cannot follow its target then)", file=file)
    print(f"{indent}CoP vs planned ZMP   {_mm(r.cop_rms)} RMS ({_mm(r.cop_rms_best)} with the CoP "
          f"{r.cop_lag:.2f} s behind)", file=file)


def _count(runs) -> tuple[str, str]:
    """(walked, walked with feet flat) of ``runs``, as "k/n"."""
    n = len(runs)
    return f"{sum(r.walked for r in runs)}/{n}", f"{sum(r.walked and r.feet_flat for r in runs)}/{n}"


def robust_table(robust) -> list[str]:
    """The drawn figures, their range, and how the runs with the lower and the upper half of
    each fared (walked; walked with feet flat); then the outcomes."""
    done = [r for r in robust.runs if r is not None]
    lines = []
    if done:
        row = "  {:<18} {:<28} {:>7} {:>12}    {:>7} {:>12}"
        lines.append(f"  {'':<18} {'':<28} {'lower half of the runs':>20}    {'upper half of the runs':>20}")
        lines.append(row.format("drawn", "range drawn", "walked", "walked flat", "walked", "walked flat"))
        for label, get, text in FACTORS:
            v = np.array([get(r.params) for r in done], dtype=float)
            order = np.argsort(v, kind="stable")
            half = len(done) // 2
            low, high = [done[i] for i in order[:half]], [done[i] for i in order[half:]]
            lines.append(row.format(label, f"{text(v.min())} to {text(v.max())}", *(_count(low) if low else ("", "")),
                                    *_count(high)).rstrip())
        for cone in sorted({r.params["cone"] for r in done}):
            with_cone = [r for r in done if r.params["cone"] == cone]
            lines.append(row.format("friction cone" if cone == min(r.params["cone"] for r in done) else "",
                                    f"{cone} ({len(with_cone)} runs)", *_count(with_cone), "", "").rstrip())
    fell = sum(r.fell for r in done)
    walked = sum(r.walked for r in done)
    flat = sum(r.walked and r.feet_flat for r in done)
    failed = len(robust.runs) - len(done)
    lines.append(f"  outcomes: {walked} walked ({flat} with feet flat), {len(done) - walked} did not ({fell} fell)"
                 + (f", {failed} could not be computed" if failed else "") + "; every run in full: --json")
    return lines
