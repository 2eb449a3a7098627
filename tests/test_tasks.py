"""Tasks and courses: the metrics against closed form, completion, time limits, mirrors, degradation."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from eelsweep import Design, Gait, Schedule, Segment, SimulationError, simulate
from eelsweep.control import Controller, LineOfSight
from eelsweep.course import Course, Gate, HeadingGoal, Obstacle, TaskError, Waypoint
from eelsweep.taskmetrics import TASK_METRIC_UNITS, task_metrics, task_passes
from eelsweep.tasks import TASK_PRESETS, Task, task_preset

DT = 2e-3


def straight_run(speed=0.5, y=0.2, duration=20.0, dt=0.01, power_w=10.0):
    """A stand-in Result: the CoM moves along y = ``y`` at ``speed`` from x = 0, three
    body nodes trail it 0.5 m apart, the actuators do ``power_w``."""
    t = np.arange(0.0, duration + dt / 2, dt)
    x = speed * t
    com = np.column_stack([x, np.full_like(x, y)])
    nodes = np.stack([np.column_stack([x - 0.5 * k, np.full_like(x, y), np.zeros_like(x)]) for k in (2, 1, 0)], axis=1)
    return SimpleNamespace(
        ok=True,
        t=t,
        com=com,
        heading=np.zeros_like(t),
        nodes=nodes,
        work_actuator=power_w * t,
        design=Design(),
        task=None,
    )


def test_task_metrics_of_a_straight_run_against_closed_form():
    run = straight_run()
    # a gate across the path at x = 3 (crossed at 6 s), then a waypoint 2 m on and 1 m to
    # the side with a 1.2 m acceptance circle (entered where (x - 5)^2 + 1 = 1.44)
    course = Course((Gate(3.0, -0.8, 3.0, 1.2), Waypoint(5.0, 1.2, 1.2)))
    m = task_metrics(run, course)
    x_in = 5.0 - math.sqrt(1.2**2 - 1.0)
    assert m.task_completed and m.task_targets_passed == m.task_n_targets == 2
    assert task_passes(run, course) == pytest.approx([6.0, x_in / 0.5], abs=1e-9)
    assert m.task_completion_time_s == pytest.approx(x_in / 0.5, abs=1e-9)
    assert m.task_path_length_m == pytest.approx(x_in, abs=1e-9)
    assert m.task_energy_j == pytest.approx(10.0 * x_in / 0.5, abs=1e-9)
    assert m.task_cost_of_transport == pytest.approx(m.task_energy_j / (Design().total_mass * 9.80665 * x_in))
    # cross-track: 0 along the first leg (start (0, 0.2) to the gate's middle), then the
    # distance from the leg (3, 0.2) -> (5, 1.2) of the points (x, 0.2)
    xs = np.linspace(3.0, x_in, 2001)
    d = np.abs(-(xs - 3.0) * 1.0 + 0.0) / math.hypot(2.0, 1.0)  # |cross((p - a), (b - a))| / |b - a|
    mean = np.trapezoid(d, xs) / x_in
    assert m.task_max_cross_track_m == pytest.approx(d.max(), abs=1e-9)
    assert m.task_mean_cross_track_m == pytest.approx(mean, rel=1e-4)
    assert m.task_collisions == 0 and m.task_final_distance_m == pytest.approx(1.2, abs=1e-6)
    assert set(m.as_dict()) == set(TASK_METRIC_UNITS)


def test_collisions_count_entries_and_block_a_target_inside_an_obstacle():
    run = straight_run(y=0.0)
    # two buoys on the path: the three-node body enters each once
    buoys = (Obstacle(2.0, 0.0, 0.1), Obstacle(4.0, 0.1, 0.15))
    m = task_metrics(run, Course((Gate(6.0, -1.0, 6.0, 1.0),), buoys))
    assert m.task_collisions == 2 and m.task_completed
    # a waypoint inside an obstacle can be reached only with a node inside: never passed
    m = task_metrics(run, Course((Waypoint(5.0, 0.0, 0.3),), (Obstacle(5.0, 0.0, 0.6),)))
    assert not m.task_completed and m.task_targets_passed == 0 and math.isnan(m.task_completion_time_s)
    assert m.task_path_length_m == pytest.approx(10.0)  # measured over the whole run
    # targets are taken in order: the second gate is crossed before the first one is
    late = Course((Gate(6.0, -1.0, 6.0, 1.0), Gate(3.0, -1.0, 3.0, 1.0)))
    assert task_metrics(run, late).task_targets_passed == 1
    # heading goals: this run never turns
    assert not task_metrics(run, Course((HeadingGoal(math.pi),))).task_completed


def test_a_waypoint_course_is_completed_and_an_impossible_one_ends_at_the_time_limit():
    wps = ((3.0, 0.0), (5.0, 2.0))
    ok = simulate(Design(), task_preset("sprint", waypoints=wps, time_limit_s=15.0), dt=DT)
    m = task_metrics(ok)
    assert m.task_completed and m.task_completion_time_s < 15.0 and m.task_collisions == 0
    # the same course with a buoy around its first waypoint: the robot homes in on it,
    # swims through the buoy, and is reported as not completed once the time is up
    blocked = Task(
        "blocked", Course(ok.task.course.targets, (Obstacle(3.0, 0.0, 0.8),)), ok.task.controller, time_limit_s=15.0
    )
    r = simulate(Design(), blocked, dt=DT)
    mb = task_metrics(r)
    assert r.ok and r.t[-1] == pytest.approx(15.0)
    assert not mb.task_completed and mb.task_targets_passed == 0 and mb.task_collisions >= 1


def test_mirrored_courses_give_mirrored_metrics():
    task = task_preset("slalom", time_limit_s=50.0)
    g = task.gait
    # The exact mirror of a run needs the mirrored gait too: negated amplitudes shift
    # the wave by pi, so the start's undulation is the mirror image of the original's.
    mirror_gait = g.replace(amplitudes_nm=tuple(-a for a in g.amplitudes_nm))
    a = simulate(Design(), task, dt=DT)
    b = simulate(Design(), task.mirrored().replace(gait=mirror_gait), dt=DT)
    np.testing.assert_allclose(b.com[:, 0], a.com[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.com[:, 1], -a.com[:, 1], rtol=0, atol=1e-9)
    ma, mb = task_metrics(a).as_dict(), task_metrics(b).as_dict()
    assert ma["task_completed"] and mb["task_completed"]
    for key in TASK_METRIC_UNITS:
        assert mb[key] == pytest.approx(ma[key], rel=1e-9, abs=1e-9), key
    # the course alone mirrored: the same result up to the gait's own handedness
    c = task_metrics(simulate(Design(), task.mirrored(), dt=DT))
    assert c.task_completed
    assert c.task_completion_time_s == pytest.approx(ma["task_completion_time_s"], rel=0.03)


def test_a_closed_loop_run_with_a_failed_actuator_completes_what_the_open_loop_schedule_misses():
    # Through a gate 4 m ahead, then one 3 m to the left: the schedule (7 s straight,
    # 3 s of C_O = -0.6, straight on) was fitted to the healthy robot.
    course = Course((Gate(4.0, -1.0, 4.0, 1.0), Gate(5.0, 3.0, 7.0, 3.0)))
    failed = (1.0, 1.0, 0.0, 1.0, 1.0)  # actuator 3 dead

    def schedule(e):
        return Schedule(Gait(functionality=e), (Segment(7.0), Segment(3.0, c_o=-0.6), Segment(30.0)))

    def run(task):
        return task_metrics(simulate(Design(), task, dt=DT))

    assert run(Task("open", course, None, schedule((1.0,) * 5), 40.0)).task_completed
    open_loop = run(Task("open", course, None, schedule(failed), 40.0))
    assert not open_loop.task_completed and open_loop.task_targets_passed == 1
    ctl = Controller(guidance=LineOfSight(tuple(course.points), 0.5, 1.0))
    closed = run(Task("closed", course, ctl, Gait(functionality=failed), 40.0))
    assert closed.task_completed and closed.task_collisions == 0


@pytest.mark.slow
def test_every_built_in_task_is_completed_by_the_paper_robot():
    expected = {"sprint": (12.0, 22.0), "slalom": (30.0, 60.0), "figure_eight": (40.0, 80.0), "u_turn": (4.0, 12.0)}
    assert set(expected) == set(TASK_PRESETS)
    for name, (lo, hi) in expected.items():
        r = simulate(Design(), task_preset(name), dt=DT)
        m = task_metrics(r)
        assert r.ok and m.task_completed and m.task_collisions == 0, name
        assert lo < m.task_completion_time_s < hi, (name, m.task_completion_time_s)
        assert m.task_energy_j > 0 and m.task_path_length_m > 0
    sprint = task_metrics(simulate(Design(), task_preset("sprint"), dt=DT))
    assert 10.0 <= sprint.task_path_length_m < 10.1 and sprint.task_max_cross_track_m < 0.1


def test_task_parameters_reach_the_controller_and_bad_ones_are_refused():
    t = task_preset(
        "slalom",
        heading_kp=2.5,
        lookahead_m=1.5,
        noise_seed=4,
        position_noise_m=0.01,
        speed_set_m_s=0.6,
        acceptance_radius_m=0.8,
    )
    c = t.controller
    assert c.heading.kp == 2.5 and c.guidance.lookahead_m == 1.5 and c.guidance.acceptance_radius_m == 0.8
    assert c.sensor.seed == 4 and c.sensor.position_noise_m == 0.01 and c.speed.speed_m_s == 0.6
    w = task_preset("slalom", waypoints=[[1.0, 2.0], [3.0, 4.0]])
    assert [tg.point for tg in w.course.targets] == [(1.0, 2.0), (3.0, 4.0)] and w.course.obstacles
    with pytest.raises(TaskError, match="unknown task parameter 'heading_kpp'; did you mean 'heading_kp'"):
        task_preset("slalom", heading_kpp=1.0)
    with pytest.raises(TaskError, match="task 'u_turn' steers to a fixed heading, so lookahead_m"):
        task_preset("u_turn", lookahead_m=1.0)
    with pytest.raises(TaskError, match="unknown task 'slalon'; did you mean 'slalom'"):
        task_preset("slalon")
    with pytest.raises(TaskError, match="Task.gait must be a Gait when the task has a controller"):
        Task("x", Course((Waypoint(1.0, 0.0),)), Controller(), Schedule(Gait(), (Segment(1.0),)))
    with pytest.raises(TaskError, match="Course.targets must hold at least one"):
        Course(())
    with pytest.raises(TaskError, match=r"Waypoint.radius_m must be > 0"):
        Waypoint(1.0, 2.0, 0.0)
    with pytest.raises(SimulationError, match="duration is required"):
        simulate(Design(), Gait())
    with pytest.raises(SimulationError, match="give the controller in the Task"):
        simulate(Design(), task_preset("sprint"), controller=Controller())
    with pytest.raises(TaskError, match="needs a course: the run has no task"):
        task_metrics(simulate(Design(), Gait(), duration=0.01))


def test_a_task_run_ends_at_completion_with_the_task_metrics_of_the_full_run():
    # Every kind of target (gates, waypoints, a heading goal), obstacles passed and hit,
    # closed and open loop: stopped at completion, each task metric is exactly that of
    # the run swum on to its time limit, and the run simulates less.
    wps = ((3.0, 0.0), (5.0, 2.0))
    sprint = task_preset("sprint", waypoints=wps, time_limit_s=15.0)
    brushed = sprint.replace(course=Course(sprint.course.targets, (Obstacle(1.5, 0.0, 0.2),)))
    open_loop = Task("open", Course((Gate(3.0, -1.0, 3.0, 1.0),)), None, Schedule(Gait(), (Segment(12.0),)), 12.0)
    tasks = [task_preset("slalom"), task_preset("u_turn"), task_preset("sprint", time_limit_s=25.0), brushed, open_loop]
    for task in tasks:
        full = simulate(Design(), task, dt=DT, stop_at_completion=False)
        stopped = simulate(Design(), task, dt=DT)
        a, b = task_metrics(full).as_dict(), task_metrics(stopped).as_dict()
        assert a["task_completed"], task.name
        assert b == pytest.approx(a, rel=0, abs=0, nan_ok=True), task.name
        assert stopped.stopped_completed and not full.stopped_completed and not stopped.stopped_steady
        assert a["task_completion_time_s"] <= stopped.simulated_s < a["task_completion_time_s"] + 10 * DT + 1e-9
        assert stopped.n_steps < full.n_steps and stopped.t[-1] == pytest.approx(stopped.simulated_s)
    assert task_metrics(simulate(Design(), brushed, dt=DT)).task_collisions >= 1  # and completed, above
    # a course not completed runs to its time limit as before
    blocked = sprint.replace(course=Course(sprint.course.targets, (Obstacle(3.0, 0.0, 0.8),)))
    r = simulate(Design(), blocked, dt=DT)
    assert r.n_steps == round(15.0 / DT) and not r.stopped_completed
    with pytest.raises(SimulationError, match="stop_at_completion must be True or False"):
        simulate(Design(), sprint, dt=DT, stop_at_completion="yes")
