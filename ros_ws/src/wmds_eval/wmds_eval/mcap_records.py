"""A tolerant, record-level reader of MCAP files, for diagnosis and recovery.

Unlike a normal reader it does not stop at the first problem: it walks the top-level records by
their length prefixes, checks every chunk (decompression and CRC) and reports each damaged one
with its byte offset while going on with the next, so that ``wmds bag recover`` keeps every
intact chunk and ``wmds bag info`` can say exactly what is wrong. Only a damaged length prefix
(the walk loses its footing) or the end of the data stops it.

Format reference: the MCAP specification (records are ``opcode u8, length u64, body``; strings
``u32 length + UTF-8``; maps ``u32 byte length + key/value strings``; little endian).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

__all__ = ['MAGIC', 'Channel', 'Damage', 'McapScan', 'Message', 'Schema', 'scan']

MAGIC = b'\x89MCAP0\r\n'
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _METADATA, _DATA_END = (
    0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0C, 0x0F)


class Schema(NamedTuple):
    id: int
    name: str
    encoding: str
    data: bytes


class Channel(NamedTuple):
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


class Message(NamedTuple):
    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


class Damage(NamedTuple):
    """One problem of the file: where (byte offset), what (a message naming it) and its kind.

    Kinds: ``format`` (not an MCAP file), ``truncated`` (the data ends early: what a crash or a
    cut copy leaves, nothing that was written is lost), ``corrupt`` (a damaged chunk or record:
    its content is lost), ``schema`` (a channel without its message definition).
    """

    offset: int
    reason: str
    kind: str


class McapScan(NamedTuple):
    """Everything that could be read, and what could not."""

    path: Path
    profile: str | None
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[Message]
    metadata: dict[str, dict[str, str]]
    damage: list[Damage]
    footer: bool       # the footer record was reached
    chunks: int        # chunks read intact

    @property
    def complete(self) -> bool:
        return self.footer and not self.damage


def _string(body: bytes, offset: int) -> tuple[str, int]:
    (length,) = struct.unpack_from('<I', body, offset)
    start = offset + 4
    if start + length > len(body):
        raise ValueError('string runs past its record')
    return body[start:start + length].decode('utf-8'), start + length


def _map(body: bytes, offset: int) -> tuple[dict[str, str], int]:
    (length,) = struct.unpack_from('<I', body, offset)
    position, end = offset + 4, offset + 4 + length
    result = {}
    while position < end:
        key, position = _string(body, position)
        value, position = _string(body, position)
        result[key] = value
    return result, end


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame

        return lz4.frame.decompress(data)
    msg = f'unsupported chunk compression {compression!r}'
    raise ValueError(msg)


_RECORD_NAMES = {_HEADER: 'header', _SCHEMA: 'schema', _CHANNEL: 'channel', _MESSAGE: 'message',
                 _CHUNK: 'chunk', _METADATA: 'metadata'}


def _records(data: bytes, start: int, end: int) -> Iterator[tuple[int, int, bytes]]:
    """(offset, opcode, body) of each record; stops where a record runs past ``end``."""
    offset = start
    while offset + 9 <= end:
        opcode = data[offset]
        (length,) = struct.unpack_from('<Q', data, offset + 1)
        if offset + 9 + length > end:
            return
        yield offset, opcode, data[offset + 9:offset + 9 + length]
        offset += 9 + length


def _overrun(data: bytes, offset: int, end: int, container: str) -> str | None:
    """What stopped a walk at ``offset`` before ``end`` (None: it reached the end)."""
    if offset >= end:
        return None
    if offset + 9 > end:
        return f'a record header at byte {offset} runs past the end of the {container}'
    (length,) = struct.unpack_from('<Q', data, offset + 1)
    return (f'record 0x{data[offset]:02x} at byte {offset} needs {length} bytes, the '
            f'{container} ends first')


def scan(path: str | Path, *, keep_messages: bool = True) -> McapScan:
    """Read every intact record of an MCAP file; never raises for damaged content.

    ``damage`` lists the problems in file order (a missing closing magic first).
    ``keep_messages=False`` checks the file without holding its messages.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    """
    path = Path(path)
    data = path.read_bytes()
    result = McapScan(path, None, {}, {}, [], {}, [], False, 0)
    damage = result.damage
    if data[:8] != MAGIC:
        damage.append(Damage(0, f'not an MCAP file (wrong magic {data[:8]!r}, expected '
                                f'{MAGIC!r})', 'format'))
        return result
    closed = len(data) >= 16 and data.endswith(MAGIC)
    end = len(data) - 8 if closed else len(data)
    if not closed:
        damage.append(Damage(len(data), 'truncated: the file ends without the closing MCAP magic',
                             'truncated'))
    footer = False
    chunks = 0
    position = 8
    profile = None
    for offset, opcode, body in _records(data, 8, end):
        position = offset + 9 + len(body)
        try:
            if opcode == _HEADER:
                profile, _ = _string(body, 0)
            elif opcode == _CHUNK:
                _, _, size, crc = struct.unpack_from('<QQQI', body, 0)
                compression, pos = _string(body, 28)
                (length,) = struct.unpack_from('<Q', body, pos)
                raw = _decompress(compression, body[pos + 8:pos + 8 + length], size)
                if crc and zlib.crc32(raw) != crc:
                    damage.append(Damage(offset, f'corrupt: chunk at byte {offset} fails its CRC '
                                                 f'check (stored 0x{crc:08x}, computed '
                                                 f'0x{zlib.crc32(raw):08x})', 'corrupt'))
                    continue
                inner_end = 0
                for inner_offset, inner_opcode, inner in _records(raw, 0, len(raw)):
                    inner_end = inner_offset + 9 + len(inner)
                    if inner_opcode != _MESSAGE or keep_messages:
                        _read_record(inner_opcode, inner, result)
                problem = _overrun(raw, inner_end, len(raw), f'chunk at byte {offset}')
                if problem:
                    damage.append(Damage(offset, f'corrupt: {problem}', 'corrupt'))
                    continue
                chunks += 1
            elif opcode == _FOOTER:
                footer = True
            elif opcode != _MESSAGE or keep_messages:
                _read_record(opcode, body, result)
        except (ValueError, struct.error, UnicodeDecodeError) as err:
            name = _RECORD_NAMES.get(opcode, f'0x{opcode:02x}')
            damage.append(Damage(offset, f'corrupt: the {name} record at byte {offset} is '
                                         f'damaged ({err})', 'corrupt'))
        except Exception as err:  # noqa: BLE001 - decompressors raise their own error types
            damage.append(Damage(offset, f'corrupt: the chunk at byte {offset} cannot be '
                                         f'decompressed ({type(err).__name__}: {err})',
                                 'corrupt'))
    if not footer:
        problem = _overrun(data, position, end, 'file')
        damage.append(Damage(position, f'truncated: {problem}' if problem else
                             'truncated: no footer record before the end of the file (it was '
                             'never closed)', 'truncated'))
    for channel in result.channels.values():
        if channel.schema_id == 0 or channel.schema_id not in result.schemas:
            damage.append(Damage(0, f'topic {channel.topic!r} (channel {channel.id}) refers to '
                                    f'schema {channel.schema_id}, which the file does not '
                                    f'contain: the message definition is missing', 'schema'))
    return result._replace(profile=profile, footer=footer, chunks=chunks)


def _read_record(opcode: int, body: bytes, result: McapScan) -> None:
    if opcode == _SCHEMA:
        (schema_id,) = struct.unpack_from('<H', body, 0)
        name, position = _string(body, 2)
        encoding, position = _string(body, position)
        (length,) = struct.unpack_from('<I', body, position)
        result.schemas[schema_id] = Schema(schema_id, name, encoding,
                                           body[position + 4:position + 4 + length])
    elif opcode == _CHANNEL:
        channel_id, schema_id = struct.unpack_from('<HH', body, 0)
        topic, position = _string(body, 4)
        encoding, position = _string(body, position)
        metadata, _ = _map(body, position)
        result.channels[channel_id] = Channel(channel_id, schema_id, topic, encoding, metadata)
    elif opcode == _MESSAGE:
        channel_id, sequence, log_time, publish_time = struct.unpack_from('<HIQQ', body, 0)
        result.messages.append(Message(channel_id, sequence, log_time, publish_time, body[22:]))
    elif opcode == _METADATA:
        name, position = _string(body, 0)
        result.metadata[name], _ = _map(body, position)
