"""The two-robot schedule with a shared-zone reservation (issue 12)."""

from types import SimpleNamespace

import numpy as np
import pytest

from timbertwin.design.schedule import (
    ScheduleConfig,
    schedule_plan,
    step_duration,
    step_zone,
    zones_apart,
)
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose

GRASP = Pose((0.0, 0.0, 0.03))


def _step(index, stud, robot, x, y, mode="place", screws=()):
    T = Pose((x, y, 0.1))
    up = Pose((x, y, 0.3))
    return SimpleNamespace(
        index=index,
        stud=stud,
        robot=robot,
        mode=mode,
        screws=screws,
        T_stud_tcp=GRASP,
        T_world_tcp_pick=up,
        T_world_tcp_approach=up,
        T_world_tcp_path=(up, T),
        T_world_tcp_target=T,
    )


def _plan(steps, precedence=(), bases=((0.0, -1.0), (0.0, 5.0))):
    robots = tuple(
        SimpleNamespace(name=n, T_world_base=Pose((x, y, 0.0)))
        for n, (x, y) in zip(("a", "b"), bases, strict=True)
    )
    studs = tuple(SimpleNamespace(name=s.stud, length_m=0.4) for s in steps)
    return SimpleNamespace(
        cell=SimpleNamespace(robots=robots), studs=studs, steps=tuple(steps), precedence=precedence
    )


def test_far_apart_steps_of_two_robots_run_at_the_same_time():
    plan = _plan([_step(0, "A", "a", 0.0, 0.0), _step(1, "B", "b", 0.0, 4.0)])
    s = schedule_plan(plan)
    assert s.steps[0].start_s == s.steps[1].start_s == 0.0
    assert s.makespan_s == pytest.approx(max(x.duration_s for x in s.steps))
    assert s.saved_share > 0.4


def test_steps_whose_zones_meet_wait_for_each_other():
    plan = _plan([_step(0, "A", "a", 0.0, 1.0), _step(1, "B", "b", 0.3, 1.2)])
    s = schedule_plan(plan)
    assert s.steps[1].start_s == pytest.approx(s.steps[0].end_s)
    assert "zone of step 1" in s.steps[1].waited_for
    assert s.makespan_s == pytest.approx(s.sequential_s)


def test_precedence_holds_even_when_the_zones_are_apart():
    steps = [_step(0, "A", "a", 0.0, 0.0), _step(1, "B", "b", 0.0, 4.0)]
    s = schedule_plan(_plan(steps, precedence=(("A", "B"),)))
    assert s.steps[1].start_s == pytest.approx(s.steps[0].end_s)
    assert s.steps[1].waited_for == ""


def test_one_robots_steps_never_overlap():
    steps = [_step(0, "A", "a", 0.0, 0.0), _step(1, "B", "a", 1.0, 0.0)]
    s = schedule_plan(_plan(steps))
    assert s.steps[1].start_s == pytest.approx(s.steps[0].end_s)


def test_the_zone_covers_the_arm_from_its_base_and_the_held_studs_ends():
    cfg = ScheduleConfig()
    step = _step(0, "A", "a", 1.0, 0.0)
    z = step_zone(step, 0.8, Pose((0.0, 0.0, 0.0)), cfg)
    assert np.min(np.linalg.norm(z - [0.0, 0.0], axis=1)) < 1e-9  # the base
    assert np.max(z[:, 0]) == pytest.approx(1.4)  # the stud's far end, 0.4 m past the TCP
    far = step_zone(_step(0, "B", "a", 1.0, 0.0), 0.8, Pose((0.0, 3.0, 0.0)), cfg)
    assert not zones_apart(z, far, cfg)  # both reach the same TCP


def test_an_insertion_and_screws_take_their_time():
    cfg = ScheduleConfig()
    place = step_duration(_step(0, "A", "a", 0.0, 0.0), cfg)
    insert = step_duration(_step(0, "A", "a", 0.0, 0.0, mode="insert_skill"), cfg)
    screwed = step_duration(_step(0, "A", "a", 0.0, 0.0, screws=("s1", "s2")), cfg)
    assert insert - place == pytest.approx(cfg.insert_s)
    assert screwed - place == pytest.approx(2 * cfg.screw_s)


def test_an_unassigned_step_and_bad_settings_are_refused():
    with pytest.raises(ConfigurationError, match="no robot"):
        schedule_plan(_plan([_step(0, "A", None, 0.0, 0.0)]))
    with pytest.raises(ConfigurationError, match="tcp_speed_m_s"):
        ScheduleConfig(tcp_speed_m_s=0.0)


def test_the_dispatcher_runs_another_robots_ready_step_first_when_it_can_start_first():
    from timbertwin.design.schedule import Dispatcher

    # B (robot a) must wait for A; C (robot b) is free and far away: it goes next
    steps = [
        _step(0, "A", "a", 0.0, 0.0),
        _step(1, "B", "a", 0.5, 0.0),
        _step(2, "C", "b", 0.0, 4.0),
    ]
    plan = _plan(steps, precedence=(("A", "B"),))
    d = Dispatcher(plan)
    order, starts = [], []
    todo = list(steps)
    while todo:
        s = d.next_step(todo)
        todo.remove(s)
        starts.append(d.start(s))
        order.append(s.stud)
        d.finish(s, 10.0)
    assert order == ["A", "C", "B"]
    assert starts == sorted(starts)  # the steps start in the order they run
    assert starts == [0.0, 0.0, 10.0]
    assert d.in_place_by(9.9) == set() and d.in_place_by(10.0) == {"A", "C"}
    s = d.schedule()
    assert s.sequential_s == pytest.approx(30.0) and s.makespan_s == pytest.approx(20.0)


def test_a_step_not_ready_is_never_dispatched_and_a_bad_duration_is_refused():
    from timbertwin.design.schedule import Dispatcher

    steps = [_step(0, "A", "a", 0.0, 0.0), _step(1, "B", "b", 0.0, 4.0)]
    d = Dispatcher(_plan(steps, precedence=(("A", "B"),)))
    assert d.next_step([steps[1], steps[0]]) is steps[0]  # B waits for A, listed or not
    assert d.ready(steps[0]) and not d.ready(steps[1])
    d.start(steps[0])
    with pytest.raises(ConfigurationError, match="duration"):
        d.finish(steps[0], -1.0)
    with pytest.raises(ConfigurationError, match="no robot"):
        d.start(_step(2, "C", None, 0.0, 0.0))


def test_interleaving_saves_time_the_plans_own_order_does_not():
    steps = [
        _step(0, "A", "a", 0.0, 0.0),
        _step(1, "B", "a", 0.5, 0.0),
        _step(2, "C", "b", 0.0, 4.0, mode="insert_skill"),  # the longest: first is best
    ]
    plan = _plan(steps, precedence=(("A", "B"),))
    in_order = schedule_plan(plan, interleave=False)
    mixed = schedule_plan(plan)
    assert mixed.makespan_s < in_order.makespan_s
    assert mixed.sequential_s == pytest.approx(in_order.sequential_s)
