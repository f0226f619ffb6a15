"""The ``.rrd`` stream at the level of its frames: join a recording with a pre-encoded blueprint.

rerun-sdk is pinned (0.41.0): this module knows its stream layout, learned from Rerun's
``re_log_encoding`` (``rrd/frames.rs``, ``rrd/decoder/state_machine.rs``) and its protobuf
definitions (``log_msg.proto``, ``common.proto``). Integers are little-endian.

==============  ===============================================================================
frame           content
==============  ===============================================================================
stream header   12 bytes: ``RRF2``, the encoder's version (4 bytes), options (4: compression,
                serializer, 0, 0)
message         ``kind`` (u64) and ``length`` (u64), then a protobuf payload of ``length``
                bytes; kinds 1 ``SetStoreInfo``, 2 ``ArrowMsg`` (one chunk), 3
                ``BlueprintActivationCommand``; each starts with the ``StoreId`` it belongs to
end             kind 0: an ``RrdFooter`` payload, ``repeated RrdManifest manifests = 1``, one
                manifest per store, each with an Arrow table (LZ4-compressed IPC in a
                ``DataframePart``) whose ``chunk_byte_offset`` column is the absolute offset of
                every chunk of that store in the file
stream footer   32 bytes: the end payload's absolute offset (u64) and length (u64), its xxh32
                (u32, seed 7850921), ``RRF2``, ``FOOT``, 1 (u32)
==============  ===============================================================================

Rerun's decoder accepts concatenated streams, but ``rerun.chunk.RrdReader`` locates the footer
at the end of the file and checks it: a second stream appended to a first is refused (CRC) and
the first stream's stores are not listed. So :func:`join` splices at the message level instead:
one header, the blueprint's messages (at the offsets they had in their own stream, so that the
blueprint's manifest stays valid as it is), the recording's messages, and one end frame with
both manifests, the recording's offsets shifted by the length of the blueprint's messages.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from service.recording.xxh32 import xxh32

HEADER_BYTES = 12
_MESSAGE = struct.Struct("<QQ")
_FOOTER = struct.Struct("<QQI4s4sI")
_CRC_SEED = 7850921
_END, _SET_STORE_INFO, _ARROW_MSG, _ACTIVATION = 0, 1, 2, 3
_LEN, _VARINT = 2, 0  # protobuf wire types used here
_LZ4, _NO_COMPRESSION = 2, 1  # rerun.common.v1alpha1.Compression
#: Rerun's LZ4 is the raw block format (lz4_flex), the size kept beside it in the protobuf.
_LZ4_BLOCK = pa.Codec("lz4_raw")


class FormatError(ValueError):
    """Bytes that are not a single complete ``.rrd`` stream of the pinned rerun-sdk."""


@dataclass(frozen=True)
class Stream:
    """One complete ``.rrd`` stream, split in its three parts."""

    header: bytes
    messages: bytes
    """Every message before the end frame, headers included."""
    footer: bytes
    """The end frame's payload: an ``RrdFooter``."""

    @classmethod
    def parse(cls, data: bytes) -> Stream:
        """Split ``data``; :class:`FormatError` unless it is one stream with its footer."""
        if len(data) < HEADER_BYTES + _MESSAGE.size + _FOOTER.size or data[:4] != b"RRF2":
            raise FormatError("not an .rrd stream")
        at = HEADER_BYTES
        while at + _MESSAGE.size <= len(data):
            kind, length = _MESSAGE.unpack_from(data, at)
            if kind == _END:
                start, end = at + _MESSAGE.size, at + _MESSAGE.size + length
                footer = _FOOTER.unpack_from(data, end) if end + _FOOTER.size == len(data) else ()
                if footer[:2] != (start, length) or footer[3:] != (b"RRF2", b"FOOT", 1):
                    raise FormatError("the end frame is not followed by its stream footer")
                return cls(data[:HEADER_BYTES], data[HEADER_BYTES:at], data[start:end])
            at += _MESSAGE.size + length
        raise FormatError("no end frame: the stream was not finished")

    def with_recording_id(self, old: str, new: str) -> Stream:
        """The same stream with the store id's recording id ``old`` replaced by ``new``.

        Both are as long (the recording's own messages keep their offsets); every message and
        every manifest must belong to ``old``. Nothing else changes: the id is not part of the
        chunks' compressed Arrow data.
        """
        old_b, new_b = old.encode(), new.encode()
        if len(old_b) != len(new_b):
            raise ValueError("the recording ids must have the same length")
        messages = bytearray(self.messages)
        # The id sits at the same place in every message of a kind: found once per kind by
        # parsing, then checked at that place in each message before it is overwritten.
        where: dict[int, int] = {}
        at = 0
        while at < len(messages):
            kind, length = _MESSAGE.unpack_from(messages, at)
            payload = at + _MESSAGE.size
            rel = where.get(kind)
            if rel is None or messages[payload + rel : payload + rel + len(old_b)] != old_b:
                # SetStoreInfo: info (2) -> store_id (2) -> recording_id (2);
                # ArrowMsg: store_id (1) -> recording_id (2)
                path = (2, 2, 2) if kind == _SET_STORE_INFO else (1, 2)
                rel = _locate(messages, payload, payload + length, path, old_b) - payload
                where[kind] = rel
            messages[payload + rel : payload + rel + len(new_b)] = new_b
            at = payload + length
        footer = bytearray(self.footer)
        for _, start, end, _ in _fields(footer, 0, len(footer)):
            at = _locate(footer, start, end, (1, 2), old_b)  # RrdManifest.store_id.recording_id
            footer[at : at + len(new_b)] = new_b
        return Stream(self.header, bytes(messages), bytes(footer))

    def chunk_offsets(self) -> bytes:
        """The absolute offsets of the chunks' payloads, as the manifests list them (uint64)."""
        out = []
        at = 0
        while at < len(self.messages):
            kind, length = _MESSAGE.unpack_from(self.messages, at)
            if kind == _ARROW_MSG:
                out.append(HEADER_BYTES + at + _MESSAGE.size)
            at += _MESSAGE.size + length
        return np.array(out, dtype="<u8").tobytes()


