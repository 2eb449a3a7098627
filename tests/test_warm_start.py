"""Warm start (issue 14 item 2): the graph from the grid, the start state, chains on every
backend, exact resume, and the warm_start_from column. Real Parquet, loky and Dask."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from eelsweep.design import Design
from eelsweep.gait import Gait
from eelsweep.handover import centre_of_mass, move_to_rest_pose, sample_index, start_state
from eelsweep.simulate import simulate
from eelsweep.sweep import SpecError, SweepError, load, load_spec, parse_spec, run_sweep
from eelsweep.sweep.case import run_chain
from eelsweep.sweep.schema import build_schema
from eelsweep.sweep.warm import chain_parents, chains, plan_chain, warm_start_parents

pytestmark = pytest.mark.usefixtures("compiled_kernels")

#: 2 designs x 4 c_a values, 6 s runs at 10 elements: chains of 4 along c_a.
WARM = """
[sweep]
warm_start = "nearest"
[base]
model = "corotational"
n_elements = 10
duration = 6.0
dt = 2e-3
[base.metrics]
min_time_s = 1.0
[[axes]]
param = "taper"
values = ["1.50/0.50", "1.00/1.00"]
[[axes]]
param = "c_a"
values = [1.0, 0.8, 0.6, 0.4]
"""


def comparable(df):
    return df.drop(columns=["wall_time_s"])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The warm-start sweep run serially, uninterrupted: (spec path, table)."""
    root = tmp_path_factory.mktemp("warm")
    path = root / "warm.toml"
    path.write_text(WARM, encoding="utf-8")
    run_sweep(path, root / "serial", backend="serial")
    return path, load(root / "serial")


# ------------------------------------------------------------------ the graph
def test_the_graph_follows_the_last_axis_matching_design_and_direction():
    """The designs study's setting axis: directions alternate, so forward cases chain
    to forward ones and reverse to reverse; the nearest in (c_a, c_o), ties to the latest."""
    spec = parse_spec(
        """
[sweep]
warm_start = "nearest"
[base]
model = "linear"
duration = 2.0
dt = 2e-3
[base.metrics]
min_time_s = 0.5
[[axes]]
param = "taper"
values = ["1.50/0.50", "1.00/1.00"]
[[axes]]
label = "setting"
zip.direction = ["forward", "reverse", "forward", "reverse", "forward", "forward", "forward"]
zip.c_a = [1.0, 1.0, 0.75, 0.75, 0.5, 1.0, 1.0]
zip.c_o = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5]
"""
    )
    parents = warm_start_parents(spec)
    # c_a spans 0.5, c_o 1: case 5 (1, 1) is 1.0 from case 0, 1.5 from 2, 2.0 from 4;
    # case 6 (1, 0.5) is 0.5 from case 0 and 0.5 from case 5: the tie goes to the latest.
    first = {2: 0, 3: 1, 4: 2, 5: 0, 6: 5}
    assert parents == {**first, **{k + 7: v + 7 for k, v in first.items()}}
    assert [len(c) for c in chains(spec)] == [7, 7]


def test_schedules_tasks_and_other_designs_never_warm_start():
    rows = [
        {"n_elements": 10, "c_a": 1.0, "direction": "forward"},
        {"n_elements": 20, "c_a": 0.9, "direction": "forward"},  # another design
        {"n_elements": 10, "c_a": 0.8, "direction": "forward", "task": "slalom"},
        {"n_elements": 10, "c_a": 0.7, "direction": "forward", "schedule": "turn"},
        {"n_elements": 10, "c_a": 0.6, "direction": "forward"},
        {"n_elements": 20, "c_a": 0.5, "direction": "forward"},
    ]
    assert chain_parents(rows) == [None, None, None, None, 0, 1]


def test_resume_plans_rebuild_the_ancestors_without_writing_them(reference):
    path, _ = reference
    spec = load_spec(path)
    chain = next(chains(spec))
    ids = [c.case_id for c in chain]
    plan = plan_chain(chain, done={ids[0], ids[1], ids[3]})  # case 2 is missing
    assert [c[0] for c in plan.cases] == [0, 1, 2] and plan.write == (False, False, True)
    assert plan.parents == (None, 0, 1) and plan.parent_ids == ("", ids[0], ids[1])
    assert plan_chain(chain, done=set(ids)) is None


# ------------------------------------------------------------------ the spec
def test_warm_start_is_validated_and_part_of_the_spec_identity(reference, tmp_path):
    with pytest.raises(SpecError, match=r"sweep.warm_start: 'nearst' is not one of none, nearest"):
        parse_spec(WARM.replace('"nearest"', '"nearst"'))
    cold_text = WARM.replace('warm_start = "nearest"', "")
    warm, cold = parse_spec(WARM), parse_spec(cold_text)
    assert warm.warm_start == "nearest" and cold.warm_start == "none"
    assert warm.hash != cold.hash
    assert parse_spec(WARM.replace('"nearest"', '"none"')).hash == cold.hash
    assert "warm_start_from" in build_schema(warm).names
    assert "warm_start_from" not in build_schema(cold).names
    # A directory run without warm start is not resumed with it.
    run_sweep(cold, tmp_path / "out", backend="serial")
    with pytest.raises(SweepError, match="holds results of a different spec"):
        run_sweep(warm, tmp_path / "out", backend="serial")


