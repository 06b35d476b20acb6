"""Reading the project's MCAP logs back, damaged ones included.

`LogFile(path)` reads a log record by record. Damage does not stop it:

* a chunk whose data does not decompress or whose CRC does not match is skipped with a warning
  naming it (its number, byte offset and time span) and the messages lost (from the message
  index that follows it);
* a file that ends inside a record (a killed writer, a cut copy) is read up to there, with a
  warning saying how much was recovered; a broken record structure is jumped over to the next
  chunk the summary knows of, when the summary can be read;
* a file that is missing, empty or not MCAP raises `LogError` with one line naming the problem.

Warnings go to stderr once per file and problem (`warning: PATH: ...`) and are kept in
`LogFile.damage`. `validate=True` checks every CRC the file has (chunks are always checked;
also the data section, the summary and attachments).

Topics carry the writer's prefix (`/blue/1/RobotPose`); ask for a block by its name and the
reader finds it: `read_records(path, "RobotPose")`, `LogFile(path).records("RobotPose")`.
A full topic (`/blue/1/RobotPose`) works too.
"""

from __future__ import annotations

import bisect
import io
import mmap
import os
import struct
import sys
import zlib
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Chunk, ChunkIndex, Footer, Metadata, MessageIndex, Schema

import spl.messages  # noqa: F401 - the shared records resolve by their schema names
import spl.protocol  # noqa: F401
from logs import codec
from spl.records import RecordError, decode as json_decode, record_type

# Records defined elsewhere (an agent's memory blocks, team-communication events) resolve once
# the module defining them is imported: tools that read an agent's beliefs import agent.memory.

MAGIC = b"\x89MCAP0\r\n"
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07
OP_CHUNK_INDEX, OP_ATTACHMENT, OP_METADATA, OP_DATA_END = 0x08, 0x09, 0x0C, 0x0F
KNOWN_OPCODES = set(range(0x01, 0x11))
FOOTER_LENGTH = 9 + 20
_HEADER = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")


class LogError(ValueError):
    """A log file that cannot be read at all (missing, empty, not MCAP)."""


@dataclass
class Damage:
    """Something wrong in a file that the reader stepped over."""

    kind: str
    """corrupt_chunk, truncated, bad_structure, crc (validation only)."""
    offset: int
    """byte offset of the damaged record."""
    text: str
    messages_lost: int | None = None
    """messages known to be lost (None: not known, e.g. past a truncation)."""


@dataclass
class LogMessage:
    topic: str
    schema: str
    encoding: str
    sim_time: float
    """s, the message's log time."""
    data: bytes
    block: str = ""
    """the topic without the file's prefix (`RobotPose` for `/blue/1/RobotPose`)."""
    schema_data: bytes = b""
    """the channel's schema as stored in the log (protobuf: the `FileDescriptorSet` it was written with)."""

    def record(self) -> Any:
        """The message as an instance of its record type (its module must have been imported); a
        protobuf message decodes by the schema stored with it (fields matched by name)."""
        name = self.schema.rsplit(".", 1)[-1]
        cls = record_type(name)
        if self.encoding == "protobuf":
            return codec.decode(cls, self.data, self.schema_data)
        return json_decode(cls, self.data)


@dataclass
class ChannelInfo:
    topic: str
    schema: str
    encoding: str
    schema_data: bytes = b""
    messages: int = 0
    first: float = 0.0
    last: float = 0.0
    message_bytes: int = 0
    """bytes of message data (before compression)."""
    stored_bytes: float = 0.0
    """the channel's share of the file: each chunk's compressed size split in proportion to the
    channel's messages compressed on their own, and its message index entries (16 bytes a message)."""


_warned: set[tuple[str, str]] = set()


def warn(path: str, text: str) -> None:
    """Print a warning about a log once per process."""
    if (path, text) in _warned:
        return
    _warned.add((path, text))
    print(f"warning: {path}: {text}", file=sys.stderr, flush=True)


@dataclass
class _Chunk:
    """A chunk just read, until its message index records have been counted."""

    offset: int
    text: str
    held: int | None = None
    """messages read from it (None: corrupt, nothing read)."""
    indexed: int = 0
    """messages its message index records list."""


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    if chunk.compression == "lz4":
        return lz4.frame.decompress(chunk.data)
    if chunk.compression == "":
        return bytes(chunk.data)
    raise ValueError(f"unknown compression {chunk.compression!r}")


