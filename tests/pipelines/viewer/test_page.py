"""The page: data inlined (rooms once per room), three.js vendored, nothing fetched."""

import base64
import io
import json
import re

import numpy as np
import trimesh

from pipelines.viewer.page import blinded, page_data, page_html
from pipelines.viewer.scene import Panel, Surroundings


def _panels():
    box = trimesh.Scene()
    box.add_geometry(trimesh.creation.box((1.0, 0.5, 1.0)), geom_name="table")
    room = Surroundings("room-1", box, 0.0)
    joints = np.random.default_rng(0).normal(size=(12, 22, 3)).astype(np.float32)
    return [Panel("ground truth", "walk", joints, 20.0, room, "s1"),
            Panel("generated", "walk", joints + 1, 20.0, room, "s1"),
            Panel("alone", "", joints, 20.0, None)]


def test_page_data_holds_each_room_once_and_the_joints_exactly():
    panels = _panels()
    data = page_data(panels)
    assert len(data["rooms"]) == 1 and [p["room"] for p in data["panels"]] == [0, 0, None]
    glb = trimesh.load(io.BytesIO(base64.b64decode(data["rooms"][0]["glb"])), file_type="glb")
    assert np.allclose(glb.bounds, panels[0].surroundings.meshes.bounds)
    for panel, entry in zip(panels, data["panels"]):
        decoded = np.frombuffer(base64.b64decode(entry["joints"]), "<f4").reshape(entry["frames"], 22, 3)
        assert np.array_equal(decoded, panel.joints)
    assert data["panels"][2]["floor_y"] == float(panels[2].joints[..., 1].min())
    every = np.concatenate([p.joints.reshape(-1, 3) for p in panels])
    assert np.allclose(data["bounds"], [every.min(0), every.max(0)])
    assert data["skeleton"]["parents"][0] == -1 and len(data["skeleton"]["parents"]) == 22


def test_the_page_is_self_contained():
    page = page_html(_panels(), "a <title>")
    assert not re.search(r"__(TITLE|THREE_JS|DATA)__", page)
    assert "<title>a &lt;title&gt;</title>" in page
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", page)  # nothing loaded from elsewhere
    assert "var THREE=" in page
    data = re.search(r'<script id="data" type="application/json">(.*?)</script>', page, re.S).group(1)
    assert json.loads(data)["panels"][0]["title"] == "ground truth"


def test_blinded_panels_are_shuffled_reproducibly_with_a_key():
    panels = _panels()
    shown, key = blinded(panels, 0, "s1")
    assert [p.title for p in shown] == ["A", "B", "C"]
    assert sorted(key.values()) == sorted(p.title for p in panels)
    for panel in shown:
        original = next(p for p in panels if p.title == key[panel.title])
        assert panel.joints is original.joints
    assert blinded(panels, 0, "s1")[1] == key
    assert len({tuple(blinded(panels, seed, "s1")[1].values()) for seed in range(10)}) > 1
