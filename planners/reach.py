"""Geometric bounds of the walk: refuse a body too high or a step too long before planning.

The legs reach from the hip-pitch axis to the ankle-pitch axis at most l8 + l9 (docs/model.md).
With a flat sole the vertical segments l7, l10 and l11 ride along, so for a sole point at
(px, ry, h) from a hip (ry sideways) the pitch chain spans
sqrt(px² + (sqrt(ry² + (h - l11)²) - l7 - l10)²). Two poses bound every walk (chapter 4):

- mid-step: the torso at its highest (h + h_b) over the support foot, which is l6 + d_b to
  the side of the support hip (the body overshoot) -> an upper bound on body_height;
- step boundaries: both feet L_p/2 ahead of and behind the torso, at height h -> an upper
  bound on step_length;
- mid-swing: the swing sole at its highest (h_p) below the swing hip, the torso at h + h_b:
  the swing leg must not fold past its shortest span |l8 - l9| -> an upper bound on foot_height.
The swing leg is shorter than the support leg at every instant of these splines, so the
support leg's two poses are the binding ones; ``planners.plan`` still checks every sample.
"""

from __future__ import annotations

import math

from ..errors import ParameterError
from ..robot.kk import LENGTHS as L

REACH = L["l8"] + L["l9"]


def max_body_top(ry: float) -> float:
    """Highest torso height (m) above a flat sole directly below-and-aside (ry) of the hip."""
    d = REACH + L["l7"] + L["l10"]
    return math.sqrt(max(d * d - ry * ry, 0.0)) + L["l11"]


def max_half_step(ry: float, h: float) -> float:
    """Largest sagittal sole offset (m) the pitch chain spans at torso height h."""
    r = math.hypot(ry, h - L["l11"]) - L["l7"] - L["l10"]
    return math.sqrt(max(REACH * REACH - r * r, 0.0))


def max_foot_height(ry: float, top: float) -> float:
    """Highest swing sole (m above the ground) a leg folds to, ``ry`` aside of its hip, with the
    torso at height ``top``: the hip-pitch-to-ankle-pitch span at least |l8 - l9|."""
    shortest = L["l7"] + L["l10"] + abs(L["l8"] - L["l9"])
    return top - L["l11"] - math.sqrt(max(shortest * shortest - ry * ry, 0.0))


def reach_margins(p, sqrt=math.sqrt, hypot=math.hypot) -> list:
    """The three bounds of ``check_reach`` as margins (m, >= 0 inside): body height at mid-step,
    foot height at mid-swing, half the step length at the step boundary. ``sqrt``/``hypot``
    on CasADi symbols make them the optimiser's constraints."""
    d_top = REACH + L["l7"] + L["l10"]
    ry_mid = L["l6"] + p.body_overshoot
    top = sqrt(d_top * d_top - ry_mid * ry_mid) + L["l11"]
    shortest = L["l7"] + L["l10"] + abs(L["l8"] - L["l9"])
    ry_swing = L["l6"] - p.body_overshoot - p.foot_separation
    highest = p.body_height + p.hip_rise - L["l11"] - sqrt(shortest * shortest - ry_swing * ry_swing)
    # as check_reach: a step backward is as long as forward, a side step widens the stance
    ry_end = p.hip_half_width + abs(getattr(p, "side_step", 0.0)) - L["l6"]
    r = hypot(ry_end, p.body_height - L["l11"]) - L["l7"] - L["l10"]
    half = sqrt(REACH * REACH - r * r)
    return [top - (p.body_height + p.hip_rise), highest - p.foot_height, half - abs(p.step_length) / 2]


def check_reach(p) -> None:
    ry_mid = L["l6"] + p.body_overshoot
    top = max_body_top(ry_mid)
    if p.body_height + p.hip_rise >= top:
        raise ParameterError(
            "body_height", p.body_height,
            f"< {top - p.hip_rise:.4f} m: with hip_rise {p.hip_rise:.4f} m the torso would rise to "
            f"{p.body_height + p.hip_rise:.4f} m, above the {top:.4f} m the straight support leg reaches")
    ry_swing = abs(L["l6"] - p.body_overshoot - p.foot_separation)
    highest = max_foot_height(ry_swing, p.body_height + p.hip_rise)
    if p.foot_height >= highest:
        raise ParameterError(
            "foot_height", p.foot_height,
            f"< {highest:.4f} m at body_height {p.body_height:.4f} m and hip_rise {p.hip_rise:.4f} m: the swing leg "
            "cannot fold enough to lift its sole that high under the torso")
    ry_end = abs(p.hip_half_width + abs(getattr(p, "side_step", 0.0)) - L["l6"])
    half = max_half_step(ry_end, p.body_height)
    if abs(p.step_length) / 2 >= half:
        raise ParameterError(
            "step_length", p.step_length,
            f"in (-{2 * half:.4f}, {2 * half:.4f}) m at body_height {p.body_height:.4f} m: the feet, step_length/2 "
            "ahead of and behind the torso at the step boundary, would be out of the legs' reach")
