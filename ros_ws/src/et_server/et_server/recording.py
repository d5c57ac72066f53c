"""MCAP recording of ROS 2 messages as rosbag2 writes them (profile ros2, ros2msg, cdr).

:func:`message_definition` builds the ``ros2msg`` schema text a reader needs: the type's own
.msg text, then for each dependency (once each) a line of 80 '=', ``MSG: pkg/Type`` and that
type's text. :class:`McapRecorder` writes already-serialized CDR bytes (what a raw subscription
delivers), so recording never re-serializes; :meth:`McapRecorder.flush` closes the chunk in
progress, so that a killed recorder loses at most what came since the last flush, and
:func:`recover` rewrites such a file (no summary, maybe a torn last record) into a valid MCAP.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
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

    def __init__(self, path: str | Path, chunk_size_bytes: int = 1024 * 1024) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = self.path.open("wb")
        self._writer = Writer(
            self._stream, chunk_size=chunk_size_bytes, compression=CompressionType.ZSTD
        )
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

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the OS: what was written so far
        survives a SIGKILL of this process (recover it with :func:`recover`)."""
        if not self.finished:
            self._writer.flush()

    def finish(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if self.finished:
            return
        self.finished = True
        self._writer.finish()
        self._stream.close()


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` found in a recording."""

    messages: int
    channels: int
    complete: bool
    """True if the source already had its footer (it was finished, nothing was lost)."""
    last_log_time_ns: int | None
    problem: str
    """Why reading stopped early ('' when the file was complete)."""


def recover(source: str | Path, target: str | Path) -> Recovery:
    """Rewrite the readable part of ``source`` (a recording whose writer was killed: no
    summary, possibly a torn last chunk) into a complete MCAP ``target``, with the same
    schemas, channels (metadata included) and messages in their order."""
    import struct

    import zstandard
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Header, Message, Schema
    from mcap.stream_reader import StreamReader

    # What a torn or corrupted tail raises: a short read, a short struct, a bad CRC or chunk.
    torn = (McapError, struct.error, ValueError, zstandard.ZstdError)

    source, target = Path(source), Path(target)
    if source.resolve() == target.resolve():
        raise ValueError("recover writes a new file: target must differ from source")
    schemas: dict[int, Schema] = {}
    written_schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    messages, last_time, complete, problem = 0, None, False, ""
    with source.open("rb") as stream, target.open("wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        profile = "ros2"
        records = StreamReader(stream, validate_crcs=True).records
        started = False
        try:
            for record in records:
                if isinstance(record, Header):
                    profile = record.profile
                    writer.start(profile=profile, library=record.library or "et_transport")
                    started = True
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    if record.id in channels:
                        continue  # a channel repeated in the summary
                    schema_id = 0
                    if record.schema_id in schemas:
                        if record.schema_id not in written_schemas:
                            schema = schemas[record.schema_id]
                            written_schemas[record.schema_id] = writer.register_schema(
                                name=schema.name, encoding=schema.encoding, data=schema.data
                            )
                        schema_id = written_schemas[record.schema_id]
                    channels[record.id] = writer.register_channel(
                        topic=record.topic,
                        message_encoding=record.message_encoding,
                        schema_id=schema_id,
                        metadata=dict(record.metadata),
                    )
                elif isinstance(record, Message) and record.channel_id in channels:
                    writer.add_message(
                        channel_id=channels[record.channel_id],
                        log_time=record.log_time,
                        data=record.data,
                        publish_time=record.publish_time,
                        sequence=record.sequence,
                    )
                    messages += 1
                    last_time = record.log_time
                elif isinstance(record, Footer):
                    complete = True
        except torn as error:  # a torn record at the end: everything before it is kept
            problem = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
        if not started:
            writer.start(profile=profile, library="et_transport recover")
        writer.finish()
    return Recovery(messages, len(channels), complete, last_time, problem)
