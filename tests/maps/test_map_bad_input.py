"""A bad nav2 map (YAML or PGM) is one error naming the file, the key and the rule."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from amrdock.errors import ConfigError
from amrdock.maps import OccupancyGrid, load_map, save_map
from amrdock.maps.io import MAX_MAP_CELLS, check_map_size


@pytest.fixture
def saved(tmp_path: Path) -> Path:
    return save_map(OccupancyGrid(np.zeros((4, 5), dtype=np.int8), 0.1, (0.0, 0.0)), tmp_path / "m.yaml")


def _edit(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


def _error(path: Path) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_map(path)
    return info.value


def test_the_pgm_given_as_the_map(saved: Path) -> None:
    pgm = saved.with_suffix(".pgm")
    err = _error(pgm)
    assert str(err) == f"{pgm}: is a PGM image, not a map YAML: pass the .yaml file that names it"


@pytest.mark.parametrize(
    ("old", "new", "key", "rule"),
    [
        ("negate: 0", "negate: 0\nnegat: 1", "negat", "unknown key (known: image, mode, resolution, origin,"),
        (
            "free_thresh: 0.196",
            "free_thresh: 0.7",
            "free_thresh",
            "must be <= occupied_thresh (got 0.7 > 0.65)",
        ),
        ("occupied_thresh: 0.65", "occupied_thresh: 1.5", "occupied_thresh", "must be in [0, 1] (got 1.5)"),
        ("free_thresh: 0.196", "free_thresh: high", "free_thresh", "must be a finite number (got 'high')"),
        ("negate: 0", "negate: 2", "negate", "must be 0 or 1 (got 2)"),
        ("mode: trinary", "mode: raw", "mode", "must be 'trinary' or 'scale' (got 'raw')"),
        ("negate: 0", "negate: 0\nnegate: 1", "negate", "duplicate key (lines 8 and 9)"),
        ("image: m.pgm", "image: [m.pgm]", "image", "must be a file name (got ['m.pgm'])"),
        ("resolution: 0.1", "resolution: .nan", "resolution", "must be a positive number (got nan)"),
    ],
)
def test_bad_map_yaml(saved: Path, old: str, new: str, key: str, rule: str) -> None:
    err = _error(_edit(saved, old, new))
    assert (err.file, err.key) == (str(saved), key)
    assert err.rule.startswith(rule)


@pytest.mark.parametrize(
    ("data", "rule"),
    [
        (b"P2\n5 4\n255\n", "not a binary PGM (P5) image"),
        (b"P5\n5", "PGM header is malformed"),
        (b"P5\n-5 4 255\n", "PGM header is malformed"),
        (b"P5\n0 4\n255\n", "PGM size must be at least 1 x 1 (got 0 x 4)"),
        (b"P5\n5 4\n65535\n" + bytes(40), "PGM maxval must be 1..255 (got 65535)"),
        (b"P5\n5 4\n255\n" + bytes(7), "PGM data is truncated (7 of 20 bytes)"),
    ],
)
def test_bad_pgm(saved: Path, data: bytes, rule: str) -> None:
    pgm = saved.with_suffix(".pgm")
    pgm.write_bytes(data)
    err = _error(saved)
    assert err.file == str(pgm) and err.rule.startswith(rule)


def test_binary_map_yaml(tmp_path: Path) -> None:
    p = tmp_path / "m.yaml"
    p.write_bytes(gzip.compress(b"image: m.pgm"))
    assert _error(p).rule == "is a binary file (it has NUL bytes), not YAML text"


def test_save_refuses_to_write_the_yaml_over_the_pgm(tmp_path: Path) -> None:
    grid = OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 0.1, (0.0, 0.0))
    with pytest.raises(ConfigError, match=r"w\.pgm: map YAML: file name must end in \.yaml or \.yml"):
        save_map(grid, tmp_path / "w.pgm")
    assert not (tmp_path / "w.pgm").exists()


def test_map_size_is_bounded() -> None:
    assert check_map_size((10.0, 8.0), 0.05, file="f", key="k") == (200, 240)
    with pytest.raises(ConfigError) as info:
        check_map_size((10.0, 8.0), 0.0001, file="<command line>", key="--resolution")
    assert str(info.value) == (
        "<command line>: --resolution: 0.0001 m gives 120000 x 100000 = 12,000,000,000 cells for 12 x 10 m;"
        f" at most {MAX_MAP_CELLS:,} (use a resolution of at least 0.0016 m)"
    )
    with pytest.raises(ConfigError, match="--resolution: must be a positive number of metres"):
        check_map_size((10.0, 8.0), float("nan"), file="<command line>", key="--resolution")
