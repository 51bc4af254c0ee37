"""One verdict's defaults (issue 19): each threshold written once, the ZMP margin asked for
validated in one place."""

import re
from pathlib import Path

import pytest

from robonova.errors import InvalidInput
from robonova.verdict.check import ZMP_MARGIN_RANGE, Thresholds, zmp_margin_request

ROOT = Path(__file__).resolve().parents[1]


def test_each_default_threshold_is_written_once():
    d = Thresholds()
    literals = {"0.8": d.max_torque_ratio, "0.035": d.min_limit_margin}
    assert {float(k) for k in literals} == set(literals.values())
    found = []
    for path in [*(ROOT / "robonova").rglob("*.py"), *(ROOT / "planners").rglob("*.py")]:
        if path.parent.name == "sim":
            continue  # the simulator's 0.8 is a distance ratio, the robust runs' a mass scale
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#")[0]
            for lit in literals:
                if lit == "0.8" and not re.search(r"torque|ratio", code):
                    continue  # another 0.8 (a camera's height, a ramp's share of the speed)
                if re.search(rf"(?<![\d.]){re.escape(lit)}(?![\d])", code) and "lw=" not in code and "color" not in code:
                    found.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert [f for f in found if "verdict/check.py" not in f] == [], found
    assert len([f for f in found if "verdict/check.py" in f]) == 2, found


@pytest.mark.parametrize("value", ["x", None, True, float("nan"), -0.001, 0.0501, 10**400])
def test_a_zmp_margin_request_outside_its_range_is_refused_naming_it(value):
    with pytest.raises(InvalidInput, match=r"--zmp-margin .*\[0, 0\.05\] m"):
        zmp_margin_request(value, "--zmp-margin")


def test_a_zmp_margin_request_inside_is_kept():
    assert zmp_margin_request(0.015) == 0.015 and ZMP_MARGIN_RANGE == (0.0, 0.05)
    assert zmp_margin_request(0) == 0.0 and isinstance(zmp_margin_request(0), float)
