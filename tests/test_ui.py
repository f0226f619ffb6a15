"""The operator page ``/ui`` in a real headless browser: the list, the filters, a recording opened
in the Rerun web viewer the service serves itself, and the login when an API key is set.

Debian's chromium driven by playwright (its own browsers are not downloaded: they need the
internet); the test installs chromium with apt-get when it is missing and it runs as root, and
is skipped, saying why, only where chromium cannot be had. ``UPDATE_SCREENSHOTS=1`` also saves
the screenshots into docs/ (the README shows them).
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
from pathlib import Path

import httpx
import pytest

from tests.servers import ROOT, Service

PLAN = {"current_position": [0, 0], "target_position": [10, 4], "max_velocity": [2, 1],
        "max_acceleration": [1, 1]}  # fmt: skip
CYCLE = {"rack": {"length": 100, "height": 30}, "max_velocity": {"horizontal": 3, "vertical": 1}}
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run",
        "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]  # fmt: skip


def chromium() -> str:
    found = shutil.which("chromium")
    if found is None and os.geteuid() == 0:
        subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], capture_output=True,
                       timeout=900)  # fmt: skip
        found = shutil.which("chromium")
    if found is None:
        pytest.skip("Debian's chromium is not installed and cannot be (apt-get install chromium)")
    return found


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    executable = chromium()
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=executable, args=ARGS)
        try:
            yield b
        finally:
            b.close()


def shot(page, tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    page.screenshot(path=str(path))
    if os.environ.get("UPDATE_SCREENSHOTS"):
        (ROOT / "docs").mkdir(exist_ok=True)
        shutil.copy(path, ROOT / "docs" / name)
    return path


def colours(png: Path, box: tuple[int, int, int, int]) -> int:
    """Distinct colours in a region of a screenshot (a blank canvas has one or two)."""
    from PIL import Image

    with Image.open(io.BytesIO(png.read_bytes())) as image:
        return len(image.convert("RGB").crop(box).getcolors(1 << 24))


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_page_lists_filters_and_opens_a_recording_in_the_viewer(browser, tmp_path):
    service = Service(tmp_path / "log", ASRS_RECORDINGS_DIR=str(tmp_path / "rec"))
    try:
        plan = httpx.post(service.base + "/plan", json=PLAN).json()["recording_id"]
        cycle = httpx.post(service.base + "/cycle-time", json=CYCLE).json()["recording_id"]
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(service.base + "/ui")
        rows = page.locator("tbody tr")
        assert rows.count() == 2
        assert page.locator(f"tr[data-id='{plan}']").inner_text().count("duration 7 s") == 1
        assert "single 42.33 s" in page.locator(f"tr[data-id='{cycle}']").inner_text()
        shot(page, tmp_path, "ui-list.png")

        # the time filter: since the cycle's creation (inclusive, UTC) leaves the cycle alone
        listed = httpx.get(service.base + "/recordings").json()["items"]
        created = {item["id"]: item["created"] for item in listed}
        assert created[plan] < created[cycle]
        page.fill("input[name=since]", created[cycle].removesuffix("+00:00"))
        page.click("button[type=submit]")
        page.wait_for_url("**/ui?**since=**")
        assert [r.get_attribute("data-id") for r in page.locator("tbody tr").all()] == [cycle]
        page.fill("input[name=since]", "")
        page.fill("input[name=until]", created[cycle].removesuffix("+00:00"))  # exclusive
        page.click("button[type=submit]")
        page.wait_for_url("**/ui?**until=**")
        assert [r.get_attribute("data-id") for r in page.locator("tbody tr").all()] == [plan]
        page.goto(service.base + "/ui")

        page.select_option("select[name=endpoint]", "plan")
        page.click("button[type=submit]")
        page.wait_for_url("**/ui?endpoint=plan**")
        assert [r.get_attribute("data-id") for r in page.locator("tbody tr").all()] == [plan]

        outside: list[str] = []
        page.on("request", lambda r: outside.append(r.url)
                if not r.url.startswith(service.base) else None)  # fmt: skip
        with page.expect_response(lambda r: f"/recordings/{plan}.rrd" in r.url,
                                  timeout=180_000) as fetched:  # fmt: skip
            page.click(f"tr[data-id='{plan}'] a.viewer")
        assert fetched.value.status == 200 and fetched.value.body()[:4] == b"RRF2"
        page.wait_for_selector("canvas", state="visible", timeout=60_000)
        page.wait_for_timeout(3_000)  # the viewer's first frames, drawn in software
        png = shot(page, tmp_path, "ui-viewer.png")
        assert colours(png, (0, 40, 800, 650)) > 50, "the viewer's canvas is blank"
        assert outside == []  # nothing went to the internet (the page's policy refuses it)
    finally:
        service.stop()


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_with_an_api_key_the_page_asks_for_it_and_shows_no_data(browser, tmp_path):
    service = Service(tmp_path / "log", ASRS_RECORDINGS_DIR=str(tmp_path / "rec"),
                      ASRS_API_KEY="k3y-for-the-test")  # fmt: skip
    try:
        headers = {"authorization": "Bearer k3y-for-the-test"}
        rid = httpx.post(service.base + "/plan", json=PLAN, headers=headers).json()
        rid = rid["recording_id"]
        page = browser.new_page()
        page.goto(service.base + "/ui")
        assert page.url.endswith("/ui/login") and page.locator("input[name=key]").count() == 1
        assert rid not in page.content()
        assert httpx.get(f"{service.base}/recordings/{rid}.rrd").status_code == 401
        page.fill("input[name=key]", "wrong")
        page.click("button[type=submit]")
        assert "not this service's" in page.content() and rid not in page.content()
        page.fill("input[name=key]", "k3y-for-the-test")
        page.click("button[type=submit]")
        page.wait_for_url("**/ui")
        assert page.locator(f"tr[data-id='{rid}']").count() == 1
        cookies = {c["name"]: c for c in page.context.cookies()}
        assert cookies["asrs_key"]["httpOnly"] and "k3y" not in page.url
        fetched = page.request.get(f"{service.base}/recordings/{rid}.rrd")
        assert fetched.status == 200  # the viewer's fetch carries the cookie
    finally:
        service.stop()
