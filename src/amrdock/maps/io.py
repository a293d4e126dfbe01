"""nav2 ``map_server`` files: a YAML next to a binary PGM (``P5``), trinary mode.

Reading is strict: unknown keys, wrong types, thresholds out of order, a PGM
given where the YAML is expected and malformed images are
:class:`~amrdock.errors.ConfigError` naming the file, the key and the rule.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from amrdock.config._validate import MAX_YAML_BYTES, parse_yaml
from amrdock.config.paths import prepare_output_file
from amrdock.errors import ConfigError
from amrdock.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

__all__ = ["MAP_KEYS", "MAX_MAP_CELLS", "check_map_size", "load_map", "save_map"]

PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205
MAP_KEYS = ("image", "mode", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
MAX_MAP_CELLS = 50_000_000  # 50 M cells: 50 MB as a PGM, ~0.5 GB while rasterizing
YAML_SUFFIXES = (".yaml", ".yml")


def check_map_size(
    size_m: tuple[float, float], resolution_m: float, *, file: str, key: str, margin_m: float = 1.0
) -> tuple[int, int]:
    """``(rows, cols)`` of a map of ``size_m`` (x, y in m) plus ``margin_m`` on every side at
    ``resolution_m``; :class:`ConfigError` (naming ``file`` and ``key``) above :data:`MAX_MAP_CELLS`."""
    if not (math.isfinite(resolution_m) and resolution_m > 0.0):
        raise ConfigError(file, key, f"must be a positive number of metres (got {resolution_m})")
    w, h = size_m[0] + 2.0 * margin_m, size_m[1] + 2.0 * margin_m
    cols, rows = math.ceil(w / resolution_m), math.ceil(h / resolution_m)
    if rows * cols > MAX_MAP_CELLS:
        finest = math.sqrt(w * h / MAX_MAP_CELLS)
        raise ConfigError(
            file,
            key,
            f"{resolution_m} m gives {cols} x {rows} = {rows * cols:,} cells for {w:g} x {h:g} m;"
            f" at most {MAX_MAP_CELLS:,} (use a resolution of at least {math.ceil(finest * 1e4) / 1e4:g} m)",
        )
    return rows, cols


def save_map(grid: OccupancyGrid, yaml_path: str | Path) -> Path:
    """Write ``<name>.yaml`` and ``<name>.pgm`` (row 0 of the PGM is the top, max y).

    Raises:
        ConfigError: ``yaml_path`` does not end in ``.yaml`` (the PGM would take its place),
            is a folder, or either file cannot be written; checked before writing anything.
    """
    yp = prepare_output_file(yaml_path, key="map YAML", suffixes=YAML_SUFFIXES)
    pgm = prepare_output_file(yp.with_suffix(".pgm"), key="map image")
    img = np.full(grid.data.shape, PGM_UNKNOWN, dtype=np.uint8)
    img[grid.data == FREE] = PGM_FREE
    img[grid.data == OCCUPIED] = PGM_OCCUPIED
    img = img[::-1]
    rows, cols = grid.shape
    try:
        with pgm.open("wb") as fh:
            fh.write(f"P5\n{cols} {rows}\n255\n".encode("ascii"))
            fh.write(img.tobytes())
    except OSError as exc:
        raise ConfigError(str(pgm), "map image", f"cannot write: {exc.strerror or exc}") from None
    meta = {
        "image": pgm.name,
        "mode": "trinary",
        "resolution": float(grid.resolution_m),
        "origin": [float(grid.origin_xy[0]), float(grid.origin_xy[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,  # PGM 205 (unknown) is 0.196 occupied: stays unknown on load
    }
    try:
        yp.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(yp), "map YAML", f"cannot write: {exc.strerror or exc}") from None
    return yp


def _read_pgm(path: Path) -> np.ndarray:
    """The 8-bit image of a binary PGM (``P5``) as ``(rows, cols)`` uint8."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4 and i < len(raw):
        while i < len(raw) and raw[i : i + 1].isspace():
            i += 1
        if raw[i : i + 1] == b"#":
            while i < len(raw) and raw[i : i + 1] != b"\n":
                i += 1
            continue
        j = i
        while j < len(raw) and not raw[j : j + 1].isspace():
            j += 1
        if j > i:
            tokens.append(raw[i:j])
        i = j
    if not tokens or tokens[0] != b"P5":
        raise ConfigError(str(path), "", "not a binary PGM (P5) image; only those are supported")
    if len(tokens) < 4 or i >= len(raw) or not all(t.isdigit() for t in tokens[1:]):
        raise ConfigError(str(path), "", "PGM header is malformed (expected P5 <width> <height> <maxval>)")
    cols, rows, maxval = int(tokens[1]), int(tokens[2]), int(tokens[3])
    if cols < 1 or rows < 1:
        raise ConfigError(str(path), "", f"PGM size must be at least 1 x 1 (got {cols} x {rows})")
    if not 0 < maxval <= 255:
        raise ConfigError(
            str(path), "", f"PGM maxval must be 1..255 (got {maxval}); 16-bit maps are not supported"
        )
    data = np.frombuffer(raw[i + 1 : i + 1 + rows * cols], dtype=np.uint8)
    if data.size != rows * cols:
        raise ConfigError(str(path), "", f"PGM data is truncated ({data.size} of {rows * cols} bytes)")
    return data.reshape(rows, cols)


