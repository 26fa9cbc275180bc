"""Footstep planning and planted-foot trajectories.

Each step lands where the body will be early in the foot's stance, so the root advances over
a planted foot. A planted foot does not move: its toe pivots in place at heel-off and its
ankle stays put while the foot rolls flat after heel strike. Swings start from rest, unroll
the foot at once so the toe clears the floor, and land either heel first with the toe still
high (walking, running) or with a vertical set-down (backward and side steps), so no foot
joint slides while it is within 5 cm of the floor.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from motion.geometry import yaw_matrix
from motion.synth.frames import (
    UP, early_ease, ease_to_speed, heading, left_of, minimum_jerk, wrap_angle,
)
from motion.synth.gait import ANKLE_HEIGHT, TOE_HEIGHT, GaitStyle, Person, gait_params
from motion.synth.paths import FPS, RootPath
from motion.synth.posing import bone_length

SIDES = (1.0, -1.0)  # left foot on +x of the body, right on -x
TOE_JOINTS = (10, 11)
# Ankles sit a few centimetres behind the body's line of support (mid-foot).
ANKLE_BEHIND = 0.04
STEP_TOLERANCE_M = 0.05
STEP_TOLERANCE_RAD = np.radians(10.0)
# Swing: flat-landing feet (no heel strike to lift the toe clear) end with a vertical set-down;
# heel strikers land still moving forward (at this share of their mean swing speed), so the
# foot keeps pace with the body instead of waiting out in front of it.
MAX_SETDOWN_FRACTION = 0.2
CLEAR_HEEL_STRIKE = np.radians(15.0)
HEEL_STRIKE_SPEED = 0.6
REFERENCE_STEP = 0.65
MIN_FOOT_GAP = 0.16  # ankle to ankle: two shoes side by side
LOOK_AHEAD_S = np.array([0.0, 0.25, 0.5])  # a step is sized for the speed over its duration


def flat_pitch(side: int) -> float:
    """Downward pitch of the ankle-to-toe bone when the foot is flat."""
    return float(np.arcsin((ANKLE_HEIGHT - TOE_HEIGHT) / bone_length(TOE_JOINTS[side])))


def foot_axes(pitch: np.ndarray, yaw: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Ankle-to-toe direction and foot up vector for a pitch (toe up > 0) relative to flat."""
    elevation = np.asarray(pitch) - flat_pitch(side)
    forward = heading(yaw)
    c, s = np.cos(elevation)[..., None], np.sin(elevation)[..., None]
    return c * forward + s * UP, c * UP - s * forward


@dataclass(frozen=True)
class Plant:
    """A flat foot: ankle position (3,) and yaw."""

    ankle: np.ndarray
    yaw: float


@dataclass(frozen=True)
class Step:
    """One swing of one foot (times in seconds, angles in radians)."""

    side: int
    lift: float
    land: float
    start: Plant
    end: Plant
    heel_off: float
    loading: float
    toe_off_angle: float
    heel_strike_angle: float
    swing_height: float


def plant_for(path: RootPath, side: int, t: float, half_width: float, toe_out: float) -> Plant:
    """Where foot `side` stands when the body is over it at time `t`."""
    pos, facing, _ = path.at(t)
    ankle = pos + SIDES[side] * half_width * left_of(facing) - ANKLE_BEHIND * heading(facing)
    ankle[1] = ANKLE_HEIGHT
    return Plant(ankle, facing + SIDES[side] * toe_out)


def _needs_step(current: Plant, target: Plant) -> bool:
    moved = np.linalg.norm((target.ankle - current.ankle)[[0, 2]]) > STEP_TOLERANCE_M
    return bool(moved or abs(wrap_angle(target.yaw - current.yaw)) > STEP_TOLERANCE_RAD)


def initial_plants(path: RootPath, style: GaitStyle, person: Person) -> list[Plant]:
    """Both feet standing under the body at the first frame."""
    width = float(gait_params(style, np.array(0.0), person).half_width)
    toe_out = np.radians(person.toe_out_deg)
    return [plant_for(path, side, 0.0, width, toe_out) for side in (0, 1)]


