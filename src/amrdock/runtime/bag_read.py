"""Reading rosbag2 bags (MCAP or sqlite3, any recorder) as plain data, for the bag tools.

The one place besides :mod:`amrdock.runtime.recorder` that touches ``rosbags``:
:func:`bag_summary` says what a bag holds, :func:`read_messages` yields its
messages as :class:`BagMessage` with the fields as plain nested dicts, lists,
numpy arrays and scalars, keyed by the ROS field names (as
:func:`amrdock.messages.to_ros_dict` gives them), so that the evaluation layer
never sees a ``rosbags`` type. Types come from the bag's own definitions, with
the ROS 2 Jazzy store and our custom interfaces as the fallback.
"""

from __future__ import annotations

import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2.errors import ReaderError
from rosbags.serde import SerdeError

from amrdock.errors import BagError
from amrdock.runtime.recorder import bag_typestore

__all__ = ["BagMessage", "BagSummary", "TopicSummary", "bag_summary", "read_messages", "to_plain"]

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_CHUNK = 0x06
_OP_DATA_END = 0x0F


@dataclass(frozen=True, slots=True)
class TopicSummary:
    """One topic of a bag: its ROS type (``pkg/msg/Name``), message count and log times (ns)."""

    name: str
    msgtype: str
    count: int
    first_ns: int | None
    last_ns: int | None

    @property
    def rate_hz(self) -> float | None:
        """Mean rate over the topic's own span (``None`` with fewer than two messages)."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None or self.last_ns <= self.first_ns:
            return None
        return (self.count - 1) / ((self.last_ns - self.first_ns) * 1e-9)


@dataclass(frozen=True, slots=True)
class BagSummary:
    """What a bag holds: storage (``mcap``/``sqlite3``), chunk compression (``""``: none),
    log-time span (ns since 1970 as recorded) and the topics sorted by name."""

    path: Path
    storage: str
    compression: str
    start_ns: int
    end_ns: int
    size_bytes: int
    topics: tuple[TopicSummary, ...]

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)

    def topic(self, name: str) -> TopicSummary | None:
        return next((t for t in self.topics if t.name == name), None)


@dataclass(frozen=True, slots=True)
class BagMessage:
    """One message: topic, ROS type, log time (ns) and the fields as plain data."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: dict[str, Any]


def to_plain(msg: object) -> object:
    """A deserialized message as plain nested data: dicts keyed by field name, lists,
    numpy arrays (passed through) and scalars."""
    if isinstance(msg, np.ndarray):
        return msg
    if isinstance(msg, list | tuple):
        return [to_plain(v) for v in msg]
    if is_dataclass(msg) and not isinstance(msg, type):
        return {f.name: to_plain(getattr(msg, f.name)) for f in fields(msg) if f.name != "__msgtype__"}
    return msg


def _bag_dir(path: Path) -> Path:
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if path.is_file():  # a bag's .mcap or .db3 file: its directory has the metadata
        path = path.parent
    if not (path / "metadata.yaml").is_file():
        raise BagError(f"{path}: not a rosbag2 bag directory (no metadata.yaml)")
    return path


def _mcap_compression(files: list[Path]) -> str:
    """The compression of the first chunk of the first MCAP file (``""``: none or no chunks)."""
    for f in files:
        with f.open("rb") as fh:
            if fh.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
                continue
            while True:
                head = fh.read(9)
                if len(head) < 9:
                    break
                op, length = head[0], struct.unpack("<Q", head[1:])[0]
                if op == _OP_CHUNK:
                    body = fh.read(min(length, 4096))
                    (n,) = struct.unpack_from("<I", body, 28)  # after 3 x u64 and the crc (u32)
                    return body[32 : 32 + n].decode("utf-8")
                if op == _OP_DATA_END:
                    break
                fh.seek(length, 1)
    return ""


def bag_summary(path: str | Path) -> BagSummary:
    """Summary of the bag directory (or its storage file) at ``path``.

    Raises:
        BagError: no such bag, or ``rosbags`` cannot read it.
    """
    bag = _bag_dir(Path(path))
    files = sorted(bag.glob("*.mcap")) + sorted(bag.glob("*.db3"))
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    try:
        with AnyReader([bag], default_typestore=bag_typestore()) as reader:
            conns = list(reader.connections)
            for conn, t_ns, _raw in reader.messages():
                first.setdefault(conn.topic, t_ns)
                last[conn.topic] = t_ns
            start, end = reader.start_time, reader.end_time
    except (AnyReaderError, ReaderError) as exc:
        raise BagError(f"{bag}: cannot read the bag: {exc}") from exc
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    for c in conns:
        counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        types[c.topic] = c.msgtype
    topics = tuple(
        TopicSummary(name, types[name], counts[name], first.get(name), last.get(name))
        for name in sorted(counts)
    )
    storage = "mcap" if any(f.suffix == ".mcap" for f in files) else "sqlite3"
    return BagSummary(
        path=bag,
        storage=storage,
        compression=_mcap_compression([f for f in files if f.suffix == ".mcap"]),
        start_ns=int(start) if counts else 0,
        end_ns=int(end) if counts else 0,
        size_bytes=sum(f.stat().st_size for f in bag.iterdir() if f.is_file()),
        topics=topics,
    )


def read_messages(path: str | Path, topics: Collection[str] | None = None) -> Iterator[BagMessage]:
    """The messages of ``topics`` (default: all) in log-time order, as plain data.

    Raises:
        BagError: no such bag, a topic the bag does not have, or an undecodable message.
    """
    bag = _bag_dir(Path(path))
    try:
        with AnyReader([bag], default_typestore=bag_typestore()) as reader:
            have = {c.topic for c in reader.connections}
            missing = sorted(set(topics or ()) - have)
            if missing:
                raise BagError(f"{bag}: no topic {', '.join(missing)} (topics: {', '.join(sorted(have))})")
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, t_ns, raw in reader.messages(connections=conns):
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except SerdeError as exc:
                    raise BagError(f"{bag}: {conn.topic}: cannot decode {conn.msgtype}: {exc}") from exc
                data = to_plain(msg)
                assert isinstance(data, dict)
                yield BagMessage(conn.topic, conn.msgtype, int(t_ns), data)
    except (AnyReaderError, ReaderError) as exc:
        raise BagError(f"{bag}: cannot read the bag: {exc}") from exc
