"""The paper reproduction: study specs, spec rewriting, search refinement, and one reduced
end-to-end run of ``eelsweep reproduce`` whose tables and figures are checked for content."""

from __future__ import annotations

import math
import struct
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from eelsweep.paper import (
    FIGURES,
    REDUCED_ENV,
    STUDIES,
    ReproduceError,
    expected_figures,
    reduced_from_env,
    reproduce,
    study_spec,
)
from eelsweep.paper.refine import _neighbourhood
from eelsweep.sweep import load, load_spec, parse_spec, spec_from_dict

REPO = Path(__file__).resolve().parents[1]
SPECS = REPO / "sweeps" / "paper"

#: Cases of every study: full size, reduced. The counts follow from the specs' comments
#: (e.g. degradation: models x settings x (5 actuators x levels + healthy)).
CASES = {
    "demo1": (2 * 3, 2 * 3),
    "demo2": (2 * 4, 2 * 4),
    "amplitude_search": (2 * 3**5, 2 * 2**5),
    "offset_search": (2 * 3**5, 2 * 2**5),
    "degradation_symmetric": (2 * 4 * (5 * 10 + 1), 2 * 4 * (5 * 2 + 1)),
    "designs": (2 * 11 * 12, 2 * 3 * 12),
    "degradation_designs": (2 * 3 * 4 * (5 * 10 + 1), 2 * 3 * 4 * (5 * 1 + 1)),
    "actuator_layouts": (3 * 3 * 4, 3 * 3 * 4),
}
SETTINGS = {"forward straight", "reverse straight", "forward turning", "reverse turning"}


# --------------------------------------------------------------------------- specs
def test_every_study_has_a_full_and_a_reduced_spec():
    assert sorted(p.stem for p in SPECS.glob("*.toml")) == sorted(STUDIES)
    assert sorted(p.stem for p in (SPECS / "reduced").glob("*.toml")) == sorted(STUDIES)
    assert set(CASES) == set(STUDIES)


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_spec_validates_with_expected_case_count(name):
    full, reduced = load_spec(SPECS / f"{name}.toml"), load_spec(SPECS / "reduced" / f"{name}.toml")
    assert (full.n_cases, reduced.n_cases) == CASES[name]
    # Both structural models, as an axis, in every study.
    for spec in (full, reduced):
        assert {c.inputs["model"] for c in spec.cases()} == {"corotational", "linear"}


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_reduced_spec_varies_what_the_full_one_varies(name):
    full = tomllib.loads((SPECS / f"{name}.toml").read_text())
    red = tomllib.loads((SPECS / "reduced" / f"{name}.toml").read_text())
    params = lambda doc: [sorted(load_spec_axis_params(a)) for a in doc["axes"]]  # noqa: E731
    assert params(red) == params(full)
    run_length = {"duration", "dt", "metrics"}
    assert {k: v for k, v in red["base"].items() if k not in run_length} == {
        k: v for k, v in full["base"].items() if k not in run_length
    }


def load_spec_axis_params(axis: dict) -> set[str]:
    if "param" in axis:
        return {axis["param"]}
    if "zip" in axis:
        return set(axis["zip"])
    if "union" in axis:
        return set().union(*(load_spec_axis_params(a) for a in axis["union"]))
    return set().union(*(set(c) for c in axis["cases"]))


def test_full_size_runs_are_long_enough_to_settle():
    # Weak gaits (C_A = 0.5, a failed front actuator) settle only after 60-100 s (see the specs).
    for name in ("designs", "degradation_symmetric", "degradation_designs"):
        assert load_spec(SPECS / f"{name}.toml").case(0).inputs["duration"] >= 120.0
    for name in ("amplitude_search", "offset_search"):
        assert load_spec(SPECS / f"{name}.toml").case(0).inputs["duration"] >= 30.0


#: The studies of steady metrics (the demos are trajectories at a fixed step).
STEADY_STUDIES = ("actuator_layouts", "amplitude_search", "degradation_designs", "degradation_symmetric", "designs")
STEADY_STUDIES += ("offset_search",)


@pytest.mark.parametrize("name", STEADY_STUDIES)
def test_the_steady_studies_run_at_the_study_options(name):
    # issue 21 item 4: stop when steady and extrapolate (BENCHMARKS.md section 11). Not
    # dt = "auto": these studies run both models, and for the linear one the probe chose
    # 0.13-0.5 ms (benchmarks/NOTES.md), slower than the fixed 1 ms.
    for path in (SPECS / f"{name}.toml", SPECS / "reduced" / f"{name}.toml"):
        inputs = load_spec(path).case(0).inputs
        assert inputs["metrics.stop_when_steady"] and inputs["metrics.extrapolate"], path


