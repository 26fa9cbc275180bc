import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from contract.tables import NAV_SAMPLES
from loco3dfront.build import LocoBuildConfig
from loco3dfront.pairs import PairConfig
from model.core.goal_errors import arrival_errors, goal_errors
from model.nav.floormap import RoomMap
from model.nav.metrics import SplitEvaluator, off_floor, pelvis_acceleration, summarise, world_pelvis_xz
from motion.geometry import rigid_transform
from pipelines.build.executor import ExecutorConfig
from pipelines.build.loco3dfront import build_loco3dfront
from pipelines.cli.main import main
from tests.helpers import sources


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A tiny real Loco-3D-FRONT build (procedural houses and clips, mirrored pairs included)."""
    root = tmp_path_factory.mktemp("loco")
    front, future = sources.write_houses(root, houses=2, seed=1)
    humanml3d = sources.write_locomotion(root, clips=3, seed=2)
    out = root / "loco3dfront"
    config = LocoBuildConfig(humanml3d=str(humanml3d), front=str(front), future=str(future), out=str(out), seed=3,
                         motions_per_shard=2, houses_per_shard=2, pairs=PairConfig(rooms_per_clip=3))
    build_loco3dfront(config, ExecutorConfig(progress=False))
    return out


def _root(xz_heading_y: list[tuple[float, float, float, float]]) -> np.ndarray:
    return np.array([[x, y, z, np.cos(h), np.sin(h)] for x, z, h, y in xz_heading_y], dtype=np.float32)


def test_goal_errors_position_wrapped_heading_and_height():
    goal = _root([(1.0, 2.0, 3.1, 0.9)])[0]
    root = _root([(0.0, 0.0, 0.0, 0.9), (1.3, 2.4, -3.1, 0.85)])
    position, orientation, height = goal_errors(root, goal)
    assert position == pytest.approx(0.5, abs=1e-6)
    assert orientation == pytest.approx(2 * np.pi - 6.2, abs=1e-5)
    assert height == pytest.approx(0.05, abs=1e-6)


def test_arrival_extrapolates_the_last_free_frames_so_a_final_jump_is_not_credited():
    goal = _root([(2.0, 4.0, 0.5, 0.9)])[0]
    steady = _root([(2.0 - 0.1 * k, 4.0 - 0.2 * k, 0.5 - 0.05 * k, 0.9) for k in range(5, -1, -1)])
    assert arrival_errors(steady, goal) == pytest.approx((0.0, 0.0, 0.0), abs=1e-5)
    short = steady.copy()
    short[:-1, [0, 2]] -= [0.3, 0.4]  # stops 0.5 m short; the imposed last frame still sits on the goal
    assert goal_errors(short, goal) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    assert arrival_errors(short, goal)[0] == pytest.approx(0.5, abs=1e-5)
    turning = _root([(0.0, 0.0, 3.0, 0.9), (0.0, 0.0, -3.1, 0.9), (0.0, 0.0, 0.0, 0.9)])
    target = _root([(0.0, 0.0, -2.9, 0.9)])[0]
    # 3.0 -> -3.1 is a turn of 2π - 6.1 rad across the ±π seam, continued once more.
    assert arrival_errors(turning, target)[1] == pytest.approx(abs(-3.1 + (2 * np.pi - 6.1) + 2.9), abs=1e-5)
    with pytest.raises(ValueError, match="3 frames"):
        arrival_errors(steady[:2], goal)


def test_pelvis_acceleration_is_zero_at_constant_velocity_and_measures_jitter():
    steady = _root([(0.1 * i, 0.05 * i, 0.0, 0.9) for i in range(6)])
    assert pelvis_acceleration(steady) == pytest.approx(0.0, abs=1e-7)
    zigzag = steady.copy()
    zigzag[1::2, 0] += 0.02  # every other frame 2 cm aside: second differences of 4 cm
    assert pelvis_acceleration(zigzag) == pytest.approx(0.04, abs=1e-6)
    assert pelvis_acceleration(steady[:2]) == 0.0


def test_summary_pools_the_acceleration_over_frames():
    per_pair = pd.DataFrame({"num_frames": [12, 3], "off_floor_frames": [0, 0], "pelvis_acceleration": [0.01, 0.1],
                             **{name: [0.0, 0.0] for name in ("position_error", "orientation_error", "height_error")},
                             **{f"arrival_{name}": [0.0, 0.0] for name in ("position_error", "orientation_error",
                                                                          "height_error")}})
    assert summarise(per_pair)["pelvis_acceleration_m_per_frame2"] == pytest.approx((10 * 0.01 + 0.1) / 11)


def test_off_floor_uses_the_nearest_cell_and_counts_outside_the_grid():
    walkable = torch.ones(4, 6, dtype=torch.uint8)
    walkable[1, 2] = 0  # the cell x in [-0.5, 0), z in [0, 0.5)
    room = RoomMap(walkable, resolution=0.5, origin_x=-1.5, origin_z=-0.5)
    xz = np.array([[-0.25, 0.25], [-0.51, 0.25], [1.49, 1.49], [1.51, 0.0], [0.0, -0.6]])
    np.testing.assert_array_equal(off_floor(xz, room), [True, False, False, True, True])


def test_world_pelvis_follows_the_rigid_placement():
    matrix = rigid_transform(np.pi / 2, (2.0, 0.0, -1.0))
    root = _root([(0.0, 1.0, 0.0, 0.9)])
    np.testing.assert_allclose(world_pelvis_xz(root, matrix), [[3.0, -1.0]], atol=1e-6)


def test_ground_truth_is_on_the_floor_mirrored_pairs_included(built):
    evaluator = SplitEvaluator(built, "train")
    mirrored = [k for k in evaluator.dataset.pairs.room_keys if k[1]]
    assert mirrored and len(mirrored) < len(evaluator.dataset)
    summary = summarise(evaluator.score(evaluator.ground_truth()))
    assert summary["collision_ratio"] == 0.0 and summary["position_error_m"] == 0.0
    assert 0.0 < summary["pelvis_acceleration_m_per_frame2"] < 0.01  # captured walking is smooth
    # The check can fail: mirrored pairs scored in their unmirrored rooms leave the floor.
    evaluator.rooms = {key: evaluator.rooms[(key[0], False)] for key in evaluator.rooms}
    assert summarise(evaluator.score(evaluator.ground_truth()))["collision_ratio"] > 0.05


def _write_samples(path: Path, roots: dict, predicted: dict) -> Path:
    rows = {"sample_id": list(roots), "text": ["t"] * len(roots),
            "num_frames": [len(r) for r in roots.values()],
            "root": [r.ravel() for r in roots.values()], "root_predicted": [predicted[s].ravel() for s in roots]}
    pq.write_table(pa.Table.from_pydict(rows, schema=NAV_SAMPLES.arrow()), path)
    return path


def test_samples_goal_errors_on_the_prediction_and_collisions_on_the_sample(built, tmp_path):
    evaluator = SplitEvaluator(built, "train")
    truth = evaluator.ground_truth()
    predicted = {sid: root.copy() for sid, root in truth.items()}
    for root in predicted.values():
        root[-1, 0] += 0.3
    sample_id = next(iter(truth))
    sample = {sid: root.copy() for sid, root in truth.items()}
    sample[sample_id][:, [0, 2]] = 1e3  # far outside the room
    path = _write_samples(tmp_path / "s.parquet", sample, predicted)
    per_pair = evaluator.score(*evaluator.read_samples(path)).set_index("sample_id")
    np.testing.assert_allclose(per_pair["position_error"], 0.3, atol=1e-5)
    assert per_pair.loc[sample_id, "collision_ratio"] == 1.0
    assert per_pair.drop(sample_id)["collision_ratio"].eq(0.0).all()


def test_bad_samples_are_refused_naming_the_file(built, tmp_path):
    evaluator = SplitEvaluator(built, "train")
    truth = evaluator.ground_truth()
    unknown = _write_samples(tmp_path / "unknown.parquet", {"nope": truth[next(iter(truth))]},
                             {"nope": truth[next(iter(truth))]})
    with pytest.raises(ValueError, match="unknown.parquet.*'nope'"):
        evaluator.read_samples(unknown)
    short = {sid: root[:-1] for sid, root in truth.items()}
    with pytest.raises(ValueError, match="short.parquet.*expected"):
        evaluator.read_samples(_write_samples(tmp_path / "short.parquet", short, short))


def test_evaluate_cli_scores_ground_truth_and_writes_per_pair(built, tmp_path, capsys):
    assert main(["evaluate", "--data", str(built.parent), "--split", "train", "--per-pair", str(tmp_path / "p.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["collision_ratio"] == 0.0 and summary["pairs"] == len(pd.read_csv(tmp_path / "p.csv"))
