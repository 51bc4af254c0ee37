"""The documentation the code cites exists: every ``docs/<file>.md`` named in the source (and
the section, when one is named), every link between the pages, and an index that lists every
page. The schema versions the docs and the help texts give are the code's."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p.name for p in DOCS.glob("*.md"))
#: where code comments and data-file comments live
SOURCES = [ROOT / "robonova", ROOT / "planners", ROOT / "models", ROOT / "tests", ROOT / "bench", ROOT / ".ci"]
SUFFIXES = {".py", ".toml", ".cfg", ".yml", ".yaml", ".sh", ""}
#: docs/<file>.md, optionally followed by #anchor or by , "Section title"
CITATION = re.compile(r'docs/([\w.-]+\.md)(?:#([\w-]+)|, "([^"]+)")?')
#: a Markdown link to a page: [text](file.md) or [text](file.md#anchor) or [text](#anchor)
LINK = re.compile(r"\]\(((?:\.\./)?[\w./-]*\.md)?(?:#([\w-]+))?\)")


def source_files() -> list[Path]:
    out = [ROOT / "pyproject.toml", ROOT / "README.md"]
    for folder in SOURCES:
        if folder.is_file():
            out.append(folder)
            continue
        for p in folder.rglob("*"):
            if p.is_file() and p.suffix in SUFFIXES and p.name != "test_docs.py" and "__pycache__" not in p.parts:
                out.append(p)
    return [p for p in out if p.exists()]


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def headings(page: str) -> list[str]:
    text = (DOCS / page).read_text(encoding="utf-8")
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)  # no headings inside code blocks
    return [m.group(1).strip() for m in re.finditer(r"^#{1,6} (.+)$", text, re.M)]


def anchors(page: str) -> set[str]:
    out, seen = set(), {}
    for h in headings(page):
        s = slug(h)
        n = seen.get(s, 0)
        out.add(s if n == 0 else f"{s}-{n}")
        seen[s] = n + 1
    return out


def citations() -> list[tuple[Path, int, str, str | None, str | None]]:
    found = []
    for path in source_files():
        for i, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            for m in CITATION.finditer(line):
                found.append((path.relative_to(ROOT), i, m.group(1), m.group(2), m.group(3)))
    return found


def test_the_slug_rule():
    assert slug("How `robonova send` streams a walk") == "how-robonova-send-streams-a-walk"
    assert slug("The optimiser's approximation (`planners.casadi_torque`)") == \
        "the-optimisers-approximation-plannerscasadi_torque"
    assert slug("`robonova simulate --json`") == "robonova-simulate---json"


def test_the_code_cites_docs():
    assert len(citations()) > 20  # the scan finds the citations (a broken pattern would pass everything)


@pytest.mark.parametrize("page", PAGES)
def test_every_page_has_a_title(page):
    assert headings(page) and (DOCS / page).read_text(encoding="utf-8").startswith("# "), page


def test_every_cited_page_and_section_exists():
    missing = []
    for path, line, page, anchor, title in citations():
        where = f"{path}:{line}: docs/{page}"
        if page not in PAGES:
            missing.append(f"{where} (no such page)")
            continue
        if anchor is not None and anchor not in anchors(page):
            missing.append(f"{where}#{anchor} (no such section)")
        if title is not None and title.lower() not in {h.lower() for h in headings(page)}:
            missing.append(f'{where}, "{title}" (no section of that title)')
    assert not missing, "dead references to docs/:\n" + "\n".join(missing)


def test_no_code_cites_the_shared_reference():
    bad = []
    for path in source_files():
        if path.name == "README.md":
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        if "../shared/" in text or re.search(r"SPEC ?§", text):
            bad.append(str(path.relative_to(ROOT)))
    assert not bad, f"cite docs/, not ../shared/ or SPEC: {bad}"


def test_the_index_lists_every_page():
    index = (DOCS / "README.md").read_text(encoding="utf-8")
    linked = {m.group(1) for m in LINK.finditer(index) if m.group(1)}
    missing = [p for p in PAGES if p != "README.md" and p not in linked]
    assert not missing, f"docs/README.md does not list {missing}"


def test_links_between_pages_resolve():
    bad = []
    for doc in [DOCS / p for p in PAGES] + [ROOT / "README.md"]:
        text = doc.read_text(encoding="utf-8")
        for m in LINK.finditer(text):
            target, anchor = m.group(1), m.group(2)
            if target is None and anchor is None:
                continue
            page_path = doc if target is None else (doc.parent / target).resolve()
            if not page_path.exists():
                bad.append(f"{doc.name}: {target} (no such file)")
                continue
            if anchor is not None and page_path.parent == DOCS and anchor not in anchors(page_path.name):
                bad.append(f"{doc.name}: {target or ''}#{anchor} (no such section)")
    assert not bad, "broken links:\n" + "\n".join(bad)


def test_the_documented_schema_versions_are_the_code_s():
    from robonova import table
    from robonova.commands import simulate
    from robonova.sweeps import results
    from robonova.verdict import check

    schemas = (DOCS / "schemas.md").read_text(encoding="utf-8")
    assert f"| `version` | int | `{table.VERSION}`" in schemas
    assert f"Schema `robonova-check`, version {check.SCHEMA_VERSION}" in schemas
    assert f"schema `robonova-sweep` version {results.VERSION}" in schemas
    assert f"Schema `robonova-simulate`, version {simulate.SCHEMA_VERSION}" in schemas
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert f"schema `robonova-check` version {check.SCHEMA_VERSION}" in readme


def test_the_check_help_names_its_schema_version():
    import argparse

    from robonova.commands import check as command
    from robonova.verdict.check import SCHEMA, SCHEMA_VERSION

    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers())
    helps = [a.help for sub in parser._subparsers._group_actions for p in sub.choices.values()  # type: ignore[union-attr]
             for a in p._actions if a.dest == "json"]
    assert helps == [f"print the reports as JSON (schema {SCHEMA} v{SCHEMA_VERSION})"]


def test_the_parameter_table_gives_the_presets_values_and_the_ranges():
    """docs/gait.md's parameter table: every gait parameter has a row, its `default` and
    `thesis-2016` columns are those presets' values (the dataclass's where a preset leaves one
    unset), and its range is the one ``params.INFO`` validates with."""
    import math
    import re

    from robonova.planners import params

    text = (DOCS / "gait.md").read_text(encoding="utf-8")
    rows = {m.group(1): [c.strip() for c in m.group(2).split("|")]
            for m in re.finditer(r"^\| `(\w+)` \|(.*)\|\s*$", text, re.M)}
    presets = params.load_preset("default"), params.load_preset("thesis-2016")
    for name in params.NAMES:
        assert name in rows, f"docs/gait.md's parameter table has no row for {name}"
        cells = rows[name]  # symbol, unit, meaning, default, thesis-2016, range
        for p, cell in zip(presets, cells[3:5]):
            v = getattr(p, name)
            if v is None or isinstance(v, str):
                assert cell == ("unset" if v is None else v), (name, cell, v)
            else:
                assert math.isclose(float(cell), float(v), rel_tol=1e-9), (name, cell, v)
        info = params.INFO[name]
        if info.lo is not None and name != "turn":  # turn's range is in degrees there (±20°)
            lo, hi = (float(x.replace("−", "-")) for x in cells[5].split(" … "))
            assert (lo, hi) == (info.lo, info.hi), (name, cells[5])
