"""``/ui``: the operator's page: recent requests, filters, and each recording in the Rerun web
viewer shipped with rerun-sdk, all served by the service itself (no internet, no build step).

The page is server-rendered HTML (every value escaped) with a few lines of JavaScript to build
the viewer's link from the page's own origin. With ``ASRS_API_KEY`` set, the request middleware
admits ``/ui`` with the key in the ``asrs_key`` cookie (set by the login form, HttpOnly,
SameSite=Strict: never in a URL); the viewer's requests for ``/recordings/{id}`` carry it too.
"""

from __future__ import annotations

import hmac
import html
import re
import urllib.parse
from pathlib import Path
from typing import Annotated, Any

import orjson
from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool

from service.deps import RecorderDep
from service.endpoints import ENDPOINTS
from service.recording.rows import Row, StoreError, iso_utc
from service.routes.recordings import TIME_PATTERN, _BadTime, _ns

router = APIRouter(include_in_schema=False)

#: The viewer talks to this service only: the browser refuses its calls elsewhere (its update
#: check, its usage statistics, its examples' list), so it works the same without internet and
#: tells nobody what is opened.
VIEWER_POLICY = (
    "default-src 'self'; script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; "
    "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self'; "
    "worker-src 'self' blob:; font-src 'self' data:"
)

COOKIE = "asrs_key"
PAGE = 100
#: responses larger than this are listed without their key figures (not parsed for a page)
SUMMARY_MAX_BYTES = 1_000_000
_STYLE = """
body { font: 14px system-ui, sans-serif; margin: 1.5em; color: #1d2327; }
h1 { font-size: 1.3em; } table { border-collapse: collapse; width: 100%; }
th, td { text-align: left; padding: .3em .6em; border-bottom: 1px solid #dde1e4; }
th { background: #f2f4f5; } td.num { font-variant-numeric: tabular-nums; }
form.filters { margin: 1em 0; display: flex; gap: .8em; align-items: end; flex-wrap: wrap; }
label { display: flex; flex-direction: column; font-size: .85em; color: #50575e; }
.state-failed { color: #b32d2e; } .state-pending { color: #996800; } .muted { color: #8c8f94; }
"""


def _figures(endpoint: str, body: dict[str, Any]) -> str:
    """The key figures of one response, in words."""
    g = "{:.4g}".format
    if endpoint == "plan":
        axes = len(body.get("axis_durations") or ())
        return f"duration {g(body['duration'])} s, {axes} axes"
    if endpoint == "cycle-time":
        return f"single {g(body['single_command'])} s, dual {g(body['dual_command'])} s"
    if endpoint == "distance":
        if "results" in body:
            return f"scene: nearest #{body['nearest']} at {g(body['min_distance'])} m"
        if body.get("colliding"):
            return f"colliding, depth {g(body['penetration_depth'])} m"
        return f"distance {g(body['distance'])} m"
    if endpoint == "simulate":
        return "reached the goal" if body.get("reached") else f"stopped: {body.get('reason')}"
    return ""


def _summaries(recorder: Any, rows: list[Row]) -> dict[str, str]:
    bodies = recorder.store.responses([r.id for r in rows], SUMMARY_MAX_BYTES)
    out = {}
    for row in rows:
        raw = bodies.get(row.id)
        try:
            out[row.id] = _figures(row.endpoint, orjson.loads(raw)) if raw else ""
        except (ValueError, KeyError, TypeError):
            out[row.id] = ""
    return out


def _page(title: str, body: str) -> HTMLResponse:
    return HTMLResponse(
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{_STYLE}</style></head><body>{body}</body></html>"
    )


def _login(message: str = "") -> HTMLResponse:
    note = f"<p class='state-failed'>{html.escape(message)}</p>" if message else ""
    return _page(
        "asrs-motion: sign in",
        "<h1>asrs-motion</h1><p>This service needs its API key.</p>"
        f"{note}<form method='post' action='/ui/login'><label>API key"
        "<input type='password' name='key' autofocus></label> "
        "<button type='submit'>Sign in</button></form>",
    )


@router.get("/ui/login")
def login_form() -> HTMLResponse:
    return _login()


@router.post("/ui/login")
async def login(request: Request) -> Response:
    """Take the key from the form; on success set it as an HttpOnly cookie and go to /ui."""
    form = urllib.parse.parse_qs((await request.body()).decode("utf-8", "replace"))
    given = (form.get("key") or [""])[0].strip()
    secret = request.app.state.settings.api_key
    key = secret.get_secret_value() if secret is not None else ""
    if not key or not hmac.compare_digest(given.encode(), key.encode()):
        response = _login("That key is not this service's.")
        response.status_code = 401
        return response
    response = RedirectResponse("/ui", status_code=303)
    response.set_cookie(COOKIE, given, httponly=True, samesite="strict", path="/")
    return response