# ------------------------------------------------------------------ the state
def _design():
    return Design(n_elements=10)


def test_a_rest_state_maps_to_itself_exactly():
    design = _design()
    for model in ("corotational", "linear"):
        q = np.zeros((design.n_nodes, 3))
        q[:, 0] = design.reference_positions
        v = np.zeros_like(q)
        q2, v2 = move_to_rest_pose(q, v, design, model)
        assert np.array_equal(q2, q) and np.array_equal(v2, v)


def test_the_start_state_is_at_a_whole_cycle_with_heading_zero_at_the_rest_centre():
    design = _design()
    result = simulate(design, Gait(c_o=0.5), duration=3.1, dt=2e-3, model="corotational")
    k = sample_index(result.phase)
    step = np.diff(result.phase).max()  # the phase advance of one record
    cycles = np.floor(result.phase[k] / (2 * math.pi))
    assert cycles >= 1 and 0 <= result.phase[k] - 2 * math.pi * cycles <= step
    assert result.phase[k:].max() < 2 * math.pi * (cycles + 1)  # the LAST whole cycle
    q0, v0 = start_state(result)
    rest = np.zeros_like(q0)
    rest[:, 0] = design.reference_positions
    assert abs(q0[:, 2].mean()) < 1e-15
    np.testing.assert_allclose(
        centre_of_mass(q0, design, "corotational"), centre_of_mass(rest, design, "corotational"), atol=1e-15
    )
    # Speeds are rotated, not changed; angular rates are kept.
    np.testing.assert_allclose(np.hypot(v0[:, 0], v0[:, 1]), np.hypot(*result.nodes_rate[k, :, :2].T), rtol=1e-13)
    np.testing.assert_array_equal(v0[:, 2], result.nodes_rate[k, :, 2])


def test_a_run_ending_a_round_off_short_of_a_whole_cycle_hands_over_its_last_state():
    # 5760 steps of T / 960 end at 3.9999999999999996 s, the phase a round-off short of
    # 6 cycles: the hand-over is the last record, not one a cycle earlier (3.34 s).
    from eelsweep.stepsize import gait_period

    period = gait_period(Gait())
    result = simulate(_design(), Gait(), duration=4.0, dt=period / 960, model="linear")
    assert result.phase[-1] < 12 * math.pi  # the round-off the test is about
    assert sample_index(result.phase) == len(result.t) - 1


