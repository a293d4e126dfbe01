"""Mapping -> frozen dataclass conversion with rules and precise error messages."""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import yaml

from amrdock.errors import ConfigError

T = TypeVar("T")

__all__ = [
    "UniqueKeyLoader",
    "builtin_ids",
    "from_mapping",
    "parse_yaml",
    "read_builtin_or_file",
    "read_yaml",
    "rule",
]

MAX_YAML_BYTES = 64 * 2**20  # a configuration file is small; a larger one is not one


class DuplicateKeyError(yaml.YAMLError):
    """A mapping names ``key`` twice (0-based ``first_line`` and ``line`` of the two)."""

    def __init__(self, key: object, first_line: int, line: int) -> None:
        super().__init__(f"duplicate key {key!r}")
        self.key, self.first_line, self.line = key, first_line, line


class UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key given twice in one mapping (YAML 1.2 forbids it;
    PyYAML would silently keep the last value). Keys merged in with ``<<`` may be overridden."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):  # else the base class reports it
            seen: dict[Any, int] = {}
            for key_node, _value in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:
                    continue  # unhashable: the base class reports it
                if first is not None:
                    raise DuplicateKeyError(key, first, key_node.start_mark.line)
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def rule(
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    length: int | None = None,
) -> dict[str, Any]:
    """Field metadata for a numeric range or a fixed tuple length.

    Use as ``alpha1: float = field(default=0.2, metadata=rule(ge=0.0))``.
    """
    return {"ge": ge, "gt": gt, "le": le, "lt": lt, "length": length}


def parse_yaml(data: bytes | str, *, file: str) -> Any:
    """Parse one YAML document with :class:`UniqueKeyLoader` (no duplicate keys, no Python tags).

    Raises:
        ConfigError: naming ``file``: not UTF-8 text (a binary file), a syntax error (with
            line and column), a duplicate key, more than one document.
    """
    if isinstance(data, bytes):
        if b"\0" in data:
            raise ConfigError(file, "", "is a binary file (it has NUL bytes), not YAML text")
        try:
            data = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(
                file,
                "",
                f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}): not a YAML file",
            ) from None
    try:
        return yaml.load(data, Loader=UniqueKeyLoader)  # a SafeLoader
    except DuplicateKeyError as exc:
        lines = sorted({exc.first_line + 1, exc.line + 1})
        where = f"line {lines[0]}" if len(lines) == 1 else f"lines {lines[0]} and {lines[1]}"
        rule = f"duplicate key ({where}); a key may appear once in a mapping"
        raise ConfigError(file, str(exc.key), rule) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(file, "", f"invalid YAML{where}: {' '.join(str(problem).split())}") from None
    except RecursionError:
        raise ConfigError(file, "", "invalid YAML: nested too deeply") from None


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file (:func:`parse_yaml`); a missing, unreadable, binary or oversized file
    and syntax errors become :class:`ConfigError` naming it."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(p), "", "is a folder, not a file" if p.is_dir() else "file not found")
    try:
        size = p.stat().st_size
        if size > MAX_YAML_BYTES:
            raise ConfigError(
                str(p), "", f"is {size} bytes: too large for a YAML file (at most {MAX_YAML_BYTES})"
            )
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(str(p), "", f"cannot read: {exc.strerror or exc}") from None
    return parse_yaml(data, file=str(p))


