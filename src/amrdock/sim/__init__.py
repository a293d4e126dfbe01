"""MuJoCo simulation: world builder, omnidirectional plant, sensors (the only MuJoCo user)."""

from __future__ import annotations

import os

# MuJoCo picks its OpenGL platform when it is first imported: default to headless EGL.
os.environ.setdefault("MUJOCO_GL", "egl")

from amrdock.sim.simulator import SimOptions, Simulator
from amrdock.sim.world import BuiltWorld, build_world

__all__ = ["BuiltWorld", "SimOptions", "Simulator", "build_world"]
