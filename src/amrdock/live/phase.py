"""The docking phase as a text topic, for a state-transitions panel.

The phase lives in the stack's action servers, not on a topic; :class:`PhasePublisher`
reads it at a fixed rate and publishes ``std_msgs/String`` on ``/docking/phase``.
"""

from __future__ import annotations

from amrdock.messages import String
from amrdock.runtime.bus import Bus
from amrdock.stack.build import Stack

__all__ = ["PHASE_TOPIC", "PhasePublisher", "docking_phase"]

PHASE_TOPIC = "/docking/phase"


def docking_phase(stack: Stack) -> str:
    """What the robot is doing, lower case: the DockRobot feedback state while docking
    (``nav_to_staging_pose``, ``initial_perception``, ``controlling``, ``wait_for_charge``,
    ``retry``; ``dock_accepted`` before the first feedback), ``undocking``, ``navigating``
    (a NavigateToPose goal of its own), ``docked``, or ``idle``."""
    nodes = stack.nodes
    if "docking_server" in nodes:
        docking = stack.docking
        goal = docking.dock_server.active
        if goal is not None:
            return goal.feedback.state.name.lower() if goal.feedback is not None else "dock_accepted"
        if docking.undock_server.active is not None:
            return "undocking"
    if "navigation" in nodes and stack.navigation.server.active is not None:
        return "navigating"
    if "docking_server" in nodes and stack.docking.docked_type is not None:
        return "docked"
    return "idle"


class PhasePublisher:
    """A scheduler component: publishes :func:`docking_phase` on ``/docking/phase`` (under the
    stack's namespace) every ``period_ns`` of sim time."""

    def __init__(self, bus: Bus, stack: Stack, *, period_ns: int = 100_000_000) -> None:
        self.name = "live_docking_phase"
        self.bus, self.stack = bus, stack
        self.period_ns = period_ns
        self.topic = stack.topic(PHASE_TOPIC)
        bus.advertise(self.topic, String)
        self.last: str | None = None

    def tick(self, now_ns: int) -> None:
        self.last = docking_phase(self.stack)
        self.bus.publish(self.topic, String(self.last), publisher=self.name)
