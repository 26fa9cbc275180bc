"""The page in a real browser (Debian's headless Chromium, software WebGL): it loads without
errors, draws something, opens paused at `?t=`, the body moves between two times, and text from
the data shows as text (no script in it runs)."""

import shutil
import subprocess

import imageio.v3 as iio
import numpy as np
import trimesh

from model import synthetic
from model.synthetic import SyntheticConfig, write_synthetic_interactions
from motion.skeleton import JOINT_INDEX, target_skeleton_positions
from pipelines.cli.main import main
from pipelines.viewer.page import write_page
from pipelines.viewer.scene import Panel, Surroundings

WIDTH, HEIGHT, BAR = 640, 400, 44
FLAGS = ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--hide-scrollbars", f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=1500"]


def _walk(frames: int = 40) -> np.ndarray:
    """The target skeleton gliding 1.5 m along +x while raising its arms (a tiny procedural motion)."""
    joints = np.repeat(target_skeleton_positions()[None], frames, axis=0).astype(np.float32)
    progress = np.linspace(0.0, 1.0, frames, dtype=np.float32)
    joints[..., 0] += 1.5 * progress[:, None]
    joints[:, [JOINT_INDEX["left_wrist"], JOINT_INDEX["right_wrist"]], 1] += 0.5 * progress[:, None]
    joints[..., 1] -= joints[..., 1].min()
    return joints


def _page(tmp_path):
    table = trimesh.Scene()
    table.add_geometry(trimesh.creation.box((0.8, 0.7, 0.8), trimesh.transformations.translation_matrix(
        (0.75, 0.35, -1.2))), geom_name="table")
    panel = Panel("procedural", "glides and raises its arms", _walk(), 20.0, Surroundings("box", table, 0.0))
    return write_page([panel], tmp_path / "walk.html", "walk")


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    assert found, "no chromium: `bash scripts/ensure_system_libs.sh` installs it (apt-get install chromium)"
    return found


def _run_all(tmp_path, page, jobs: dict[str, list[str]]) -> dict[str, subprocess.CompletedProcess]:
    """Run one Chromium per job at once (each its own profile); job args then the page URL."""
    running = {}
    for name, (query, *args) in jobs.items():
        command = [_chromium(), *FLAGS, f"--user-data-dir={tmp_path / ('profile-' + name)}", *args,
                   f"{page.as_uri()}?{query}"]
        running[name] = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    done = {}
    for name, process in running.items():
        out, err = process.communicate(timeout=120)
        done[name] = subprocess.CompletedProcess(process.args, process.returncode, out, err)
        assert process.returncode == 0, err[-2000:]
    return done


def _mask(image: np.ndarray) -> np.ndarray:
    """Pixels of the skeleton's saturated colours (the room and the floor are grey or pastel)."""
    rgb = image[..., :3].astype(int)
    return rgb.max(axis=-1) - rgb.min(axis=-1) > 90


def _body_box(*images: np.ndarray) -> tuple[slice, slice]:
    """The bounding box of the skeleton in any of the images."""
    mask = np.logical_or.reduce([_mask(image) for image in images])
    rows, cols = np.nonzero(mask)
    assert len(rows) > 200, "no body drawn"
    return slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1)


def test_the_page_renders_in_chromium_and_the_body_moves(tmp_path):
    page = _page(tmp_path)
    shots = {t: tmp_path / f"t{t}.png" for t in ("0.2", "1.6")}
    runs = _run_all(tmp_path, page, {
        **{f"shot{t}": [f"t={t}", f"--screenshot={path}"] for t, path in shots.items()},
        "dom": ["t=0.5", "--dump-dom"],
    })
    dom = runs["dom"].stdout
    assert 'data-status="ready"' in dom, dom[-3000:]
    assert '<div id="errors"></div>' in dom
    assert "0.50 / 1.95 s" in dom  # opened paused at ?t=0.5 (virtual time ran on for 1.5 s)

    images = [iio.imread(shots[t])[: HEIGHT - BAR] for t in ("0.2", "1.6")]
    for image in images:
        assert image.shape[:2] == (HEIGHT - BAR, WIDTH)
        assert image[..., :3].reshape(-1, 3).std(axis=0).max() > 10, "blank canvas"
    rows, cols = _body_box(*images)
    first, second = (image[rows, cols, :3].astype(int) for image in images)
    changed = (np.abs(first - second).max(axis=-1) > 40).mean()
    assert changed > 0.1, f"only {changed:.1%} of the body's box changed between t=0.2 and t=1.6"
    centres = [np.nonzero(_mask(image))[1].mean() for image in images]
    assert centres[1] - centres[0] > 20, centres  # it moved along +x, which the camera sees to the right


CAPTION = """</script><img src=x onerror="document.title='pwned'"><!--<script>"""


def test_text_from_a_dataset_row_shows_as_text_and_runs_no_script(tmp_path, monkeypatch):
    """A caption and a title that would close the data element and run script if pasted in."""
    def with_caption(*args, **kwargs):
        return {**make_row(*args, **kwargs), "texts": [CAPTION]}

    make_row = synthetic._interaction_row
    monkeypatch.setattr(synthetic, "_interaction_row", with_caption)
    write_synthetic_interactions(tmp_path / "data" / "sampaug", SyntheticConfig(pairs_per_split=(1, 1, 1)))
    page = tmp_path / "row.html"
    assert main(["view", "--data", str(tmp_path / "data"), "--sample-id", "test-seg0000", "--title",
                 "</title><script>document.title='pwned'</script>", "--out", str(page)]) == 0
    dom = _run_all(tmp_path, page, {"dom": ["t=0", "--dump-dom"]})["dom"].stdout
    assert 'data-status="ready"' in dom and '<div id="errors"></div>' in dom, dom[-3000:]  # the data parsed
    assert "&lt;/script&gt;&lt;img src=x onerror=\"document.title='pwned'\"&gt;&lt;!--&lt;script&gt;" in dom
    assert "<title>&lt;/title&gt;&lt;script&gt;document.title='pwned'&lt;/script&gt;</title>" in dom
    assert "<img" not in dom and "<title>pwned" not in dom