def _stream(body: bytes | memoryview) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


class LogFile:
    """One MCAP log; `messages()` streams it, the other attributes are filled by a full read."""

    def __init__(self, path: str, validate: bool = False, quiet: bool = False) -> None:
        self.path = path
        self.validate = validate
        self.quiet = quiet
        try:
            self.size = os.path.getsize(path)
        except OSError as exc:
            raise LogError(f"{path}: {exc.strerror or exc}") from None
        if os.path.isdir(path):
            raise LogError(f"{path}: is a folder, not a log file")
        if self.size == 0:
            raise LogError(f"{path}: empty file (0 bytes), not an MCAP log")
        with open(path, "rb") as fh:
            head = fh.read(len(MAGIC))
        if head != MAGIC:
            raise LogError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")
        self.damage: list[Damage] = []
        self.channels: dict[str, ChannelInfo] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, tuple[str, bytes]] = {}
        self.finished = False
        self.messages_read = 0
        self.bytes_read = 0
        self._scanned = False
        self._headers_read = False
        self._chunk_starts: list[int] | None = None

    # ---- names ---------------------------------------------------------------------------
    @property
    def prefix(self) -> str:
        """The writer's topic prefix (`/blue/1`), from the file's `spl` metadata."""
        if not self._scanned and "spl" not in self.metadata:
            for _ in self._records(want_messages=False, stop_after_metadata=True):
                pass
        return self.metadata.get("spl", {}).get("prefix", "")

    def topic(self, block: str) -> str:
        """The full topic of a block name (a full topic is returned as it is)."""
        if block.startswith("/"):
            return block
        return f"{self.prefix}/{block}"

    # ---- reading -------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None) -> Iterator[LogMessage]:
        """Every message in file order (log time order within each chunk), optionally only on
        some topics or blocks; damage is stepped over with a warning."""
        wanted = None if topics is None else {self.topic(t) for t in topics}
        yield from self._records(want_messages=True, wanted=wanted)

    def records(self, block: str) -> list[tuple[float, Any]]:
        """(sim_time, record) of every message of one block (or topic)."""
        out = []
        topic = self.topic(block)
        for m in self.messages([topic]):
            try:
                out.append((m.sim_time, m.record()))
            except RecordError as exc:
                raise LogError(f"{self.path}: bad message on {topic} at {m.sim_time:.3f}s ({exc})") from None
        return out

    def read_headers(self) -> "LogFile":
        """Read the metadata and attachments only: chunks are stepped over, not decompressed."""
        if not self._scanned and not self._headers_read:
            for _ in self._records(want_messages=False, headers_only=True):
                pass
            self._headers_read = True
        return self

    def scan(self) -> "LogFile":
        """Read the whole file once: channels, counts, bytes, metadata, attachments, damage."""
        if not self._scanned:
            for _ in self._records(want_messages=False):
                pass
        return self

    # ---- damage ----------------------------------------------------------------------------
    def _damaged(self, d: Damage) -> None:
        if any(x.kind == d.kind and x.offset == d.offset for x in self.damage):
            return
        if d.kind == "corrupt_chunk":
            d.text += f": skipped, {d.messages_lost} messages lost" if d.messages_lost else ": skipped (its message count is not known)"
        self.damage.append(d)
        if not self.quiet:
            warn(self.path, d.text)

    def _summary_chunk_starts(self, buf) -> list[int]:
        """Chunk offsets from the summary, to resume after a broken record (empty without one)."""
        if self._chunk_starts is not None:
            return self._chunk_starts
        self._chunk_starts = []
        try:
            if self.size < len(MAGIC) * 2 + FOOTER_LENGTH or buf[self.size - 8:] != MAGIC:
                return self._chunk_starts
            at = self.size - 8 - FOOTER_LENGTH
            op, length = _HEADER.unpack_from(buf, at)
            if op != OP_FOOTER:
                return self._chunk_starts
            footer = Footer.read(_stream(buf[at + 9:at + 9 + length]))
            pos, end = footer.summary_start, at
            while 0 < pos < end:
                op, length = _HEADER.unpack_from(buf, pos)
                if op == OP_CHUNK_INDEX:
                    self._chunk_starts.append(ChunkIndex.read(_stream(buf[pos + 9:pos + 9 + length])).chunk_start_offset)
                pos += 9 + length
        except Exception:
            pass
        self._chunk_starts.sort()
        return self._chunk_starts

    def _records(self, want_messages: bool, wanted: set[str] | None = None, stop_after_metadata: bool = False,
                 headers_only: bool = False) -> Iterator[LogMessage]:
        full_scan = not want_messages and not stop_after_metadata and not headers_only and not self._scanned
        with open(self.path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            size = self.size
            schemas: dict[int, Schema] = {}
            chans: dict[int, Channel] = {}
            prefix = self.metadata.get("spl", {}).get("prefix")
            pos = len(MAGIC)
            chunk_number = 0
            pending: _Chunk | None = None
            messages = 0
            last_time = None
            while pos < size:
                if pos + 9 > size:
                    if not headers_only:
                        self._truncated(pos, messages, last_time)
                    break
                op, length = _HEADER.unpack_from(buf, pos)
                body_at, end = pos + 9, pos + 9 + length
                if op not in KNOWN_OPCODES or end > size:
                    if op in KNOWN_OPCODES and end > size and not self._summary_chunk_starts(buf):
                        if not headers_only:
                            self._truncated(pos, messages, last_time)
                        break
                    resume = next((s for s in self._summary_chunk_starts(buf) if s > pos), None)
                    skipped = (resume or size) - pos
                    self._damaged(Damage("bad_structure", pos, f"unreadable record at byte {pos} (opcode {op:#04x}, length {length}): "
                                         f"{skipped} bytes skipped{' to the next chunk' if resume else ', the rest of the file is lost'}"))
                    if resume is None:
                        break
                    pos = resume
                    continue
                if headers_only and op in (OP_CHUNK, OP_MESSAGE_INDEX):
                    pos = end
                    continue
                body = buf[body_at:end]
                if op != OP_MESSAGE_INDEX and pending is not None:
                    self._chunk_done(pending)
                    pending = None
                try:
                    if op == OP_CHUNK:
                        chunk_number += 1
                        chunk = None
                        try:
                            chunk = Chunk.read(_stream(body))
                            if 32 + len(chunk.compression.encode()) + 8 + len(chunk.data) != length:
                                raise ValueError("its header does not match its length")
                            inner = _decompress(chunk)
                            if chunk.uncompressed_crc and zlib.crc32(inner) != chunk.uncompressed_crc:
                                raise ValueError("CRC mismatch")
                            if len(inner) != chunk.uncompressed_size:
                                raise ValueError("wrong uncompressed size")
                        except Exception as exc:
                            span = (f" (t {chunk.message_start_time / 1e9:.2f}..{chunk.message_end_time / 1e9:.2f} s)"
                                    if chunk is not None and chunk.message_end_time >= chunk.message_start_time > 0 or (chunk is not None and chunk.message_end_time > 0) else "")
                            pending = _Chunk(pos, f"chunk {chunk_number} at byte {pos}{span} is corrupt ({exc or type(exc).__name__})")
                            pos = end
                            continue
                        found, count, t_last = self._chunk_records(inner, schemas, chans, want_messages, wanted, full_scan, chunk, prefix)
                        pending = _Chunk(pos, f"chunk {chunk_number} at byte {pos}", held=count)
                        messages += count
                        if t_last is not None:
                            last_time = t_last
                        yield from found
                    elif op == OP_MESSAGE_INDEX and pending is not None:
                        pending.indexed += len(MessageIndex.read(_stream(body)).records)
                    elif op == OP_SCHEMA:
                        s = Schema.read(_stream(body))
                        schemas[s.id] = s
                    elif op == OP_CHANNEL:
                        c = Channel.read(_stream(body))
                        chans[c.id] = c
                    elif op == OP_METADATA:
                        md = Metadata.read(_stream(body))
                        self.metadata[md.name] = dict(md.metadata)
                        if md.name == "spl":
                            prefix = md.metadata.get("prefix", "")
                            if stop_after_metadata:
                                return
                    elif op == OP_ATTACHMENT:
                        a = Attachment.read(_stream(body))
                        self.attachments[a.name] = (a.media_type, a.data)
                        if self.validate:
                            (crc,) = struct.unpack_from("<I", body, len(body) - 4)
                            if crc and zlib.crc32(body[:-4]) != crc:
                                self._damaged(Damage("crc", pos, f"attachment {a.name!r} at byte {pos}: CRC mismatch"))
                    elif op == OP_DATA_END and self.validate:
                        (crc,) = struct.unpack_from("<I", body, 0)
                        if crc and zlib.crc32(buf[:pos]) != crc:
                            self._damaged(Damage("crc", pos, "data section CRC mismatch (some bytes before the summary changed)"))
                    elif op == OP_FOOTER:
                        footer = Footer.read(_stream(body))
                        if self.validate and footer.summary_crc and footer.summary_start:
                            if zlib.crc32(buf[footer.summary_start:body_at + 16]) != footer.summary_crc:
                                self._damaged(Damage("crc", pos, "summary CRC mismatch"))
                        if full_scan:
                            self.finished = True
                        pos = end
                        break
                except Exception as exc:
                    self._damaged(Damage("bad_structure", pos, f"unreadable record at byte {pos} (opcode {op:#04x}: {exc or type(exc).__name__}): skipped"))
                pos = end
            if pending is not None:
                self._chunk_done(pending)
            if full_scan:
                self.messages_read = messages
                self.bytes_read = min(pos, size)
                self._scanned = True

    def _chunk_done(self, c: "_Chunk") -> None:
        """After a chunk and its message index: report it if it was corrupt or held fewer messages than indexed."""
        if c.held is None:
            self._damaged(Damage("corrupt_chunk", c.offset, c.text, c.indexed))
        elif c.indexed > c.held:
            self._damaged(Damage("corrupt_chunk", c.offset, f"{c.text} holds {c.held} of the {c.indexed} messages its index lists",
                                 c.indexed - c.held))

    def _truncated(self, pos: int, messages: int, last_time: float | None) -> None:
        upto = f" up to t={last_time:.2f} s" if last_time is not None else ""
        self._damaged(Damage("truncated", pos, f"truncated: the file ends inside a record at byte {pos} of {self.size} "
                             f"(no summary: the writer was killed or the copy cut); recovered {messages} messages{upto}"))

    def _chunk_records(self, inner: bytes, schemas, chans, want_messages, wanted, full_scan, chunk, prefix) -> tuple[list[LogMessage], int, float | None]:
        """The wanted messages of one decompressed chunk, how many messages it holds, the last log time."""
        view = memoryview(inner)
        n = len(inner)
        at = 0
        parts: dict[str, list] = {}
        counts: dict[str, int] = {}
        found: list[LogMessage] = []
        count = 0
        t = None
        while at + 9 <= n:
            op, length = _HEADER.unpack_from(inner, at)
            body_at, end = at + 9, at + 9 + length
            if end > n:
                raise ValueError("a record runs past the end of its chunk")
            if op == OP_MESSAGE:
                cid, _seq, log_time, _pub = _MESSAGE.unpack_from(inner, body_at)
                ch = chans.get(cid)
                topic = ch.topic if ch is not None else "?"
                t = log_time / 1e9
                if full_scan:
                    info = self.channels.get(topic)
                    if info is None:
                        sch = schemas.get(ch.schema_id) if ch is not None else None
                        info = self.channels[topic] = ChannelInfo(topic, sch.name if sch else "", ch.message_encoding if ch else "",
                                                                  sch.data if sch else b"", first=t, last=t)
                    info.messages += 1
                    info.first = min(info.first, t)
                    info.last = max(info.last, t)
                    info.message_bytes += length - _MESSAGE.size
                    parts.setdefault(topic, []).append(view[body_at + _MESSAGE.size:end])
                    counts[topic] = counts.get(topic, 0) + 1
                count += 1
                if want_messages and (wanted is None or topic in wanted):
                    sch = schemas.get(ch.schema_id) if ch is not None else None
                    block = topic[len(prefix) + 1:] if prefix and topic.startswith(prefix + "/") else topic.lstrip("/")
                    found.append(LogMessage(topic, sch.name if sch else "", ch.message_encoding if ch else "", t,
                                            bytes(view[body_at + _MESSAGE.size:end]), block, sch.data if sch else b""))
            elif op == OP_SCHEMA:
                s = Schema.read(_stream(view[body_at:end]))
                schemas[s.id] = s
            elif op == OP_CHANNEL:
                c = Channel.read(_stream(view[body_at:end]))
                chans[c.id] = c
            at = end
        if full_scan and parts:
            # each channel's share of the chunk: its messages compressed on their own, scaled so
            # that the shares add up to the chunk's compressed size
            squeeze = zstandard.ZstdCompressor(level=1)
            sizes = {topic: len(squeeze.compress(b"".join(ps))) for topic, ps in parts.items()}
            total = sum(sizes.values()) or 1
            stored = len(chunk.data)
            for topic, b in sizes.items():
                self.channels[topic].stored_bytes += stored * b / total
            for topic, k in counts.items():
                self.channels[topic].stored_bytes += 16 * k + 15
        return found, count, t


class Held:
    """The value a channel holds at any time: its last message not after that time. Robots log
    most blocks only when they change, so this is the block's value at every frame."""

    def __init__(self, records: list[tuple[float, Any]]) -> None:
        self.times = [t for t, _ in records]
        self.values = [v for _, v in records]

    def at(self, t: float, tolerance: float = 1e-6) -> Any:
        """The value at time `t` (s), None before the first message."""
        i = bisect.bisect_right(self.times, t + tolerance) - 1
        return self.values[i] if i >= 0 else None

    @property
    def last_time(self) -> float:
        return self.times[-1] if self.times else float("-inf")


# ---- the functions most callers use -------------------------------------------------------------
def iter_messages(path: str, topics: list[str] | None = None) -> Iterator[LogMessage]:
    """Every message of a log in file order (optionally of some blocks or topics)."""
    return LogFile(path).messages(topics)


def read_records(path: str, block: str) -> list[tuple[float, Any]]:
    """(sim_time, record) of every message of one block ("RobotPose") or topic."""
    return LogFile(path).records(block)


def read_metadata(path: str) -> dict[str, dict[str, str]]:
    """Every metadata record of a log by name (`match`, `modules`, `parameters`, ...; the
    writer's own `spl` record too)."""
    return LogFile(path).read_headers().metadata


def read_attachments(path: str) -> dict[str, bytes]:
    """The files attached to a log, by name (the last one of a name wins)."""
    return {name: data for name, (_, data) in LogFile(path).read_headers().attachments.items()}


def summarize(path: str, validate: bool = False, quiet: bool = True) -> dict:
    """Channels (messages, time range, bytes and bytes per second), metadata, attachments, damage
    (listed, not printed, unless `quiet` is False)."""
    log = LogFile(path, validate=validate, quiet=quiet).scan()
    times = [c.first for c in log.channels.values()] + [c.last for c in log.channels.values()]
    duration = (max(times) - min(times)) if times else 0.0
    per_second = (lambda b: b / duration) if duration > 0 else (lambda b: 0.0)
    chans = {}
    for topic, c in sorted(log.channels.items()):
        chans[topic] = {"schema": c.schema, "encoding": c.encoding, "messages": c.messages, "first": c.first, "last": c.last,
                        "message_bytes": c.message_bytes, "stored_bytes": round(c.stored_bytes),
                        "bytes_per_second": round(per_second(c.stored_bytes), 1)}
    return {
        "path": path, "bytes": log.size, "duration": round(duration, 3), "bytes_per_second": round(per_second(log.size), 1),
        "prefix": log.metadata.get("spl", {}).get("prefix", ""), "metadata": {k: v for k, v in log.metadata.items() if k != "spl"},
        "attachments": {name: {"media_type": mt, "bytes": len(data)} for name, (mt, data) in log.attachments.items()},
        "channels": chans, "finished": log.finished, "messages": log.messages_read,
        "damage": [{"kind": d.kind, "offset": d.offset, "text": d.text, "messages_lost": d.messages_lost} for d in log.damage],
    }
