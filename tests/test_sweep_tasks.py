"""Tasks in sweep specs and on the command line: columns with units, resume, errors, figures."""

import json
import re

import matplotlib.pyplot as plt
import pyarrow.parquet as pq
import pytest

from eelsweep import cli, load
from eelsweep.sweep import SpecError, load_spec, run_sweep, spec_from_dict
from eelsweep.sweep.schema import build_schema
from eelsweep.sweep.store import schema_fingerprint
from eelsweep.taskmetrics import TASK_METRIC_UNITS
from eelsweep.tasks import TASK_PARAMETERS, task_preset

#: Cases of 4000 steps: reach a waypoint 2 m ahead and 0.5 m to the left (~6 s).
TINY_TASK = {"task": "sprint", "waypoints": [[2.0, 0.5]], "duration": 8.0, "dt": 2e-3, "metrics": {"min_time_s": 1.0}}


def test_open_loop_tables_keep_their_schema():
    # No task, no task column: the fingerprint the results directories of earlier
    # versions carry (87418f734a1e699c for every shipped spec) must not move, or those
    # directories are refused on resume.
    spec = load_spec("sweeps/actuator_degradation.toml")  # (the quickstart stops when steady: simulated_s)
    schema = build_schema(spec)
    assert not spec.has_task and not any(n.startswith("task") for n in schema.names)
    assert not set(TASK_PARAMETERS) & set(schema.names)
    assert schema_fingerprint(schema) == "87418f734a1e699c"


def test_a_task_spec_resolves_every_controller_setting_into_a_column():
    spec = spec_from_dict(
        {
            "base": {"task": "slalom", "heading_kp": 2.5, "dt": 2e-3},
            "axes": [{"param": "lookahead_m", "values": [0.5, 1.5]}],
        }
    )
    inputs = [c.inputs for c in spec.cases()]
    assert [i["lookahead_m"] for i in inputs] == [0.5, 1.5]
    assert all(i["heading_kp"] == 2.5 and i["heading_kd"] == 1.0 and i["task"] == "slalom" for i in inputs)
    assert all(i["duration"] == 80.0 and i["speed_kp"] is None for i in inputs)  # time limit; no speed law
    schema = build_schema(spec)
    units = {f.name: f.metadata[b"unit"].decode() for f in schema}
    assert units["heading_kp"] == "1/rad" and units["lookahead_m"] == "m"
    for name, unit in TASK_METRIC_UNITS.items():
        assert units[name] == unit
        assert schema.field(name).metadata[b"role"] == b"metric"
    # every task may be named on an axis, the 11 tapers too
    grid = spec_from_dict({"base": {"dt": 2e-3}, "axes": [{"param": "task", "values": "all"}]})
    assert sorted(c.inputs["task"] for c in grid.cases()) == ["figure_eight", "slalom", "sprint", "u_turn"]
    assert {c.inputs["task"]: c.inputs["lookahead_m"] for c in grid.cases()}["u_turn"] is None


@pytest.mark.parametrize(
    "base, message",
    [
        ({"heading_kp": 2.0}, "case 0: heading_kp is a task setting, but the case has no task: set task to one of"),
        (
            {"task": "slalon"},
            "base.task: task 'slalon' is not one of sprint, slalom, figure_eight, u_turn; did you mean 'slalom'?",
        ),
        ({"task": "u_turn", "lookahead_m": 1.0}, "case 0: task 'u_turn' steers to a fixed heading, so lookahead_m"),
        ({"task": "slalom", "schedule": "demo1"}, "case 0: a task's controller steers one gait, not a schedule"),
        ({"task": "slalom", "waypoints": [[1.0, 2.0, 3.0]]}, r"base.waypoints\[0\]: a waypoint is an \[x, y\] pair"),
        ({"task": "slalom", "sensor_point": "tail"}, "base.sensor_point: sensor_point 'tail' is not one of com, head"),
        ({"task": "slalom", "speed_kp": 1.0}, "case 0: task 'slalom' has no speed law: set speed_set_m_s to add one"),
    ],
)
def test_bad_task_fields_are_one_line_spec_errors(base, message):
    with pytest.raises(SpecError, match=message):
        spec_from_dict({"base": {"dt": 2e-3, **base}})


