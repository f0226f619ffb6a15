"""The digital twin: one Rerun recording per request, drawn from its stored row (SPEC §9, §13).

A :class:`Renderer` turns a :class:`RenderJob` (the row's id, endpoint, time, and its request
and response as validated wire models) into the complete ``.rrd`` bytes of its recording:
``application_id`` :data:`APP_ID`, ``recording_id`` the request id. It knows nothing of HTTP,
queues or storage. One thread owns a renderer and everything Rerun in it (NOTES.md).

Every recording holds ``/request`` and ``/response`` (the bodies as Markdown JSON documents)
and ``/summary`` (the results in a table); ``/error`` when the endpoint's drawing raised (the
recording is still complete, on the documents-only layout). The drawings, one module per
endpoint, each ``draw(rec, job, ctx)``, are found through the endpoint registry
(``service.endpoints.ENDPOINTS[endpoint].render``): :mod:`.plan`, :mod:`.cycle_time`,
:mod:`.distance`, :mod:`.simulate`. Their module docstrings list their entities. No recording
logs view coordinates: every 3D view is rooted below ``/`` (``/space``, ``/distance``,
``/sim``, ``/warehouse``) and looks the same without them (checked with the viewer), and the
2D views (the /cycle-time rack face, a planar /simulate) turn their scene y-up themselves
(:mod:`.components2d`). A blueprint opens
the viewer on the endpoint's layout (:mod:`.layouts`).

How a recording is made (each step measured with rerun-sdk 0.41, see ``bench/bench_render.py``):

1. The drawing logs pre-built component batches (:mod:`.components`) into the renderer's one
   long-lived stream (:mod:`.writer`), whose recording id is a placeholder.
2. The stream's sink is switched: Rerun encodes the chunks and the footer of that file.
3. :mod:`.rrd` puts the job's id in place of the placeholder and joins the file with the
   layout's blueprint, encoded once per renderer, into one stream with one footer.

The same job renders to the same recording (the same stores, entities and values), but not to
the same bytes: rerun-sdk mints a chunk id and row ids (TUIDs: a timestamp and a counter) for
every chunk it encodes, the footer lists them, and each renderer saves its own blueprints
(view ids are random). Equal bytes would take at least building every chunk as an Arrow
batch with our own ids (``rerun.chunk.Chunk.from_record_batch``, 18 µs a chunk alone) and
rewriting the store info's row id: a sixth or more of a small recording's cost.
"""

from __future__ import annotations

import importlib
import logging
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import pydantic
import rerun as rr

from core.asrs.warehouse import Warehouse
from service.endpoints import ENDPOINTS
from service.recording.render import documents, layouts, rrd
from service.recording.render.writer import APP_ID, PLACEHOLDER_ID, Recording, Writer

__all__ = ["APP_ID", "RenderContext", "RenderJob", "Rendered", "Renderer", "cleanup"]

log = logging.getLogger("asrs_motion.recording")

_RECORDING_ID = re.compile(r"[0-9a-f]{32}")


@dataclass(frozen=True)
class RenderContext:
    """What the drawings need besides the job: the service's configuration."""

    warehouse: Warehouse
    """The configured warehouse (``Settings.warehouse_file``, or the demo): crane recordings."""


@dataclass(frozen=True)
class RenderJob:
    """One stored row to render."""

    id: str
    """32 lowercase hex digits: the request id, which is the recording id."""
    endpoint: str
    """A key of ``service.endpoints.ENDPOINTS`` ("plan", "cycle-time", "distance", "simulate")."""
    created_ns: int
    """[ns] since the epoch, UTC: when the request was received."""
    request: pydantic.BaseModel
    """``ENDPOINTS[endpoint].parse_request(raw)``."""
    response: pydantic.BaseModel
    """``ENDPOINTS[endpoint].parse_response(raw)`` (its recording fields are not shown)."""


@dataclass(frozen=True)
class Rendered:
    """A finished recording."""

    rrd: bytes
    """The complete ``.rrd`` file (footer included)."""
    visuals_error: str | None
    """Why the endpoint's drawing raised, if it did (the file has the documents and /error)."""


Drawing = Callable[[Recording, RenderJob, RenderContext], None]


def drawing(endpoint: str) -> Drawing | None:
    """The drawing the registry names for ``endpoint``; None for an endpoint it does not know."""
    entry = ENDPOINTS.get(endpoint)
    if entry is None:
        return None
    module, _, name = entry.render.partition(":")
    return getattr(importlib.import_module(module), name)


def cleanup() -> None:
    """Free disconnected Rerun streams (from the one thread that owns Rerun: concurrent calls
    deadlocked, NOTES.md)."""
    rr.bindings.flush_and_cleanup_orphaned_recordings()


class Renderer:
    """Renders jobs into ``.rrd`` bytes; one per thread, used from that thread only.

    It holds one Rerun stream (created at the first render) and the encoded layouts; call
    :meth:`close` when done. A failure of Rerun itself propagates, and the next render starts
    on a new stream.
    """

    def __init__(self, context: RenderContext) -> None:
        self.context = context
        self._writer: Writer | None = None
        self._layouts: dict[str, rrd.Stream] = {}

    def render(self, job: RenderJob) -> Rendered:
        """The complete recording of ``job``."""
        if not _RECORDING_ID.fullmatch(job.id):
            raise ValueError(f"a recording id is 32 lowercase hex digits, got {job.id!r}")
        writer = self._writer if self._writer is not None else Writer()
        self._writer = None  # until this recording is finished: a failure drops the stream
        try:
            rec = writer.begin(f"{job.endpoint} {job.id}")
            documents.log_documents(rec, job)
            layout, error = self._draw(rec, job)
            stream = writer.finish()
        except BaseException:
            writer.close()
            cleanup()
            raise
        self._writer = writer
        data = rrd.join(self._layout(layout), stream.with_recording_id(PLACEHOLDER_ID, job.id))
        return Rendered(data, error)

    def render_many(self, jobs: Sequence[RenderJob]) -> list[Rendered]:
        """The recordings of ``jobs``, in order: the same as :meth:`render` of each.

        One after the other on the one stream: Rerun encodes a file mostly in the thread that
        switches its sink, so two streams drawn and flushed in turn (one's flush overlapping
        the other's drawing) took the same CPU and wall time per recording, within the noise
        (2.2-2.6 ms for a small /plan); a process per core is what scales.
        """
        return [self.render(job) for job in jobs]

    def close(self) -> None:
        """Disconnect and free the stream (the renderer can still be used: it makes a new one)."""
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.close()
        cleanup()

    def _draw(self, rec: Recording, job: RenderJob) -> tuple[str, str | None]:
        """Draw the visuals of ``job``: the layout to open on, and the drawing's error."""
        draw = drawing(job.endpoint)
        if draw is None:
            return layouts.DOCUMENTS, None
        try:
            layout = layouts.key(job.endpoint, job.response, job.request)
            draw(rec, job, self.context)
        except Exception as exc:  # the visuals fail alone: the documents are written
            log.exception("visuals of %s recording %s failed", job.endpoint, job.id)
            error = f"{type(exc).__name__}: {exc}"
            documents.log_error(rec, error)
            return layouts.DOCUMENTS, error
        return layout, None

    def _layout(self, name: str) -> rrd.Stream:
        layout = self._layouts.get(name)
        if layout is None:
            layout = self._layouts[name] = layouts.encode(name)
            cleanup()  # the blueprint's own stream
        return layout
