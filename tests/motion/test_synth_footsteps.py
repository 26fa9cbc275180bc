"""Footstep planning: planted feet stay put, steps stop when the body stands still."""

import numpy as np

from motion.synth.footsteps import foot_track, initial_plants, plan_steps
from motion.synth.gait import ANKLE_HEIGHT, Person
from motion.synth.paths import integrate_path


def walk_stop_walk():
    speed = np.concatenate([np.full(60, 1.2), np.zeros(60), np.full(60, 1.2)])
    return integrate_path(speed, np.zeros(180))


def test_steps_alternate_and_pause_while_standing():
    path = walk_stop_walk()
    steps = plan_steps(path, "walk", Person())
    sides = [s.side for s in steps]
    assert sum(a == b for a, b in zip(sides, sides[1:])) <= 2  # alternating (restarts may repeat)
    lifts = np.array([s.lift for s in steps])
    # No step starts during the standstill (after both feet have closed up).
    assert not np.any((lifts > 3.8) & (lifts < 5.0))
    assert np.any(lifts > 6.0) and np.any(lifts < 3.0)
    for s in steps:
        assert s.land > s.lift and s.end.ankle[1] == ANKLE_HEIGHT


def test_planted_feet_do_not_move():
    path = walk_stop_walk()
    person = Person()
    steps = plan_steps(path, "walk", person)
    first = initial_plants(path, "walk", person)
    for side in (0, 1):
        track = foot_track(steps, first[side], side, path)
        flat = ~track.swinging & (track.heel_rise == 0)
        moves = np.linalg.norm(np.diff(track.ankle, axis=0), axis=1)
        assert np.all(moves[flat[1:] & flat[:-1]] < 1e-6)
        assert track.ankle[:, 1].min() >= ANKLE_HEIGHT - 1e-9


def test_turning_in_place_steps_and_rotates_feet():
    n = 60
    turn = np.zeros(n)
    turn[10:40] = np.pi / 1.5  # 180 degrees in 1.5 s, standing still
    path = integrate_path(np.zeros(n), turn)
    steps = plan_steps(path, "walk", Person())
    assert len(steps) >= 3
    final_yaws = {s.side: s.end.yaw for s in steps}
    assert all(abs(y - path.facing[-1]) < np.radians(20) for y in final_yaws.values())
