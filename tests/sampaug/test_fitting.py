from dataclasses import replace

import numpy as np
import pytest
import torch

from pipelines.bench.fitting import synthetic_seated_points
from sampaug.chairs import KINDS, ChairSpec, build_chair, sample_chair_spec
from sampaug.fitting import (FitConfig, FitParams, _world_sdf, contact_weights, fit_chairs, fit_chairs_unbatched,
                             leaning_frames)
from sampaug.sdf import GridSDFBatch, compute_chair_sdf, exact_signed_distance
from sampaug.verify import verify_fit

DINING = ChairSpec(kind="dining", seat_height=0.46, seat_width=0.46, seat_depth=0.44, seat_thickness=0.04,
                   back_height=0.45, back_thickness=0.04, back_tilt_deg=14.0, arm_height=0.0,
                   arm_width=0.05, leg_radius=0.02)
FAST = replace(FitConfig(), iterations=40)


def _apply(matrix, points):
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def _model_space_sitter(meta, frames=6, seed=0):
    """A person sitting back on the chair, leaning on its backrest, from the chair's metadata."""
    x0, x1, z_back, z_front = meta.seat_rect
    y = meta.seat_height
    bx, bz = np.meshgrid(np.linspace(-0.14, 0.14, 7), np.linspace(z_back + 0.03, z_back + 0.17, 4), indexing="ij")
    buttocks = np.stack([bx.ravel(), np.full(bx.size, y), bz.ravel()], axis=1)
    tx, tz = np.meshgrid([-0.1, 0.1], np.linspace(z_back + 0.2, z_front - 0.03, 5), indexing="ij")
    thighs = np.stack([tx.ravel(), np.full(tx.size, y), tz.ravel()], axis=1)
    rise = np.linspace(0.08, 0.40, 5)
    tilt = np.tan(np.radians(meta.back_tilt_deg))
    back = np.concatenate([np.stack([np.full(5, x), y + rise, z_back - rise * tilt], axis=1) for x in (-0.1, 0.1)])
    drop = np.linspace(0.0, 1.0, 6)
    legs = np.concatenate([np.stack([np.full(6, x), y - drop * (y - 0.05), np.full(6, z_front + 0.12)], axis=1)
                           for x in (-0.1, 0.1)])
    points = np.concatenate([buttocks, thighs, back, legs])
    sizes = {"buttocks": len(buttocks), "thighs": len(thighs), "back": len(back), "legs": len(legs)}
    masks, start = {}, 0
    for name, size in sizes.items():
        masks[name] = np.zeros(len(points), bool)
        masks[name][start:start + size] = True
        start += size
    noise = np.random.default_rng(seed).normal(0.0, 0.002, size=(frames, *points.shape))
    pelvis = np.array([0.0, y + 0.1, z_back + 0.1])
    return points[None] + noise, masks, np.tile(pelvis, (frames, 1))


@pytest.fixture(scope="module")
def dining():
    mesh, meta = build_chair(DINING)
    return mesh, meta, compute_chair_sdf(mesh, "dining")


@pytest.fixture(scope="module")
def others():
    sdfs = []
    for i, kind in enumerate(("stool", "arm")):
        mesh, _ = build_chair(sample_chair_spec(np.random.default_rng(10 + i), KINDS[kind]))
        sdfs.append(compute_chair_sdf(mesh, kind))
    return sdfs


def test_object_to_world_is_the_documented_transform():
    params = FitParams(yaw=0.7, tx=1.0, tz=-2.0, scale=1.2, height_scale=0.6)
    vertex = np.array([0.3, 0.5, -0.1])
    c, s = np.cos(0.7), np.sin(0.7)
    expected = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ (np.array([1.2, 0.72, 1.2]) * vertex) + [1.0, 0, -2.0]
    assert _apply(params.object_to_world(), vertex) == pytest.approx(expected)
    # The chair front (+Z) faces (sin yaw, 0, cos yaw); the floor stays at y = 0.
    assert _apply(params.object_to_world(), np.array([0.0, 0.0, 1.0])) - [1.0, 0.0, -2.0] == pytest.approx([1.2 * s, 0, 1.2 * c])


