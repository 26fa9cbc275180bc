import numpy as np
import pytest

from model.nav.goals import PREFERRED_APPROACH, NoApproachError, approach
from model.nav.paths import WalkGrid
from motion.geometry import rigid_transform
from sampaug.chairs import KINDS, build_chair, sample_chair_spec
from sampaug.seat import find_seat


def _room_with(kind: str, yaw: float, blocked_front: bool = False):
    mesh, _ = build_chair(sample_chair_spec(np.random.default_rng(0), KINDS[kind]))
    to_world = rigid_transform(yaw, [2.0, 0.0, 2.0])
    seat = find_seat(mesh.copy().apply_transform(to_world), to_world, 0.0)
    walkable = np.ones((40, 40), dtype=bool)
    walkable[16:24, 16:24] = False  # the chair's footprint
    if blocked_front:
        walkable[:, 24:] = False
    return seat, WalkGrid(walkable, 0.1, 0.0, 0.0)


@pytest.mark.parametrize("kind", ["dining", "arm", "sofa", "office"])
def test_goal_in_front_and_seated_pose_facing_away_from_the_back(kind):
    seat, grid = _room_with(kind, np.pi / 2)  # the seat faces +x
    goal, seated = approach(seat, grid, grid.reachable(np.array([0.5, 0.5])))
    assert goal.position[0] > 2.3 and grid.free(goal.position[[0, 2]], 0.2)
    assert abs(np.sin(goal.yaw) + 1) < 0.5  # the goal faces the chair (-x)
    assert abs(seated.yaw - np.pi / 2) < 1e-6 and abs(seated.position[1] - seat.height - 0.2) < 1e-9


def test_a_stool_may_be_approached_from_any_side_and_a_blocked_front_is_refused():
    seat, grid = _room_with("stool", np.pi / 2, blocked_front=True)
    goal, seated = approach(seat, grid, grid.reachable(np.array([0.5, 0.5])))
    assert goal.position[0] < 2.0 or abs(goal.position[2] - 2.0) > 0.3
    chair, grid = _room_with("dining", np.pi / 2, blocked_front=True)
    with pytest.raises(NoApproachError, match=r"no free floor .* seat at \(2\.06, 2\.0\) that") as error:
        approach(chair, grid, grid.reachable(np.array([0.5, 0.5])))
    assert "np." not in str(error.value)  # plain numbers, not numpy reprs


def test_the_goal_keeps_the_preferred_distance_where_the_floor_allows():
    seat, grid = _room_with("dining", np.pi / 2)  # the seat faces +x
    front = seat.centre + seat.edge(seat.forward) * seat.forward
    goal, _ = approach(seat, grid, grid.reachable(np.array([0.5, 0.5])))
    assert np.linalg.norm(goal.position[[0, 2]] - front) == pytest.approx(PREFERRED_APPROACH, abs=1e-6)
    # A cabinet straight ahead at that distance: the goal moves aside (another angle or distance).
    walkable = grid.walkable.copy()
    ahead = front + PREFERRED_APPROACH * seat.forward
    row, col = grid.cell(ahead)
    walkable[row - 4: row + 5, col - 2: col + 3] = False
    blocked = WalkGrid(walkable, 0.1, 0.0, 0.0)
    goal, _ = approach(seat, blocked, blocked.reachable(np.array([0.5, 0.5])))
    assert blocked.free(goal.position[[0, 2]], 0.2)
    assert np.linalg.norm(goal.position[[0, 2]] - ahead) > 0.3


def test_a_sofa_behind_a_table_is_sat_on_at_the_place_in_front_of_the_free_floor():
    from model.nav.goals import SEAT_PLACE_HALF_WIDTH, seat_places

    seat, grid = _room_with("sofa", np.pi / 2)  # the seat faces +x, its width along z
    places = seat_places(seat, np.array([1.0, 0.0]))
    assert places[0] == 0.0 and len(places) >= 3 and sorted(map(abs, places)) == list(map(abs, places))
    assert max(map(abs, places)) <= max(seat.edge(np.array([0.0, 1.0])), seat.edge(np.array([0.0, -1.0]))) - SEAT_PLACE_HALF_WIDTH
    walkable = grid.walkable.copy()
    walkable[8:21, 24:34] = False  # a table in front (+x) of the centre and the sofa's -z half
    table = WalkGrid(walkable, 0.1, 0.0, 0.0)
    goal, seated = approach(seat, table, table.reachable(np.array([0.5, 0.5])))
    shift = seated.position[2] - seat.centre[1]
    assert shift > 0.2  # the place towards +z, in front of the free floor
    assert abs(goal.position[2] - seated.position[2]) < 0.35  # walked to straight ahead of it
    # A dining chair has one place: its centre.
    chair, _ = _room_with("dining", np.pi / 2)
    assert seat_places(chair, np.array([1.0, 0.0])) == [0.0]
