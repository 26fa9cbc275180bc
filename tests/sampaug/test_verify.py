import numpy as np
import pytest

from pipelines.bench.fitting import synthetic_seated_points
from sampaug.chairs import ChairSpec, build_chair
from sampaug.fitting import FitParams
from sampaug.verify import seat_gaps, verify_fit

STOOL = ChairSpec(kind="stool", seat_height=0.45, seat_width=0.45, seat_depth=0.45, seat_thickness=0.10,
                  back_height=0.0, back_thickness=0.04, back_tilt_deg=0.0, arm_height=0.0, arm_width=0.05,
                  leg_radius=0.02)


@pytest.fixture(scope="module")
def stool():
    return build_chair(STOOL)


def _sitter_on(meta, frames=5):
    """Upright sitter whose buttocks rest on the stool's seat centre (stool at the origin)."""
    x0, x1, z0, z1 = meta.seat_rect
    # Buttocks span z -0.12..0.02 and thighs to 0.30 in the body frame: centre the contacts.
    return synthetic_seated_points(frames, seat_height=meta.seat_height, position=((x0 + x1) / 2, (z0 + z1) / 2 - 0.09))


def test_correct_placement_passes(stool):
    mesh, meta = stool
    seated = _sitter_on(meta)
    report = verify_fit(mesh, np.eye(4), seated.points, seated.masks, seated.pelvis)
    assert report.ok, report
    assert report.mean_contact_distance < 0.01 and report.seat_hit_fraction == 1.0


def test_sunken_chair_fails_on_penetration(stool):
    mesh, meta = stool
    seated = _sitter_on(meta)
    raised = FitParams(yaw=0.0, tx=0.0, tz=0.0, scale=1.0, height_scale=1.0).object_to_world()
    raised[1, 3] = 0.05  # the seat top 5 cm into the buttocks
    report = verify_fit(mesh, raised, seated.points, seated.masks, seated.pelvis)
    assert not report.ok
    assert report.penetrating_frame_fraction == 1.0 and "penetrate" in report.reason


def test_chair_beside_the_body_fails_on_contact_and_ray(stool):
    mesh, meta = stool
    seated = _sitter_on(meta)
    beside = FitParams(yaw=0.0, tx=1.0, tz=0.0, scale=1.0, height_scale=1.0).object_to_world()
    report = verify_fit(mesh, beside, seated.points, seated.masks, seated.pelvis)
    assert not report.ok
    assert "contact" in report.reason and "below the pelvis" in report.reason
    assert report.seat_hit_fraction == 0.0


def test_seat_gaps_measure_the_seat_below_the_buttocks(stool):
    mesh, meta = stool
    pelvis = np.array([[0.0, 0.6, 0.0], [0.0, 0.6, 0.0], [2.0, 0.6, 0.0]])
    gaps = seat_gaps(mesh, pelvis, np.array([meta.seat_height, meta.seat_height + 0.04, 0.5]))
    assert gaps[:2] == pytest.approx([0.0, 0.04], abs=1e-5)
    assert np.isinf(gaps[2])
