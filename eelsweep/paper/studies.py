"""The paper's studies: which specs exist, where they are, and how a run limits them.

A study is a spec of ``sweeps/paper/`` (full size) and its twin in
``sweeps/paper/reduced/`` (tiny grids, short runs, for CI). The specs and the
notebooks live in the source checkout and are installed with the package
(``eelsweep/_paper_specs``, ``eelsweep/_notebooks``): a checkout's own copies win.

A run may override parameters of every study's ``[base]`` (``eelsweep reproduce --set
KEY=VALUE``; ``--layout NAME`` is ``--set actuator_layout=NAME``): the water's inertia
(``added_mass_coefficient``), another layout. A study that sweeps the parameter keeps its
own values (in a spec the axis wins over ``[base]``), and its spec is then left as it is;
with no override every spec is its file's text, so its hash and case ids do not change.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from ..errors import EelsweepError, InputError

__all__ = [
    "ReproduceError",
    "OverrideError",
    "STUDIES",
    "MODELS",
    "REDUCED_ENV",
    "RECORD_FILE",
    "DEFAULT_SPEC_DIR",
    "DEFAULT_NOTEBOOK_DIR",
    "reduced_from_env",
    "study_spec",
    "swept_params",
    "parse_overrides",
    "check_overrides",
    "parse_models",
]


class ReproduceError(EelsweepError, RuntimeError):
    """The paper's reproduction cannot run as asked; the message says what to change."""


class OverrideError(InputError, ReproduceError):
    """An override of the studies' ``[base]`` (``--set``, ``--layout``) that cannot be used:
    a bad option (exit 2), refused before anything runs; still a :class:`ReproduceError`."""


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

#: The structural models every study runs, in the order tables and blocks list them.
MODELS = ("corotational", "linear")


def reduced_from_env() -> bool:
    """True when ``EELSWEEP_REDUCED`` is set to 1, true or yes (case-insensitive)."""
    return os.environ.get(REDUCED_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def study_spec(
    name: str,
    *,
    reduced: bool = False,
    models=MODELS,
    spec_dir=None,
    layout: str | None = None,
    overrides=None,
):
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
        The actuator layout: the same as ``overrides={"actuator_layout": layout}``.
    overrides : mapping, optional
        ``{parameter: value}`` set in the spec's ``[base]`` (checked by
        :func:`check_overrides`), except those the study sweeps, which keep its axes' values.
        Without any that apply the spec is its file's, text and hash.
    """
    from ..sweep import parse_spec, spec_from_dict

    path = _spec_path(name, reduced, spec_dir)
    text = path.read_text(encoding="utf-8")
    models = tuple(models)
    overrides = check_overrides({**(overrides or {}), **({"actuator_layout": layout} if layout is not None else {})})
    doc = tomllib.loads(text)
    apply = {k: v for k, v in overrides.items() if k not in swept_params(doc)}
    if set(models) == set(MODELS) and not apply:
        return parse_spec(text, str(path))
    if set(models) != set(MODELS):
        _limit_models(doc, models, path)
    doc.setdefault("base", {}).update({k: list(v) if isinstance(v, tuple) else v for k, v in apply.items()})
    return spec_from_dict(doc, str(path))


def swept_params(doc) -> set[str]:
    """The parameters the axes of a spec document (a TOML dict) vary."""
    from ..sweep.grid import parse_axis

    return {p for i, axis in enumerate(doc.get("axes", [])) for p in parse_axis(axis, f"axes[{i}]").params}


def parse_overrides(items) -> dict:
    """``eelsweep reproduce --set KEY=VALUE`` options as ``{parameter: checked value}``.

    VALUE is read as in a spec (a TOML value: ``1``, ``0.5``, ``true``, ``[1, 1, 0.5, 1,
    1]``, ``"x"``), or as a plain string when it is none (``actuator_layout=end_couple``).
    """
    raw = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise OverrideError(
                f"--set takes KEY=VALUE with KEY a sweep parameter (eelsweep params), e.g. "
                f"--set added_mass_coefficient=1 (got {item!r})"
            )
        if key in raw:
            raise OverrideError(f"--set {key} is given twice; give each parameter once")
        try:
            raw[key] = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raw[key] = text.strip()
    return check_overrides(raw, option="--set")


def check_overrides(overrides, option: str = "overrides") -> dict:
    """``{parameter: value}`` checked as a spec's ``[base]`` value is (the registry's
    :func:`~eelsweep.sweep.params.check_value`); :class:`OverrideError` names the key."""
    from ..sweep.params import SpecError, check_value

    out = {}
    for key, value in overrides.items():
        if key == "model":
            raise OverrideError(f"{option} model: every study sweeps the models; choose them with --models")
        try:
            out[key] = check_value(key, value, f"{option} {key}")
        except SpecError as exc:
            hint = " (eelsweep params lists them)" if exc.problem.startswith("unknown parameter") else ""
            raise OverrideError(f"{exc}{hint}") from None
    return out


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
