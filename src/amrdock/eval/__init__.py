"""Benchmarks, reports and pictures (the only matplotlib user)."""

from __future__ import annotations
