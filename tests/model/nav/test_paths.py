import numpy as np
import pytest

from model.nav.paths import PathError, WalkGrid, frames_for, read_path_csv, resample_path, shortest_path, walking_speed


def _wall_with_gap() -> WalkGrid:
    walkable = np.ones((60, 60), dtype=bool)
    walkable[:, 29:31] = False  # a wall along z at x = 2.9..3.1 m
    walkable[45:53, 29:31] = True  # with a 0.4 m gap at z = 4.5..5.3 m
    return WalkGrid(walkable, 0.1, 0.0, 0.0)


def test_shortest_path_goes_through_the_gap_of_a_wall():
    grid = _wall_with_gap()
    path = shortest_path(grid, np.array([1.0, 1.0]), np.array([5.0, 1.0]), margin=0.3)
    assert np.allclose(path[0], [1.0, 1.0]) and np.allclose(path[-1], [5.0, 1.0])
    dense = resample_path(path, 400)
    assert all(grid.free(p) for p in dense)
    crossing = dense[np.argmin(np.abs(dense[:, 0] - 3.0))]
    assert 4.5 <= crossing[1] <= 5.3


def test_shortest_path_refuses_blocked_and_unreachable_ends():
    grid = _wall_with_gap()
    with pytest.raises(PathError, match="start"):
        shortest_path(grid, np.array([3.0, 1.0]), np.array([5.0, 1.0]))
    closed = WalkGrid(np.where(np.arange(60)[None, :] // 2 == 15, False, grid.walkable), 0.1, 0.0, 0.0)
    with pytest.raises(PathError, match="no walkable route"):
        shortest_path(closed, np.array([1.0, 1.0]), np.array([5.0, 1.0]))


def test_resampling_at_the_walking_speed_of_the_text():
    points = np.array([[0.0, 0.0], [2.2, 0.0]])
    assert walking_speed("walk slowly to the chair") == 0.7 and walking_speed("run to it") == 1.6
    assert frames_for(points, 1.1, 196) == 41 and frames_for(points * 100, 1.1, 196) == 196
    frames = resample_path(points, 5)
    np.testing.assert_allclose(frames[:, 0], [0.0, 0.55, 1.1, 1.65, 2.2])


def test_path_csv_refuses_nan_short_and_malformed_files(tmp_path):
    good = tmp_path / "good.csv"
    good.write_text("x,z\n0,0\n1,2\n")
    np.testing.assert_allclose(read_path_csv(good), [[0, 0], [1, 2]])
    for name, text, reason in (("nan.csv", "0,0\nnan,1\n", "NaN"), ("one.csv", "x,z\n0,0\n", "at least 2"),
                               ("bad.csv", "0,0,0\n1,1,1\n", "two numbers")):
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(PathError, match=f"{name}.*{reason}"):
            read_path_csv(path)