def plan_steps(path: RootPath, style: GaitStyle, person: Person) -> list[Step]:
    """Alternating steps that keep the feet under the moving body; none while standing still."""
    plants = initial_plants(path, style, person)
    toe_out = np.radians(person.toe_out_deg)
    last_land = [-1.0, -1.0]
    last_loading = [0.0, 0.0]
    end_time = (path.num_frames - 1) / FPS
    steps: list[Step] = []
    t, next_side = 0.0, None
    while t < end_time:
        speed = float(np.mean(np.interp(t + LOOK_AHEAD_S, path.times, path.speed)))
        g = gait_params(style, np.array(speed), person)
        step_time = 1.0 / float(g.cadence)
        swing = 2.0 * step_time * (1.0 - float(g.duty))
        land = t + swing
        anchor = land + float(g.anchor) * 2.0 * float(g.duty) * step_time
        width = float(g.half_width)
        targets = [plant_for(path, side, anchor, width, toe_out) for side in (0, 1)]
        if next_side is None:
            errors = [np.linalg.norm(targets[s].ankle - plants[s].ankle) for s in (0, 1)]
            order = [int(np.argmax(errors)), int(np.argmin(errors))]
        else:
            order = [next_side, 1 - next_side]
        chosen = None
        for side in order:
            rest = t - last_land[side] - last_loading[side]
            if rest >= 0.2 * step_time and _needs_step(plants[side], targets[side]):
                chosen = side
                break
        if chosen is None:
            t += 1.0 / FPS
            next_side = None
            continue
        start, end = plants[chosen], targets[chosen]
        length = float(np.linalg.norm((end.ankle - start.ankle)[[0, 2]]))
        scale = float(np.clip(length / REFERENCE_STEP, 0.25, 1.0))
        heel_off = min(0.5 * step_time, 0.8 * (t - last_land[chosen] - last_loading[chosen]))
        loading = 0.2 * step_time
        steps.append(Step(
            side=chosen, lift=t, land=land, start=start, end=end, heel_off=heel_off,
            loading=loading, toe_off_angle=float(g.toe_off) * scale,
            heel_strike_angle=float(g.heel_strike) * scale,
            swing_height=float(g.swing_height) * (0.5 + 0.5 * scale),
        ))
        plants[chosen] = end
        last_land[chosen], last_loading[chosen] = land, loading
        next_side = 1 - chosen
        t += step_time
    return steps


@dataclass(frozen=True)
class FootTrack:
    """Per-frame ankle target (N, 3), foot axes (N, 3) each, and (N,) each: swing flags, swing
    progress (0-1 during swings) and heel-off progress (0-1 during heel-off)."""

    ankle: np.ndarray
    toe_direction: np.ndarray
    up: np.ndarray
    swinging: np.ndarray
    swing_progress: np.ndarray
    heel_rise: np.ndarray


SWING_PEAK = 0.3


def separate_feet(feet: tuple[FootTrack, FootTrack], facing: np.ndarray,
                  min_gap: float = MIN_FOOT_GAP) -> tuple[FootTrack, FootTrack]:
    """Swing feet pass the other foot at least `min_gap` apart (ankle to ankle): where a swing
    would come closer or cross over, it is pushed out to its own side of the body, smoothly
    and never at lift-off or set-down."""
    left = left_of(facing)
    forward = heading(facing)
    out = []
    for k in (0, 1):
        foot, other = feet[k], feet[1 - k]
        delta = foot.ankle - other.ankle
        along = np.sum(delta * forward, axis=-1)
        beside = np.sum(delta * left, axis=-1) * SIDES[k]
        needed = np.sqrt(np.maximum(min_gap**2 - along**2, 0.0))
        push = np.maximum(needed - beside, 0.0) * np.sin(np.pi * foot.swing_progress) ** 2
        push = gaussian_filter1d(push, 1.5) * foot.swinging
        out.append(replace(foot, ankle=foot.ankle + (SIDES[k] * push)[:, None] * left))
    return out[0], out[1]


def _bump(u: np.ndarray) -> np.ndarray:
    """Swing-height profile: a quick rise to its peak early in the swing, then a slow descent."""
    return early_ease(u / SWING_PEAK) * (1.0 - minimum_jerk((u - SWING_PEAK) / (1 - SWING_PEAK)))


