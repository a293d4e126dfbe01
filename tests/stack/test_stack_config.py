"""The stack configuration: one parameter file, every section validated, errors name file and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from amrdock.errors import ConfigError
from amrdock.localization.params import tuned_amcl_params
from amrdock.stack.config import LocalizerKind, StackConfig, load_stack_config
from amrdock.stack.nodes.localizer import LocalizerInput


def test_defaults_and_builtins() -> None:
    d = load_stack_config(None)
    assert d == StackConfig()
    assert d.stack.localizer is LocalizerKind.SCAN_MATCHER and d.scan_merger.deskew
    assert load_stack_config("thesis").amcl == d.amcl  # the thesis's values are the defaults
    assert load_stack_config("amr-v1").amcl == tuned_amcl_params()


def test_one_file_sets_every_section(tmp_path: Path) -> None:
    f = tmp_path / "robot.yaml"
    f.write_text(
        """
stack: {ros__parameters: {localizer: amcl, merger_rate_hz: 20.0}}
scan_merger: {ros__parameters: {frame_id: virtual_laser, virtual_x_m: 0.2}}
localizer: {ros__parameters: {input: both, use_sim_time: true}}
amcl: {ros__parameters: {max_particles: 1000}}
cmd_vel_mux:
  ros__parameters:
    sources:
      - {name: docking, topic: /cmd_vel/docking, priority: 100, timeout_s: 0.2}
      - {name: teleop, topic: /cmd_vel/teleop, priority: 10}
""",
        encoding="utf-8",
    )
    c = load_stack_config(f)
    assert c.stack.localizer is LocalizerKind.AMCL and c.stack.merger_rate_hz == 20.0
    assert c.scan_merger.frame_id == "virtual_laser" and c.scan_merger.deskew  # the stack's default kept
    assert c.localizer.input is LocalizerInput.BOTH
    assert c.amcl.max_particles == 1000
    assert [s.name for s in c.cmd_vel_mux.sources] == ["docking", "teleop"]
    assert c.source == str(f)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("amcl_typo: {ros__parameters: {}}", "amcl_typo: unknown node"),
        ("stack: {ros__parameters: {localiser: amcl}}", "stack.ros__parameters.localiser: unknown key"),
        ("stack: {ros__parameters: {localizer: slam}}", "stack.ros__parameters.localizer: must be"),
        (
            "scan_merger: {ros__parameters: {virtual_x_m: 0.3}}",
            "scan_merger.ros__parameters.frame_id: name the virtual sensor frame",
        ),
        (
            "stack: {ros__parameters: {merger_rate_hz: 0}}",
            "stack.ros__parameters.merger_rate_hz: must be > 0",
        ),
    ],
)
def test_errors_name_the_file_the_key_and_the_rule(tmp_path: Path, text: str, message: str) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_stack_config(f)
    assert str(exc.value).startswith(f"{f}: ")
    assert message in str(exc.value)
