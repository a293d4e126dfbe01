"""Property: any bytes given to a loader give a valid object or a clean AmrdockError, never
another exception (a traceback)."""

from __future__ import annotations

import contextlib
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from amrdock.config import read_yaml
from amrdock.config.scenario import load_scenario
from amrdock.errors import AmrdockError
from amrdock.localization.carmen import read_carmen
from amrdock.localization.params import load_localization_params
from amrdock.maps import OccupancyGrid, load_map, save_map
from amrdock.stack.config import load_stack_config

ROOM = Path(__file__).resolve().parents[2] / "src/amrdock/data/scenarios/benchmark_room-v1.yaml"
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# bytes: random, plus YAML- and CARMEN-looking fragments so that parsing gets past the first byte
FRAGMENTS = [b"a: 1\n", b"- x\n", b"{", b"}", b"[", b"]", b": ", b"\n", b"  ", b"&a ", b"*a", b"<<: ",
             b"!!binary ", b"ros__parameters:", b"amcl:", b"FLASER ", b"ROBOTLASER1 ", b"ODOM ", b"nan ",
             b"inf ", b"-1 ", b"3 ", b"1e999 ", b"\x00", b"\xff", b"P5\n", b"2 2\n255\n"]  # fmt: skip
BYTES = st.one_of(st.binary(max_size=400), st.lists(st.sampled_from(FRAGMENTS), max_size=40).map(b"".join))


def _clean(load: Callable[[Path], Any], data: bytes, name: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        with contextlib.suppress(AmrdockError):
            load(p)


@FUZZ
@given(BYTES)
def test_read_yaml(data: bytes) -> None:
    _clean(read_yaml, data, "f.yaml")


@FUZZ
@given(BYTES)
def test_scenario_loader(data: bytes) -> None:
    _clean(load_scenario, data, "s.yaml")


@FUZZ
@given(BYTES)
def test_params_loaders(data: bytes) -> None:
    _clean(load_localization_params, data, "p.yaml")
    _clean(load_stack_config, data, "p.yaml")


@FUZZ
@given(BYTES)
def test_map_yaml_loader(data: bytes) -> None:
    _clean(load_map, data, "m.yaml")


@FUZZ
@given(BYTES)
def test_pgm_reader(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        m = save_map(OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 0.1, (0.0, 0.0)), Path(d) / "m.yaml")
        m.with_suffix(".pgm").write_bytes(data)
        with contextlib.suppress(AmrdockError):
            load_map(m)


@FUZZ
@given(BYTES, st.booleans())
def test_carmen_reader(data: bytes, gz: bool) -> None:
    _clean(read_carmen, data, "log.gz" if gz else "log.clf")


# structured: a valid document with one value replaced by anything YAML can hold
VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _mutated(doc: Any, data: st.DataObject) -> Any:
    path = data.draw(st.sampled_from(_paths(doc)[1:]))
    value = data.draw(VALUES)
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return doc


@FUZZ
@given(st.data())
def test_scenario_with_one_value_replaced(data: st.DataObject) -> None:
    doc = _mutated(yaml.safe_load(ROOM.read_text()), data)
    _clean(load_scenario, yaml.safe_dump(doc).encode(), "s.yaml")


@FUZZ
@given(st.data())
def test_map_with_one_value_replaced(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as d:
        m = save_map(OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 0.1, (0.0, 0.0)), Path(d) / "m.yaml")
        doc = _mutated(yaml.safe_load(m.read_text()), data)
        m.write_text(yaml.safe_dump(doc))
        with contextlib.suppress(AmrdockError):
            load_map(m)
