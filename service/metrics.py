"""Prometheus metrics of one app: requests, latency, and what the recorder did (SPEC §10).

Each :class:`Metrics` owns its own ``CollectorRegistry``, so tests can build many apps in one
process without "duplicated timeseries" errors. One worker process is assumed: several uvicorn
workers would need prometheus_client's multiprocess mode (NOTES.md).
"""

from __future__ import annotations

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)

#: [s] request latency buckets: sub-millisecond health checks up to 10 s scene queries.
_LATENCY_BUCKETS = (
    0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0,
)  # fmt: skip
#: [s] time to render one recording in the writer (typically 3-10 ms; big scenes longer).
_RENDER_BUCKETS = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 5.0, 30.0)


class Metrics:
    """The service's Prometheus collectors, in a registry of their own.

    Attributes are the collectors themselves (``metrics.recordings_written.inc()``); the
    request middleware calls :meth:`observe_request`, ``/metrics`` serves :meth:`render`.
    """

    def __init__(self) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        r = self.registry
        self.requests = Counter(
            "asrs_http_requests",
            "HTTP requests answered, by method, route template and status code.",
            ["method", "route", "status"],
            registry=r,
        )
        self.request_latency = Histogram(
            "asrs_http_request_duration_seconds",
            "Time from the first byte in to the response sent, by method and route template.",
            ["method", "route"],
            buckets=_LATENCY_BUCKETS,
            registry=r,
        )
        self.recordings_kept = Counter(
            "asrs_recordings_kept",
            "Requests whose recording was accepted (spool entry fsynced; the .rrd will exist).",
            ["endpoint"],
            registry=r,
        )
        self.recordings_written = Counter(
            "asrs_recordings_written",
            "Recordings rendered and saved as complete .rrd files.",
            ["endpoint"],
            registry=r,
        )
        self.recordings_dropped = Counter(
            "asrs_recordings_dropped",
            "Requests answered with recording 'dropped': the spool was over its cap.",
            ["endpoint"],
            registry=r,
        )
        self.recordings_failed = Counter(
            "asrs_recordings_failed",
            "Recordings not kept because of a fault: 'spool' (append or fsync failed), "
            "'recorder' (writer faulted, request refused), 'render' (given up after retries).",
            ["endpoint", "stage"],
            registry=r,
        )
        self.recording_render_errors = Counter(
            "asrs_recording_render_errors",
            "Endpoint visuals that raised; the recording was saved with request and response "
            "documents only.",
            ["endpoint"],
            registry=r,
        )
        self.recording_bytes = Counter(
            "asrs_recording_bytes",
            "Bytes of .rrd files written.",
            registry=r,
        )
        self.recording_render_seconds = Histogram(
            "asrs_recording_render_seconds",
            "Writer time per recording: render with Rerun, write, fsync, rename.",
            buckets=_RENDER_BUCKETS,
            registry=r,
        )
        self.recordings_removed = Counter(
            "asrs_recordings_removed",
            "Recordings deleted by retention, by reason ('age' or 'bytes').",
            ["reason"],
            registry=r,
        )
        self.recording_backlog = Gauge(
            "asrs_recording_backlog",
            "Spool entries waiting for the writer.",
            registry=r,
        )
        self.spool_bytes = Gauge(
            "asrs_recording_spool_bytes",
            "Bytes in the recording spool on disk.",
            registry=r,
        )
        self.stored_bytes = Gauge(
            "asrs_recordings_stored_bytes",
            "Total size of the kept .rrd files (what retention bounds).",
            registry=r,
        )
        self.recorder_healthy = Gauge(
            "asrs_recorder_healthy",
            "1 when the recorder can accept recordings, 0 when faulted or disabled.",
            registry=r,
        )

    def observe_request(self, method: str, route: str, status: int, seconds: float) -> None:
        """Count one answered request; ``route`` is the route template, never the raw path."""
        self.requests.labels(method, route, str(status)).inc()
        self.request_latency.labels(method, route).observe(seconds)

    def render(self) -> tuple[bytes, str]:
        """The Prometheus text exposition and its content type."""
        return generate_latest(self.registry), CONTENT_TYPE_LATEST
