"""Teach-in: the taught dock observations file and the correction it gives the docking.

Industrial docks are commissioned by putting the robot at the true contact pose and recording
what its camera sees there. Later dockings drive to reproduce that observation instead of the
nominal contact, which cancels the errors that bias the observation in the same way every time
(the camera mount off its URDF pose, a marker glued a little off its drawing).

The *taught observation* of a dock is ``dock_contact`` as the stack's perception reports it
(through the nominal camera extrinsic) in ``base_footprint`` while ``base_footprint`` truly is at
the contact: ``[x_m, y_m, yaw_rad]``. Nominally it is ``[0, 0, 0]``. With a taught observation
``T`` the docking target becomes the pose at which the contact would appear at ``T``:
``target_in_fixed = contact_in_fixed * T^-1`` (:func:`taught_target`).

File format (``<dock database>.taught.yaml`` next to the dock database; keyed by dock id)::

    amrdock_taught_docks: 1            # format version
    docks:
      dock_1:
        contact_in_base: [0.0004, -0.0003, 0.0052]  # x_m, y_m, yaw_rad (each within +-0.1)
        spread: [0.0001, 0.0002, 0.0004]           # per-frame standard deviation, same units
        frames: 93                                 # frames averaged
        note: "benchmark_room_mount-v1, seed 0"    # free text: where and how it was taught

Every error names the file, the dotted key and the rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from amrdock.config._validate import from_mapping, read_yaml, rule
from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2, wrap_angle

__all__ = [
    "FORMAT_KEY",
    "TaughtDock",
    "TaughtDocks",
    "load_taught_docks",
    "parse_taught_docks",
    "taught_dock_from_observations",
    "taught_docks_yaml",
    "taught_target",
]

FORMAT_KEY = "amrdock_taught_docks"
FORMAT_VERSION = 1
MAX_OFFSET = 0.1  # m or rad: a taught observation further off is a mis-placed robot or the wrong dock


@dataclass(frozen=True, slots=True, kw_only=True)
class TaughtDock:
    """One dock's taught observation: ``contact_in_base`` ``[x_m, y_m, yaw_rad]`` (the contact
    in ``base_footprint`` as perceived at the true contact), its per-frame ``spread`` (standard
    deviation, same units), the number of ``frames`` averaged and a free-text ``note``."""

    contact_in_base: tuple[float, float, float] = field(metadata=rule(ge=-MAX_OFFSET, le=MAX_OFFSET))
    spread: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata=rule(ge=0.0, le=1.0))
    frames: int = field(default=1, metadata=rule(ge=1))
    note: str = ""

    @property
    def observation(self) -> SE2:
        """The taught ``dock_contact`` in ``base_footprint``."""
        return SE2(*self.contact_in_base)


@dataclass(frozen=True, slots=True, kw_only=True)
class _TaughtFile:
    amrdock_taught_docks: int = field(metadata=rule(ge=FORMAT_VERSION, le=FORMAT_VERSION))
    docks: dict[str, TaughtDock]


@dataclass(frozen=True, slots=True)
class TaughtDocks:
    """Taught observations by dock id; ``source`` names the file (for messages)."""

    docks: Mapping[str, TaughtDock]
    source: str = "<taught>"

    def check_known(self, known: Mapping[str, object]) -> None:
        """Every taught dock id is in the dock database ``known``; else :class:`ConfigError`."""
        for name in self.docks:
            if name not in known:
                raise ConfigError(
                    self.source,
                    f"docks.{name}",
                    f"not a dock of the dock database (known: {', '.join(known) or 'none'})",
                )


def parse_taught_docks(data: object, *, file: str) -> TaughtDocks:
    """Validate a parsed YAML document (see the module docstring)."""
    if isinstance(data, Mapping) and FORMAT_KEY not in data:
        raise ConfigError(
            file, FORMAT_KEY, f"required key is missing (a taught-docks file starts with {FORMAT_KEY}: 1)"
        )
    parsed = from_mapping(_TaughtFile, data, file=file)
    if not parsed.docks:
        raise ConfigError(file, "docks", "at least one taught dock is required")
    for name in parsed.docks:
        if not name:
            raise ConfigError(file, "docks", "dock ids must not be empty")
    return TaughtDocks(dict(parsed.docks), source=file)


def load_taught_docks(path: str | Path) -> TaughtDocks:
    """Load and validate a taught-docks file; errors name the file, the dotted key and the rule."""
    return parse_taught_docks(read_yaml(path), file=str(path))


def taught_docks_yaml(taught: TaughtDocks) -> str:
    """The file text of ``taught`` (what :func:`load_taught_docks` reads back)."""
    docks = {
        name: {
            "contact_in_base": [round(float(v), 9) for v in t.contact_in_base],
            "spread": [round(float(v), 9) for v in t.spread],
            "frames": int(t.frames),
            "note": t.note,
        }
        for name, t in taught.docks.items()
    }
    head = (
        "# amrdock teach-in: dock_contact in base_footprint as perceived at the true contact\n"
        "# (contact_in_base, spread: [x_m, y_m, yaw_rad]); docking drives to reproduce it.\n"
    )
    return head + yaml.safe_dump(
        {FORMAT_KEY: FORMAT_VERSION, "docks": docks}, sort_keys=False, default_flow_style=None
    )


def taught_dock_from_observations(observations: NDArray[np.float64], *, note: str = "") -> TaughtDock:
    """Average per-frame observations ``(N, 3)`` ``[x_m, y_m, yaw_rad]`` of the contact in the taught
    ``base_footprint`` into a :class:`TaughtDock` (yaw averaged on the circle; spread: the
    per-frame standard deviation). Raises ``ValueError`` without a finite observation."""
    obs = np.asarray(observations, dtype=np.float64).reshape(-1, 3)
    obs = obs[np.isfinite(obs).all(axis=1)]
    if obs.shape[0] == 0:
        raise ValueError("no observation of the dock to teach from")
    yaw = math.atan2(float(np.sin(obs[:, 2]).mean()), float(np.cos(obs[:, 2]).mean()))
    dyaw = np.array([wrap_angle(float(v) - yaw) for v in obs[:, 2]])
    mean = (float(obs[:, 0].mean()), float(obs[:, 1].mean()), yaw)
    spread = (float(obs[:, 0].std()), float(obs[:, 1].std()), float(dyaw.std()))
    return TaughtDock(contact_in_base=mean, spread=spread, frames=int(obs.shape[0]), note=note)


def taught_target(contact_in_fixed: SE2, taught: TaughtDock | None) -> SE2:
    """Where ``base_footprint`` must be (fixed frame) for the perceived ``contact_in_fixed`` to
    appear at the taught observation: ``contact_in_fixed * T^-1`` (the contact itself untaught)."""
    if taught is None:
        return contact_in_fixed
    return contact_in_fixed * taught.observation.inverse()