def _number(meta: dict[str, Any], key: str, file: str, default: float | None = None) -> float:
    value = meta.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(file, key, f"must be a finite number (got {value!r})")
    return float(value)


def load_map(yaml_path: str | Path) -> OccupancyGrid:
    """Load a nav2 map YAML (trinary or scale mode, negate, thresholds) into a grid.

    Raises:
        ConfigError: naming the file, the key and the rule (missing or unknown keys, types,
            ``free_thresh > occupied_thresh``, a PGM given instead of the YAML, a bad image).
    """
    yp = Path(yaml_path)
    file = str(yp)
    if not yp.is_file():
        raise ConfigError(file, "", "is a folder, not a map YAML" if yp.is_dir() else "file not found")
    try:
        if yp.stat().st_size > MAX_YAML_BYTES:
            raise ConfigError(file, "", "too large for a map YAML")
        head = yp.read_bytes()
    except OSError as exc:
        raise ConfigError(file, "", f"cannot read: {exc.strerror or exc}") from None
    if head[:2] in (b"P5", b"P2") and head[2:3].isspace():
        raise ConfigError(file, "", "is a PGM image, not a map YAML: pass the .yaml file that names it")
    meta: Any = parse_yaml(head, file=file)
    if not isinstance(meta, dict):
        raise ConfigError(file, "", f"must be a mapping of {', '.join(MAP_KEYS)} (got {type(meta).__name__})")
    for key in meta:
        if key not in MAP_KEYS:
            raise ConfigError(file, str(key), f"unknown key (known: {', '.join(MAP_KEYS)})")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ConfigError(file, key, "required key is missing")
    res = meta["resolution"]
    if isinstance(res, bool) or not isinstance(res, int | float) or not (math.isfinite(res) and res > 0):
        raise ConfigError(file, "resolution", f"must be a positive number (got {res!r})")
    origin = meta["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise ConfigError(file, "origin", f"must be [x, y, yaw] (got {origin!r})")
    ox, oy, oyaw = (_number({"origin": v}, "origin", file) for v in origin)
    if oyaw != 0.0:
        raise ConfigError(file, "origin", "rotated map origins are not supported (yaw must be 0)")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale"):
        raise ConfigError(file, "mode", f"must be 'trinary' or 'scale' (got {mode!r})")
    negate = meta.get("negate", 0)
    if negate not in (0, 1):  # True and False compare equal to 1 and 0
        raise ConfigError(file, "negate", f"must be 0 or 1 (got {negate!r})")
    occ_t = _number(meta, "occupied_thresh", file, 0.65)
    free_t = _number(meta, "free_thresh", file, 0.196)
    for key, value in (("occupied_thresh", occ_t), ("free_thresh", free_t)):
        if not 0.0 <= value <= 1.0:
            raise ConfigError(file, key, f"must be in [0, 1] (got {value})")
    if free_t > occ_t:
        raise ConfigError(file, "free_thresh", f"must be <= occupied_thresh (got {free_t} > {occ_t})")
    image = meta["image"]
    if not isinstance(image, str) or not image or "\0" in image:
        raise ConfigError(file, "image", f"must be a file name (got {image!r})")
    try:
        img_path = (yp.parent / image).resolve()
        found = img_path.is_file()
    except OSError as exc:
        raise ConfigError(file, "image", f"cannot open {image!r}: {exc.strerror or exc}") from None
    if not found:
        raise ConfigError(file, "image", f"{img_path} not found")
    if img_path.suffix.lower() != ".pgm":
        raise ConfigError(file, "image", "only PGM images are supported")
    img = _read_pgm(img_path).astype(np.float64)
    occ_p = (img / 255.0) if negate else (255.0 - img) / 255.0
    data = np.full(img.shape, UNKNOWN, dtype=np.int8)
    data[occ_p > occ_t] = OCCUPIED
    data[occ_p < free_t] = FREE
    return OccupancyGrid(np.ascontiguousarray(data[::-1]), float(res), (ox, oy))