def join(blueprint: Stream, recording: Stream) -> bytes:
    """One complete stream: the blueprint's messages, then the recording's, one footer."""
    if blueprint.header != recording.header:
        raise FormatError("the blueprint and the recording were encoded by different versions")
    shift = len(blueprint.messages)
    offsets = recording.chunk_offsets()
    shifted = b"".join(
        _field(1, _shift_manifest(recording.footer[start:end], shift, offsets))
        for _, start, end, _ in _fields(recording.footer, 0, len(recording.footer))
    )
    footer = blueprint.footer + shifted  # concatenated protobufs: the repeated field appends
    body_end = HEADER_BYTES + len(blueprint.messages) + len(recording.messages)
    start = body_end + _MESSAGE.size
    crc = int(xxh32(np.frombuffer(footer, dtype=np.uint8), _CRC_SEED))
    return b"".join(
        (
            recording.header,
            blueprint.messages,
            recording.messages,
            _MESSAGE.pack(_END, len(footer)),
            footer,
            _FOOTER.pack(start, len(footer), crc, b"RRF2", b"FOOT", 1),
        )
    )


# ============================================================================ manifests


def _shift_manifest(manifest: bytes, shift: int, offsets: bytes) -> bytes:
    """An ``RrdManifest`` with ``shift`` added to its ``chunk_byte_offset`` column.

    The Arrow IPC payload is decompressed, patched in place (its offset column's buffer) and
    compressed again; the other fields are copied byte for byte. ``offsets`` are the chunk
    offsets the manifest should hold (see :func:`_add_to_offsets`).
    """
    out = []
    for number, start, end, key in _fields(manifest, 0, len(manifest)):
        if number != 4:  # data: DataframePart
            out.append(manifest[key:end])
            continue
        part = {n: (s, e) for n, s, e, _ in _fields(manifest, start, end)}
        version = _varint(manifest, part[1][0])[0]
        compression = _varint(manifest, part[3][0])[0] if 3 in part else _NO_COMPRESSION
        raw = manifest[slice(*part[2])]
        if compression == _LZ4:
            size = _varint(manifest, part[4][0])[0]
            ipc = bytearray(
                pa.decompress(raw, decompressed_size=size, codec="lz4_raw", asbytes=True)
            )
        elif compression == _NO_COMPRESSION:
            ipc = bytearray(raw)
        else:
            raise FormatError(f"unknown manifest compression {compression}")
        _add_to_offsets(ipc, shift, offsets)
        payload = _LZ4_BLOCK.compress(ipc, asbytes=True)
        part_bytes = (
            _varint_field(1, version)
            + _field(2, payload)
            + _varint_field(3, _LZ4)
            + _varint_field(4, len(ipc))
        )
        out.append(_field(4, part_bytes))
    return b"".join(out)


