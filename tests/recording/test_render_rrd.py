"""The .rrd frames of ``service.recording.render.rrd``: parse, rename, join; checked by rerun-sdk.

Streams are written by the pinned rerun-sdk itself (a recording through the renderer's writer,
a blueprint saved by ``rrb.Blueprint.save``), and every joined file is read back with
``tests/recording/rrd.py``.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from service.recording.render import cleanup, components, layouts
from service.recording.render import rrd as frames
from service.recording.render.writer import PLACEHOLDER_ID, Writer
from service.recording.xxh32 import xxh32
from tests.recording import rrd

RID = "0123456789abcdef0123456789abcdef"


@pytest.fixture(scope="module")
def recording() -> frames.Stream:
    """A small recording of the writer (placeholder id): two static entities and a series."""
    writer = Writer()
    try:
        rec = writer.begin("frames")
        rec.static("request", components.text_document("# the request"))
        rec.static("plan/position", components.series_lines(["axis 0 [m]"], [(1, 2, 3)]))
        t = np.linspace(0.0, 1.0, 11)
        rec.columns("plan/position", t, components.scalars_column(t[:, None] ** 2))
        return writer.finish()
    finally:
        writer.close()
        cleanup()


@pytest.fixture(scope="module")
def blueprint() -> frames.Stream:
    stream = layouts.encode("plan")
    cleanup()
    return stream


def written(data: bytes, tmp_path, name: str = "joined.rrd") -> rrd.Recording:
    path = tmp_path / name
    path.write_bytes(data)
    return rrd.read(path)


def test_a_joined_file_holds_both_stores_with_one_footer(recording, blueprint, tmp_path):
    data = frames.join(blueprint, recording.with_recording_id(PLACEHOLDER_ID, RID))
    rec = written(data, tmp_path)
    assert rec.complete and rec.blueprints == 1
    assert rec.application_id == "asrs-motion" and rec.recording_id == RID
    assert rec.entities == {"/request", "/plan/position", "/__properties"}
    _, v = rec.scalars("/plan/position")
    assert np.array_equal(v[:, 0], np.linspace(0.0, 1.0, 11) ** 2)
    joined = frames.Stream.parse(data)
    renamed = recording.with_recording_id(PLACEHOLDER_ID, RID)
    assert joined.messages == blueprint.messages + renamed.messages  # blueprint first, as is


def test_the_manifests_point_at_every_chunk_of_the_joined_file(recording, blueprint):
    data = frames.join(blueprint, recording)
    joined = frames.Stream.parse(data)
    listed = []
    for _, start, end, _ in frames._fields(joined.footer, 0, len(joined.footer)):
        listed.extend(_manifest_offsets(joined.footer[start:end]))
    expected = np.frombuffer(joined.chunk_offsets(), dtype="<u8").tolist()
    assert sorted(listed) == expected
    for at in expected:  # each offset is where an ArrowMsg's payload starts
        kind, _ = frames._MESSAGE.unpack_from(data, at - frames._MESSAGE.size)
        assert kind == frames._ARROW_MSG


def _manifest_ipc(manifest: bytes) -> bytearray:
    """The decompressed Arrow IPC stream of an ``RrdManifest``'s ``data`` field."""
    part = next((s, e) for n, s, e, _ in frames._fields(manifest, 0, len(manifest)) if n == 4)
    fields = {n: (s, e) for n, s, e, _ in frames._fields(manifest, *part)}
    size = frames._varint(manifest, fields[4][0])[0]
    raw = manifest[slice(*fields[2])]
    return bytearray(pa.decompress(raw, decompressed_size=size, codec="lz4_raw", asbytes=True))


def _manifest_offsets(manifest: bytes) -> list[int]:
    (batch,) = list(pa.ipc.open_stream(pa.py_buffer(_manifest_ipc(manifest))))
    return batch.column("chunk_byte_offset").to_pylist()


def test_the_offsets_are_found_by_pyarrow_when_the_byte_search_fails(recording):
    """Both ways of locating ``chunk_byte_offset`` patch the same column."""
    footer = recording.footer
    (manifest,) = [footer[s:e] for _, s, e, _ in frames._fields(footer, 0, len(footer))]
    offsets = recording.chunk_offsets()
    by_search, by_pyarrow = _manifest_ipc(manifest), _manifest_ipc(manifest)
    assert by_search.find(offsets) >= 0  # the fast path is the one taken
    frames._add_to_offsets(by_search, 1000, offsets)
    frames._add_to_offsets(by_pyarrow, 1000, b"\xff" * len(offsets))  # not there: pyarrow
    assert by_search == by_pyarrow
    (batch,) = list(pa.ipc.open_stream(pa.py_buffer(by_pyarrow)))
    want = np.frombuffer(offsets, dtype="<u8") + 1000
    assert batch.column("chunk_byte_offset").to_pylist() == want.tolist()


def test_the_recording_id_is_replaced_everywhere_and_only_there(recording):
    renamed = recording.with_recording_id(PLACEHOLDER_ID, RID)
    assert PLACEHOLDER_ID.encode() not in renamed.messages + renamed.footer
    assert renamed.messages.count(RID.encode()) == recording.messages.count(PLACEHOLDER_ID.encode())
    assert len(renamed.messages) == len(recording.messages)
    with pytest.raises(frames.FormatError, match="another recording"):
        renamed.with_recording_id(PLACEHOLDER_ID, RID)  # it is no longer there
    with pytest.raises(ValueError, match="same length"):
        recording.with_recording_id(PLACEHOLDER_ID, "short")


@pytest.mark.parametrize("cut", [1, 20, 40, 100])
def test_a_stream_cut_short_is_refused(recording, blueprint, cut):
    data = frames.join(blueprint, recording)
    with pytest.raises(frames.FormatError):
        frames.Stream.parse(data[:-cut])
    with pytest.raises(frames.FormatError):
        frames.Stream.parse(b"not an rrd stream at all, not even close to one" * 2)


def test_streams_of_two_encoder_versions_are_not_joined(recording, blueprint):
    other = frames.Stream(
        b"RRF2\x00\x2a\x00\x00\x01\x02\x00\x00", recording.messages, recording.footer
    )
    with pytest.raises(frames.FormatError, match="versions"):
        frames.join(blueprint, other)


@pytest.mark.parametrize(
    ("data", "seed", "digest"),
    [  # reference values of XXH32 (xxHash's own test vectors)
        (b"", 0, 0x02CC5D05),
        (b"a", 0, 0x550D7456),
        (b"abc", 0, 0x32D153FF),
        (b"Nobody inspects the spammish repetition", 0, 0xE2293B2F),
    ],
)
def test_xxh32_known_values(data, seed, digest):
    assert int(xxh32(np.frombuffer(data, dtype=np.uint8), seed)) == digest
