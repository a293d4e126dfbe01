"""MuJoCo simulation: world builder, omnidirectional plant, sensors (the only MuJoCo user)."""

from __future__ import annotations

import os

# MuJoCo picks its OpenGL platform when it is first imported: default to headless EGL.
os.environ.setdefault("MUJOCO_GL", "egl")
# Mesa's software rasterizer (llvmpipe, what EGL gives on a machine without a GPU): its
# worker threads cost more than they save on one 640x480 frame (measured on 2 cores:
# rtf with the camera 5.7 -> 7.0, render 6.5 -> 5.5 ms). Ignored by GPU drivers.
os.environ.setdefault("LP_NUM_THREADS", "0")

from amrdock.sim.simulator import SimOptions, Simulator
from amrdock.sim.world import BuiltWorld, build_world

__all__ = ["BuiltWorld", "SimOptions", "Simulator", "build_world"]
