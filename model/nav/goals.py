"""Goal poses of sitting down on a seat (`sampaug.seat.Seat`): the seated pelvis on the seat,
facing away from the back, and a navigation goal in front of it reachable on the walkable grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.nav.paths import WalkGrid
from motion.geometry import rounded
from sampaug.seat import Seat

PELVIS_ABOVE_SEAT = 0.2  # metres: a seated pelvis joint above the seat top (SAMP's seated rows)
PELVIS_BEHIND_CENTRE = 0.05  # metres towards the back from the seat's centroid
# Metres in front of the seat's front edge, in the order tried: nearest to 0.8 m first. The SAMP
# sitting segments start a median 2.0 m (a quarter of them under 0.94 m) from the seated pelvis;
# from 0.2-0.3 m in front of a sofa the interaction models splayed the legs into it (the body
# inside the sofa on 64-96% of the frames), from 0.8 m they sit (0-33%).
PREFERRED_APPROACH = 0.8
# Metres: the pelvis height of a standing navigation goal (the lifting imposes the model's own).
STANDING_PELVIS_HEIGHT = 0.9
APPROACH_DISTANCES = sorted((round(0.1 * k, 1) for k in range(3, 14)), key=lambda d: (abs(d - PREFERRED_APPROACH), -d))
APPROACH_ANGLES = np.radians([0, 20, -20, 40, -40, 60, -60])
# A seat wider than one person (a sofa, a bench) has places beside its centre: a sitting pelvis
# keeps this far (m) from the seat's side edges, and the places lie this far apart. In front of a
# sofa with a coffee table, the only free floor was off its end: sitting at the centre from there
# crossed the sofa (body points inside it on 94% of the frames).
SEAT_PLACE_HALF_WIDTH = 0.3
SEAT_PLACE_STEP = 0.25


class NoApproachError(ValueError):
    """No free, reachable place in front of the seat; the message says why."""


@dataclass(frozen=True)
class Pose:
    """A world pelvis pose: position (x, y, z) and heading yaw (forward = (sin, cos))."""

    position: np.ndarray
    yaw: float


def heading_yaw(direction: np.ndarray) -> float:
    """The yaw whose forward (sin, cos) is the xz `direction`."""
    return float(np.arctan2(direction[0], direction[1]))


def seat_forwards(seat: Seat) -> list[np.ndarray]:
    """The directions one may sit facing: away from the back, or for a backless seat its four
    sides (the chair's +z first, the model convention)."""
    if seat.forward is not None:
        return [seat.forward]
    z, x = seat.axes[1], seat.axes[0]
    return [z, -z, x, -x]


def sitting_pose(seat: Seat, forward: np.ndarray, beside: float = 0.0) -> Pose:
    """The seated pelvis on `seat` facing `forward`, `beside` metres to the sitter's left of
    the centre (a place of `seat_places`)."""
    xz = seat.centre - PELVIS_BEHIND_CENTRE * forward + beside * _left_of(forward)
    return Pose(np.array([xz[0], seat.height + PELVIS_ABOVE_SEAT, xz[1]]), heading_yaw(forward))


def _left_of(forward: np.ndarray) -> np.ndarray:
    """The xz direction to the left of a person facing `forward` (y up: forward x up)."""
    return np.array([forward[1], -forward[0]])


def seat_places(seat: Seat, forward: np.ndarray) -> list[float]:
    """Offsets (m, to the left of the centre) of the places one may sit at facing `forward`:
    the centre first, then every `SEAT_PLACE_STEP` towards the sides, nearest first, as long as
    `SEAT_PLACE_HALF_WIDTH` of the seat surface stays on either side of the pelvis."""
    left = _left_of(forward)
    reach_left, reach_right = seat.edge(left) - SEAT_PLACE_HALF_WIDTH, seat.edge(-left) - SEAT_PLACE_HALF_WIDTH
    places = [0.0]
    for k in range(1, 1 + int(max(reach_left, reach_right, 0.0) / SEAT_PLACE_STEP)):
        places += [side * k * SEAT_PLACE_STEP for side, reach in ((1, reach_left), (-1, reach_right))
                   if k * SEAT_PLACE_STEP <= reach]
    return places


def _rotated(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def approach(seat: Seat, grid: WalkGrid, reachable: np.ndarray, margin: float = 0.2,
             pelvis_height: float = STANDING_PELVIS_HEIGHT) -> tuple[Pose, Pose]:
    """(navigation goal, seated pose): the free cell (clearance `margin`) in front of a place
    of the seat (`seat_places`: a sofa has several) nearest to `PREFERRED_APPROACH` from its
    front edge (0.3 to 1.3 m), as straight ahead of the place as the floor allows (within 60
    degrees; at each angle the places nearest the centre first), in the `reachable` cells
    (H, W) bool (e.g. `grid.reachable(start)`), facing the place.

    Raises:
        NoApproachError: no such cell on any side one may sit facing.
    """
    for forward in seat_forwards(seat):
        places = seat_places(seat, forward)
        for distance in APPROACH_DISTANCES:
            for angle in APPROACH_ANGLES:
                direction = _rotated(forward, angle)
                for beside in places:
                    front = seat.centre + seat.edge(forward) * forward + beside * _left_of(forward)
                    point = front + distance * direction
                    if grid.free(point, margin) and reachable[grid.cell(point)]:
                        goal = Pose(np.array([point[0], pelvis_height, point[1]]), heading_yaw(-direction))
                        return goal, sitting_pose(seat, forward, beside)
    raise NoApproachError(f"no free floor within {max(APPROACH_DISTANCES):.1f} m in front of the seat at "
                          f"{rounded(seat.centre)} that the start can reach")
