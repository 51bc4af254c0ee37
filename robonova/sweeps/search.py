"""Fast walks judged by physics: an outer search around the optimiser with the simulator as
the constraint (docs/optimizer.md, "Fast walks judged by the simulator").

The optimiser's speed objective is decided by proxies of physics: a ZMP floor, the solver's
torque ratio, the stance ankles' share of the stall torque, the servo-lag-aware ZMP. Each
``Setting`` of them gives one optimised walk; ``evaluate`` judges it as ``robonova check`` does
(the full RNEA on the samples) and in the simulator as ``send`` streams it (the nominal run and
drawn runs); ``search`` does so for every setting and ``fastest`` keeps the fastest walk that
passes. The proxies then only propose walks: the simulator decides.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..errors import InvalidInput, RobonovaError
from ..planners.optimize import Bounds, Optimizer
from ..planners.params import GaitParams
from ..sim import robust, simulate
from ..verdict.check import Thresholds, judge


@dataclass(frozen=True)
class Setting:
    """The proxies one optimised walk is planned under: the ZMP floor (m), the torque ratio
    asked of the optimiser (its verification holds the table to it), the stance ankles' share
    of the stall torque, and the lagged ZMP's margin (m; None: no lagged rows)."""

    zmp_margin: float = 0.015
    torque_ratio: float = Thresholds.max_torque_ratio
    ankle_share: float = 0.9
    lag_margin: float | None = None
    #: the swing foot's lowest clearance (m): the lower bound of ``foot_height``
    clearance: float = Bounds().foot_height[0]

    def __str__(self) -> str:
        lag = "off" if self.lag_margin is None else f"{self.lag_margin * 1000:.0f} mm"
        return (f"ZMP floor {self.zmp_margin * 1000:.0f} mm, torque {self.torque_ratio:.2f}, ankles "
                f"{self.ankle_share:.2f}, lagged ZMP {lag}, clearance {self.clearance * 1000:.0f} mm")


#: the settings ``robonova search`` tries by default: (ZMP floor m, ankle share, swing clearance m),
#: those of the frontier in docs/optimizer.md
SETTINGS = ((0.015, 0.9, 0.01), (0.005, 0.9, 0.01), (0.005, 0.95, 0.01), (0.005, 1.0, 0.015), (0.005, 1.1, 0.015),
            (0.005, 1.2, 0.015), (0.005, 1.5, 0.01))


def parse_setting(text: str) -> Setting:
    """``ZMP:ANKLES:CLEARANCE`` (m, share of the stall torque, m) as a ``Setting``; one line if not."""
    parts = text.split(":")
    try:
        zmp, ankles, clearance = (float(x) for x in parts)
    except ValueError:
        raise InvalidInput(f"--setting {text!r}: expected ZMP:ANKLES:CLEARANCE, e.g. 0.005:0.9:0.01 "
                           "(ZMP floor m, stance ankles' share of the stall torque, swing clearance m)") from None
    lo, hi = Bounds().foot_height
    for name, v, a, b in (("ZMP floor", zmp, 0.0, 0.05), ("ankle share", ankles, 0.1, 5.0), ("clearance", clearance, lo, hi)):
        if not a <= v <= b:
            raise InvalidInput(f"--setting {text!r}: the {name} {v:g} must be in {a:g} … {b:g}")
    return Setting(zmp_margin=zmp, ankle_share=ankles, clearance=clearance)


