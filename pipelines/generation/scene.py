"""The scene of one `generate` request, checked before any model loads: the room of a 3D-FRONT
house, its walkable grid, the target seat and its goal poses, the start, and the route."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from loco3dfront.floormap import FloorMap, rasterize_room
from loco3dfront.front import HouseFormatError, read_house
from loco3dfront.meshes import MeshLoadError
from loco3dfront.scene import FurnitureInstance, Room
from model.body.metrics import watertight_chair
from model.nav.goals import (
    STANDING_PELVIS_HEIGHT,
    NoApproachError,
    Pose,
    approach,
    heading_yaw,
    seat_forwards,
    sitting_pose,
)
from model.nav.paths import FPS, PathError, WalkGrid, read_path_csv, shortest_path, walking_speed
from pipelines.checks import UsageError
from sampaug.chair_source import SEATING_CATEGORIES
from sampaug.seat import NoSeatError, Seat, find_seat
from sampaug.watertight import ChairRejected


@dataclass(frozen=True)
class SeatGoals:
    """A seat of the room and the poses of sitting on it (world frame)."""

    chair: FurnitureInstance
    chair_mesh: trimesh.Trimesh  # watertight, world-placed
    seat: Seat
    nav_goal: Pose  # free floor in front of the seat, facing it
    seated: Pose


@dataclass(frozen=True)
class Scene:
    """Everything of one walk to a seat (and sitting on it) that does not need a model (world
    frame, metres); a walk to a pose has no seat (`goals` None, and so `chair`, `chair_mesh`,
    `seat`, `seated`)."""

    room: Room
    floor_map: FloorMap
    grid: WalkGrid
    goals: SeatGoals | None
    start: Pose
    nav_goal: Pose  # where the walk ends: the seat's approach, or the pose walked to
    route: np.ndarray  # (n, 2) xz from the start to the navigation goal
    speed: float

    @property
    def chair(self) -> FurnitureInstance | None:
        return None if self.goals is None else self.goals.chair

    @property
    def chair_mesh(self) -> trimesh.Trimesh | None:
        return None if self.goals is None else self.goals.chair_mesh

    @property
    def seat(self) -> Seat | None:
        return None if self.goals is None else self.goals.seat

    @property
    def seated(self) -> Pose | None:
        return None if self.goals is None else self.goals.seated


def _room(front: Path, future: Path, room_id: str) -> Room:
    try:
        house = read_house(front, future)
    except HouseFormatError as error:
        raise UsageError(f"--front {front}: {error}") from None
    rooms = {room.room_id: room for room in house.rooms}
    if room_id not in rooms:
        raise UsageError(f"--room {room_id}: no such room in {front} (rooms: {', '.join(sorted(rooms)) or 'none'})")
    return rooms[room_id]


def is_seating(item: FurnitureInstance) -> bool:
    """Whether a furniture instance is labelled as something to sit on."""
    return item.category in SEATING_CATEGORIES or item.super_category in ("Chair", "Sofa", "Pier/Stool")


def _seat_of(item: FurnitureInstance, room: Room, future: Path, option: str | None = None,
             ) -> tuple[trimesh.Trimesh, Seat]:
    try:
        mesh = watertight_chair(str(future), item.model_id).copy().apply_transform(item.to_world)
        return mesh, find_seat(mesh, item.to_world, room.floor_height)
    except (MeshLoadError, ChairRejected, NoSeatError) as error:
        raise UsageError(f"{option or f'--target {item.instance_id}'}: {item.category or item.model_id} has no seat: "
                         f"{error}") from None


def parse_pose(option: str, text: str, names: str) -> tuple[float, ...] | None:
    """`auto` -> None, else the comma-separated numbers `names` (e.g. X,Z,YAW; yaw in degrees,
    returned in radians, last)."""
    if text == "auto":
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != len(names.split(",")):
        raise UsageError(f"{option} {text}: expected {names} (metres, yaw in degrees) or auto")
    if not np.isfinite(values).all():
        raise UsageError(f"{option} {text}: not finite")
    return (*values[:-1], float(np.radians(values[-1])))


def _auto_start(grid: WalkGrid, reachable: np.ndarray, seat: Seat, margin: float, reach: float) -> np.ndarray:
    """The free reachable cell farthest from the seat within `reach` metres of it."""
    rows, cols = np.nonzero(reachable & (grid.clearance >= margin))
    centres = grid.centre(np.stack([rows, cols], axis=-1))
    distance = np.linalg.norm(centres - seat.centre, axis=-1)
    distance[distance > reach] = -1.0
    if distance.max() < 0:
        raise UsageError("--start auto: no free floor cell within reach of the chair")
    return centres[int(np.argmax(distance))]


def room_grid(front: Path, future: Path, room_id: str) -> tuple[Room, FloorMap, WalkGrid]:
    """The room `room_id` of a house file, its floor map and its walkable grid."""
    room = _room(front, future, room_id)
    floor_map = rasterize_room(room)
    x0, z0 = floor_map.origin
    return room, floor_map, WalkGrid(floor_map.walkable, floor_map.resolution, x0, z0)


def seating(room: Room, option: str, target: str, near: np.ndarray | None = None) -> FurnitureInstance:
    """The seat `target` (an instance id) of the room, or for `auto` the seat nearest to the xz
    point `near` (the first seat when None); a `UsageError` under `option` otherwise."""
    seats = [item for item in room.furniture if is_seating(item)]
    if target == "auto":
        if not seats:
            raise UsageError(f"{option} auto: {room.room_id} has no seating furniture")
        seats.sort(key=lambda i: 0.0 if near is None else float(np.linalg.norm(i.to_world[[0, 2], 3] - near)))
        return seats[0]
    by_id = {item.instance_id: item for item in room.furniture}
    if target not in by_id:
        raise UsageError(f"{option} {target}: no furniture instance {target!r} in {room.room_id} "
                         f"(seats: {', '.join(i.instance_id for i in seats) or 'none'})")
    chair = by_id[target]
    if not is_seating(chair):
        raise UsageError(f"{option} {target}: a {chair.category or chair.model_id}, not seating furniture "
                         f"(seats: {', '.join(i.instance_id for i in seats) or 'none'})")
    return chair


def seat_goals(chair: FurnitureInstance, room: Room, future: Path, grid: WalkGrid, reachable: np.ndarray,
               margin: float, option: str | None = None) -> SeatGoals:
    """The seat of `chair` and its approach (in the `reachable` cells) and seated poses; a
    `UsageError` under `option` (default: --target and the chair) when it has none."""
    option = option or f"--target {chair.instance_id}"
    chair_mesh, seat = _seat_of(chair, room, future, option)
    try:
        goal, seated = approach(seat, grid, reachable, margin)
    except NoApproachError as error:
        raise UsageError(f"{option}: {error}") from None
    return SeatGoals(chair, chair_mesh, seat, goal, seated)


def route_between(grid: WalkGrid, start: np.ndarray, goal: np.ndarray, margin: float, option: str) -> np.ndarray:
    """A shortest route (n, 2) from the xz `start` to `goal` (`shortest_path`); a start off the
    free floor (e.g. where a person stood up in front of a seat) first steps to the nearest
    free cell from which the goal is reachable. A `UsageError` under `option` otherwise."""
    start = np.asarray(start, float)
    try:
        if grid.free(start):
            return shortest_path(grid, start, goal, margin)
        rows, cols = np.nonzero(grid.reachable(goal))
        if not len(rows):
            raise PathError(f"the goal {np.round(goal, 3).tolist()} is not on the walkable floor")
        centres = grid.centre(np.stack([rows, cols], axis=-1))
        entry = centres[int(np.argmin(np.linalg.norm(centres - start, axis=-1)))]
        return np.concatenate([start[None], shortest_path(grid, entry, goal, margin)])
    except PathError as error:
        raise UsageError(f"{option}: {error}") from None


def prepare_scene(front: Path, future: Path, room_id: str, target: str, start: str, nav_text: str,
                  interact_text: str, path: str, margin: float, max_frames: int, nav_goal: str = "auto",
                  sit_pose: str = "auto") -> Scene:
    """Read and check the request's inputs; every problem is a `UsageError` naming it.
    `nav_goal` (X,Z,YAW) and `sit_pose` (X,Y,Z,YAW) replace the poses found from the seat."""
    for option, text in (("--nav-text", nav_text), ("--interact-text", interact_text)):
        if not text.strip():
            raise UsageError(f"{option}: the text is empty")
    user_path = None
    if path != "astar":
        try:
            user_path = read_path_csv(Path(path))
        except PathError as error:
            raise UsageError(f"--path {error}") from None
    start_pose = parse_pose("--start", start, "X,Z,YAW")
    goal_pose = parse_pose("--nav-goal", nav_goal, "X,Z,YAW")
    seated_pose = parse_pose("--sit-pose", sit_pose, "X,Y,Z,YAW")
    room, floor_map, grid = room_grid(front, future, room_id)
    check_start(grid, start_pose, start, room_id)
    chair = seating(room, "--target", target, np.array(start_pose[:2]) if start_pose else None)
    reachable = grid.reachable(np.array(start_pose[:2])) if start_pose else grid.walkable
    if goal_pose is None:
        goals = seat_goals(chair, room, future, grid, reachable, margin)
    else:
        chair_mesh, seat = _seat_of(chair, room, future)
        if not grid.free(np.array(goal_pose[:2])) or not reachable[grid.cell(np.array(goal_pose[:2]))]:
            raise UsageError(f"--nav-goal {nav_goal}: not on walkable floor that the start can reach")
        goal = Pose(np.array([goal_pose[0], STANDING_PELVIS_HEIGHT, goal_pose[1]]), goal_pose[2])
        goals = SeatGoals(chair, chair_mesh, seat, goal,
                          sitting_pose(seat, seat_forwards(seat)[0]))
    if seated_pose is not None:
        goals = dataclasses.replace(goals, seated=Pose(np.array(seated_pose[:3]), seated_pose[3]))
    speed = walking_speed(nav_text)
    start_pose = start_pose or auto_start(grid, goals, margin, speed, max_frames)
    start_xz = np.array(start_pose[:2])
    route = route_between(grid, start_xz, goals.nav_goal.position[[0, 2]], margin, f"--start {start}") \
        if user_path is None else np.concatenate([start_xz[None], user_path, goals.nav_goal.position[None, [0, 2]]])
    return Scene(room, floor_map, grid, goals, Pose(np.array([start_pose[0], room.floor_height, start_pose[1]]),
                                                    float(start_pose[2])), goals.nav_goal, route, speed)


def check_start(grid: WalkGrid, start_pose: tuple[float, ...] | None, start: str, room_id: str) -> None:
    """A `UsageError` when a given start (X, Z, YAW) is not on the room's walkable floor."""
    if start_pose is not None and not grid.free(np.array(start_pose[:2])):
        raise UsageError(f"--start {start}: ({start_pose[0]}, {start_pose[1]}) is not on the walkable floor of "
                         f"{room_id} (inside furniture or outside the room)")


def auto_start(grid: WalkGrid, goals: SeatGoals, margin: float, speed: float, max_frames: int) -> tuple[float, ...]:
    """`--start auto`: X, Z, YAW of the free cell farthest from the seat that a walk of at most
    0.8 of `max_frames` reaches, facing the navigation goal."""
    goal = goals.nav_goal.position[[0, 2]]
    xz = _auto_start(grid, grid.reachable(goal), goals.seat, margin, 0.8 * speed * (max_frames - 1) / FPS)
    return xz[0], xz[1], heading_yaw(goal - xz)
