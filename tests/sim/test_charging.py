"""Charging contacts as MuJoCo geoms: the battery charges only while the robot's plates sit on
the dock's spring contacts within their stroke, read from MuJoCo's geom distances."""

from __future__ import annotations

import math

import mujoco
import pytest

from amrdock.config.scenario import Scenario
from amrdock.geometry.se2 import SE2
from amrdock.messages import BatteryState
from amrdock.sim.sensors import Battery
from amrdock.sim.session import SimSession, make_session
from amrdock.sim.simulator import SimOptions


@pytest.fixture
def session(room: Scenario) -> SimSession:
    return make_session(room, options=SimOptions(camera=False))


def _battery_at(session: SimSession, room: Scenario, offset: SE2, seconds: float = 1.0) -> BatteryState:
    """The robot parked at ``offset`` from the dock contact (contact frame); the last BatteryState."""
    got: list[BatteryState] = []
    session.bus.subscribe("/battery_state", got.append)  # type: ignore[arg-type]
    session.sim.set_pose(room.contact_in_map() * offset)
    session.scheduler.run_for(seconds)
    assert got
    return got[-1]


def test_the_contacts_are_geoms_of_the_dock_and_the_robot(session: SimSession, room: Scenario) -> None:
    m, w = session.sim.model, session.sim.world
    (pairs,) = w.charge_pads
    assert len(pairs) == 2
    dock_body = w.dock_bodies[0]
    for plate, plunger in pairs:
        assert m.geom_bodyid[plate] == w.robot_body and m.geom_bodyid[plunger] == dock_body
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, plunger)
        assert name is not None and name.startswith(f"dock_{room.dock().id}_charge_")


@pytest.mark.parametrize(
    ("offset", "charges"),
    [
        (SE2(0.0, 0.0, 0.0), True),
        (SE2(0.002, -0.002, math.radians(0.1)), True),  # a good docking
        (SE2(-0.008, 0.0, 0.0), True),  # within the plungers' preload
        (SE2(-0.015, 0.0, 0.0), False),  # 15 mm short: the plates do not reach the plungers
        (SE2(0.015, 0.0, 0.0), False),  # 15 mm too deep: over-travel
        (SE2(0.0, 0.02, 0.0), False),  # 20 mm aside: the plungers miss the plates
        (SE2(0.0, 0.0, math.radians(2.5)), False),  # yawed 2.5 deg
        (SE2(-0.006, 0.01, math.radians(1.0)), False),  # sloppy in every axis at once
    ],
)
def test_charging_only_with_mujoco_contact_within_tolerance(
    session: SimSession, room: Scenario, offset: SE2, charges: bool
) -> None:
    msg = _battery_at(session, room, offset)
    if charges:
        assert msg.current == pytest.approx(8.0)
        assert msg.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_CHARGING
    else:
        assert msg.current < 0.0
        assert msg.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING


def test_the_battery_reads_the_geometry_not_the_pose(session: SimSession, room: Scenario) -> None:
    """Move one plunger 3 cm back in the model: at the nominal contact pose nothing touches."""
    battery = Battery(session.sim, session.bus)
    session.sim.set_pose(room.contact_in_map())
    assert battery.on_contacts()
    (pairs,) = session.sim.world.charge_pads
    plunger = pairs[0][1]
    m = session.sim.model
    back = m.geom_pos[plunger].copy()
    m.geom_pos[plunger, 0] -= 0.03  # dock frame: toward the backboard
    mujoco.mj_forward(m, session.sim.data)
    assert battery.pad_distances()[0][0] > 0.0 and not battery.on_contacts()
    m.geom_pos[plunger] = back
    mujoco.mj_forward(m, session.sim.data)
    assert battery.on_contacts()


def test_charging_waits_for_the_handshake(session: SimSession, room: Scenario) -> None:
    assert _battery_at(session, room, SE2(), seconds=0.15).current < 0.0  # closed, not yet charging
    session.scheduler.run_for(0.4)
    assert _battery_at(session, room, SE2(), seconds=0.1).current == pytest.approx(8.0)
