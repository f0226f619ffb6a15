"""``asrs-motion``: the operator's command (installed with the distribution's server extra).

::

    asrs-motion serve [--host H] [--port P] [--workers N]   # what `make serve` runs
    asrs-motion render-worker [--drain]                      # a standalone render worker
    asrs-motion export [--since T] [--until T] [--endpoint E] [--limit N] DIR
    asrs-motion check                                        # what is wrong with this setup?

Every command reads the same ``ASRS_*`` settings as the service. ``export`` writes the
recordings of the matching rows (newest first) to ``DIR/<id>.rrd``, drawing those not drawn
yet. ``check`` prints the configuration (secrets masked), the store (reachable, writable, rows
per state, render workers seen alive), the warehouse and the compiled kernels, and exits 1 when
any of them is broken: the first thing to run when a deployment misbehaves.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path


def _serve(args: argparse.Namespace) -> int:
    from service import serve

    given = {"host": args.host, "port": args.port, "workers": args.workers}
    return serve.main([f"--{k}={v}" for k, v in given.items() if v is not None])


def _render_worker(args: argparse.Namespace) -> int:
    from service.recording import worker

    return worker.main(["--drain"] if args.drain else [])


def _ns(text: str | None, field: str) -> int | None:
    if text is None:
        return None
    try:
        when = datetime.fromisoformat(text)
    except ValueError as exc:
        raise SystemExit(f"--{field} {text!r} is not an ISO 8601 date-time: {exc}") from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return (when - datetime(1970, 1, 1, tzinfo=UTC)) // timedelta(microseconds=1) * 1000


def _export(args: argparse.Namespace) -> int:
    from service.recording.rows import StoreError
    from service.recording.store import open_store
    from service.recording.worker import Worker
    from service.settings import Settings

    settings = Settings()
    target = Path(args.dir)
    target.mkdir(parents=True, exist_ok=True)
    try:
        store = open_store(settings)
    except StoreError as exc:
        print(f"cannot open the store: {exc}", file=sys.stderr)
        return 1
    worker = Worker(settings, store=store)
    written = 0
    try:
        filters = {"endpoint": args.endpoint, "since_ns": _ns(args.since, "since"),
                   "until_ns": _ns(args.until, "until")}  # fmt: skip
        cursor = None
        while written < args.limit:
            rows, _, cursor = store.page(**filters, limit=min(500, args.limit), cursor=cursor)
            for row in rows[: args.limit - written]:
                data = store.rrd(row) if row.state == "kept" else None
                if data is None and row.state != "failed":
                    data = worker.render_now(row.id) if row.state == "pending" else None
                    data = data if data is not None else worker.redraw(row.id)
                if data is None:
                    print(f"{row.id}: not exported ({row.state}: {row.error})", file=sys.stderr)
                    continue
                path = target / f"{row.id}.rrd"
                path.write_bytes(data if isinstance(data, bytes) else data.read_bytes())
                written += 1
            if cursor is None:
                break
    finally:
        worker.close()
        store.close()
    print(f"{written} recordings written to {target}")
    return 0


def _check(args: argparse.Namespace) -> int:
    """Each line: ``ok`` or ``FAIL``, what, and the detail; exit 1 if any failed."""
    failed = False

    def line(ok: bool, what: str, detail: str) -> None:
        nonlocal failed
        failed |= not ok
        print(f"{'ok  ' if ok else 'FAIL'}  {what}: {detail}")

    try:
        from service.settings import Settings

        settings = Settings()
    except Exception as exc:
        line(False, "settings", f"{type(exc).__name__}: {exc}")
        return 1
    shown = settings.model_dump(mode="json")
    for secret in ("api_key",):
        if shown.get(secret):
            shown[secret] = "***"
    if shown.get("database_url"):
        from service.recording.postgres import _redact

        shown["database_url"] = _redact(shown["database_url"])
    line(True, "settings", ", ".join(f"{k}={v}" for k, v in sorted(shown.items())))
    _check_store(settings, line)
    _check_warehouse(settings, line)
    _check_kernels(line)
    return 1 if failed else 0


def _check_store(settings, line: Callable[[bool, str, str], None]) -> None:
    from service.recording.rows import StoreError
    from service.recording.store import open_store

    if not settings.recording_enabled:
        line(True, "store", "recording disabled (ASRS_RECORDING_ENABLED=false)")
        return
    try:
        store = open_store(settings)
    except StoreError as exc:
        line(False, "store", f"cannot open it: {exc}")
        return
    try:
        store.probe()
        stats = store.stats()
        workers = store.workers(within_seconds=10)
    except StoreError as exc:
        line(False, "store", f"{store.url} does not take writes: {exc}")
        return
    finally:
        store.close()
    line(True, "store", f"{store.url}, writable; rows: {stats['pending']} pending, "
                        f"{stats['kept']} kept, {stats['failed']} failed, "
                        f"{stats['stored_bytes']} bytes kept")  # fmt: skip
    alive = f"{len(workers)} seen in the last 10 s" + (
        f" ({', '.join(workers)})" if workers else ""
    )
    line(bool(workers) or stats["pending"] == 0, "render workers",
         alive + ("" if workers or stats["pending"] == 0 else
                  f"; {stats['pending']} rows wait and nothing draws them"))  # fmt: skip


def _check_warehouse(settings, line: Callable[[bool, str, str], None]) -> None:
    try:
        from service.warehouse import load_warehouse

        w = load_warehouse(settings.warehouse_file)
    except Exception as exc:
        line(False, "warehouse", f"{settings.warehouse_file}: {type(exc).__name__}: {exc}")
        return
    source = settings.warehouse_file or "the built-in demo"
    line(True, "warehouse", f"{source}: rack {w.length:g} x {w.height:g} m")


def _check_kernels(line: Callable[[bool, str, str], None]) -> None:
    started = time.perf_counter()
    try:
        from core.geometry.warmup import warmup

        warmup()
    except Exception as exc:
        line(False, "GJK kernels", f"{type(exc).__name__}: {exc}")
        return
    seconds = time.perf_counter() - started
    cached = "loaded from numba's cache" if seconds < 10 else "compiled (no usable cache)"
    line(True, "GJK kernels", f"{cached} in {seconds:.1f} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="asrs-motion", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="serve HTTP (what `make serve` runs)")
    serve.add_argument("--host")
    serve.add_argument("--port", type=int)
    serve.add_argument("--workers", type=int, help="uvicorn workers (ASRS_WORKERS)")
    serve.set_defaults(run=_serve)
    worker = sub.add_parser("render-worker", help="draw pending recordings, standalone")
    worker.add_argument("--drain", action="store_true", help="draw what is pending, then exit")
    worker.set_defaults(run=_render_worker)
    export = sub.add_parser("export", help="write recordings to a folder as <id>.rrd")
    export.add_argument("dir")
    export.add_argument("--since", help="created at or after (ISO 8601, UTC without offset)")
    export.add_argument("--until", help="created before (ISO 8601)")
    export.add_argument("--endpoint", help="only this endpoint, e.g. plan")
    export.add_argument("--limit", type=int, default=10**9, help="at most this many (newest)")
    export.set_defaults(run=_export)
    check = sub.add_parser("check", help="check the configuration, the store and the kernels")
    check.set_defaults(run=_check)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
