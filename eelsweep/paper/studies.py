"""The paper's studies: which specs exist, where they are, and how a run limits them.

A study is a spec of ``sweeps/paper/`` (full size) and its twin in
``sweeps/paper/reduced/`` (tiny grids, short runs, for CI). The specs and the
notebooks live in the source checkout and are installed with the package
(``eelsweep/_paper_specs``, ``eelsweep/_notebooks``): a checkout's own copies win.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from ..errors import EelsweepError

__all__ = [
    "ReproduceError",
    "STUDIES",
    "LAYOUT_STUDY",
    "MODELS",
    "REDUCED_ENV",
    "RECORD_FILE",
    "DEFAULT_SPEC_DIR",
    "DEFAULT_NOTEBOOK_DIR",
    "reduced_from_env",
    "study_spec",
    "parse_models",
]


class ReproduceError(EelsweepError, RuntimeError):
    """The paper's reproduction cannot run as asked; the message says what to change."""


#: Environment variable that switches on reduced mode (``1``, ``true``, ``yes``).
REDUCED_ENV = "EELSWEEP_REDUCED"
#: The run record of a reproduction, in its output directory (options, timings, versions).
RECORD_FILE = "reproduce.json"

_PACKAGE = Path(__file__).resolve().parents[1]  # eelsweep/, where the package data is installed
_REPO = _PACKAGE.parent


def _checkout_or_installed(checkout: Path, installed: str) -> Path:
    """``checkout`` when eelsweep runs from a source checkout, else the copy installed
    with the package (pyproject.toml ships sweeps/paper and notebooks/ as package data)."""
    return checkout if checkout.is_dir() else _PACKAGE / installed


DEFAULT_SPEC_DIR = _checkout_or_installed(_REPO / "sweeps" / "paper", "_paper_specs")
DEFAULT_NOTEBOOK_DIR = _checkout_or_installed(_REPO / "notebooks", "_notebooks")

#: The studies, in the order they run: spec file stem -> what it reproduces.
STUDIES: dict[str, str] = {
    "demo1": "Demo 1, Table V and Fig. demo1: straight, slight left turn, hard right turn",
    "demo2": "Demo 2, Table VI and Fig. demo2: accelerate, cruise, brake, stopped",
    "amplitude_search": "Table III amplitude ratio: best steady forward speed over A_j in [0, 5]",
    "offset_search": "Table III offset ratio: best steady angular velocity over O_j in [0, 5] N m",
    "degradation_symmetric": "Fig. rob1: symmetric design, one actuator degraded at a time",
    "designs": "Table IV and Fig. symLin: 11 head/tail designs, straight and turning",
    "degradation_designs": "Fig. nonsym: designs 1.5/0.5, 1.25/0.75, 1/1, one actuator degraded at a time",
    "actuator_layouts": "beyond the paper: the three actuator layouts (and the authors' published frame), "
    "paper and authors' gaits, straight, turning and the Demo 2 brake",
}

#: The study that sweeps the actuator layouts itself (``--layout`` leaves it alone).
LAYOUT_STUDY = "actuator_layouts"

#: The structural models every study runs, in the order tables and blocks list them.
MODELS = ("corotational", "linear")


def reduced_from_env() -> bool:
    """True when ``EELSWEEP_REDUCED`` is set to 1, true or yes (case-insensitive)."""
    return os.environ.get(REDUCED_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def study_spec(name: str, *, reduced: bool = False, models=MODELS, spec_dir=None, layout: str | None = None):
    """The validated :class:`~eelsweep.sweep.Spec` of study ``name``, limited to ``models``.

    Parameters
    ----------
    name : str
        A key of :data:`STUDIES`.
    reduced : bool
        Take the spec from ``<spec_dir>/reduced/``.
    models : sequence of str
        Structural models to keep on the spec's ``model`` axis (in the spec's order).
    spec_dir : path, optional
        Directory of the full-size specs (default: ``sweeps/paper`` of the checkout).
    layout : str, optional
        Run the study with this actuator layout (``[base] actuator_layout``) instead of
        the default; the layout study, which sweeps the layouts, is left as it is.
    """
    from ..sweep import parse_spec, spec_from_dict

    path = _spec_path(name, reduced, spec_dir)
    text = path.read_text(encoding="utf-8")
    models = tuple(models)
    override_layout = layout is not None and name != LAYOUT_STUDY
    if set(models) == set(MODELS) and not override_layout:
        return parse_spec(text, str(path))
    doc = tomllib.loads(text)
    if set(models) != set(MODELS):
        _limit_models(doc, models, path)
    if override_layout:
        doc.setdefault("base", {})["actuator_layout"] = layout
    return spec_from_dict(doc, str(path))


def _spec_path(name: str, reduced: bool, spec_dir) -> Path:
    if name not in STUDIES:
        raise ReproduceError(f"unknown study {name!r}; choose from {', '.join(STUDIES)}")
    root = Path(spec_dir) if spec_dir is not None else DEFAULT_SPEC_DIR
    path = (root / "reduced" if reduced else root) / f"{name}.toml"
    if not path.is_file():
        raise ReproduceError(f"{path}: no such spec; pass --specs DIR, the sweeps/paper folder of an eelsweep checkout")
    return path


def _limit_models(doc: dict, models: tuple[str, ...], path: Path) -> None:
    for axis in doc.get("axes", []):
        zipped = axis.get("zip", {})
        if "model" in zipped:  # model variants: keep the zipped entries of the chosen models
            keep = [i for i, m in enumerate(zipped["model"]) if m in models]
            if not keep:
                raise ReproduceError(f"{path}: none of the models {', '.join(models)} is on its model axis")
            axis["zip"] = {k: [v[i] for i in keep] for k, v in zipped.items()}
            return
        if axis.get("param") == "model":
            keep = [m for m in axis["values"] if m in models]
            if not keep:
                raise ReproduceError(f"{path}: none of the models {', '.join(models)} is on its model axis")
            axis["values"] = keep
            return
    doc.setdefault("base", {})
    if len(models) != 1:
        raise ReproduceError(f"{path}: the spec has no model axis, so only one model can be chosen")
    doc["base"]["model"] = models[0]


def parse_models(models) -> tuple[str, ...]:
    """``models`` (a comma-separated string or a sequence) as a tuple in :data:`MODELS` order."""
    given = models if isinstance(models, str) else ",".join(map(str, models))
    if isinstance(models, str):
        models = [m.strip() for m in models.split(",") if m.strip()]
    models = tuple(models)
    bad = [m for m in models if m not in MODELS]
    if bad or not models:
        raise ReproduceError(f"models must be a comma-separated subset of {', '.join(MODELS)} (got {given!r})")
    return tuple(m for m in MODELS if m in models)
