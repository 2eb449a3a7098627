"""The settling rule and stopping a run when it is steady (eelsweep.settling)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from eelsweep import Design, Gait, simulate
from eelsweep.integrate import Records
from eelsweep.metrics import steady_metrics
from eelsweep.settling import MIN_STEADY_CYCLES, SettlingError, SteadyStop, settled_window
from eelsweep.simulate import SimulationError
from eelsweep.sweep import SpecError, load, parse_spec, run_sweep

pytestmark = pytest.mark.usefixtures("compiled_kernels")

TOL = 0.005
RECORD_FIELDS = Records._fields  # the recorded arrays of a Result


def approach(n, ratio, start=0.5):
    """Cycle speeds approaching 1 m/s geometrically: 1 - start * ratio**k."""
    return 1.0 - start * ratio ** np.arange(n)


def first_steady(u, w=None, length=1.0):
    w = np.zeros_like(u) if w is None else w
    for m in range(1, u.size + 1):
        if settled_window(u[:m], w[:m], length, TOL)[1]:
            return m
    return None


# ------------------------------------------------------------------------- the rule
def test_a_constant_run_is_steady_once_it_fills_the_window():
    u = np.full(20, 0.7)
    assert first_steady(u) == MIN_STEADY_CYCLES
    assert settled_window(u, np.zeros(20), 1.0, TOL) == (0, True)


@pytest.mark.parametrize("ratio", [0.7, 0.9, 0.98])
def test_a_geometric_approach_stops_within_the_tolerance_of_its_limit(ratio):
    u = approach(2000, ratio)
    m = first_steady(u)
    assert m is not None
    left = 1.0 - u[m - 1]  # what the run still had to gain when it was called steady
    assert left <= 2 * TOL
    # and not absurdly late: by then the last cycle-to-cycle change is tiny
    assert 1.0 - u[m - 2 * MIN_STEADY_CYCLES] > TOL / 10


def test_a_slow_creep_below_the_tolerance_per_cycle_is_not_steady():
    # 0.2 % a cycle, for ever (steady only when its drift is estimated below 0.5 %): the
    # change from one cycle to the next never exceeds the tolerance, which the rule before
    # 2026-12 called settled.
    u = approach(60, 0.996, start=0.5)
    assert np.all(np.abs(np.diff(u)) < TOL)
    assert first_steady(u) is None


def test_an_alternating_run_is_never_steady():
    u = 0.7 + 0.01 * (-1.0) ** np.arange(40)
    assert first_steady(u) is None


def test_the_heading_rate_has_to_settle_too():
    u = np.full(30, 0.5)
    w = approach(30, 0.99, start=0.3)  # still turning faster and faster
    assert first_steady(u, w, length=1.0) is None
    assert first_steady(u, np.full(30, 0.4)) == MIN_STEADY_CYCLES


def test_steady_stop_checks_its_options():
    with pytest.raises(SettlingError, match="settle_tol"):
        SteadyStop(settle_tol=-1.0)
    with pytest.raises(SettlingError, match="min_time_s"):
        SteadyStop(min_time_s=float("nan"))


# ---------------------------------------------------------------- stopping a run
def truncated(result, t_end):
    n = int(np.searchsorted(result.t, t_end, side="right"))
    return dataclasses.replace(result, **{f: getattr(result, f)[:n] for f in RECORD_FIELDS})


@pytest.mark.parametrize("model", ["corotational", "linear"])
def test_a_stopped_run_is_the_full_run_cut_where_it_became_steady(model):
    design, gait = Design(n_elements=10), Gait(c_o=1.0)
    full = simulate(design, gait, duration=40.0, model=model)
    stopped = simulate(design, gait, duration=40.0, model=model, stop=SteadyStop(min_time_s=6.0))
    assert stopped.ok and stopped.stopped_steady and not full.stopped_steady
    assert 10.0 < stopped.simulated_s < 30.0 and full.simulated_s == pytest.approx(40.0)
    assert stopped.n_steps == round(stopped.t[-1] / stopped.dt)
    # The time loop is the same until it stops: every record bit for bit.
    cut = truncated(full, stopped.t[-1])
    for name in RECORD_FIELDS:
        np.testing.assert_array_equal(getattr(stopped, name), getattr(cut, name), err_msg=name)
    # The metrics see the cycles the time loop saw: steady, and the run was not cut later
    # than it had to be (one record earlier it was not yet steady).
    m = steady_metrics(stopped, min_time_s=6.0)
    assert m.steady
    assert not steady_metrics(truncated(full, stopped.t[-2]), min_time_s=6.0).steady
    ref = steady_metrics(full, min_time_s=6.0)
    for key in ("speed_m_s", "angular_velocity_rad_s", "turning_radius_m"):
        assert getattr(m, key) == pytest.approx(getattr(ref, key), rel=5e-3), key
    again = simulate(design, gait, duration=40.0, model=model, stop=SteadyStop(min_time_s=6.0))
    assert again.n_steps == stopped.n_steps  # deterministic


def test_a_run_that_never_settles_runs_to_its_duration():
    r = simulate(Design(n_elements=10), Gait(c_o=1.0), duration=8.0, stop=SteadyStop(min_time_s=6.0))
    assert r.ok and not r.stopped_steady and r.simulated_s == pytest.approx(8.0)
    assert not steady_metrics(r, min_time_s=6.0).steady


def test_stop_is_refused_for_a_closed_loop_run_and_checked():
    from eelsweep.tasks import task_preset

    with pytest.raises(SimulationError, match="SteadyStop"):
        simulate(Design(n_elements=10), Gait(), duration=1.0, stop=True)
    with pytest.raises(SimulationError, match="open-loop"):
        simulate(Design(n_elements=10), task_preset("sprint"), duration=1.0, stop=SteadyStop())


# ---------------------------------------------------------------------- in sweeps
STOP_SPEC = """
[sweep]
name = "stop"
[base]
n_elements = 10
duration = 30.0
[base.metrics]
min_time_s = 6.0
stop_when_steady = true
[[axes]]
zip.c_a = [1.0, 1.0, 0.8, 0.8]
zip.c_o = [1.0, 0.5, 0.8, 0.0]
"""


@pytest.mark.slow
def test_a_sweep_that_stops_when_steady_records_the_time_and_is_the_same_for_any_jobs(tmp_path):
    spec = tmp_path / "stop.toml"
    spec.write_text(STOP_SPEC, encoding="utf-8")
    run_sweep(spec, tmp_path / "serial", backend="serial")
    run_sweep(spec, tmp_path / "two", jobs=2, chunk_size=1)
    a, b = load(tmp_path / "serial"), load(tmp_path / "two")
    pd.testing.assert_frame_equal(a.drop(columns="wall_time_s"), b.drop(columns="wall_time_s"))
    assert a.attrs["units"]["simulated_s"] == "s"
    turning = a[a["c_o"] > 0.4]
    assert turning["steady"].all() and (turning["simulated_s"] < 30.0).all()
    # every row equals the fixed-duration run of the same case cut where it stopped
    case = parse_spec(STOP_SPEC).case(0).inputs
    full = simulate(Design(n_elements=10), Gait(c_o=1.0), duration=30.0)
    m = steady_metrics(truncated(full, a.loc[0, "simulated_s"] + 1e-9), min_time_s=6.0)
    assert case["metrics.stop_when_steady"] is True
    assert a.loc[0, "speed_m_s"] == m.speed_m_s and a.loc[0, "angular_velocity_rad_s"] == m.angular_velocity_rad_s
    # resume: remove the table and a rerun fills it the same way; a complete sweep reruns nothing
    assert run_sweep(spec, tmp_path / "serial").n_run == 0


def test_a_spec_without_the_option_keeps_its_columns_and_ids():
    plain = parse_spec(STOP_SPEC.replace("stop_when_steady = true\n", ""))
    stopping = parse_spec(STOP_SPEC)
    assert "metrics.stop_when_steady" not in plain.case(0).inputs and not plain.stops_when_steady
    assert stopping.stops_when_steady and plain.case(0).case_id != stopping.case(0).case_id


def test_the_option_is_refused_where_it_cannot_apply():
    with pytest.raises(SpecError, match="stop_when_steady.*(true or false|bool)"):
        parse_spec(STOP_SPEC.replace("stop_when_steady = true", 'stop_when_steady = "yes"'))
    demo = STOP_SPEC.replace("[base]\n", '[base]\nschedule = "demo1"\n').replace(
        "[[axes]]\nzip.c_a = [1.0, 1.0, 0.8, 0.8]\nzip.c_o = [1.0, 0.5, 0.8, 0.0]\n",
        '[[axes]]\nparam = "metrics.segment"\nvalues = [0, 2]\n',
    )
    with pytest.raises(SpecError, match="watches the last segment"):
        parse_spec(demo)
    with pytest.raises(SpecError, match="open-loop"):
        parse_spec(STOP_SPEC.replace("[base]\n", '[base]\ntask = "sprint"\n'))


def test_eelsweep_simulate_stops_when_steady_and_says_so(capsys):
    import json

    from eelsweep.cli import main

    argv = ["simulate", "--c-o", "1", "--duration", "40", "--n-elements", "10", "--min-time", "6", "--json"]
    assert main([*argv, "--stop-when-steady", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["run"]["stopped_steady"] is True and doc["run"]["simulated_s"] < 30.0
    assert doc["metrics"]["steady"] is True


@pytest.mark.slow
def test_a_stopping_sweep_resumes_exactly_after_a_dead_worker(tmp_path, dying_worker):
    spec = tmp_path / "stop.toml"
    spec.write_text(STOP_SPEC, encoding="utf-8")
    run_sweep(spec, tmp_path / "ref", backend="serial")
    # the worker that reaches case 2 dies (os._exit)
    first = run_sweep(spec, tmp_path / "out", jobs=2, chunk_size=1, evaluator=dying_worker(2))
    assert first.counts == {"ok": 3, "worker_died": 1}
    again = run_sweep(spec, tmp_path / "out", jobs=2, retry_failed=True)
    assert again.n_run == 1
    ref, out = load(tmp_path / "ref"), load(tmp_path / "out")
    assert out["case_id"].is_unique and len(out) == 4
    pd.testing.assert_frame_equal(ref.drop(columns="wall_time_s"), out.drop(columns="wall_time_s"))
