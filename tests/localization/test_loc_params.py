"""Localization parameters: thesis defaults, ROS 2 YAML loading, errors naming file/key/rule."""

from __future__ import annotations

from pathlib import Path

import pytest

from amrdock.errors import ConfigError
from amrdock.localization import AmclParams, EkfParams, NeoLocalizationParams, load_localization_params
from amrdock.localization.params import LaserModelType, RobotModelType, tuned_amcl_params

# thesis section 4.3.2 (amcl) and 4.3.5 (neo_localization2_node), verbatim
THESIS_AMCL = {
    "alpha1": 0.2, "alpha2": 0.2, "alpha3": 0.2, "alpha4": 0.2, "alpha5": 0.2,
    "base_frame_id": "base_footprint", "beam_skip_distance": 0.5, "beam_skip_error_threshold": 0.9,
    "beam_skip_threshold": 0.3, "do_beamskip": False, "global_frame_id": "map", "lambda_short": 0.1,
    "laser_likelihood_max_dist": 2.0, "laser_max_range": 20.0, "laser_min_range": 0.75,
    "max_beams": 60, "max_particles": 2000, "min_particles": 500, "odom_frame_id": "odom",
    "pf_err": 0.05, "pf_z": 0.99, "recovery_alpha_fast": 0.0, "recovery_alpha_slow": 0.0,
    "resample_interval": 1, "save_pose_rate": 0.5, "sigma_hit": 0.2, "tf_broadcast": True,
    "transform_tolerance": 1.0, "update_min_a": 0.2, "update_min_d": 0.25, "z_hit": 0.5,
    "z_max": 0.05, "z_rand": 0.5, "z_short": 0.05, "scan_topic": "scan", "pointcloud_topic": "cloud",
    "set_initial_pose": True,
}  # fmt: skip
THESIS_NEO = {
    "base_frame": "base_footprint", "odom_frame": "odom", "update_gain": 0.5, "confidence_gain": 0.01,
    "sample_rate": 10, "loc_update_time": 100, "map_update_rate": 0.5, "map_size": 1000,
    "map_downscale": 0, "num_smooth": 5, "min_score": 0.2, "odometry_std_xy": 0.01,
    "odometry_std_yaw": 0.01, "min_sample_std_xy": 0.025, "min_sample_std_yaw": 0.025,
    "max_sample_std_xy": 0.5, "max_sample_std_yaw": 0.5, "constrain_threshold": 0.1,
    "constrain_threshold_yaw": 0.2, "min_points": 20, "solver_gain": 0.1, "solver_damping": 1000.0,
    "solver_iterations": 20, "transform_timeout": 0.2, "broadcast_tf": True, "scan_topic": "scan",
    "initialpose": "initialpose", "map_tile": "map_tile", "map_pose": "map_pose",
    "particle_cloud": "cloud", "amcl_pose": "amcl_pose",
}  # fmt: skip


def test_defaults_are_the_thesis_values() -> None:
    amcl, neo = AmclParams(), NeoLocalizationParams()
    for k, v in THESIS_AMCL.items():
        assert getattr(amcl, k) == v, k
    assert amcl.laser_model_type is LaserModelType.LIKELIHOOD_FIELD
    assert amcl.robot_model_type is RobotModelType.OMNI
    for k, v in THESIS_NEO.items():
        assert getattr(neo, k) == v, k
    assert neo.update_period_s == pytest.approx(0.1)


def test_the_thesis_yaml_sections_load_unchanged(tmp_path: Path) -> None:
    def yaml_value(v: object) -> str:
        return (
            ("true" if v else "false")
            if isinstance(v, bool)
            else (f'"{v}"' if isinstance(v, str) else str(v))
        )

    amcl = "\n".join(f"    {k}: {yaml_value(v)}" for k, v in THESIS_AMCL.items())
    neo = "\n".join(f"    {k}: {yaml_value(v)}" for k, v in THESIS_NEO.items())
    text = (
        "amcl:\n  ros__parameters:\n    use_sim_time: True\n"
        '    laser_model_type: "likelihood_field"\n    robot_model_type: "nav2_amcl::OmniMotionModel"\n'
        f"{amcl}\nneo_localization2_node:\n  ros__parameters:\n{neo}\n"
        "controller_server:\n  ros__parameters:\n    controller_frequency: 100.0\n"
    )
    p = tmp_path / "nav2.yaml"
    p.write_text(text, encoding="utf-8")
    out = load_localization_params(p)
    assert out["amcl"] == AmclParams()
    assert out["neo_localization2_node"] == NeoLocalizationParams()
    assert out["ekf_filter_node"] == EkfParams()


