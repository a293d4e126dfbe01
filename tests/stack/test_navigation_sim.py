"""Navigation with the stack in the loop, on the real simulator: people, blocked paths, cancel."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from amrdock.config.scenario import Box, Mannequin, ObstacleKind, Scenario
from amrdock.eval.probes import TruthTrack
from amrdock.eval.stackrun import StackRun, publish_initial_pose, start_stack_run
from amrdock.sim.mapping import world_map
from amrdock.sim.simulator import SimOptions
from amrdock.stack.action import GoalStatus
from amrdock.stack.config import load_stack_config
from amrdock.stack.nodes.navigation import NavigateToPoseGoal, NavPhase


def start(room: Scenario, scenario: Scenario | None = None) -> tuple[StackRun, TruthTrack]:
    """The room's stack at ``room_east`` on the room's own map (``scenario`` may add to the world)."""
    sc = scenario or room
    grid = world_map(
        start_stack_run(
            room, load_stack_config("amr-v1"), seed=0, options=SimOptions(camera=False)
        ).session.sim.world,
        room.world.size,
    )
    run = start_stack_run(
        sc,
        load_stack_config("amr-v1"),
        seed=0,
        options=SimOptions(camera=False, start_pose=sc.start_pose("room_east")),
        grid=grid,
    )
    truth = TruthTrack(run.session.bus)
    publish_initial_pose(
        run.session.bus, run.stack, sc.start_pose("room_east"), std_xy_m=0.05, std_yaw_rad=0.02
    )
    run.session.scheduler.run_for(1.0)
    return run, truth


class StepIn:
    """A person who steps onto the path just beyond the robot's braking distance at its
    current speed (inside its stop field, whose reach is that distance plus a margin), stands
    4 s, then leaves."""

    def __init__(self, run: StackRun, truth: TruthTrack, spot: tuple[float, float]) -> None:
        self.name = "step_in"
        self.run, self.truth, self.spot = run, truth, spot
        self.placed_ns: int | None = None
        self.left = False
        self.min_gap_m = math.inf
        self.speed_while_there: list[float] = []

    def tick(self, now_ns: int) -> None:
        sim = self.run.session.sim
        p = self.truth.latest
        if p is None:
            return
        d = math.hypot(p.x - self.spot[0], p.y - self.spot[1])
        v = float(np.hypot(*sim.true_twist()[:2]))
        braking = v * v / (2.0 * 0.5) + 0.1 * v  # amr-v1: 0.5 m/s^2, 0.1 s of lag and latency
        if self.placed_ns is None and v > 0.6 and d - 0.5 - 0.25 < braking + 0.25:  # front edge to person
            sim.set_mocap(len(sim.scenario.world.mannequins) - 1, *self.spot)
            self.placed_ns = now_ns
        elif self.placed_ns is not None and not self.left:
            self.min_gap_m = min(self.min_gap_m, d - 0.5 - 0.25)
            self.speed_while_there.append(float(np.hypot(*sim.true_twist()[:2])))
            if now_ns - self.placed_ns > 4_000_000_000:
                sim.set_mocap(len(sim.scenario.world.mannequins) - 1, 1.0, 7.0)
                self.left = True


def test_the_robot_stops_for_a_person_who_steps_in_and_resumes(room: Scenario) -> None:
    away = Mannequin(name="visitor", center=(1.0, 7.0))
    sc = replace(room, world=replace(room.world, mannequins=(*room.world.mannequins, away)))
    run, truth = start(room, sc)
    sched = run.session.scheduler
    person = StepIn(run, truth, (4.0, 4.0))
    sched.add(person, period_ns=50_000_000)
    goal = NavigateToPoseGoal(sc.staging_in_map(sc.dock().id))
    h = run.stack.navigation.send_goal(goal, sched.now_ns, keep_feedback=True)
    while not h.done and sched.now_ns < 60e9:
        sched.run_for(0.2)
    collisions = run.session.sim.collisions
    stops = run.stack.safety.stops if run.stack.safety else 0
    run.close()
    assert person.placed_ns is not None and person.left
    assert stops >= 1 and NavPhase.STOPPED in {f.phase for f in h.feedback_log}
    assert min(person.speed_while_there) < 0.02  # it stood still in front of the person
    # 0.1 m on the ideal base; the realistic base's 30 ms command latency costs the stop ~1 mm
    assert collisions == 0 and person.min_gap_m > 0.09
    assert h.status is GoalStatus.SUCCEEDED, h.result  # and went on once the way was clear


def test_a_pallet_on_the_path_is_replanned_around(room: Scenario) -> None:
    pallet = Box(name="unmapped_pallet", center=(5.0, 4.0), size=(1.2, 0.8, 1.0), kind=ObstacleKind.PALLET)
    sc = replace(room, world=replace(room.world, boxes=(*room.world.boxes, pallet)))
    run, truth = start(room, sc)
    sched = run.session.scheduler
    h = run.stack.navigation.send_goal(NavigateToPoseGoal(sc.staging_in_map(sc.dock().id)), sched.now_ns)
    while not h.done and sched.now_ns < 60e9:
        sched.run_for(0.2)
    collisions = run.session.sim.collisions
    final = truth.latest
    run.close()
    assert h.status is GoalStatus.SUCCEEDED, h.result
    # the pallet is not in the map: the plan went around it once the lidars saw it
    assert h.result is not None and (h.result.replans >= 1 or h.result.path_m > 6.0)
    assert max(abs(y - 4.0) for _, y, _ in truth.path) > 0.6
    assert collisions == 0
    goal = sc.staging_in_map(sc.dock().id)
    assert final is not None and math.hypot(final.x - goal.x, final.y - goal.y) < 0.015


def test_cancel_stops_the_robot_within_its_braking_distance(room: Scenario) -> None:
    run, truth = start(room)
    sched = run.session.scheduler
    h = run.stack.navigation.send_goal(NavigateToPoseGoal(room.staging_in_map(room.dock().id)), sched.now_ns)
    sched.run_for(4.8)  # it has turned to the path and is accelerating along it
    v = float(np.hypot(*run.session.sim.true_twist()[:2]))
    p0 = truth.latest
    h.cancel()
    sched.run_for(3.0)
    p1 = truth.latest
    still = float(np.hypot(*run.session.sim.true_twist()[:2]))
    run.close()
    assert v > 0.5  # it was cruising
    assert h.status is GoalStatus.CANCELED
    assert p0 is not None and p1 is not None
    # acc_lim_x of amr-v1; lag + one control period + one drive step + the base's command latency
    acc, delay = 0.5, 0.05 + 0.05 + 0.02 + room.noise.base.latency_s
    vc = v + acc * delay  # it may still speed up until the stop reaches the wheels
    braking = vc * vc / (2.0 * acc) + vc * delay
    assert math.hypot(p1.x - p0.x, p1.y - p0.y) <= braking + 0.02
    assert still < 0.01


def test_no_way_around_fails_with_a_code_and_a_message_and_a_new_goal_preempts(room: Scenario) -> None:
    # the room split by unmapped partitions, the only passage closed by a pallet: no way to the dock
    walls = (
        Box(name="part_n", center=(5.0, 6.45), size=(1.0, 3.2, 1.0), kind=ObstacleKind.CLUTTER),
        Box(name="part_s", center=(5.0, 1.55), size=(1.0, 3.2, 1.0), kind=ObstacleKind.CLUTTER),
        Box(name="plug", center=(5.0, 4.0), size=(1.0, 1.8, 1.0), kind=ObstacleKind.PALLET),
    )
    sc = replace(room, world=replace(room.world, boxes=(*room.world.boxes, *walls)))
    run, _truth = start(room, sc)
    sched = run.session.scheduler
    nav = run.stack.navigation
    first = nav.send_goal(NavigateToPoseGoal(sc.staging_in_map(sc.dock().id)), sched.now_ns)
    sched.run_for(0.5)
    h = nav.send_goal(NavigateToPoseGoal(sc.staging_in_map(sc.dock().id)), sched.now_ns, keep_feedback=True)
    assert first.status is GoalStatus.ABORTED and first.result is not None
    assert first.result.error_msg == "preempted"
    while not h.done and sched.now_ns < 90e9:
        sched.run_for(0.5)
    collisions = run.session.sim.collisions
    run.close()
    assert h.status is GoalStatus.ABORTED and h.result is not None
    assert int(h.result.error_code) in (208, 106)  # no valid path / no progress
    assert (
        "blocked" in h.result.error_msg or "held" in h.result.error_msg or "no progress" in h.result.error_msg
    )
    assert h.result.recoveries >= 1
    assert collisions == 0
