"""SAMP takes: BVH through the foundation reader, SMPL-X pickles through a mocked body model and
a SMPL-X-shaped model posed by smplx itself."""

from __future__ import annotations

import pickle
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from motion.errors import MotionInputError
from motion.formats.bvh import write_bvh
from motion.skeleton import target_skeleton_positions
from motion.synth import synthesize_sitting_take
from sampaug.takes import find_takes, floor_height, read_take, take_id_of
from tests.helpers.crafted_files import crafted_take
from tests.sampaug.smplx_files import SMPLX_VERTICES, rest_z_up, write_smplx_model

SOURCE_FPS = 120.0


class FakeSMPLX:
    """Stands in for an SMPL-X body: the target skeleton (turned z up) moved by `transl`."""

    num_expression_coeffs = 10
    num_betas = 16

    def __init__(self) -> None:
        self.rest_z_up = rest_z_up()
        self.calls: list[dict] = []

    def __call__(self, **inputs: torch.Tensor) -> SimpleNamespace:
        self.calls.append(inputs)
        sizes = {name: len(value) for name, value in inputs.items()}
        assert len(set(sizes.values())) == 1, f"inputs of different batch sizes: {sizes}"
        joints = np.zeros((len(inputs["transl"]), 55, 3))
        joints[:, :22] = self.rest_z_up + inputs["transl"].numpy()[:, None]
        return SimpleNamespace(joints=torch.as_tensor(joints, dtype=torch.float32))


@pytest.fixture
def fake_body(monkeypatch: pytest.MonkeyPatch, tmp_path) -> FakeSMPLX:
    """`smplx.create` gives a `FakeSMPLX`; tmp_path holds the male model file it is given."""
    write_smplx_model(tmp_path / "SMPLX_MALE.npz")
    body = FakeSMPLX()
    created = {}

    def create(model_path: str, **kwargs) -> FakeSMPLX:
        created.update(kwargs, model_path=model_path)
        return body

    monkeypatch.setattr("smplx.create", create)
    body.created = created
    return body


def _pickle(path, frames: int = 121, lift: float = 0.0, **overrides) -> None:
    """A MoSh++-like stageII pickle: walking along +x in a z-up room at 120 fps."""
    pelvis_height = float(target_skeleton_positions()[0, 1])
    t = np.arange(frames) / SOURCE_FPS
    trans = np.stack([1.2 * t, 0.3 + 0 * t, pelvis_height + lift + 0 * t], axis=1)
    data = {"mocap_framerate": SOURCE_FPS, "pose_est_fullposes": np.zeros((frames, 165)),
            "pose_est_trans": trans, "shape_est_betas": np.zeros(16), "gender": "male"}
    data.update(overrides)
    path.write_bytes(pickle.dumps(data, protocol=2))