def test_the_optimisation_grids_and_searches_run_at_the_study_options():
    optimize = REPO / "sweeps" / "optimize"
    names = ["amplitude_grid", "amplitude_grid_fast", "amplitude_ratios", "amplitude_ratios_de_heavy"]
    names += ["robust_speed", "speed_power_pareto", "turning_offsets"]
    for name in names:
        base = tomllib.loads((optimize / f"{name}.toml").read_text())["base"]
        assert base["dt"] == "auto" and base["metrics"]["stop_when_steady"] and base["metrics"]["extrapolate"], name


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_every_paper_spec_builds_the_same_from_its_dict(name):
    text = (SPECS / f"{name}.toml").read_text()
    again = spec_from_dict(tomllib.loads(text), name)
    original = parse_spec(text, name)
    assert (again.n_cases, again.hash) == (original.n_cases, original.hash)
    assert [c.inputs for c in again.cases()] == [c.inputs for c in original.cases()]


def test_study_spec_limits_the_model_axis():
    spec = study_spec("designs", models=("linear",))
    assert spec.n_cases == CASES["designs"][0] // 2
    assert {c.inputs["model"] for c in spec.cases()} == {"linear"}
    # The same cases as the full spec's linear half: the ids do not depend on the text.
    both = {c.case_id for c in load_spec(SPECS / "designs.toml").cases() if c.inputs["model"] == "linear"}
    assert {c.case_id for c in spec.cases()} == both


def test_study_spec_errors_name_the_fix(tmp_path):
    with pytest.raises(ReproduceError, match="unknown study 'demo3'; choose from demo1, demo2"):
        study_spec("demo3")
    with pytest.raises(ReproduceError, match=r"no such spec; .*pass --specs DIR"):
        study_spec("demo1", spec_dir=tmp_path)
    with pytest.raises(ReproduceError, match="models must be a comma-separated subset of corotational, linear"):
        reproduce(tmp_path / "out", models="corotational,beam")
    with pytest.raises(ReproduceError, match="jobs must be a positive integer"):
        reproduce(tmp_path / "out", jobs=0)


def test_reduced_switch_reads_the_environment(monkeypatch):
    for value, expected in (("1", True), ("yes", True), ("TRUE", True), ("0", False), ("", False)):
        monkeypatch.setenv(REDUCED_ENV, value)
        assert reduced_from_env() is expected
    monkeypatch.delenv(REDUCED_ENV)
    assert reduced_from_env() is False


# ---------------------------------------------------------------- search refinement
def test_product_neighbourhood_is_the_clipped_cube():
    interior = _neighbourhood((2.0, 2.0, 2.0, 2.0, 2.0), 1.0, (0.0, 5.0), "product")
    assert len(interior) == 3**5 and (1.0, 3.0, 2.0, 1.0, 3.0) in interior
    # At the bound the values clip (and collapse): {4, 5} twice, {0, 1} once, {2, 3, 4} twice.
    edge = _neighbourhood((5.0, 5.0, 0.0, 3.0, 3.0), 1.0, (0.0, 5.0), "product")
    assert len(edge) == 2 * 2 * 2 * 3 * 3
    assert all(0.0 <= x <= 5.0 for p in edge for x in p)


def test_axes_neighbourhood_moves_one_coordinate_at_a_time():
    pts = _neighbourhood((5.0, 2.5, 0.0), 0.5, (0.0, 5.0), "axes")
    assert pts[0] == (5.0, 2.5, 0.0)
    assert set(pts) == {(5.0, 2.5, 0.0), (4.5, 2.5, 0.0), (5.0, 2.0, 0.0), (5.0, 3.0, 0.0), (5.0, 2.5, 0.5)}
    with pytest.raises(ReproduceError, match="unknown refine neighbourhood 'cube'"):
        _neighbourhood((1.0,), 1.0, (0.0, 5.0), "cube")


