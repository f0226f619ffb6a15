"""Stream finished recordings to a running Rerun viewer (``ASRS_RERUN_URL``).

``python -m service.recording.live URL`` reads length-prefixed ``.rrd`` frames from stdin and
forwards them; a viewer that is not there costs the sender nothing.
"""

from __future__ import annotations

import contextlib
import logging
import sys

import rerun as rr

from service.recording.render import APP_ID, cleanup

log = logging.getLogger("asrs_motion.recording")


class LiveViewer:
    """Stream finished recordings to a running Rerun viewer (``ASRS_RERUN_URL``).

    Runs in its own helper process (``python -m service.recording.live URL``, fed by the
    writer through a pipe; see ``service.recorder.LiveLink``): a gRPC sink that cannot reach
    its viewer makes every flush in its process wait and then raise, and the writer must not
    wait for a viewer. One long-lived stream forwards each file's bytes (each recording keeps
    its own id in the viewer). When a flush fails, the stream is dropped (and what it buffered
    with it) and a new one is connected.
    """

    #: [s] how long a flush may wait for the viewer before the buffered data is dropped.
    FLUSH_TIMEOUT = 2.0

    def __init__(self, url: str) -> None:
        self.url = url
        self._rec: rr.RecordingStream | None = None

    def _stream(self) -> rr.RecordingStream:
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
