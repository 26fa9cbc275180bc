"""Plans of `generate --plan PLAN.json`: a person who sits, stands up, walks on and sits again.

A plan is a JSON list of steps (or an object `{"steps": [...]}`), each one of:

    {"sit": TARGET, "text": ..., "walk_text": ...}  walk to the seat (unless the person already
                                                    stands in front of it) and sit down on it
    {"stand_up": true, "text": ...}                 stand up from the seat the person sits on
    {"walk_to": TARGET | "X,Z,YAW" | [X, Z, YAW], "text": ...}
                                                    walk to the free floor in front of a seat,
                                                    or to a pose (metres, yaw in degrees)

TARGET is a seat's room-child `instanceid` (e.g. furniture/3) or `auto` (the seat nearest to
where the person is). A walk's text defaults to `--nav-text`, sitting's to `--interact-text`,
standing up's to `STAND_UP_TEXT`. A step that needs the person on their feet while they sit
(walk_to, sit on another seat) stands them up first: an implied stand_up, reported as such.

The plan is checked whole before any model loads (every seat, every approach, every route from
where the person will be); each walk is routed again at run time from where the person
actually stands.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from loco3dfront.floormap import FloorMap
from loco3dfront.scene import Room
from model.nav.goals import STANDING_PELVIS_HEIGHT, Pose
from model.nav.paths import WalkGrid, walking_speed
from pipelines.checks import UsageError
from pipelines.generation.scene import (
    Scene,
    SeatGoals,
    auto_start,
    check_start,
    parse_pose,
    route_between,
    seat_goals,
    seating,
)

STAND_UP_TEXT = "a person stands up from the chair"
# The SAMP augmentation's stand_up_from_sitting segments end a median 0.46 m (10th-90th
# percentile 0.44-0.47) in front of the seated pelvis with the heading unchanged; the standing
# goal is the first free floor from there on, up to `STAND_UP_REACH_M`.
STAND_UP_STEP_M = 0.46
STAND_UP_REACH_M = 1.0
STAND_UP_ANGLES = np.radians([0, 30, -30, 60, -60, 90, -90])
STEP_KINDS = ("sit", "stand_up", "walk_to")


@dataclass(frozen=True)
class PlanStep:
    """One step of a plan file; `target` a seat id (sit, walk_to a seat), `pose` X, Z, YAW in
    radians (walk_to a pose), `walk_text` the walk of a sit step."""

    kind: Literal["sit", "stand_up", "walk_to"]
    text: str
    target: str | None = None
    pose: tuple[float, float, float] | None = None
    walk_text: str | None = None


@dataclass(frozen=True)
class Leg:
    """One segment of the motion: a walk (its scene's start, route and goal), sitting down on or
    standing up from its scene's seat; `step` the plan step (1-based) it carries out, `implied`
    when the plan did not name it."""

    kind: Literal["walk", "sit", "stand_up"]
    text: str
    step: int
    implied: bool
    scene: Scene


def _text(where: str, step: dict, key: str, default: str) -> str:
    text = step.get(key, default)
    if not isinstance(text, str) or not text.strip():
        raise UsageError(f"{where}: {key!r} must be a non-empty text" if key in step else
                         f"{where}: no {key!r} and no default text for it (--nav-text / --interact-text)")
    return text


def _step(where: str, step: object, nav_text: str, interact_text: str) -> PlanStep:
    if not isinstance(step, dict):
        raise UsageError(f"{where}: a step is an object like {{\"sit\": \"furniture/3\"}}, got {step!r}")
    kinds = [k for k in STEP_KINDS if k in step]
    unknown = sorted(set(step) - {*STEP_KINDS, "text", "walk_text"})
    if len(kinds) != 1 or unknown:
        raise UsageError(f"{where}: a step has exactly one of {', '.join(STEP_KINDS)} and only text, walk_text "
                         f"beside it (got {', '.join(map(repr, step)) or 'nothing'})")
    kind, value = kinds[0], step[kinds[0]]
    if kind == "stand_up":
        if value is not True:
            raise UsageError(f"{where}: stand_up takes true, got {value!r}")
        return PlanStep(kind, _text(where, step, "text", STAND_UP_TEXT))
    if "walk_text" in step and kind != "sit":
        raise UsageError(f"{where}: walk_text belongs to a sit step (a walk_to step's text is its walk)")
    if kind == "sit":
        if not isinstance(value, str) or not value:
            raise UsageError(f"{where}: sit takes a seat's instance id or auto, got {value!r}")
        walk_text = _text(where, step, "walk_text", nav_text) if "walk_text" in step or nav_text.strip() else None
        return PlanStep(kind, _text(where, step, "text", interact_text), target=value, walk_text=walk_text)
    text = _text(where, step, "text", nav_text)
    if isinstance(value, list):
        value = ",".join(map(str, value))
    if not isinstance(value, str) or not value:
        raise UsageError(f"{where}: walk_to takes a seat's instance id, auto or X,Z,YAW, got {value!r}")
    if "," not in value:  # instance ids hold no commas
        return PlanStep(kind, text, target=value)
    return PlanStep(kind, text, pose=parse_pose(f"{where}: walk_to", value, "X,Z,YAW"))


def read_plan(path: Path, nav_text: str = "", interact_text: str = "") -> list[PlanStep]:
    """The steps of a plan file, or a `UsageError` naming the file, the step and the reason."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as error:
        raise UsageError(f"--plan {path}: cannot read it ({error.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"--plan {path}: not JSON ({error})") from None
    steps = data.get("steps") if isinstance(data, dict) else data
    if not isinstance(steps, list) or not steps:
        raise UsageError(f"--plan {path}: expected a non-empty list of steps (or an object with one under \"steps\")")
    return [_step(f"--plan {path} step {i}", step, nav_text, interact_text) for i, step in enumerate(steps, 1)]


def standing_pose(grid: WalkGrid, seated: Pose, height: float) -> Pose | None:
    """Where a person seated at `seated` stands up to: `STAND_UP_STEP_M` ahead of the seated
    pelvis, or the first free cell from there up to `STAND_UP_REACH_M` straight ahead, then
    turned by `STAND_UP_ANGLES` (a dining chair at its table: out to the side); None when none is
    free. At pelvis `height`, facing as seated."""
    for angle in STAND_UP_ANGLES:
        direction = np.array([np.sin(seated.yaw + angle), np.cos(seated.yaw + angle)])
        for distance in np.arange(STAND_UP_STEP_M, STAND_UP_REACH_M + 1e-9, 0.05):
            point = seated.position[[0, 2]] + distance * direction
            if grid.free(point):
                return Pose(np.array([point[0], height, point[1]]), float(seated.yaw))
    return None


def walk_scene(base: Scene, start: Pose, text: str, margin: float, option: str) -> Scene:
    """`base` (its room, goal and seat) walked from the world pose `start` (pelvis xz, yaw),
    routed from there (`route_between`)."""
    xz = start.position[[0, 2]]
    route = route_between(base.grid, xz, base.nav_goal.position[[0, 2]], margin, option)
    return Scene(base.room, base.floor_map, base.grid, base.goals,
                 Pose(np.array([xz[0], base.room.floor_height, xz[1]]), float(start.yaw)), base.nav_goal,
                 route, walking_speed(text))


def _first_seat(steps: list[PlanStep]) -> str:
    for step in steps:
        if step.target is not None:
            return step.target
    raise UsageError("--start auto: the plan names no seat to start near; give --start X,Z,YAW")


def plan_legs(steps: list[PlanStep], room: Room, floor_map: FloorMap, grid: WalkGrid, future: Path, start: str,
              margin: float, max_frames: int, plan: Path) -> list[Leg]:
    """The legs of a plan in a room, each checked (`UsageError` naming the step): seats, their
    approaches reachable from where the person will be, routes, room to stand up."""
    start_pose = parse_pose("--start", start, "X,Z,YAW")
    check_start(grid, start_pose, start, room.room_id)
    goals_of: dict[str, SeatGoals] = {}

    def goals(target: str, option: str, near: np.ndarray | None) -> SeatGoals:
        chair = seating(room, option, target, near)
        if chair.instance_id not in goals_of:
            reachable = grid.reachable(near) if near is not None else grid.walkable
            goals_of[chair.instance_id] = seat_goals(chair, room, future, grid, reachable, margin,
                                                     f"{option} {chair.instance_id}")
        return goals_of[chair.instance_id]

    if start_pose is None:
        first = goals(_first_seat(steps), f"--plan {plan} step 1: {steps[0].kind}", None)
        start_pose = auto_start(grid, first, margin, walking_speed(steps[0].walk_text or steps[0].text), max_frames)
    position = Pose(np.array([start_pose[0], room.floor_height, start_pose[1]]), float(start_pose[2]))
    legs: list[Leg] = []
    seated_on: Scene | None = None  # the seat's scene while the person sits
    in_front_of: Scene | None = None  # the walk's scene while the person stands at a seat's approach

    def walk_to(scene: Scene, text: str, number: int, implied: bool, where: str) -> Scene:
        leg = walk_scene(scene, position, text, margin, where)
        legs.append(Leg("walk", text, number, implied, leg))
        return leg

    for number, step in enumerate(steps, 1):
        where = f"--plan {plan} step {number}"
        if step.kind == "stand_up" and seated_on is None:
            raise UsageError(f"{where}: stand_up, but the person is not seated there")
        if seated_on is not None:
            standing = standing_pose(grid, seated_on.seated, seated_on.nav_goal.position[1])
            if standing is None:
                raise UsageError(f"{where}: no free floor within {STAND_UP_REACH_M} m in front of or beside "
                                 f"{seated_on.chair.instance_id} to stand up on")
            legs.append(Leg("stand_up", step.text if step.kind == "stand_up" else STAND_UP_TEXT, number,
                            step.kind != "stand_up", seated_on))
            position, seated_on, in_front_of = standing, None, None
            if step.kind == "stand_up":
                continue
        xz = position.position[[0, 2]]
        if step.pose is not None:
            goal = Pose(np.array([step.pose[0], STANDING_PELVIS_HEIGHT, step.pose[1]]), step.pose[2])
            if not grid.free(np.array(step.pose[:2])):
                raise UsageError(f"{where}: walk_to ({step.pose[0]}, {step.pose[1]}) is not on the walkable floor")
            base = Scene(room, floor_map, grid, None, position, goal, np.zeros((0, 2)), 0.0)
            walk_to(base, step.text, number, False, where)
            position, in_front_of = goal, None
            continue
        seat = goals(step.target, f"{where}: {step.kind}", xz)
        base = Scene(room, floor_map, grid, seat, position, seat.nav_goal, np.zeros((0, 2)), 0.0)
        at_seat = in_front_of is not None and in_front_of.chair.instance_id == seat.chair.instance_id
        if step.kind == "walk_to" or not at_seat:
            if step.kind == "sit" and step.walk_text is None:
                raise UsageError(f"{where}: the walk to {seat.chair.instance_id} has no text (walk_text, or --nav-text)")
            in_front_of = walk_to(base, step.text if step.kind == "walk_to" else step.walk_text, number,
                                  step.kind == "sit", where)
            position = Pose(seat.nav_goal.position, seat.nav_goal.yaw)
        if step.kind == "sit":
            legs.append(Leg("sit", step.text, number, False, in_front_of))
            seated_on, in_front_of = in_front_of, None
    return legs


def single_legs(scene: Scene, nav_text: str, interact_text: str) -> list[Leg]:
    """The legs of a plain `generate`: walk to the seat, sit on it."""
    return [Leg("walk", nav_text, 1, False, scene), Leg("sit", interact_text, 1, False, scene)]

