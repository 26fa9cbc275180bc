"""Procedural sitting takes (SAMP-like): walk to a seat, turn round, sit down, stay seated in a
style, stand up, walk away; one to three cycles per take. `synthesize_sitting_take`."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from motion.seeding import item_rng
from motion.synth.body import ArmPlan, BodyPlan, solve_body
from motion.synth.captions import take_captions
from motion.synth.clip import SynthTake
from motion.synth.footsteps import ANKLE_BEHIND, FootTrack, foot_axes
from motion.synth.frames import heading, minimum_jerk, normalize
from motion.synth.gait import Person
from motion.synth.ik import max_reach
from motion.synth.paths import FPS
from motion.synth.posing import bone_length
from motion.synth.seated import (
    LEAN_BACK_PITCH, LEAN_BACK_SLIDE, PELVIS_ABOVE_SEAT, STYLES, crossed_leg, elbow_poles,
    feet_forward, hand_targets,
)
from motion.synth.takepath import TURN_S, Walk, concatenate, hold_frames, walk_frames
from motion.synth.walking import plan_walking

MIN_TAKE_S, MAX_TAKE_S = 20.0, 60.0
STYLE_BLEND_S = 0.8
SIT_LEAN = np.radians(38)  # trunk flexion peak while sitting down / standing up


@dataclass(frozen=True)
class Seat:
    """The seat surface point under the seated pelvis (y = seat height) and its facing yaw."""

    position: np.ndarray
    facing: float

    @property
    def height(self) -> float:
        """Seat height (m)."""
        return float(self.position[1])


@dataclass(frozen=True)
class Cycle:
    """Frame boundaries of one sit: sitting down [sit, seated), seated [seated, stand),
    standing up [stand, up); styles are (name, start, end) frame ranges while seated."""

    sit: int
    seated: int
    stand: int
    up: int
    styles: tuple[tuple[str, int, int], ...]
    crossed_side: float


def _sample_styles(rng: np.random.Generator, start: int, end: int) -> tuple[tuple[str, int, int], ...]:
    """One or two consecutive styles filling the seated interval."""
    first = str(rng.choice(STYLES))
    if end - start < 8 * FPS or rng.random() < 0.5:
        return ((first, start, end),)
    second = str(rng.choice([s for s in STYLES if s != first]))
    split = int(rng.uniform(0.35, 0.65) * (end - start)) + start
    return ((first, start, split), (second, split, end))


def _ramp(t: np.ndarray, start: float, end: float, blend: float) -> np.ndarray:
    """Smooth 0 -> 1 at `start` and back to 0 at `end` (frames), over `blend` frames."""
    return minimum_jerk((t - start) / blend) - minimum_jerk((t - end + blend) / blend)


@dataclass(frozen=True)
class SitProfiles:
    """Per-frame amounts: back/down progress onto the seat, extra trunk lean (rad), and one
    weight per style."""

    back: np.ndarray
    down: np.ndarray
    lean: np.ndarray
    style: dict[str, np.ndarray]


def sit_profiles(cycles: list[Cycle], num_frames: int) -> SitProfiles:
    """Sitting-down and standing-up kinematics: the trunk flexes forward while the pelvis moves
    back, then down onto the seat (reversed to stand: lean, seat-off, rise over the feet)."""
    t = np.arange(num_frames, dtype=float)
    back, down, lean = np.zeros(num_frames), np.zeros(num_frames), np.zeros(num_frames)
    style = {name: np.zeros(num_frames) for name in STYLES}
    blend = STYLE_BLEND_S * FPS
    for c in cycles:
        u = (t - c.sit) / (c.seated - c.sit)
        inside = (u >= 0) & (u < 1)
        back[inside] = minimum_jerk(u[inside] / 0.8)
        down[inside] = minimum_jerk((u[inside] - 0.15) / 0.85)
        lean[inside] = SIT_LEAN * np.sin(np.pi * np.clip(u[inside] / 0.9, 0, 1)) ** 2
        seated = (t >= c.seated) & (t < c.stand)
        back[seated] = down[seated] = 1.0
        u = (t - c.stand) / (c.up - c.stand)
        inside = (u >= 0) & (u < 1)
        back[inside] = 1 - minimum_jerk((u[inside] - 0.3) / 0.7)
        down[inside] = 1 - minimum_jerk((u[inside] - 0.3) / 0.65)
        lean[inside] = SIT_LEAN * np.sin(np.pi * np.clip(u[inside] / 0.85, 0, 1)) ** 2
        for name, start, end in c.styles:
            first = start == c.seated
            last = end == c.stand
            s = start - (c.seated - c.sit) * 0.5 if first else start
            e = end + (c.up - c.stand) * 0.3 if last else end
            style[name] = np.maximum(style[name], _ramp(t, s, e, blend))
    return SitProfiles(back, down, lean, style)


def _crossed_feet(plan: BodyPlan, cycles: list[Cycle], weight: np.ndarray, seat: Seat,
                  pelvis: np.ndarray) -> tuple[tuple[FootTrack, FootTrack], tuple[np.ndarray, ...]]:
    """Feet and knee fronts with the crossing leg lifted over the other while `weight` > 0."""
    feet, fronts = list(plan.feet), list(plan.knee_front)
    side_of = np.zeros(len(weight))
    for c in cycles:
        side_of[c.sit:c.up] = c.crossed_side
    for k, side in enumerate((1.0, -1.0)):
        w = np.where(side_of == side, weight, 0.0)
        if not np.any(w > 0):
            continue
        ankle, front = crossed_leg(pelvis, seat.facing, side)
        foot = feet[k]
        hang_dir, hang_up = foot_axes(np.full(len(w), -0.5), np.full(len(w), seat.facing), k)
        wk = w[:, None]
        feet[k] = replace(
            foot, ankle=(1 - wk) * foot.ankle + wk * ankle,
            toe_direction=normalize((1 - wk) * foot.toe_direction + wk * hang_dir),
            up=normalize((1 - wk) * foot.up + wk * hang_up), swinging=foot.swinging | (w > 0),
        )
        fronts[k] = normalize((1 - wk) * fronts[k] + wk * front)
    return (feet[0], feet[1]), tuple(fronts)


def apply_sitting(plan: BodyPlan, seat: Seat, cycles: list[Cycle]) -> BodyPlan:
    """Overlay sitting down, seated styles and standing up on a plan that stands at the seat."""
    n = plan.pelvis.shape[0]
    p = sit_profiles(cycles, n)
    forward = heading(seat.facing)
    seated_y = seat.height + PELVIS_ABOVE_SEAT
    pelvis = plan.pelvis.copy()
    stand_xz = plan.pelvis.copy()
    slide = LEAN_BACK_SLIDE * p.style["leaning_back"][:, None] * forward
    pelvis[:, [0, 2]] += p.back[:, None] * (seat.position[[0, 2]] - stand_xz[:, [0, 2]]) + slide[:, [0, 2]]
    pelvis[:, 1] += p.down * (seated_y - pelvis[:, 1])
    t = np.arange(n) / FPS
    breathing = 0.015 * np.sin(2 * np.pi * 0.25 * t) * p.down
    recline = LEAN_BACK_PITCH * p.style["leaning_back"]
    pelvis_angles = plan.pelvis_angles.copy()
    spine_angles = plan.spine_angles.copy()
    pelvis_angles[:, 1] += 0.45 * p.lean - 0.08 * p.down + 0.3 * recline
    spine_angles[:, 1] += 0.55 * p.lean + 0.7 * recline + breathing
    head_angles = plan.head_angles.copy()
    head_angles[:, 1] = -0.6 * (pelvis_angles[:, 1] + spine_angles[:, 1]) + np.radians(6)

    hand_names = ("hands_on_lap", "arms_crossed", "leaning_back")
    weights = np.stack([p.style[s] for s in hand_names])
    # Legs-crossed sits with the hands on the lap.
    weights[0] += p.style["legs_crossed"]
    total = weights.sum(0)
    hands = np.zeros((n, 2, 3))
    poles = np.zeros((n, 2, 3))
    for name, w in zip(hand_names, weights):
        share = (w / np.maximum(total, 1e-9))[:, None, None]
        hands += share * hand_targets(name, pelvis, seat.facing)
        poles += share * elbow_poles(name, seat.facing, n)
    arm_weight = np.clip(total, 0, 1)
    arms = ArmPlan(plan.arms.flexion, plan.arms.abduction, plan.arms.elbow, hands,
                   np.stack([arm_weight, arm_weight], axis=1), normalize(poles + 1e-9))
    feet, fronts = _crossed_feet(plan, cycles, p.style["legs_crossed"], seat, pelvis)
    return plan.with_updates(pelvis=pelvis, pelvis_angles=pelvis_angles, spine_angles=spine_angles,
                             head_angles=head_angles, arms=arms, feet=feet, knee_front=fronts)


@dataclass(frozen=True)
class TakeSchedule:
    """The take's walks and holds with their phase boundaries (frames)."""

    path_parts: list
    phases: list[tuple[str, int, int]]
    cycles: list[Cycle]