def test_find_takes_lists_bvh_and_stageii_pickles_sorted(tmp_path):
    for name in ("b/sit001.bvh", "chair_mo001_stageII.pkl", "a.bvh", "notes.txt", "x.pkl"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("")
    found = [p.relative_to(tmp_path).as_posix() for p in find_takes(tmp_path)]
    assert found == ["a.bvh", "b/sit001.bvh", "chair_mo001_stageII.pkl"]
    assert [take_id_of(p) for p in find_takes(tmp_path)] == ["a", "sit001", "chair_mo001"]
    with pytest.raises(MotionInputError, match="not found"):
        find_takes(tmp_path / "missing")


def test_bvh_take_round_trips_the_synthesizer(tmp_path):
    take = synthesize_sitting_take("sit000", 0)
    path = tmp_path / "sit000.bvh"
    write_bvh(path, take.local_rotations, take.root_positions, 20.0)
    read = read_take(path)
    assert read.take_id == "sit000" and read.fps == 20.0 and read.floor_shift == 0.0
    assert read.joints.shape == take.joints.shape
    np.testing.assert_allclose(read.joints, take.joints, atol=2e-3)


def test_pickle_without_model_folder_says_to_pass_it(tmp_path):
    path = tmp_path / "chair_mo001_stageII.pkl"
    _pickle(path)
    with pytest.raises(MotionInputError, match="--smplx-model") as error:
        read_take(path)
    assert error.value.kind == "needs_smplx_model" and str(path) in str(error.value)


def test_pickle_is_turned_y_up_resampled_and_on_the_floor(tmp_path, fake_body):
    path = tmp_path / "chair_mo001_stageII.pkl"
    _pickle(path)
    take = read_take(path, smplx_model=tmp_path)
    assert take.take_id == "chair_mo001"
    assert fake_body.created["model_type"] == "smplx" and fake_body.created["gender"] == "male"
    assert take.joints.shape == (21, 22, 3)  # 1 s at 120 fps -> 21 frames at 20 fps
    pelvis = take.joints[:, 0]
    np.testing.assert_allclose(pelvis[:, 0], 1.2 * np.arange(21) / 20.0, atol=1e-5)
    np.testing.assert_allclose(pelvis[:, 2], -0.3, atol=1e-5)  # z-up y becomes -z
    assert np.all(take.joints[:, 15, 1] > pelvis[:, 1] + 0.4)  # head above the pelvis: y up
    rest = target_skeleton_positions()
    np.testing.assert_allclose(take.joints[0], rest - rest[0] + [0.0, rest[0, 1], -0.3], atol=1e-5)
    assert take.floor_shift == 0.0


def test_pickle_through_a_real_smplx_body(tmp_path):
    """The model file is read by `sampaug.smplx_model` and posed by smplx itself (the fake
    body's expectations hold for a model whose joints are its rest skeleton's vertices)."""
    (tmp_path / "smplx").mkdir()  # smplx.create's layout: DIR/smplx/SMPLX_MALE.npz
    write_smplx_model(tmp_path / "smplx" / "SMPLX_MALE.npz", vertices=SMPLX_VERTICES)
    path = tmp_path / "chair_mo001_stageII.pkl"
    _pickle(path)
    take = read_take(path, smplx_model=tmp_path)
    rest = target_skeleton_positions()
    np.testing.assert_allclose(take.joints[0], rest - rest[0] + [0.0, rest[0, 1], -0.3], atol=1e-5)
    np.testing.assert_allclose(take.joints[:, 0, 0], 1.2 * np.arange(21) / 20.0, atol=1e-5)


def test_a_pickle_that_would_run_code_is_refused_and_runs_none(tmp_path, fake_body):
    marker = tmp_path / "ran"
    path = crafted_take(tmp_path / "evil_stageII.pkl", marker)
    with pytest.raises(MotionInputError, match="refused: the pickle asks for posix.system") as error:
        read_take(path, smplx_model=tmp_path)
    assert error.value.kind == "unsafe_pickle" and str(path) in str(error.value)
    assert not marker.exists() and not fake_body.calls


def test_pickle_above_the_floor_is_put_on_it(tmp_path, fake_body):
    path = tmp_path / "s_stageII.pkl"
    _pickle(path, lift=0.4)
    take = read_take(path, smplx_model=tmp_path)
    # The toe joint of the target skeleton stands 2.7 cm high, the estimate assumes 2 cm.
    assert take.floor_shift == pytest.approx(-0.4, abs=0.01)
    assert floor_height(take.joints) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(("content", "kind"), [
    (b"not a pickle", "corrupt_pickle"),
    (pickle.dumps({"mocap_framerate": 120.0}), "bad_pickle"),
    (pickle.dumps({"mocap_framerate": 120.0, "pose_est_fullposes": np.zeros((5, 66)),
                   "pose_est_trans": np.zeros((5, 3)), "shape_est_betas": np.zeros(16)}),
     "bad_pickle"),
])
def test_bad_pickles_name_the_file(tmp_path, fake_body, content, kind):
    path = tmp_path / "bad_stageII.pkl"
    path.write_bytes(content)
    with pytest.raises(MotionInputError) as error:
        read_take(path, smplx_model=tmp_path)
    assert error.value.kind == kind and str(path) in str(error.value)


def test_unknown_file_type_is_refused(tmp_path):
    path = tmp_path / "take.fbx"
    path.write_text("")
    with pytest.raises(MotionInputError, match="not a SAMP take"):
        read_take(path)
