"""Swim on after a fault: the recovery map, its lookup, the re-plan switch and the three robots."""

import math

import numpy as np
import pandas as pd
import pytest

from eelsweep.design import Design
from eelsweep.gait import Gait
from eelsweep.health import Fault, SensorSuite
from eelsweep.health.process import HealthError
from eelsweep.health.recover import (
    RecoveryMap,
    _commands,
    candidates,
    compare,
    detect,
    map_scenarios,
    offset_candidates,
    swim,
)
from eelsweep.tasks import task_preset

SMALL = Design(n_elements=5)
A3_PLAN = (20.0, 20.0, 16.0, 20.0, 4.0)
A3_OFFSETS = (4.5, 6.5, 0.0, 6.5, 4.5)


def _table(gait=Gait()) -> pd.DataFrame:
    """A map as build_map writes it, of two scenarios (healthy; A3 failed, two amplitude
    candidates and two offset candidates)."""
    rows = []
    for scenario, health, stage, name, amps, offs, best in (
        (0, (1.0,) * 5, "amplitude", "base", gait.amplitudes_nm, gait.offsets_nm, True),
        (0, (1.0,) * 5, "offset", "base", gait.amplitudes_nm, gait.offsets_nm, True),
        (1, (1.0, 1.0, 0.0, 1.0, 1.0), "amplitude", "base", gait.amplitudes_nm, gait.offsets_nm, False),
        (1, (1.0, 1.0, 0.0, 1.0, 1.0), "amplitude", "neighbours", A3_PLAN, gait.offsets_nm, True),
        (1, (1.0, 1.0, 0.0, 1.0, 1.0), "offset", "base", A3_PLAN, gait.offsets_nm, False),
        (1, (1.0, 1.0, 0.0, 1.0, 1.0), "offset", "spread", A3_PLAN, A3_OFFSETS, True),
    ):
        rows.append(
            {
                "scenario": scenario,
                **{f"health_{j + 1}": v for j, v in enumerate(health)},
                "stage": stage,
                "candidate": name,
                **{f"amplitude_{j + 1}": v for j, v in enumerate(amps)},
                **{f"offset_{j + 1}": v for j, v in enumerate(offs)},
                "best": best,
            }
        )
    return pd.DataFrame(rows)


def test_the_map_gives_the_base_gait_when_healthy_and_the_scenario_entry_for_a_failed_actuator():
    m = RecoveryMap.of(_table())
    amps, offs, i = m.lookup((1.0, 0.97, 1.02, 0.99, 1.0))  # an estimate near healthy
    assert i == 0 and tuple(amps) == Gait().amplitudes_nm and tuple(offs) == Gait().offsets_nm
    amps, offs, i = m.lookup((1.0, 1.0, 0.06, 1.0, 1.0))  # A3 estimated near failed
    assert i == 1 and tuple(amps) == A3_PLAN and tuple(offs) == A3_OFFSETS and m.names[1] == "neighbours/spread"
    with pytest.raises(HealthError, match="5 values"):
        m.lookup((1.0, 0.0))


def test_every_candidate_keeps_the_produced_amplitude_within_the_rating():
    g = Gait()
    A = np.asarray(g.amplitudes_nm)
    scenarios = map_scenarios(5)
    assert scenarios[0] == (1.0,) * 5 and len(scenarios) == 11
    assert candidates(g, scenarios[0]) == {"base": tuple(A)}  # the identity entry
    for h in scenarios[1:]:
        plans = candidates(g, h)
        assert plans["base"] == tuple(A) and len(plans) >= 2
        offsets = offset_candidates(g, h)
        assert offsets["base"] == g.offsets_nm and np.all(np.asarray(offsets["spread"]) <= max(g.offsets_nm))
        assert np.dot(h, offsets["spread"]) <= sum(g.offsets_nm) + 1e-9
        for name, a in plans.items():
            a = np.asarray(a)
            assert np.all(a <= A.max() + 1e-12) and np.all(a >= A - 1e-12)
            if name not in ("base", "self"):  # the lost amplitude moved, all of it unless capped
                produced = float(np.sum(np.asarray(h) * a))
                assert produced <= A.sum() + 1e-9
                gained = a > A  # short of the budget only where every actuator it went to is at its rating
                assert gained.any() and not gained[np.asarray(h) < 1].any()
                assert produced == pytest.approx(A.sum()) or np.all(a[gained] == A.max())


