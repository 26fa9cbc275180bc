"""`python -m motion synth|render` write folders the project's readers load back."""

import json

import numpy as np
import pytest

from motion.cli import main
from motion.formats.bvh import read_bvh
from motion.formats.humanml3d import read_humanml3d, read_split
from motion.mirror import mirror_caption
from motion.synth.dataset import split_of
from motion.synth.sitting import synthesize_sitting_take


@pytest.fixture(scope="module")
def synth_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    assert main(["synth", "--out", str(out), "--clips", "6", "--takes", "1", "--seed", "5"]) == 0
    return out


def test_humanml3d_folder_reads_back_with_mirrors_and_splits(synth_dir, capsys):
    root = synth_dir / "HumanML3D"
    result = read_humanml3d(root, split="all", strict=True)
    ids = sorted(c.motion_id for c in result.clips)
    assert len(ids) == 12 and sum(i.startswith("M") for i in ids) == 6
    by_id = {c.motion_id: c for c in result.clips}
    for motion_id in [i for i in ids if not i.startswith("M")]:
        clip, mirrored = by_id[motion_id], by_id["M" + motion_id]
        assert clip.features.shape == (len(clip.joints), 263)
        texts = [c.text for c in clip.captions]
        assert [c.text for c in mirrored.captions] == [mirror_caption(t) for t in texts]
        # A mirror negates x: the lateral travel is opposite (up to the drift of HumanML3D's
        # recovery on turning clips and its slightly asymmetric target skeleton).
        x, mx = clip.joints[-1, 0, 0], mirrored.joints[-1, 0, 0]
        assert abs(x + mx) < 0.05 + 0.25 * abs(x)
    splits = {s: set(read_split(root, s)) for s in ("train", "val", "test")}
    assert set().union(*splits.values()) == set(ids)
    assert sum(len(s) for s in splits.values()) == len(ids)
    for motion_id in ids:
        assert motion_id in splits[split_of(motion_id.removeprefix("M"))]


def test_samp_takes_read_back_as_bvh_with_sidecars(synth_dir):
    bvh = read_bvh(synth_dir / "SAMP" / "sit000.bvh", target_fps=20)
    take = synthesize_sitting_take("sit000", 5)
    assert bvh.joints.shape == take.joints.shape
    np.testing.assert_allclose(bvh.joints, take.joints, atol=1e-3)
    sidecar = json.loads((synth_dir / "SAMP" / "sit000.json").read_text())
    assert sidecar == json.loads(json.dumps(take.sidecar))
    assert {p["name"] for p in sidecar["phases"]} >= {"walking", "sitting_down", "seated", "standing_up"}


def test_workers_do_not_change_the_output(synth_dir, tmp_path):
    assert main(["synth", "--out", str(tmp_path), "--clips", "6", "--takes", "0", "--seed", "5",
                 "--workers", "2"]) == 0
    for name in ("000003.npy", "M000005.npy"):
        a = np.load(synth_dir / "HumanML3D" / "new_joint_vecs" / name)
        b = np.load(tmp_path / "HumanML3D" / "new_joint_vecs" / name)
        assert a.tobytes() == b.tobytes()


def test_render_command_and_bad_input(synth_dir, tmp_path, capsys):
    npy = synth_dir / "HumanML3D" / "new_joints" / "000000.npy"
    gif, png = tmp_path / "a.gif", tmp_path / "a.png"
    short = tmp_path / "short.npy"
    np.save(short, np.load(npy)[:6])
    assert main(["render", str(short), "--out", str(gif), "--strip", str(png)]) == 0
    assert gif.stat().st_size > 0 and png.stat().st_size > 0
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((4, 5)))
    assert main(["render", str(bad), "--out", str(gif)]) == 2
    assert "bad.npy" in capsys.readouterr().err
    assert main(["synth", "--out", str(tmp_path), "--clips", "-1"]) == 2