def test_refinement_climbs_the_lattice_to_the_best_point():
    # A known answer without simulating: the rounds' "runs" score each point by its
    # distance to a target on the lattice, so the search must end there and stop.
    from eelsweep.paper import Refine
    from eelsweep.paper.refine import point_columns, refine_search

    columns = point_columns("amplitude_search")
    assert columns == ["A_1", "A_2", "A_3", "A_4", "A_5"]
    target = (4.0, 2.0, 5.0, 0.0, 3.0)
    runs, seen = [], {}

    def run(spec, tag):
        runs.append(tag)
        rows = []
        for case in spec.cases():
            point = tuple(case.inputs[c] for c in columns)
            seen[point] = -sum((a - b) ** 2 for a, b in zip(point, target))
            rows.append(
                {
                    "model": case.inputs["model"],
                    "status": "ok",
                    **dict(zip(columns, point)),
                    "velocity_along_heading_m_s": seen[point],
                }
            )
        return pd.DataFrame(rows)

    coarse = study_spec("amplitude_search", reduced=True, models=("linear",))
    df = run(coarse, "coarse")
    assert max(seen, key=seen.get) != target
    refine_search(
        "amplitude_search",
        coarse,
        df,
        models=("linear",),
        refine=Refine((1.0,), (20,), "axes"),
        run=run,
        say=lambda text: None,
    )
    assert max(seen, key=seen.get) == target
    assert runs[:3] == ["coarse", "linear-paper", "linear-s1-r1"] and len(runs) < 2 + 20  # stopped, not capped
    assert (5.0, 5.0, 4.0, 1.0, 1.0) in seen  # the paper's answer was scored too


def test_brake_study_takes_table_vi_from_the_schedule():
    from eelsweep.paper.brake import BRAKE_DURATIONS_S, BRAKE_SEGMENT, SCHEDULE_BRAKE_S, STOPPED_SEGMENT

    assert (BRAKE_SEGMENT, STOPPED_SEGMENT, SCHEDULE_BRAKE_S) == (2, 3, 3.55)
    full = BRAKE_DURATIONS_S["full"]
    assert len(full) == 21 + 1 and full[0] == 1.0 and full[-1] == 6.0 and SCHEDULE_BRAKE_S in full


def test_zero_crossing_interpolates_between_the_runs_around_it():
    from eelsweep.paper.brake import zero_crossing

    b = pd.DataFrame({"brake_s": [3.0, 1.0, 2.0], "u_after_brake_m_s": [-0.3, 0.2, 0.1]})
    assert zero_crossing(b) == pytest.approx(2.0 + 0.1 / 0.4)  # unsorted input, sign change from 2 s to 3 s
    assert math.isnan(zero_crossing(b.assign(u_after_brake_m_s=[0.3, 0.2, 0.1])))


