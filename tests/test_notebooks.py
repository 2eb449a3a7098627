"""The figure notebooks: plain jupytext "percent" scripts with no stored outputs, each run
as a script (its own Python process) on the outputs of a reduced ``eelsweep reproduce``."""

from __future__ import annotations

import os
import runpy
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from eelsweep.paper import FIGURES, OUT_ENV, expected_figures

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_reproduce import shared_reduced_run  # noqa: E402  (the one reduced run of the session)


def test_every_notebook_is_listed_and_every_listed_one_exists():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.py")) == sorted(FIGURES)


@pytest.mark.parametrize("script", sorted(FIGURES))
def test_notebook_is_a_percent_script_without_outputs(script):
    text = (NOTEBOOKS / script).read_text()
    assert text.startswith("# ---\n# jupyter:\n#   jupytext:")
    assert "format_name: percent" in text
    cells = text.count("\n# %%")
    assert cells >= 3, "a notebook has markdown and code cells"
    assert "# %% [markdown]" in text
    assert "execution_count" not in text and "outputs" not in text  # nothing stored
    assert "OUT, FIGURES, TAG = notebook_setup(" in text  # reads the documented switch
    for name in FIGURES[script]:
        assert name.split("{")[0] in text  # writes the figure the registry promises


def test_notebook_setup_reads_the_output_switch(tmp_path, monkeypatch):
    from eelsweep.paper import notebook_setup

    monkeypatch.setenv(OUT_ENV, str(tmp_path / "paper"))
    out, figures, tag = notebook_setup()
    assert out == tmp_path / "paper" and figures == out / "figures" and figures.is_dir()
    assert tag == ""
    (out / "reproduce.json").write_text('{"reduced": true}')
    assert "REDUCED" in notebook_setup()[2]


HINT = (
    "is missing (EELSWEEP_OUT is not set, so out/paper): run `eelsweep reproduce --out out/paper` first "
    "(--reduced for a quick one), or set EELSWEEP_OUT to its output"
)


def test_a_notebook_run_by_hand_without_results_says_what_to_run_first(tmp_path):
    # Before: a FileNotFoundError traceback from pandas, after creating out/paper/figures
    # in the working directory.
    env = {k: v for k, v in os.environ.items() if k != OUT_ENV}
    proc = subprocess.run(
        [sys.executable, str(NOTEBOOKS / "fig_demo1.py")], env=env, cwd=tmp_path, capture_output=True, text=True
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        "eelsweep: error: this notebook draws the results of eelsweep reproduce, but "
        f"out/paper/trajectories/demo1.parquet {HINT}"
    ]
    assert list(tmp_path.iterdir()) == []  # nothing created


@pytest.mark.parametrize("script", sorted(FIGURES))
def test_every_notebook_checks_its_inputs_first(script, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv(OUT_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(NOTEBOOKS / script), run_name="__main__")
    assert exit_.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("eelsweep: error: this notebook draws") and err[0].endswith(HINT)
    assert list(tmp_path.iterdir()) == []


def test_a_notebook_whose_inputs_are_missing_is_one_failed_figure_of_the_pipeline(tmp_path):
    from eelsweep.paper import run_notebooks

    failures = run_notebooks(tmp_path / "empty", names=["fig_rob1.py"])
    assert list(failures) == ["fig_rob1.py"]
    assert failures["fig_rob1.py"].startswith("NotebookInputError: this notebook draws the results of eelsweep")


@pytest.fixture(scope="module")
def reduced_out(tmp_path_factory):
    return shared_reduced_run(tmp_path_factory)


@pytest.mark.parametrize("script", sorted(FIGURES))
@pytest.mark.slow
def test_notebook_runs_as_a_script(script, reduced_out, tmp_path):
    # A copy of the reduced outputs without figures, so each PNG found was drawn here.
    out = tmp_path / "out"
    shutil.copytree(reduced_out, out, ignore=shutil.ignore_patterns("figures"))
    env = {**os.environ, OUT_ENV: str(out), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(NOTEBOOKS / script)], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    written = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert written == sorted(expected_figures(script))
    for name in written:
        data = (out / "figures" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = struct.unpack(">II", data[16:24])
        assert width > 600 and height > 300 and len(data) > 20_000, (name, width, height, len(data))
