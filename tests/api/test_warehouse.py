"""``GET /warehouse``: the demo warehouse and a warehouse file (ASRS_WAREHOUSE_FILE)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from service.settings import Settings
from service.warehouse import WarehouseFileError, load_warehouse


def test_demo_warehouse_structure(client):
    r = client.get("/warehouse")
    assert r.status_code == 200
    wh = r.json()
    cfg = wh["config"]
    assert wh["rack"]["length"] == pytest.approx(cfg["bays"] * cfg["bay_width"])
    assert wh["io_point"] == [0.0, 0.0]
    names = [b["name"] for b in wh["structure"]]
    # uprights at each bay boundary, front and back, both sides; a beam per level likewise
    assert sum("upright" in n for n in names) == 2 * 2 * (cfg["bays"] + 1)
    assert sum("beam" in n for n in names) == 2 * 2 * cfg["levels"]
    for body in wh["structure"]:
        lo = np.subtract(body["position"], body["shape"]["half_extents"])
        hi = np.add(body["position"], body["shape"]["half_extents"])
        # inside the racks, never in the aisle, never below the floor
        assert lo[2] >= 0 and hi[0] <= wh["rack"]["length"] + 1e-9 and lo[0] >= -1e-9
        assert min(abs(lo[1]), abs(hi[1])) >= cfg["aisle_width"] / 2 - 1e-9


def test_warehouse_file_replaces_the_demo(make_client, client, tmp_path):
    cfg = client.get("/warehouse").json()["config"]
    cfg.update(name="aisle 7", bays=4, levels=3)
    path = tmp_path / "wh.json"
    path.write_text(json.dumps(cfg))
    s = Settings(recordings_dir=tmp_path / "rec", warmup=False, warehouse_file=path)
    with make_client(s) as c:
        wh = c.get("/warehouse").json()
        assert wh["config"]["name"] == "aisle 7"
        assert wh["rack"]["length"] == pytest.approx(4 * cfg["bay_width"])
        r = c.post("/cycle-time", json={"warehouse": True})
        assert r.json()["rack"] == wh["rack"]


@pytest.mark.parametrize(
    "content, words",
    [
        ("{not json", "not a valid warehouse"),
        ('{"name": "x"}', "not a valid warehouse"),
    ],
)
def test_bad_warehouse_file_fails_at_start_with_a_clear_message(tmp_path, content, words):
    path = tmp_path / "wh.json"
    path.write_text(content)
    with pytest.raises(WarehouseFileError, match=words):
        load_warehouse(path)
    with pytest.raises(WarehouseFileError, match="No such file"):
        load_warehouse(tmp_path / "missing.json")