@dataclass(frozen=True)
class Candidate:
    """One setting's walk and its verdicts. ``speed`` is distance / duration over the whole
    table (m/s); ``walked`` and ``flat`` are shares of the drawn runs; ``failed`` names the
    drawn runs that did not walk, with why; ``error`` says why there is no walk."""

    setting: Setting
    params: GaitParams | None = None
    speed: float = 0.0
    zmp_margin: float = float("nan")
    torque_ratio: float = float("nan")
    check_ok: bool = False
    check_failures: tuple[str, ...] = ()
    nominal_walked: bool = False
    nominal_flat: bool = False
    runs: int = 0
    walked: float = 0.0
    flat: float = 0.0
    failed: tuple[str, ...] = ()
    error: str = ""

    def passes(self, min_walked: float = 0.95, min_flat: float = 0.0) -> bool:
        """Check passes, the nominal run walks with flat feet, and at least ``min_walked`` and
        ``min_flat`` of the drawn runs walk and walk flat."""
        return (self.params is not None and self.check_ok and self.nominal_walked and self.nominal_flat
                and self.walked >= min_walked and self.flat >= min_flat)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["params"] = None if self.params is None else self.params.as_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Candidate:
        """The candidate ``as_dict`` wrote (a resumed search's)."""
        d = dict(d)
        d["setting"] = Setting(**d["setting"])
        d["params"] = None if d["params"] is None else GaitParams(**d["params"])
        for k in ("check_failures", "failed"):
            d[k] = tuple(d[k])
        return cls(**d)


def evaluate(p0: GaitParams, robot_ff, setting: Setting, runs: int = 20, seed: int = 0, jobs: int = 1,
             executor=None, optimizer: Optimizer | None = None) -> Candidate:
    """The fastest walk from ``p0`` under ``setting``, judged by check and the simulator (the
    drawn runs only when the nominal run walks)."""
    foot = Bounds().foot_height
    opt = optimizer or Optimizer(robot_ff, max_torque_ratio=setting.torque_ratio, ankle_share=setting.ankle_share,
                                 lag_margin=setting.lag_margin, bounds=Bounds(foot_height=(setting.clearance, foot[1])))
    if setting.clearance > p0.foot_height:  # the start inside the clearance's bound
        p0 = p0.replace(foot_height=setting.clearance)
    try:
        r = opt.solve(p0, objective="speed", zmp_margin=setting.zmp_margin, warm=False)
    except RobonovaError as e:
        return Candidate(setting, error=str(e))
    table = r.table
    report = judge(r.evaluation, Thresholds())
    s = r.verified
    # the simulator with the servo and bus figures of the robot the walk was optimised and judged for
    nominal = simulate(table, urdf_text=robot_ff.urdf_text, robot_data=robot_ff.robot_data)
    cand = Candidate(setting, r.params, r.params.distance / r.params.duration,
                     float("-inf") if s.min_zmp_margin.value is None else s.min_zmp_margin.value, s.peak_torque_ratio.ratio,
                     report.ok, tuple(f.message for f in report.failures or ()), nominal.walked, nominal.feet_flat)
    if not nominal.walked or runs <= 0:
        return cand
    many = robust.run_many(table, runs, seed, urdf_text=robot_ff.urdf_text, jobs=jobs, executor=executor,
                           robot_data=robot_ff.robot_data)
    failed = tuple(f"run {i}: {'; '.join(x.reasons) or 'not computed'}" if x is not None else f"run {i}: not computed"
                   for i, x in enumerate(many.runs) if x is None or not x.walked)
    return Candidate(**{**cand.__dict__, "runs": runs, "walked": many.share_walked, "flat": many.share_flat,
                        "failed": failed})


def search(p0: GaitParams, robot_ff, settings, runs: int = 20, seed: int = 0, jobs: int = 1, executor=None,
           on_candidate=None) -> list[Candidate]:
    """``evaluate`` of every setting; ``on_candidate(i, candidate)`` as each is judged."""
    out = []
    for i, setting in enumerate(settings):
        c = evaluate(p0, robot_ff, setting, runs, seed, jobs, executor)
        out.append(c)
        if on_candidate is not None:
            on_candidate(i, c)
    return out


def fastest(candidates, min_walked: float = 0.95, min_flat: float = 0.0) -> Candidate | None:
    """The fastest candidate that passes (``Candidate.passes``), or None."""
    ok = [c for c in candidates if c.passes(min_walked, min_flat)]
    return max(ok, key=lambda c: c.speed) if ok else None
