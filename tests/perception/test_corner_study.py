"""The studies that chose the refinement and the dock design run and agree with the scenario files."""

from __future__ import annotations

import numpy as np
import pytest

from amrdock.config.scenario import Scenario
from amrdock.eval.corner_study import CANDIDATE_DOCKS, run_corner_study, run_dock_design_study


def test_the_default_candidate_is_the_dock_in_the_scenario_files(room: Scenario, warehouse: Scenario) -> None:
    chosen = CANDIDATE_DOCKS["vee3_0.18 45deg (default)"]
    for sc in (room, warehouse):
        markers = sc.dock_types[sc.docks[0].type].markers
        assert len(markers) == len(chosen)
        for a, b in zip(markers, chosen, strict=True):
            assert (a.id, a.dictionary, a.size_m, a.quiet_zone_m) == (
                b.id,
                b.dictionary,
                b.size_m,
                b.quiet_zone_m,
            )
            np.testing.assert_allclose(a.xyz, b.xyz, atol=5e-4)
            np.testing.assert_allclose(a.rpy_deg, b.rpy_deg, atol=1e-9)


def test_corner_study_ranks_edge_refinement_first(room: Scenario) -> None:
    rows = run_corner_study(room, methods=("opencv_none", "opencv_edge", "apriltag3"), frames=6, seed=2)
    by = {(r["method"], r["condition"]): r for r in rows}
    assert "not supported" in by[("apriltag3", "all")]["error"]  # reported, not fatal
    none, edge = by[("opencv_none", "all")], by[("opencv_edge", "all")]
    assert none["detect_rate"] == edge["detect_rate"] == 1.0
    assert edge["corner_err_px"]["p50"] < 0.3 * none["corner_err_px"]["p50"]
    assert none["inward_bias_px"] > 0.3 and abs(edge["inward_bias_px"]) < 0.05


@pytest.mark.parametrize("name", ["single_0.15 (thesis)", "vee3_0.18 45deg (default)"])
def test_dock_design_study_rows(room: Scenario, name: str) -> None:
    rows = run_dock_design_study(room, designs={name: CANDIDATE_DOCKS[name]}, frames=4, seed=1)
    assert [r["condition"] for r in rows] == ["static", "moving"]
    assert all(r["detect_rate"] == 1.0 and r["dock_pos_err_mm"]["n"] == 4 for r in rows)
