"""Architecture rules: heavy third-party imports stay in their one layer, and layers
import only inward."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "amrdock"

ALLOWED = {
    "cv2": ("perception",),
    "mujoco": ("sim",),
    "matplotlib": ("eval",),
    "rclpy": (),
    "rosbags": ("runtime",),
    "pupil_apriltags": ("perception",),
    "foxglove": ("live",),
}
CORE = (
    "geometry",
    "scan",
    "perception",
    "localization",
    "navigation",
    "control",
    "docking",
    "maps",
    "messages",
)
# layer -> amrdock modules it must not import (a module and everything below it)
_OUTER = ("amrdock.sim", "amrdock.eval", "amrdock.cli", "amrdock.runtime", "amrdock.config.scenario")
FORBIDDEN: dict[str, tuple[str, ...]] = {
    **dict.fromkeys(CORE, _OUTER),
    # the stack (nodes, TF, assembly) is hosted by runtime and by ros2/: it never sees the simulator
    "stack": _OUTER,
    "runtime": ("amrdock.sim",),
    "sim": ("amrdock.eval",),
    # the live view serves a bus (runtime) and the stack's state: never the simulator or the eval
    "live": ("amrdock.sim", "amrdock.eval", "amrdock.cli", "amrdock.config.scenario"),
}


def _imports(path: Path) -> set[str]:
    """Absolute module names imported by ``path``; ``from a import b`` also yields ``a.b``
    (``b`` may be a submodule)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def _layer(path: Path) -> str:
    """``geometry`` for ``geometry/se2.py``, ``messages`` for ``messages.py``."""
    return path.relative_to(SRC).parts[0].removesuffix(".py")


def _within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


FILES = sorted(SRC.rglob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_third_party_imports_stay_in_their_layer(path: Path) -> None:
    layer = _layer(path)
    for mod in _imports(path):
        top = mod.split(".")[0]
        if top in ALLOWED:
            assert layer in ALLOWED[top], f"{path.relative_to(SRC)} imports {top}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_layers_never_import_outer_layers(path: Path) -> None:
    forbidden = FORBIDDEN.get(_layer(path), ())
    for mod in sorted(_imports(path)):
        for prefix in forbidden:
            assert not _within(mod, prefix), f"{path.relative_to(SRC)} imports {mod}"


def test_the_rules_see_violations(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from amrdock import sim\nfrom amrdock.config.scenario import Scenario\nimport cv2.aruco\n"
    )
    mods = _imports(bad)
    assert {"amrdock.sim", "amrdock.config.scenario", "cv2.aruco"} <= mods
    assert _within("amrdock.config.scenario", "amrdock.config.scenario")
    assert not _within("amrdock.simulation", "amrdock.sim")
