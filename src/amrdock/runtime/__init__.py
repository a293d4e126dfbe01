"""Sim-time runtime: typed messages, a deterministic scheduler and bus, the recorder."""

from __future__ import annotations
