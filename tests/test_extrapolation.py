"""The extrapolation of a run's steady metrics to their limit (eelsweep.settling, issue 21)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from eelsweep import Design, Gait, simulate
from eelsweep.integrate import Records
from eelsweep.metrics import MetricsError, steady_metrics
from eelsweep.settling import MIN_EXTRAPOLATION_CYCLES, SettlingError, SteadyStop, settle
from eelsweep.sweep import SpecError, load, parse_spec, run_sweep

pytestmark = pytest.mark.usefixtures("compiled_kernels")

TOL = 0.005
RECORD_FIELDS = Records._fields


def first_known(u, w=None, length=1.0):
    """``(m, rule)`` at the first prefix the rule (with the extrapolation) holds on, or None."""
    w = np.zeros_like(u) if w is None else w
    for m in range(1, u.size + 1):
        rule = settle(u[:m], w[:m], length, TOL, extrapolate=True)
        if rule.steady or rule.extrapolated:
            return m, rule
    return None


# ------------------------------------------------------------------ synthetic series
@pytest.mark.parametrize("tau_cycles", [40.0, 120.0, 400.0])
def test_a_tanh_approach_is_extrapolated_to_its_limit_within_its_error_bar(tau_cycles):
    # u = U tanh(k / tau): du/dk = (U / tau)(1 - (u / U)^2), the quadratic the fit assumes
    limit = 0.3
    u = limit * np.tanh(np.arange(1, 3000) / tau_cycles)
    turn = -0.2 * u  # a heading rate that follows the speed along the approach
    m, rule = first_known(u, turn)
    assert rule.extrapolated and not rule.steady
    # within its error bar (give or take the increments' discretisation, ~1e-6 relative)
    assert abs(rule.speed - limit) <= rule.speed_error + 1e-3 * TOL * limit and rule.speed_error <= TOL * limit
    # the heading rate at that speed, as the series has it
    assert abs(rule.turn + 0.2 * rule.speed) <= rule.turn_error + 1e-12
    # it did extrapolate: the run still had far to go
    assert u[m - 1] < limit * (1 - 10 * TOL)
    assert settle(u[:m], turn[:m], 1.0, TOL).extrapolated is False  # only when asked


def test_the_extrapolation_refuses_too_few_cycles_and_an_oscillating_approach():
    u = 0.3 * np.tanh(np.arange(1, 3000) / 400.0)
    short = u[: MIN_EXTRAPOLATION_CYCLES - 1]
    assert not settle(short, np.zeros_like(short), 1.0, TOL, extrapolate=True).extrapolated
    k = np.arange(400)
    wobbly = 0.3 * (1 - 0.8 * 0.995**k) + 0.003 * np.sin(0.7 * k)  # a wobble larger than the increments
    assert first_known(wobbly) is None


def test_where_the_estimate_keeps_moving_it_waits_and_is_then_right():
    # two time scales: the fast one dominates first, so the early fits (a one-scale
    # model) aim too low; they must not be trusted until the estimate stops moving
    k = np.arange(3000)
    u = 1.0 - 0.6 * 0.9**k - 0.3 * 0.995**k
    found = first_known(u)
    assert found is not None
    m, rule = found
    value = rule.speed if rule.extrapolated else u[m - 1]
    assert abs(value - 1.0) <= TOL


# ------------------------------------------------------------------- a real run
DESIGN = Design(n_elements=10)
GAIT = Gait(amplitudes_nm=(12.0,) * 5, offsets_nm=(0.0,) * 5)  # weak and straight: a slow approach
RUN = dict(duration=200.0, dt=5e-3)


def truncated(result, t_end):
    n = int(np.searchsorted(result.t, t_end, side="right"))
    return dataclasses.replace(result, **{f: getattr(result, f)[:n] for f in RECORD_FIELDS})


def test_a_run_stops_once_its_limits_are_known_and_reports_them_flagged():
    stop = SteadyStop(min_time_s=4.0, extrapolate=True)
    stopped = simulate(DESIGN, GAIT, **RUN, stop=stop)
    settled = simulate(DESIGN, GAIT, **RUN, stop=SteadyStop(min_time_s=4.0))
    ref_run = simulate(DESIGN, GAIT, **RUN, stop=SteadyStop(min_time_s=4.0, settle_tol=TOL / 10))
    assert stopped.stopped_steady and stopped.simulated_s < 0.6 * settled.simulated_s
    m = steady_metrics(stopped, min_time_s=4.0, extrapolate=True)
    assert m.steady and m.extrapolated and "extrapolated to the limit from cycles" in m.note
    assert list(m.as_dict())[3:5] == ["steady", "extrapolated"]
    ref = steady_metrics(ref_run, min_time_s=4.0, settle_tol=TOL / 10)
    assert ref.steady
    for key in ("speed_m_s", "velocity_along_heading_m_s", "mean_power_w"):
        assert getattr(m, key) == pytest.approx(getattr(ref, key), rel=TOL), key
    # without the option the same run is a transient, and says so (no extrapolated key)
    plain = steady_metrics(stopped, min_time_s=4.0)
    assert not plain.steady and "extrapolated" not in plain.as_dict()
    assert plain.speed_m_s < 0.95 * ref.speed_m_s
    # the time loop stopped where the metrics first know the limits: the stopped run is
    # the longer one cut there, bit for bit, and one record earlier they did not know them
    cut = truncated(ref_run, stopped.t[-1])
    for name in RECORD_FIELDS:
        np.testing.assert_array_equal(getattr(stopped, name), getattr(cut, name), err_msg=name)
    before = steady_metrics(truncated(ref_run, stopped.t[-2]), min_time_s=4.0, extrapolate=True)
    assert not before.steady and before.extrapolated is False
    # deterministic: a rerun stops at the same step with the same values
    again = simulate(DESIGN, GAIT, **RUN, stop=stop)
    assert again.n_steps == stopped.n_steps
    assert steady_metrics(again, min_time_s=4.0, extrapolate=True) == m


def test_the_options_are_checked():
    with pytest.raises(SettlingError, match="extrapolate must be true or false"):
        SteadyStop(extrapolate=1)
    run = simulate(DESIGN, GAIT, duration=0.1, dt=5e-3)
    with pytest.raises(MetricsError, match="extrapolate must be true or false"):
        steady_metrics(run, extrapolate="yes")


# ---------------------------------------------------------------------- in sweeps
SPEC = """
[sweep]
name = "extrapolate"
[base]
n_elements = 10
dt = 5e-3
duration = 120.0
amplitudes_nm = [12.0, 12.0, 12.0, 12.0, 12.0]
[base.metrics]
min_time_s = 4.0
stop_when_steady = true
extrapolate = true
[[axes]]
param = "c_a"
values = [1.0, 0.8]
"""


def test_a_sweep_that_extrapolates_has_the_flag_and_resumes_to_the_same_table(tmp_path):
    spec = tmp_path / "extrapolate.toml"
    spec.write_text(SPEC, encoding="utf-8")
    run_sweep(spec, tmp_path / "out", backend="serial")
    table = load(tmp_path / "out")
    assert table["extrapolated"].dtype == bool and table.attrs["units"]["extrapolated"] == ""
    assert table["extrapolated"].all() and table["steady"].all() and (table["simulated_s"] < 60.0).all()
    assert list(table.columns).index("extrapolated") == list(table.columns).index("steady") + 1
    # a rerun of a complete sweep runs nothing; a fresh one gives the same table
    assert run_sweep(spec, tmp_path / "out").n_run == 0
    run_sweep(spec, tmp_path / "again", backend="serial")
    again = load(tmp_path / "again")
    pd.testing.assert_frame_equal(table.drop(columns="wall_time_s"), again.drop(columns="wall_time_s"))


def test_a_spec_without_the_option_keeps_its_columns_ids_and_hash():
    plain = parse_spec(SPEC.replace("extrapolate = true\n", ""))
    off = parse_spec(SPEC.replace("extrapolate = true", "extrapolate = false"))
    on = parse_spec(SPEC)
    assert "metrics.extrapolate" not in plain.case(0).inputs and not plain.extrapolates
    assert on.extrapolates and off.extrapolates and on.case(0).case_id != plain.case(0).case_id
    # the ids and hash the spec had before the option existed (computed on main at 169542b)
    assert plain.case(0).case_id == PLAIN_CASE_ID and plain.hash == PLAIN_HASH
    with pytest.raises(SpecError, match="extrapolate.*(true or false|bool)"):
        parse_spec(SPEC.replace("extrapolate = true", 'extrapolate = "yes"'))


PLAIN_CASE_ID = "7e6a84b041eb0f7f"
PLAIN_HASH = "dd556bb91d07e089"


def test_eelsweep_simulate_extrapolates_and_says_so(capsys):
    from eelsweep.cli import main

    argv = ["simulate", "--n-elements", "10", "--dt", "5e-3", "--duration", "200", "--min-time", "4", "--json"]
    argv += ["--c-a", "0.4", "--no-progress"]
    assert main([*argv, "--stop-when-steady", "--extrapolate"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["metrics"]["extrapolated"] is True and doc["metrics"]["steady"] is True
    assert doc["run"]["stopped_steady"] is True and doc["run"]["simulated_s"] < 60.0