# ------------------------------------------------------------- reduced end to end
def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def shared_reduced_run(tmp_path_factory) -> Path:
    """One reduced ``eelsweep reproduce`` through the real command line (about 30 s),
    shared with tests/test_notebooks.py: it lives in the session's base temp directory
    and is reused once its run record says it finished."""
    import json
    import shutil

    from eelsweep.cli import main

    out = tmp_path_factory.getbasetemp() / "paper-reduced"
    record = out / "reproduce.json"
    if not (record.is_file() and "total_s" in json.loads(record.read_text())):
        shutil.rmtree(out, ignore_errors=True)
        assert main(["reproduce", "--out", str(out), "--reduced", "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def reduced_run(tmp_path_factory):
    return shared_reduced_run(tmp_path_factory)


@pytest.mark.slow
def test_reduced_run_record(reduced_run):
    import json

    record = json.loads((reduced_run / "reproduce.json").read_text())
    assert record["reduced"] is True and record["models"] == ["corotational", "linear"]
    assert record["studies"] == list(STUDIES)
    assert record["notebook_failures"] == {}
    assert 0 < record["total_s"] < 600
    assert set(record["timings_s"]) >= {f"sweep {s}" for s in STUDIES} | {"notebooks"}


@pytest.mark.slow
def test_reduced_run_writes_every_figure(reduced_run):
    wanted = [f for script in FIGURES for f in expected_figures(script)]
    assert "nonsym_linear.png" in wanted and len(wanted) == 8
    for name in wanted:
        path = reduced_run / "figures" / name
        assert path.is_file(), name
        assert path.stat().st_size > 20_000, f"{name} is suspiciously small"
        width, height = _png_size(path)
        assert width > 600 and height > 300, (name, width, height)


@pytest.mark.slow
def test_demo_tables_have_one_row_per_segment(reduced_run):
    d1 = pd.read_csv(reduced_run / "tables" / "demo1.csv")
    assert len(d1) == 2 * 3
    for model, g in d1.groupby("model"):
        assert g["label"].tolist() == ["straight", "slight left turn", "hard right turn"]
        assert g["c_o"].tolist() == [0.0, -0.2, 1.0]
        # C_O = -0.2 turns left (counter-clockwise), C_O = +1 right, and tighter.
        seg = g.set_index("segment")
        assert seg.loc[1, "angular_velocity_rad_s"] > 0 > seg.loc[2, "angular_velocity_rad_s"]
        assert seg.loc[2, "turning_radius_m"] < seg.loc[1, "turning_radius_m"]
        # Segments abut: the velocity at the end of one is the velocity at the start of the next.
        assert np.allclose(g["u_end_m_s"].to_numpy()[:-1], g["u_start_m_s"].to_numpy()[1:])
    d2 = pd.read_csv(reduced_run / "tables" / "demo2.csv")
    assert len(d2) == 2 * 4
    assert d2.groupby("model")["label"].apply(list).tolist() == [["accelerate", "cruise", "brake", "stopped"]] * 2
    assert (d2[d2["label"] == "cruise"]["mean_power_w"] == 0.0).all()  # actuators off


@pytest.mark.slow
def test_brake_table_longer_brake_reverses_further(reduced_run):
    b = pd.read_csv(reduced_run / "tables" / "demo2_brake.csv")
    assert set(b["brake_s"]) == {2.0, 3.55}
    for model, g in b.groupby("model"):
        g = g.set_index("brake_s")
        assert g.loc[2.0, "u_before_m_s"] == pytest.approx(g.loc[3.55, "u_before_m_s"])  # same run until the brake
        assert g.loc[3.55, "u_after_brake_m_s"] < g.loc[2.0, "u_after_brake_m_s"]


@pytest.mark.slow
def test_layout_study_table_has_every_variant_and_its_brake(reduced_run):
    t = pd.read_csv(reduced_run / "tables" / "actuator_layouts.csv")
    variants = set(zip(t["actuator_layout"], t["model"], t["frame"]))
    assert len(t) == 36 and len(variants) == 9
    assert ("authors", "linear", "authors_published") in variants
    assert (t["status"] == "ok").all() and t["demo2_u_after_brake_m_s"].notna().all()
    brake = t.groupby(["actuator_layout", "model", "frame"])["demo2_u_after_brake_m_s"].first()
    # The layouts are not equivalent: the symmetric pairs' 1.5 tau l_sec brakes harder.
    assert (
        brake["symmetric_pairs", "corotational", "consistent"] < brake["authors", "corotational", "consistent"] - 0.05
    )
    from eelsweep.paper.blocks import _layouts_block

    block = _layouts_block(t)
    assert block.count("\n| symmetric_pairs |") == 3 and "authors' published frame" in block


@pytest.mark.slow
def test_reproduction_blocks_need_a_full_run(reduced_run):
    from eelsweep.paper import reproduction_blocks

    with pytest.raises(ReproduceError, match="holds a reduced run; REPRODUCTION.md is written from a full run only"):
        reproduction_blocks(reduced_run)


def test_layout_override_reaches_every_study_but_the_layout_study():
    spec = study_spec("designs", layout="symmetric_pairs")
    assert {c.inputs["actuator_layout"] for c in spec.cases()} == {"symmetric_pairs"}
    layouts = study_spec("actuator_layouts", layout="symmetric_pairs")
    assert {c.inputs["actuator_layout"] for c in layouts.cases()} == {"authors", "symmetric_pairs", "end_couple"}
    limited = study_spec("actuator_layouts", models=("linear",))
    assert {(c.inputs["model"], c.inputs["frame"]) for c in limited.cases()} == {
        ("linear", "consistent"),
        ("linear", "authors_published"),
    }
    with pytest.raises(ReproduceError, match="layout must be one of authors, symmetric_pairs, end_couple"):
        reproduce("unused", layout="spiral")


WET = {"added_mass_coefficient": 1.0}


@pytest.mark.parametrize("reduced", [True, False], ids=["reduced", "full"])
def test_no_override_leaves_every_spec_its_file_text_and_hash(reduced):
    for name in STUDIES:
        path = SPECS / ("reduced" if reduced else "") / f"{name}.toml"
        plain = parse_spec(path.read_text(), str(path))
        # the layout study sweeps actuator_layout: an override of it leaves the spec alone
        for overrides in (None, *([{"actuator_layout": "end_couple"}] if name == "actuator_layouts" else [])):
            spec = study_spec(name, reduced=reduced, overrides=overrides)
            assert spec.text == path.read_text() and spec.hash == plain.hash, name


def test_an_override_reaches_every_study_and_the_runs_simulated_outside_the_sweeps():
    from eelsweep.paper.refine import _refine_spec
    from eelsweep.sweep.case import build_objects

    for name in STUDIES:
        dry, wet = study_spec(name, reduced=True), study_spec(name, reduced=True, overrides=WET)
        assert wet.hash != dry.hash, name
        assert {c.inputs["added_mass_coefficient"] for c in wet.cases()} == {1.0}, name
        # the refinement rounds are built from the coarse spec's [base]
        if name in ("amplitude_search", "offset_search"):
            sub = _refine_spec(wet.doc, name, "linear", "t", [(1.0, 2.0, 3.0, 4.0, 5.0)], "test")
            assert {c.inputs["added_mass_coefficient"] for c in sub.cases()} == {1.0}
    # the demo trajectories and the brake study rerun the demo sweeps' case inputs
    case = next(iter(study_spec("demo2", reduced=True, overrides=WET).cases()))
    assert build_objects(case.inputs)[2]["fluid"].added_mass_coefficient == 1.0


def test_an_override_a_study_sweeps_leaves_that_study_alone():
    base = study_spec("amplitude_search", reduced=True)
    spec = study_spec("amplitude_search", reduced=True, overrides={"A_2": 0.5, **WET})
    assert [c.inputs["A_2"] for c in spec.cases()] == [c.inputs["A_2"] for c in base.cases()]
    assert {c.inputs["A_2"] for c in study_spec("designs", reduced=True, overrides={"A_2": 0.5}).cases()} == {0.5}


@pytest.mark.parametrize(
    "option, message",
    [
        (["--set", "added_mass=1"], "--set added_mass: unknown parameter 'added_mass'"),
        (["--set", "added_mass_coefficient=-1"], "--set added_mass_coefficient: added_mass_coefficient must be >= 0"),
        (["--set", "added_mass_coefficient=wet"], "added_mass_coefficient must be a number (got a string 'wet')"),
        (["--set", "added_mass_coefficient"], "--set takes KEY=VALUE with KEY a sweep parameter"),
        (["--set", "added_mass_coefficient=1", "--set", "added_mass_coefficient=2"], "given twice"),
        (["--set", "model=linear"], "choose them with --models"),
        (["--set", "actuator_layout=spiral"], "actuator_layout 'spiral' is not one of authors"),
        (["--layout", "spiral"], "layout must be one of authors, symmetric_pairs, end_couple"),
        (["--layout", "authors", "--set", "actuator_layout=end_couple"], "the layout is given twice"),
        (["--set", "actuator_layout=end_couple", "--only", "actuator_layouts"], "would change nothing"),
        (["--set", "dt=0.5"], "study demo1 with dt=0.5: case 0: dt = 0.5 s gives 1.33 steps per gait cycle"),
    ],
)
def test_a_bad_override_is_refused_before_anything_runs(option, message, tmp_path, capsys):
    from eelsweep.cli import main

    out = tmp_path / "out"
    assert main(["reproduce", "--out", str(out), "--reduced", *option]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eelsweep: error: ") and message in err, err
    assert not out.exists()


@pytest.fixture(scope="module")
def wet_run(tmp_path_factory):
    """A reduced reproduction with the water's inertia, linear model, no figures (~15 s)."""
    out = tmp_path_factory.mktemp("paper-wet")
    reproduce(out, reduced=True, models="linear", figures=False, overrides=WET)
    return out


def _table_rows(block: str, first: str) -> list[list[str]]:
    """The rows of the Markdown table of ``block`` whose header starts with ``| first |``."""
    lines = block.split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first} |"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split(" | ")])
    return rows


@pytest.mark.slow
def test_the_override_reaches_every_sweep_the_brake_study_and_the_record(wet_run, reduced_run):
    import json

    from eelsweep.paper.trajectories import demo_cases

    record = json.loads((wet_run / "reproduce.json").read_text())
    assert record["overrides"] == WET and record["overrides_left_to_axes"] == {}
    folders = [d for d in (wet_run / "sweeps").glob("*") if not d.name.endswith("_refine")]
    folders += list((wet_run / "sweeps").glob("*_refine/*"))
    assert len(folders) == len(STUDIES) + 4  # each search: the paper's point and one round
    for folder in folders:
        assert (load(folder)["added_mass_coefficient"] == 1.0).all(), folder
    assert demo_cases(wet_run, "demo2")["linear"]["added_mass_coefficient"] == 1.0
    # the brake study ran in the water: other speeds than the dry run's
    wet = pd.read_csv(wet_run / "tables" / "demo2_brake.csv").set_index("brake_s")
    dry = pd.read_csv(reduced_run / "tables" / "demo2_brake.csv").query("model == 'linear'").set_index("brake_s")
    assert (wet["u_after_brake_m_s"] - dry["u_after_brake_m_s"]).abs().min() > 1e-3


@pytest.mark.slow
def test_the_comparison_block_lists_both_runs_verdicts_for_every_claim(wet_run, reduced_run, tmp_path):
    import json
    import shutil

    from eelsweep.paper import CLAIMS, comparison_blocks

    block = comparison_blocks(reduced_run, compare=wet_run)["override-change"]
    assert block.startswith("**Reduced runs**")
    assert "verdict, added_mass_coefficient = 0 | verdict, added_mass_coefficient = 1" in block
    rows = _table_rows(block, "#")
    verdicts = {"agrees", "partly", "disagrees"}
    by_claim = {(r[1], r[2]): r for r in rows}
    for claim in CLAIMS:
        dry_and_wet = by_claim[claim.id, "linear"]
        assert dry_and_wet[3] in verdicts and dry_and_wet[4] in verdicts, dry_and_wet
        assert dry_and_wet[5] and dry_and_wet[6]  # the deciding numbers of both
        assert dry_and_wet[7] == ("" if dry_and_wet[3] == dry_and_wet[4] else "**changed**")
        dry_only = by_claim[claim.id, "corotational"]  # the wet run ran the linear model only
        assert dry_only[3] in verdicts and dry_only[4] == "not run", dry_only
    rankings = _table_rows(block.split("Rankings")[1], "#")
    ranked = {r[1] for r in rankings}
    assert {"amplitude-ratio", "offset-ratio", "rob1-speed", "rob1-turning", "recommend-1.25"} <= ranked
    assert all(r[3].startswith("best ") for r in rankings if r[1] == "amplitude-ratio")
    assert all(r[3].startswith("fwd ") and " > " in r[3] for r in rankings if r[1] == "rob1-speed")
    # a reduced run beside a full-size one is refused
    full = tmp_path / "full"
    shutil.copytree(wet_run, full)
    rec = json.loads((full / "reproduce.json").read_text())
    (full / "reproduce.json").write_text(json.dumps({**rec, "reduced": False}))
    with pytest.raises(ReproduceError, match="compare runs of one size"):
        comparison_blocks(reduced_run, compare=full)


def test_a_ranking_change_tells_the_first_places_from_the_order_below():
    from eelsweep.paper.blocks import _TOP_KEPT, _ranking_change

    assert _ranking_change("fwd 2 > 1 > 3; rev 3 > 1 > 2", "fwd 2 > 1 > 3; rev 3 > 1 > 2") == ""
    assert _ranking_change("fwd 2 > 1 > 3; rev 3 > 1 > 2", "fwd 2 > 3 > 1; rev 3 > 2 > 1") == _TOP_KEPT
    assert _ranking_change("fwd 2 > 1 > 3; rev 3 > 1 > 2", "fwd 2 > 1 > 3; rev 1 > 3 > 2") == "**reordered**"
    assert _ranking_change("best 1.00 0.60", "best 0.60 1.00") == "**reordered**"


def test_the_compared_runs_are_named_by_what_they_differ_in():
    from eelsweep.paper.blocks import _labels

    dry = {"actuator_layout": "authors"}  # a record of before --set: no overrides
    wet = {"actuator_layout": "authors", "overrides": {"added_mass_coefficient": 1.0}}
    assert _labels(dry, wet) == ("added_mass_coefficient = 0", "added_mass_coefficient = 1")
    other = {"actuator_layout": "end_couple", "overrides": {"actuator_layout": "end_couple"}}
    assert _labels(dry, other) == ("actuator_layout = authors", "actuator_layout = end_couple")
    assert _labels(dry, dry) == ("this run", "the other run")


def test_the_run_block_names_the_overrides_of_the_run(tmp_path):
    from eelsweep.paper.blocks import _run_block

    record = {"started_utc": "t", "total_s": 60.0, "jobs": 2, "backend": "loky", "timings_s": {"sweep demo1": 1.0}}
    (tmp_path / "sweeps").mkdir()
    assert "`--set" not in _run_block(record, tmp_path)  # a record of before --set
    wet = {**record, "actuator_layout": "end_couple", "overrides": {"actuator_layout": "end_couple", **WET}}
    assert "actuator layout `end_couple`, `--set added_mass_coefficient=1.0`. " in _run_block(wet, tmp_path)


@pytest.mark.parametrize(
    "option, message",
    [
        (["--compare", "x"], "--compare compares runs in a document's blocks: give --doc FILE.md too"),
        (["--baseline", "x"], "--baseline compares runs in a document's blocks: give --doc FILE.md too"),
        (["--compare", "nowhere", "--doc", "d.md"], "--compare nowhere: no reproduction there (no reproduce.json)"),
        (["--compare", "full", "--doc", "d.md"], "--compare full holds a full-size run and this one is a reduced run"),
    ],
)
def test_a_comparison_without_its_document_or_run_is_refused_before_the_run(
    option, message, tmp_path, capsys, monkeypatch
):
    from eelsweep.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "reproduce.json").write_text('{"reduced": false}')
    assert main(["reproduce", "--out", "out", "--reduced", *option]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_degradation_tables_cover_actuators_and_levels(reduced_run):
    sym = pd.read_csv(reduced_run / "tables" / "degradation_symmetric.csv")
    assert set(sym["taper"]) == {"1.00/1.00"} and set(sym["setting"]) == SETTINGS
    for (model, setting, j), g in sym.groupby(["model", "setting", "actuator"]):
        assert sorted(g["functionality"]) == [0.0, 0.5, 1.0], (model, setting, j)
    assert set(sym["actuator"]) == {1, 2, 3, 4, 5}
    assert len(sym) == 2 * 4 * 5 * 3
    # The healthy robot is one run shared by every actuator's curve.
    healthy = sym[sym["functionality"] == 1.0].groupby(["model", "setting"])["linear_speed_m_s"].nunique()
    assert (healthy == 1).all()
    des = pd.read_csv(reduced_run / "tables" / "degradation_designs.csv")
    assert set(des["taper"]) == {"1.50/0.50", "1.25/0.75", "1.00/1.00"}
    assert sorted(set(des["functionality"])) == [0.0, 1.0]
    # The 1/1 rows of the three-design study are the symmetric study's cases: the same
    # inputs, so the same case ids. Warm-started along different chains, their values
    # agree only to the settling tolerance once steady (these 4 s runs are not).
    sym_ids = set(load(reduced_run / "sweeps" / "degradation_symmetric")["case_id"])
    des_rows = load(reduced_run / "sweeps" / "degradation_designs")
    ones = des_rows[des_rows["taper"] == "1.00/1.00"]
    assert len(ones) == 2 * 4 * (5 + 1) and set(ones["case_id"]) <= sym_ids


@pytest.mark.slow
def test_designs_table(reduced_run):
    d = pd.read_csv(reduced_run / "tables" / "designs.csv")
    assert len(d) == 2 * 3 * 12
    assert set(zip(d["kind"], d["level"])) == {(k, lv) for k in ("straight", "turning") for lv in (1.0, 0.75, 0.5)}
    assert (d[d["kind"] == "straight"]["turning_radius_m"] == math.inf).all()


@pytest.mark.slow
def test_search_tables(reduced_run):
    for name, letter in (("amplitude_search", "A"), ("offset_search", "O")):
        t = pd.read_csv(reduced_run / "tables" / f"{name}.csv")
        assert {"coarse", "paper", "s1-r1"} <= set(t["stage"])
        best = pd.read_csv(reduced_run / "tables" / f"{name}_best.csv")
        assert list(best["model"]) == ["corotational", "linear"]
        for _, b in best.iterrows():
            inside = t[(t["model"] == b["model"]) & (t[[f"{letter}_{j}" for j in range(1, 6)]] <= 5.0).all(axis=1)]
            assert b["objective"] == pytest.approx(inside["objective"].max())
    # The paper's offsets [3.5 5.5 6.5 6.5 3.5] lie outside [0, 5]: run, but never "best".
    off = pd.read_csv(reduced_run / "tables" / "offset_search_best.csv")
    assert off["paper_point_objective"].notna().all()
    assert (off[[f"O_{j}" for j in range(1, 6)]] <= 5.0).all().all()


@pytest.mark.slow
def test_claims_cover_every_claim_for_both_models(reduced_run):
    claims = pd.read_csv(reduced_run / "tables" / "claims.csv")
    ids = {
        "demo1",
        "smooth-transitions",
        "demo2-brake",
        "amplitude-ratio",
        "offset-ratio",
        "rob1-speed",
        "rob1-turning",
        "symlin-CA1",
        "symlin-CA075",
        "symlin-CA05",
        "symlin-turn-forward",
        "symlin-turn-reverse",
        "recommend-1.25",
        "nonsym-speed",
        "nonsym-turning",
    }
    assert ids <= set(claims["claim"])
    assert claims.groupby("claim")["model"].apply(lambda m: sorted(m) == ["corotational", "linear"]).all()
    assert set(claims["verdict"]) <= {"agrees", "partly", "disagrees"}  # no "n/a": every check ran
    assert claims["deciding"].notna().all() and (claims["deciding"].str.len() > 0).all()
    ranked = set(claims.dropna(subset=["ranking"])["claim"])  # the claims about an order give it
    assert ranked == {
        "amplitude-ratio",
        "offset-ratio",
        "rob1-speed",
        "rob1-turning",
        "recommend-1.25",
        "nonsym-speed",
        "nonsym-turning",
        "conclusion-front-back",
    }
    text = (reduced_run / "claims.md").read_text()
    assert text.startswith("# Claims of the paper against eelsweep") and "**Reduced run**" in text


@pytest.mark.slow
def test_rerun_resumes_without_simulating(reduced_run, tmp_path):
    import shutil

    copy = tmp_path / "again"  # a copy: the shared run stays as it was for other tests
    shutil.copytree(reduced_run, copy)
    parquet = copy / "sweeps" / "demo1" / "results.parquet"
    before = parquet.stat().st_mtime_ns
    record = reproduce(copy, reduced=True, only=["demo1"], figures=False)
    assert parquet.stat().st_mtime_ns == before
    assert record["timings_s"]["sweep demo1"] < 5.0


@pytest.mark.slow
def test_restart_discards_earlier_results(reduced_run, tmp_path):
    import shutil

    copy = tmp_path / "again"
    shutil.copytree(reduced_run, copy)
    stale = copy / "sweeps" / "amplitude_search_refine" / "linear-s9-r9"
    stale.mkdir()
    reproduce(copy, reduced=True, only=["demo1"], figures=False, restart=True)
    assert not stale.exists() and not (copy / "sweeps" / "designs").exists()
    assert len(pd.read_csv(copy / "tables" / "demo1.csv")) == 6


@pytest.mark.slow
def test_every_study_folder_reads_with_plain_pandas(reduced_run):
    from eelsweep.sweep import load

    folders = sorted(p.parent for p in (reduced_run / "sweeps").rglob("_eelsweep"))
    assert len(folders) >= len(STUDIES) + 2  # the studies and the searches' refinement rounds
    for folder in folders:
        rows = pd.read_parquet(folder)  # what a user without eelsweep does
        assert sorted(rows["case_id"]) == sorted(load(folder)["case_id"]), folder


def test_the_simulation_speed_claim_counts_the_steps_taken_not_duration_over_dt(tmp_path):
    # A run stopped when steady simulates less than its duration: claim 20's steps per
    # second must divide the steps it took (simulated_s / dt) by its wall time (it divided
    # duration / dt, 2.7x too many here, and "1,091,652" in REPRODUCTION.md).
    from eelsweep.paper.checks import check_speed
    from eelsweep.sweep import run_sweep

    base = {"n_elements": 10, "c_o": 1.0, "duration": 40.0, "dt": 4e-3}
    base["metrics"] = {"min_time_s": 1.0, "stop_when_steady": True}
    run_sweep(spec_from_dict({"base": base}), tmp_path / "sweeps" / "designs", jobs=1)
    row = load(tmp_path / "sweeps" / "designs").iloc[0]
    assert row["simulated_s"] < 0.5 * row["duration"]
    outcome = check_speed(None, tmp_path, "corotational")
    steps_per_s = row["simulated_s"] / row["dt"] / row["wall_time_s"]
    assert outcome.finding.startswith(f"median {steps_per_s:,.0f} time steps per second per worker")
    assert "dt = 4 ms" in outcome.finding and outcome.verdict == "agrees"
    assert outcome.deciding == f"{steps_per_s:,.0f} steps/s"
