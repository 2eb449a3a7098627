"""dt = "auto" (eelsweep/stepsize.py): the chosen step is within its accuracy, never one at
which Newton fails, recorded in the row, deterministic and resumable; a fixed dt is untouched."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from eelsweep import Design, Gait, cli, load, simulate
from eelsweep.simulate import SimulationError
from eelsweep.stepsize import (
    MAX_HALVINGS,
    STEPS_PER_CYCLE,
    candidate_steps,
    gait_period,
    metric_scales,
    probe_means,
    stiff_mode_step,
)
from eelsweep.sweep import SpecError, load_spec, run_sweep, spec_from_dict
from eelsweep.sweep.schema import build_schema
from eelsweep.sweep.store import schema_fingerprint

pytestmark = pytest.mark.usefixtures("compiled_kernels")

#: 10 elements (half the default), turning: a case of a few thousand steps.
SMALL = Design(n_elements=10)
TURNING = Gait(c_o=1.0)


def cycle_errors(design, gait, model, dt_run, cycles, duration):
    """Relative errors of the speed, turn rate and power over the last ``cycles`` gait
    cycles at ``dt_run`` against a run at T / 1280 of the same length."""
    period = gait_period(gait)
    means = []
    for dt in (dt_run, period / 1280):
        n = round(period / dt)
        r = simulate(design, gait, duration=duration, dt=dt, model=model, record_every=n // 10)
        assert r.ok
        means.append(probe_means(r, 10, cycles))
    return np.abs(means[0] - means[1]) / metric_scales(means[1], design.length_m)


@pytest.mark.parametrize("model, accuracy", [("corotational", 0.002), ("corotational", 0.02), ("linear", 0.005)])
def test_the_chosen_step_is_within_its_accuracy_of_a_fine_step_run(model, accuracy):
    period = gait_period(TURNING)
    duration = 8 * period
    r = simulate(SMALL, TURNING, duration=duration, dt="auto", accuracy=accuracy, model=model)
    choice = r.step_choice
    assert r.ok and r.dt == choice.dt and choice.accuracy == accuracy
    assert choice.dt in [k for _, k in candidate_steps(TURNING)]
    assert choice.error <= accuracy
    errors = cycle_errors(SMALL, TURNING, model, r.dt, 4, duration)
    assert np.all(errors <= accuracy), errors
    assert choice.probe_steps > 0 and r.n_steps == round(duration / r.dt)


def test_a_looser_accuracy_never_gives_a_finer_step():
    period = gait_period(TURNING)
    steps = [
        simulate(SMALL, TURNING, duration=6 * period, dt="auto", accuracy=a, model="linear").dt
        for a in (0.001, 0.01, 0.1)
    ]
    assert steps == sorted(steps) and steps[0] < steps[-1]


def test_the_stiff_mode_limit_binds_only_when_the_energy_budget_is_asked_for():
    # 10x stiffer: omega_max x 10. The speed, turn rate and actuator power allow a step far
    # beyond omega_max dt = 20 (benchmarks/measure_stiff_cap.py); the damping power and
    # the energy balance need resolve_stiff_modes.
    from eelsweep import tolerances

    stiff = Design(n_elements=10, youngs_modulus_pa=1e8)
    limit = stiff_mode_step(stiff, "corotational")
    free = simulate(stiff, TURNING, duration=3.0, dt="auto", accuracy=0.5)
    assert free.ok and free.dt > limit and not free.step_choice.stiff_modes_resolved
    capped = simulate(stiff, TURNING, duration=3.0, dt="auto", accuracy=0.5, resolve_stiff_modes=True)
    assert capped.ok and capped.dt <= limit and capped.step_choice.stiff_modes_resolved
    for r in (free, capped):
        assert gait_period(TURNING) / r.dt >= 2 * tolerances.MIN_STEPS_PER_CYCLE
    assert stiff_mode_step(stiff, "linear") == np.inf  # the linear model: never capped


def test_a_probe_step_at_which_newton_fails_is_halved_and_said():
    # The linear model turning on the 1.5/0.5 design fails Newton from ~8 ms on: the
    # probe's first step, T / 40 = 16.7 ms, fails, so the probe halves until it runs.
    design, model = Design(head_ratio=1.5, tail_ratio=0.5), "linear"
    first = gait_period(TURNING) / STEPS_PER_CYCLE[0]
    fixed = simulate(design, TURNING, duration=1.0, dt=first, model=model)
    assert fixed.status == "newton_failed" or fixed.cut_back_steps > 0
    r = simulate(design, TURNING, duration=3.0, dt="auto", model=model)
    assert r.ok and r.cut_back_steps == 0
    assert r.step_choice.halvings >= 1 and r.dt < first / 2
    assert f"Newton failed at the probe step {first:g} s; halved {r.step_choice.halvings} time(s)" in r.message


def test_a_run_that_fails_later_at_the_chosen_step_is_run_again_at_half_of_it():
    # The probe sees the calm first segment; the second, at 3200 times the torque,
    # diverges at the step chosen from it (T / 80) and runs at T / 160.
    from eelsweep.gait import Schedule, Segment

    schedule = Schedule(Gait(), (Segment(3.0), Segment(2.0, c_a=3200.0)))
    period = gait_period(schedule)
    assert simulate(SMALL, schedule, duration=5.0, dt=period / 80).status == "diverged"
    r = simulate(SMALL, schedule, duration=5.0, dt="auto")
    assert r.ok and r.dt == period / 160 and r.step_choice.halvings == 1
    assert f"dt = auto: the run failed at dt = {period / 80:g} s (diverged); ran at {period / 160:g} s" in r.message


def test_a_run_that_fails_at_every_probe_step_reports_its_failure():
    # Torques of 1e6 N m: Newton needs cut-backs even at T / 640 (1 ms).
    r = simulate(SMALL, Gait(amplitudes_nm=(1e6,) * 5), duration=1.0, dt="auto")
    period = gait_period(Gait())
    assert not r.ok and r.dt == period / 640  # a failed row, as at a fixed step, not an exception
    assert r.step_choice.halvings == MAX_HALVINGS and np.isnan(r.step_choice.error)
    assert r.message.endswith(
        f"dt = auto: Newton failed (or cut back) at every probe step from {period / 40:g} down to "
        f"{period / 640:g} s; ran at {period / 640:g} s"
    )


def test_auto_refuses_what_it_cannot_do():
    with pytest.raises(SimulationError, match=r"dt must be a number of seconds or 'auto' \(got 'fast'\)"):
        simulate(duration=1.0, dt="fast")
    with pytest.raises(SimulationError, match=r"accuracy applies to dt='auto' only"):
        simulate(duration=1.0, dt=1e-3, accuracy=0.01)
    with pytest.raises(SimulationError, match=r"resolve_stiff_modes applies to dt='auto' only"):
        simulate(duration=1.0, dt=1e-3, resolve_stiff_modes=True)
    with pytest.raises(SimulationError, match=r"accuracy must be a relative error in \(0, 0.5\]"):
        simulate(duration=1.0, dt="auto", accuracy=0.0)
    with pytest.raises(SimulationError, match="progress needs a fixed dt"):
        simulate(duration=1.0, dt="auto", progress=np.zeros(1, dtype=np.int64))


def test_a_fixed_dt_runs_as_before():
    # The fixed-step path never enters stepsize: same arrays as ever, no choice recorded.
    a = simulate(SMALL, TURNING, duration=0.5, dt=2e-3)
    b = simulate(SMALL, TURNING, duration=0.5, dt=2e-3, accuracy=None)
    assert a.step_choice is None and a.dt == 2e-3
    np.testing.assert_array_equal(a.nodes, b.nodes)


# ------------------------------------------------------------------------- sweeps
AUTO_SPEC = """
[base]
n_elements = 10
duration = 4.0
dt = "auto"
c_o = 1.0
[base.metrics]
min_time_s = 1.0
[[axes]]
param = "accuracy"
values = [0.002, 0.05]
"""


def test_an_auto_spec_records_the_chosen_step_and_is_deterministic_and_resumable(write_spec, tmp_path):
    spec_path = write_spec(AUTO_SPEC, base="")
    out = tmp_path / "a"
    first = run_sweep(spec_path, out, jobs=1)
    assert first.counts == {"ok": 2}
    table = load(out)
    assert list(table["dt"]) == ["auto", "auto"] and list(table["accuracy"]) == [0.002, 0.05]
    period = gait_period(TURNING)
    for row in table.itertuples():
        again = simulate(Design(n_elements=10), TURNING, duration=4.0, dt="auto", accuracy=row.accuracy)
        assert row.chosen_dt_s == again.dt and row.speed_m_s > 0.01
        assert round(period / row.chosen_dt_s) in STEPS_PER_CYCLE
    resumed = run_sweep(spec_path, out, jobs=1)
    assert (resumed.n_run, resumed.n_done_before) == (0, 2)
    run_sweep(spec_path, tmp_path / "b", jobs=2, chunk_size=1)
    pd.testing.assert_frame_equal(table.drop(columns="wall_time_s"), load(tmp_path / "b").drop(columns="wall_time_s"))


def test_fixed_dt_tables_keep_their_columns_hash_and_case_ids():
    # Pinned at 169542b, before dt = "auto": a results directory written then resumes.
    # (The quickstart has stopped when steady since, with its simulated_s column.)
    spec = load_spec("sweeps/actuator_degradation.toml")
    schema = build_schema(spec)
    assert "accuracy" not in schema.names and "chosen_dt_s" not in schema.names
    assert schema_fingerprint(schema) == "87418f734a1e699c"
    assert (spec.hash, spec.case(0).case_id) == ("b25f0df770f196d8", "800bbc98bdf3a3b3")


def test_spec_errors_of_auto():
    base = {"duration": 4.0, "dt": 1e-3, "accuracy": 0.01}
    with pytest.raises(SpecError, match=r"case 0: accuracy applies to dt = 'auto' only \(dt = 0.001 s\)"):
        spec_from_dict({"base": base})
    with pytest.raises(SpecError, match=r"base.dt: dt must be a number or 'auto' \(got a string 'fast'\)"):
        spec_from_dict({"base": {"dt": "fast"}})
    with pytest.raises(SpecError, match=r"axes\[0\]: dt = 'auto' is a \[base\] setting"):
        spec_from_dict({"axes": [{"param": "dt", "values": [1e-3, "auto"]}]})
    with pytest.raises(SpecError, match=r"base.accuracy: accuracy must lie in \(0, 0.5\]"):
        spec_from_dict({"base": {"dt": "auto", "accuracy": 2.0}})
    with pytest.raises(SpecError, match=r"case 0: resolve_stiff_modes applies to dt = 'auto' only"):
        spec_from_dict({"base": {"duration": 4.0, "dt": 1e-3, "resolve_stiff_modes": True}})


def test_a_spec_that_asks_for_the_energy_budget_gets_a_step_within_the_stiff_mode_limit():
    stiff = {"n_elements": 10, "youngs_modulus_pa": 1e8, "duration": 3.0, "dt": "auto", "accuracy": 0.5}
    stiff["metrics"] = {"min_time_s": 1.0}
    plain = spec_from_dict({"base": stiff})
    resolved = spec_from_dict({"base": {**stiff, "resolve_stiff_modes": True}})
    assert "resolve_stiff_modes" not in [c.name for c in plain.columns]  # its hash and case ids unchanged
    assert resolved.case(0).inputs["resolve_stiff_modes"] is True and resolved.hash != plain.hash
    from eelsweep.sweep.case import run_case

    limit = stiff_mode_step(Design(n_elements=10, youngs_modulus_pa=1e8), "corotational")
    free, capped = (run_case(0, s.case(0).case_id, s.case(0).inputs) for s in (plain, resolved))
    assert free["chosen_dt_s"] > limit >= capped["chosen_dt_s"]


def test_cli_simulate_dt_auto(capsys):
    code = cli.main(
        ["simulate", "--dt", "auto", "--accuracy", "0.01", "--n-elements", "10", "--duration", "3", "--json"]
    )
    doc = json.loads(capsys.readouterr().out)
    run = doc["run"]
    assert code == 0 and run["dt_auto_accuracy"] == 0.01 and run["dt_auto_estimated_error"] <= 0.005
    assert round(gait_period(Gait()) / run["dt_s"]) == run["dt_auto_steps_per_cycle"] in STEPS_PER_CYCLE
    assert run["dt_auto_probe_steps"] == 240 and run["dt_auto_halvings"] == 0
    assert cli.main(["simulate", "--dt", "1e-3", "--accuracy", "0.01"]) == 2
    assert "--accuracy applies to --dt auto only: add --dt auto or drop --accuracy" in capsys.readouterr().err
    assert cli.main(["simulate", "--dt", "auto", "--accuracy", "0"]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == "eelsweep simulate: error: --accuracy must be a relative error in (0, 0.5], e.g. 0.002 for 0.2 % (got 0.0)\n"
    )
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--dt", "fast"])
    assert exc.value.code == 2
    assert "argument --dt: must be a number of seconds or 'auto' (got 'fast')" in capsys.readouterr().err


def test_plan_says_its_counts_are_bounds_and_plans(write_spec, capsys):
    # duration is only the longest a run stopped when steady may last, and an auto step
    # is not known before the case runs: the plan says so instead of a plain count.
    stop = write_spec("", base=AUTO_SPEC.replace("[base.metrics]", "[base.metrics]\nstop_when_steady = true"))
    assert cli.main(["plan", str(stop), "--no-calibrate"]) == 0
    out = capsys.readouterr().out
    n = round(4.0 / (gait_period(TURNING) / 160)) * 2
    assert f"at most {n} time steps in all at the step dt = auto typically chooses" in out
    assert "estimated run time on 1 job(s): at most" in out and "runs that settle stop sooner" in out


def test_an_auto_run_records_enough_samples_a_cycle_for_its_amplitudes():
    # At T / 80 and the default record_every = 10 a cycle had 8 samples, and the lateral
    # amplitudes, taken from the samples, came out up to 7.6 % low.
    from eelsweep.stepsize import RECORDS_PER_CYCLE

    period = gait_period(TURNING)
    r = simulate(SMALL, TURNING, duration=6 * period, dt="auto", accuracy=0.05)
    per_cycle = period / (r.t[1] - r.t[0])
    n = r.step_choice.steps_per_cycle
    assert n < 10 * RECORDS_PER_CYCLE  # so the default record_every = 10 would have recorded fewer
    assert per_cycle >= min(RECORDS_PER_CYCLE, n) - 1e-6
    coarse = simulate(SMALL, TURNING, duration=6 * period, dt="auto", accuracy=0.05, record_every=1000)
    assert np.isclose(period / (coarse.t[1] - coarse.t[0]), per_cycle)  # record_every is a bound
    fine = simulate(SMALL, TURNING, duration=6 * period, dt="auto", accuracy=0.05, record_every=1)
    assert fine.t[1] - fine.t[0] == fine.dt


def test_error_model_trusts_a_pair_only_where_the_differences_fall_at_the_models_order():
    from eelsweep.stepsize import error_model

    scale = np.ones(3)
    # errors 10, 1, 0.25 % (falling 9x, then 4x: pre-asymptotic, then second order), a
    # first-order metric (2, 1, 0.5) and a negligible one
    means = [np.array([10.0, 2.0, 1e-4]), np.array([1.0, 1.0, -1e-4]), np.array([0.25, 0.5, 1e-4])]
    orders, errors, asymptotic = error_model(means, scale, 1, check=True, negligible=1e-3)
    assert asymptotic
    assert orders[0] == 2.0  # observed log2(9 / 0.75) = 3.6, used up to MAX_OBSERVED_ORDER
    assert orders[1] == pytest.approx(1.0) and errors[1] == pytest.approx(0.5)
    assert errors[0] == pytest.approx(0.75 / 3)  # second order: |d| / 3, not |d| / 1
    # a difference that changes sign (a crossing of zero) is not convergence
    crossing = [np.array([1.0, 0, 0]), np.array([0.1, 0, 0]), np.array([0.3, 0, 0])]
    assert not error_model(crossing, scale, 1, check=True, negligible=1e-3)[2]
    # without the check (the corotational pair) the model's own order
    orders, errors, asymptotic = error_model(means[:2], scale, 2, check=False, negligible=0.0)
    assert asymptotic and np.all(orders == 2.0) and errors[0] == pytest.approx(9.0 / 3)


def test_the_linear_probe_walks_past_a_pre_asymptotic_pair_to_a_coarser_honest_step(monkeypatch):
    # Warm-started linear swimmer, A = [3 1 1 3 1]: the first pair's speed difference is
    # pre-asymptotic, and a first-order estimate from it alone (the probe as it was: two
    # levels) asks for a step several times finer than the walk's, which holds the accuracy.
    from eelsweep import stepsize
    from eelsweep.handover import start_state

    gait = Gait(amplitudes_nm=(12.0, 4.0, 4.0, 12.0, 4.0))
    period = gait_period(gait)
    parent = simulate(SMALL, gait.replace(c_a=0.9), duration=20 * period, dt=period / 320, model="linear")
    q0, v0 = start_state(parent)
    kw = dict(accuracy=0.002, duration=16 * period, model="linear", q0=q0, v0=v0)
    walked = stepsize.choose_step(simulate, SMALL, gait, **kw)
    monkeypatch.setitem(stepsize.PROBE_LEVELS, "linear", (2, 2))
    pair_only = stepsize.choose_step(simulate, SMALL, gait, **kw)
    assert walked.probe_levels >= 3 and walked.steps_per_cycle * 2 <= pair_only.steps_per_cycle
    means = []
    for n in (walked.steps_per_cycle, 2560):
        r = simulate(
            SMALL, gait, duration=16 * period, dt=period / n, model="linear", record_every=n // 10, q0=q0, v0=v0
        )
        means.append(probe_means(r, 10, 4))
    error = np.abs(means[0] - means[1]) / metric_scales(means[1], SMALL.length_m)
    assert np.all(error <= 0.002), error


def test_a_probe_from_rest_of_a_run_that_stops_when_steady_measures_the_steady_state():
    # Linear swimmer from rest, A = [3 1 1 3 1]: over the probe's cycles 9-12 from rest it
    # is still starting up and the walk finds no asymptotic range (a step several times
    # finer than the steady state needs). A run that stops when steady reports the steady
    # state, so its probe first warms up; the step then holds the accuracy there.
    from eelsweep import stepsize
    from eelsweep.handover import start_state
    from eelsweep.settling import SteadyStop

    gait = Gait(amplitudes_nm=(12.0, 4.0, 4.0, 12.0, 4.0))
    period = gait_period(gait)
    steady = simulate(SMALL, gait, duration=16 * period, dt="auto", model="linear", stop=SteadyStop())
    cold = stepsize.choose_step(simulate, SMALL, gait, duration=16 * period, model="linear")
    assert steady.step_choice.steps_per_cycle * 4 <= cold.steps_per_cycle, (steady.step_choice, cold)
    parent = simulate(SMALL, gait, duration=30 * period, dt=period / 320, model="linear")
    q0, v0 = start_state(parent)
    means = []
    for n in (steady.step_choice.steps_per_cycle, 1280):
        r = simulate(
            SMALL, gait, duration=16 * period, dt=period / n, model="linear", record_every=n // 10, q0=q0, v0=v0
        )
        means.append(probe_means(r, 10, 4))
    error = np.abs(means[0] - means[1]) / metric_scales(means[1], SMALL.length_m)
    assert np.all(error <= stepsize.DEFAULT_ACCURACY), error
