"""Service-wide behaviour: health, readiness, docs offline, body limit, API key, request ids."""

from __future__ import annotations

import re

from service.settings import Settings

CYCLE = {"rack": {"length": 10.0, "height": 5.0}, "max_velocity": {"horizontal": 2, "vertical": 1}}


def test_health_and_ready(client):
    assert client.get("/health").json() == {"status": "ok"}
    r = client.get("/ready")
    assert r.status_code == 200 and r.json()["ready"] is True


def test_request_id_header(client):
    r = client.post("/cycle-time", json=CYCLE)
    assert re.fullmatch(r"[0-9a-f]{32}", r.headers["x-request-id"])
    assert r.headers["x-request-id"] != client.get("/health").headers["x-request-id"]


def test_docs_are_served_without_internet(client):
    html = client.get("/docs").text
    assert "/static/docs/swagger-ui-bundle.js" in html and "//cdn" not in html
    js = client.get("/static/docs/swagger-ui-bundle.js")
    assert js.status_code == 200 and len(js.content) > 100_000
    assert client.get("/static/docs/swagger-ui.css").status_code == 200


def test_openapi_has_an_example_per_endpoint(client):
    spec = client.get("/openapi.json").json()
    posts = {path: item["post"] for path, item in spec["paths"].items() if "post" in item}
    assert "/cycle-time" in posts
    for path, op in posts.items():
        ref = op["requestBody"]["content"]["application/json"]["schema"]["$ref"]
        schema = spec["components"]["schemas"][ref.rsplit("/", 1)[1]]
        assert schema.get("examples"), f"{path} has no request example"


def test_body_over_the_limit_is_413(make_client, tmp_path):
    s = Settings(recordings_dir=tmp_path, warmup=False, max_body_bytes=1000)
    with make_client(s) as c:
        r = c.post(
            "/cycle-time",
            content=b"{" + b" " * 2000 + b"}",
            headers={"content-type": "application/json"},
        )
        assert r.status_code == 413
        assert "1000 bytes" in r.json()["detail"][0]["msg"]

        def chunks():
            for _ in range(30):
                yield b" " * 100

        r = c.post("/cycle-time", content=chunks(), headers={"content-type": "application/json"})
        assert r.status_code == 413
        assert c.post("/cycle-time", json=CYCLE).status_code == 200


def test_api_key(make_client, tmp_path):
    s = Settings(recordings_dir=tmp_path, warmup=False, api_key="s3cret")
    with make_client(s) as c:
        assert c.get("/health").status_code == 200
        assert c.get("/ready").status_code == 200  # a probe
        assert c.post("/cycle-time", json=CYCLE).status_code == 401
        assert c.get("/metrics").status_code == 401
        bad = c.post("/cycle-time", json=CYCLE, headers={"X-API-Key": "nope"})
        assert bad.status_code == 401 and bad.json()["detail"][0]["type"] == "unauthorized"
        ok1 = c.post("/cycle-time", json=CYCLE, headers={"X-API-Key": "s3cret"})
        ok2 = c.post("/cycle-time", json=CYCLE, headers={"Authorization": "Bearer s3cret"})
        assert ok1.status_code == ok2.status_code == 200


def test_unknown_path_and_method_have_the_error_shape(client):
    r = client.get("/nowhere")
    assert r.status_code == 404 and r.json()["detail"][0]["type"] == "not_found"
    r = client.get("/cycle-time")
    assert r.status_code == 405 and r.json()["detail"][0]["type"] == "method_not_allowed"


def test_wrong_content_type(client):
    r = client.post("/cycle-time", content=b"rack=1", headers={"content-type": "text/plain"})
    assert r.status_code == 415
    assert r.json()["detail"][0]["loc"] == ["header", "content-type"]
