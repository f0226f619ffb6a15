"""The spool's fsync helper: a small process that makes spool lines durable in parallel.

A recorded request's intent line (its body) is written by the request thread when the body
arrives, and must be fsynced before the answer (SPEC §9). Done in the request thread, the
``fdatasync`` (0.4-0.7 ms on a virtual disk) adds to every request. A thread of the server cannot
do it meanwhile: it needs the GIL to call ``fdatasync``, and the request thread holds the GIL
while FastAPI validates and the route computes. So a helper process does it: the recorder writes
the line, sends ``(segment number, token)`` down a pipe, the request goes on, and at the end it
waits until the helper reports that token durable (``service.recorder._FsyncLink``).

``fdatasync`` on any descriptor of a file flushes that file's dirty pages, whoever wrote them,
so the helper opens the segment itself (read-only). It coalesces what it reads at once: one
``fdatasync`` per segment covers every token sent before it. Replies are ``(token, ok)``: every
token up to ``token`` is durable when ``ok``; when not (the disk failed), the recorder syncs
itself and gets the error. If the helper dies, the recorder syncs itself from then on.

Run by :class:`service.recorder.Recorder` as ``python -m service.spool_sync RFD WFD SPOOL_DIR``;
it imports nothing but the standard library and exits when its pipe closes.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import struct
import sys
from collections import OrderedDict

REQUEST = struct.Struct("<QQ")  # segment number, token
REPLY = struct.Struct("<Q?")  # highest token covered, all fsyncs succeeded
#: Segment files kept open (the active one and a few retired ones still being finished).
_OPEN_FILES = 4


def serve(rfd: int, wfd: int, spool_dir: str) -> None:
    """Fsync what is asked, reply, until the request pipe closes or an fsync fails.

    Replies are cumulative, so one that cannot be written now (nobody has read the earlier
    ones: requests that were withdrawn never wait) is replaced by the next: the helper never
    blocks on its replies and always goes on reading requests. At the first failed fsync it
    says so (if it can) and exits: it vouches for nothing after an I/O error.
    """
    os.set_blocking(wfd, False)
    files: OrderedDict[int, int] = OrderedDict()
    pending = b""
    unsent = b""
    while True:
        try:
            readable, writable, _ = select.select([rfd], [wfd] if unsent else [], [])
        except InterruptedError:
            continue
        if writable and unsent:
            unsent = _send(wfd, unsent)
        if not readable:
            continue
        try:
            data = os.read(rfd, 64 * 1024)
        except InterruptedError:
            continue
        if not data:
            return
        pending += data
        usable = len(pending) - len(pending) % REQUEST.size
        records = [REQUEST.unpack_from(pending, k) for k in range(0, usable, REQUEST.size)]
        pending = pending[usable:]
        if not records:
            continue
        ok = True
        for segment in dict.fromkeys(number for number, _ in records):
            fd = files.pop(segment, None)
            try:
                if fd is None:
                    fd = os.open(os.path.join(spool_dir, f"{segment:012d}.jsonl"), os.O_RDONLY)
                os.fdatasync(fd)
                if os.fstat(fd).st_nlink == 0:  # a deleted (retired, rendered) segment
                    os.close(fd)
                    fd = None
            except FileNotFoundError:
                fd = None  # compacted away: its entries are rendered, nothing left to sync
            except OSError:
                ok = False
                break
            if fd is not None:
                files[segment] = fd
                while len(files) > _OPEN_FILES:
                    os.close(files.popitem(last=False)[1])
        unsent = _send(wfd, REPLY.pack(max(token for _, token in records), ok))
        if not ok:
            return


def _send(wfd: int, reply: bytes) -> bytes:
    """Write one reply without blocking; what is left to send (the reply, or nothing)."""
    try:
        os.write(wfd, reply)  # shorter than PIPE_BUF: written whole or not at all
    except BlockingIOError:
        return reply
    return b""


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the recorder stops it by closing the pipe
    with contextlib.suppress(BrokenPipeError, KeyboardInterrupt):
        serve(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3])
