"""The figure notebooks: jupytext "percent" scripts of ``notebooks/`` that read a
reproduction's Parquet results with pandas and draw ``DIR/figures/*.png``.

The pipeline runs them in its own process (:func:`run_notebooks`); each also runs on
its own as a script, or in Jupyter, on the directory named by ``EELSWEEP_OUT``
(:func:`notebook_setup`, the first cell of every notebook).
"""

from __future__ import annotations

import json
import os
import runpy
import sys
import time
from pathlib import Path

from ..errors import InputError
from .studies import DEFAULT_NOTEBOOK_DIR, MODELS, RECORD_FILE

__all__ = ["OUT_ENV", "FIGURES", "expected_figures", "run_notebooks", "notebook_setup", "NotebookInputError"]

#: Environment variable the notebooks read: the output directory of a reproduce run.
OUT_ENV = "EELSWEEP_OUT"
#: Where a notebook run on its own looks when ``EELSWEEP_OUT`` is not set.
_DEFAULT_OUT = "out/paper"

#: True while :func:`run_notebooks` runs the scripts in this process: a notebook whose
#: inputs are missing must then raise (one failed figure), not exit the pipeline.
_running_notebooks = False

#: The notebook scripts and the figures each writes into ``DIR/figures``.
FIGURES: dict[str, tuple[str, ...]] = {
    "fig_demo1.py": ("demo1.png",),
    "fig_demo2.py": ("demo2.png", "demo2_brake.png"),
    "fig_search.py": ("search.png",),
    "fig_rob1.py": ("rob1.png",),
    "fig_symlin.py": ("symlin.png",),
    "fig_nonsym.py": ("nonsym_{model}.png",),
}


def expected_figures(script: str, models=MODELS) -> list[str]:
    """The PNG names ``script`` writes (``{model}`` expanded over ``models``)."""
    out = []
    for name in FIGURES[script]:
        out += [name.format(model=m) for m in models] if "{model}" in name else [name]
    return out


def run_notebooks(out, notebook_dir=None, names=None, log=None, models=MODELS) -> dict:
    """Run the notebook scripts (in this process) on the results in ``out``.

    Each script reads ``EELSWEEP_OUT`` and writes its figures (:data:`FIGURES`) into
    ``out/figures``. Returns ``{script: error}`` for the scripts that raised or did not
    write their figures (empty when all went well).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    global _running_notebooks
    root = Path(notebook_dir) if notebook_dir else DEFAULT_NOTEBOOK_DIR
    failures = {}
    previous = os.environ.get(OUT_ENV)
    os.environ[OUT_ENV] = str(Path(out).resolve())
    _running_notebooks = True
    try:
        for script in names or FIGURES:
            path = root / script
            t0 = time.perf_counter()
            try:
                if not path.is_file():
                    raise FileNotFoundError(f"{path} is missing")
                runpy.run_path(str(path), run_name="__main__")
                missing = [f for f in expected_figures(script, models) if not (Path(out) / "figures" / f).is_file()]
                if missing:
                    raise RuntimeError(f"did not write {', '.join(missing)}")
            except Exception as exc:  # report every failing notebook, not only the first
                failures[script] = f"{type(exc).__name__}: {exc}".splitlines()[0]
            finally:
                plt.close("all")
            if log is not None:
                print(
                    f"  {script}: {'failed' if script in failures else 'ok'} ({time.perf_counter() - t0:.1f} s)",
                    file=log,
                    flush=True,
                )
    finally:
        _running_notebooks = False
        if previous is None:
            os.environ.pop(OUT_ENV, None)
        else:
            os.environ[OUT_ENV] = previous
    return failures


class NotebookInputError(InputError, FileNotFoundError):
    """A figure notebook's inputs are not there: no ``eelsweep reproduce`` output at ``OUT``."""


def _missing_inputs_message(out: Path, missing: list[str]) -> str:
    where = f"{OUT_ENV}={os.environ[OUT_ENV]}" if OUT_ENV in os.environ else f"{OUT_ENV} is not set, so {_DEFAULT_OUT}"
    return (
        f"this notebook draws the results of eelsweep reproduce, but {out / missing[0]} is missing ({where}): "
        f"run `eelsweep reproduce --out {out}` first (--reduced for a quick one), or set {OUT_ENV} to its output"
    )


def notebook_setup(*needs: str) -> tuple[Path, Path, str]:
    """What every figure notebook starts with: ``(OUT, FIGURES, TAG)``.

    ``OUT`` is the ``eelsweep reproduce`` output directory (``EELSWEEP_OUT``, default
    ``out/paper``), ``FIGURES`` its ``figures/`` (created), ``TAG`` a title suffix that
    marks a reduced run. Run as a script (not in Jupyter), matplotlib draws off-screen;
    call this before importing ``matplotlib.pyplot``.

    ``needs``: the files and directories under ``OUT`` the notebook reads. If one is
    missing, a script run by hand prints one line on stderr saying so and what to run
    first, and exits 2; in Jupyter or :func:`run_notebooks` it raises
    :class:`NotebookInputError` with that line. Nothing is created then.
    """
    import matplotlib

    if "ipykernel" not in sys.modules:
        matplotlib.use("Agg")
    out = Path(os.environ.get(OUT_ENV, _DEFAULT_OUT))
    missing = [name for name in needs if not (out / name).exists()]
    if missing:
        message = _missing_inputs_message(out, missing)
        if "ipykernel" in sys.modules or _running_notebooks:
            raise NotebookInputError(message)
        print(f"eelsweep: error: {message}", file=sys.stderr)
        raise SystemExit(2)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    record_file = out / RECORD_FILE
    record = json.loads(record_file.read_text()) if record_file.is_file() else {}
    tag = " [REDUCED grid, short runs: not the paper's numbers]" if record.get("reduced") else ""
    return out, figures, tag