def test_scaled_grid_sdf_matches_exact_transformed_mesh(dining):
    mesh, meta, sdf = dining
    params = FitParams(yaw=0.4, tx=0.3, tz=0.1, scale=1.3, height_scale=0.5)
    matrix = params.object_to_world()
    placed = mesh.copy().apply_transform(matrix)
    rng = np.random.default_rng(2)
    points = _apply(matrix, rng.uniform(mesh.bounds[0], mesh.bounds[1], size=(3000, 3)))
    exact = exact_signed_distance(placed, points)
    tensor = torch.tensor([[[params.yaw, params.tx, params.tz, params.scale, params.height_scale]]])
    approx, _ = _world_sdf(GridSDFBatch.from_chairs([sdf]), tensor, torch.tensor(points, dtype=torch.float32))
    approx = approx[0, 0].numpy()
    near = np.abs(exact) < 0.1  # where contact and penetration are decided
    assert np.median(np.abs(approx - exact)[near]) < 0.005
    assert np.percentile(np.abs(approx - exact)[near], 95) < 0.02
    assert np.mean(np.sign(approx[near]) == np.sign(exact[near])) > 0.97


@pytest.mark.parametrize("truth, exact", [
    (FitParams(yaw=2.0, tx=0.7, tz=-0.4, scale=1.0, height_scale=1.0), True),
    (FitParams(yaw=-0.8, tx=-0.3, tz=0.5, scale=1.2, height_scale=0.8), False),
])
def test_fit_recovers_a_known_transform_and_verifies(dining, others, truth, exact):
    mesh, meta, sdf = dining
    model_points, masks, model_pelvis = _model_space_sitter(meta)
    matrix = truth.object_to_world()
    points, pelvis = _apply(matrix, model_points), _apply(matrix, model_pelvis)
    assert leaning_frames(points, masks, FAST).all()
    results = fit_chairs(points, masks, [sdf, *others], FAST, seed=0)
    fit = results[0]
    assert fit.accepted, (fit.reason, fit.losses)
    assert fit.losses["mean_contact_distance"] <= 0.02
    report = verify_fit(mesh, fit.object_to_world, points, masks, pelvis)
    assert report.ok, (report, fit.params)
    yaw_error = np.angle(np.exp(1j * (fit.params.yaw - truth.yaw)))
    assert abs(yaw_error) < np.radians(8)
    seat_height = meta.seat_height * fit.params.scale * fit.params.height_scale
    assert seat_height == pytest.approx(meta.seat_height * truth.scale * truth.height_scale, abs=0.02)
    if exact:
        # Along the facing direction the back pins the chair; sideways it may slide on the seat
        # (no arms) within the slack between the body and the seat's sides.
        shift = fit.params.object_to_world()[:3, 3] - matrix[:3, 3]
        facing = np.array([np.sin(truth.yaw), 0.0, np.cos(truth.yaw)])
        assert abs(shift @ facing) < 0.03
        assert np.linalg.norm(shift) < 0.1
        assert fit.params.scale == pytest.approx(1.0, abs=0.05)


def test_unreachable_pose_is_rejected_with_losses(dining, others):
    _, _, sdf = dining
    seated = synthetic_seated_points(6, seat_height=1.2, yaw=0.5, position=(0.1, 0.2))
    results = fit_chairs(seated.points, seated.masks, [sdf, *others], FAST, seed=0)
    assert len(results) == 3
    for result in results:
        assert not result.accepted
        assert "mean contact distance" in result.reason
        assert result.losses["mean_contact_distance"] > 0.02
        assert np.isfinite(list(result.losses.values())).all()
        assert 0.6 <= result.params.scale <= 1.4 and 0.5 <= result.params.height_scale <= 1.0


def test_batched_equals_unbatched(dining, others):
    _, _, sdf = dining
    seated = synthetic_seated_points(8, seat_height=0.45, yaw=-1.0, position=(0.3, 0.0), seed=1)
    config = replace(FitConfig(), iterations=10, top_k=3, scale_steps=3, forward_steps=3)
    batched = fit_chairs(seated.points, seated.masks, [sdf, others[0]], config, seed=4)
    looped = fit_chairs_unbatched(seated.points, seated.masks, [sdf, others[0]], config, seed=4)
    for a, b in zip(batched, looped, strict=True):
        assert a.model_id == b.model_id and a.accepted == b.accepted
        assert np.abs(a.object_to_world - b.object_to_world).max() < 1e-4
        assert a.losses["total"] == pytest.approx(b.losses["total"], rel=1e-4, abs=1e-7)