def _far_point(seat: Seat, rng: np.random.Generator) -> np.ndarray:
    """A point 2.5-4.5 m in front of the seat (within 70 degrees of its facing)."""
    yaw = seat.facing + rng.uniform(-1.2, 1.2)
    return seat.position[[0, 2]] + rng.uniform(2.5, 4.5) * np.array([np.sin(yaw), np.cos(yaw)])


def schedule_take(seat: Seat, stand_xz: np.ndarray, rng: np.random.Generator) -> TakeSchedule:
    """Walks, turns, sits and stands filling 20-60 s (re-drawn, deterministically, until the
    walks' random lengths land the total inside that range)."""
    while True:
        schedule = _draw_schedule(seat, stand_xz, rng)
        if MIN_TAKE_S * FPS <= schedule.phases[-1][2] <= MAX_TAKE_S * FPS:
            return schedule


def _draw_schedule(seat: Seat, stand_xz: np.ndarray, rng: np.random.Generator) -> TakeSchedule:
    target = rng.uniform(MIN_TAKE_S + 2.0, MAX_TAKE_S - 4.0)
    cycles_wanted = int(np.clip(round(target / 17), 1, 3))
    parts, phases, cycles = [], [], []
    frame = 0
    here = _far_point(seat, rng)
    facing = float(np.arctan2(*(stand_xz - here)))
    speed = float(rng.uniform(0.9, 1.3))
    for k in range(cycles_wanted):
        approach = Walk(here, stand_xz, speed, facing, end_facing=seat.facing,
                        turn_left=bool(rng.random() < 0.5), bend=float(rng.uniform(-0.15, 0.15)))
        pos, fac = walk_frames(approach)
        parts.append((pos, fac))
        turn_start = frame + len(pos) - int(TURN_S * FPS)
        phases += [("walking", frame, turn_start), ("turning", turn_start, frame + len(pos))]
        frame += len(pos)
        sit = frame
        seated = sit + int(rng.uniform(1.6, 2.4) * FPS)
        remaining = max(target - (frame / FPS) - 4.0 * (cycles_wanted - k), 3.0)
        seated_s = float(np.clip(rng.uniform(0.5, 1.0) * remaining / (cycles_wanted - k), 3.0, 15.0))
        stand = seated + int(seated_s * FPS)
        up = stand + int(rng.uniform(1.5, 2.2) * FPS)
        cycles.append(Cycle(sit, seated, stand, up, _sample_styles(rng, seated, stand),
                            float(rng.choice([1.0, -1.0]))))
        phases += [("sitting_down", sit, seated), ("seated", seated, stand),
                   ("standing_up", stand, up)]
        parts.append(hold_frames(pos[-1], seat.facing, up - sit))
        frame = up
        here = _far_point(seat, rng)
        away = Walk(stand_xz, here, speed, seat.facing, bend=float(rng.uniform(-0.15, 0.15)))
        pos, fac = walk_frames(away)
        parts.append((pos, fac))
        phases.append(("walking", frame, frame + len(pos)))
        frame += len(pos)
        facing = float(fac[-1])
    return TakeSchedule(parts, phases, cycles)