@router.get("/ui")
async def ui(
    request: Request,
    recorder: RecorderDep,
    endpoint: Annotated[str | None, Query(max_length=32)] = None,
    since: Annotated[str | None, Query(max_length=40)] = None,
    until: Annotated[str | None, Query(max_length=40)] = None,
) -> HTMLResponse:
    """The recent requests, newest first, with their key figures and recordings (a form's
    empty fields mean no filter)."""
    endpoint, since, until = endpoint or None, since or None, until or None
    if endpoint is not None and endpoint not in ENDPOINTS:
        return _page("asrs-motion", f"<p class='state-failed'>no endpoint {html.escape(endpoint)}"
                     f"; one of {', '.join(ENDPOINTS)}</p>")  # fmt: skip
    try:
        for field, text in (("since", since), ("until", until)):
            if text is not None and not re.fullmatch(TIME_PATTERN, text):
                raise _BadTime(field, text, "use e.g. 2026-12-18T08:00 (UTC)")
        since_ns, until_ns = _ns("since", since), _ns("until", until)
    except _BadTime as exc:
        return _page("asrs-motion", f"<p class='state-failed'>{html.escape(str(exc))}</p>")

    def read() -> tuple[list[Row], int, dict[str, str]]:
        rows, count, _ = recorder.page(
            endpoint=endpoint, since_ns=since_ns, until_ns=until_ns, limit=PAGE
        )
        return rows, count, (_summaries(recorder, rows) if rows else {})

    try:
        rows, count, figures = await run_in_threadpool(read)
    except StoreError as exc:
        return _page("asrs-motion", f"<p class='state-failed'>{html.escape(str(exc))}</p>")
    options = "".join(
        f"<option value='{e}'{' selected' if e == endpoint else ''}>{e}</option>" for e in ENDPOINTS
    )
    filters = (
        "<form class='filters' method='get' action='/ui'>"
        f"<label>endpoint<select name='endpoint'><option value=''>all</option>{options}"
        "</select></label>"
        f"<label>since (UTC)<input name='since' value='{html.escape(since or '')}' "
        "placeholder='2026-12-18T08:00'></label>"
        f"<label>until (UTC)<input name='until' value='{html.escape(until or '')}'></label>"
        "<button type='submit'>Filter</button></form>"
    )
    lines = "".join(
        f"<tr data-id='{r.id}'><td>{html.escape(iso_utc(r.created_ns)[:23])}</td>"
        f"<td>{html.escape(r.endpoint)}</td><td class='num'>{html.escape(figures.get(r.id, ''))}"
        f"</td><td class='state-{r.state}'>{r.state}</td><td><a class='viewer' "
        f"data-rrd='/recordings/{r.id}.rrd' href='/ui/viewer/index.html'>open in viewer</a> · "
        f"<a href='/recordings/{r.id}'>download</a></td></tr>"
        for r in rows
    )
    shown = f"{len(rows)} of {count}" if count > len(rows) else f"{count}"
    table = (
        f"<p class='muted'>{shown} requests, newest first.</p><table><thead><tr><th>answered "
        "(UTC)</th><th>endpoint</th><th>result</th><th>recording</th><th></th></tr></thead>"
        f"<tbody>{lines}</tbody></table>"
        if rows
        else "<p class='muted'>No requests recorded yet.</p>"
    )
    script = (
        "<script>for (const a of document.querySelectorAll('a.viewer')) {"
        "a.href = '/ui/viewer/index.html?url=' + "
        "encodeURIComponent(location.origin + a.dataset.rrd); }</script>"
    )
    return _page("asrs-motion: recent requests",
                 f"<h1>asrs-motion: recent requests</h1>{filters}{table}{script}")  # fmt: skip


@router.get("/ui/viewer/{name}")
async def viewer_asset(name: str, request: Request) -> Response:
    """The web viewer's files (copied from rerun-sdk on first use: a few seconds)."""
    from service.recording.viewer import ASSETS, ensure_assets

    if name not in ASSETS:
        return Response(status_code=404)
    folder: Path = await run_in_threadpool(ensure_assets, request.app.state.settings.recordings_dir)
    media = {"wasm": "application/wasm", "js": "text/javascript", "html": "text/html"}
    kind = media.get(name.rsplit(".", 1)[-1])
    headers = {"content-security-policy": VIEWER_POLICY} if name == "index.html" else None
    return FileResponse(folder / name, media_type=kind, headers=headers)
