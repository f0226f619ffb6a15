"""Prometheus metrics: requests, latency, the record of requests and its renders (SPEC §10, §13).

Three sources, one exposition at ``/metrics``:

- :class:`Metrics`, the serving process's counters (requests, latency, recordings kept, dropped
  and failed on the request path, retention), in a registry of its own (tests build many apps
  in one process);
- :class:`RenderMetrics`, the render workers' counters (written, bytes, render time, drawings
  that raised, rows given up). Workers are other processes: they write their values into
  prometheus_client's multiprocess files (``PROMETHEUS_MULTIPROC_DIR``, set by whoever starts
  them) and the service reads those files back at each scrape;
- the store itself (:class:`StoreCollector`): rows per state, the backlog, the stored bytes and
  the live render workers, queried at each scrape, so every replica reports the same totals.

With several uvicorn workers (``ASRS_WORKERS``), ``python -m service.serve`` sets
``PROMETHEUS_MULTIPROC_DIR`` for all of them: each process's counters go to the files, and any
worker's ``/metrics`` adds them all up (prometheus_client's multiprocess mode).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import Any

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Histogram,
    generate_latest,
)
from prometheus_client.core import GaugeMetricFamily
from prometheus_client.multiprocess import MultiProcessCollector

MULTIPROC_ENV = "PROMETHEUS_MULTIPROC_DIR"

#: [s] request latency buckets: sub-millisecond health checks up to 10 s scene queries.
_LATENCY_BUCKETS = (
    0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0,
)  # fmt: skip
#: [s] time to draw one recording (typically 1-10 ms; big scenes longer).
_RENDER_BUCKETS = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 5.0, 30.0)


def multiprocess() -> bool:
    """True when this process's counters go to multiprocess files (several workers)."""
    return bool(os.environ.get(MULTIPROC_ENV))


class Metrics:
    """The serving process's collectors (attributes are the collectors themselves)."""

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
        self.interpreted = Counter(
            "asrs_requests_interpreted",
            "Requests computed by the kernels' Python source in a helper process while numba "
            "compiled them (a start with a stale or empty cache: service.interpreter).",
            ["endpoint"],
            registry=r,
        )
        self.recordings_kept = Counter(
            "asrs_recordings_kept",
            "Requests whose row was committed before the answer (the .rrd will exist).",
            ["endpoint"],
            registry=r,
        )
        self.recordings_dropped = Counter(
            "asrs_recordings_dropped",
            "Requests answered with recording 'dropped': pending rows over their cap.",
            ["endpoint"],
            registry=r,
        )
        self.recordings_failed = Counter(
            "asrs_recordings_failed",
            "Requests answered with recording 'failed', by stage: 'store' (the commit failed), "
            "'recorder' (the store was faulted: not tried).",
            ["endpoint", "stage"],
            registry=r,
        )
        self.recordings_on_demand = Counter(
            "asrs_recordings_rendered_on_demand",
            "Pending recordings drawn by the serving process because they were fetched.",
            ["endpoint"],
            registry=r,
        )
        self.recordings_opted_out = Counter(
            "asrs_recordings_opted_out",
            "Requests answered without a recording because the client sent X-Record: false.",
            ["endpoint"],
            registry=r,
        )
        self.recordings_removed = Counter(
            "asrs_recordings_removed",
            "Recordings deleted by retention, by reason ('age' or 'bytes').",
            ["reason"],
            registry=r,
        )
        self.exposed = self.registry
        if multiprocess():  # every process's files, this one's included
            self.exposed = CollectorRegistry(auto_describe=True)
            MultiProcessCollector(self.exposed)

    def read_children(self, path: str) -> None:
        """Also expose the multiprocess files of this process's render workers in ``path``."""
        if not multiprocess():
            MultiProcessCollector(self.registry, path=path)

    def add_collector(self, collector: Any) -> None:
        """Also expose ``collector`` (e.g. the store's gauges)."""
        self.exposed.register(collector)

    def observe_request(self, method: str, route: str, status: int, seconds: float) -> None:
        """Count one answered request; ``route`` is the route template, never the raw path."""
        self.requests.labels(method, route, str(status)).inc()
        self.request_latency.labels(method, route).observe(seconds)

    def render(self) -> tuple[bytes, str]:
        """The Prometheus text exposition and its content type."""
        return generate_latest(self.exposed), CONTENT_TYPE_LATEST


class RenderMetrics:
    """A render worker's collectors; in a worker process they write multiprocess files."""

    def __init__(self, registry: CollectorRegistry | None = None) -> None:
        r = registry or CollectorRegistry(auto_describe=True)
        self.registry = r
        self.written = Counter(
            "asrs_recordings_written",
            "Recordings drawn and kept as complete .rrd files.",
            ["endpoint"],
            registry=r,
        )
        self.bytes = Counter("asrs_recording_bytes", "Bytes of .rrd files kept.", registry=r)
        self.seconds = Histogram(
            "asrs_recording_render_seconds",
            "Time to draw one recording (a batch's time shared by its rows).",
            buckets=_RENDER_BUCKETS,
            registry=r,
        )
        self.render_errors = Counter(
            "asrs_recording_render_errors",
            "Endpoint drawings that raised; the recording was kept with the request and "
            "response documents and an Error document.",
            ["endpoint"],
            registry=r,
        )
        self.given_up = Counter(
            "asrs_recordings_given_up",
            "Rows whose recording could not be drawn after every attempt ('failed').",
            ["endpoint"],
            registry=r,
        )

    @classmethod
    def for_worker(cls) -> RenderMetrics | None:
        """A worker's metrics when someone reads its multiprocess files; else none."""
        return cls() if multiprocess() else None

    def rendered(self, endpoint: str, size: int, seconds: float, error: str | None) -> None:
        self.written.labels(endpoint).inc()
        self.bytes.inc(size)
        self.seconds.observe(seconds)
        if error is not None:
            self.render_errors.labels(endpoint).inc()


class StoreCollector:
    """Gauges read from the store at each scrape (the same on every replica)."""

    def __init__(self, read: Callable[[], dict[str, Any] | None]) -> None:
        self.read = read

    def describe(self) -> list:
        return []

    def collect(self) -> Iterator[GaugeMetricFamily]:
        state = self.read()
        healthy = GaugeMetricFamily(
            "asrs_recorder_healthy", "1 when requests are recorded (store writable), else 0."
        )
        healthy.add_metric([], 1.0 if state is not None and state.get("healthy") else 0.0)
        yield healthy
        if state is None or "stats" not in state:
            return
        stats = state["stats"]
        rows = GaugeMetricFamily(
            "asrs_recordings", "Rows in the store, by state.", labels=["state"]
        )
        for name in ("pending", "kept", "failed"):
            rows.add_metric([name], stats.get(name, 0))
        yield rows
        yield GaugeMetricFamily(
            "asrs_recording_backlog", "Rows waiting to be drawn.", value=stats.get("pending", 0)
        )
        yield GaugeMetricFamily(
            "asrs_recordings_stored_bytes",
            "Total size of the kept .rrd files (what retention bounds).",
            value=stats.get("stored_bytes", 0),
        )
        yield GaugeMetricFamily(
            "asrs_render_workers",
            "Render workers that said they were alive in the last few seconds (all replicas).",
            value=len(state.get("workers", ())),
        )