def _add_to_offsets(ipc: bytearray, shift: int, offsets: bytes) -> None:
    """Add ``shift`` to every ``chunk_byte_offset`` of the IPC stream ``ipc``, in place.

    The column's buffer is the little-endian array ``offsets`` (a manifest lists its chunks in
    the order they were written): found by a byte search, which also checks it; when it is not
    found (it never was with rerun-sdk 0.41), pyarrow reads the stream to locate the column
    (~15x slower: it parses the whole schema).
    """
    at = ipc.find(offsets) if offsets else -1
    if at < 0 or ipc.find(offsets, at + 1) >= 0:
        at = _offsets_column(ipc, len(offsets) // 8)
    column = np.frombuffer(ipc, dtype=np.uint64, count=len(offsets) // 8, offset=at)
    column += np.uint64(shift)


def _offsets_column(ipc: bytearray, count: int) -> int:
    """Where the buffer of the ``chunk_byte_offset`` column of ``ipc`` (``count`` rows) is."""
    buffer = pa.py_buffer(ipc)
    batches = list(pa.ipc.open_stream(buffer))
    if len(batches) != 1:
        raise FormatError(f"a manifest of {len(batches)} record batches")
    column = batches[0].column("chunk_byte_offset")
    if column.type != pa.uint64() or column.null_count or len(column) != count:
        raise FormatError("unexpected chunk_byte_offset column in a manifest")
    at = column.buffers()[1].address - buffer.address + 8 * column.offset
    if not 0 <= at <= len(ipc) - 8 * count:  # pyarrow copied the buffer instead of mapping it
        raise FormatError("the manifest's offsets are not addressable in place")
    return at


# ============================================================================ protobuf


def _varint(buf: bytes | bytearray, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = buf[at]
        at += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, at


def _fields(buf: bytes | bytearray, start: int, end: int):
    """``(number, value_start, value_end, key_start)`` of each field of the message in
    ``buf[start:end]`` (varint values span their encoding)."""
    at = start
    while at < end:
        key_at = at
        key, at = _varint(buf, at)
        number, wire = key >> 3, key & 7
        if wire == _VARINT:
            value_at = at
            _, at = _varint(buf, at)
            yield number, value_at, at, key_at
        elif wire == _LEN:
            length, at = _varint(buf, at)
            yield number, at, at + length, key_at
            at += length
        elif wire in (1, 5):  # fixed64, fixed32
            size = 8 if wire == 1 else 4
            yield number, at, at + size, key_at
            at += size
        else:
            raise FormatError(f"unsupported protobuf wire type {wire}")


def _locate(buf: bytearray, start: int, end: int, path: tuple[int, ...], value: bytes) -> int:
    """Where the field at ``path`` (nested field numbers) of the message ``buf[start:end]``
    begins; :class:`FormatError` unless it holds ``value``."""
    for depth, number in enumerate(path):
        span = next(((s, e) for n, s, e, _ in _fields(buf, start, end) if n == number), None)
        if span is None:
            raise FormatError(f"no field {path[: depth + 1]} in a message")
        start, end = span
    if buf[start:end] != value:
        raise FormatError("a message belongs to another recording")
    return start


def _encode_varint(value: int) -> bytes:
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _field(number: int, payload: bytes) -> bytes:
    return _encode_varint(number << 3 | _LEN) + _encode_varint(len(payload)) + payload


def _varint_field(number: int, value: int) -> bytes:
    return _encode_varint(number << 3 | _VARINT) + _encode_varint(value)
