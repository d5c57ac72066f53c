"""MCAP recording of ROS 2 messages as rosbag2 writes them (profile ros2, ros2msg, cdr).

:func:`message_definition` builds the ``ros2msg`` schema text a reader needs: the type's own
.msg text, then for each dependency (once each) a line of 80 '=', ``MSG: pkg/Type`` and that
type's text. :class:`McapRecorder` writes already-serialized CDR bytes (what a raw subscription
delivers), so recording never re-serializes.
"""

from __future__ import annotations

import re
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from mcap.writer import CompressionType, Writer

PRIMITIVES = {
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
}
SEPARATOR = "=" * 80


def _msg_text(package: str, name: str) -> str:
    path = Path(get_package_share_directory(package)) / "msg" / f"{name}.msg"
    return path.read_text()


def _field_types(text: str, package: str) -> list[str]:
    """The non-primitive field types (``pkg/Type``) of a .msg text, in order."""
    found = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if "=" in line:
            continue  # a constant: NAME=value
        token = line.split()[0]
        base = re.sub(r"\[.*\]$", "", token)
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if base == "Header":
            found.append("std_msgs/Header")
        elif "/" in base:
            parts = base.split("/")
            found.append(f"{parts[0]}/{parts[-1]}")
        else:
            found.append(f"{package}/{base}")
    return found


def message_definition(type_name: str) -> str:
    """``ros2msg`` schema text of ``pkg/msg/Type`` with all its dependencies."""
    package, _, name = type_name.split("/")
    root = _msg_text(package, name)
    seen: list[str] = []
    stack = list(reversed(_field_types(root, package)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.append(dep)
        dep_package, dep_name = dep.split("/")
        stack.extend(reversed(_field_types(_msg_text(dep_package, dep_name), dep_package)))
    parts = [root.rstrip("\n")]
    for dep in seen:
        dep_package, dep_name = dep.split("/")
        parts += [SEPARATOR, f"MSG: {dep}", _msg_text(dep_package, dep_name).rstrip("\n")]
    return "\n".join(parts) + "\n"


class McapRecorder:
    """Writes serialized messages of several topics into one MCAP file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = self.path.open("wb")
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="et_transport recorder")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._sequence = 0
        self.finished = False

    def add_topic(self, topic: str, type_name: str, qos_yaml: str) -> None:
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name,
                encoding="ros2msg",
                data=message_definition(type_name).encode(),
            )
        self._channels[topic] = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_yaml},
        )
        self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        if self.finished:
            return
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=self._sequence,
        )
        self._sequence += 1
        self.counts[topic] += 1

    def finish(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if self.finished:
            return
        self.finished = True
        self._writer.finish()
        self._stream.close()
