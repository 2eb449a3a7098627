"""What ``pip install .`` ships: every subpackage, the paper's specs and the notebooks
(so ``eelsweep reproduce`` works from an installed package as from a checkout)."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

import eelsweep
from eelsweep.paper import studies

REPO = Path(__file__).resolve().parents[1]
SETUPTOOLS = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]


def _shipped_from(directory: Path) -> set[Path]:
    """Files under ``directory`` that the package-dir and package-data tables install."""
    out = set()
    for package, source in SETUPTOOLS["package-dir"].items():
        for sub in [package] + [p for p in SETUPTOOLS["packages"] if p.startswith(package + ".")]:
            folder = REPO / source / Path(*sub.split(".")[len(package.split(".")) :])
            for pattern in SETUPTOOLS["package-data"].get(sub, []):
                out |= {f for f in folder.glob("*") if f.is_file() and fnmatch.fnmatch(f.name, pattern)}
    return {f for f in out if directory in f.parents}


def test_every_subpackage_is_listed():
    found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "eelsweep").rglob("__init__.py")}
    assert found <= set(SETUPTOOLS["packages"])


def test_the_paper_specs_and_notebooks_are_package_data():
    specs = REPO / "sweeps" / "paper"
    wanted = {*specs.glob("*.toml"), *(specs / "reduced").glob("*"), *(REPO / "notebooks").glob("*.py")}
    assert len(wanted) > 20
    assert wanted <= _shipped_from(specs) | _shipped_from(REPO / "notebooks")


def test_reproduce_prefers_the_checkout_and_falls_back_on_the_installed_copy(tmp_path):
    assert studies.DEFAULT_SPEC_DIR == REPO / "sweeps" / "paper"  # these tests run from a checkout
    assert studies.DEFAULT_NOTEBOOK_DIR == REPO / "notebooks"
    installed = studies._checkout_or_installed(tmp_path / "no-checkout", "_paper_specs")
    assert installed == Path(eelsweep.__file__).resolve().parent / "_paper_specs"