def _sidecar(take_id: str, seat: Seat, schedule: TakeSchedule, num_frames: int) -> dict:
    def span(start: int, end: int) -> dict:
        return {"start_frame": int(start), "end_frame": int(end),
                "start_s": round(start / FPS, 3), "end_s": round(end / FPS, 3)}

    return {
        "take_id": take_id, "fps": FPS, "num_frames": int(num_frames),
        "duration_s": round(num_frames / FPS, 3),
        "frame_ranges": "start inclusive, end exclusive",
        "seat": {
            "position": [round(float(v), 4) for v in seat.position],
            "height": round(seat.height, 4),
            "facing_yaw_rad": round(float(seat.facing), 4),
            "facing_direction": [round(float(v), 4) for v in heading(seat.facing)],
        },
        "phases": [{"name": name} | span(s, e) for name, s, e in schedule.phases],
        "styles": [{"style": name} | span(s, e) for c in schedule.cycles for name, s, e in c.styles],
        "crossed_leg": [("left" if c.crossed_side > 0 else "right") for c in schedule.cycles],
    }


def synthesize_sitting_take(take_id: str, seed: int, seed_key: str | None = None) -> SynthTake:
    """One sitting take of 20-60 s seeded by `(seed, seed_key)` (default: the take id), with its
    sidecar."""
    rng = item_rng(seed, take_id if seed_key is None else seed_key)
    height = float(rng.uniform(0.35, 0.75))
    facing = float(rng.uniform(-np.pi, np.pi))
    seat = Seat(np.array([rng.uniform(-1, 1), height, rng.uniform(-1, 1)]), facing)
    reach = float(max_reach(bone_length(4), bone_length(7), 30.0))
    ahead = feet_forward(height, reach) + ANKLE_BEHIND
    stand_xz = seat.position[[0, 2]] + ahead * np.array([np.sin(facing), np.cos(facing)])
    schedule = schedule_take(seat, stand_xz, rng)
    path = concatenate(schedule.path_parts)
    person = Person.sample(rng)
    plan = plan_walking(path, "walk", person, rng)
    plan = apply_sitting(plan, seat, schedule.cycles)
    local, joints = solve_body(plan)
    sidecar = _sidecar(take_id, seat, schedule, len(joints))
    captions = take_captions([([name for name, _, _ in c.styles], "left" if c.crossed_side > 0
                               else "right") for c in schedule.cycles], rng)
    sidecar["captions"] = captions
    params = {"seat_height": height, "cycles": len(schedule.cycles), "fps": FPS,
              "person": vars(person)}
    return SynthTake(clip_id=take_id, joints=joints, local_rotations=local,
                     root_positions=joints[:, 0].copy(), captions=captions, params=params,
                     sidecar=sidecar)
