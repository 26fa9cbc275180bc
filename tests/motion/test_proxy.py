"""Body-surface proxy: regions, posing, and geometry on standing and seated poses."""

import numpy as np
import pytest

from motion.geometry import yaw_matrix
from motion.proxy import REGIONS, BodyProxy
from motion.skeleton import PARENTS
from motion.synth.sitting import synthesize_sitting_take


@pytest.fixture(scope="module")
def seated_pose():
    take = synthesize_sitting_take("proxy-take", 0)
    seated = next(p for p in take.sidecar["phases"] if p["name"] == "seated")
    frame = (seated["start_frame"] + seated["end_frame"]) // 2
    return take.joints[frame], np.array(take.sidecar["seat"]["facing_direction"]), take.sidecar["seat"]


def segment_distance(points, a, b):
    """Distance of points (P, 3) to segment a-b, and the clamped fraction along it."""
    ab = b - a
    t = np.clip(((points - a) @ ab) / (ab @ ab), 0, 1)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1), t


def test_regions_and_size():
    proxy = BodyProxy.default()
    assert 300 <= proxy.num_points <= 600
    assert set(proxy.labels) == set(REGIONS)
    assert sum(proxy.region_mask(r).sum() for r in REGIONS) == proxy.num_points
    with pytest.raises(ValueError, match="unknown body region"):
        proxy.region_mask("elbows")


def test_pose_shapes_and_rigid_motion(seated_pose):
    joints, _, _ = seated_pose
    proxy = BodyProxy.default()
    single = proxy.pose(joints)
    assert single.shape == (proxy.num_points, 3)
    batch = proxy.pose(np.stack([joints, joints]))
    assert batch.shape == (2, proxy.num_points, 3)
    rot = yaw_matrix(0.7)
    moved = proxy.pose(joints @ rot.T + [1.0, 0.0, -2.0])
    np.testing.assert_allclose(moved, single @ rot.T + [1.0, 0.0, -2.0], atol=1e-9)
    with pytest.raises(ValueError, match="shape"):
        proxy.pose(np.zeros((5, 21, 3)))


def test_seated_contact_regions(seated_pose):
    joints, facing, seat = seated_pose
    proxy = BodyProxy.default()
    pts = proxy.pose(joints)
    pelvis = joints[0]
    buttocks = pts[proxy.region_mask("buttocks")]
    assert np.all(buttocks[:, 1] < pelvis[1] - 0.02)
    assert np.mean((buttocks - pelvis) @ facing) < -0.02
    # The lowest buttocks points rest on the seat surface (within 2 cm).
    assert abs(buttocks[:, 1].min() - seat["height"]) < 0.02
    for hip, knee, side in ((1, 4, 1.0), (2, 5, -1.0)):
        thigh = pts[proxy.region_mask("thighs")]
        near = thigh[segment_distance(thigh, joints[hip], joints[knee])[0] < 0.1]
        dist, t = segment_distance(near, joints[hip], joints[knee])
        assert len(near) >= 50 and dist.max() <= 0.081 and np.ptp(t) > 0.9
    back = pts[proxy.region_mask("back")]
    chest = joints[[3, 6, 9]].mean(axis=0)
    assert np.all((back - chest) @ facing < 0)


def test_points_stay_close_to_the_skeleton(seated_pose):
    joints, _, _ = seated_pose
    proxy = BodyProxy.default()
    pts = proxy.pose(joints)
    dists = np.stack([segment_distance(pts, joints[PARENTS[j]], joints[j])[0] for j in range(1, 22)])
    assert dists.min(axis=0).max() < 0.2
    hands = pts[proxy.region_mask("hands")]
    assert np.linalg.norm(hands - joints[[20, 21]][:, None], axis=-1).min(axis=0).max() < 0.2  # to the fingertips
    feet = pts[proxy.region_mask("feet")]
    to_feet = np.minimum(segment_distance(feet, joints[7], joints[10])[0],
                         segment_distance(feet, joints[8], joints[11])[0])
    assert to_feet.max() < 0.07  # heel and toe caps extend past the joints
