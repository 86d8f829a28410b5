"""MCAP recordings of ROS 2 topics (readable by Foxglove Studio and PlotJuggler) and CSV export.

Messages are stored as the CDR bytes DDS delivered (rclpy ``raw=True`` subscriptions), with the
``ros2msg`` schema text that ROS 2 tools write: the type's ``.msg`` definition followed by each
dependency's definition under a ``MSG: pkg/Name`` line. The definitions are read from the
installed ``share/<pkg>/msg/*.msg`` files through the ament index.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import IO

from ament_index_python.packages import get_package_share_directory
from mcap.writer import CompressionType, Writer

PRIMITIVES = frozenset(
    [
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    ]
)
_SEPARATOR = "=" * 80


def _split_type(type_name: str) -> tuple[str, str]:
    """'sensor_msgs/msg/JointState' or 'sensor_msgs/JointState' → ('sensor_msgs', 'JointState')."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a message type name: {type_name!r}")


def _msg_text(package: str, name: str) -> str:
    path = Path(get_package_share_directory(package), "msg", f"{name}.msg")
    return path.read_text()


def _field_types(text: str, package: str) -> list[tuple[str, str]]:
    """(package, name) of every non-primitive field type in a .msg text."""
    deps = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) > 1 and ("=" in tokens[1] or (len(tokens) > 2 and tokens[2][0] == "=")):
            continue  # a constant, e.g. "uint8 FOO=1"
        base = re.sub(r"(\[[^\]]*\]|<=\d+)+$", "", tokens[0])
        if base in PRIMITIVES:
            continue
        if "/" in base:
            deps.append(_split_type(base))
        elif base == "Header":
            deps.append(("std_msgs", "Header"))
        else:
            deps.append((package, base))
    return deps


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a message type, dependencies included (depth first)."""
    package, name = _split_type(type_name)
    root = _msg_text(package, name)
    seen: set[tuple[str, str]] = set()
    order: list[tuple[str, str, str]] = []

    def visit(pkg: str, text: str) -> None:
        for dep in _field_types(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _msg_text(*dep)
            order.append((dep[0], dep[1], dep_text))
            visit(dep[0], dep_text)

    visit(package, root)
    parts = [root.rstrip("\n")]
    for pkg, dep_name, text in order:
        parts.append(f"{_SEPARATOR}\nMSG: {pkg}/{dep_name}\n{text.rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


class McapRecorder:
    """Appends serialized ROS 2 messages to an MCAP file; ``close()`` (or ``with``) finalises it.

    Args:
        path: output file.
        topics: topic → type name ('pkg/msg/Name'); channels are registered up front.
    """

    def __init__(self, path: str | os.PathLike[str], topics: dict[str, str]) -> None:
        self.path = Path(path)
        self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="impact_bringup")
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        schemas: dict[str, int] = {}
        for topic, type_name in topics.items():
            package, name = _split_type(type_name)
            schema_name = f"{package}/msg/{name}"
            if schema_name not in schemas:
                schemas[schema_name] = self._writer.register_schema(
                    name=schema_name,
                    encoding="ros2msg",
                    data=message_definition(type_name).encode(),
                )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=schemas[schema_name]
            )
            self.counts[topic] = 0
        self._closed = False

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Add one message (CDR bytes) on ``topic`` at ``log_time_ns``."""
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=self.counts[topic],
        )
        self.counts[topic] += 1

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A named metadata record (e.g. one per impact: its window and parameters)."""
        self._writer.add_metadata(name=name, data={k: str(v) for k, v in data.items()})

    def close(self) -> None:
        """Write the summary section and close the file (idempotent)."""
        if not self._closed:
            self._closed = True
            try:
                self._writer.finish()
            finally:
                self._file.close()

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_csv(path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence]) -> int:
    """Write a CSV with a header row; return the number of data rows."""
    count = 0
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for row in rows:
            writer.writerow(row)
            count += 1
    return count
