import numpy as np
import pytest
import trimesh

from model.body.metrics import interaction_metrics, lifting_metrics, penetration
from motion.skeleton import target_skeleton_positions


def _box(center=(0.0, 0.25, 0.0), size=0.5) -> trimesh.Trimesh:
    box = trimesh.creation.box((size, size, size))
    box.apply_translation(center)
    return box


def test_penetration_of_points_through_a_box():
    box = _box()
    frames = np.zeros((4, 3, 3))
    frames[:, :, 0] = 2.0  # far outside
    frames[1, 0] = (0.0, 0.25, 0.0)  # the centre: 0.25 m deep
    frames[2, 0] = (0.0, 0.49, 0.0)  # 1 cm deep
    value, ratio = penetration(box, frames)
    assert value == pytest.approx((0.25 + 0.01) / 2, abs=1e-4)
    assert ratio == pytest.approx(0.25)  # only frame 1 is deeper than 3 cm
    assert penetration(box, frames[[0, 3]]) == (0.0, 0.0)


def _walk(frames: int, x0: float) -> tuple[np.ndarray, np.ndarray]:
    """A rigid skeleton walking +z at 5 cm per frame (its feet slide: nothing moves them apart)."""
    skeleton = target_skeleton_positions() - target_skeleton_positions()[0] + [0, 0.92, 0]
    offsets = np.stack([np.full(frames, x0), np.zeros(frames), np.arange(frames) * 0.05], -1)
    joints = skeleton[None] + offsets[:, None]
    root = np.concatenate([joints[:, 0], np.ones((frames, 1)), np.zeros((frames, 1))], axis=1)
    return joints, root


def test_interaction_metrics_on_a_box_chair(tmp_path):
    (tmp_path / "box").mkdir()
    _box(center=(0.0, 0.5, 1.0), size=1.0).export(tmp_path / "box" / "raw_model.obj")
    through, root = _walk(40, 0.0)
    clear, clear_root = _walk(40, 3.0)
    rows = {"through": {"goal_root": root[-1]}, "clear": {"goal_root": clear_root[-1]}}
    samples = [{"sample_id": sid, "num_frames": 40, "root": r, "joints_world": j, "model_id": "box",
                "object_to_world": np.eye(4)} for sid, j, r in (("through", through, root), ("clear", clear, clear_root))]
    metrics = interaction_metrics(samples, rows, str(tmp_path)).set_index("sample_id")
    assert metrics.loc["through", "penetration_m"] > 0.05 and metrics.loc["through", "penetrating_frame"] > 0.3
    assert metrics.loc["clear", "penetration_m"] == 0.0 and metrics.loc["clear", "penetrating_frame"] == 0.0
    assert metrics.loc["clear", "position_error"] == pytest.approx(0.0, abs=1e-6)  # constant speed arrives exactly
    assert metrics.loc["clear", "foot_skating_ratio"] == 1.0  # rigid feet slide 5 cm every frame


def test_lifting_metrics_measure_the_pelvis_distance():
    joints, root = _walk(10, 0.0)
    shifted = joints.copy()
    shifted[4, 0, 1] += 0.03
    metrics = lifting_metrics([{"sample_id": "a", "num_frames": 10, "joints": shifted, "root": root,
                                "joints_world": shifted}])
    assert metrics.loc[0, "pelvis_distance_m"] == pytest.approx(0.03)
