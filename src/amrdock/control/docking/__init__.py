"""Docking controllers: drive ``base_footprint`` onto the dock contact (pure: values in, twists out).

* :class:`DockingController` seam + :func:`default_docking_registry` with
  ``thesis_p`` (the thesis's rotate-then-P planar controller), ``graceful``
  (Nav2 ``opennav_docking``'s smooth control law) and ``amrdock`` (per-axis
  time-optimal braking curves with a precision phase, for the omni base);
* :func:`time_optimal_dock_bound`: the benchmark's ``bound_s`` for a docking move.

Frames: ``target`` is the contact pose in ``base_footprint``; twists are in ``base_footprint``.
"""

from __future__ import annotations

from amrdock.control.docking.amrdock_dock import AmrdockDockingController, AmrdockDockingParams
from amrdock.control.docking.bound import axis_time_optimal, time_optimal_dock_bound
from amrdock.control.docking.graceful import GracefulDockingController, GracefulParams, smooth_control_law
from amrdock.control.docking.interfaces import (
    DockingController,
    DockingFactory,
    DockingFailure,
    DockingOutput,
    DockingRegistry,
    DockingSpec,
    DockingStatus,
)
from amrdock.control.docking.thesis_p import ThesisPlanarController, ThesisPlanarParams

__all__ = [
    "AmrdockDockingController",
    "AmrdockDockingParams",
    "DockingController",
    "DockingFactory",
    "DockingFailure",
    "DockingOutput",
    "DockingRegistry",
    "DockingSpec",
    "DockingStatus",
    "GracefulDockingController",
    "GracefulParams",
    "ThesisPlanarController",
    "ThesisPlanarParams",
    "axis_time_optimal",
    "default_docking_registry",
    "smooth_control_law",
    "time_optimal_dock_bound",
]


def _thesis_p(params: object) -> DockingController:
    assert isinstance(params, ThesisPlanarParams)
    return ThesisPlanarController(params)


def _graceful(params: object) -> DockingController:
    assert isinstance(params, GracefulParams)
    return GracefulDockingController(params)


def _amrdock(params: object) -> DockingController:
    assert isinstance(params, AmrdockDockingParams)
    return AmrdockDockingController(params)


def default_docking_registry() -> DockingRegistry:
    """A fresh registry with ``thesis_p``, ``graceful`` and ``amrdock`` (extend it freely)."""
    reg = DockingRegistry()
    reg.register("thesis_p", ThesisPlanarParams, _thesis_p)
    reg.register("graceful", GracefulParams, _graceful)
    reg.register("amrdock", AmrdockDockingParams, _amrdock)
    return reg