@pytest.mark.usefixtures("compiled_kernels")
def test_a_task_sweep_writes_task_metrics_and_resumes(tmp_path):
    doc = {"sweep": {"name": "tiny_task"}, "base": TINY_TASK, "axes": [{"param": "e_1", "values": [1.0, 0.5]}]}
    out = tmp_path / "out"
    summary = run_sweep(spec_from_dict(doc), out, jobs=1)
    assert summary.n_run == 2
    df = load(out)
    assert list(df["status"]) == ["ok", "ok"] and df["task_completed"].all()
    assert (df["task_completion_time_s"] < 8.0).all() and (df["task_collisions"] == 0).all()
    assert df["task_completion_time_s"].iloc[1] > df["task_completion_time_s"].iloc[0]  # a weaker head is slower
    assert json.loads(df["waypoints"].iloc[0]) == [[2.0, 0.5]]
    assert df.attrs["units"]["task_energy_j"] == "J" and df.attrs["units"]["task_completed"] == ""
    schema = pq.read_schema(out / "results.parquet")
    assert str(schema.field("task_completed").type) == "bool" and str(schema.field("task_collisions").type) == "int64"
    # a finished sweep resumed runs nothing and keeps its rows
    again = run_sweep(spec_from_dict(doc), out, jobs=1)
    assert again.n_run == 0 and len(load(out)) == 2


# --------------------------------------------------------------------- command line
@pytest.mark.usefixtures("compiled_kernels")
def test_simulate_task_prints_task_metrics_and_draws_the_course(tmp_path, capsys):
    png = tmp_path / "sprint.png"
    assert (
        cli.main(
            [
                "simulate",
                "--task",
                "sprint",
                "--duration",
                "20",
                "--dt",
                "2e-3",
                "--task-set",
                "heading_kp=2",
                "--plot",
                str(png),
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    tm = doc["task_metrics"]
    assert tm["task_completed"] is True and 12.0 < tm["task_completion_time_s"] < 20.0
    assert doc["task_units"]["task_completion_time_s"] == "s" and doc["run"]["task"] == "sprint"
    assert png.stat().st_size > 10_000
    # the table form puts the task metrics first
    assert cli.main(["simulate", "--task", "u_turn", "--dt", "2e-3", "--duration", "12", "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "task u_turn:" and lines[2].split()[:2] == ["task_completed", "True"]


@pytest.mark.usefixtures("compiled_kernels")
def test_simulate_task_stops_at_completion_and_reports_what_it_measured(tmp_path, capsys):
    # Before, the run swam on to the time limit: "10000 steps" and the steady metrics of
    # the straight swim after the finish, and a plot title with the drawn time.
    argv = ["simulate", "--task", "u_turn", "--dt", "2e-3", "--duration", "20", "--no-progress"]
    assert cli.main([*argv, "--plot", str(tmp_path / "u.png")]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = int(re.search(r": (\d+) steps of 0.002 s", lines[0]).group(1))
    stopped = float(re.search(r"course completed: stopped at ([\d.]+) s of the 20 s time limit", lines[0]).group(1))
    assert steps < 10_000 and stopped == pytest.approx(steps * 2e-3)
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:] if line.startswith("task_")}
    done = float(rows["task_completion_time_s"][0])
    assert rows["task_completed"] == ["True"] and done <= stopped < done + 0.02 + 1e-9
    assert rows["task_time_penalised_s"] == [rows["task_completion_time_s"][0], "s"]
    assert "speed_m_s" not in "\n".join(lines) and "no steady metrics are shown" in lines[-2]
    assert cli.main([*argv, "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert run["stopped_completed"] is True and run["n_steps"] == steps and run["simulated_s"] == pytest.approx(stopped)


def test_the_plot_title_gives_the_time_simulated():
    from eelsweep import simulate
    from eelsweep.plotting import plot_path

    r = simulate(None, task_preset("u_turn"), dt=2e-3, stop_at_completion=False)
    assert r.simulated_s == pytest.approx(30.0)  # the path is drawn 3 s past the completion only
    fig = plot_path(r)
    assert "30 s simulated (ok)" in fig.axes[0].get_title()
    plt.close(fig)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--task", "slalon"], "--task must be one of sprint, slalom, figure_eight, u_turn (got 'slalon')"),
        (
            ["--task", "slalom", "--task-set", "heading_kpp=2"],
            "--task-set takes NAME=VALUE with NAME one of heading_kp",
        ),
        (["--task", "slalom", "--task-set", "heading_kp=fast"], "--task-set heading_kp must be a number (got 'fast')"),
        (["--task-set", "heading_kp=2"], "--task-set needs --task"),
        (["--task", "slalom", "--schedule", "demo1"], "--task cannot be combined with --schedule"),
        (["--task", "u_turn", "--task-set", "lookahead_m=1"], "task 'u_turn' steers to a fixed heading"),
    ],
)
def test_bad_task_options_are_one_line_usage_errors(argv, message, capsys):
    assert cli.main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
