"""One long-lived Rerun stream that writes every recording of a renderer, one file at a time.

A ``rr.RecordingStream`` per recording costs two threads that are never freed until
``flush_and_cleanup_orphaned_recordings`` (NOTES.md), and creating and tearing one down was
~1 ms of a small recording (rerun-sdk 0.41). Here one stream lives as long as the renderer:
each recording goes to a fresh binary sink (``rr.binary_stream``), and attaching the next sink
finishes the previous one (its footer written), which gives one complete ``.rrd`` per
recording. The stream's recording id is :data:`PLACEHOLDER_ID`; :mod:`.rrd` puts the job's id
in its place (the same length, so no offset moves).

The drawings log through :class:`Recording`, which hands pre-built component batches
(:mod:`.components`) to the two native calls behind ``rr.log`` and ``rr.send_columns``
(``rerun_bindings.log_arrow_msg`` and ``send_arrow_chunk``, which those call after their
Python conversions). Everything here runs in one thread (the renderer's).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr

from service.recording.render import rrd
from service.recording.render.components import Components

APP_ID = "asrs-motion"
#: The recording id of the writer's stream, replaced by each job's id (32 hex digits too).
PLACEHOLDER_ID = "0" * 32
#: The one timeline: seconds from the start of the motion, as Rerun durations [ns].
TIMELINE = "t"


class Recording:
    """What a drawing writes into: the entities of one recording (paths without the id)."""

    def __init__(self, native: rr.bindings.PyRecordingStream) -> None:
        self._native = native

    def static(self, entity: str, *components: Components) -> None:
        """Log ``components`` (one or several batches, merged) on ``entity`` as static."""
        merged = (
            components[0]
            if len(components) == 1
            else {k: v for c in components for k, v in c.items()}
        )
        rr.bindings.log_arrow_msg(entity, merged, True, self._native)

    def columns(
        self, entity: str, t: np.ndarray, components: Components, style: Components | None = None
    ) -> None:
        """One row per sample of ``components`` (``*_column`` batches) at times ``t`` [s],
        after ``style`` (the entity's static batches: names, colours, sizes), if given.

        Putting the style on the first row of the data's own chunk instead (null after it; the
        viewer's latest-at carries it on, checked) was measured no cheaper with rerun-sdk 0.41:
        the null columns cost their offsets on every row. Each styled entity costs about
        0.1 ms of a recording, to log and to encode.
        """
        if style:
            self.static(entity, style)
        # the same conversion as ``rr.TimeColumn(TIMELINE, duration=t)``
        ns = (np.asarray(t, dtype=np.float64) * 1e9).astype("timedelta64[ns]")
        times = {TIMELINE: pa.array(ns, type=pa.duration("ns"))}
        rr.bindings.send_arrow_chunk(entity, times, components, self._native)


class Writer:
    """The long-lived stream and its current sink (see the module docstring)."""

    def __init__(self) -> None:
        self._stream = rr.RecordingStream(
            APP_ID, recording_id=PLACEHOLDER_ID, send_properties=False
        )
        self._stream.set_log_time_enabled(False)
        self._stream.set_log_tick_enabled(False)
        # The first sink of a stream gets its store info twice, every later one once: the
        # first file is dropped, so that every recording has the same layout.
        first = rr.binary_stream(self._stream)
        self._sink = rr.binary_stream(self._stream)
        first.read(flush=False)
        self.recording = Recording(self._stream.to_native())

    def begin(self, name: str) -> Recording:
        """Start a recording (the current sink is empty): its name in the viewer's list."""
        self._stream.send_recording_name(name)
        return self.recording

    def finish(self) -> rrd.Stream:
        """Close the current recording: its complete stream, with :data:`PLACEHOLDER_ID`."""
        self._stream.flush()
        sink, self._sink = self._sink, rr.binary_stream(self._stream)
        return rrd.Stream.parse(sink.read(flush=False) or b"")

    def close(self) -> None:
        """Disconnect the stream; the caller frees it (``flush_and_cleanup_orphaned_...``)."""
        self._stream.disconnect()
        self._sink.read(flush=False)  # the unused last sink: read, or Rerun warns at exit