def test_leaning_detection():
    config = FitConfig()
    upright = synthetic_seated_points(3, seat_height=0.45, yaw=1.0, lean_deg=0.0)
    leaning = synthetic_seated_points(3, seat_height=0.45, yaw=1.0, lean_deg=25.0)
    assert not leaning_frames(upright.points, upright.masks, config).any()
    assert leaning_frames(leaning.points, leaning.masks, config).all()


def test_bad_inputs_are_refused(dining):
    _, _, sdf = dining
    seated = synthetic_seated_points(2, seat_height=0.45)
    with pytest.raises(ValueError, match="shape"):
        fit_chairs(seated.points[0], seated.masks, [sdf])
    with pytest.raises(ValueError, match="contact mask 'back'"):
        fit_chairs(seated.points, {**seated.masks, "back": np.ones(3, bool)}, [sdf])
    with pytest.raises(ValueError, match="no seat contact"):
        fit_chairs(seated.points, {"back": seated.masks["back"]}, [sdf])
    with pytest.raises(ValueError, match="no seat contact"):
        fit_chairs(seated.points, {}, [sdf])


def _seated_joints(frames, lean_deg):
    """Target-skeleton joints sitting upright or reclined: thighs forward, shins down."""
    from scipy.spatial.transform import Rotation

    from motion.skeleton import JOINT_INDEX, NUM_JOINTS, forward_kinematics

    def about_x(deg):
        return Rotation.from_euler("x", deg, degrees=True).as_matrix()

    local = np.tile(np.eye(3), (frames, NUM_JOINTS, 1, 1))
    for hip, knee in (("left_hip", "left_knee"), ("right_hip", "right_knee")):
        local[:, JOINT_INDEX[hip]] = about_x(-90)
        local[:, JOINT_INDEX[knee]] = about_x(90)
    local[:, JOINT_INDEX["spine1"]] = about_x(-lean_deg)
    return forward_kinematics(local, np.zeros((frames, 3)))


def test_fit_with_the_motion_body_proxy(dining):
    from motion.proxy import BodyProxy

    mesh, meta, sdf = dining
    proxy = BodyProxy.default()
    joints = _seated_joints(4, lean_deg=25.0)
    points = proxy.pose(joints)
    masks = {region: proxy.region_mask(region) for region in ("buttocks", "thighs", "back")}
    shift = np.array([0.2, meta.seat_height - points[:, masks["buttocks"]][..., 1].min(), -0.3])
    stool, _ = build_chair(sample_chair_spec(np.random.default_rng(0), KINDS["stool"]))
    results = fit_chairs(points + shift, masks, [sdf, compute_chair_sdf(stool, "stool")], FitConfig(), seed=0)
    assert results[0].accepted, results[0].reason
    report = verify_fit(mesh, results[0].object_to_world, points + shift, masks, joints[:, 0] + shift)
    assert report.ok, report
    # Reclined 25 degrees the back must touch: a stool has none.
    assert not results[1].accepted and "contact" in results[1].reason


def test_seat_contacts_follow_the_buttocks_when_thighs_slope_down():
    # A high seat: thighs drop 15 cm towards the knees; their low end hangs past the seat edge.
    buttocks = np.stack([np.linspace(-0.1, 0.1, 5), np.full(5, 0.70), np.zeros(5)], axis=1)
    thighs = np.stack([np.zeros(6), np.linspace(0.70, 0.55, 6), np.linspace(0.05, 0.40, 6)], axis=1)
    points = np.concatenate([buttocks, thighs])[None]
    masks = {"buttocks": np.r_[np.ones(5, bool), np.zeros(6, bool)], "thighs": np.r_[np.zeros(5, bool), np.ones(6, bool)]}
    seat, back = contact_weights(points, masks, np.zeros(1, bool), FitConfig())
    assert seat[0, :5].all() and seat[0, 5] == 1 and not seat[0, 7:].any()
    assert not back.any()