def test_a_run_from_the_moved_state_swims_as_from_the_state_itself():
    """The corotational model is invariant under a rigid motion: the same speed and
    turning rate from the rotated and translated start state as from the original."""
    design = _design()
    result = simulate(design, Gait(c_o=0.5), duration=3.1, dt=2e-3, model="corotational")
    k = sample_index(result.phase)
    original = (result.nodes[k], result.nodes_rate[k])
    assert abs(result.heading[k]) > 0.05  # it has turned: the rotation is not trivial
    moved = start_state(result)
    runs = [simulate(design, Gait(c_o=0.5), duration=2.0, dt=2e-3, q0=q, v0=v) for q, v in (original, moved)]
    speed = [np.hypot(*r.com_velocity.T) for r in runs]
    omega = [np.gradient(r.heading, r.t) for r in runs]
    np.testing.assert_allclose(speed[1], speed[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(omega[1], omega[0], rtol=0, atol=1e-12)


def test_a_failed_parent_gives_no_state_and_its_child_starts_from_rest(reference):
    path, _ = reference
    chain = next(chains(load_spec(path)))[:2]
    plan = plan_chain(chain, done=set())
    broken = {**plan.cases[0][2], "dt": 10.0}  # dt >= duration: the case raises
    plan = type(plan)((plan.cases[0][:2] + (broken,), plan.cases[1]), plan.parents, plan.parent_ids, plan.write)
    parent, child = run_chain(plan)
    assert parent["status"] == "error" and child["status"] == "ok"
    assert child["warm_start_from"] == "" and "started from rest" in child["message"]
    assert chain[0].case_id in child["message"]
    result = simulate(_design(), Gait(), duration=0.5, dt=2e-3)
    result.status = "diverged"
    assert start_state(result) is None


# ------------------------------------------------------------------ the table
def test_warm_started_rows_name_their_parent_and_differ_from_cold(reference, tmp_path):
    path, table = reference
    parents = warm_start_parents(load_spec(path))
    ids = dict(zip(table["case_index"], table["case_id"]))
    expected = [ids[parents[i]] if i in parents else "" for i in table["case_index"]]
    assert (
        list(table["warm_start_from"])
        == expected
        == ["", *[ids[i] for i in (0, 1, 2)], "", *[ids[i] for i in (4, 5, 6)]]
    )
    assert (table["status"] == "ok").all()
    cold_path = tmp_path / "cold.toml"
    cold_path.write_text(WARM.replace('warm_start = "nearest"', ""), encoding="utf-8")
    run_sweep(cold_path, tmp_path / "cold", backend="serial")
    cold = load(tmp_path / "cold")
    assert "warm_start_from" not in cold.columns
    assert list(cold["case_id"]) == list(table["case_id"])  # the same cases, other starts
    first = table["warm_start_from"] == ""
    pd.testing.assert_frame_equal(
        comparable(table[first]).drop(columns="warm_start_from").reset_index(drop=True),
        comparable(cold[first]).reset_index(drop=True),
    )
    assert not np.allclose(table.loc[~first, "speed_m_s"], cold.loc[~first, "speed_m_s"], rtol=1e-6)


@pytest.mark.slow
def test_loky_any_chunk_size_and_dask_give_the_serial_table(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    path, ref = reference
    runs = {
        "loky2": dict(jobs=2),
        "loky2_chunk1": dict(jobs=2, chunk_size=1),
        "loky1_chunk3": dict(jobs=1, chunk_size=3),
        "dask_local": dict(backend="dask", jobs=2, chunk_size=5),
    }
    for name, kw in runs.items():
        summary = run_sweep(path, tmp_path / name, **kw)
        assert summary.largest_chunk in (4, 8), name  # whole chains only
        pd.testing.assert_frame_equal(comparable(load(tmp_path / name)), comparable(ref), check_exact=True)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        run_sweep(path, tmp_path / "dask", backend="dask", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "dask")), comparable(ref), check_exact=True)


@pytest.mark.slow
def test_a_dead_worker_reruns_the_whole_chain_and_resume_is_exact(reference, tmp_path, dying_worker):
    path, ref = reference
    summary = run_sweep(path, tmp_path / "out", jobs=2, chunk_size=1, evaluator=dying_worker(6))
    got = load(tmp_path / "out")
    # the chain of case 6 (cases 4-7) died three times, as one unit; the other is intact
    assert summary.tasks_lost >= 3
    assert list(got["status"]) == ["ok"] * 4 + ["worker_died"] * 4
    assert got["error"].iloc[4].startswith("the worker process died running this case's chain alone")
    pd.testing.assert_frame_equal(comparable(got).iloc[:4], comparable(ref).iloc[:4], check_exact=True)
    run_sweep(path, tmp_path / "out", jobs=2, retry_failed=True)
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "out")), comparable(ref), check_exact=True)


def test_rows_lost_mid_chain_are_rebuilt_bit_for_bit_and_written_once(reference, tmp_path):
    path, ref = reference
    out = tmp_path / "out"
    run_sweep(path, out, backend="serial")
    # Keep every row but cases 2, 3 and 5 (their ancestors 0, 1 and 4 are stored).
    table = pq.read_table(out / "results.parquet")
    keep = [i for i, idx in enumerate(table.column("case_index").to_pylist()) if idx not in (2, 3, 5)]
    pq.write_table(table.take(keep), out / "results.parquet")
    summary = run_sweep(path, out, backend="serial")
    assert summary.n_run == 3 and summary.n_done_before == 5
    got = load(out)
    assert got["case_id"].is_unique and len(got) == 8
    pd.testing.assert_frame_equal(comparable(got), comparable(ref), check_exact=True)


@pytest.mark.slow
def test_warm_start_with_stop_when_steady_is_deterministic_and_resumes_exactly(tmp_path):
    """Both options of issue 14 at once: the table is the same serially and on loky,
    and rows lost mid-chain are rebuilt bit for bit."""
    path = tmp_path / "both.toml"
    path.write_text(WARM.replace("min_time_s = 1.0", "min_time_s = 1.0\nstop_when_steady = true"), encoding="utf-8")
    run_sweep(path, tmp_path / "serial", backend="serial")
    ref = load(tmp_path / "serial")
    assert {"simulated_s", "warm_start_from"} <= set(ref.columns) and (ref["status"] == "ok").all()
    run_sweep(path, tmp_path / "loky", jobs=2, chunk_size=1)
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "loky")), comparable(ref), check_exact=True)
    out = tmp_path / "serial"
    table = pq.read_table(out / "results.parquet")
    keep = [i for i, idx in enumerate(table.column("case_index").to_pylist()) if idx not in (3, 6)]
    pq.write_table(table.take(keep), out / "results.parquet")
    assert run_sweep(path, out, backend="serial").n_run == 2
    got = load(out)
    assert got["case_id"].is_unique
    pd.testing.assert_frame_equal(comparable(got), comparable(ref), check_exact=True)
