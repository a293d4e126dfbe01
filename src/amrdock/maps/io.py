"""nav2 ``map_server`` files: a YAML next to a binary PGM (``P5``), trinary mode."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from amrdock.errors import ConfigError
from amrdock.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

__all__ = ["load_map", "save_map"]

PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205


def save_map(grid: OccupancyGrid, yaml_path: str | Path) -> Path:
    """Write ``<name>.yaml`` and ``<name>.pgm`` (row 0 of the PGM is the top, max y)."""
    yp = Path(yaml_path)
    pgm = yp.with_suffix(".pgm")
    img = np.full(grid.data.shape, PGM_UNKNOWN, dtype=np.uint8)
    img[grid.data == FREE] = PGM_FREE
    img[grid.data == OCCUPIED] = PGM_OCCUPIED
    img = img[::-1]
    rows, cols = grid.shape
    yp.parent.mkdir(parents=True, exist_ok=True)
    with pgm.open("wb") as fh:
        fh.write(f"P5\n{cols} {rows}\n255\n".encode("ascii"))
        fh.write(img.tobytes())
    meta = {
        "image": pgm.name,
        "mode": "trinary",
        "resolution": float(grid.resolution_m),
        "origin": [float(grid.origin_xy[0]), float(grid.origin_xy[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,  # PGM 205 (unknown) is 0.196 occupied: stays unknown on load
    }
    yp.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    return yp


def _read_pgm(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4:
        while i < len(raw) and raw[i : i + 1].isspace():
            i += 1
        if raw[i : i + 1] == b"#":
            while i < len(raw) and raw[i : i + 1] != b"\n":
                i += 1
            continue
        j = i
        while j < len(raw) and not raw[j : j + 1].isspace():
            j += 1
        tokens.append(raw[i:j])
        i = j
    if tokens[0] != b"P5":
        raise ConfigError(str(path), "", "only binary PGM (P5) maps are supported")
    cols, rows, maxval = int(tokens[1]), int(tokens[2]), int(tokens[3])
    if maxval > 255:
        raise ConfigError(str(path), "", "16-bit PGM maps are not supported")
    data = np.frombuffer(raw[i + 1 : i + 1 + rows * cols], dtype=np.uint8)
    if data.size != rows * cols:
        raise ConfigError(str(path), "", "PGM data is truncated")
    return data.reshape(rows, cols)


def load_map(yaml_path: str | Path) -> OccupancyGrid:
    """Load a nav2 map YAML (trinary or scale mode, negate, thresholds) into a grid."""
    yp = Path(yaml_path)
    if not yp.is_file():
        raise ConfigError(str(yp), "", "file not found")
    meta: Any = yaml.safe_load(yp.read_text(encoding="utf-8"))
    if not isinstance(meta, dict):
        raise ConfigError(str(yp), "", "must be a mapping")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ConfigError(str(yp), key, "required key is missing")
    res = meta["resolution"]
    if isinstance(res, bool) or not isinstance(res, int | float) or res <= 0:
        raise ConfigError(str(yp), "resolution", f"must be a positive number (got {res!r})")
    origin = meta["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise ConfigError(str(yp), "origin", "must be [x, y, yaw]")
    if float(origin[2]) != 0.0:
        raise ConfigError(str(yp), "origin", "rotated map origins are not supported")
    img_path = (yp.parent / str(meta["image"])).resolve()
    if not img_path.is_file():
        raise ConfigError(str(yp), "image", f"{img_path} not found")
    if img_path.suffix.lower() != ".pgm":
        raise ConfigError(str(yp), "image", "only PGM images are supported")
    img = _read_pgm(img_path).astype(np.float64)
    negate = int(meta.get("negate", 0))
    occ_p = (img / 255.0) if negate else (255.0 - img) / 255.0
    occ_t = float(meta.get("occupied_thresh", 0.65))
    free_t = float(meta.get("free_thresh", 0.196))
    data = np.full(img.shape, UNKNOWN, dtype=np.int8)
    data[occ_p > occ_t] = OCCUPIED
    data[occ_p < free_t] = FREE
    return OccupancyGrid(np.ascontiguousarray(data[::-1]), float(res), (float(origin[0]), float(origin[1])))
