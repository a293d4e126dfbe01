"""Architecture rules: heavy third-party imports stay in their one layer."""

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
)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


FILES = sorted(SRC.rglob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_third_party_imports_stay_in_their_layer(path: Path) -> None:
    layer = path.relative_to(SRC).parts[0]
    for mod in _imports(path):
        top = mod.split(".")[0]
        if top in ALLOWED:
            assert layer in ALLOWED[top], f"{path.relative_to(SRC)} imports {top}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_core_never_imports_outer_layers(path: Path) -> None:
    layer = path.relative_to(SRC).parts[0]
    if layer not in CORE:
        return
    for mod in _imports(path):
        if mod.startswith("amrdock."):
            inner = mod.split(".")[1]
            assert inner not in ("sim", "eval", "cli", "runtime"), f"{path.relative_to(SRC)} imports {mod}"
