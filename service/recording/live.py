"""Stream finished recordings to a running Rerun viewer (``ASRS_RERUN_URL``).

A render worker hands each file it wrote to a :class:`LiveLink`, which pipes it to a helper
process, ``python -m service.recording.live URL``; the helper (:class:`LiveViewer`) forwards
length-prefixed ``.rrd`` frames read from stdin to the viewer. A viewer that is not there costs
the worker nothing: the helper waits for it, not the worker.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import subprocess
import sys
import threading
import time

from service.recording.children import spawn

log = logging.getLogger("asrs_motion.recording")

#: Recordings queued for the helper; past it they are not streamed (the files are unaffected).
_LIVE_QUEUE = 32
#: [s] a helper that died is started again at most this often.
_LIVE_RESTART = 10.0
#: [s] at shutdown, how long the helper may take to flush to its viewer.
_LIVE_CLOSE = 3.0


class LiveLink:
    """A render worker's pipe to the live-view helper process (see :class:`LiveViewer`).

    ``send`` never blocks: recordings wait in a small queue for a sender thread and are
    dropped (for the live view only; the files are unaffected) when the helper lags. A helper
    that dies is restarted, at most every ``_LIVE_RESTART`` seconds.
    """

    def __init__(self, url: str) -> None:
        self.url = url
        self.queue: queue.Queue[bytes | None] = queue.Queue(maxsize=_LIVE_QUEUE)
        self.proc: subprocess.Popen | None = None
        self.started = 0.0
        self.dropped = 0
        self.deadline: float | None = None
        self.thread = threading.Thread(target=self._run, name="live-view-sender", daemon=True)
        self.thread.start()

    def send(self, rrd: bytes) -> None:
        try:
            self.queue.put_nowait(rrd)
        except queue.Full:
            self.dropped += 1
            if self.dropped in (1, 10, 100) or self.dropped % 1000 == 0:
                log.warning("live view is lagging: %d recordings not streamed", self.dropped)

    def _helper(self) -> subprocess.Popen | None:
        if self.proc is not None and self.proc.poll() is None:
            return self.proc
        if time.monotonic() - self.started < _LIVE_RESTART:
            return None
        self.started = time.monotonic()
        try:
            self.proc = spawn("service.recording.live", self.url)
        except OSError:
            log.exception("cannot start the live-view helper")
            self.proc = None
        return self.proc

    def _run(self) -> None:
        while True:
            rrd = self.queue.get()
            if rrd is None:
                break
            if self.deadline is not None and time.monotonic() > self.deadline:
                continue  # shutting down, out of time: the viewer will not get the rest
            proc = self._helper()
            if proc is None:
                continue
            try:
                proc.stdin.write(len(rrd).to_bytes(8, "little") + rrd)
                proc.stdin.flush()
            except (OSError, ValueError):
                log.warning("live-view helper exited; restarting it")
        if self.proc is not None:
            with contextlib.suppress(OSError, ValueError):
                self.proc.stdin.close()  # the helper flushes what it has and exits
            try:
                self.proc.wait(_LIVE_CLOSE)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)

    def close(self) -> None:
        """Deliver what is queued for at most ``_LIVE_CLOSE`` seconds, then stop the helper."""
        self.deadline = time.monotonic() + _LIVE_CLOSE
        while True:
            try:
                self.queue.put(None, timeout=1.0)
                break
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    self.queue.get_nowait()
        self.thread.join(_LIVE_CLOSE + 1.0)
        if self.thread.is_alive() and self.proc is not None:
            self.proc.kill()  # stuck writing to a helper that waits for its viewer
            self.thread.join(5.0)


class LiveViewer:
    """Stream finished recordings to a running Rerun viewer (``ASRS_RERUN_URL``).

    Runs in its own helper process (``python -m service.recording.live URL``, fed by a
    worker through a pipe, :class:`LiveLink`): a gRPC sink that cannot reach its viewer
    makes every flush in its process wait and then raise, and the worker must not
    wait for a viewer. One long-lived stream forwards each file's bytes (each recording keeps
    its own id in the viewer). When a flush fails, the stream is dropped (and what it buffered
    with it) and a new one is connected.
    """

    #: [s] how long a flush may wait for the viewer before the buffered data is dropped.
    FLUSH_TIMEOUT = 2.0

    def __init__(self, url: str) -> None:
        self.url = url
        self._rec = None  # an rr.RecordingStream once connected

    def _stream(self):
        import rerun as rr

        from service.recording.render import APP_ID

        if self._rec is None:
            rec = rr.RecordingStream(APP_ID, recording_id="live-forwarder", send_properties=False)
            rec.set_log_time_enabled(False)
            rec.set_log_tick_enabled(False)
            rec.connect_grpc(self.url)
            self._rec = rec
        return self._rec

    def send(self, rrd: bytes) -> bool:
        """Forward one recording; False (logged) when the viewer cannot take it."""
        try:
            rec = self._stream()
            rec.log_file_from_contents("recording.rrd", rrd)
            rec.flush(timeout_sec=self.FLUSH_TIMEOUT)
        except Exception as exc:
            log.warning("live view at %s: %s; dropping and reconnecting", self.url, exc)
            self.close()
            return False
        return True

    def close(self) -> None:
        rec, self._rec = self._rec, None
        if rec is not None:
            with contextlib.suppress(Exception):
                rec.disconnect()
            from service.recording.render import cleanup

            with contextlib.suppress(Exception):
                cleanup()


def _live_main(url: str) -> None:
    """``python -m service.recording.live URL``: forward length-prefixed .rrd frames read
    from stdin to the viewer at ``url``, until stdin closes."""
    viewer = LiveViewer(url)
    source = sys.stdin.buffer
    try:
        while True:
            head = source.read(8)
            if len(head) < 8:
                return
            data = source.read(int.from_bytes(head, "little"))
            viewer.send(data)
    finally:
        viewer.close()


if __name__ == "__main__":
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server stops it by closing stdin
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s live-view: %(message)s")
    _live_main(sys.argv[1])
