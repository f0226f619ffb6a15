"""What README.md says of an answer is what the service answers (issue 19 item 7).

``tests/test_readme.py`` runs every block verbatim against a real server; these check the
claims in the prose and in the blocks' comments that a run alone does not.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()
CYCLE = {"rack": {"length": 100, "height": 30}, "max_velocity": {"horizontal": 3, "vertical": 1}}


def test_the_readme_quotes_q_as_the_service_writes_it(client):
    out = client.post("/cycle-time", json=CYCLE).json()
    quoted = re.search(r'gives `"Q": ([0-9.e-]+)`', README).group(1)
    assert quoted == json.dumps(out["Q"])


def test_the_readme_listing_shows_a_page_and_the_count_over_all_pages():
    block = README[README.index("recordings?endpoint=plan&limit=5'") :][:600]
    count = int(re.search(r'"count": (\d+)', block).group(1))
    shown = 1 + int(re.search(r"… (\d+) more\]", block).group(1))
    assert shown == 5 and count > shown  # a page of 5 out of more
    assert re.search(r'"next_cursor": "\d+-[0-9a-f]+…"', block)


def test_the_listing_count_is_over_all_pages(client):
    for _ in range(7):
        client.post("/cycle-time", json=CYCLE)
    page = client.get("/recordings", params={"limit": 5}).json()
    assert len(page["items"]) == 5 and page["count"] == 7 and page["next_cursor"] is not None


def test_the_readme_explains_the_converged_pairs_zero_iterations(client):
    pair = {
        "a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0, 0]},
        "b": {
            "shape": {"kind": "box", "half_extents": [0.5, 0.5, 0.5]},
            "position": [2, 0, 0],
            "quat_xyzw": [0, 0, 0.3826834, 0.9238795],
        },
    }
    out = client.post("/distance", json=pair).json()
    assert out["status"] == "converged" and out["iterations"] == 0
    assert '`"iterations": 0` (sphere-sphere and sphere-box pairs are solved in' in README


def test_errors_are_not_recorded_and_the_readme_says_so(client):
    before = client.get("/recordings").json()["count"]
    assert client.post("/cycle-time", json={**CYCLE, "rack": {"length": -1}}).status_code == 422
    assert client.get("/recordings").json()["count"] == before
    table = README[README.index("| `GET /recordings` |") :].splitlines()[0]
    assert "not for errors" in table
    assert "every request" not in README.replace("every answered request", "")
