"""Writing the viewer page: one HTML file with three.js, the rooms as GLB and the motions inlined."""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import atomic_write_text
from motion.seeding import item_rng
from motion.skeleton import HEAD, JOINT_NAMES, LEFT_JOINTS, PARENTS, RIGHT_JOINTS
from pipelines.viewer.scene import Panel

PLACEHOLDER = re.compile(r"__(TITLE|THREE_JS|DATA)__")
# JSON inside <script>: with `<`, `>` and `&` as JSON escapes no text in it can close the element
# (`</script>`) or change how it is parsed (`<!--`); JSON.parse gives the text back.
_SCRIPT_SAFE = {ord(c): f"\\u{ord(c):04x}" for c in "<>&"}


@lru_cache(maxsize=None)
def _asset(name: str) -> str:
    return resources.files("pipelines.viewer").joinpath(name).read_text(encoding="utf-8")


def _base64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def page_data(panels: list[Panel]) -> dict[str, Any]:
    """The page's JSON: rooms (GLB, shared by panels of the same room), panels (joints as base64
    float32, row-major N x 22 x 3), the skeleton and the motions' bounding box."""
    if not panels:
        raise ValueError("no motion to show")
    rooms: dict[str, int] = {}
    glbs: list[dict[str, str]] = []
    entries = []
    for panel in panels:
        room = None
        if panel.surroundings is not None:
            key = panel.surroundings.key
            if key not in rooms:
                rooms[key] = len(glbs)
                glbs.append({"key": key, "glb": _base64(panel.surroundings.meshes.export(file_type="glb"))})
            room = rooms[key]
        joints = np.ascontiguousarray(panel.joints, dtype="<f4")
        floor_y = panel.surroundings.floor_y if panel.surroundings is not None else float(joints[..., 1].min())
        entries.append({"title": panel.title, "text": panel.text, "fps": panel.fps, "frames": len(joints),
                        "floor_y": floor_y, "room": room, "joints": _base64(joints.tobytes())})
    every = np.concatenate([np.asarray(p.joints, dtype=np.float64).reshape(-1, 3) for p in panels])
    return {
        "rooms": glbs, "panels": entries,
        "bounds": [every.min(axis=0).tolist(), every.max(axis=0).tolist()],
        "skeleton": {"names": list(JOINT_NAMES), "parents": PARENTS.tolist(), "left": list(LEFT_JOINTS),
                     "right": list(RIGHT_JOINTS), "head": HEAD},
    }


def page_html(panels: list[Panel], title: str) -> str:
    """The self-contained page (template + vendored three.js + the data)."""
    data = json.dumps(page_data(panels), separators=(",", ":")).translate(_SCRIPT_SAFE)
    values = {"TITLE": html.escape(title), "THREE_JS": _asset("assets/three.min.js"), "DATA": data}
    return PLACEHOLDER.sub(lambda match: values[match.group(1)], _asset("template.html"))


def write_page(panels: list[Panel], out: Path, title: str) -> Path:
    """Write the page to `out` (atomically)."""
    return atomic_write_text(Path(out), page_html(panels, title))


def blinded(panels: list[Panel], seed: int, item: str) -> tuple[list[Panel], dict[str, str]]:
    """The panels in an order drawn from (seed, item), titled A, B, ...; and the answer key
    (letter -> original title) to keep apart from the page (a perceptual study's pair)."""
    order = item_rng(seed, f"view:{item}").permutation(len(panels))
    letters = [chr(ord("A") + i) for i in range(len(panels))]
    shuffled = [dataclasses.replace(panels[j], title=letter) for letter, j in zip(letters, order)]
    return shuffled, {letter: panels[j].title for letter, j in zip(letters, order)}
