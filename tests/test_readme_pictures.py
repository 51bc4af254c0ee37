"""The README's first part: a short path with pictures, each made by docs/img/make.py (so that
it can be remade when the code changes), small, and a Hardware section linking the docs."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
IMAGE = re.compile(r"!\[[^\]]+\]\((docs/img/[\w.-]+\.png)\)")


def _make_module():
    spec = importlib.util.spec_from_file_location("docs_img_make", ROOT / "docs" / "img" / "make.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _sections() -> list[str]:
    return re.findall(r"^## (.+)$", re.sub(r"^```.*?^```", "", README, flags=re.M | re.S), re.M)


def test_the_short_path_comes_right_after_quick_start_then_hardware():
    sections = _sections()
    i = sections.index("Quick start")
    assert sections[i + 1:i + 3] == ["A first walk, step by step", "Hardware"]


def test_every_picture_is_made_by_the_script_and_small():
    from PIL import Image

    shown = IMAGE.findall(README)
    made = {f"docs/img/{name}" for name in _make_module().PICTURES}
    assert shown and set(shown) == made  # each picture the README shows, the script makes, and no other
    total = 0
    for rel in shown:
        path = ROOT / rel
        with Image.open(path) as img:
            assert img.width == 800, (rel, img.size)
        total += path.stat().st_size
    assert total < 400_000, total


def test_the_path_runs_plan_preview_simulate_emulate_send_in_that_order():
    part = README[README.index("## A first walk"):README.index("## Hardware")]
    commands = [line.split()[1] for block in re.findall(r"```sh\n(.*?)```", part, re.S)
                for line in block.splitlines() if line.startswith("robonova ")]
    order = [c for c in ("plan", "preview", "simulate", "emulate", "send") if c in commands]
    assert order == ["plan", "preview", "simulate", "emulate", "send"]
    assert [commands.index(c) for c in order] == sorted(commands.index(c) for c in order)
    # it writes its own files only: every -o / --html / --record target starts with "first"
    targets = re.findall(r"(?:-o|--html|--record|>)\s+(\S+)", part)
    assert targets and all(t.startswith(("first", "emulator.txt", "/dev/null")) for t in targets), targets


def test_the_hardware_section_covers_wiring_power_and_first_power_on():
    part = README[README.index("## Hardware"):]
    part = part[:part.index("\n## ", 1)]
    for needed in ("MR-C3024", "HMI", "6.0-7.4 V", "1.2-1.48 A", "19200", "--no-echo", "checklist",
                   "emulator", "Where robonova runs"):
        assert needed in part, needed
    links = set(re.findall(r"\]\(docs/([\w-]+\.md)", part))
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert pages <= links | {"README.md"}, pages - links
