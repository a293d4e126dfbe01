"""Costmap and planner parameters load from ROS 2 parameter mappings with precise errors."""

from __future__ import annotations

import pytest

from amrdock.config import from_mapping
from amrdock.errors import ConfigError
from amrdock.navigation import CombinationMethod, CostmapParams, PlannerParams


def test_nested_layer_sections_load():
    p = from_mapping(
        CostmapParams,
        {
            "rolling_window": True,
            "plugins": ["obstacle_layer", "inflation_layer"],
            "obstacle_layer": {"combination_method": 2, "raytrace_max_range": 5.0},
            "inflation_layer": {"inflation_radius": 1.0},
        },
        file="nav.yaml",
    )
    assert p.obstacle_layer.combination_method is CombinationMethod.MAX_WITHOUT_UNKNOWN_OVERWRITE
    assert p.inflation_layer.inflation_radius == 1.0 and p.plugins == ("obstacle_layer", "inflation_layer")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"plugins": ["inflation_layer", "static_layer"]},
            "nav.yaml: k.plugins: inflation_layer must be the last layer",
        ),
        ({"plugins": ["voxel_layer"]}, "nav.yaml: k.plugins: unknown layer 'voxel_layer'"),
        (
            {"inflation_layer": {"cost_scaling_factor": -1.0}},
            "k.inflation_layer.cost_scaling_factor: must be >= 0.0",
        ),
        ({"obstacle_layer": {"raytrace_min_range": 4.0}}, "k.obstacle_layer.raytrace_min_range: must be <"),
    ],
)
def test_costmap_param_errors(data, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        from_mapping(CostmapParams, data, file="nav.yaml", prefix="k")


def test_planner_params_range():
    with pytest.raises(ConfigError, match=r"GridBased.tolerance: must be >= 0.0 \(got -0.1\)"):
        from_mapping(PlannerParams, {"tolerance": -0.1}, file="p.yaml", prefix="GridBased")