@pytest.mark.parametrize(
    ("text", "key", "rule"),
    [
        ("amcl:\n  ros__parameters:\n    alpha6: 0.1\n", "amcl.ros__parameters.alpha6", "unknown key"),
        ("amcl:\n  ros__parameters:\n    alpha1: -0.1\n", "amcl.ros__parameters.alpha1", "must be >= 0.0"),
        (
            "amcl:\n  ros__parameters:\n    laser_model_type: beam\n",
            "amcl.ros__parameters.laser_model_type",
            "must be one of 'likelihood_field', 'likelihood_field_prob'",
        ),
        (
            "amcl:\n  ros__parameters:\n    min_particles: 3000\n",
            "amcl.ros__parameters.min_particles",
            "must be <= max_particles",
        ),
        ("amcl:\n  ros__parameters:\n    pf_z: 1.5\n", "amcl.ros__parameters.pf_z", "must be < 1.0"),
        (
            "neo_localization2_node:\n  ros__parameters:\n    solver_iterations: 0\n",
            "neo_localization2_node.ros__parameters.solver_iterations",
            "must be >= 1",
        ),
        (
            "ekf_filter_node:\n  ros__parameters:\n    odom0_config: [true, true, false, false, false, true,"
            " false, false, false, false, false, false, false, false, false]\n",
            "ekf_filter_node.ros__parameters.odom0_config",
            "only vx, vy, vyaw can be fused (got x, y, yaw)",
        ),
        (
            "ekf_filter_node:\n  ros__parameters:\n    two_d_mode: false\n",
            "ekf_filter_node.ros__parameters.two_d_mode",
            "only the planar filter",
        ),
        (
            "ekf_filter_node:\n  ros__parameters:\n    process_noise_covariance: [0.1, 0.2]\n",
            "ekf_filter_node.ros__parameters.process_noise_covariance",
            "must have 15 elements (got 2)",
        ),
    ],
)
def test_errors_name_file_key_and_rule(tmp_path: Path, text: str, key: str, rule: str) -> None:
    p = tmp_path / "loc.yaml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_localization_params(p)
    err = info.value
    assert err.file == str(p)
    assert err.key == key
    assert rule in err.rule
    assert str(p) in str(err) and key in str(err)


def test_tuned_amcl_changes_only_the_documented_keys() -> None:
    base, tuned = AmclParams(), tuned_amcl_params()
    changed = {k for k in AmclParams.__dataclass_fields__ if getattr(base, k) != getattr(tuned, k)}
    assert changed == {
        "alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "laser_model_type", "sigma_hit", "z_hit", "z_rand",
        "field_interpolation",
    }  # fmt: skip
    assert tuned.max_particles == base.max_particles == 2000


def test_loc_update_rate_alias_overrides_loc_update_time() -> None:
    assert NeoLocalizationParams(loc_update_rate=50).update_period_s == pytest.approx(0.05)


def test_builtin_parameter_files() -> None:
    defaults = load_localization_params(None)
    assert load_localization_params("thesis") == defaults  # the thesis's file is the default
    robot = load_localization_params("amr-v1")
    assert robot["amcl"] == tuned_amcl_params()
    assert robot["neo_localization2_node"] == defaults["neo_localization2_node"]
    assert robot["ekf_filter_node"] == defaults["ekf_filter_node"]
    with pytest.raises(ConfigError, match=r"not a built-in id \(built-ins: amr-v1, thesis\)"):
        load_localization_params("amr-v2")


def test_an_existing_file_wins_over_a_builtin_of_the_same_name(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    Path("thesis").write_text("neo_localization2_node:\n  ros__parameters:\n    update_gain: 0.9\n")
    assert load_localization_params("thesis")["neo_localization2_node"].update_gain == 0.9
    Path("thesis").write_text("neo_localization2_node:\n  ros__parameters:\n    update_gain: 2.0\n")
    with pytest.raises(ConfigError) as info:
        load_localization_params("thesis")
    err = info.value
    assert err.file == "thesis" and err.key == "neo_localization2_node.ros__parameters.update_gain"