def _swing_path(path: RootPath, step: Step, start: np.ndarray, t: np.ndarray,
                travel: np.ndarray) -> np.ndarray:
    """Horizontal swing positions (n, 3): a straight line in the world near lift-off and
    set-down, carried round with the body in between, so that swings along curves and turns
    follow the arc instead of cutting across the other foot."""
    straight = start + (step.end.ankle - start) * travel[:, None]
    lift_pos, lift_facing, _ = path.at(step.lift)
    land_pos, land_facing, _ = path.at(step.land)
    rel_start = yaw_matrix(-lift_facing) @ (start - lift_pos)
    rel_end = yaw_matrix(-land_facing) @ (step.end.ankle - land_pos)
    frames = np.round(t * FPS).astype(int)
    rel = rel_start + (rel_end - rel_start) * travel[:, None]
    carried = path.position[frames] + np.einsum("nij,nj->ni", yaw_matrix(path.facing[frames]), rel)
    blend = np.sin(np.pi * travel)[:, None] ** 2
    return straight + blend * (carried - straight)


def _frames(start: float, end: float, num_frames: int) -> slice:
    """Frames whose times lie in [start, end) seconds."""
    first = min(max(int(np.ceil(start * FPS - 1e-9)), 0), num_frames)
    last = num_frames if end == np.inf else min(max(int(np.ceil(end * FPS - 1e-9)), 0), num_frames)
    return slice(first, max(first, last))


def foot_track(steps: list[Step], first: Plant, side: int, path: RootPath) -> FootTrack:
    """Ankle targets and foot orientation of one foot over all frames of `path`."""
    num_frames = path.num_frames
    t = path.times
    length = bone_length(TOE_JOINTS[side])
    ankle = np.tile(first.ankle, (num_frames, 1))
    pitch = np.zeros(num_frames)
    yaw = np.full(num_frames, first.yaw)
    swinging = np.zeros(num_frames, dtype=bool)
    heel_rise = np.zeros(num_frames)
    progress = np.zeros(num_frames)
    for step in (s for s in steps if s.side == side):
        yaw_change = wrap_angle(step.end.yaw - step.start.yaw)
        toe = step.start.ankle + length * foot_axes(0.0, step.start.yaw, side)[0]
        # Heel-off: rotate about the planted toe.
        m = _frames(step.lift - step.heel_off, step.lift, num_frames)
        heel_rise[m] = (t[m] - step.lift + step.heel_off) / max(step.heel_off, 1e-6)
        pitch[m] = -step.toe_off_angle * minimum_jerk(heel_rise[m])
        yaw[m] = step.start.yaw
        ankle[m] = toe - length * foot_axes(pitch[m], yaw[m], side)[0]
        lift_ankle = toe - length * foot_axes(-step.toe_off_angle, step.start.yaw, side)[0]
        # Swing.
        m = _frames(step.lift, step.land, num_frames)
        u = (t[m] - step.lift) / (step.land - step.lift)
        setdown = MAX_SETDOWN_FRACTION * max(0.0, 1.0 - step.heel_strike_angle / CLEAR_HEEL_STRIKE)
        travel = ease_to_speed(u / (1.0 - setdown), HEEL_STRIKE_SPEED if setdown == 0 else 0.0)
        ankle[m] = _swing_path(path, step, lift_ankle, t[m], travel)
        ankle[m, 1] = (lift_ankle[1] + (step.end.ankle[1] - lift_ankle[1]) * minimum_jerk(u)
                       + step.swing_height * _bump(u))
        # The foot unrolls early so the toe clears the floor at once.
        pitch[m] = -step.toe_off_angle + (step.toe_off_angle + step.heel_strike_angle) * \
            early_ease(u / 0.7)
        yaw[m] = step.start.yaw + yaw_change * minimum_jerk(u)
        swinging[m] = True
        progress[m] = u
        # Loading response and the planted foot: the ankle stays put.
        m = _frames(step.land, np.inf, num_frames)
        ankle[m] = step.end.ankle
        yaw[m] = step.end.yaw
        pitch[m] = step.heel_strike_angle * (1 - minimum_jerk((t[m] - step.land) / step.loading))
    toe_direction, up = foot_axes(pitch, yaw, side)
    return FootTrack(ankle, toe_direction, up, swinging, progress, heel_rise)