def test_the_lost_amplitude_goes_to_actuators_of_zero_amplitude_too():
    g = Gait(amplitudes_nm=(20.0, 20.0, 16.0, 0.0, 0.0))
    spread = np.asarray(candidates(g, (0.0, 1.0, 1.0, 1.0, 1.0))["spread"])
    assert np.dot((0.0, 1.0, 1.0, 1.0, 1.0), spread) == pytest.approx(56.0)  # the budget: 20 lost, 20 moved
    np.testing.assert_allclose(spread, (20.0, 20.0, 20.0, 8.0, 8.0))


def test_the_replayed_command_is_the_torque_a_healthy_closed_loop_run_produced():
    task = task_preset("slalom", time_limit_s=4.0)
    r = swim(SMALL, task, Fault(3, 1.0, 3.0))  # "fails" to full health: a healthy run
    assert len(r.control) >= 3 and np.ptp(r.control.c_o) > 0.05  # the heading law steered
    command = _commands(r)
    g, dt = task.gait, r.dt
    phi = -np.arange(5) * g.phase_step_rad
    for k in range(0, len(r.t) - 1, 7):
        c = command(r.t[k])
        want = c.amplitude * np.sin(c.phase + c.omega * dt + phi) + c.offset
        np.testing.assert_allclose(r.torque[k + 1], want, rtol=0, atol=1e-8)


def test_the_re_plan_fires_at_the_fault_with_the_true_health_and_after_it_with_the_estimate():
    task = task_preset("sprint", time_limit_s=3.0)
    fault = Fault(3, 0.0, 1.0)
    plan = (1.0, A3_PLAN, Gait().offsets_nm)
    true = swim(SMALL, task, fault, plan)
    (change,) = true.gait.changes  # fault and re-plan at once
    assert change.time_s == 1.0 and change.amplitudes_nm == A3_PLAN and change.functionality[2] == 0.0
    none = swim(SMALL, task, fault)
    before = none.t < 1.0 - 1e-9
    np.testing.assert_array_equal(true.torque[before], none.torque[before])
    assert np.max(np.abs(true.torque[~before, 3] - none.torque[~before, 3])) > 1.0  # A4 doubled
    d = detect(none, SensorSuite.parse("imu:5", SMALL), fault, filter_from_s=0.5, wait_s=1.5)
    assert 1.0 < d.time_s <= 2.5  # a positive delay: found after the fault, within the wait
    assert d.health[2] < 0.1 and min(d.health[:2] + d.health[3:]) > 0.5


def test_three_robots_swim_a_tiny_sprint_end_to_end():
    task = task_preset("sprint", time_limit_s=2.5)
    rows = compare(SMALL, task, Fault(3, 0.0, 1.0), RecoveryMap.of(_table()), SensorSuite.parse("imu:5", SMALL))
    assert [r["robot"] for r in rows] == ["none", "true", "estimate"]
    none, true, est = rows
    assert none["replanned_for"] == -1 and true["replanned_for"] == 1 and true["delay_s"] == 0.0
    assert est["replanned_for"] == 1 and 0.0 < est["delay_s"] < 1.5 and est["filter_wall_s"] > 0
    assert all(r["status"] == "ok" and not r["completed"] and math.isnan(r["completion_time_s"]) for r in rows)


@pytest.mark.slow
def test_the_recovery_study_writes_its_map_runs_and_blocks(tmp_path, capsys):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sweeps" / "health"))
    import recover

    assert recover.main(["--reduced", "--out", str(tmp_path)]) == 0
    table = pd.read_parquet(tmp_path / "map" / "map.parquet")
    assert set(table.stage) == {"amplitude", "offset"} and table.best.sum() == 4  # 2 scenarios x 2 stages
    runs = pd.read_parquet(tmp_path / "compare.parquet")
    assert list(runs.robot) == ["none", "true", "estimate"]
    out = capsys.readouterr().out
    assert "--- health-recover-map" in out and "--- health-recover\n" in out


def test_the_estimate_raises_no_alarm_on_a_healthy_run():
    task = task_preset("sprint", time_limit_s=3.0)
    no_fault = Fault(3, 1.0, 1.0)  # "fails" to full health
    d = detect(swim(SMALL, task, no_fault), SensorSuite.parse("imu:5", SMALL), no_fault, filter_from_s=0.5, wait_s=1.5)
    assert math.isnan(d.time_s) and d.filtered_s == pytest.approx(2.0)
    assert min(d.health) > 0.5