def builtin_ids(folder: str) -> tuple[str, ...]:
    """Ids of the built-in YAML files in ``amrdock/data/<folder>``."""
    root = resources.files("amrdock") / "data" / folder
    return tuple(sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml")))


def read_builtin_or_file(id_or_path: str | Path, folder: str, kind: str) -> tuple[Any, str]:
    """YAML of a file (by path) or of a built-in (by id, from ``amrdock/data/<folder>``).

    An existing file wins over a built-in of the same name.

    Returns:
        ``(data, file)`` where ``file`` names the source for error messages.
    """
    text = str(id_or_path)
    if Path(text).is_file():
        return read_yaml(text), text
    known = builtin_ids(folder)
    if text in known:
        with resources.as_file(resources.files("amrdock") / "data" / folder / f"{text}.yaml") as p:
            return read_yaml(p), f"<builtin {kind} {text}>"
    names = ", ".join(known)
    raise ConfigError(text, "", f"no such {kind} file, and not a built-in id (built-ins: {names})")


def _join(prefix: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{prefix}[{key}]"
    return f"{prefix}.{key}" if prefix else key


def _type_name(tp: Any) -> str:
    if isinstance(tp, type):
        if issubclass(tp, enum.Enum):
            return "one of " + ", ".join(repr(m.value) for m in tp)
        return tp.__name__
    return str(tp).replace("typing.", "")


def _check_range(value: float, meta: Mapping[str, Any], file: str, key: str) -> None:
    if not math.isfinite(value):
        raise ConfigError(file, key, f"must be finite (got {value})")
    if meta.get("ge") is not None and not value >= meta["ge"]:
        raise ConfigError(file, key, f"must be >= {meta['ge']} (got {value})")
    if meta.get("gt") is not None and not value > meta["gt"]:
        raise ConfigError(file, key, f"must be > {meta['gt']} (got {value})")
    if meta.get("le") is not None and not value <= meta["le"]:
        raise ConfigError(file, key, f"must be <= {meta['le']} (got {value})")
    if meta.get("lt") is not None and not value < meta["lt"]:
        raise ConfigError(file, key, f"must be < {meta['lt']} (got {value})")


def _convert(value: Any, tp: Any, meta: Mapping[str, Any], file: str, key: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _convert(value, inner[0], meta, file, key)
        errors = []
        for a in inner:
            try:
                return _convert(value, a, meta, file, key)
            except ConfigError as exc:
                errors.append(exc.rule)
        raise ConfigError(file, key, " or ".join(errors))
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(file, key, f"must be one of {list(args)} (got {value!r})")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(file, key, f"must be a list (got {type(value).__name__})")
        n = meta.get("length")
        if len(args) == 2 and args[1] is Ellipsis:
            if n is not None and len(value) != n:
                raise ConfigError(file, key, f"must have {n} elements (got {len(value)})")
            return tuple(_convert(v, args[0], meta, file, _join(key, i)) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(file, key, f"must have {len(args)} elements (got {len(value)})")
        return tuple(
            _convert(v, a, meta, file, _join(key, i))
            for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(file, key, f"must be a mapping (got {type(value).__name__})")
        return {str(k): _convert(v, args[1], {}, file, _join(key, str(k))) for k, v in value.items()}
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return from_mapping(tp, value, file=file, prefix=key)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            raise ConfigError(file, key, f"must be {_type_name(tp)} (got {value!r})") from None
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, key, f"must be a bool (got {value!r})")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, key, f"must be an integer (got {value!r})")
        _check_range(float(value), meta, file, key)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(file, key, f"must be a number (got {value!r})")
        _check_range(float(value), meta, file, key)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(file, key, f"must be a string (got {value!r})")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {key}")  # programming error


def from_mapping(cls: type[T], data: Any, *, file: str, prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``.

    Raises:
        ConfigError: naming ``file``, the dotted key under ``prefix`` and the rule
            (unknown key, missing key, wrong type, out of range, invariant).
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(file, prefix, f"must be a mapping (got {type(data).__name__})")
    assert dataclasses.is_dataclass(cls)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for k in data:
        if k not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(file, _join(prefix, str(k)), f"unknown key (known: {known})")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        key = _join(prefix, name)
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], f.metadata, file, key)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(file, key, "required key is missing")
    try:
        return cls(**kwargs)
    except ValueError as exc:
        # __post_init__ invariants raise ValueError("field: rule").
        text = str(exc)
        sub, _, msg = text.partition(": ")
        if msg and sub in fields:
            raise ConfigError(file, _join(prefix, sub), msg) from None
        raise ConfigError(file, prefix, text) from None
