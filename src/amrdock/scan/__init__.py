"""Laser scan processing (pure numpy).

:class:`ScanMerger` / :func:`merge_scans` merge N planar lidar scans into one
PointCloud2 and one virtual LaserScan (closest return per bin, REP 117).
"""

from __future__ import annotations

from amrdock.scan.merge import MergedScan, MergerParams, ScanMerger, merge_scans

__all__ = ["MergedScan", "MergerParams", "ScanMerger", "merge_scans"]
