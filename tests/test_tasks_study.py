"""The TASKS.md study command runs end to end (in its reduced form) and fills its blocks."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_the_study_fills_every_block_of_its_document(tmp_path):
    spec = importlib.util.spec_from_file_location("tasks_study", ROOT / "sweeps" / "tasks" / "study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    doc = tmp_path / "TASKS.md"
    names = ("tasks-tuning", "tasks-slalom", "tasks-answer")
    doc.write_text(
        "prose\n" + "".join(f"<!-- BEGIN generated:{n} (cmd) -->\nold\n<!-- END generated:{n} -->\n" for n in names),
        encoding="utf-8",
    )
    fig = tmp_path / "paths.png"
    assert (
        study.main(
            ["--reduced", "--out", str(tmp_path / "out"), "--jobs", "1", "--figure", str(fig), "--doc", str(doc)]
        )
        == 0
    )
    text = doc.read_text(encoding="utf-8")
    assert "old" not in text and text.startswith("prose\n")
    assert "| 1.00/1.00 | 45.3 |" in text  # the symmetric robot with the preset's gains, healthy
    assert "not passed" in text and text.count("Measured at revision `") == 2
    assert "Fastest on the slalom, healthy: **1.00/1.00**" in text
    assert fig.stat().st_size > 10_000
