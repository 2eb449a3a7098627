"""The documentation agrees with the tree: the layout table names every module, the
parameter reference is the code's, and every relative link of the README and docs/
lands on a file of this repository."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"


def test_the_layout_names_every_module():
    page = (DOCS / "development.md").read_text()
    section = page.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    named = {m for m in re.findall(r"`([\w/]+\.py)`", section) if not m.startswith("tests/")}
    modules = {p.relative_to(REPO / "eelsweep").as_posix() for p in (REPO / "eelsweep").rglob("*.py")}
    modules -= {m for m in modules if m.endswith(("__init__.py", "__main__.py")) and m != "cli/__init__.py"}
    assert modules - named == set(), "docs/development.md's Layout section misses these modules"
    assert named - modules == set(), "docs/development.md's Layout section names modules that do not exist"


def test_the_parameter_reference_is_the_codes():
    spec = importlib.util.spec_from_file_location("parameter_reference", REPO / "tools" / "parameter_reference.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    committed = (DOCS / "parameters.md").read_text(encoding="utf-8")
    assert committed == tool.render(), "docs/parameters.md is stale: run python tools/parameter_reference.py"
    assert "`A_1 ... A_n`" in committed and "`dt`" in committed and "`heading_kp`" in committed


_LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_every_relative_link_lands_inside_the_repository():
    pages = [REPO / "README.md", *DOCS.rglob("*.md")]
    assert len(pages) > 10
    bad = []
    for page in pages:
        for target in _LINK.findall(page.read_text(encoding="utf-8")):
            path = target.split("#", 1)[0]
            if not path or re.match(r"^[a-z]+:", path):
                continue  # an anchor on the same page, or a URL
            resolved = (page.parent / path).resolve()
            if REPO not in resolved.parents or not resolved.exists():
                bad.append(f"{page.relative_to(REPO)}: {target}")
    assert bad == [], "links that do not land on a file of this repository: " + ", ".join(bad)
