"""The launch files: ``launch`` / ``launch_ros`` are not on PyPI, so these are checked for what can
be checked without them (they compile; their arguments and the executables they start exist;
every node name they start is a stack node; ``setup.py`` installs them). Running them needs a
ROS 2 Jazzy installation and was not done here.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

PKG = Path(__file__).resolve().parents[1] / "amrdock_ros"
LAUNCH = sorted((PKG / "launch").glob("*.launch.py"))


def test_there_are_launch_files() -> None:
    assert {p.name for p in LAUNCH} == {"amrdock_stack.launch.py", "amrdock_sim.launch.py"}


@pytest.mark.parametrize("path", LAUNCH, ids=lambda p: p.name)
def test_launch_file_compiles_and_starts_our_executables(path: Path) -> None:
    src = path.read_text()
    tree = ast.parse(src, filename=str(path))
    compile(tree, str(path), "exec")
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    setup = (PKG / "setup.py").read_text()
    scripts = set(re.findall(r'"(\w+) = amrdock_ros\.', setup))
    used = set(re.findall(r'executable="(\w+)"', src))
    assert used and used <= scripts, (used, scripts)
    assert "name=" not in re.sub(r"#.*", "", src).replace('"name"', ""), "no name= (it renames every node)"


def test_stack_launch_names_only_stack_nodes() -> None:
    import numpy as np

    from amrdock.config.scenario import load_scenario
    from amrdock.description.robot import load_robot
    from amrdock.perception.docks import dock_database_from_scenario
    from amrdock.sim.mapping import world_map
    from amrdock.sim.world import build_world
    from amrdock.stack.build import build_stack
    from amrdock.stack.config import load_stack_config

    tree = ast.parse((PKG / "launch" / "amrdock_stack.launch.py").read_text())
    nodes = next(
        ast.literal_eval(n.value)
        for n in tree.body
        if isinstance(n, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "NODES" for t in n.targets)
    )
    sc = load_scenario("warehouse-v1")
    robot = load_robot(sc.robot)
    grid = world_map(build_world(sc, robot), sc.world.size)
    stack = build_stack(
        load_stack_config("amr-v1"), robot=robot, grid=grid, rng=np.random.default_rng(0),
        docks=dock_database_from_scenario(sc),
    )  # fmt: skip
    assert tuple(nodes) == tuple(stack.nodes)


def test_setup_installs_the_launch_files() -> None:
    setup = (PKG / "setup.py").read_text()
    assert 'glob("launch/*.launch.py")' in setup
