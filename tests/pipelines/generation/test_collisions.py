"""The whole-body checks of a generated motion, on a held-out room whose meshes have loose parts
and holes (the sign of the distance comes from the watertight repair, not from ray parity)."""

import numpy as np
import pytest

from loco3dfront.heldout import write_heldout
from motion.proxy import BodyProxy
from motion.synth.locomotion import synthesize_locomotion
from pipelines.generation.collisions import SEATED_PELVIS_ABOVE_SURFACE_M, furniture_inside, seated_on_target
from pipelines.generation.scene import prepare_scene

ROOM = "heldout-lounge_LivingRoom-1"


@pytest.fixture(scope="module")
def lounge(tmp_path_factory):
    out = tmp_path_factory.mktemp("heldout")
    write_heldout(out)
    return prepare_scene(out / "3D-FRONT" / "heldout-lounge.json", out / "3D-FUTURE-model", ROOM, "auto", "auto",
                         "walk", "sit", "astar", 0.2, 300)


def _walk_at(x: float, z: float) -> np.ndarray:
    """A short walk with its first pelvis at (x, z), heading +x."""
    joints = synthesize_locomotion("000001", 0).joints[:40].astype(np.float64)
    joints[..., [0, 2]] -= joints[0, 0, [0, 2]]
    joints[..., 0], joints[..., 2] = joints[..., 2].copy(), -joints[..., 0].copy()  # +z heading to +x
    joints[..., 0] += x
    joints[..., 2] += z
    return joints


def test_a_walk_on_free_floor_is_inside_nothing(lounge):
    checked = furniture_inside(lounge, _walk_at(4.0, 0.9))
    assert checked["ratio"] == 0.0 and checked["items"] == [] and checked["unchecked_items"] == []


def test_a_walk_through_the_sofa_is_inside_it_in_every_frame_it_crosses(lounge):
    sofa = next(item for item in lounge.room.furniture if "sofa" in item.category.lower())
    walk = _walk_at(1.6, 3.8)  # along the sofa's long run, the legs in its base
    checked = furniture_inside(lounge, walk)
    assert checked["items"] == [sofa.instance_id] and checked["deepest_m"] > 0.1
    low, high = sofa.mesh().bounds[:, 0]
    well_within = (walk[:, 0, 0] > low + 0.2) & (walk[:, 0, 0] < high - 0.2)
    assert well_within.mean() > 0.5 and checked["ratio"] >= well_within.mean()


def test_only_furniture_with_a_body_point_in_its_box_is_repaired(lounge, monkeypatch):
    import pipelines.generation.collisions as collisions

    repaired = []
    real = collisions._watertight
    monkeypatch.setattr(collisions, "_watertight", lambda item: repaired.append(item.instance_id) or real(item))
    walk = _walk_at(4.0, 0.9)
    furniture_inside(lounge, walk)
    points = BodyProxy.default().pose(walk)
    boxed = {item.instance_id for item in lounge.room.furniture
             if ((points >= item.mesh().bounds[0] - 0.05) & (points <= item.mesh().bounds[1] + 0.05)).all(-1).any()}
    assert set(repaired) <= boxed and len(repaired) < len(lounge.room.furniture)  # e.g. the arc lamp over the floor
    repaired.clear()
    sofa = next(item for item in lounge.room.furniture if "sofa" in item.category.lower())
    checked = furniture_inside(lounge, _walk_at(1.6, 3.8))
    assert sofa.instance_id in repaired and len(repaired) < len(lounge.room.furniture)
    assert checked["items"] == [sofa.instance_id]


def test_seated_means_over_the_seat_and_close_above_its_surface():
    assert seated_on_target(0.12) and seated_on_target(SEATED_PELVIS_ABOVE_SURFACE_M)
    assert not seated_on_target(0.45) and not seated_on_target(None)
